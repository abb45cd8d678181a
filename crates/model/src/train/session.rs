//! One training run as steps, in the order [`super::train`] takes them:
//!
//! 1. [`Session::open`]: a fresh start (the run folder, `init.model`, `run.json`, an empty
//!    history) or a resume (the data checked against the run's digests, `init.model` and
//!    `last.safetensors` loaded), then the optimiser, the schedule and the history;
//! 2. [`Session::train_epoch`]: the epoch's batches from its seeded plan, from the batch a
//!    resumed run stopped at; a raised cancel flag writes `last.safetensors` and ends it;
//! 3. [`Session::validate`]: loss and metrics on the validation split;
//! 4. [`Session::end_epoch`]: the schedule's end of epoch, the history line, `best.model`
//!    when the epoch is the best so far, and the epoch's checkpoint
//!    ([`Session::checkpoint_epoch`]).
//!
//! Every random draw is a function of the seed and the position (see `seeds`), so the
//! steps can stop and start between any two batches without changing a bit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};

use super::data::{self, DataSample, Loader};
use super::features::FeatureStore;
use super::optim::{AdamW, AdamWConfig};
use super::run::{
    RUN_FORMAT, link_last, load_checkpoint, prune, read_history, save_best, save_checkpoint,
    trainable_params, write_history,
};
use super::seeds::{dropout_seed, epoch_plan};
use super::{
    EpochRecord, INIT_MODEL, LAST_CHECKPOINT, RUN_FILE, RunFile, Start, TrainData, TrainEvent,
    TrainOptions, TrainOutcome, TrainState, checkpoint_name, words_for,
};
use crate::eval::{self, EvalOptions, EvalResult};
use crate::model_file::{Model, Provenance};
use crate::net::bce_with_logits_loss;
use crate::preprocess::{self, EncodedCommand};
use regseg_text::model_header::TrainedOn;
use regseg_text::train_schedule::{EpochMetrics, TrainSchedule};

/// A run in progress: the model, the optimiser, the position and the history.
pub(super) struct Session<'a> {
    run_dir: &'a Path,
    data: &'a TrainData<'a>,
    options: &'a TrainOptions,
    model: Model,
    opt: AdamW,
    state: TrainState,
    records: Vec<EpochRecord>,
    /// The training samples, shared with the loader thread.
    train: Arc<Vec<DataSample>>,
    /// Each training sample's command, encoded once.
    commands: Vec<EncodedCommand>,
    /// `last.safetensors`.
    last_path: PathBuf,
    /// The backbone's features of the training and validation images.
    train_features: FeatureStore,
    val_features: FeatureStore,
}

/// What an epoch's batches leave for the rest of the epoch.
pub(super) struct Trained {
    train_loss: f64,
    /// The rate of the epoch's last batch.
    lr_last: f64,
}

/// The validation step's result and its wall seconds (`None` without validation data).
pub(super) struct Validation {
    result: Option<EvalResult>,
    seconds: f64,
}

fn mean(sum: f64, n: u64) -> f64 {
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

impl<'a> Session<'a> {
    /// Step 1: a fresh run or a resumed one, ready for its next batch.
    pub(super) fn open(
        run_dir: &'a Path,
        start: Start,
        data: &'a TrainData<'a>,
        options: &'a TrainOptions,
        on_event: &mut dyn FnMut(&TrainEvent<'_>),
    ) -> anyhow::Result<Session<'a>> {
        options.validate()?;
        let train_digest = data::digest(&data.train);
        let val_digest = data::digest(&data.val);
        if data.train.len() < 2 {
            bail!(
                "{} training sample(s): at least 2 are needed (one batch of 2)",
                data.train.len()
            );
        }
        let (model, resume) = match start {
            Start::Fresh(model) => {
                start_fresh(run_dir, &model, data, options, &train_digest, &val_digest)?;
                (*model, false)
            }
            Start::Resume => {
                let run = RunFile::read(run_dir)?;
                if run.train_digest != train_digest || run.val_digest != val_digest {
                    bail!(
                        "the data differs from the run's ({} training and {} validation \
                         samples then, {} and {} now, or other samples): resume with the same \
                         data",
                        run.train_samples,
                        run.val_samples,
                        data.train.len(),
                        data.val.len()
                    );
                }
                let device = crate::device::choose().map_err(anyhow::Error::msg)?;
                (Model::load(&run_dir.join(INIT_MODEL), device)?, true)
            }
        };
        let prep = model.net.config().preprocessing.clone();
        let n_train = data.train.len();
        let batches = epoch_plan(0, 1, n_train, options.batch, 0.0).len();
        let adamw = AdamWConfig {
            weight_decay: options.weight_decay,
            ..Default::default()
        };
        let mut opt = AdamW::new(adamw.clone(), trainable_params(&model.net));
        let state = if resume {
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
        let commands = data
            .train
            .iter()
            .map(|d| preprocess::encode_command(&d.command, &model.vocab, &prep))
            .collect();
        // An eighth of the budget for validation (80 synthetic images take ~80 MiB).
        let cache_bytes = options.feature_cache_mib << 20;
        let train_features = FeatureStore::new(&data.train, cache_bytes - cache_bytes / 8)?;
        let val_features = FeatureStore::new(&data.val, cache_bytes / 8)?;
        Ok(Session {
            train_features,
            val_features,
            run_dir,
            data,
            options,
            model,
            opt,
            state,
            records,
            train: Arc::new(data.train.clone()),
            commands,
            last_path: run_dir.join(LAST_CHECKPOINT),
        })
    }

    /// Finished epochs.
    pub(super) fn epochs_done(&self) -> u64 {
        self.state.epoch
    }

    /// Whether early stopping has already ended the run (a resumed run that had stopped).
    pub(super) fn stopped(&self) -> bool {
        self.state.schedule.stopped()
    }

    pub(super) fn last_checkpoint(&self) -> &Path {
        &self.last_path
    }

    pub(super) fn outcome(&self, interrupted: bool, early_stopped: bool) -> TrainOutcome {
        TrainOutcome {
            epochs: self.state.epoch,
            interrupted,
            early_stopped,
            best: self.state.schedule.best(),
            last_checkpoint: self.last_path.clone(),
        }
    }

    /// Step 2: epoch `epoch`'s batches, from the one the run is at. `None` when `cancel`
    /// was raised: the position is then saved in `last.safetensors`.
    pub(super) fn train_epoch(
        &mut self,
        epoch: u64,
        cancel: &AtomicBool,
        on_event: &mut dyn FnMut(&TrainEvent<'_>),
    ) -> anyhow::Result<Option<Trained>> {
        let options = self.options;
        let seed = self.state.seed;
        let device = self.model.net.device();
        let prep = self.model.net.config().preprocessing.clone();
        let s = prep.image_size;
        let dim = self.model.vocab.dim();
        let plan = epoch_plan(
            seed,
            epoch,
            self.train.len(),
            options.batch,
            options.grayscale,
        );
        let first = self.state.batch.min(plan.len());
        on_event(&TrainEvent::EpochStarted {
            epoch,
            batches: plan.len(),
            first_batch: first,
        });
        let loader = Loader::spawn(
            self.train.clone(),
            plan[first..].to_vec(),
            first,
            prep,
            options.prefetch,
            self.train_features.skip_decoding(),
        );
        let mut lr_last = self.state.schedule.lr();
        loop {
            if cancel.load(Ordering::SeqCst) {
                drop(loader);
                self.state.adamw_steps = self.opt.state().1;
                save_checkpoint(&self.last_path, &self.model.net, &self.opt, &self.state)?;
                on_event(&TrainEvent::Interrupted {
                    epoch,
                    batch: self.state.batch,
                    checkpoint: &self.last_path,
                });
                return Ok(None);
            }
            // Wall time from here: a batch the loader has not finished counts.
            let t0 = Instant::now();
            let Some(batch) = loader.next_batch() else {
                break;
            };
            let batch = batch?;
            let state = &mut self.state;
            let lr = state.schedule.lr();
            if state.batch == 0 {
                state.epoch_lr = lr;
            }
            lr_last = lr;
            tch::manual_seed(dropout_seed(seed, epoch, batch.position));
            let bc: Vec<_> = batch
                .items
                .iter()
                .map(|i| self.commands[i.index].clone())
                .collect();
            let wb = preprocess::word_batch(&bc, dim, device);
            let target = batch.mask_tensor(s).to_device(device);
            let net = &self.model.net;
            let features = self.train_features.batch_features(net, &batch)?;
            let logits =
                net.forward_from_features_t(&features, words_for(net, &wb)?, &wb.mask, true);
            let loss = bce_with_logits_loss(&logits, &target);
            self.opt.zero_grad();
            loss.backward();
            self.opt.step(lr);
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
        Ok(Some(Trained {
            train_loss: mean(self.state.loss_sum, self.state.samples),
            lr_last,
        }))
    }

    /// Step 3: the validation split's loss and metrics (nothing without validation data).
    pub(super) fn validate(
        &mut self,
        epoch: u64,
        on_event: &mut dyn FnMut(&TrainEvent<'_>),
    ) -> anyhow::Result<Validation> {
        let val = &self.data.val;
        if val.is_empty() {
            return Ok(Validation {
                result: None,
                seconds: 0.0,
            });
        }
        on_event(&TrainEvent::Validating {
            epoch,
            samples: val.len(),
        });
        let t0 = Instant::now();
        let result = eval::evaluate_model_with_features(
            &self.model,
            val,
            &EvalOptions {
                batch: self.options.batch,
                threshold: self.options.threshold,
                prefetch: self.options.prefetch,
                cancel: None,
            },
            &mut self.val_features,
            &mut |_, _| {},
        )?;
        Ok(Validation {
            result: Some(result),
            seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// Step 4: the schedule's end of the epoch, its history line, `best.model` when it is
    /// the best so far, and its checkpoint. Returns whether early stopping ends the run.
    pub(super) fn end_epoch(
        &mut self,
        epoch: u64,
        trained: Trained,
        validation: Validation,
        on_event: &mut dyn FnMut(&TrainEvent<'_>),
    ) -> anyhow::Result<bool> {
        let Trained {
            train_loss,
            lr_last,
        } = trained;
        let val = validation.result.as_ref();
        let metrics = EpochMetrics {
            val_loss: val.map_or(train_loss, |v| v.loss),
            val_pgm: val.and_then(|v| v.report.overall.pgm).unwrap_or(f64::NAN),
        };
        let outcome = self.state.schedule.end_epoch(&metrics);
        let state = &self.state;
        let record = EpochRecord {
            epoch,
            train_loss,
            val_loss: val.map(|v| v.loss),
            val_pgm: val.and_then(|v| v.report.overall.pgm),
            val_iou: val.and_then(|v| v.report.overall.iou.first().and_then(|i| i.percent)),
            lr: state.epoch_lr,
            lr_last,
            next_lr: outcome.lr,
            seconds: state.epoch_seconds,
            val_seconds: validation.seconds,
            train_samples: state.samples,
            samples_per_second: state.samples as f64 / state.epoch_seconds.max(1e-9),
            best: outcome.new_best,
            stop: outcome.stop,
        };
        if outcome.new_best {
            self.save_best_model(epoch, &record)?;
        }
        self.records.push(record);
        write_history(self.run_dir, &self.records)?;
        self.checkpoint_epoch(epoch)?;
        on_event(&TrainEvent::Epoch(
            self.records.last().expect("just pushed"),
        ));
        let (th, tm) = self.train_features.stats();
        let (vh, vm) = self.val_features.stats();
        on_event(&TrainEvent::Features {
            hits: th + vh,
            misses: tm + vm,
            bytes: self.train_features.bytes() + self.val_features.bytes(),
        });
        Ok(outcome.stop)
    }

    /// `best.model`: the model as it is after `epoch`, with how it was trained.
    fn save_best_model(&mut self, epoch: u64, record: &EpochRecord) -> anyhow::Result<()> {
        let (data, options) = (self.data, self.options);
        let mut provenance = Provenance::now(
            "train",
            vec![
                format!("run {}", self.run_dir.display()),
                format!("epoch {epoch} of {}", options.epochs),
                format!("data: {}", data.source.describe()),
            ],
        );
        provenance.training = Some(serde_json::json!({
            "epoch": epoch,
            "train_loss": record.train_loss,
            "val_loss": record.val_loss,
            "val_pgm": record.val_pgm,
            "val_iou": record.val_iou,
            "train_samples": data.train.len(),
            "val_samples": data.val.len(),
            "source": data.source,
            "options": options,
            "init": self.model.provenance.clone(),
            // The parent as the run holds it, the state trained on (the digests `run.json`
            // checks on resume) and the samples used.
            "init_model_sha256": file_sha256(&self.run_dir.join(INIT_MODEL)),
            "train_digest": data::digest(&data.train),
            "val_digest": data::digest(&data.val),
            "train_tokens": data.train.iter().map(|s| s.token.as_str()).collect::<Vec<_>>(),
            "val_tokens": data.val.iter().map(|s| s.token.as_str()).collect::<Vec<_>>(),
        }));
        // What it learned from: its starting model's data, then this run's.
        let mut trained_on = self.model.provenance.trained_on.clone().unwrap_or_else(|| {
            vec![TrainedOn {
                data: "the starting model's data (not recorded)".into(),
                imagery: None,
            }]
        });
        trained_on.push(TrainedOn {
            data: data.source.describe(),
            imagery: data.source.imagery(),
        });
        provenance.trained_on = Some(trained_on);
        save_best(self.run_dir, &mut self.model, provenance)
    }

    /// The position moves to the start of the next epoch, written as
    /// `checkpoint-epoch-NNN.safetensors` and linked as `last.safetensors`; older epoch
    /// checkpoints beyond `--keep` are pruned.
    pub(super) fn checkpoint_epoch(&mut self, epoch: u64) -> anyhow::Result<()> {
        let state = &mut self.state;
        state.epoch = epoch;
        state.batch = 0;
        state.loss_sum = 0.0;
        state.samples = 0;
        state.epoch_seconds = 0.0;
        state.epoch_lr = state.schedule.lr();
        state.adamw_steps = self.opt.state().1;
        let path = self.run_dir.join(checkpoint_name(epoch));
        save_checkpoint(&path, &self.model.net, &self.opt, state)?;
        link_last(self.run_dir, &path)?;
        self.last_path = self.run_dir.join(LAST_CHECKPOINT);
        prune(
            self.run_dir,
            epoch,
            self.options.keep,
            state.schedule.best().map(|b| b.0),
        )
    }
}

/// A new run folder: `init.model`, `run.json` and an empty history. Refuses a folder that
/// already holds a run.
fn start_fresh(
    run_dir: &Path,
    model: &Model,
    data: &TrainData<'_>,
    options: &TrainOptions,
    train_digest: &str,
    val_digest: &str,
) -> anyhow::Result<()> {
    if run_dir.join(RUN_FILE).exists() {
        bail!(
            "{} already holds a training run: resume it (--resume) or choose another --out",
            run_dir.display()
        );
    }
    std::fs::create_dir_all(run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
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
        train_digest: train_digest.to_string(),
        val_digest: val_digest.to_string(),
        model: format!(
            "{} ({:?}, {:?}, C = {}, {} words)",
            c.preset,
            c.arch,
            c.backbone,
            c.channels,
            model.vocab.len()
        ),
    };
    regseg_core::atomic_file::write_atomic(
        &run_dir.join(RUN_FILE),
        serde_json::to_string_pretty(&run)?.as_bytes(),
    )
    .with_context(|| format!("writing {}", run_dir.join(RUN_FILE).display()))?;
    write_history(run_dir, &[])
}

/// The SHA-256 of a file's bytes, `None` when it cannot be read.
fn file_sha256(path: &Path) -> Option<String> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).ok()?;
    Some(hex::encode(Sha256::digest(bytes)))
}
