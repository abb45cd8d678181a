//! `regseg history`: every event about one sample, in the total order.

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::anyhow;

use regseg_core::project::{Project, Role};
use regseg_workflow::{EventKind, Revision, Verdict, Workflow};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// The sample's token.
    pub sample: String,
    /// Who looks: a maintainer sees every event (gold marks, traps, attempts and trap
    /// votes included); anyone else, or nobody named, sees none of those.
    #[arg(long)]
    pub user: Option<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let project = Project::open(&a.project)?;
    let sample = project
        .sample(&a.sample)
        .ok_or_else(|| anyhow!("no sample {:?} in {}", a.sample, project.root().display()))?;
    let wf = Workflow::open(&project, None)?;
    let sees_all = a
        .user
        .as_deref()
        .is_some_and(|u| wf.true_state().has_role(u, Role::Maintainer));
    let (all, state_seen) = if sees_all {
        (wf.events().iter().collect(), wf.true_state())
    } else {
        (wf.visible_events(), wf.state())
    };
    let events: Vec<_> = all
        .into_iter()
        .filter(|e| e.kind.sample() == Some(a.sample.as_str()))
        .collect();
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&events)?)?;
        return Ok(());
    }
    let state = state_seen.state_of(&a.sample);
    outln!("{}: {} — {}", sample.token, state.id(), sample.command)?;
    // Votes cast on a revision that lost a race (merged copies): vote event -> that
    // revision, so they read as votes on it, not on the counted revision of that number.
    let on_conflict: HashMap<&str, &Revision> = state_seen
        .sample(&a.sample)
        .map(|flow| {
            flow.conflicts
                .iter()
                .flat_map(|c| c.late_votes.iter().map(move |v| (v.event.as_str(), c)))
                .collect()
        })
        .unwrap_or_default();
    for e in events {
        let what = match &e.kind {
            EventKind::Submit {
                revision,
                mask,
                reply,
                ..
            } => {
                let mut line = format!(
                    "submitted revision {revision} (mask {})",
                    mask.get(..12).unwrap_or(mask)
                );
                if !reply.is_empty() {
                    line += &format!(", replying: {reply}");
                }
                line
            }
            EventKind::Vote {
                revision,
                verdict,
                comment,
                pins,
                scribbles,
                ..
            } => {
                let judged = match on_conflict.get(e.id().as_str()) {
                    Some(c) => format!(
                        "the other revision {revision} ({}'s, mask {}, which lost the race; \
                         not counted for the revision in review)",
                        c.author,
                        c.mask.get(..12).unwrap_or(&c.mask)
                    ),
                    None => format!("revision {revision}"),
                };
                match verdict {
                    Verdict::Accept => format!("accepted {judged}"),
                    Verdict::SendBack if scribbles.is_empty() => format!(
                        "sent back {judged}: {comment} ({})",
                        counted(pins.len(), "pin")
                    ),
                    Verdict::SendBack => format!(
                        "sent back {judged}: {comment} ({}, {})",
                        counted(pins.len(), "pin"),
                        counted(scribbles.len(), "scribble")
                    ),
                }
            }
            EventKind::Category {
                category, previous, ..
            } => format!("category {previous} -> {category}"),
            EventKind::Reopen { reason, .. } => format!("reopened: {reason}"),
            EventKind::Comment { text, .. } => format!("commented: {text}"),
            EventKind::Gold { mask: Some(m), .. } => {
                format!("marked gold (mask {})", m.get(..12).unwrap_or(m))
            }
            EventKind::Gold { mask: None, .. } => "unmarked as gold".into(),
            EventKind::Trap { name, kinds, .. } => {
                format!("made trap {name} ({})", kinds.join(", "))
            }
            EventKind::Roster { .. }
            | EventKind::Settings { .. }
            | EventKind::Key { .. }
            | EventKind::Assign { .. } => {
                continue;
            }
        };
        let refused = state_seen
            .ignored
            .iter()
            .find(|i| i.event == e.id())
            .map(|i| format!("  [not counted: {}]", i.reason))
            .unwrap_or_default();
        outln!("  {}  {:<12} {what}{refused}", e.time, e.user)?;
    }
    if let Some(flow) = state_seen.sample(&a.sample) {
        for c in &flow.conflicts {
            // Named by its mask: two copies of a log can both have an `ann#8`.
            outln!(
                "  conflict: revision {} by {} (mask {}, event {}) lost the race and is kept (adopt it: regseg submit --adopt {})",
                c.number,
                c.author,
                c.mask,
                c.event,
                c.mask
            )?;
        }
        for rev in &flow.revisions {
            for v in &rev.late_votes {
                outln!(
                    "  late vote on revision {} by {} (not counted)",
                    rev.number,
                    v.user
                )?;
            }
            for v in &rev.other_mask_votes {
                let at = v
                    .vote
                    .event
                    .split_once('#')
                    .and_then(|(u, s)| wf.line_of(u, s.parse().ok()?))
                    .map(|(f, l)| format!(" at {}: line {l}", f.display()))
                    .unwrap_or_default();
                outln!(
                    "  conflict: {} voted on revision {} with mask {}, but the counted revision {} is mask {} (not counted{at})",
                    v.vote.user,
                    rev.number,
                    v.mask,
                    rev.number,
                    rev.mask
                )?;
            }
        }
    }
    if let Some(hint) = wf.integrity_hint() {
        outln!("warning: {hint}")?;
    }
    if let Some(note) = wf.signing_note() {
        outln!("note: {note}")?;
    }
    Ok(())
}

/// "1 pin", "2 pins".
fn counted(n: usize, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}
