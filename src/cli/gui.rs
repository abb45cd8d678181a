//! `regseg gui` (and plain `regseg`): opens the app window.

use std::path::PathBuf;

use anyhow::Context;

use crate::app::RegsegApp;
use crate::core::project::Project;
use crate::core::sample_project;

#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Project folder; default: a working copy of the sample project.
    pub project: Option<PathBuf>,
    /// Who is working (a roster member); default: $USER.
    #[arg(long)]
    pub user: Option<String>,
}

/// The project to open: the one named, or the sample project's working copy.
pub fn resolve_project(args: &Args) -> anyhow::Result<PathBuf> {
    match &args.project {
        Some(p) => Ok(p.clone()),
        None => {
            let dest = sample_project::data_home().join("sample-project");
            sample_project::ensure_working_copy(&sample_project::bundled_dir(), &dest).with_context(
                || {
                    format!(
                        "preparing the sample project's working copy in {}",
                        dest.display()
                    )
                },
            )
        }
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let root = resolve_project(args)?;
    let project = Project::open(&root)?;
    let user = args
        .user
        .clone()
        .or_else(|| std::env::var("USER").ok())
        .unwrap_or_else(|| "annotator".into());
    let title = format!("regseg — {}", project.file.name);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1440.0, 900.0])
            .with_title(title.clone()),
        ..Default::default()
    };
    eframe::run_native(
        &title,
        options,
        Box::new(move |cc| Ok(Box::new(RegsegApp::new(&cc.egui_ctx, project, user)))),
    )
    .map_err(|e| anyhow::anyhow!("the window could not be opened: {e}"))
}
