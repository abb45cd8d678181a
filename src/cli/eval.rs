//! `regseg eval`: a model over one split of a project (accepted samples) or RNR folders;
//! prints the paper's tables (overall PGM, Recall@k, IoU, the centre baseline, PGM by
//! action category and by command length, with the paper's numbers beside them for val and
//! Test-RegSeg) and writes them as `eval.json` and `eval.md` into --out. `--noc` adds the
//! scripted annotator, `--plan` the planner over each predicted map.

use std::path::PathBuf;

use anyhow::{Context, bail};

use regseg_core::metrics::{PaperSplit, ReportOptions};
use regseg_core::sample::Split;
use regseg_model::eval::{self, EvalOptions, EvalResult};
use regseg_model::eval_language;
use regseg_model::model_file::Model;
use regseg_model::train::data::DataSource;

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
    let data = super::data_common::load_data(&source, a.json)?;
    let samples = data.split(split, a.max_samples);
    if samples.is_empty() {
        bail!(
            "{} has no {split} samples with a mask{}",
            source.describe(),
            match source {
                DataSource::Project { .. } => " (accepted ones)",
                DataSource::Rnr { .. } => "",
            }
        );
    }
    let groups = eval_language::same_image_groups(&samples)?;
    let mut swapped_out = None;
    let samples = if a.swap_commands {
        let (swapped, left_out) = eval_language::swap_commands(&samples, &groups);
        anyhow::ensure!(
            !swapped.is_empty(),
            "--swap-commands: no image of the split has two different commands"
        );
        swapped_out = Some(left_out);
        swapped
    } else {
        samples
    };
    let groups = if a.swap_commands {
        eval_language::same_image_groups(&samples)?
    } else {
        groups
    };
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let consent = consent(a)?;
    let bar = progress_bar(
        a.json,
        samples.len(),
        "eval [{bar:30}] {pos}/{len} samples · {per_sec} · ETA {eta}",
    );
    let mut progress = |done: usize, _: usize| bar.set_position(done as u64);
    let (result, name): (EvalResult, String) =
        if regseg_model::torchscript::is_torchscript(&a.model) {
            let seg = regseg_model::predict::open(&a.model, device, &consent)?;
            let threshold = a.threshold.unwrap_or(seg.threshold() as f32);
            let opts = EvalOptions {
                batch: a.batch,
                threshold,
                ..Default::default()
            };
            (
                eval::evaluate_segmenter(seg.as_ref(), &samples, &opts, &mut progress)?,
                seg.describe(),
            )
        } else {
            let model = Model::load(&a.model, device)?;
            let threshold = a.threshold.unwrap_or(model.net.config().threshold as f32);
            let opts = EvalOptions {
                batch: a.batch,
                threshold,
                ..Default::default()
            };
            let c = model.net.config();
            let name = format!("{} ({:?})", c.preset, c.arch);
            (
                eval::evaluate_model(&model, &samples, &opts, &mut progress)?,
                name,
            )
        };
    bar.finish_and_clear();
    let noc = if a.noc {
        Some(noc_study(a, &samples, device, &consent)?)
    } else {
        None
    };
    let plan = if a.plan {
        Some(plan_study(a, &samples, device, &consent)?)
    } else {
        None
    };
    let paper = PaperSplit::for_split(split);
    let pairs = eval_language::two_command_pairs(&samples, &groups, &result.outcomes);
    let worst = eval::worst_first(&result, &samples);
    let mut json = report_json(&result, &a.model, &source, split, paper)?;
    if let serde_json::Value::Object(m) = &mut json {
        m.insert("two_command_pairs".into(), serde_json::to_value(&pairs)?);
        m.insert("worst_samples".into(), serde_json::to_value(&worst)?);
        if let Some(n) = &noc {
            m.insert("noc".into(), serde_json::to_value(n)?);
        }
        if let Some(p) = &plan {
            m.insert("plan".into(), serde_json::to_value(p)?);
        }
        if let Some(n) = swapped_out {
            m.insert("swapped_commands".into(), true.into());
            m.insert("left_out_without_another_command".into(), n.into());
        }
    }
    let json = serde_json::to_string_pretty(&json)?;
    let markdown = result.report.to_markdown(&ReportOptions {
        model: name,
        split: paper,
    });
    let pair_line = match pairs.rate {
        Some(r) => format!(
            "Two commands on one image with different regions: both maxima each in its own region in {} of {} pairs ({:.1} %).\n",
            pairs.both_separated,
            pairs.pairs,
            100.0 * r
        ),
        None => "No image has two commands with different regions.\n".into(),
    };
    let swap_line = match swapped_out {
        Some(n) => format!(
            "Commands swapped for another command of the same image ({n} samples without one left out).\n"
        ),
        None => String::new(),
    };
    let noc_md = noc
        .as_ref()
        .map(|n| format!("\n{}", n.to_markdown()))
        .unwrap_or_default();
    let plan_md = plan
        .as_ref()
        .map(|p| {
            let pgm = result.report.overall.pgm.unwrap_or(f64::NAN);
            format!("\n{}", p.to_markdown(pgm))
        })
        .unwrap_or_default();
    let markdown = format!(
        "## Evaluation of {} on {} ({split})\n\n{swap_line}{markdown}\n{pair_line}{noc_md}{plan_md}{} samples in {:.1} s ({:.2} samples/s){}.\n",
        a.model.display(),
        source.describe(),
        result.samples,
        result.seconds,
        result.samples_per_second(),
        if result.loss.is_finite() {
            format!("; mean BCE loss {:.4}", result.loss)
        } else {
            String::new()
        }
    );
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, text) in [("eval.json", &json), ("eval.md", &markdown)] {
            let p = dir.join(name);
            regseg_core::atomic_file::write_atomic(&p, text.as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
        }
    }
    if a.json {
        outln!("{json}")?;
    } else {
        out!("{markdown}")?;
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

/// The report's JSON (with the paper's numbers for val and Test-RegSeg) and what was
/// evaluated: model, data, split, loss, timing.
fn report_json(
    r: &EvalResult,
    model: &std::path::Path,
    source: &DataSource,
    split: Split,
    paper: Option<PaperSplit>,
) -> anyhow::Result<serde_json::Value> {
    let mut v: serde_json::Value = serde_json::from_str(&r.report.to_json(paper))?;
    if let serde_json::Value::Object(m) = &mut v {
        m.insert("model".into(), model.display().to_string().into());
        m.insert("data".into(), serde_json::to_value(source)?);
        m.insert("split".into(), split.as_str().into());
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
    }
    Ok(v)
}

/// The scripted annotator over `samples` with the model's proposals, a progress bar as
/// it goes.
fn noc_study(
    a: &Args,
    samples: &[regseg_model::train::data::DataSample],
    device: tch::Device,
    consent: &regseg_model::torchscript::CodeConsent,
) -> anyhow::Result<regseg_model::noc_study::NocReport> {
    let mut pre = regseg_model::preannotate::Preannotator::open(&a.model, device, consent)?;
    let threshold = a.threshold.unwrap_or(pre.threshold() as f32);
    let bar = progress_bar(
        a.json,
        samples.len(),
        "scripted annotator [{bar:30}] {pos}/{len} samples · ETA {eta}",
    );
    let report = regseg_model::noc_study::run(
        &mut pre,
        samples,
        threshold,
        &regseg_core::scripted_annotator::Script::default(),
        &mut |done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    Ok(report)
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

/// The planner over each sample's predicted map and its ground truth, a progress bar as
/// it goes.
fn plan_study(
    a: &Args,
    samples: &[regseg_model::train::data::DataSample],
    device: tch::Device,
    consent: &regseg_model::torchscript::CodeConsent,
) -> anyhow::Result<regseg_model::plan_study::PlanStudy> {
    let mut pre = regseg_model::preannotate::Preannotator::open(&a.model, device, consent)?;
    let threshold = a.threshold.unwrap_or(pre.threshold() as f32);
    let bar = progress_bar(
        a.json,
        samples.len(),
        "planning [{bar:30}] {pos}/{len} samples · ETA {eta}",
    );
    let study = regseg_model::plan_study::run(&mut pre, samples, threshold, &mut |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    Ok(study)
}

/// The consent to load --model when it is a TorchScript module (said once, on stderr).
fn consent(a: &Args) -> anyhow::Result<regseg_model::torchscript::CodeConsent> {
    super::consent::for_model(&a.model, a.allow_torchscript)
}
