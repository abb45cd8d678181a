//! Assignments (docs/workflow.md, "Gold samples, traps and assignments"): a maintainer
//! gives samples to a member to annotate or to review (`assign` events), and takes them
//! back; a person's queue shows their open assignments first.

use std::collections::BTreeMap;

use regseg_core::project::Role;
use regseg_core::sample_state::SampleState;

use super::error::WorkflowError;
use super::event::{Event, EventKind};
use super::landing::Landing;
use super::state::WorkflowState;
// The types live with the event and the state they are part of.
pub use super::event::Task;
pub use super::state::{Assignments, Holder};

/// The most samples one `assign` event carries (its line stays far under the 1 MiB cap);
/// the writer splits larger batches.
pub const MAX_SAMPLES_PER_EVENT: usize = 5000;

/// Whether `user`'s assignment of `sample` for `task` is still open: a sample to
/// annotate that is still to do, a sample to review whose latest revision is in review
/// and awaits their vote.
pub fn is_open(state: &WorkflowState, sample: &str, task: Task, user: &str) -> bool {
    let flow = state.sample(sample);
    match task {
        Task::Annotate => matches!(
            state.state_of(sample),
            SampleState::Unannotated | SampleState::NeedsRework
        ),
        Task::Review => flow.is_some_and(|f| {
            f.state == SampleState::InReview
                && f.latest().is_some_and(|r| {
                    r.author != user && !r.votes.iter().chain(&r.late_votes).any(|v| v.user == user)
                })
        }),
    }
}

/// Each member's open assignments per task, for the dashboard.
pub fn open_counts(state: &WorkflowState) -> BTreeMap<String, BTreeMap<Task, usize>> {
    let mut out: BTreeMap<String, BTreeMap<Task, usize>> = BTreeMap::new();
    for task in [Task::Annotate, Task::Review] {
        for (user, samples) in state.assignments.members(task) {
            let open = samples
                .iter()
                .filter(|s| is_open(state, s, task, user))
                .count();
            *out.entry(user.to_string())
                .or_default()
                .entry(task)
                .or_default() += open;
        }
    }
    out
}

/// The rules for an `assign` event: a maintainer writes it, for a roster member with
/// the task's role, naming known samples (at most [`MAX_SAMPLES_PER_EVENT`]).
pub fn check(
    state: &WorkflowState,
    known: &dyn Fn(&str) -> bool,
    user: &str,
    kind: &EventKind,
) -> Result<Landing, WorkflowError> {
    let EventKind::Assign {
        samples,
        member,
        task,
        remove,
    } = kind
    else {
        unreachable!("only assign events are assignments")
    };
    if !state.has_role(user, Role::Maintainer) {
        return Err(WorkflowError::NotAMaintainer {
            user: user.into(),
            action: "assign samples",
        });
    }
    if !*remove && !state.has_role(member, task.role()) {
        return Err(WorkflowError::BadValue {
            field: "assignment",
            why: format!(
                "{member} is not on the roster as {}; only they can be given samples to {}",
                match task {
                    Task::Annotate => "an annotator",
                    Task::Review => "a reviewer",
                },
                task.id()
            ),
        });
    }
    if samples.is_empty() || samples.len() > MAX_SAMPLES_PER_EVENT {
        return Err(WorkflowError::BadValue {
            field: "assignment",
            why: format!(
                "{} samples; an assignment names 1 to {MAX_SAMPLES_PER_EVENT}",
                samples.len()
            ),
        });
    }
    if let Some(s) = samples.iter().find(|s| !known(s)) {
        return Err(WorkflowError::UnknownSample { sample: s.clone() });
    }
    Ok(Landing::Apply)
}

pub fn apply(state: &mut WorkflowState, e: &Event) {
    let EventKind::Assign {
        samples,
        member,
        task,
        remove,
    } = &e.kind
    else {
        return;
    };
    let a = &mut state.assignments;
    for s in samples {
        match (task, remove) {
            (Task::Annotate, false) => {
                a.annotate.insert(s.clone(), member.clone());
            }
            (Task::Annotate, true) => {
                if a.annotate.get(s) == Some(member) {
                    a.annotate.remove(s);
                }
            }
            (Task::Review, false) => {
                a.review
                    .entry(s.clone())
                    .or_default()
                    .insert(member.clone());
            }
            (Task::Review, true) => {
                if let Some(us) = a.review.get_mut(s) {
                    us.remove(member);
                    if us.is_empty() {
                        a.review.remove(s);
                    }
                }
            }
        }
    }
}

/// A balanced round-robin: each sample, in order, to the member with the fewest open
/// assignments for `task` so far (ties by name), counting what they already hold.
pub fn round_robin<'a>(
    state: &WorkflowState,
    samples: &'a [String],
    members: &[String],
    task: Task,
) -> BTreeMap<String, Vec<&'a String>> {
    let open = open_counts(state);
    let mut load: Vec<(usize, &String)> = members
        .iter()
        .map(|m| {
            let n = open.get(m).and_then(|t| t.get(&task)).copied().unwrap_or(0);
            (n, m)
        })
        .collect();
    let mut out: BTreeMap<String, Vec<&String>> = BTreeMap::new();
    if load.is_empty() {
        return out;
    }
    for s in samples {
        let i = (0..load.len())
            .min_by(|&a, &b| load[a].cmp(&load[b]))
            .expect("members");
        load[i].0 += 1;
        out.entry(load[i].1.clone()).or_default().push(s);
    }
    out
}
