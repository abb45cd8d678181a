//! `regseg train`: train an RNR model on a project's accepted samples or on RNR-layout
//! folders, into a run folder (checkpoints every epoch, `best.model`, `history.jsonl`).
//! `--from MODEL --val-share F [--splits ...]` fine-tunes a model on a project's own
//! accepted samples with a share held out to validate (`regseg_model::train::holdout`).
//! Ctrl+C writes a checkpoint and stops (a second Ctrl+C quits at once); `--resume`
//! continues exactly where the run stopped.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use super::output::OutputError;
use regseg_core::sample::Split;
use regseg_model::train::command::{TrainCommand, TrainReporter, TrainSettings};
use regseg_model::train::data::{DataSource, Dataset};
use regseg_model::train::{
    self, EpochRecord, ScheduleKind, TrainEvent, TrainOptions, TrainOutcome,
};

#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// A project: its accepted samples (train split to train, val split to validate).
    #[arg(long, conflicts_with = "rnr")]
    pub project: Option<PathBuf>,
    /// RNR-layout folders (`talk2car_w_rpn_no_duplicates.json`, `imgs/`, masks); may be
    /// given more than once (e.g. a synthetic train and val folder).
    #[arg(long, num_args = 1..)]
    pub rnr: Vec<PathBuf>,
    /// The run folder (checkpoints, best.model, history.jsonl).
    #[arg(long)]
    pub out: PathBuf,
    /// Start from a preset's random weights: demo (default), demo-baseline, demo-colour,
    /// demo-colour-baseline, rnr or rnr-baseline.
    #[arg(long, conflicts_with = "init")]
    pub preset: Option<String>,
    /// Start from a model file (its config, vocabulary and weights): fine-tune it.
    #[arg(long, visible_alias = "from")]
    pub init: Option<PathBuf>,
    /// With --preset: GloVe vectors (text, or a regseg vocabulary file) for the data's
    /// words. Without it a preset gets a learned embedding over the training words.
    #[arg(long, conflicts_with = "init")]
    pub glove: Option<PathBuf>,
    /// With --preset: backbone weights (safetensors, torchvision names).
    #[arg(long, conflicts_with = "init")]
    pub backbone_weights: Option<PathBuf>,
    /// Epochs (default 60). On --resume, a larger number extends the run.
    #[arg(long)]
    pub epochs: Option<u64>,
    /// Batch size (default 64; at least 2).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Learning rate (default 3e-4 for plateau, 1e-4 for poly).
    #[arg(long)]
    pub lr: Option<f64>,
    /// AdamW weight decay (default 5e-3 for plateau, 5e-4 for poly).
    #[arg(long)]
    pub weight_decay: Option<f64>,
    /// poly: the paper's polynomial decay (power 0.5, per batch); plateau (default): the
    /// reference's x0.7 after 2 epochs without a lower validation loss.
    #[arg(long)]
    pub schedule: Option<ScheduleKind>,
    /// RandomGrayscale probability (default 0.3).
    #[arg(long)]
    pub grayscale: Option<f64>,
    /// Seed of the initial weights, the sample order, grayscale and dropout (default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop after N epochs without a lower validation loss; 0 never stops early (default
    /// 8 with plateau, 0 with poly).
    #[arg(long)]
    pub early_stop: Option<u32>,
    /// IoU threshold of the validation metrics (default 0.5).
    #[arg(long)]
    pub threshold: Option<f32>,
    /// Keep only the newest N epoch checkpoints (and the best epoch's); 0 keeps all.
    #[arg(long)]
    pub keep: Option<usize>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Use at most N samples of each split.
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Fine-tune on a project's own samples: hold out this share (0-1) of the accepted
    /// samples of --splits to validate, instead of the val split. A sample's side depends
    /// only on --seed and its token; give the same on --resume.
    #[arg(long)]
    pub val_share: Option<f64>,
    /// With --val-share: the splits whose accepted samples make the pool (default train).
    #[arg(long, value_delimiter = ',', value_parser = parse_split, requires = "val_share")]
    pub splits: Vec<Split>,
    /// CPU threads for libtorch and the image decoders.
    #[arg(long)]
    pub threads: Option<usize>,
    /// MiB of frozen-backbone features kept in memory, so each distinct image goes
    /// through the backbone once a run (default 3072; 0: every time). The weights do not
    /// depend on it; it may change on --resume.
    #[arg(long)]
    pub feature_cache: Option<usize>,
    /// Print the outcome and history as JSON (no progress bar).
    #[arg(long)]
    pub json: bool,
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    if INTERRUPTED.swap(true, Ordering::SeqCst) {
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(130) };
    }
    let msg =
        b"\nregseg: interrupted: writing a checkpoint after this batch (Ctrl+C again quits)\n";
    // SAFETY: write(2) is async-signal-safe; the buffer is valid for its length.
    unsafe {
        libc::write(2, msg.as_ptr().cast(), msg.len());
    }
}

/// Ctrl+C (and SIGTERM) set the flag the training loop checks between batches.
fn install_interrupt_handler() {
    #[cfg(unix)]
    // SAFETY: the handler only touches an atomic and calls async-signal-safe functions.
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

fn source_of(a: &Args) -> Option<DataSource> {
    match (&a.project, a.rnr.is_empty()) {
        (Some(dir), _) => Some(DataSource::Project { dir: dir.clone() }),
        (None, false) => Some(DataSource::Rnr {
            dirs: a.rnr.clone(),
        }),
        (None, true) => None,
    }
}

/// The flags as the library's command.
fn parse_split(s: &str) -> Result<Split, String> {
    Split::parse(s).ok_or_else(|| format!("unknown split {s:?} (train, val, test, regseg_test)"))
}

fn command_of(a: &Args) -> TrainCommand {
    TrainCommand {
        out: a.out.clone(),
        resume: a.resume,
        source: source_of(a),
        preset: a.preset.clone(),
        init: a.init.clone(),
        glove: a.glove.clone(),
        backbone_weights: a.backbone_weights.clone(),
        max_samples: a.max_samples,
        val_share: a.val_share,
        splits: a.splits.clone(),
        settings: TrainSettings {
            epochs: a.epochs,
            batch: a.batch,
            lr: a.lr,
            weight_decay: a.weight_decay,
            schedule: a.schedule,
            grayscale: a.grayscale,
            seed: a.seed,
            early_stop: a.early_stop,
            threshold: a.threshold,
            keep: a.keep,
            feature_cache_mib: a.feature_cache,
        },
    }
}

#[derive(Serialize)]
struct TrainJson {
    run: PathBuf,
    outcome: TrainOutcome,
    history: Vec<EpochRecord>,
}

fn print_epoch(r: &EpochRecord, epochs: u64) -> Result<(), OutputError> {
    let val = match (r.val_loss, r.val_pgm) {
        (Some(l), Some(p)) => format!(
            ", val loss {l:.4}, val PGM {p:.2}%{}",
            r.val_iou
                .map(|i| format!(", IoU {i:.2}%"))
                .unwrap_or_default()
        ),
        _ => String::new(),
    };
    outln!(
        "epoch {}/{epochs}: train loss {:.4}{val}, lr {:.3e}, {:.1} s ({:.2} samples/s){}{}",
        r.epoch,
        r.train_loss,
        r.lr,
        r.seconds + r.val_seconds,
        r.samples_per_second,
        if r.best { " [best]" } else { "" },
        if r.stop { " [early stop]" } else { "" },
    )
}

/// What the run prints as it goes: the start line, an epoch's progress bar, each epoch's
/// line, the backbone's cache, an interruption (nothing under --json).
struct Printer<'a> {
    out: &'a std::path::Path,
    json: bool,
    device: tch::Device,
    /// The run's batch size and epochs, once settled.
    batch: usize,
    epochs: u64,
    bar: Option<indicatif::ProgressBar>,
    loss_sum: f64,
    loss_n: u64,
    /// The first output error stops the printing; the run goes on and it is returned after.
    out_err: Option<OutputError>,
}

impl Printer<'_> {
    fn print(&mut self, e: &TrainEvent<'_>) -> Result<(), OutputError> {
        let epochs = self.epochs;
        match e {
            TrainEvent::Started {
                epoch,
                batch,
                epochs,
                batches,
                train,
                val,
                trainable,
            } => {
                if *epoch > *epochs {
                    outln!(
                        "{} has finished its {epochs} epoch(s); give a larger --epochs to go on",
                        self.out.display()
                    )?;
                    return Ok(());
                }
                outln!(
                    "training {} ({train} training, {val} validation samples; {batches} batches \
                 of {} an epoch; {trainable} trainable parameters) on {:?}; epoch \
                 {epoch}/{epochs}{}",
                    self.out.display(),
                    self.batch,
                    self.device,
                    if *batch > 0 {
                        format!(", from batch {}", batch + 1)
                    } else {
                        String::new()
                    }
                )?;
            }
            TrainEvent::EpochStarted {
                epoch,
                batches,
                first_batch,
            } => {
                let b = indicatif::ProgressBar::new(*batches as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{prefix} [{bar:30}] {pos}/{len} batches · {msg} · {elapsed} · ETA {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                b.set_prefix(format!("epoch {epoch}/{epochs}"));
                b.set_position(*first_batch as u64);
                b.reset_eta();
                self.loss_sum = 0.0;
                self.loss_n = 0;
                self.bar = Some(b);
            }
            TrainEvent::Batch {
                batch, loss, lr, ..
            } => {
                self.loss_sum += loss;
                self.loss_n += 1;
                if let Some(b) = &self.bar {
                    b.set_position(*batch as u64);
                    b.set_message(format!(
                        "loss {loss:.4} (mean {:.4}) · lr {lr:.2e}",
                        self.loss_sum / self.loss_n as f64
                    ));
                }
            }
            TrainEvent::Validating { samples, .. } => {
                if let Some(b) = &self.bar {
                    b.set_message(format!("validating on {samples} samples"));
                }
            }
            TrainEvent::Epoch(r) => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
                print_epoch(r, epochs)?;
            }
            TrainEvent::Features {
                hits,
                misses,
                bytes,
            } => {
                outln!(
                    "  backbone: {misses} image(s) computed, {hits} from the feature cache ({:.0} MiB held)",
                    *bytes as f64 / (1 << 20) as f64
                )?;
            }
            TrainEvent::Interrupted {
                epoch,
                batch,
                checkpoint,
            } => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
                outln!(
                    "interrupted at epoch {epoch}, batch {batch}: checkpoint {}; continue with \
                 `regseg train --out {} --resume`",
                    checkpoint.display(),
                    self.out.display()
                )?;
            }
        }
        Ok(())
    }
}

impl TrainReporter for Printer<'_> {
    fn data_loaded(&mut self, source: &DataSource, data: &Dataset) {
        super::data_common::report_left_out(source, data, self.json);
    }

    fn training_starts(&mut self, options: &TrainOptions) {
        self.batch = options.batch;
        self.epochs = options.epochs;
        install_interrupt_handler();
    }

    fn event(&mut self, e: &TrainEvent<'_>) {
        if self.json || self.out_err.is_some() {
            return;
        }
        if let Err(err) = self.print(e) {
            self.out_err = Some(err);
        }
    }
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    regseg_model::device::set_threads(a.threads);
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let mut printer = Printer {
        out: &a.out,
        json: a.json,
        device,
        batch: 0,
        epochs: 0,
        bar: None,
        loss_sum: 0.0,
        loss_n: 0,
        out_err: None,
    };
    let run = train::command::run_command(&command_of(a), device, &INTERRUPTED, &mut printer)?;
    if let Some(err) = printer.out_err {
        return Err(err.into());
    }
    if let Some(b) = printer.bar.take() {
        b.finish_and_clear();
    }
    let outcome = run.outcome;
    if a.json {
        let j = TrainJson {
            run: a.out.clone(),
            outcome,
            history: train::history(&a.out)?,
        };
        outln!("{}", serde_json::to_string_pretty(&j)?)?;
        return Ok(());
    }
    if !outcome.interrupted {
        outln!(
            "{} after {} epoch(s){}; best.model: {}",
            if outcome.early_stopped {
                "stopped early"
            } else {
                "done"
            },
            outcome.epochs,
            outcome
                .best
                .map(|(e, v)| if run.has_val {
                    format!(" (best epoch {e}: val PGM {v:.2}%)")
                } else {
                    format!(" (best epoch {e}: train loss {v:.4}; no validation samples)")
                })
                .unwrap_or_default(),
            a.out.join(train::BEST_MODEL).display()
        )?;
    }
    if outcome.interrupted {
        // `main` exits 130, the conventional status of a process stopped by SIGINT.
        return Err(super::Ending::Interrupted.into());
    }
    Ok(())
}
