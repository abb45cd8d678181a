//! What `regseg eval` does: a model over one split, the paper's tables (with its numbers
//! for val and Test-RegSeg), the two-command test, the worst samples, and on request the
//! command swap, the scripted annotator (`noc_study`) and the planner (`plan_study`); the
//! report as JSON and Markdown, written as `eval.json` and `eval.md` into `out`. Printing
//! and progress bars are the caller's, through [`EvalReporter`].

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::data::{DataSample, DataSource, Dataset};
use crate::eval::{self, EvalOptions, EvalResult};
use crate::eval_language;
use crate::model_file::Model;
use crate::noc_study::{self, NocReport};
use crate::plan_study::{self, PlanStudy};
use crate::preannotate::Preannotator;
use crate::torchscript::CodeConsent;
use regseg_core::metrics::{PaperSplit, ReportOptions};
use regseg_core::sample::Split;

/// One `regseg eval`.
#[derive(Clone, Debug)]
pub struct EvalCommand {
    /// A regseg model file, or a TorchScript module with its JSON beside it.
    pub model: PathBuf,
    pub source: DataSource,
    pub split: Split,
    /// IoU threshold; the model's when `None`.
    pub threshold: Option<f32>,
    /// Folder for `eval.json` and `eval.md` (created if missing).
    pub out: Option<PathBuf>,
    /// The first N samples of the split at most.
    pub max_samples: Option<usize>,
    pub batch: usize,
    /// Each command replaced by another of the same image.
    pub swap_commands: bool,
    /// Also the scripted annotator (NoC@90) and the region tools.
    pub noc: bool,
    /// Also the planner over each predicted map.
    pub plan: bool,
}

/// The stages that report progress, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalPhase {
    Evaluating,
    ScriptedAnnotator,
    Planning,
}

/// What the caller is told as the command goes.
pub trait EvalReporter {
    /// The data is loaded (what was left out is in `data`).
    fn data_loaded(&mut self, source: &DataSource, data: &Dataset);
    /// The consent to load the model, asked once, after the data is loaded.
    fn consent(&mut self, model: &Path) -> anyhow::Result<CodeConsent>;
    /// A stage over `samples` samples starts; `progress` follows, then `phase_finished`.
    fn phase_started(&mut self, phase: EvalPhase, samples: usize);
    fn progress(&mut self, done: usize);
    fn phase_finished(&mut self);
}

/// The report, as written.
#[derive(Clone, Debug)]
pub struct EvalFiles {
    /// `eval.json`.
    pub json: String,
    /// `eval.md`.
    pub markdown: String,
}

/// The samples the command evaluates, and how many were left out of the command swap
/// for want of another command on their image.
fn samples_of(
    cmd: &EvalCommand,
    data: &Dataset,
) -> anyhow::Result<(Vec<DataSample>, Option<usize>)> {
    let split = cmd.split;
    let samples = data.split(split, cmd.max_samples);
    if samples.is_empty() {
        bail!(
            "{} has no {split} samples with a mask{}",
            cmd.source.describe(),
            match cmd.source {
                DataSource::Project { .. } => " (accepted ones)",
                DataSource::Rnr { .. } => "",
            }
        );
    }
    if !cmd.swap_commands {
        return Ok((samples, None));
    }
    let groups = eval_language::same_image_groups(&samples)?;
    let (swapped, left_out) = eval_language::swap_commands(&samples, &groups);
    anyhow::ensure!(
        !swapped.is_empty(),
        "--swap-commands: no image of the split has two different commands"
    );
    Ok((swapped, Some(left_out)))
}

/// The model over the samples: its result and its name for the tables.
fn evaluate(
    cmd: &EvalCommand,
    samples: &[DataSample],
    device: tch::Device,
    consent: &CodeConsent,
    reporter: &mut dyn EvalReporter,
) -> anyhow::Result<(EvalResult, String)> {
    reporter.phase_started(EvalPhase::Evaluating, samples.len());
    let mut progress = |done: usize, _: usize| reporter.progress(done);
    let evaluated = if crate::torchscript::is_torchscript(&cmd.model) {
        let seg = crate::predict::open(&cmd.model, device, consent)?;
        let opts = EvalOptions {
            batch: cmd.batch,
            threshold: cmd.threshold.unwrap_or(seg.threshold() as f32),
            ..Default::default()
        };
        (
            eval::evaluate_segmenter(seg.as_ref(), samples, &opts, &mut progress)?,
            seg.describe(),
        )
    } else {
        let model = Model::load(&cmd.model, device)?;
        let c = model.net.config();
        let opts = EvalOptions {
            batch: cmd.batch,
            threshold: cmd.threshold.unwrap_or(c.threshold as f32),
            ..Default::default()
        };
        let name = format!("{} ({:?})", c.preset, c.arch);
        (
            eval::evaluate_model(&model, samples, &opts, &mut progress)?,
            name,
        )
    };
    reporter.phase_finished();
    Ok(evaluated)
}

/// The scripted annotator over the samples with the model's proposals.
fn noc(
    cmd: &EvalCommand,
    samples: &[DataSample],
    device: tch::Device,
    consent: &CodeConsent,
    reporter: &mut dyn EvalReporter,
) -> anyhow::Result<NocReport> {
    let mut pre = Preannotator::open(&cmd.model, device, consent)?;
    let threshold = cmd.threshold.unwrap_or(pre.threshold() as f32);
    reporter.phase_started(EvalPhase::ScriptedAnnotator, samples.len());
    let report = noc_study::run(
        &mut pre,
        samples,
        threshold,
        &regseg_core::scripted_annotator::Script::default(),
        &mut |done, _| reporter.progress(done),
    )?;
    reporter.phase_finished();
    Ok(report)
}

/// The planner over each sample's predicted map and its ground truth.
fn plan(
    cmd: &EvalCommand,
    samples: &[DataSample],
    device: tch::Device,
    consent: &CodeConsent,
    reporter: &mut dyn EvalReporter,
) -> anyhow::Result<PlanStudy> {
    let mut pre = Preannotator::open(&cmd.model, device, consent)?;
    let threshold = cmd.threshold.unwrap_or(pre.threshold() as f32);
    reporter.phase_started(EvalPhase::Planning, samples.len());
    let study = plan_study::run(&mut pre, samples, threshold, &mut |done, _| {
        reporter.progress(done)
    })?;
    reporter.phase_finished();
    Ok(study)
}

/// Runs `regseg eval`: loads the data, evaluates, runs the studies asked for, builds the
/// report and writes it into `out` when given.
pub fn run_command(
    cmd: &EvalCommand,
    reporter: &mut dyn EvalReporter,
) -> anyhow::Result<EvalFiles> {
    let data = Dataset::load(&cmd.source)?;
    reporter.data_loaded(&cmd.source, &data);
    let (samples, swapped_out) = samples_of(cmd, &data)?;
    let groups = eval_language::same_image_groups(&samples)?;
    let device = crate::device::choose().map_err(anyhow::Error::msg)?;
    let consent = reporter.consent(&cmd.model)?;
    let (result, name) = evaluate(cmd, &samples, device, &consent, reporter)?;
    let noc = if cmd.noc {
        Some(noc(cmd, &samples, device, &consent, reporter)?)
    } else {
        None
    };
    let plan = if cmd.plan {
        Some(plan(cmd, &samples, device, &consent, reporter)?)
    } else {
        None
    };
    let report = Report {
        cmd,
        samples: &samples,
        pairs: eval_language::two_command_pairs(&samples, &groups, &result.outcomes),
        result: &result,
        name,
        swapped_out,
        noc: noc.as_ref(),
        plan: plan.as_ref(),
    };
    let files = EvalFiles {
        json: report.json()?,
        markdown: report.markdown(),
    };
    if let Some(dir) = &cmd.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, text) in [("eval.json", &files.json), ("eval.md", &files.markdown)] {
            let p = dir.join(name);
            regseg_core::atomic_file::write_atomic(&p, text.as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
        }
    }
    Ok(files)
}

/// Everything the report is made of.
struct Report<'a> {
    cmd: &'a EvalCommand,
    samples: &'a [DataSample],
    /// The two-command test over the samples' same-image groups.
    pairs: eval_language::PairReport,
    result: &'a EvalResult,
    /// The model's name for the tables.
    name: String,
    swapped_out: Option<usize>,
    noc: Option<&'a NocReport>,
    plan: Option<&'a PlanStudy>,
}

impl Report<'_> {
    fn paper(&self) -> Option<PaperSplit> {
        PaperSplit::for_split(self.cmd.split)
    }

    /// `eval.json`: the metrics (with the paper's numbers), what was evaluated (model,
    /// data, split, loss, timing), the two-command pairs, the worst samples and the studies.
    fn json(&self) -> anyhow::Result<String> {
        let r = self.result;
        let mut v: serde_json::Value = serde_json::from_str(&r.report.to_json(self.paper()))?;
        if let serde_json::Value::Object(m) = &mut v {
            m.insert("model".into(), self.cmd.model.display().to_string().into());
            m.insert("data".into(), serde_json::to_value(&self.cmd.source)?);
            m.insert("split".into(), self.cmd.split.as_str().into());
            m.insert(
                "loss".into(),
                if r.loss.is_finite() {
                    r.loss.into()
                } else {
                    serde_json::Value::Null
                },
            );
            m.insert("seconds".into(), r.seconds.into());
            m.insert("samples_per_second".into(), r.samples_per_second().into());
            m.insert(
                "two_command_pairs".into(),
                serde_json::to_value(&self.pairs)?,
            );
            let worst = eval::worst_first(r, self.samples);
            m.insert("worst_samples".into(), serde_json::to_value(&worst)?);
            if let Some(n) = self.noc {
                m.insert("noc".into(), serde_json::to_value(n)?);
            }
            if let Some(p) = self.plan {
                m.insert("plan".into(), serde_json::to_value(p)?);
            }
            if let Some(n) = self.swapped_out {
                m.insert("swapped_commands".into(), true.into());
                m.insert("left_out_without_another_command".into(), n.into());
            }
        }
        Ok(serde_json::to_string_pretty(&v)?)
    }

    /// `eval.md`: the tables, the two-command line and the studies' tables.
    fn markdown(&self) -> String {
        let (r, split) = (self.result, self.cmd.split);
        let tables = r.report.to_markdown(&ReportOptions {
            model: self.name.clone(),
            split: self.paper(),
        });
        let pairs = &self.pairs;
        let pair_line = match pairs.rate {
            Some(rate) => format!(
                "Two commands on one image with different regions: both maxima each in its own region in {} of {} pairs ({:.1} %).\n",
                pairs.both_separated,
                pairs.pairs,
                100.0 * rate
            ),
            None => "No image has two commands with different regions.\n".into(),
        };
        let swap_line = match self.swapped_out {
            Some(n) => format!(
                "Commands swapped for another command of the same image ({n} samples without one left out).\n"
            ),
            None => String::new(),
        };
        let noc_md = self
            .noc
            .map(|n| format!("\n{}", n.to_markdown()))
            .unwrap_or_default();
        let plan_md = self
            .plan
            .map(|p| {
                let pgm = r.report.overall.pgm.unwrap_or(f64::NAN);
                format!("\n{}", p.to_markdown(pgm))
            })
            .unwrap_or_default();
        format!(
            "## Evaluation of {} on {} ({split})\n\n{swap_line}{tables}\n{pair_line}{noc_md}{plan_md}{} samples in {:.1} s ({:.2} samples/s){}.\n",
            self.cmd.model.display(),
            self.cmd.source.describe(),
            r.samples,
            r.seconds,
            r.samples_per_second(),
            if r.loss.is_finite() {
                format!("; mean BCE loss {:.4}", r.loss)
            } else {
                String::new()
            }
        )
    }
}
