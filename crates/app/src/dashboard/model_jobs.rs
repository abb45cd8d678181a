//! The Model tab's work, off the UI thread: evaluating a model on a split (the numbers of
//! `regseg eval`, from the same code), and training on the project's accepted samples.
//! Plain functions over paths and flags; the tab runs them in a `Task`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};

use regseg_core::metrics::EvalReport;
use regseg_core::sample::Split;
use regseg_model::eval::{self, EvalOptions, Worst};
use regseg_model::model_file::Model;
use regseg_model::torchscript::CodeConsent;
use regseg_model::train::data::{DataSample, Dataset};
use regseg_model::train::{self, EpochRecord, Start, TrainData, TrainEvent, TrainOutcome};
use regseg_text::config::ModelConfig;

/// The share of accepted training samples held out to validate when the val split has
/// none accepted.
const HELD_OUT_SHARE: f64 = 0.2;

/// Where the evaluated samples come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EvalData {
    /// A project's accepted samples.
    Project(PathBuf),
    /// An RNR-layout folder (`regseg synth` writes one).
    Rnr(PathBuf),
}

impl EvalData {
    fn source(&self) -> train::data::DataSource {
        match self {
            EvalData::Project(dir) => train::data::DataSource::Project { dir: dir.clone() },
            EvalData::Rnr(dir) => train::data::DataSource::Rnr {
                dirs: vec![dir.clone()],
            },
        }
    }
}

/// One evaluation's result, as the tab shows it.
#[derive(Clone, Debug)]
pub struct Evaluated {
    pub model: PathBuf,
    /// "demo (Tbm)" and the like.
    pub name: String,
    pub split: Split,
    pub data: EvalData,
    pub report: EvalReport,
    pub worst: Vec<Worst>,
    pub seconds: f64,
}

/// The samples of `split` in `data` (what `regseg eval` evaluates).
pub fn samples_of(data: &EvalData, split: Split) -> anyhow::Result<Vec<DataSample>> {
    let source = data.source();
    let samples = Dataset::load(&source)?.split(split, None);
    if samples.is_empty() {
        bail!(
            "{} has no {split} samples with a mask{}",
            source.describe(),
            match data {
                EvalData::Project(_) => " (accepted ones)",
                EvalData::Rnr(_) => "",
            }
        );
    }
    Ok(samples)
}

/// Evaluates `model` on `split` of `data`, at the model's own threshold, batches of 8 (as
/// `regseg eval` does by default); `progress(done, total)` after each batch.
pub fn evaluate(
    model: &Path,
    consent: &CodeConsent,
    data: &EvalData,
    split: Split,
    cancel: Arc<AtomicBool>,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<Evaluated> {
    let samples = samples_of(data, split)?;
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let (result, name) = if regseg_model::torchscript::is_torchscript(model) {
        let seg = regseg_model::predict::open(model, device, consent)?;
        let opts = EvalOptions {
            threshold: seg.threshold() as f32,
            cancel: Some(cancel),
            ..Default::default()
        };
        (
            eval::evaluate_segmenter(seg.as_ref(), &samples, &opts, progress)?,
            seg.describe(),
        )
    } else {
        let m = Model::load(model, device)?;
        let opts = EvalOptions {
            threshold: m.net.config().threshold as f32,
            cancel: Some(cancel),
            ..Default::default()
        };
        let c = m.net.config();
        let name = format!("{} ({:?})", c.preset, c.arch);
        (eval::evaluate_model(&m, &samples, &opts, progress)?, name)
    };
    Ok(Evaluated {
        model: model.to_path_buf(),
        name,
        split,
        data: data.clone(),
        worst: eval::worst_first(&result, &samples),
        report: result.report,
        seconds: result.seconds,
    })
}

/// What a training run started from the tab starts from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrainStart {
    /// Fine-tune the model the project pre-annotates with.
    FineTune,
    /// The `demo` preset's random weights.
    Fresh,
}

/// What a run reports to the tab.
#[derive(Clone, Debug)]
pub enum TrainProgress {
    Batch {
        epoch: u64,
        batch: usize,
        batches: usize,
        loss: f64,
    },
    Epoch(EpochRecord),
}

/// The tab's training recipe: the CLI's defaults (plateau schedule, AdamW 3e-4), batches
/// of 16 (fewer when the project has fewer samples), `epochs` epochs.
pub fn options(epochs: u64, n_train: usize) -> train::TrainOptions {
    train::TrainOptions {
        epochs,
        batch: n_train.clamp(2, 16),
        ..train::TrainOptions::reference()
    }
}

/// Trains on the project's accepted samples (train split; val split to validate) into
/// `run_dir`: a new run from `start` (`base`: the model to fine-tune), or the run there
/// resumed. The cancel flag writes a checkpoint and stops, as Ctrl+C does in the CLI.
pub fn train_on_project(
    project: &Path,
    run_dir: &Path,
    start: Option<(TrainStart, PathBuf)>,
    epochs: u64,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(TrainProgress),
) -> anyhow::Result<TrainOutcome> {
    let source = train::data::DataSource::Project {
        dir: project.to_path_buf(),
    };
    let data = Dataset::load(&source)?;
    let mut train_set = data.split(Split::Train, None);
    let mut val_set = data.split(Split::Val, None);
    if val_set.is_empty() {
        // No accepted validation sample: a share of the training ones is held out, so the
        // best checkpoint is still chosen by PGM on samples it did not train on.
        (train_set, val_set) =
            train::holdout::hold_out(&data, &[Split::Train], HELD_OUT_SHARE, 0, None)?;
    }
    if train_set.len() < 2 {
        bail!(
            "{} has {} accepted training sample(s): at least 2 are needed",
            project.display(),
            train_set.len()
        );
    }
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let (start, options) = match start {
        Some((how, base)) => {
            let model = match how {
                TrainStart::FineTune => Model::load(&base, device)
                    .with_context(|| format!("loading {} to fine-tune", base.display()))?,
                TrainStart::Fresh => {
                    train::fresh_model(ModelConfig::demo(), &train_set, 0, device)?
                }
            };
            (
                Start::Fresh(Box::new(model)),
                options(epochs, train_set.len()),
            )
        }
        None => {
            let mut o = train::RunFile::read(run_dir)?.options;
            o.epochs = o.epochs.max(epochs);
            (Start::Resume, o)
        }
    };
    let data = TrainData {
        source: &source,
        max_samples: None,
        train: train_set,
        val: val_set,
    };
    let mut on_event = |e: &TrainEvent<'_>| match e {
        TrainEvent::Batch {
            epoch,
            batch,
            batches,
            loss,
            ..
        } => progress(TrainProgress::Batch {
            epoch: *epoch,
            batch: *batch,
            batches: *batches,
            loss: *loss,
        }),
        TrainEvent::Epoch(r) => progress(TrainProgress::Epoch((*r).clone())),
        _ => {}
    };
    train::train(run_dir, start, &data, &options, cancel, &mut on_event)
}

/// A new run folder for `project` under `runs` (the data home's `runs/`):
/// `<runs>/<project>/<UTC time>`.
pub fn new_run_dir(runs: &Path, project_name: &str) -> PathBuf {
    regseg_model::compare::project_runs(runs, project_name)
        .join(chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string())
}
