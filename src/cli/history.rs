//! `regseg history`: every event about one sample, in the total order.

use std::path::PathBuf;

use anyhow::anyhow;

use crate::core::project::Project;
use crate::core::workflow::{EventKind, Verdict, Workflow};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// The sample's token.
    pub sample: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let project = Project::open(&a.project)?;
    let sample = project
        .sample(&a.sample)
        .ok_or_else(|| anyhow!("no sample {:?} in {}", a.sample, project.root().display()))?;
    let wf = Workflow::open(&project, None)?;
    let events: Vec<_> = wf
        .events()
        .iter()
        .filter(|e| e.kind.sample() == Some(a.sample.as_str()))
        .collect();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&events)?);
        return Ok(());
    }
    let state = wf.state().state_of(&a.sample);
    println!("{}: {:?} — {}", sample.token, state, sample.command);
    for e in events {
        let what = match &e.kind {
            EventKind::Submit { revision, mask, .. } => format!(
                "submitted revision {revision} (mask {})",
                mask.get(..12).unwrap_or(mask)
            ),
            EventKind::Vote {
                revision,
                verdict,
                comment,
                pins,
                scribbles,
                ..
            } => match verdict {
                Verdict::Accept => format!("accepted revision {revision}"),
                Verdict::SendBack if scribbles.is_empty() => format!(
                    "sent back revision {revision}: {comment} ({} pins)",
                    pins.len()
                ),
                Verdict::SendBack => format!(
                    "sent back revision {revision}: {comment} ({} pins, {} scribbles)",
                    pins.len(),
                    scribbles.len()
                ),
            },
            EventKind::Category {
                category, previous, ..
            } => format!("category {previous} -> {category}"),
            EventKind::Reopen { reason, .. } => format!("reopened: {reason}"),
            EventKind::Comment { text, .. } => format!("commented: {text}"),
            EventKind::Roster { .. } | EventKind::Settings { .. } => continue,
        };
        println!("  {}  {:<12} {what}", e.time, e.user);
    }
    if let Some(flow) = wf.state().sample(&a.sample) {
        for c in &flow.conflicts {
            println!(
                "  conflict: revision {} by {} ({}) lost the race and is kept (adopt it: regseg submit --adopt {})",
                c.number, c.author, c.event, c.event
            );
        }
        for rev in &flow.revisions {
            for v in &rev.late_votes {
                println!(
                    "  late vote on revision {} by {} (not counted)",
                    rev.number, v.user
                );
            }
        }
    }
    Ok(())
}
