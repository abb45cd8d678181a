//! `regseg import talk2car`: Talk2Car and RNR command files into a new project.

use std::path::PathBuf;

use regseg_workflow::import_report::ImportReport;
use regseg_workflow::new_project::{ImportRequest, MaskLanding as Landing, import_project};
use regseg_workflow::talk2car_import::ImageFolders;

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

/// The request `regseg import talk2car` makes of the core: the first roster member is
/// `--user`, else `$USER`, else `maintainer`.
pub fn request(a: &Talk2carArgs) -> ImportRequest {
    let user = a
        .user
        .clone()
        .or_else(|| std::env::var("USER").ok())
        .filter(|u| !u.trim().is_empty())
        .unwrap_or_else(|| "maintainer".into());
    let folders = ImageFolders {
        main: a.images.clone(),
        regseg_test: a.regseg_test_images.clone(),
    };
    let mut req = ImportRequest::new(a.commands.clone(), folders, a.out.clone(), &user);
    req.name = a.name.clone();
    req.copy_images = a.copy_images;
    req.masks = a.masks.map(|m| match m {
        MaskLanding::Accepted => Landing::Accepted,
        MaskLanding::InReview => Landing::InReview,
    });
    req
}

fn run_talk2car(a: &Talk2carArgs) -> anyhow::Result<()> {
    let print = |report: &ImportReport| -> anyhow::Result<()> {
        if a.json {
            outln!("{}", serde_json::to_string_pretty(report)?)?;
        } else {
            out!("{}", report.to_text(20))?;
        }
        Ok(())
    };
    let imported = match import_project(&request(a)) {
        Ok(imported) => imported,
        Err(failed) => {
            if let Some(report) = &failed.report {
                print(report)?;
            }
            return Err(failed.error);
        }
    };
    print(&imported.report)?;
    if !a.json {
        outln!(
            "Project written to {} ({} samples; full report in {}).",
            imported.project.root().display(),
            imported.project.samples().len(),
            imported.report_path.display()
        )?;
    }
    Ok(())
}
