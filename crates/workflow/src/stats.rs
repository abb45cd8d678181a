//! Review statistics for maintainers (docs/workflow.md, "What people see"): rounds per
//! sample, first-round acceptance per annotator, each reviewer's agreement with the final
//! decision, Fleiss' kappa of the panel, IoU between consecutive revisions.

use std::collections::BTreeMap;

use serde::Serialize;

use regseg_core::mask_store::MaskStore;

use super::event::{Source, Verdict};
use super::state::{Decision, WorkflowState};

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Rate {
    pub count: usize,
    pub of: usize,
    /// `count / of`, or `None` when `of` is 0.
    pub rate: Option<f64>,
}

impl Rate {
    fn new(count: usize, of: usize) -> Rate {
        Rate {
            count,
            of,
            rate: (of > 0).then(|| count as f64 / of as f64),
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct WorkflowStats {
    /// Number of samples by how many revisions (rounds) they took.
    pub rounds_histogram: BTreeMap<u32, usize>,
    pub mean_rounds: Option<f64>,
    /// Per annotator: first revisions accepted in their first round, of those decided.
    pub first_round_acceptance: BTreeMap<String, Rate>,
    /// Per reviewer: counted votes agreeing with their round's decision, of decided rounds.
    pub reviewer_agreement: BTreeMap<String, Rate>,
    /// Fleiss' kappa over revisions with at least two votes (late votes included: they are
    /// opinions too), with per-revision rater counts allowed to differ.
    pub fleiss_kappa: Option<f64>,
    pub kappa_revisions: usize,
    /// Mean IoU between a revision and the one before it (when masks were read).
    pub mean_iou_consecutive: Option<f64>,
    pub iou_pairs: usize,
    pub revisions_per_annotator: BTreeMap<String, usize>,
    pub votes_per_reviewer: BTreeMap<String, usize>,
    pub conflicts: usize,
    pub late_votes: usize,
    /// Mask files that could not be read for the IoU, with why.
    pub mask_errors: Vec<String>,
    /// Per annotator: revisions started from a model's proposal, and the mean fraction of
    /// pixels they changed by hand.
    pub preannotated: BTreeMap<String, ModelUse>,
    /// Pre-annotated first revisions accepted in their first round, of those decided.
    pub preannotated_first_round_acceptance: Rate,
    /// Gold samples left out of every statistic above, and the votes on them (counted
    /// and late): their rounds are the reference the quality report measures against.
    #[serde(skip_serializing_if = "is_zero")]
    pub gold_samples_left_out: usize,
    #[serde(skip_serializing_if = "is_zero")]
    pub gold_votes_left_out: usize,
    /// Votes on review traps, never part of any round: left out.
    #[serde(skip_serializing_if = "is_zero")]
    pub trap_votes_left_out: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// How one annotator used pre-annotation.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ModelUse {
    pub revisions: usize,
    /// Mean of `edited` (fraction of pixels changed by hand).
    pub mean_edited: Option<f64>,
}

/// Computes the statistics; reads masks for the IoU when a store is given.
pub fn compute(state: &WorkflowState, masks: Option<&MaskStore>) -> WorkflowStats {
    let mut s = WorkflowStats::default();
    let mut tokens: Vec<&String> = state.samples.keys().collect();
    tokens.sort();
    let (mut rounds_sum, mut rounds_n) = (0u64, 0u64);
    let mut first: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut agree: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    // Fleiss: per revision, (accepts, rejections).
    let mut ratings: Vec<(f64, f64)> = Vec::new();
    let (mut iou_sum, mut iou_n) = (0.0f64, 0usize);
    let mut edited: BTreeMap<String, (usize, f64)> = BTreeMap::new();
    let mut pre_first = (0usize, 0usize);
    for token in tokens {
        let flow = &state.samples[token];
        if let Some(g) = super::gold::active(flow) {
            s.gold_samples_left_out += 1;
            s.gold_votes_left_out += flow
                .revisions
                .iter()
                .map(|r| r.votes.len() + r.late_votes.len())
                .sum::<usize>();
            s.trap_votes_left_out += g.traps.iter().map(|t| t.votes.len()).sum::<usize>();
            continue;
        }
        s.conflicts += flow.conflicts.len();
        if flow.revisions.is_empty() {
            continue;
        }
        let n = flow.revisions.len() as u32;
        *s.rounds_histogram.entry(n).or_default() += 1;
        rounds_sum += n as u64;
        rounds_n += 1;
        for rev in &flow.revisions {
            *s.revisions_per_annotator
                .entry(rev.author.clone())
                .or_default() += 1;
            s.late_votes += rev.late_votes.len();
            let from_model = matches!(rev.source, Source::Model { .. });
            if let Source::Model { edited: e, .. } = &rev.source {
                let entry = edited.entry(rev.author.clone()).or_default();
                entry.0 += 1;
                entry.1 += e;
            }
            for v in rev.votes.iter().chain(&rev.late_votes) {
                *s.votes_per_reviewer.entry(v.user.clone()).or_default() += 1;
            }
            if let Some(decision) = rev.decision.filter(|_| !rev.pre_accepted) {
                for v in &rev.votes {
                    let agrees = (v.verdict == Verdict::Accept) == (decision == Decision::Accepted);
                    let e = agree.entry(v.user.clone()).or_default();
                    e.0 += agrees as usize;
                    e.1 += 1;
                }
                if rev.number == 1 {
                    let e = first.entry(rev.author.clone()).or_default();
                    e.0 += (decision == Decision::Accepted) as usize;
                    e.1 += 1;
                    if from_model {
                        pre_first.0 += (decision == Decision::Accepted) as usize;
                        pre_first.1 += 1;
                    }
                }
            }
            let all = || rev.votes.iter().chain(&rev.late_votes);
            let accepts = all().filter(|v| v.verdict == Verdict::Accept).count() as f64;
            let rejects = all().filter(|v| v.verdict == Verdict::SendBack).count() as f64;
            if accepts + rejects >= 2.0 {
                ratings.push((accepts, rejects));
            }
        }
        if let Some(store) = masks {
            for pair in flow.revisions.windows(2) {
                match (store.get(&pair[0].mask), store.get(&pair[1].mask)) {
                    (Ok(a), Ok(b)) => {
                        if let Some((i, u)) = a.intersection_union(&b) {
                            iou_sum += if u == 0 { 1.0 } else { i as f64 / u as f64 };
                            iou_n += 1;
                        }
                    }
                    (Err(e), _) | (_, Err(e)) => s.mask_errors.push(e.to_string()),
                }
            }
        }
    }
    s.mean_rounds = (rounds_n > 0).then(|| rounds_sum as f64 / rounds_n as f64);
    s.first_round_acceptance = first
        .into_iter()
        .map(|(k, (c, o))| (k, Rate::new(c, o)))
        .collect();
    s.reviewer_agreement = agree
        .into_iter()
        .map(|(k, (c, o))| (k, Rate::new(c, o)))
        .collect();
    s.kappa_revisions = ratings.len();
    s.fleiss_kappa = fleiss_kappa(&ratings);
    s.mean_iou_consecutive = (iou_n > 0).then(|| iou_sum / iou_n as f64);
    s.iou_pairs = iou_n;
    s.preannotated = edited
        .into_iter()
        .map(|(k, (n, sum))| {
            let mean_edited = (n > 0).then(|| sum / n as f64);
            (
                k,
                ModelUse {
                    revisions: n,
                    mean_edited,
                },
            )
        })
        .collect();
    s.preannotated_first_round_acceptance = Rate::new(pre_first.0, pre_first.1);
    s
}

/// Fleiss' kappa for two categories with a varying number of raters per subject.
fn fleiss_kappa(ratings: &[(f64, f64)]) -> Option<f64> {
    if ratings.is_empty() {
        return None;
    }
    let total: f64 = ratings.iter().map(|(a, r)| a + r).sum();
    let p_accept = ratings.iter().map(|(a, _)| a).sum::<f64>() / total;
    let p_e = p_accept * p_accept + (1.0 - p_accept) * (1.0 - p_accept);
    let p_bar = ratings
        .iter()
        .map(|(a, r)| {
            let n = a + r;
            (a * a + r * r - n) / (n * (n - 1.0))
        })
        .sum::<f64>()
        / ratings.len() as f64;
    if (1.0 - p_e).abs() < 1e-12 {
        // Everyone always gave the same verdict: agreement is perfect but kappa is undefined.
        return None;
    }
    Some((p_bar - p_e) / (1.0 - p_e))
}

#[cfg(test)]
mod tests {
    use super::fleiss_kappa;

    #[test]
    fn kappa_matches_a_hand_computed_case() {
        // Subjects: (3 accept), (3 reject), (2 accept, 1 reject), (1 accept, 2 reject).
        // p = 6/12 = 0.5, Pe = 0.5; P_i = 1, 1, 1/3, 1/3 -> P̄ = 2/3; kappa = (2/3 - 1/2) / (1/2) = 1/3.
        let k = fleiss_kappa(&[(3.0, 0.0), (0.0, 3.0), (2.0, 1.0), (1.0, 2.0)]).unwrap();
        assert!((k - 1.0 / 3.0).abs() < 1e-12, "{k}");
        assert_eq!(fleiss_kappa(&[]), None);
        assert_eq!(fleiss_kappa(&[(2.0, 0.0), (3.0, 0.0)]), None);
    }
}
