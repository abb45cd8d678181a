//! `regseg export`: what the team accepted, as the RNR release layout, RefCOCO-style COCO
//! JSON, or PNGs with a CSV index (`core::export`); `--verify DIR` checks an export
//! against its manifest (exit code 1 unless complete, 2 on an error).

use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

use regseg_core::sample::Split;
use regseg_workflow::export::{
    self, ExportOptions, Format, ImageMode, Include, IndexMode, OnMissingImage, Progress, Stage,
};

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("mode").required(true).args(["project", "verify"])))]
pub struct Args {
    /// The project folder.
    pub project: Option<PathBuf>,
    /// The export folder: must not exist, be empty, or hold a previous export of the same
    /// project (which is then replaced as a whole).
    #[arg(long, required_unless_present = "verify", conflicts_with = "verify")]
    pub out: Option<PathBuf>,
    /// Formats, comma-separated; several share one folder (and its `imgs/`).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        required_unless_present = "verify"
    )]
    pub format: Vec<FormatArg>,
    /// Splits to export, comma-separated (train, val, test, regseg_test); default: every
    /// split the formats hold (the RNR layout has no place for Talk2Car's test split).
    #[arg(long, value_delimiter = ',', value_parser = parse_split)]
    pub splits: Vec<Split>,
    /// `accepted`: accepted samples, their accepted revision; `all-latest`: every sample
    /// with a revision, its latest one.
    #[arg(long, value_enum, default_value = "accepted")]
    pub include: IncludeArg,
    /// Copy images into `imgs/`, link them there, or leave them out.
    #[arg(long, value_enum, default_value = "copy")]
    pub images: ImagesArg,
    /// A selected sample whose image is missing: stop (nothing written), or leave it out.
    #[arg(long, value_enum, default_value = "fail")]
    pub on_missing_image: MissingArg,
    /// RNR indices: `dense` (0..n per split, as the reference loader needs; release
    /// indices kept where they allow it) or `keep` (release indices, gaps and all).
    #[arg(long, value_enum, default_value = "dense")]
    pub indices: IndicesArg,
    /// Check the export in DIR against its manifest instead of exporting.
    #[arg(long, value_name = "DIR")]
    pub verify: Option<PathBuf>,
    /// Print the report as JSON (and no progress bar).
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FormatArg {
    Rnr,
    Refcoco,
    Png,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IncludeArg {
    Accepted,
    AllLatest,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImagesArg {
    Copy,
    Link,
    None,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissingArg {
    Fail,
    Skip,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IndicesArg {
    Dense,
    Keep,
}

fn parse_split(s: &str) -> Result<Split, String> {
    Split::parse(s).ok_or_else(|| {
        format!(
            "unknown split {s:?}; expected one of {}",
            Split::ALL.map(|s| s.as_str()).join(", ")
        )
    })
}

impl Args {
    fn options(&self) -> ExportOptions {
        ExportOptions {
            formats: self
                .format
                .iter()
                .map(|f| match f {
                    FormatArg::Rnr => Format::Rnr,
                    FormatArg::Refcoco => Format::Refcoco,
                    FormatArg::Png => Format::Png,
                })
                .collect(),
            splits: (!self.splits.is_empty())
                .then(|| self.splits.iter().copied().collect::<BTreeSet<_>>()),
            include: match self.include {
                IncludeArg::Accepted => Include::Accepted,
                IncludeArg::AllLatest => Include::AllLatest,
            },
            images: match self.images {
                ImagesArg::Copy => ImageMode::Copy,
                ImagesArg::Link => ImageMode::Link,
                ImagesArg::None => ImageMode::None,
            },
            on_missing_image: match self.on_missing_image {
                MissingArg::Fail => OnMissingImage::Fail,
                MissingArg::Skip => OnMissingImage::Skip,
            },
            indices: match self.indices {
                IndicesArg::Dense => IndexMode::Dense,
                IndicesArg::Keep => IndexMode::Keep,
            },
        }
    }
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    if let Some(dir) = &a.verify {
        return run_verify(dir, a.json);
    }
    let (Some(project_dir), Some(out)) = (&a.project, &a.out) else {
        bail!("give a PROJECT and --out DIR, or --verify DIR");
    };
    let opts = a.options();
    let progress = Progress::new();
    let cancel = AtomicBool::new(false);
    let finished = AtomicBool::new(false);
    let started = Instant::now();
    let show_bar = !a.json && std::io::stderr().is_terminal();
    let result = std::thread::scope(|scope| {
        if show_bar {
            scope.spawn(|| draw_progress(&progress, &finished));
        }
        let r = export::export_project(project_dir, out, &opts, &progress, &cancel);
        finished.store(true, Ordering::Relaxed);
        r
    });
    let report = result.with_context(|| format!("exporting to {}", out.display()))?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", report.to_text())?;
        outln!("Done in {:.1} s.", started.elapsed().as_secs_f64())?;
    }
    Ok(())
}

fn draw_progress(progress: &Progress, finished: &AtomicBool) {
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>10} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    while !finished.load(Ordering::Relaxed) {
        bar.set_length(progress.total() as u64);
        bar.set_position(progress.done() as u64);
        bar.set_message(match progress.stage() {
            Stage::Selecting => "selecting",
            Stage::Writing => "writing",
            Stage::Finishing => "finishing",
            Stage::Done => "done",
        });
        std::thread::sleep(Duration::from_millis(100));
    }
    bar.finish_and_clear();
}

fn run_verify(dir: &std::path::Path, json: bool) -> anyhow::Result<()> {
    use export::verify::VerifyStatus;
    let report = export::verify::verify(dir);
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", report.to_text())?;
    }
    let why = format!("{}: {}", dir.display(), report.message);
    match report.status {
        VerifyStatus::Complete => Ok(()),
        // What `--verify` checks for: files missing, changed or added, or no manifest.
        VerifyStatus::Damaged | VerifyStatus::Incomplete => Err(super::Ending::Found(why).into()),
        // No export to check.
        VerifyStatus::Missing | VerifyStatus::NotAnExport => bail!(why),
    }
}
