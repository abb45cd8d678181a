//! The training loop: AdamW (ours, `train_optim`), the paper's polynomial decay or the
//! reference's ReduceLROnPlateau (`core::train_schedule`), BCE with logits, RandomGrayscale,
//! validation loss and PGM after every epoch (`eval`), a checkpoint every epoch, the best
//! model by validation PGM, early stopping, and exact resume.
//!
//! The run folder's files are `train_run`'s; the seeded streams are `train_seeds`'s.
//!
//! Determinism: with one CPU thread a run interrupted and resumed ends with the same
//! weights, bit for bit, as one that was not.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use tch::Kind;

use super::eval::{self, EvalOptions};
use super::model_file::{Model, Provenance};
use super::net::{Net, bce_with_logits_loss};
use super::preprocess::{self, WordBatch};
use super::text_encoder::Words;
use super::train_data::{self, DataSample, DataSource, Loader};
use super::train_optim::{AdamW, AdamWConfig};
pub use super::train_run::{
    BEST_MODEL, EpochRecord, HISTORY, INIT_MODEL, LAST_CHECKPOINT, RUN_FILE, RunFile, TrainState,
    checkpoint_name, history,
};
use super::train_run::{
    RUN_FORMAT, exact, link_last, load_checkpoint, prune, read_history, save_best, save_checkpoint,
    trainable_params, write_history,
};
use super::train_seeds::{dropout_seed, epoch_plan};
use crate::core::train_schedule::{
    EarlyStoppingConfig, EpochMetrics, LrScheduleConfig, Monitor, PlateauConfig, PolyDecayConfig,
    StepUnit, TrainSchedule, TrainScheduleConfig,
};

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
            threshold: crate::core::metrics::DEFAULT_THRESHOLD,
            keep: 0,
            prefetch: 2,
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

/// The word input of a batch for this network.
pub fn words_for<'a>(net: &Net, wb: &'a WordBatch) -> anyhow::Result<Words<'a>> {
    match (&wb.vectors, &wb.ids) {
        (_, Some(ids)) if net.learned_embedding().is_some() => Ok(Words::Ids(ids)),
        (Some(v), _) if net.learned_embedding().is_none() => Ok(Words::Vectors(v)),
        _ => bail!("the commands were encoded for another vocabulary"),
    }
}

fn mean(sum: f64, n: u64) -> f64 {
    if n == 0 { f64::NAN } else { sum / n as f64 }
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
    options.validate()?;
    let train_digest = train_data::digest(&data.train);
    let val_digest = train_data::digest(&data.val);
    if data.train.len() < 2 {
        bail!(
            "{} training sample(s): at least 2 are needed (one batch of 2)",
            data.train.len()
        );
    }
    let (mut model, resume) = match start {
        Start::Fresh(model) => {
            if run_dir.join(RUN_FILE).exists() {
                bail!(
                    "{} already holds a training run: resume it (--resume) or choose another \
                     --out",
                    run_dir.display()
                );
            }
            std::fs::create_dir_all(run_dir)
                .with_context(|| format!("creating {}", run_dir.display()))?;
            model.save(&run_dir.join(INIT_MODEL))?;
            let c = model.net.config();
            let run = RunFile {
                format: RUN_FORMAT.into(),
                version: 1,
                created: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
                options: options.clone(),
                source: data.source.clone(),
                max_samples: data.max_samples,
                train_samples: data.train.len(),
                val_samples: data.val.len(),
                train_digest: train_digest.clone(),
                val_digest: val_digest.clone(),
                model: format!(
                    "{} ({:?}, {:?}, C = {}, {} words)",
                    c.preset,
                    c.arch,
                    c.backbone,
                    c.channels,
                    model.vocab.len()
                ),
            };
            crate::core::atomic_file::write_atomic(
                &run_dir.join(RUN_FILE),
                serde_json::to_string_pretty(&run)?.as_bytes(),
            )
            .with_context(|| format!("writing {}", run_dir.join(RUN_FILE).display()))?;
            write_history(run_dir, &[])?;
            (*model, false)
        }
        Start::Resume => {
            let run = RunFile::read(run_dir)?;
            if run.train_digest != train_digest || run.val_digest != val_digest {
                bail!(
                    "the data differs from the run's ({} training and {} validation samples \
                     then, {} and {} now, or other samples): resume with the same data",
                    run.train_samples,
                    run.val_samples,
                    data.train.len(),
                    data.val.len()
                );
            }
            let device = super::device::choose().map_err(anyhow::Error::msg)?;
            (Model::load(&run_dir.join(INIT_MODEL), device)?, true)
        }
    };
    let device = model.net.device();
    let prep = model.net.config().preprocessing.clone();
    let s = prep.image_size;
    let n_train = data.train.len();
    let batches = epoch_plan(0, 1, n_train, options.batch, 0.0).len();
    let adamw = AdamWConfig {
        weight_decay: options.weight_decay,
        ..Default::default()
    };
    let mut opt = AdamW::new(adamw.clone(), trainable_params(&model.net));
    let mut state = if resume {
        let path = run_dir.join(LAST_CHECKPOINT);
        let st = load_checkpoint(&path, &model.net, &mut opt)?;
        if st.train_digest != train_digest {
            bail!("{}: trained on other data", path.display());
        }
        opt.config = st.adamw.clone();
        st
    } else {
        let schedule =
            TrainSchedule::new(options.schedule_config(batches as u64, !data.val.is_empty()))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        TrainState {
            epoch: 0,
            batch: 0,
            epoch_lr: schedule.lr(),
            schedule,
            adamw,
            adamw_steps: BTreeMap::new(),
            seed: options.seed,
            train_digest: train_digest.clone(),
            loss_sum: 0.0,
            samples: 0,
            epoch_seconds: 0.0,
        }
    };
    let seed = state.seed;
    let mut records = read_history(run_dir)?;
    records.truncate(state.epoch as usize);
    write_history(run_dir, &records)?;
    on_event(&TrainEvent::Started {
        epoch: state.epoch + 1,
        batch: state.batch,
        epochs: options.epochs,
        batches,
        train: n_train,
        val: data.val.len(),
        trainable: opt.numel(),
    });
    let train_arc = Arc::new(data.train.clone());
    let cmds: Vec<_> = data
        .train
        .iter()
        .map(|d| preprocess::encode_command(&d.command, &model.vocab, &prep))
        .collect();
    let dim = model.vocab.dim();
    let mut early_stopped = state.schedule.stopped();
    let mut last_path = run_dir.join(LAST_CHECKPOINT);

    while state.epoch < options.epochs && !early_stopped {
        let epoch = state.epoch + 1;
        let plan = epoch_plan(seed, epoch, n_train, options.batch, options.grayscale);
        let first = state.batch.min(plan.len());
        on_event(&TrainEvent::EpochStarted {
            epoch,
            batches: plan.len(),
            first_batch: first,
        });
        let loader = Loader::spawn(
            train_arc.clone(),
            plan[first..].to_vec(),
            first,
            prep.clone(),
            options.prefetch,
        );
        let mut lr_last = state.schedule.lr();
        loop {
            if cancel.load(Ordering::SeqCst) {
                drop(loader);
                state.adamw_steps = opt.state().1;
                save_checkpoint(&last_path, &model.net, &opt, &state)?;
                on_event(&TrainEvent::Interrupted {
                    epoch,
                    batch: state.batch,
                    checkpoint: &last_path,
                });
                return Ok(TrainOutcome {
                    epochs: state.epoch,
                    interrupted: true,
                    early_stopped: false,
                    best: state.schedule.best(),
                    last_checkpoint: last_path,
                });
            }
            // Wall time from here: a batch the loader has not finished counts.
            let t0 = Instant::now();
            let Some(batch) = loader.next_batch() else {
                break;
            };
            let batch = batch?;
            let lr = state.schedule.lr();
            if state.batch == 0 {
                state.epoch_lr = lr;
            }
            lr_last = lr;
            tch::manual_seed(dropout_seed(seed, epoch, batch.position));
            let bc: Vec<_> = batch.items.iter().map(|i| cmds[i.index].clone()).collect();
            let wb = preprocess::word_batch(&bc, dim, device);
            let images = batch.images.to_kind(Kind::Float).to_device(device);
            let target = batch.mask_tensor(s).to_device(device);
            let logits = model
                .net
                .forward_t(&images, words_for(&model.net, &wb)?, &wb.mask, true);
            let loss = bce_with_logits_loss(&logits, &target);
            opt.zero_grad();
            loss.backward();
            opt.step(lr);
            state.schedule.after_batch();
            let loss_v = loss.double_value(&[]);
            if !loss_v.is_finite() {
                bail!(
                    "the loss is {loss_v} at epoch {epoch}, batch {}: lower the learning rate",
                    batch.position + 1
                );
            }
            let b = batch.items.len() as u64;
            state.loss_sum += loss_v * b as f64;
            state.samples += b;
            state.batch = batch.position + 1;
            state.epoch_seconds += t0.elapsed().as_secs_f64();
            on_event(&TrainEvent::Batch {
                epoch,
                batch: state.batch,
                batches: plan.len(),
                loss: loss_v,
                lr,
            });
        }
        drop(loader);
        let train_loss = mean(state.loss_sum, state.samples);
        let (val, val_seconds) = if data.val.is_empty() {
            (None, 0.0)
        } else {
            on_event(&TrainEvent::Validating {
                epoch,
                samples: data.val.len(),
            });
            let t0 = Instant::now();
            let r = eval::evaluate_model(
                &model,
                &data.val,
                &EvalOptions {
                    batch: options.batch,
                    threshold: options.threshold,
                    prefetch: options.prefetch,
                },
                &mut |_, _| {},
            )?;
            (Some(r), t0.elapsed().as_secs_f64())
        };
        let metrics = EpochMetrics {
            val_loss: val.as_ref().map_or(train_loss, |v| v.loss),
            val_pgm: val
                .as_ref()
                .and_then(|v| v.report.overall.pgm)
                .unwrap_or(f64::NAN),
        };
        let outcome = state.schedule.end_epoch(&metrics);
        early_stopped = outcome.stop;
        let record = EpochRecord {
            epoch,
            train_loss,
            val_loss: val.as_ref().map(|v| v.loss),
            val_pgm: val.as_ref().and_then(|v| v.report.overall.pgm),
            val_iou: val
                .as_ref()
                .and_then(|v| v.report.overall.iou.first().and_then(|i| i.percent)),
            lr: state.epoch_lr,
            lr_last,
            next_lr: outcome.lr,
            seconds: state.epoch_seconds,
            val_seconds,
            train_samples: state.samples,
            samples_per_second: state.samples as f64 / state.epoch_seconds.max(1e-9),
            best: outcome.new_best,
            stop: outcome.stop,
        };
        if outcome.new_best {
            let mut provenance = Provenance::now(
                "train",
                vec![
                    format!("run {}", run_dir.display()),
                    format!("epoch {epoch} of {}", options.epochs),
                    format!("data: {}", data.source.describe()),
                ],
            );
            provenance.training = Some(serde_json::json!({
                "epoch": epoch,
                "train_loss": train_loss,
                "val_loss": record.val_loss,
                "val_pgm": record.val_pgm,
                "val_iou": record.val_iou,
                "train_samples": n_train,
                "val_samples": data.val.len(),
                "source": data.source,
                "options": options,
                "init": model.provenance.clone(),
            }));
            save_best(run_dir, &mut model, provenance)?;
        }
        records.push(record);
        write_history(run_dir, &records)?;
        state.epoch = epoch;
        state.batch = 0;
        state.loss_sum = 0.0;
        state.samples = 0;
        state.epoch_seconds = 0.0;
        state.epoch_lr = state.schedule.lr();
        state.adamw_steps = opt.state().1;
        let path = run_dir.join(checkpoint_name(epoch));
        save_checkpoint(&path, &model.net, &opt, &state)?;
        link_last(run_dir, &path)?;
        last_path = run_dir.join(LAST_CHECKPOINT);
        prune(
            run_dir,
            epoch,
            options.keep,
            state.schedule.best().map(|b| b.0),
        )?;
        on_event(&TrainEvent::Epoch(records.last().expect("just pushed")));
        if cancel.load(Ordering::SeqCst) && state.epoch < options.epochs && !early_stopped {
            on_event(&TrainEvent::Interrupted {
                epoch: epoch + 1,
                batch: 0,
                checkpoint: &last_path,
            });
            return Ok(TrainOutcome {
                epochs: state.epoch,
                interrupted: true,
                early_stopped: false,
                best: state.schedule.best(),
                last_checkpoint: last_path,
            });
        }
    }
    Ok(TrainOutcome {
        epochs: state.epoch,
        interrupted: false,
        early_stopped,
        best: state.schedule.best(),
        last_checkpoint: last_path,
    })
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
