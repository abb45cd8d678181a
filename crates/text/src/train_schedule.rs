//! Training schedules, pure: learning-rate schedules, early stopping and best-checkpoint
//! tracking, as serde state so that a resumed run continues exactly as an uninterrupted
//! one would (docs/model.md, "Training"). The trainer reads [`TrainSchedule::lr`] before
//! each batch and passes it to its own AdamW step (`model::train::optim::AdamW::step`);
//! tch's optimisers, and their `set_lr`, are not used.
//!
//! - Polynomial decay (the paper: lr 1e-4, "polynomial decay (factor 0.5)"):
//!   `lr_t = min_lr + (lr_0 - min_lr) * (1 - min(t, T) / T) ^ power`, with power 0.5 and
//!   min_lr 0, i.e. PyTorch's `PolynomialLR` in its closed form (PyTorch's `step()`
//!   multiplies ratios epoch by epoch, which can differ from this in the last bits). `t`
//!   counts batches or epochs (`StepUnit`); at `t >= T` the rate is `min_lr`.
//! - Reduce on plateau (the reference code: x0.7 after a validation-loss plateau of 2
//!   epochs): PyTorch's `ReduceLROnPlateau` step for step, in f64 like Python's floats.
//!   Per epoch: if the metric is better than the best (mode min, threshold mode rel:
//!   `metric < best * (1 - threshold)`; abs: `metric < best - threshold`; mode max
//!   mirrored), it becomes the best and the bad-epoch count resets, otherwise the count
//!   grows (a NaN metric is never better); in cooldown the counter ticks down and the
//!   count is zeroed; when the count exceeds `patience` the rate becomes
//!   `max(lr * factor, min_lr)`, applied only if that lowers it by more than `eps`, then
//!   cooldown starts and the count resets. The best starts at +inf (min) / -inf (max). With
//!   patience 2 the rate drops on the third epoch in a row without improvement.
//! - Early stopping (the reference: 8 epochs without improvement): on validation loss
//!   (lower is better) or PGM (higher), an epoch improves when the value beats the best by
//!   more than `min_delta` (the first non-NaN value always does); training stops when
//!   `patience` epochs in a row have not improved.
//! - Best checkpoint: the epoch with the best validation PGM (or loss), tracked the same
//!   way with `min_delta` 0.
//!
//! State floats (rates, bests) are serialised as exact decimal strings ("0.00021",
//! "inf"), because a JSON number may not round-trip bit for bit (and infinity is not a
//! JSON number); they read back from strings or numbers.

use serde::{Deserialize, Serialize};

/// Which way is better for a monitored value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    Min,
    Max,
}

/// A validation value a schedule can watch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Monitor {
    /// Validation loss: lower is better.
    ValLoss,
    /// Validation PGM: higher is better.
    ValPgm,
}

impl Monitor {
    pub fn goal(&self) -> Goal {
        match self {
            Monitor::ValLoss => Goal::Min,
            Monitor::ValPgm => Goal::Max,
        }
    }

    pub fn value(&self, m: &EpochMetrics) -> f64 {
        match self {
            Monitor::ValLoss => m.val_loss,
            Monitor::ValPgm => m.val_pgm,
        }
    }
}

/// What the trainer measured at the end of an epoch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    pub val_loss: f64,
    /// Percent.
    pub val_pgm: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ScheduleError {
    #[error("ReduceLROnPlateau factor must be < 1 (got {0})")]
    Factor(f64),
    #[error("polynomial decay needs at least one step")]
    NoSteps,
    #[error("learning rate must be finite and >= 0 (got {0})")]
    Lr(f64),
}

// ---------------------------------------------------------------------------------------
// Polynomial decay

/// What a polynomial decay step counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepUnit {
    Batch,
    Epoch,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolyDecayConfig {
    pub initial_lr: f64,
    /// T: steps until the rate reaches `min_lr`.
    pub total_steps: u64,
    pub power: f64,
    pub min_lr: f64,
    pub unit: StepUnit,
}

impl PolyDecayConfig {
    /// The paper's: lr 1e-4, power 0.5, per batch over the whole run.
    pub fn paper(total_batches: u64) -> PolyDecayConfig {
        PolyDecayConfig {
            initial_lr: 1e-4,
            total_steps: total_batches,
            power: 0.5,
            min_lr: 0.0,
            unit: StepUnit::Batch,
        }
    }

    /// The rate after `step` steps.
    pub fn lr_at(&self, step: u64) -> f64 {
        let t = step.min(self.total_steps) as f64 / self.total_steps.max(1) as f64;
        self.min_lr + (self.initial_lr - self.min_lr) * (1.0 - t).powf(self.power)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolyDecay {
    pub config: PolyDecayConfig,
    /// Steps taken so far.
    pub step: u64,
}

impl PolyDecay {
    pub fn new(config: PolyDecayConfig) -> Result<PolyDecay, ScheduleError> {
        if config.total_steps == 0 {
            return Err(ScheduleError::NoSteps);
        }
        check_lr(config.initial_lr)?;
        check_lr(config.min_lr)?;
        Ok(PolyDecay { config, step: 0 })
    }

    pub fn lr(&self) -> f64 {
        self.config.lr_at(self.step)
    }

    /// One step done; returns the rate for the next.
    pub fn advance(&mut self) -> f64 {
        self.step += 1;
        self.lr()
    }
}

// ---------------------------------------------------------------------------------------
// ReduceLROnPlateau

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdMode {
    Rel,
    Abs,
}

/// PyTorch's `ReduceLROnPlateau` arguments (its defaults differ: factor 0.1, patience 10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlateauConfig {
    pub initial_lr: f64,
    pub mode: Goal,
    pub factor: f64,
    pub patience: u32,
    pub threshold: f64,
    pub threshold_mode: ThresholdMode,
    pub cooldown: u32,
    pub min_lr: f64,
    pub eps: f64,
}

impl PlateauConfig {
    /// The reference command's: lr 3e-4, x0.7 after 2 epochs of validation-loss plateau.
    pub fn reference() -> PlateauConfig {
        PlateauConfig {
            initial_lr: 3e-4,
            mode: Goal::Min,
            factor: 0.7,
            patience: 2,
            threshold: 1e-4,
            threshold_mode: ThresholdMode::Rel,
            cooldown: 0,
            min_lr: 0.0,
            eps: 1e-8,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReduceLrOnPlateau {
    pub config: PlateauConfig,
    #[serde(with = "exact")]
    lr: f64,
    #[serde(with = "exact")]
    best: f64,
    num_bad_epochs: u32,
    cooldown_counter: u32,
    last_epoch: u64,
}

impl ReduceLrOnPlateau {
    pub fn new(config: PlateauConfig) -> Result<ReduceLrOnPlateau, ScheduleError> {
        // PyTorch: "Factor should be < 1.0."
        if config.factor.is_nan() || config.factor >= 1.0 {
            return Err(ScheduleError::Factor(config.factor));
        }
        check_lr(config.initial_lr)?;
        let best = match config.mode {
            Goal::Min => f64::INFINITY,
            Goal::Max => f64::NEG_INFINITY,
        };
        Ok(ReduceLrOnPlateau {
            lr: config.initial_lr,
            config,
            best,
            num_bad_epochs: 0,
            cooldown_counter: 0,
            last_epoch: 0,
        })
    }

    pub fn lr(&self) -> f64 {
        self.lr
    }

    pub fn best(&self) -> f64 {
        self.best
    }

    pub fn num_bad_epochs(&self) -> u32 {
        self.num_bad_epochs
    }

    pub fn in_cooldown(&self) -> bool {
        self.cooldown_counter > 0
    }

    /// Epochs stepped so far (PyTorch's `last_epoch`).
    pub fn last_epoch(&self) -> u64 {
        self.last_epoch
    }

    fn is_better(&self, a: f64, best: f64) -> bool {
        let c = &self.config;
        match (c.mode, c.threshold_mode) {
            (Goal::Min, ThresholdMode::Rel) => a < best * (1.0 - c.threshold),
            (Goal::Min, ThresholdMode::Abs) => a < best - c.threshold,
            (Goal::Max, ThresholdMode::Rel) => a > best * (c.threshold + 1.0),
            (Goal::Max, ThresholdMode::Abs) => a > best + c.threshold,
        }
    }

    /// `scheduler.step(metric)` at the end of an epoch; returns the rate for the next.
    pub fn step(&mut self, metric: f64) -> f64 {
        self.last_epoch += 1;
        if self.is_better(metric, self.best) {
            self.best = metric;
            self.num_bad_epochs = 0;
        } else {
            self.num_bad_epochs += 1;
        }
        if self.in_cooldown() {
            self.cooldown_counter -= 1;
            self.num_bad_epochs = 0;
        }
        if self.num_bad_epochs > self.config.patience {
            let new_lr = (self.lr * self.config.factor).max(self.config.min_lr);
            if self.lr - new_lr > self.config.eps {
                self.lr = new_lr;
            }
            self.cooldown_counter = self.config.cooldown;
            self.num_bad_epochs = 0;
        }
        self.lr
    }
}

// ---------------------------------------------------------------------------------------
// Best tracking and early stopping

/// The best value so far of a monitored quantity, and when it was reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestTracker {
    pub goal: Goal,
    /// An improvement must beat the best by more than this.
    pub min_delta: f64,
    #[serde(with = "exact_opt")]
    best: Option<f64>,
    best_epoch: Option<u64>,
}

impl BestTracker {
    pub fn new(goal: Goal, min_delta: f64) -> BestTracker {
        BestTracker {
            goal,
            min_delta,
            best: None,
            best_epoch: None,
        }
    }

    pub fn best(&self) -> Option<f64> {
        self.best
    }

    pub fn best_epoch(&self) -> Option<u64> {
        self.best_epoch
    }

    /// Offers `value` measured at `epoch`; true when it is the new best. NaN never is.
    pub fn offer(&mut self, epoch: u64, value: f64) -> bool {
        let better = match self.best {
            _ if value.is_nan() => false,
            None => true,
            Some(b) => match self.goal {
                Goal::Min => value < b - self.min_delta,
                Goal::Max => value > b + self.min_delta,
            },
        };
        if better {
            self.best = Some(value);
            self.best_epoch = Some(epoch);
        }
        better
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EarlyStoppingConfig {
    pub monitor: Monitor,
    pub patience: u32,
    pub min_delta: f64,
}

impl EarlyStoppingConfig {
    /// The reference command's: 8 epochs without a lower validation loss.
    pub fn reference() -> EarlyStoppingConfig {
        EarlyStoppingConfig {
            monitor: Monitor::ValLoss,
            patience: 8,
            min_delta: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EarlyStopping {
    pub config: EarlyStoppingConfig,
    tracker: BestTracker,
    bad_epochs: u32,
    stopped: bool,
}

/// What early stopping decided at the end of an epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EarlyStopStep {
    pub improved: bool,
    pub stop: bool,
}

impl EarlyStopping {
    pub fn new(config: EarlyStoppingConfig) -> EarlyStopping {
        EarlyStopping {
            tracker: BestTracker::new(config.monitor.goal(), config.min_delta),
            config,
            bad_epochs: 0,
            stopped: false,
        }
    }

    /// Epochs in a row without improvement.
    pub fn bad_epochs(&self) -> u32 {
        self.bad_epochs
    }

    pub fn stopped(&self) -> bool {
        self.stopped
    }

    pub fn tracker(&self) -> &BestTracker {
        &self.tracker
    }

    /// The monitored value of `epoch` (1-based); once it says stop it keeps saying so.
    pub fn step(&mut self, epoch: u64, value: f64) -> EarlyStopStep {
        let improved = self.tracker.offer(epoch, value);
        if improved {
            self.bad_epochs = 0;
        } else {
            self.bad_epochs += 1;
        }
        if self.bad_epochs >= self.config.patience {
            self.stopped = true;
        }
        EarlyStopStep {
            improved,
            stop: self.stopped,
        }
    }
}

// ---------------------------------------------------------------------------------------
// The whole schedule

/// Which learning-rate schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LrScheduleConfig {
    Constant { lr: f64 },
    Poly(PolyDecayConfig),
    Plateau(PlateauConfig),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainScheduleConfig {
    pub lr: LrScheduleConfig,
    /// What the plateau schedule watches (PyTorch's `step(metric)` argument).
    pub plateau_monitor: Monitor,
    pub early_stopping: Option<EarlyStoppingConfig>,
    /// What picks the best checkpoint.
    pub checkpoint_monitor: Monitor,
}

impl TrainScheduleConfig {
    /// The paper: lr 1e-4, polynomial decay with power 0.5 over all batches, best
    /// checkpoint by validation PGM, no early stopping (the paper names none).
    pub fn paper(total_batches: u64) -> TrainScheduleConfig {
        TrainScheduleConfig {
            lr: LrScheduleConfig::Poly(PolyDecayConfig::paper(total_batches)),
            plateau_monitor: Monitor::ValLoss,
            early_stopping: None,
            checkpoint_monitor: Monitor::ValPgm,
        }
    }

    /// The reference code's published command: lr 3e-4, x0.7 on a validation-loss plateau
    /// of 2 epochs, early stop after 8 epochs without a lower validation loss, best
    /// checkpoint by validation PGM.
    pub fn reference() -> TrainScheduleConfig {
        TrainScheduleConfig {
            lr: LrScheduleConfig::Plateau(PlateauConfig::reference()),
            plateau_monitor: Monitor::ValLoss,
            early_stopping: Some(EarlyStoppingConfig::reference()),
            checkpoint_monitor: Monitor::ValPgm,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum LrState {
    Constant {
        #[serde(with = "exact")]
        lr: f64,
    },
    Poly(PolyDecay),
    Plateau(ReduceLrOnPlateau),
}

/// What the schedule decided at the end of an epoch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochOutcome {
    /// The epoch just finished (1-based).
    pub epoch: u64,
    /// The rate for the next batch.
    pub lr: f64,
    pub lr_changed: bool,
    /// Save this epoch's weights as the best checkpoint.
    pub new_best: bool,
    pub stop: bool,
}

/// Learning rate, early stopping and best checkpoint together; serialise it into the
/// checkpoint and deserialise it on resume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSchedule {
    pub config: TrainScheduleConfig,
    lr: LrState,
    early_stopping: Option<EarlyStopping>,
    best: BestTracker,
    /// Epochs finished.
    epoch: u64,
    /// Batches finished (all epochs).
    batches: u64,
}

impl TrainSchedule {
    pub fn new(config: TrainScheduleConfig) -> Result<TrainSchedule, ScheduleError> {
        let lr = match &config.lr {
            LrScheduleConfig::Constant { lr } => {
                check_lr(*lr)?;
                LrState::Constant { lr: *lr }
            }
            LrScheduleConfig::Poly(c) => LrState::Poly(PolyDecay::new(c.clone())?),
            LrScheduleConfig::Plateau(c) => LrState::Plateau(ReduceLrOnPlateau::new(c.clone())?),
        };
        Ok(TrainSchedule {
            lr,
            early_stopping: config.early_stopping.clone().map(EarlyStopping::new),
            best: BestTracker::new(config.checkpoint_monitor.goal(), 0.0),
            config,
            epoch: 0,
            batches: 0,
        })
    }

    /// The rate to use for the next batch.
    pub fn lr(&self) -> f64 {
        match &self.lr {
            LrState::Constant { lr } => *lr,
            LrState::Poly(p) => p.lr(),
            LrState::Plateau(p) => p.lr(),
        }
    }

    /// Epochs finished.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Batches finished.
    pub fn batches(&self) -> u64 {
        self.batches
    }

    /// The best checkpoint's epoch and monitored value.
    pub fn best(&self) -> Option<(u64, f64)> {
        Some((self.best.best_epoch()?, self.best.best()?))
    }

    /// Whether early stopping has said stop.
    pub fn stopped(&self) -> bool {
        self.early_stopping.as_ref().is_some_and(|e| e.stopped())
    }

    /// A batch is done; returns the rate for the next one.
    pub fn after_batch(&mut self) -> f64 {
        self.batches += 1;
        if let LrState::Poly(p) = &mut self.lr
            && p.config.unit == StepUnit::Batch
        {
            p.advance();
        }
        self.lr()
    }

    /// An epoch is done and validated.
    pub fn end_epoch(&mut self, metrics: &EpochMetrics) -> EpochOutcome {
        self.epoch += 1;
        let before = self.lr();
        match &mut self.lr {
            LrState::Constant { .. } => {}
            LrState::Poly(p) => {
                if p.config.unit == StepUnit::Epoch {
                    p.advance();
                }
            }
            LrState::Plateau(p) => {
                p.step(self.config.plateau_monitor.value(metrics));
            }
        }
        let lr = self.lr();
        let new_best = self
            .best
            .offer(self.epoch, self.config.checkpoint_monitor.value(metrics));
        let stop = match &mut self.early_stopping {
            Some(e) => e.step(self.epoch, e.config.monitor.value(metrics)).stop,
            None => false,
        };
        EpochOutcome {
            epoch: self.epoch,
            lr,
            lr_changed: lr != before,
            new_best,
            stop,
        }
    }
}

fn check_lr(lr: f64) -> Result<(), ScheduleError> {
    if lr.is_finite() && lr >= 0.0 {
        Ok(())
    } else {
        Err(ScheduleError::Lr(lr))
    }
}

/// f64 as its exact shortest decimal string ("0.00021", "inf", "NaN"); reads strings or
/// numbers.
mod exact {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    #[derive(Deserialize)]
    #[serde(untagged)]
    pub(super) enum Repr {
        Number(f64),
        Text(String),
    }

    impl Repr {
        pub(super) fn value<E: Error>(self) -> Result<f64, E> {
            match self {
                Repr::Number(v) => Ok(v),
                Repr::Text(s) => s
                    .parse()
                    .map_err(|_| E::custom(format!("not a number: {s:?}"))),
            }
        }
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:?}"))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Repr::deserialize(d)?.value()
    }
}

mod exact_opt {
    use serde::{Deserialize, Deserializer, Serializer};

    use super::exact::Repr;

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) => s.serialize_some(&format!("{v:?}")),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<Repr>::deserialize(d)?.map(Repr::value).transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-15 * b.abs().max(1e-30)
    }

    #[test]
    fn polynomial_decay_by_hand() {
        let p = PolyDecayConfig {
            initial_lr: 1e-4,
            total_steps: 4,
            power: 0.5,
            min_lr: 0.0,
            unit: StepUnit::Batch,
        };
        let lrs: Vec<f64> = (0..6).map(|t| p.lr_at(t)).collect();
        let want = [
            1e-4,
            1e-4 * 0.75f64.sqrt(),
            1e-4 * 0.5f64.sqrt(),
            1e-4 * 0.25f64.sqrt(),
            0.0,
            0.0,
        ];
        for (a, b) in lrs.iter().zip(want) {
            assert!(close(*a, b) || (*a == 0.0 && b == 0.0), "{a} vs {b}");
        }
        let with_floor = PolyDecayConfig {
            min_lr: 1e-6,
            power: 1.0,
            ..p.clone()
        };
        assert!(close(with_floor.lr_at(2), 1e-6 + (1e-4 - 1e-6) * 0.5));
        assert_eq!(with_floor.lr_at(100), 1e-6);
        let mut d = PolyDecay::new(p.clone()).unwrap();
        assert_eq!(d.lr(), 1e-4);
        assert_eq!(d.advance(), p.lr_at(1));
        assert_eq!(
            PolyDecay::new(PolyDecayConfig {
                total_steps: 0,
                ..p
            }),
            Err(ScheduleError::NoSteps)
        );
    }

    fn plateau(patience: u32, cooldown: u32) -> ReduceLrOnPlateau {
        ReduceLrOnPlateau::new(PlateauConfig {
            initial_lr: 1.0,
            patience,
            cooldown,
            ..PlateauConfig::reference()
        })
        .unwrap()
    }

    /// Hand-traced with PyTorch's `ReduceLROnPlateau.step` (mode min, rel 1e-4, factor
    /// 0.7, patience 2, cooldown 0): the rate drops on the third bad epoch in a row.
    #[test]
    fn plateau_follows_pytorch_on_a_scripted_loss_sequence() {
        let mut p = plateau(2, 0);
        let losses = [
            1.0, 0.9, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.5, 0.6, 0.6, 0.6,
        ];
        let mut lrs = Vec::new();
        let mut bad = Vec::new();
        for l in losses {
            lrs.push(p.step(l));
            bad.push(p.num_bad_epochs());
        }
        assert_eq!(bad, [0, 0, 1, 2, 0, 1, 2, 0, 0, 1, 2, 0]);
        let want = [
            1.0,
            1.0,
            1.0,
            1.0,
            0.7,
            0.7,
            0.7,
            0.7 * 0.7,
            0.49,
            0.49,
            0.49,
            0.49 * 0.7,
        ];
        for (a, b) in lrs.iter().zip(want) {
            assert!(close(*a, b), "{lrs:?}");
        }
        assert_eq!(p.best(), 0.5);
        assert_eq!(p.last_epoch(), 12);
    }

    #[test]
    fn plateau_relative_threshold_edge() {
        let mut p = plateau(0, 0);
        p.step(1.0);
        // Better only below 1.0 * (1 - 1e-4) = 0.9999.
        assert_eq!(p.step(0.99995), 0.7, "not better: patience 0 drops at once");
        assert_eq!(p.best(), 1.0);
        assert_eq!(p.step(0.99985), 0.7, "better than 0.9999");
        assert_eq!(p.best(), 0.99985);
        // NaN is never better.
        assert!(close(p.step(f64::NAN), 0.49));
    }

    #[test]
    fn plateau_cooldown_max_mode_abs_threshold_min_lr_and_eps() {
        // Cooldown 2: after a drop, two epochs' bad counts are ignored.
        let mut p = plateau(1, 2);
        let lrs: Vec<f64> = [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
            .iter()
            .map(|&l| p.step(l))
            .collect();
        // epoch 1 best; 2 bad=1; 3 bad=2>1 drop, cooldown 2; 4,5 in cooldown;
        // 6 bad=1; 7 bad=2 drop; 8 cooldown.
        assert_eq!(lrs[..3], [1.0, 1.0, 0.7]);
        assert!(close(lrs[5], 0.7) && close(lrs[6], 0.49) && close(lrs[7], 0.49));

        let mut p = ReduceLrOnPlateau::new(PlateauConfig {
            initial_lr: 1.0,
            mode: Goal::Max,
            threshold_mode: ThresholdMode::Abs,
            threshold: 0.5,
            patience: 0,
            min_lr: 0.6,
            ..PlateauConfig::reference()
        })
        .unwrap();
        p.step(10.0);
        assert_eq!(p.step(10.4), 0.7, "10.4 is not > 10 + 0.5");
        assert_eq!(p.step(10.6), 0.7, "better");
        assert_eq!(p.step(0.0), 0.6, "floored at min_lr");
        assert_eq!(p.step(0.0), 0.6, "a change below eps is not applied");

        assert_eq!(
            ReduceLrOnPlateau::new(PlateauConfig {
                factor: 1.0,
                ..PlateauConfig::reference()
            }),
            Err(ScheduleError::Factor(1.0))
        );
    }

    #[test]
    fn early_stopping_after_patience_epochs_without_improvement() {
        let mut e = EarlyStopping::new(EarlyStoppingConfig {
            patience: 3,
            ..EarlyStoppingConfig::reference()
        });
        let losses = [1.0, 0.8, 0.8, 0.9, 0.7, 0.75, 0.71, 0.7, 0.9];
        let steps: Vec<(bool, bool)> = losses
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                let s = e.step(i as u64 + 1, l);
                (s.improved, s.stop)
            })
            .collect();
        assert_eq!(
            steps,
            [
                (true, false),
                (true, false),
                (false, false),
                (false, false),
                (true, false),
                (false, false),
                (false, false),
                (false, true),
                (false, true),
            ]
        );
        assert_eq!(e.tracker().best(), Some(0.7));
        assert_eq!(e.tracker().best_epoch(), Some(5));

        // On PGM (higher is better), with a min_delta.
        let mut e = EarlyStopping::new(EarlyStoppingConfig {
            monitor: Monitor::ValPgm,
            patience: 2,
            min_delta: 0.5,
        });
        assert!(
            e.step(1, f64::NAN)
                == EarlyStopStep {
                    improved: false,
                    stop: false
                }
        );
        assert!(e.step(2, 50.0).improved);
        assert!(!e.step(3, 50.4).improved);
        assert!(e.step(4, 50.6).improved);
        assert!(!e.step(5, 10.0).stop);
        assert!(e.step(6, 10.0).stop);
    }

    #[test]
    fn presets() {
        let r = TrainSchedule::new(TrainScheduleConfig::reference()).unwrap();
        assert_eq!(r.lr(), 3e-4);
        let p = TrainSchedule::new(TrainScheduleConfig::paper(1000)).unwrap();
        assert_eq!(p.lr(), 1e-4);
        assert!(!p.stopped());
    }

    fn metrics(i: u64) -> EpochMetrics {
        // A loss that improves, then plateaus with noise; a PGM that peaks at epoch 7.
        let loss = [
            1.0, 0.8, 0.7, 0.69, 0.7, 0.7, 0.68, 0.7, 0.71, 0.7, 0.69, 0.72, 0.7, 0.7, 0.7, 0.7,
            0.7,
        ];
        let pgm = [
            10.0, 20.0, 30.0, 35.0, 36.0, 36.0, 40.0, 39.0, 38.0, 40.0, 37.0, 36.0, 35.0, 34.0,
            33.0, 32.0, 31.0,
        ];
        EpochMetrics {
            val_loss: loss[i as usize % loss.len()],
            val_pgm: pgm[i as usize % pgm.len()],
        }
    }

    fn run(
        s: &mut TrainSchedule,
        epochs: std::ops::Range<u64>,
        batches: u64,
    ) -> Vec<(EpochOutcome, Vec<f64>)> {
        let mut out = Vec::new();
        for e in epochs {
            let lrs: Vec<f64> = (0..batches).map(|_| s.after_batch()).collect();
            out.push((s.end_epoch(&metrics(e)), lrs));
            if s.stopped() {
                break;
            }
        }
        out
    }

    #[test]
    fn resumed_run_continues_exactly_like_an_uninterrupted_one() {
        for config in [
            TrainScheduleConfig::reference(),
            TrainScheduleConfig::paper(17 * 5),
        ] {
            let mut whole = TrainSchedule::new(config.clone()).unwrap();
            let all = run(&mut whole, 0..17, 5);

            let mut first = TrainSchedule::new(config).unwrap();
            let mut resumed_log = run(&mut first, 0..6, 5);
            let saved = serde_json::to_string(&first).unwrap();
            let mut resumed: TrainSchedule = serde_json::from_str(&saved).unwrap();
            assert_eq!(resumed, first);
            resumed_log.extend(run(&mut resumed, 6..17, 5));
            assert_eq!(resumed_log, all);
            assert_eq!(resumed, whole);
        }
        // The reference run: rate drops on plateaus, best checkpoint at the PGM peak,
        // stops once 8 epochs pass without a lower loss.
        let mut s = TrainSchedule::new(TrainScheduleConfig::reference()).unwrap();
        let log = run(&mut s, 0..40, 1);
        assert_eq!(s.best().map(|b| b.0), Some(7));
        assert!(log.iter().any(|(o, _)| o.lr_changed));
        assert!(s.stopped());
        assert_eq!(log.last().unwrap().0.epoch, 7 + 8);
    }

    #[test]
    fn state_floats_are_exact_strings() {
        let mut p = plateau(0, 0);
        p.step(0.1);
        p.step(0.2);
        let json = serde_json::to_value(&p).unwrap();
        assert_eq!(json["lr"], "0.7");
        assert_eq!(json["best"], "0.1");
        let fresh = serde_json::to_value(plateau(0, 0)).unwrap();
        assert_eq!(fresh["best"], "inf");
        let back: ReduceLrOnPlateau = serde_json::from_value(fresh).unwrap();
        assert_eq!(back.best(), f64::INFINITY);
        // Numbers are read too.
        let mut j = serde_json::to_value(&p).unwrap();
        j["lr"] = serde_json::json!(0.25);
        let back: ReduceLrOnPlateau = serde_json::from_value(j).unwrap();
        assert_eq!(back.lr(), 0.25);
        let t = BestTracker::new(Goal::Max, 0.0);
        let j = serde_json::to_value(&t).unwrap();
        assert!(j["best"].is_null());
        assert_eq!(serde_json::from_value::<BestTracker>(j).unwrap(), t);
    }
}
