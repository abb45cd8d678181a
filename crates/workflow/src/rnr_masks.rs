//! Existing Talk2Car-RegSeg masks (`gt_img_ann_{split}_{idx}.png` beside the RNR JSON files)
//! brought in as revisions by the `import` user.

use std::path::{Path, PathBuf};

pub use crate::import_report::MaskImportReport;
use crate::import_report::Problem;
use crate::{Source, Workflow};
use regseg_core::mask_png;
use regseg_core::project::Project;
use regseg_core::sample::{Sample, Split};

/// The roster name that imported revisions are written under.
pub const IMPORT_USER: &str = "import";

/// The release's file name for a sample's mask.
pub fn mask_file_name(sample: &Sample) -> Option<String> {
    let idx = sample.rnr_index?;
    let split = match sample.split {
        Split::Train => "train",
        Split::Val => "val",
        Split::Test | Split::RegsegTest => "test",
    };
    Some(format!("gt_img_ann_{split}_{idx}.png"))
}

/// Looks for the mask in each folder and its `masks/` and `val_masks_new/` subfolders (the
/// latter is where the reference data loader, and `regseg export --format rnr`, keep them).
pub fn find_mask(dirs: &[PathBuf], sample: &Sample) -> Option<PathBuf> {
    let name = mask_file_name(sample)?;
    dirs.iter()
        .flat_map(|d| {
            [
                d.join(&name),
                d.join("masks").join(&name),
                d.join("val_masks_new").join(&name),
            ]
        })
        .find(|p| p.is_file())
}

/// Submits every found mask as a revision by [`IMPORT_USER`] (who must be on the roster
/// as annotator, and maintainer when `accepted`), pre-accepted or left in review.
pub fn import_masks(
    project: &Project,
    dirs: &[PathBuf],
    accepted: bool,
) -> anyhow::Result<MaskImportReport> {
    let mut wf = Workflow::open(project, Some(IMPORT_USER))?;
    if let Some(why) = wf.read_only() {
        anyhow::bail!(why);
    }
    let mut report = MaskImportReport::default();
    for sample in project.samples().iter().filter(|s| s.rnr_index.is_some()) {
        let Some(path) = find_mask(dirs, sample) else {
            report.missing += 1;
            continue;
        };
        let file = path.display().to_string();
        let problem = |message: String| Problem {
            file: file.clone(),
            record: Some(format!("sample {}", sample.token)),
            message,
        };
        let mask = match sample.image_size {
            Some([w, h]) => mask_png::read_png_file_expecting(&path, w, h),
            None => mask_png::read_png_file(&path),
        };
        let mask = match mask {
            Ok(m) => m,
            Err(e) => {
                report
                    .problems
                    .push(problem(format!("mask not imported: {e}")));
                continue;
            }
        };
        let hash = match project.masks().put(&mask) {
            Ok(h) => h,
            Err(e) => {
                report
                    .problems
                    .push(problem(format!("mask not stored: {e}")));
                continue;
            }
        };
        let category = wf
            .category_of(&sample.token)
            .unwrap_or(sample.suggested_category);
        let source = Source::Import {
            file: file_name(&path),
        };
        match wf.submit_stored(&sample.token, &hash, category, source, 0.0, accepted) {
            Ok(_) => report.imported += 1,
            Err(e) => report.problems.push(problem(format!("not submitted: {e}"))),
        }
    }
    Ok(report)
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
