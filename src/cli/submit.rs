//! `regseg submit`: a mask as the next revision of a sample.

use std::path::PathBuf;

use anyhow::{Context, anyhow};

use regseg_core::category::Category;
use regseg_core::mask_png;
use regseg_workflow::Source;

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who submits (an annotator on the roster).
    #[arg(long)]
    pub user: String,
    /// The sample's token.
    #[arg(long)]
    pub sample: String,
    /// The mask PNG (image-sized; any value > 0 is foreground).
    #[arg(long, required_unless_present = "adopt")]
    pub mask: Option<PathBuf>,
    /// Instead of a mask file: adopt a conflicting revision, named by its mask's SHA-256
    /// (or a unique prefix of 8+ hex digits), as `regseg history` shows it.
    #[arg(long, conflicts_with = "mask")]
    pub adopt: Option<String>,
    /// The category (default: the sample's current one).
    #[arg(long, value_parser = parse_category)]
    pub category: Option<Category>,
    /// Seconds spent on it.
    #[arg(long, default_value_t = 0.0)]
    pub time_spent: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn parse_category(s: &str) -> Result<Category, String> {
    Category::parse(s).ok_or_else(|| {
        let ids: Vec<&str> = Category::ALL.iter().map(|c| c.id()).collect();
        format!("unknown category {s:?}; one of {}", ids.join(", "))
    })
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (project, mut wf) = open_for_writing(&a.project, &a.user)?;
    let sample = project
        .sample(&a.sample)
        .ok_or_else(|| anyhow!("no sample {:?} in {}", a.sample, project.root().display()))?;
    if let Some(event) = &a.adopt {
        let e = wf.adopt_conflict(&a.sample, event)?;
        return print_event(&e, a.json);
    }
    let path = a
        .mask
        .as_ref()
        .ok_or_else(|| anyhow!("--mask or --adopt is required"))?;
    let mask = match sample.image_size {
        Some([w, h]) => mask_png::read_png_file_expecting(path, w, h),
        None => mask_png::read_png_file(path),
    }
    .with_context(|| format!("reading the mask for sample {}", a.sample))?;
    let category = match a.category {
        Some(c) => c,
        None => wf
            .category_of(&a.sample)
            .unwrap_or(sample.suggested_category),
    };
    let e = wf.submit(&a.sample, &mask, category, Source::Manual, a.time_spent)?;
    print_event(&e, a.json)
}
