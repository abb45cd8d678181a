//! The quality report (docs/workflow.md, "Quality"): per annotator, the mean IoU of
//! their gold attempts against the gold masks and the share whose centroid lies in the
//! gold region; per reviewer, the share of traps they sent back (catches) and the share
//! of gold revisions they sent back (false alarms), with Wilson intervals; each per
//! category too, and flagged against the project's thresholds. Pure: the state, the
//! masks and each sample's category in, numbers out.

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;

use regseg_core::category::Category;
use regseg_core::degrade::centroid;
use regseg_core::mask::Mask;
use regseg_core::mask_store::MaskStore;
use regseg_core::team_settings::TeamSettings;

use super::event::Verdict;
use super::gold;
use super::state::WorkflowState;

/// `count` of `of`, its share and the 95 % Wilson score interval.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Share {
    pub count: usize,
    pub of: usize,
    pub rate: Option<f64>,
    /// [low, high], 95 %.
    pub wilson: Option<[f64; 2]>,
}

impl Share {
    pub fn new(count: usize, of: usize) -> Share {
        Share {
            count,
            of,
            rate: (of > 0).then(|| count as f64 / of as f64),
            wilson: wilson(count, of),
        }
    }

    fn add(&mut self, hit: bool) {
        *self = Share::new(self.count + hit as usize, self.of + 1);
    }
}

/// The 95 % Wilson score interval of `count` successes in `of` trials.
pub fn wilson(count: usize, of: usize) -> Option<[f64; 2]> {
    if of == 0 {
        return None;
    }
    let (n, p, z) = (of as f64, count as f64 / of as f64, 1.96f64);
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    Some([(centre - half).max(0.0), (centre + half).min(1.0)])
}

/// One annotator's gold attempts (all, or one category's).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AttemptScores {
    pub attempts: usize,
    pub mean_iou: Option<f64>,
    /// Attempts whose centroid lies in the gold region.
    pub hits: Share,
    #[serde(skip)]
    iou_sum: f64,
}

impl AttemptScores {
    fn add(&mut self, iou: f64, hit: bool) {
        self.attempts += 1;
        self.iou_sum += iou;
        self.mean_iou = Some(self.iou_sum / self.attempts as f64);
        self.hits.add(hit);
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AnnotatorQuality {
    #[serde(flatten)]
    pub all: AttemptScores,
    pub by_category: BTreeMap<&'static str, AttemptScores>,
    /// Why they are flagged (empty: not flagged).
    pub flags: Vec<String>,
}

/// One reviewer's votes on traps and on gold revisions (all, or one category's).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ReviewScores {
    /// Traps sent back, of the traps voted on.
    pub catches: Share,
    /// Gold revisions sent back, of the gold revisions voted on.
    pub false_alarms: Share,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ReviewerQuality {
    #[serde(flatten)]
    pub all: ReviewScores,
    pub by_category: BTreeMap<&'static str, ReviewScores>,
    pub flags: Vec<String>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct QualityReport {
    pub gold_samples: usize,
    pub traps: usize,
    pub attempts: usize,
    pub trap_votes: usize,
    /// Votes on gold samples' gold revisions.
    pub gold_votes: usize,
    pub annotators: BTreeMap<String, AnnotatorQuality>,
    pub reviewers: BTreeMap<String, ReviewerQuality>,
    pub thresholds: TeamSettings,
    /// Masks that could not be read or compared, with why (those attempts not scored).
    pub mask_errors: Vec<String>,
}

impl QualityReport {
    /// The people flagged, with why.
    pub fn flagged(&self) -> Vec<(&str, &str)> {
        self.annotators
            .iter()
            .flat_map(|(u, q)| q.flags.iter().map(move |f| (u.as_str(), f.as_str())))
            .chain(
                self.reviewers
                    .iter()
                    .flat_map(|(u, q)| q.flags.iter().map(move |f| (u.as_str(), f.as_str()))),
            )
            .collect()
    }
}

/// IoU of two masks (1 where both are empty) and whether `attempt`'s centroid lies in
/// `gold`; `Err` when their sizes differ.
pub fn score(attempt: &Mask, gold: &Mask) -> Result<(f64, bool), String> {
    let (inter, union) = attempt.intersection_union(gold).ok_or_else(|| {
        format!(
            "{} x {} against a {} x {} gold mask",
            attempt.width(),
            attempt.height(),
            gold.width(),
            gold.height()
        )
    })?;
    let iou = if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    };
    let hit = centroid(attempt).is_some_and(|(x, y)| {
        let (x, y) = (x.round() as u32, y.round() as u32);
        x < gold.width() && y < gold.height() && gold.get(x, y)
    });
    Ok((iou, hit))
}

/// The quality report over the folded state (gold records included).
pub fn compute(
    state: &WorkflowState,
    masks: &MaskStore,
    category_of: &dyn Fn(&str) -> Category,
) -> QualityReport {
    let t = state.settings.team.clone();
    let mut r = QualityReport {
        thresholds: t.clone(),
        ..Default::default()
    };
    let mut cache: HashMap<String, Result<Mask, String>> = HashMap::new();
    let mut load = |hash: &str| -> Result<Mask, String> {
        cache
            .entry(hash.to_string())
            .or_insert_with(|| masks.get(hash).map_err(|e| e.to_string()))
            .clone()
    };
    let mut tokens: Vec<&String> = state.samples.keys().collect();
    tokens.sort();
    for token in tokens {
        let flow = &state.samples[token];
        let Some(g) = gold::active(flow) else {
            continue;
        };
        r.gold_samples += 1;
        r.traps += g.traps.len();
        let cat = category_of(token).id();
        match load(&g.mask) {
            Err(why) => r
                .mask_errors
                .push(format!("{token}: gold mask {}: {why}", g.mask)),
            Ok(reference) => {
                for a in &g.attempts {
                    r.attempts += 1;
                    match load(&a.mask).and_then(|m| score(&m, &reference)) {
                        Ok((iou, hit)) => {
                            let q = r.annotators.entry(a.user.clone()).or_default();
                            q.all.add(iou, hit);
                            q.by_category.entry(cat).or_default().add(iou, hit);
                        }
                        Err(why) => r
                            .mask_errors
                            .push(format!("{token}: {}'s attempt {}: {why}", a.user, a.event)),
                    }
                }
            }
        }
        for trap in &g.traps {
            for v in &trap.votes {
                r.trap_votes += 1;
                let caught = v.verdict == Verdict::SendBack;
                let q = r.reviewers.entry(v.user.clone()).or_default();
                q.all.catches.add(caught);
                q.by_category.entry(cat).or_default().catches.add(caught);
            }
        }
        if let Some(rev) = flow.revisions.iter().find(|x| x.number == g.revision) {
            for v in rev.votes.iter().chain(&rev.late_votes) {
                r.gold_votes += 1;
                let alarm = v.verdict == Verdict::SendBack;
                let q = r.reviewers.entry(v.user.clone()).or_default();
                q.all.false_alarms.add(alarm);
                q.by_category
                    .entry(cat)
                    .or_default()
                    .false_alarms
                    .add(alarm);
            }
        }
    }
    let pct = |p: u32| p as f64 / 100.0;
    for q in r.annotators.values_mut() {
        if let Some(iou) = q.all.mean_iou.filter(|&m| m < pct(t.min_gold_iou_percent)) {
            q.flags.push(format!(
                "mean gold IoU {iou:.4} is below {:.2}",
                pct(t.min_gold_iou_percent)
            ));
        }
        if let Some(h) = q.all.hits.rate.filter(|&h| h < pct(t.min_gold_hit_percent)) {
            q.flags.push(format!(
                "hits {:.1} % of gold samples, below {} %",
                h * 100.0,
                t.min_gold_hit_percent
            ));
        }
    }
    for q in r.reviewers.values_mut() {
        if let Some(c) = q
            .all
            .catches
            .rate
            .filter(|&c| c < pct(t.min_trap_catch_percent))
        {
            q.flags.push(format!(
                "catches {:.1} % of traps, below {} %",
                c * 100.0,
                t.min_trap_catch_percent
            ));
        }
        if let Some(f) = q
            .all
            .false_alarms
            .rate
            .filter(|&f| f > pct(t.max_false_alarm_percent))
        {
            q.flags.push(format!(
                "sends back {:.1} % of gold revisions, above {} %",
                f * 100.0,
                t.max_false_alarm_percent
            ));
        }
    }
    r
}

fn pct(r: Option<f64>) -> String {
    r.map(|v| format!("{:.1} %", v * 100.0))
        .unwrap_or_else(|| "n/a".into())
}

fn share(s: &Share) -> String {
    match s.wilson {
        Some([lo, hi]) => format!(
            "{} ({} of {}; 95 % {:.1}-{:.1} %)",
            pct(s.rate),
            s.count,
            s.of,
            lo * 100.0,
            hi * 100.0
        ),
        None => "n/a (none)".into(),
    }
}

impl QualityReport {
    /// The report as text (`regseg status --quality`).
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "Quality: {} gold sample(s), {} trap(s); {} attempt(s), {} trap vote(s), {} vote(s) on gold revisions\n",
            self.gold_samples, self.traps, self.attempts, self.trap_votes, self.gold_votes
        );
        t += "  annotators (gold attempts: mean IoU, centroid hits):\n";
        for (who, q) in &self.annotators {
            t += &format!(
                "    {who:<16} {} attempt(s), mean IoU {}, hits {}\n",
                q.all.attempts,
                q.all
                    .mean_iou
                    .map(|m| format!("{m:.3}"))
                    .unwrap_or_else(|| "n/a".into()),
                share(&q.all.hits)
            );
            for (cat, c) in &q.by_category {
                t += &format!(
                    "      {cat:<16} {} attempt(s), mean IoU {}, hits {}\n",
                    c.attempts,
                    c.mean_iou
                        .map(|m| format!("{m:.3}"))
                        .unwrap_or_else(|| "n/a".into()),
                    share(&c.hits)
                );
            }
        }
        t += "  reviewers (trap catches, false alarms on gold revisions):\n";
        for (who, q) in &self.reviewers {
            t += &format!(
                "    {who:<16} catches {}, false alarms {}\n",
                share(&q.all.catches),
                share(&q.all.false_alarms)
            );
            for (cat, c) in &q.by_category {
                t += &format!(
                    "      {cat:<16} catches {}, false alarms {}\n",
                    share(&c.catches),
                    share(&c.false_alarms)
                );
            }
        }
        let flagged = self.flagged();
        if flagged.is_empty() {
            t += "  nobody flagged\n";
        }
        for (who, why) in flagged {
            t += &format!("  flagged: {who}: {why}\n");
        }
        for e in &self.mask_errors {
            t += &format!("  warning: {e}\n");
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_textbook_values() {
        // 8 of 10: 0.4902 .. 0.9433 (Wilson, z = 1.96).
        let [lo, hi] = wilson(8, 10).unwrap();
        assert!(
            (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
            "{lo} {hi}"
        );
        let [lo, hi] = wilson(0, 5).unwrap();
        assert!(lo == 0.0 && (hi - 0.4345).abs() < 1e-4, "{hi}");
        assert_eq!(wilson(0, 0), None);
    }

    #[test]
    fn a_score_is_the_iou_and_whether_the_centroid_hits() {
        let mut gold = Mask::new(10, 4);
        let mut attempt = Mask::new(10, 4);
        for x in 0..4 {
            gold.set(x, 1, true);
        }
        for x in 2..6 {
            attempt.set(x, 1, true);
        }
        // 2 shared of 6; centroid (3.5, 1) rounds to (4, 1): outside the gold region.
        assert_eq!(score(&attempt, &gold).unwrap(), (2.0 / 6.0, false));
        assert_eq!(score(&gold, &gold).unwrap(), (1.0, true));
        assert!(score(&Mask::new(3, 3), &gold).is_err());
    }
}
