//! `regseg assign`: a maintainer gives samples to annotators or reviewers (by filter or
//! by name, to one member or round-robin), or takes them back.

use std::path::PathBuf;

use anyhow::anyhow;

use regseg_core::category::Category;
use regseg_core::sample::Split;
use regseg_core::sample_state::SampleState;
use regseg_workflow::assign::Task;
use regseg_workflow::assign_plan::{self, AssignRequest};

use super::workflow_common::open_for_writing;

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who assigns (a maintainer).
    #[arg(long)]
    pub user: String,
    /// The member(s) to give the samples to; several share them round-robin. None:
    /// every roster member with the task's role, round-robin.
    #[arg(long, num_args = 1..)]
    pub to: Vec<String>,
    /// annotate or review.
    #[arg(long, default_value = "annotate")]
    pub task: String,
    /// These samples (default: those passing the filters that nobody holds yet).
    #[arg(long, num_args = 1.., value_name = "TOKEN")]
    pub sample: Vec<String>,
    #[arg(long)]
    pub split: Option<String>,
    #[arg(long)]
    pub category: Option<String>,
    /// unannotated, in_review, needs_rework or accepted.
    #[arg(long)]
    pub state: Option<String>,
    /// At most this many samples, in project order.
    #[arg(long)]
    pub count: Option<usize>,
    /// Take the samples back from the members instead.
    #[arg(long)]
    pub remove: bool,
    /// Instead of assigning: set whether queues hide the work given to nobody.
    #[arg(long, value_name = "BOOL")]
    pub hide_unassigned: Option<bool>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let task = Task::parse(&a.task)
        .ok_or_else(|| anyhow!("--task: annotate or review, not {:?}", a.task))?;
    let split = a
        .split
        .as_deref()
        .map(|s| Split::parse(s).ok_or_else(|| anyhow!("--split: no split {s:?}")))
        .transpose()?;
    let category = a
        .category
        .as_deref()
        .map(|c| Category::parse(c).ok_or_else(|| anyhow!("--category: no category {c:?}")))
        .transpose()?;
    let state = a
        .state
        .as_deref()
        .map(|s| {
            SampleState::ALL
                .into_iter()
                .find(|x| x.id() == s)
                .ok_or_else(|| anyhow!("--state: no state {s:?}"))
        })
        .transpose()?;
    let (project, mut wf) = open_for_writing(&a.project, &a.user)?;
    if let Some(hide) = a.hide_unassigned {
        let e = wf.set_team_settings(|t| t.hide_unassigned = hide)?;
        return super::workflow_common::print_event(&e, a.json);
    }
    let req = AssignRequest {
        to: a.to.clone(),
        task: Some(task),
        samples: a.sample.clone(),
        split,
        category,
        state,
        count: a.count,
        remove: a.remove,
    };
    let out = assign_plan::run(&project, &mut wf, &req)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    let verb = if out.removed { "took back" } else { "assigned" };
    if out.members.is_empty() {
        outln!("nothing to assign: no sample passes the filters")?;
    }
    for (member, samples) in &out.members {
        outln!(
            "{verb} {} sample(s) to {} for {}",
            samples.len(),
            member,
            out.task
        )?;
    }
    Ok(())
}
