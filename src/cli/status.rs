//! `regseg status`: progress by state, split and category.

use std::path::PathBuf;

use crate::core::project::Project;
use crate::core::sample_state::SampleState;
use crate::core::status;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The project folder.
    pub project: PathBuf,
    /// Print the counts as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let project = Project::open(&args.project)?;
    let samples = project.samples();
    // No event kinds exist yet (the workflow engine folds them), so nothing has left
    // the first state.
    let states = vec![SampleState::Unannotated; samples.len()];
    let categories: Vec<_> = samples.iter().map(|s| s.suggested_category).collect();
    let counts = status::count(samples, &states, &categories);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&counts)?);
    } else {
        println!(
            "Project {} ({})",
            project.file.name,
            project.root().display()
        );
        print!("{}", counts.to_text());
    }
    Ok(())
}
