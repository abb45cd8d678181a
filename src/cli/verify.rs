//! `regseg verify`: hash chains, sequences, referenced masks. Exit code 1 on any break (2
//! when the project cannot be read).

use std::path::PathBuf;

use regseg_core::project::Project;
use regseg_workflow::verify::verify;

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
        return Err(super::Ending::Found(format!(
            "{} break(s) found in {}",
            report.breaks.len(),
            project.root().display()
        ))
        .into());
    }
    Ok(())
}
