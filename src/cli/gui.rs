//! `regseg gui` (and plain `regseg`): opens the app window.

use std::path::PathBuf;

use anyhow::Context;

use regseg_app::RegsegApp;
use regseg_app::prefs::Prefs;
use regseg_core::project::Project;
use regseg_workflow::sample_project;

#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Project folder; default: a working copy of the sample project.
    pub project: Option<PathBuf>,
    /// Who is working (a roster member); default: who last worked on this project here,
    /// else $USER if on the roster, else on the sample project `ana` (an annotator).
    #[arg(long)]
    pub user: Option<String>,
    /// The view to open in (default: Review for a reviewer who does not annotate,
    /// else Annotate).
    #[arg(long, value_enum)]
    pub view: Option<View>,
    /// The sample to open on (its command token).
    #[arg(long, value_name = "TOKEN")]
    pub sample: Option<String>,
}

/// The views the app opens in.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    #[default]
    Annotate,
    Review,
    Dashboard,
}

impl From<View> for regseg_app::View {
    fn from(v: View) -> Self {
        match v {
            View::Annotate => regseg_app::View::Annotate,
            View::Review => regseg_app::View::Review,
            View::Dashboard => regseg_app::View::Dashboard,
        }
    }
}

/// The project to open: the one named, else the last one opened here (if it still opens),
/// else the sample project's working copy.
pub fn resolve_project(args: &Args, prefs: &Prefs) -> anyhow::Result<PathBuf> {
    let last = prefs
        .last_project
        .clone()
        .filter(|p| Project::open(p).is_ok());
    match args.project.clone().or(last) {
        Some(p) => Ok(p),
        None => {
            let dest = regseg_core::data_home::data_home()?.join("sample-project");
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
    let prefs_path = Prefs::path()?;
    let (prefs, warning) = Prefs::load(&prefs_path);
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    let root = resolve_project(args, &prefs)?;
    let project = Project::open(&root)?;
    let login = std::env::var("USER").ok();
    let user = sample_project::user_to_open_as(
        &project,
        args.user.as_deref(),
        prefs.user_for(&root),
        login.as_deref(),
    );
    let sample = args.sample.clone();
    let view = args.view;
    let title = format!("regseg — {}", project.file.name);
    regseg_app::memory::tune_c_allocator();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1440.0, 900.0])
            .with_title(title.clone()),
        wgpu_options: regseg_app::memory::wgpu_options(),
        ..Default::default()
    };
    eframe::run_native(
        &title,
        options,
        Box::new(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, user);
            app.remember_in(prefs_path);
            if let Some(view) = view {
                app.set_view(view.into());
            }
            if let Some(token) = &sample {
                app.open_sample(token);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not be opened: {e}"))
}
