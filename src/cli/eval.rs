//! `regseg eval`: a model over one split of a project (accepted samples) or RNR folders;
//! prints the paper's tables (overall PGM, Recall@k, IoU, the centre baseline, PGM by
//! action category and by command length, with the paper's numbers beside them for val and
//! Test-RegSeg) and writes them as `eval.json` and `eval.md` into --out. `--noc` adds the
//! scripted annotator, `--plan` the planner over each predicted map.

use std::path::PathBuf;

use anyhow::{Context, bail};

use regseg_core::sample::Split;
use regseg_model::data::{DataSource, Dataset};
use regseg_model::eval_command::{EvalCommand, EvalPhase, EvalReporter};
use regseg_model::torchscript::CodeConsent;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A regseg model file, or a TorchScript module with its JSON beside it.
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long, help = super::consent::FLAG_HELP)]
    pub allow_torchscript: bool,
    /// A project: its accepted samples of --split.
    #[arg(long, conflicts_with = "rnr")]
    pub project: Option<PathBuf>,
    /// RNR-layout folders (may be given more than once).
    #[arg(long, num_args = 1..)]
    pub rnr: Vec<PathBuf>,
    /// val, test, regseg_test (Test-RegSeg) or train.
    #[arg(long, default_value = "val")]
    pub split: String,
    /// IoU threshold (default: the model's, 0.5; the reference command used 0.1).
    #[arg(long)]
    pub threshold: Option<f32>,
    /// Folder for eval.json and eval.md (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report as JSON instead of the Markdown tables.
    #[arg(long)]
    pub json: bool,
    /// Evaluate at most N samples (the first N of the split).
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Batch size.
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// CPU threads for libtorch and the image decoders.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace each command by another command of the same image (scored against the
    /// original ground truth): how much the language matters.
    #[arg(long)]
    pub swap_commands: bool,
    /// Also run the scripted annotator (NoC@90): brush and eraser strokes on the largest
    /// error until IoU >= 90 %, from an empty mask and from the model's proposal; and
    /// each region tool the same way (brush, superpixel fill, the click tool with the
    /// scripted clicker): `noc.tools` and NoC@90 per category.
    #[arg(long, conflicts_with = "swap_commands")]
    pub noc: bool,
    /// Also plan a path to each predicted map (Dubins RRT*, `regseg plan`'s defaults):
    /// how often the planned goal lies inside the ground-truth region, and how often the
    /// path is solved with it there, beside PGM.
    #[arg(long, conflicts_with = "swap_commands")]
    pub plan: bool,
}

/// The progress bars of the stages (hidden under --json) and what was left out.
struct Progress {
    json: bool,
    allow_torchscript: bool,
    bar: Option<indicatif::ProgressBar>,
}

impl EvalReporter for Progress {
    fn data_loaded(&mut self, source: &DataSource, data: &Dataset) {
        super::data_common::report_left_out(source, data, self.json);
    }

    fn consent(&mut self, model: &std::path::Path) -> anyhow::Result<CodeConsent> {
        super::consent::for_model(model, self.allow_torchscript)
    }

    fn phase_started(&mut self, phase: EvalPhase, samples: usize) {
        let template = match phase {
            EvalPhase::Evaluating => "eval [{bar:30}] {pos}/{len} samples · {per_sec} · ETA {eta}",
            EvalPhase::ScriptedAnnotator => {
                "scripted annotator [{bar:30}] {pos}/{len} samples · ETA {eta}"
            }
            EvalPhase::Planning => "planning [{bar:30}] {pos}/{len} samples · ETA {eta}",
        };
        self.bar = Some(progress_bar(self.json, samples, template));
    }

    fn progress(&mut self, done: usize) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        }
    }

    fn phase_finished(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// A progress bar over `len` samples (hidden under --json).
fn progress_bar(json: bool, len: usize, template: &str) -> indicatif::ProgressBar {
    let bar = if json {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    regseg_model::device::set_threads(a.threads);
    if let Some(t) = a.threshold {
        anyhow::ensure!((0.0..=1.0).contains(&t), "--threshold {t} is not in [0, 1]");
    }
    anyhow::ensure!(a.batch >= 1, "--batch must be at least 1");
    let split = Split::parse(&a.split).with_context(|| {
        format!(
            "--split {:?}: one of train, val, test, regseg_test",
            a.split
        )
    })?;
    let source = match (&a.project, a.rnr.is_empty()) {
        (Some(dir), _) => DataSource::Project { dir: dir.clone() },
        (None, false) => DataSource::Rnr {
            dirs: a.rnr.clone(),
        },
        (None, true) => bail!("give --project DIR or --rnr DIR"),
    };
    let cmd = EvalCommand {
        model: a.model.clone(),
        source,
        split,
        threshold: a.threshold,
        out: a.out.clone(),
        max_samples: a.max_samples,
        batch: a.batch,
        swap_commands: a.swap_commands,
        noc: a.noc,
        plan: a.plan,
    };
    let mut progress = Progress {
        json: a.json,
        allow_torchscript: a.allow_torchscript,
        bar: None,
    };
    let report = regseg_model::eval_command::run_command(&cmd, &mut progress)?;
    if a.json {
        outln!("{}", report.json)?;
    } else {
        out!("{}", report.markdown)?;
        if let Some(dir) = &a.out {
            outln!(
                "Wrote {} and {}.",
                dir.join("eval.json").display(),
                dir.join("eval.md").display()
            )?;
        }
    }
    Ok(())
}
