//! What the workflow subcommands share: opening a project as a user.

use std::path::Path;

use anyhow::{Context, bail};

use regseg_core::project::Project;
use regseg_workflow::Workflow;

/// Opens a project and its workflow for writing as `user`; refuses read-only.
pub fn open_for_writing(project: &Path, user: &str) -> anyhow::Result<(Project, Workflow)> {
    let project = Project::open(project)?;
    let wf = Workflow::open(&project, Some(user))
        .with_context(|| format!("opening the workflow as {user}"))?;
    if let Some(why) = wf.read_only() {
        bail!(why);
    }
    Ok((project, wf))
}

/// Prints an event as one JSON line (for scripts) or a short confirmation; when stdout
/// fails, the error says the event was written all the same.
pub fn print_event(e: &regseg_workflow::Event, json: bool) -> anyhow::Result<()> {
    let printed = if json {
        outln!("{}", serde_json::to_string(e)?)
    } else {
        outln!("ok: {} {} (clock {})", e.id(), e.kind.name(), e.clock)
    };
    printed.map_err(|err| {
        err.after(format!(
            "{} {} was written and counts (clock {})",
            e.id(),
            e.kind.name(),
            e.clock
        ))
    })?;
    Ok(())
}
