//! `regseg verify`: hash chains, sequences, referenced masks. Exit code 1 on any break.

use std::path::PathBuf;

use anyhow::bail;

use crate::core::project::Project;
use crate::core::workflow::verify::verify;

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let project = Project::open(&a.project)?;
    let report = verify(&project);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", report.to_text())?;
    }
    if !report.is_clean() {
        bail!(
            "{} break(s) found in {}",
            report.breaks.len(),
            project.root().display()
        );
    }
    Ok(())
}
