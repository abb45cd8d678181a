//! Training: AdamW (ours, [`optim`]), the paper's polynomial decay or the reference's
//! ReduceLROnPlateau (`core::train_schedule`), BCE with logits, RandomGrayscale,
//! validation loss and PGM after every epoch (`eval`), a checkpoint every epoch, the best
//! model by validation PGM, early stopping, and exact resume.
//!
//! One concept a file: [`data`] (samples with ground truth, the batch loader thread),
//! [`holdout`] (a project's pool of accepted samples, a share held out to validate),
//! [`optim`] (AdamW with its state in the open), [`seeds`] (the seeded streams), [`run`]
//! (the run folder's files), [`command`] (what `regseg train` does with its flags: new or
//! resumed settings, data, first model), `session` (a run's steps: open or resume, one epoch,
//! validation, the end of an epoch and its checkpoint); this file holds the options, the
//! events and [`train`], which strings the steps together.
//!
//! Determinism: with one CPU thread a run interrupted and resumed ends with the same
//! weights, bit for bit, as one that was not.

// The samples and the batch loader, the backbone features: shared with `eval`.
pub use crate::{data, features};

pub mod command;
pub mod holdout;
mod init;
pub mod optim;
pub mod run;
pub mod seeds;
mod session;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::bail;
use serde::{Deserialize, Serialize};

use self::data::{DataSample, DataSource};
use self::run::exact;
pub use self::run::{
    BEST_MODEL, EpochRecord, HISTORY, INIT_MODEL, LAST_CHECKPOINT, RUN_FILE, RunFile, TrainState,
    checkpoint_name, history,
};
use self::session::Session;
use super::layers::InitMode;
use super::model_file::{Model, Provenance};
use super::net::Net;
use regseg_text::config::{Embedding, ModelConfig};
use regseg_text::train_schedule::{
    EarlyStoppingConfig, LrScheduleConfig, Monitor, PlateauConfig, PolyDecayConfig, StepUnit,
    TrainScheduleConfig,
};
use regseg_text::vocab::{Vocabulary, tokenize};

/// The learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ScheduleKind {
    /// The paper's: polynomial decay (power 0.5) per batch over the whole run.
    Poly,
    /// The reference command's: x0.7 after 2 epochs without a lower validation loss.
    Plateau,
}

impl ScheduleKind {
    /// (learning rate, weight decay) of the recipe the schedule comes from.
    pub fn default_lr_wd(self) -> (f64, f64) {
        match self {
            ScheduleKind::Poly => (1e-4, 5e-4),
            ScheduleKind::Plateau => (3e-4, 5e-3),
        }
    }
}

/// Everything that decides how a run trains (stored in `run.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    pub epochs: u64,
    pub batch: usize,
    #[serde(with = "exact")]
    pub lr: f64,
    #[serde(with = "exact")]
    pub weight_decay: f64,
    pub schedule: ScheduleKind,
    /// RandomGrayscale probability.
    #[serde(with = "exact")]
    pub grayscale: f64,
    pub seed: u64,
    /// Stop after this many epochs without a lower validation loss (`None`: never).
    pub early_stop: Option<u32>,
    /// IoU threshold of the validation metrics.
    pub threshold: f32,
    /// Keep only the newest this many epoch checkpoints (and the best epoch's); 0 keeps
    /// all.
    pub keep: usize,
    /// Batches decoded ahead by the loader.
    pub prefetch: usize,
    /// MiB of backbone features kept in memory (`features`); 0 computes them afresh
    /// every time. The weights do not depend on it.
    #[serde(default = "default_feature_cache_mib")]
    pub feature_cache_mib: usize,
}

/// 3 GiB: at 224 an image's features take 1 MiB; the demo recipe's 600 distinct
/// training images (2,056 commands) and their grayscale variants take about 1.2 GiB.
pub const DEFAULT_FEATURE_CACHE_MIB: usize = 3072;

fn default_feature_cache_mib() -> usize {
    DEFAULT_FEATURE_CACHE_MIB
}

impl TrainOptions {
    /// The reference command's recipe (plateau schedule, early stop after 8).
    pub fn reference() -> TrainOptions {
        let (lr, weight_decay) = ScheduleKind::Plateau.default_lr_wd();
        TrainOptions {
            epochs: 60,
            batch: 64,
            lr,
            weight_decay,
            schedule: ScheduleKind::Plateau,
            grayscale: 0.3,
            seed: 0,
            early_stop: Some(8),
            threshold: regseg_core::metrics::DEFAULT_THRESHOLD,
            keep: 0,
            prefetch: 2,
            feature_cache_mib: DEFAULT_FEATURE_CACHE_MIB,
        }
    }

    pub fn validate(&self) -> anyhow::Result<()> {
        if self.batch < 2 {
            bail!(
                "--batch must be at least 2: BatchNorm after the ASPP image pooling sees one \
                 value per channel with a single sample (PyTorch refuses it too)"
            );
        }
        if self.epochs == 0 {
            bail!("--epochs must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.grayscale) {
            bail!("--grayscale {} is not a probability", self.grayscale);
        }
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            bail!("--lr {} must be finite and >= 0", self.lr);
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            bail!(
                "--weight-decay {} must be finite and >= 0",
                self.weight_decay
            );
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            bail!("--threshold {} is not in [0, 1]", self.threshold);
        }
        Ok(())
    }

    /// The schedule for `batches` batches an epoch; with no validation data the best
    /// model is chosen by training loss (it stands in for the validation loss).
    pub fn schedule_config(&self, batches: u64, has_val: bool) -> TrainScheduleConfig {
        let lr = match self.schedule {
            ScheduleKind::Poly => LrScheduleConfig::Poly(PolyDecayConfig {
                initial_lr: self.lr,
                total_steps: (self.epochs * batches).max(1),
                power: 0.5,
                min_lr: 0.0,
                unit: StepUnit::Batch,
            }),
            ScheduleKind::Plateau => LrScheduleConfig::Plateau(PlateauConfig {
                initial_lr: self.lr,
                ..PlateauConfig::reference()
            }),
        };
        TrainScheduleConfig {
            lr,
            plateau_monitor: Monitor::ValLoss,
            early_stopping: self.early_stop.map(|patience| EarlyStoppingConfig {
                monitor: Monitor::ValLoss,
                patience,
                min_delta: 0.0,
            }),
            checkpoint_monitor: if has_val {
                Monitor::ValPgm
            } else {
                Monitor::ValLoss
            },
        }
    }
}

/// How a run starts.
pub enum Start {
    /// A new run from this model (written to `init.model`).
    Fresh(Box<Model>),
    /// Continue from `last.safetensors`.
    Resume,
}

/// What the loop reports as it goes.
#[derive(Debug)]
pub enum TrainEvent<'a> {
    Started {
        /// The epoch and batch the run starts at (1-based epoch, 0-based batch).
        epoch: u64,
        batch: usize,
        epochs: u64,
        batches: usize,
        train: usize,
        val: usize,
        trainable: usize,
    },
    EpochStarted {
        epoch: u64,
        batches: usize,
        first_batch: usize,
    },
    Batch {
        epoch: u64,
        /// 1-based.
        batch: usize,
        batches: usize,
        loss: f64,
        lr: f64,
    },
    Validating {
        epoch: u64,
        samples: usize,
    },
    Epoch(&'a EpochRecord),
    /// After each epoch: the frozen backbone's passes so far, training and validation
    /// together (`misses`: images it computed; `hits`: images the feature store had).
    Features {
        hits: u64,
        misses: u64,
        /// Bytes of features held.
        bytes: usize,
    },
    Interrupted {
        epoch: u64,
        batch: usize,
        checkpoint: &'a Path,
    },
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrainOutcome {
    /// Finished epochs.
    pub epochs: u64,
    /// Stopped by the cancel flag (a checkpoint was written).
    pub interrupted: bool,
    /// Stopped by early stopping.
    pub early_stopped: bool,
    /// (epoch, monitored value) of `best.model`.
    pub best: Option<(u64, f64)>,
    pub last_checkpoint: PathBuf,
}

/// The data of a run.
pub struct TrainData<'a> {
    pub source: &'a DataSource,
    pub max_samples: Option<usize>,
    pub train: Vec<DataSample>,
    pub val: Vec<DataSample>,
}

// ---------------------------------------------------------------------------------------
// The loop

pub use crate::net::words_for;
pub use init::{NewModel, new_model};

/// The words of the commands, in first-seen order, as the model tokenises them.
pub fn words_of(samples: &[DataSample], config: &ModelConfig) -> Vec<String> {
    let p = &config.preprocessing;
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for s in samples {
        for w in tokenize(&s.command, p.tokenizer, p.lowercase) {
            if seen.insert(w.clone()) {
                out.push(w);
            }
        }
    }
    out
}

/// A fresh model of `config` (a preset) for `train`: random weights from `seed`, a
/// learned embedding over the training words (what `regseg train --preset` builds
/// without --glove).
pub fn fresh_model(
    mut config: ModelConfig,
    train: &[DataSample],
    seed: u64,
    device: tch::Device,
) -> anyhow::Result<Model> {
    let vocab = Vocabulary::learned(words_of(train, &config), config.word_dim as usize);
    config.embedding = Embedding::Learned {
        vocab_size: vocab.len() as i64,
    };
    tch::manual_seed(seed as i64);
    let net = Net::new(&config, device, InitMode::Random).map_err(anyhow::Error::msg)?;
    let details = vec![
        format!("preset {}, seed {seed}", config.preset),
        format!(
            "learned embedding over the {} training words",
            vocab.len() - 2
        ),
    ];
    let mut provenance = Provenance::now("new", details);
    provenance.trained_on = Some(Vec::new());
    Model::new(net, vocab, provenance)
}

/// Trains into `run_dir` until the run's epochs are done, early stopping ends it, or
/// `cancel` is set (checked between batches; a checkpoint is written). `data` must be the
/// data the run was started with when resuming (checked by digest).
pub fn train(
    run_dir: &Path,
    start: Start,
    data: &TrainData<'_>,
    options: &TrainOptions,
    cancel: &AtomicBool,
    on_event: &mut dyn FnMut(&TrainEvent<'_>),
) -> anyhow::Result<TrainOutcome> {
    let mut session = Session::open(run_dir, start, data, options, on_event)?;
    let mut early_stopped = session.stopped();
    while session.epochs_done() < options.epochs && !early_stopped {
        let epoch = session.epochs_done() + 1;
        let Some(trained) = session.train_epoch(epoch, cancel, on_event)? else {
            // Cancelled mid-epoch: `last.safetensors` holds the position.
            return Ok(session.outcome(true, false));
        };
        let validation = session.validate(epoch, on_event)?;
        early_stopped = session.end_epoch(epoch, trained, validation, on_event)?;
        if cancel.load(Ordering::SeqCst) && session.epochs_done() < options.epochs && !early_stopped
        {
            on_event(&TrainEvent::Interrupted {
                epoch: epoch + 1,
                batch: 0,
                checkpoint: session.last_checkpoint(),
            });
            return Ok(session.outcome(true, false));
        }
    }
    Ok(session.outcome(false, early_stopped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_floats_round_trip() {
        let o = TrainOptions {
            lr: 0.1 + 0.2,
            ..TrainOptions::reference()
        };
        let back: TrainOptions = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
        assert_eq!(back.lr.to_bits(), o.lr.to_bits());
    }
}
