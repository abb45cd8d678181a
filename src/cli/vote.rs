//! `regseg vote`: accept or send back a revision.

use std::path::PathBuf;

use anyhow::anyhow;

use crate::core::workflow::{Pin, Verdict};

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who votes (a reviewer on the roster).
    #[arg(long)]
    pub user: String,
    #[arg(long)]
    pub sample: String,
    /// The revision voted on (default: the latest).
    #[arg(long)]
    pub revision: Option<u32>,
    #[arg(
        long,
        conflicts_with = "send_back",
        required_unless_present = "send_back"
    )]
    pub accept: bool,
    #[arg(long)]
    pub send_back: bool,
    /// What to fix (required with --send-back).
    #[arg(long, default_value = "")]
    pub comment: String,
    /// A point on the image showing the problem, `X,Y` in pixels; repeatable.
    #[arg(long, value_parser = parse_pin)]
    pub pin: Vec<Pin>,
    #[arg(long)]
    pub json: bool,
}

fn parse_pin(s: &str) -> Result<Pin, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got {s:?}"))?;
    let n = |v: &str| v.trim().parse::<f32>().map_err(|e| format!("{v:?}: {e}"));
    Ok(Pin { x: n(x)?, y: n(y)? })
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (_project, mut wf) = open_for_writing(&a.project, &a.user)?;
    let revision = match a.revision {
        Some(r) => r,
        None => wf
            .state()
            .sample(&a.sample)
            .and_then(|f| f.latest())
            .map(|r| r.number)
            .ok_or_else(|| anyhow!("sample {} has no revision to vote on", a.sample))?,
    };
    let verdict = if a.accept {
        Verdict::Accept
    } else {
        Verdict::SendBack
    };
    let e = wf.vote(&a.sample, revision, verdict, &a.comment, a.pin.clone())?;
    print_event(&e, a.json)
}
