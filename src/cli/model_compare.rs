//! `regseg model compare --project P [--split val] [--runs DIR] [--json]`: every model the
//! project can use (the shipped one, its `models/`, its training runs' best models) on the
//! same accepted samples, PGM and IoU overall and per action category. Exit 1 when a
//! model could not be evaluated (its row says why).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use serde::Serialize;

use regseg_core::metrics::report::pct;
use regseg_core::project::Project;
use regseg_core::sample::Split;
use regseg_model::compare::{self, Compared};
use regseg_model::train::data::DataSource;

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The project: its accepted samples of --split are the test.
    #[arg(long)]
    pub project: PathBuf,
    #[arg(long, default_value = "val")]
    pub split: String,
    /// Where the project's training runs are (default: the data home's runs/<project>).
    #[arg(long)]
    pub runs: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct CompareJson<'a> {
    project: String,
    split: &'a str,
    samples: usize,
    /// The index in `models` of the highest PGM.
    best: Option<usize>,
    models: &'a [Compared],
}

pub fn run(a: &CompareArgs) -> anyhow::Result<()> {
    let split = Split::parse(&a.split).with_context(|| {
        format!(
            "--split {:?}: one of train, val, test, regseg_test",
            a.split
        )
    })?;
    let project = Project::open(&a.project)?;
    let runs = match &a.runs {
        Some(r) => r.clone(),
        None => compare::project_runs(
            &regseg_core::data_home::data_home()?.join("runs"),
            &project.file.name,
        ),
    };
    let source = DataSource::Project {
        dir: a.project.clone(),
    };
    let samples = super::data_common::load_data(&source, a.json)?.split(split, None);
    if samples.is_empty() {
        anyhow::bail!(
            "{} has no accepted {split} samples with a mask",
            a.project.display()
        );
    }
    let candidates = compare::available(&a.project, Some(&runs));
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let rows = compare::compare(
        &candidates,
        &samples,
        device,
        Arc::new(AtomicBool::new(false)),
        &mut |_, _, _, _| {},
    )?;
    let best = compare::best(&rows);
    if a.json {
        let j = CompareJson {
            project: a.project.display().to_string(),
            split: split.as_str(),
            samples: samples.len(),
            best,
            models: &rows,
        };
        outln!("{}", serde_json::to_string_pretty(&j)?)?;
    } else {
        print_table(&a.project, &rows, best, split, samples.len())?;
    }
    let failed: Vec<String> = rows
        .iter()
        .filter_map(|r| r.error.clone())
        .collect::<Vec<_>>();
    if !failed.is_empty() {
        return Err(super::Ending::Found(format!(
            "{} model(s) could not be evaluated: {}",
            failed.len(),
            failed.join("; ")
        ))
        .into());
    }
    Ok(())
}

/// A path in the project relative to it, others whole.
fn shown(project: &Path, p: &Path) -> String {
    match p.strip_prefix(project) {
        Ok(r) => r.display().to_string(),
        Err(_) => std::fs::canonicalize(p)
            .unwrap_or_else(|_| p.to_path_buf())
            .display()
            .to_string(),
    }
}

fn print_table(
    project: &Path,
    rows: &[Compared],
    best: Option<usize>,
    split: Split,
    samples: usize,
) -> anyhow::Result<()> {
    outln!("{samples} accepted {split} samples")?;
    outln!(
        "{:<3} {:>7} {:>7} {:>9}  model",
        "#",
        "PGM %",
        "IoU %",
        "train/val"
    )?;
    for (i, r) in rows.iter().enumerate() {
        let mark = if best == Some(i) { "*" } else { " " };
        let (pgm, iou) = r
            .report
            .as_ref()
            .map(|p| (pct(p.overall.pgm), pct(compare::iou(&p.overall))))
            .unwrap_or(("-".into(), "-".into()));
        outln!(
            "{:<3} {pgm:>7} {iou:>7} {:>9}  {} ({}): {}",
            format!("{}{mark}", i + 1),
            format!("{}/{}", r.trained_on_compared, r.validated_on_compared),
            shown(project, &r.candidate.path),
            r.candidate.found,
            r.error.as_deref().unwrap_or(&r.trained_on)
        )?;
    }
    outln!(
        "(* best PGM; train/val: how many of these samples the model trained on / chose its \
         best epoch on)"
    )?;
    let Some(first) = rows.iter().find_map(|r| r.report.as_ref()) else {
        return Ok(());
    };
    outln!("\nPGM / IoU per action category (%)")?;
    let mut head = format!("{:<16} {:>7}", "category", "samples");
    for i in 0..rows.len() {
        head.push_str(&format!(" {:>13}", format!("#{}", i + 1)));
    }
    outln!("{head}")?;
    for (c, cat) in first.by_category.iter().enumerate() {
        let mut line = format!("{:<16} {:>7}", cat.label, cat.scores.samples);
        for r in rows {
            let cell = r
                .report
                .as_ref()
                .and_then(|p| p.by_category.get(c))
                .map(|s| format!("{} / {}", pct(s.scores.pgm), pct(compare::iou(&s.scores))))
                .unwrap_or_else(|| "-".into());
            line.push_str(&format!(" {cell:>13}"));
        }
        outln!("{line}")?;
    }
    Ok(())
}
