//! A person's queue as the team runs it: their own assignments first, then work given to
//! nobody (hidden where the project says so), never work given to someone else; and for
//! an annotator, the gold samples served to them placed at the project's gold rate.

use std::collections::HashMap;

use crate::Workflow;
use crate::assign::{Holder, Task};
use crate::review_queue::ReviewItem;
use crate::view::place_gold;
use regseg_core::sample::Sample;

/// Orders `indices` (into `samples`, already filtered and ordered) for `user`'s `task`:
/// own assignments, then unassigned, keeping the order within each; `served` (gold or
/// trap samples served to them) count as their own.
fn arrange(
    samples: &[Sample],
    wf: &Workflow,
    user: &str,
    task: Task,
    indices: Vec<usize>,
    served: &[String],
) -> Vec<usize> {
    let state = wf.true_state();
    let a = &state.assignments;
    let hide = state.settings.team.hide_unassigned;
    if a.is_empty() && !hide {
        return indices;
    }
    let (mut mine, mut free) = (Vec::new(), Vec::new());
    for i in indices {
        let token = &samples[i].token;
        if served.contains(token) {
            mine.push(i);
            continue;
        }
        match a.holder(token, task, user) {
            Holder::Me => mine.push(i),
            Holder::Nobody if !hide => free.push(i),
            Holder::Nobody | Holder::Others => {}
        }
    }
    mine.extend(free);
    mine
}

/// The annotator's queue: [`regseg_core::queue::build`]'s, arranged by assignment, with
/// the gold samples served to them placed at the gold rate.
pub fn annotate(samples: &[Sample], wf: &Workflow, user: &str, queue: Vec<usize>) -> Vec<usize> {
    let served = wf.served_gold();
    let arranged = arrange(samples, wf, user, Task::Annotate, queue, served);
    if served.is_empty() {
        return arranged;
    }
    let at: HashMap<&str, usize> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| (s.token.as_str(), i))
        .collect();
    let gold: Vec<usize> = served
        .iter()
        .filter_map(|t| at.get(t.as_str()).copied())
        .collect();
    place_gold(
        arranged,
        &gold,
        wf.true_state().settings.team.gold_rate_percent,
    )
}

/// The reviewer's queue ([`crate::review_queue::awaiting_vote`]), arranged by
/// assignment.
pub fn review(
    samples: &[Sample],
    wf: &Workflow,
    user: &str,
    items: Vec<ReviewItem>,
) -> Vec<ReviewItem> {
    let order = arrange(
        samples,
        wf,
        user,
        Task::Review,
        items.iter().map(|it| it.index).collect(),
        wf.served_traps(),
    );
    let mut by_index: HashMap<usize, ReviewItem> =
        items.into_iter().map(|it| (it.index, it)).collect();
    order
        .into_iter()
        .filter_map(|i| by_index.remove(&i))
        .collect()
}
