//! Which samples an assignment gives to whom: by filter (split, category, state, count)
//! or by name, to one member or round-robin over several (`regseg assign`, the
//! dashboard), then written as `assign` events.

use std::collections::BTreeMap;

use serde::Serialize;

use regseg_core::category::Category;
use regseg_core::project::Project;
use regseg_core::sample::Split;
use regseg_core::sample_state::SampleState;

use super::assign::{Holder, Task};
use super::error::WorkflowError;
use super::store::Workflow;

/// What to assign.
#[derive(Clone, Debug, Default)]
pub struct AssignRequest {
    /// The members to give samples to; empty: every roster member with the task's role.
    pub to: Vec<String>,
    pub task: Option<Task>,
    /// Samples by token; empty: by the filters below.
    pub samples: Vec<String>,
    pub split: Option<Split>,
    pub category: Option<Category>,
    pub state: Option<SampleState>,
    /// At most this many samples (in project order).
    pub count: Option<usize>,
    /// Take the samples back from the members instead.
    pub remove: bool,
}

/// What an assignment did: samples per member.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AssignOutcome {
    pub task: &'static str,
    pub removed: bool,
    pub members: BTreeMap<String, Vec<String>>,
    pub events: Vec<String>,
}

/// The samples a request names: the tokens given, or those passing the filters that
/// nobody holds for the task yet (for `remove`: those the members hold), in project
/// order, at most `count`.
pub fn select(project: &Project, wf: &Workflow, req: &AssignRequest) -> Vec<String> {
    let task = req.task.unwrap_or(Task::Annotate);
    let state = wf.true_state();
    let limit = req.count.unwrap_or(usize::MAX);
    if !req.samples.is_empty() {
        return req.samples.iter().take(limit).cloned().collect();
    }
    project
        .samples()
        .iter()
        .filter(|s| req.split.is_none_or(|sp| sp == s.split))
        .filter(|s| {
            req.category
                .is_none_or(|c| wf.category_of(&s.token) == Some(c))
        })
        .filter(|s| req.state.is_none_or(|st| state.state_of(&s.token) == st))
        .filter(|s| {
            let a = &state.assignments;
            if req.remove {
                req.to
                    .iter()
                    .any(|m| a.holder(&s.token, task, m) == Holder::Me)
            } else {
                a.holder(&s.token, task, "") == Holder::Nobody
            }
        })
        .take(limit)
        .map(|s| s.token.clone())
        .collect()
}

/// Runs an assignment as the workflow's user (a maintainer): one member gets every
/// sample, several share them round-robin, balanced by what they already hold.
pub fn run(
    project: &Project,
    wf: &mut Workflow,
    req: &AssignRequest,
) -> Result<AssignOutcome, WorkflowError> {
    wf.refresh()?;
    let task = req.task.unwrap_or(Task::Annotate);
    let members: Vec<String> = if req.to.is_empty() {
        wf.true_state()
            .roster
            .iter()
            .filter(|(_, r)| r.contains(&task.role()))
            .map(|(u, _)| u.clone())
            .collect()
    } else {
        req.to.clone()
    };
    if members.is_empty() {
        return Err(WorkflowError::BadValue {
            field: "assignment",
            why: format!("nobody on the roster can {}", task.id()),
        });
    }
    let samples = select(
        project,
        wf,
        &AssignRequest {
            to: members.clone(),
            ..req.clone()
        },
    );
    let plan: BTreeMap<String, Vec<String>> = if req.remove {
        members
            .iter()
            .map(|m| (m.clone(), samples.clone()))
            .collect()
    } else if members.len() == 1 {
        BTreeMap::from([(members[0].clone(), samples.clone())])
    } else {
        super::assign::round_robin(wf.true_state(), &samples, &members, task)
            .into_iter()
            .map(|(m, s)| (m, s.into_iter().cloned().collect()))
            .collect()
    };
    let mut out = AssignOutcome {
        task: task.id(),
        removed: req.remove,
        ..Default::default()
    };
    for (member, samples) in plan {
        if samples.is_empty() {
            continue;
        }
        for e in wf.assign(&samples, &member, task, req.remove)? {
            out.events.push(e.id());
        }
        out.members.insert(member, samples);
    }
    Ok(out)
}
