//! What `regseg train` does with its flags: the settings of a new run (defaults by
//! schedule) or of a resumed one (the run's own, with the few that may change), the data,
//! the first model, and the run itself. Printing is the caller's, through [`TrainReporter`].

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};

use super::data::{DataSource, Dataset};
use super::{
    NewModel, RUN_FILE, RunFile, ScheduleKind, Start, TrainData, TrainEvent, TrainOptions,
    TrainOutcome, new_model, train,
};
use crate::model_file::Model;
use regseg_core::sample::Split;

/// The settings a run may be given; `None` is the default of a new run, or the run's own
/// setting on resume.
#[derive(Clone, Debug, Default)]
pub struct TrainSettings {
    pub epochs: Option<u64>,
    pub batch: Option<usize>,
    pub lr: Option<f64>,
    pub weight_decay: Option<f64>,
    pub schedule: Option<ScheduleKind>,
    pub grayscale: Option<f64>,
    pub seed: Option<u64>,
    /// 0 never stops early.
    pub early_stop: Option<u32>,
    pub threshold: Option<f32>,
    pub keep: Option<usize>,
    pub feature_cache_mib: Option<usize>,
}

/// One `regseg train`.
#[derive(Clone, Debug, Default)]
pub struct TrainCommand {
    /// The run folder.
    pub out: PathBuf,
    /// Continue the run in `out` from its last checkpoint.
    pub resume: bool,
    /// The data; on resume, the run's own when `None`.
    pub source: Option<DataSource>,
    /// A preset to start from (`demo` when neither it nor `init` is given).
    pub preset: Option<String>,
    /// A model file to start from.
    pub init: Option<PathBuf>,
    pub glove: Option<PathBuf>,
    pub backbone_weights: Option<PathBuf>,
    pub max_samples: Option<usize>,
    /// Fine-tuning on a project's own samples: this share of the accepted samples of
    /// `splits` (default train) validates, instead of the val split ([`super::holdout`]).
    pub val_share: Option<f64>,
    pub splits: Vec<Split>,
    pub settings: TrainSettings,
}

/// What the caller is told as the command goes, in this order.
pub trait TrainReporter {
    /// The data is loaded (what was left out is in `data`).
    fn data_loaded(&mut self, source: &DataSource, data: &Dataset);
    /// The first model is ready and the run starts with these options; a Ctrl+C handler
    /// setting the cancel flag belongs here, so one while loading still quits at once.
    fn training_starts(&mut self, options: &TrainOptions);
    fn event(&mut self, event: &TrainEvent<'_>);
}

/// How the command ended.
#[derive(Clone, Debug)]
pub struct TrainRun {
    pub outcome: TrainOutcome,
    /// Whether the run had validation samples (what its best epoch was judged by).
    pub has_val: bool,
}

/// A new run's options: each setting given, else its default (the learning rate, weight
/// decay and early stop by schedule).
fn new_run_options(s: &TrainSettings) -> TrainOptions {
    let schedule = s.schedule.unwrap_or(ScheduleKind::Plateau);
    let (lr, wd) = schedule.default_lr_wd();
    let reference = TrainOptions::reference();
    let early = s.early_stop.unwrap_or(match schedule {
        ScheduleKind::Plateau => 8,
        ScheduleKind::Poly => 0,
    });
    TrainOptions {
        epochs: s.epochs.unwrap_or(reference.epochs),
        batch: s.batch.unwrap_or(reference.batch),
        lr: s.lr.unwrap_or(lr),
        weight_decay: s.weight_decay.unwrap_or(wd),
        schedule,
        grayscale: s.grayscale.unwrap_or(reference.grayscale),
        seed: s.seed.unwrap_or(0),
        early_stop: (early > 0).then_some(early),
        threshold: s.threshold.unwrap_or(reference.threshold),
        keep: s.keep.unwrap_or(0),
        prefetch: reference.prefetch,
        feature_cache_mib: s.feature_cache_mib.unwrap_or(reference.feature_cache_mib),
    }
}

/// A resumed run's options: its own, with the settings that may change on resume; any
/// other setting given is refused, naming its flag.
fn resumed_options(cmd: &TrainCommand, run: &RunFile) -> anyhow::Result<TrainOptions> {
    let s = &cmd.settings;
    for (given, what) in [
        (cmd.preset.is_some(), "--preset"),
        (cmd.init.is_some(), "--init"),
        (cmd.glove.is_some(), "--glove"),
        (cmd.backbone_weights.is_some(), "--backbone-weights"),
        (s.batch.is_some(), "--batch"),
        (s.lr.is_some(), "--lr"),
        (s.weight_decay.is_some(), "--weight-decay"),
        (s.schedule.is_some(), "--schedule"),
        (s.grayscale.is_some(), "--grayscale"),
        (s.seed.is_some(), "--seed"),
        (s.early_stop.is_some(), "--early-stop"),
        (cmd.max_samples.is_some(), "--max-samples"),
    ] {
        if given {
            bail!(
                "{what} cannot change on --resume: the run keeps its settings ({}); only \
                 --epochs, --threshold, --keep, --feature-cache and the data folders' \
                 paths may be given",
                cmd.out.join(RUN_FILE).display()
            );
        }
    }
    let mut options = run.options.clone();
    if let Some(e) = s.epochs {
        options.epochs = e;
    }
    if let Some(t) = s.threshold {
        options.threshold = t;
    }
    if let Some(k) = s.keep {
        options.keep = k;
    }
    if let Some(m) = s.feature_cache_mib {
        options.feature_cache_mib = m;
    }
    Ok(options)
}

/// The options, data source and sample cap the command runs with.
fn settle(cmd: &TrainCommand) -> anyhow::Result<(TrainOptions, DataSource, Option<usize>)> {
    if cmd.resume {
        let run = RunFile::read(&cmd.out)?;
        let options = resumed_options(cmd, &run)?;
        let source = cmd.source.clone().unwrap_or(run.source.clone());
        Ok((options, source, run.max_samples))
    } else {
        let source = cmd
            .source
            .clone()
            .context("give --project DIR or --rnr DIR")?;
        Ok((new_run_options(&cmd.settings), source, cmd.max_samples))
    }
}

/// The model a new run starts from: the `init` file, else a preset's.
fn first_model(
    cmd: &TrainCommand,
    seed: u64,
    data: &TrainData<'_>,
    device: tch::Device,
) -> anyhow::Result<Model> {
    match &cmd.init {
        Some(path) => Model::load(path, device),
        None => new_model(
            &NewModel {
                preset: cmd.preset.as_deref().unwrap_or("demo"),
                glove: cmd.glove.as_deref(),
                backbone_weights: cmd.backbone_weights.as_deref(),
            },
            seed,
            &data.train,
            &data.val,
            device,
        ),
    }
}

/// Runs `regseg train`: settles the options, loads the data, makes or resumes the model
/// and trains until the epochs are done, early stopping or `cancel`.
pub fn run_command(
    cmd: &TrainCommand,
    device: tch::Device,
    cancel: &AtomicBool,
    reporter: &mut dyn TrainReporter,
) -> anyhow::Result<TrainRun> {
    let (options, source, max_samples) = settle(cmd)?;
    options.validate()?;
    let dataset = Dataset::load(&source)?;
    reporter.data_loaded(&source, &dataset);
    let (train_set, val_set) = match cmd.val_share {
        Some(share) => {
            let splits = if cmd.splits.is_empty() {
                vec![Split::Train]
            } else {
                cmd.splits.clone()
            };
            super::holdout::hold_out(&dataset, &splits, share, options.seed, max_samples)?
        }
        None => (
            dataset.split(Split::Train, max_samples),
            dataset.split(Split::Val, max_samples),
        ),
    };
    let data = TrainData {
        source: &source,
        max_samples,
        train: train_set,
        val: val_set,
    };
    if data.train.is_empty() {
        bail!(
            "{} has no training samples with a mask{}",
            source.describe(),
            match source {
                DataSource::Project { .. } => " (accepted samples of the train split)",
                DataSource::Rnr { .. } => "",
            }
        );
    }
    let start = if cmd.resume {
        Start::Resume
    } else {
        Start::Fresh(Box::new(first_model(cmd, options.seed, &data, device)?))
    };
    reporter.training_starts(&options);
    let outcome = train(&cmd.out, start, &data, &options, cancel, &mut |e| {
        reporter.event(e)
    })?;
    Ok(TrainRun {
        outcome,
        has_val: !data.val.is_empty(),
    })
}
