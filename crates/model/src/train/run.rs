//! The files of a training run's folder, and reading and writing them:
//! - `run.json` ([`RunFile`]): the options, the data source and digest, sample counts;
//! - `init.model`: the starting model file (config, vocabulary, the frozen backbone);
//! - `checkpoint-epoch-NNN.safetensors` after each epoch, and `last.safetensors` (the
//!   newest, also written when training is interrupted mid-epoch): every variable outside
//!   the frozen backbone (trainable parameters and the BatchNorm statistics of trainable
//!   layers), AdamW's moments (`adamw.m.<name>`, `adamw.v.<name>`), and in the header the
//!   [`TrainState`] (epoch and batch position, schedule state, per-parameter AdamW steps,
//!   seed, the partial epoch's loss sum);
//! - `best.model`: a full model file (usable by `predict` and `eval`) of the best epoch;
//! - `history.jsonl`: one [`EpochRecord`] per finished epoch.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use tch::Tensor;

use super::TrainOptions;
use super::data::DataSource;
use super::optim::{AdamW, AdamWConfig};
use crate::model_file::{self, Model, Provenance};
use crate::net::{Net, is_backbone_name};
use regseg_text::train_schedule::TrainSchedule;

pub const RUN_FILE: &str = "run.json";
pub const INIT_MODEL: &str = "init.model";
pub const LAST_CHECKPOINT: &str = "last.safetensors";
pub const BEST_MODEL: &str = "best.model";
pub const HISTORY: &str = "history.jsonl";
const CHECKPOINT_FORMAT: &str = "regseg-checkpoint";
pub(super) const RUN_FORMAT: &str = "regseg-train-run";
const KEY_STATE: &str = "regseg.train_state";

/// `run.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFile {
    pub format: String,
    pub version: u32,
    pub created: String,
    pub options: TrainOptions,
    pub source: DataSource,
    /// At most this many samples of each split were used.
    pub max_samples: Option<usize>,
    pub train_samples: usize,
    pub val_samples: usize,
    /// `data::digest` of the training samples, then of the validation samples.
    pub train_digest: String,
    pub val_digest: String,
    pub model: String,
}

impl RunFile {
    pub fn read(run_dir: &Path) -> anyhow::Result<RunFile> {
        let path = run_dir.join(RUN_FILE);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "reading {} (is {} a training run?)",
                path.display(),
                run_dir.display()
            )
        })?;
        let run: RunFile =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if run.format != RUN_FORMAT {
            bail!("{}: not a regseg training run", path.display());
        }
        Ok(run)
    }
}

/// Where the run stands: the header of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Finished epochs.
    pub epoch: u64,
    /// Batches finished in epoch `epoch + 1`.
    pub batch: usize,
    pub schedule: TrainSchedule,
    pub adamw: AdamWConfig,
    pub adamw_steps: BTreeMap<String, u64>,
    pub seed: u64,
    pub train_digest: String,
    /// Sum of batch loss x batch size over the partial epoch, and its sample count.
    #[serde(with = "exact")]
    pub loss_sum: f64,
    pub samples: u64,
    /// Training seconds spent in the partial epoch.
    pub epoch_seconds: f64,
    /// The learning rate of the partial epoch's first batch.
    #[serde(with = "exact")]
    pub epoch_lr: f64,
}

/// One line of `history.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    pub epoch: u64,
    pub train_loss: f64,
    pub val_loss: Option<f64>,
    /// Percent.
    pub val_pgm: Option<f64>,
    /// Overall IoU in percent at the run's threshold.
    pub val_iou: Option<f64>,
    /// The learning rate of the epoch's first and last batch, and the next epoch's first.
    pub lr: f64,
    pub lr_last: f64,
    pub next_lr: f64,
    /// Wall seconds of the epoch's batches (waiting for the loader included; a resumed
    /// epoch counts both parts) and of its validation.
    pub seconds: f64,
    pub val_seconds: f64,
    pub train_samples: u64,
    pub samples_per_second: f64,
    /// This epoch is the best so far (written to `best.model`).
    pub best: bool,
    /// Early stopping ended the run after this epoch.
    pub stop: bool,
}

/// The variables a checkpoint holds: everything outside the frozen backbone.
pub(super) fn checkpoint_vars(net: &Net) -> Vec<(String, Tensor)> {
    let mut v: Vec<(String, Tensor)> = net
        .var_store()
        .variables()
        .into_iter()
        .filter(|(n, _)| !is_backbone_name(n))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

pub(super) fn trainable_params(net: &Net) -> Vec<(String, Tensor)> {
    net.var_store()
        .variables()
        .into_iter()
        .filter(|(_, t)| t.requires_grad())
        .collect()
}

pub fn checkpoint_name(epoch: u64) -> String {
    format!("checkpoint-epoch-{epoch:03}.safetensors")
}

pub(super) fn save_checkpoint(
    path: &Path,
    net: &Net,
    opt: &AdamW,
    state: &TrainState,
) -> anyhow::Result<()> {
    let mut tensors = checkpoint_vars(net);
    let (moments, _) = opt.state();
    tensors.extend(moments);
    let metadata = std::collections::HashMap::from([
        ("regseg.format".to_string(), CHECKPOINT_FORMAT.to_string()),
        ("regseg.format_version".to_string(), "1".to_string()),
        (KEY_STATE.to_string(), serde_json::to_string(state)?),
    ]);
    model_file::write_tensors(path, tensors, metadata)
}

/// Reads a checkpoint into the network and optimiser; returns its state.
pub fn load_checkpoint(path: &Path, net: &Net, opt: &mut AdamW) -> anyhow::Result<TrainState> {
    let bytes = model_file::read_file(path)?;
    let meta = model_file::metadata_of(&bytes, path)?;
    if meta.get("regseg.format").map(String::as_str) != Some(CHECKPOINT_FORMAT) {
        bail!("{}: not a regseg training checkpoint", path.display());
    }
    let state: TrainState = serde_json::from_str(
        meta.get(KEY_STATE)
            .with_context(|| format!("{}: no training state", path.display()))?,
    )
    .with_context(|| format!("{}: training state", path.display()))?;
    let st = model_file::parse(&bytes, path)?;
    let expected: Vec<_> = net
        .var_specs()
        .into_iter()
        .filter(|v| !is_backbone_name(&v.name))
        .collect();
    let moments: Vec<String> = st
        .names()
        .into_iter()
        .filter(|n| n.starts_with("adamw."))
        .cloned()
        .collect();
    let ignore: Vec<&str> = moments.iter().map(String::as_str).collect();
    let mismatch = model_file::check(&expected, &st, &ignore);
    if !mismatch.is_empty() {
        bail!(
            "{}: the checkpoint does not match the run's model: {mismatch}",
            path.display()
        );
    }
    let names: Vec<&str> = expected.iter().map(|v| v.name.as_str()).collect();
    model_file::copy_into(net, &st, &names)?;
    opt.load_state(&mut |n| model_file::read_tensor(&st, n), &state.adamw_steps)
        .with_context(|| format!("{}: optimiser state", path.display()))?;
    Ok(state)
}

/// `last.safetensors` as a hard link to `from` (a copy where links do not work), swapped in
/// atomically.
pub(super) fn link_last(run_dir: &Path, from: &Path) -> anyhow::Result<()> {
    let last = run_dir.join(LAST_CHECKPOINT);
    regseg_core::atomic_file::write_atomic_with(&last, |tmp| {
        if std::fs::hard_link(from, tmp).is_err() {
            std::fs::copy(from, tmp)?;
        }
        std::io::Result::Ok(())
    })
    .with_context(|| format!("writing {} from {}", last.display(), from.display()))
}

pub(super) fn read_history(run_dir: &Path) -> anyhow::Result<Vec<EpochRecord>> {
    let path = run_dir.join(HISTORY);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).with_context(|| format!("{}: {l}", path.display())))
        .collect()
}

/// The run's history so far.
pub fn history(run_dir: &Path) -> anyhow::Result<Vec<EpochRecord>> {
    read_history(run_dir)
}

pub(super) fn write_history(run_dir: &Path, records: &[EpochRecord]) -> anyhow::Result<()> {
    let mut out = String::new();
    for r in records {
        out.push_str(&serde_json::to_string(r)?);
        out.push('\n');
    }
    let path = run_dir.join(HISTORY);
    regseg_core::atomic_file::write_atomic(&path, out.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes `best.model`: the model as it is now, under `provenance`.
pub(super) fn save_best(
    run_dir: &Path,
    model: &mut Model,
    provenance: Provenance,
) -> anyhow::Result<()> {
    let init = std::mem::replace(&mut model.provenance, provenance);
    let result = model.save(&run_dir.join(BEST_MODEL));
    model.provenance = init;
    result
}

/// Deletes epoch checkpoints older than the newest `keep` (0: none), sparing the best.
pub(super) fn prune(
    run_dir: &Path,
    epoch: u64,
    keep: usize,
    best: Option<u64>,
) -> anyhow::Result<()> {
    if keep == 0 || epoch <= keep as u64 {
        return Ok(());
    }
    for e in 1..=epoch - keep as u64 {
        if Some(e) == best {
            continue;
        }
        let p = run_dir.join(checkpoint_name(e));
        if p.exists() {
            std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
        }
    }
    Ok(())
}

/// f64 as an exact decimal string (a JSON number may not read back bit for bit).
pub(super) mod exact {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Number(f64),
        Text(String),
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:?}"))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Repr::deserialize(d)? {
            Repr::Number(v) => Ok(v),
            Repr::Text(s) => s
                .parse()
                .map_err(|_| D::Error::custom(format!("not a number: {s:?}"))),
        }
    }
}
