//! `regseg reopen`: a maintainer sends an accepted sample back, with a reason.

use std::path::PathBuf;

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who reopens (a maintainer).
    #[arg(long)]
    pub user: String,
    #[arg(long)]
    pub sample: String,
    #[arg(long)]
    pub reason: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (_project, mut wf) = open_for_writing(&a.project, &a.user)?;
    let e = wf.reopen(&a.sample, &a.reason)?;
    print_event(&e, a.json)
}
