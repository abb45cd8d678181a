//! `regseg import talk2car`: Talk2Car and RNR command files into a new project.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::core::atomic_file::write_atomic;
use crate::core::project::{Member, Project, ProjectFile, Role, SCHEMA_VERSION, Settings};
use crate::core::rnr_masks::{IMPORT_USER, import_masks};
use crate::core::talk2car_import::{ImageFolders, import_files};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub source: Source,
}

#[derive(clap::Subcommand, Debug)]
pub enum Source {
    /// Official Talk2Car `{split}_commands.json` and the RNR release files
    /// (`talk2car_w_rpn_no_duplicates.json`, `talk2car_test.json`).
    Talk2car(Talk2carArgs),
}

#[derive(clap::Args, Debug)]
pub struct Talk2carArgs {
    /// Command files; the kind of each is recognised from its content.
    #[arg(long, num_args = 1.., required = true)]
    pub commands: Vec<PathBuf>,
    /// Folder of the images the command files name (`imgs/` of the release).
    #[arg(long)]
    pub images: PathBuf,
    /// Separate folder for Test-RegSeg images (their `img_test_*` names are not Talk2Car's
    /// test images); defaults to --images.
    #[arg(long)]
    pub regseg_test_images: Option<PathBuf>,
    /// The new project folder (must not exist or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// The first roster member, with every role (default: $USER).
    #[arg(long)]
    pub user: Option<String>,
    /// Project name (default: the folder's name).
    #[arg(long)]
    pub name: Option<String>,
    /// Copy the images into `<out>/images/` so the project folder is self-contained.
    #[arg(long)]
    pub copy_images: bool,
    /// Also import the release's masks (`gt_img_ann_{split}_{idx}.png` beside the RNR JSON
    /// files, or in their `masks/` or `val_masks_new/` folder) as revisions by the `import`
    /// user, landing `accepted` or `in-review`.
    #[arg(long, value_enum)]
    pub masks: Option<MaskLanding>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskLanding {
    Accepted,
    InReview,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    match &args.source {
        Source::Talk2car(a) => run_talk2car(a),
    }
}

/// Stores `dir` relative to the project when it lies inside it, so the project can move.
fn image_root_for(project: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (project, dir) = (abs(project), abs(dir));
    match dir.strip_prefix(&project) {
        Ok(rel) if rel.as_os_str().is_empty() => ".".into(),
        Ok(rel) => rel.display().to_string(),
        Err(_) => dir.display().to_string(),
    }
}

fn run_talk2car(a: &Talk2carArgs) -> anyhow::Result<()> {
    let folders = ImageFolders {
        main: a.images.clone(),
        regseg_test: a.regseg_test_images.clone(),
    };
    let mut outcome = import_files(&a.commands, &folders);
    let print = |report: &crate::core::import_report::ImportReport| -> anyhow::Result<()> {
        if a.json {
            println!("{}", serde_json::to_string_pretty(report)?);
        } else {
            print!("{}", report.to_text(20));
        }
        Ok(())
    };
    if outcome.samples.is_empty() {
        print(&outcome.report)?;
        bail!("nothing to import: no file gave a usable record; no project was created");
    }
    let user = a
        .user
        .clone()
        .or_else(|| std::env::var("USER").ok())
        .filter(|u| !u.trim().is_empty())
        .unwrap_or_else(|| "maintainer".into());
    let mut image_roots = BTreeMap::new();
    if a.copy_images {
        image_roots.insert("main".to_string(), "images".to_string());
        if a.regseg_test_images.is_some() {
            image_roots.insert("regseg_test".into(), "images-regseg-test".into());
        }
    } else {
        image_roots.insert("main".to_string(), image_root_for(&a.out, &a.images));
        if let Some(dir) = &a.regseg_test_images {
            image_roots.insert("regseg_test".into(), image_root_for(&a.out, dir));
        }
    }
    let name = a.name.clone().unwrap_or_else(|| {
        a.out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "project".into())
    });
    let file = ProjectFile {
        schema_version: SCHEMA_VERSION,
        name,
        created: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        settings: Settings::default(),
        roster: {
            let mut roster = vec![Member {
                name: user,
                roles: vec![Role::Annotator, Role::Reviewer, Role::Maintainer],
            }];
            if a.masks.is_some() {
                roster.push(Member {
                    name: IMPORT_USER.into(),
                    roles: vec![Role::Annotator, Role::Maintainer],
                });
            }
            roster
        },
        image_roots,
    };
    let project = Project::create(&a.out, file, &outcome.samples)
        .with_context(|| format!("creating the project in {}", a.out.display()))?;
    if a.copy_images {
        folders.copy_into(&project)?;
    }
    if let Some(landing) = a.masks {
        let dirs: Vec<std::path::PathBuf> = outcome
            .report
            .files
            .iter()
            .filter(|f| f.kind.starts_with("rnr"))
            .filter_map(|f| Path::new(&f.file).parent().map(Path::to_path_buf))
            .collect();
        outcome.report.masks = Some(import_masks(
            &project,
            &dirs,
            landing == MaskLanding::Accepted,
        )?);
    }
    let report = &outcome.report;
    print(report)?;
    let report_path = project.root().join("samples/import-report.json");
    write_atomic(&report_path, &serde_json::to_vec_pretty(report)?)
        .with_context(|| format!("writing {}", report_path.display()))?;
    if !a.json {
        println!(
            "Project written to {} ({} samples; full report in {}).",
            project.root().display(),
            project.samples().len(),
            report_path.display()
        );
    }
    Ok(())
}
