//! The state as one person may see it: gold samples and traps served, blind.
//!
//! Maintainers see the folded state. Everyone else (annotators, reviewers, and a reader
//! with no user) sees it with every mark of gold taken out: no gold record, no `gold`,
//! `trap`, attempt or trap-vote event in any history. On top of that:
//! - an annotator is served gold samples as to-do samples (no revision, no notes), as
//!   many as make the project's gold rate of what they are served; once they submitted
//!   one, it shows their revision in review, like any submit;
//! - a reviewer is served each trap as revision 1 of its sample, in review, by the gold
//!   revision's author, until they voted on it; then it shows with their vote.
//!
//! Which gold samples an annotator is served, and in what order, is a pure function of
//! their name and the tokens (SHA-256), so the same logs serve the same samples
//! everywhere and tests can name them.

use sha2::{Digest, Sha256};

use regseg_core::project::Role;
use regseg_core::sample_state::SampleState;

use super::gold::{GoldRecord, Trap};
use super::state::{Revision, SampleFlow, WorkflowState};

/// What [`for_viewer`] gives: the state to show and the gold samples served to an
/// annotator, in the order their queue places them.
pub struct ViewerState {
    pub state: WorkflowState,
    pub served_gold: Vec<String>,
    /// The samples whose trap a reviewer is shown.
    pub served_traps: Vec<String>,
}

/// Whether `viewer` sees the folded state as it is (a maintainer), or there is nothing
/// to hide (no sample was ever gold).
pub fn sees_all(state: &WorkflowState, viewer: Option<&str>) -> bool {
    viewer.is_some_and(|v| state.has_role(v, Role::Maintainer))
        || !state.samples.values().any(|f| f.gold.is_some())
}

/// The order an annotator is served gold samples in: by SHA-256 of `user \0 token`.
pub fn serving_key(user: &str, token: &str) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(user.as_bytes());
    h.update([0]);
    h.update(token.as_bytes());
    h.finalize().into()
}

/// How many gold samples make `rate_percent` of what an annotator is served next to
/// `todo` real samples: the smallest `k` with `k / (todo + k) >= rate` (0 for no work).
pub fn gold_count(todo: usize, rate_percent: u32) -> usize {
    if rate_percent == 0 || rate_percent >= 100 || todo == 0 {
        return 0;
    }
    let r = rate_percent as usize;
    (todo * r).div_ceil(100 - r)
}

/// `viewer`'s state, or `None` where they see the folded one ([`sees_all`]). `todo`:
/// how many samples are to do (unannotated or needing rework) in the folded state.
pub fn for_viewer(state: &WorkflowState, todo: usize, viewer: Option<&str>) -> Option<ViewerState> {
    if sees_all(state, viewer) {
        return None;
    }
    let mut view = state.clone();
    let is = |role| viewer.is_some_and(|v| state.has_role(v, role));
    let (annotator, reviewer) = (is(Role::Annotator), is(Role::Reviewer));
    let mut candidates: Vec<([u8; 32], String)> = Vec::new();
    let mut served_traps = Vec::new();
    for (token, flow) in view.samples.iter_mut() {
        let Some(gold) = flow.gold.take() else {
            continue;
        };
        flow.history.retain(|id| !gold.hidden.contains(id));
        let Some(v) = viewer.filter(|_| gold.active) else {
            continue;
        };
        let wrote_it = flow.revisions.iter().any(|r| r.author == v);
        if reviewer
            && !wrote_it
            && let Some(trap) = trap_to_show(&gold, v)
        {
            *flow = trap_flow(flow, &gold, trap, v);
            served_traps.push(token.clone());
            continue;
        }
        if annotator {
            if let Some(a) = gold.attempt_of(v) {
                *flow = attempt_flow(flow, a);
            } else if !wrote_it {
                candidates.push((serving_key(v, token), token.clone()));
            }
        }
    }
    candidates.sort();
    let k = gold_count(todo, state.settings.team.gold_rate_percent).min(candidates.len());
    let served: Vec<String> = candidates.into_iter().take(k).map(|(_, t)| t).collect();
    for token in &served {
        if let Some(flow) = view.samples.get_mut(token) {
            *flow = SampleFlow {
                category_changes: std::mem::take(&mut flow.category_changes),
                ..SampleFlow::new()
            };
        }
    }
    Some(ViewerState {
        state: view,
        served_gold: served,
        served_traps,
    })
}

/// The trap a reviewer is shown on a gold sample: the first they have not voted on, else
/// the last they voted on.
fn trap_to_show<'a>(gold: &'a GoldRecord, viewer: &str) -> Option<&'a Trap> {
    gold.traps
        .iter()
        .find(|t| t.vote_of(viewer).is_none())
        .or_else(|| {
            gold.traps
                .iter()
                .rev()
                .find(|t| t.vote_of(viewer).is_some())
        })
}

/// One revision in review, as a first submit would show it.
fn one_revision(flow: &SampleFlow, rev: Revision) -> SampleFlow {
    SampleFlow {
        state: SampleState::InReview,
        history: vec![rev.event.clone()],
        revisions: vec![rev],
        category_changes: flow.category_changes.clone(),
        ..SampleFlow::new()
    }
}

fn trap_flow(flow: &SampleFlow, gold: &GoldRecord, trap: &Trap, viewer: &str) -> SampleFlow {
    let real = flow.revisions.iter().find(|r| r.number == gold.revision);
    let rev = Revision {
        number: 1,
        author: gold.author.clone(),
        mask: trap.mask.clone(),
        category: real.map_or(regseg_core::category::Category::Other, |r| r.category),
        source: real.map_or(super::event::Source::Manual, |r| r.source.clone()),
        time_spent: real.map_or(0.0, |r| r.time_spent),
        // The gold revision's time: a trap sorts among the others in a reviewer's queue
        // (oldest first), not as the newest of all.
        time: real.map_or_else(|| trap.time.clone(), |r| r.time.clone()),
        clock: real.map_or(0, |r| r.clock),
        event: real.map(|r| r.event.clone()).unwrap_or_default(),
        pre_accepted: false,
        reply: String::new(),
        votes: trap.vote_of(viewer).cloned().into_iter().collect(),
        late_votes: Vec::new(),
        other_mask_votes: Vec::new(),
        decision: None,
    };
    let mut shown = one_revision(flow, rev);
    shown
        .history
        .extend(trap.vote_of(viewer).map(|v| v.event.clone()));
    shown
}

fn attempt_flow(flow: &SampleFlow, a: &super::gold::Attempt) -> SampleFlow {
    let category = flow
        .category_override()
        .or_else(|| flow.latest().map(|r| r.category))
        .unwrap_or(regseg_core::category::Category::Other);
    let rev = Revision {
        number: 1,
        author: a.user.clone(),
        mask: a.mask.clone(),
        category,
        source: super::event::Source::Manual,
        time_spent: a.time_spent,
        time: a.time.clone(),
        clock: 0,
        event: a.event.clone(),
        pre_accepted: false,
        reply: String::new(),
        votes: Vec::new(),
        late_votes: Vec::new(),
        other_mask_votes: Vec::new(),
        decision: None,
    };
    one_revision(flow, rev)
}

/// An annotator's queue with the gold samples served to them (`served`, indices into the
/// project's samples, in serving order) placed among the real ones at the gold rate: the
/// j-th after `ceil((j + 1) (100 - rate) / rate)` real samples, the rest at the end.
/// Served samples that are not in `queue` (filtered out) stay out.
pub fn place_gold(queue: Vec<usize>, served: &[usize], rate_percent: u32) -> Vec<usize> {
    if served.is_empty() {
        return queue;
    }
    let gold: Vec<usize> = served
        .iter()
        .copied()
        .filter(|i| queue.contains(i))
        .collect();
    let real: Vec<usize> = queue.into_iter().filter(|i| !served.contains(i)).collect();
    let r = rate_percent.clamp(1, 99) as usize;
    let after = |j: usize| ((j + 1) * (100 - r)).div_ceil(r);
    let mut out = Vec::with_capacity(real.len() + gold.len());
    let mut g = gold.into_iter().enumerate().peekable();
    for (c, i) in real.into_iter().enumerate() {
        while g.peek().is_some_and(|(j, _)| after(*j) <= c) {
            out.push(g.next().expect("peeked").1);
        }
        out.push(i);
    }
    out.extend(g.map(|(_, i)| i));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gold_makes_the_rate_of_what_is_served() {
        assert_eq!(gold_count(0, 5), 0);
        assert_eq!(gold_count(1, 5), 1);
        assert_eq!(gold_count(19, 5), 1);
        assert_eq!(gold_count(20, 5), 2);
        assert_eq!(gold_count(190, 5), 10);
        assert_eq!(gold_count(10, 50), 10);
        assert_eq!(gold_count(10, 0), 0);
    }

    #[test]
    fn gold_goes_after_every_nineteen_real_samples_at_five_percent() {
        let queue: Vec<usize> = (0..45).collect();
        let placed = place_gold(queue, &[40, 3], 5);
        assert_eq!(placed.len(), 45);
        assert_eq!(placed[19], 40);
        assert_eq!(placed[39], 3);
        assert_eq!(&placed[..3], &[0, 1, 2]);
        // Filtered out: not placed.
        assert_eq!(place_gold(vec![0, 1, 2], &[7], 5), vec![0, 1, 2]);
        // Fewer real samples than the spacing: at the end.
        assert_eq!(place_gold(vec![0, 1, 9], &[9], 5), vec![0, 1, 9]);
        assert_eq!(place_gold(vec![9, 0, 1, 2], &[9], 50), vec![0, 9, 1, 2]);
    }
}
