//! `regseg preannotate`: a model's proposal for every sample of a queue, into the proposal
//! cache the app reads (`<data home>/proposals/<model sha256>/`), so a team can
//! pre-compute overnight and the annotate view shows each proposal at once.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use serde::Serialize;

use regseg_core::category::Category;
use regseg_core::data_home::data_home;
use regseg_core::project::Project;
use regseg_core::proposal_cache::{ProbabilityMap, ProposalCache};
use regseg_core::queue::{self, QueueFilter, SampleFacts, StateFilter};
use regseg_core::sample::Split;
use regseg_core::sample_state::SampleState;
use regseg_model::preannotate::{Preannotator, image_hash};
use regseg_model::preprocess::load_image;
use regseg_workflow::Workflow;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The project folder.
    pub project: PathBuf,
    /// A regseg model file (or TorchScript module). Default: the shipped demo model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long, help = super::consent::FLAG_HELP)]
    pub allow_torchscript: bool,
    /// Which states: all, todo (unannotated and needs rework), or one state.
    #[arg(long, default_value = "todo")]
    pub state: String,
    /// Only this split.
    #[arg(long, value_parser = parse_split)]
    pub split: Option<Split>,
    /// Only this category (its id, e.g. stop_park).
    #[arg(long, value_parser = parse_category)]
    pub category: Option<Category>,
    /// Only samples whose command or token contains this text.
    #[arg(long, default_value = "")]
    pub filter: String,
    /// Compute again even where a proposal is cached.
    #[arg(long)]
    pub force: bool,
    /// CPU threads for libtorch.
    #[arg(long)]
    pub threads: Option<i32>,
    #[arg(long)]
    pub json: bool,
}

fn parse_split(s: &str) -> Result<Split, String> {
    Split::parse(s).ok_or_else(|| format!("unknown split {s:?} (train, val, test, regseg_test)"))
}

fn parse_category(s: &str) -> Result<Category, String> {
    Category::parse(s).ok_or_else(|| format!("unknown category {s:?}"))
}

fn parse_state(s: &str) -> anyhow::Result<StateFilter> {
    Ok(match s {
        "all" => StateFilter::All,
        "todo" => StateFilter::ToDo,
        other => StateFilter::Only(
            SampleState::ALL
                .into_iter()
                .find(|st| st.id() == other)
                .with_context(|| {
                    format!("unknown state {other:?} (all, todo, unannotated, in_review, needs_rework, accepted)")
                })?,
        ),
    })
}

#[derive(Serialize, Default)]
struct Report {
    model: String,
    model_sha256: String,
    cache: PathBuf,
    samples: usize,
    computed: usize,
    already_cached: usize,
    /// Samples whose image could not be read, with why.
    failed: Vec<String>,
    features_reused: usize,
    seconds: f64,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let state = parse_state(&a.state)?;
    if let Some(t) = a.threads {
        tch::set_num_threads(t.max(1));
    }
    let project = Project::open(&a.project)?;
    let wf = Workflow::open(&project, None)?;
    let filter = QueueFilter {
        state,
        split: a.split,
        category: a.category,
        text: a.filter.clone(),
    };
    let order = queue::build(
        project.samples(),
        |s| SampleFacts {
            state: wf.state().state_of(&s.token),
            category: wf.category_of(&s.token).unwrap_or(s.suggested_category),
            own_rework: false,
        },
        &filter,
    );
    // --model, else the project's (its setting, else models/preannotate.model), else
    // the shipped demo model: what the app would use.
    let choice = match &a.model {
        Some(path) => regseg_core::project_models::ModelChoice {
            path: path.clone(),
            sha256: None,
            origin: "--model",
        },
        None => regseg_core::project_models::choose(project.root(), &wf.state().settings)
            .unwrap_or(regseg_core::project_models::ModelChoice {
                path: regseg_model::preannotate::shipped_demo_model(),
                sha256: None,
                origin: "the shipped demo model",
            }),
    };
    let model_path = choice.path.clone();
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let consent = super::consent::for_model(&model_path, a.allow_torchscript)?;
    let mut pre = Preannotator::open(&model_path, device, &consent)
        .with_context(|| format!("loading the model {}", model_path.display()))?;
    if let Some(want) = &choice.sha256
        && want != pre.digest()
    {
        bail!(
            "{}: this file is not the model {} names (SHA-256 {}, expected {want})",
            model_path.display(),
            choice.origin,
            pre.digest()
        );
    }
    let cache = ProposalCache::new(&data_home()?.join("proposals"), pre.digest());
    let started = Instant::now();
    let mut report = Report {
        model: model_path.display().to_string(),
        model_sha256: pre.digest().to_string(),
        cache: cache.dir().to_path_buf(),
        samples: order.len(),
        ..Report::default()
    };
    let bar = (!a.json).then(|| {
        let b = indicatif::ProgressBar::new(order.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "pre-annotating [{bar:30}] {pos}/{len} · {msg} · {elapsed} · ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    });
    for i in order {
        let sample = &project.samples()[i];
        if let Some(b) = &bar {
            b.inc(1);
        }
        let path = project.image_path(sample);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) => {
                report
                    .failed
                    .push(format!("{}: {}: {e}", sample.token, path.display()));
                continue;
            }
        };
        let hash = image_hash(&bytes);
        if !a.force && cache.contains(&hash, &sample.command) {
            report.already_cached += 1;
            continue;
        }
        let image = match load_image(&path) {
            Ok(img) => img,
            Err(e) => {
                report.failed.push(format!("{}: {e:#}", sample.token));
                continue;
            }
        };
        let proposal = pre.propose(&image, &hash, &sample.command)?;
        report.features_reused += proposal.features_cached as usize;
        let map = ProbabilityMap {
            size: proposal.prediction.size,
            values: proposal.prediction.probabilities,
        };
        cache
            .put(&hash, &sample.command, &map)
            .with_context(|| format!("writing {}", cache.path(&hash, &sample.command).display()))?;
        report.computed += 1;
        if let Some(b) = &bar {
            b.set_message(format!("{} computed", report.computed));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    report.seconds = started.elapsed().as_secs_f64();
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        outln!(
            "{} samples: {} computed ({} on cached image features), {} already cached, {} failed, in {:.1} s\nproposals in {}",
            report.samples,
            report.computed,
            report.features_reused,
            report.already_cached,
            report.failed.len(),
            report.seconds,
            report.cache.display()
        )?;
        for f in &report.failed {
            outln!("failed: {f}")?;
        }
    }
    if report.samples > 0 && report.failed.len() == report.samples {
        bail!(
            "all {} samples failed; the first: {}",
            report.samples,
            report.failed[0]
        );
    }
    Ok(())
}
