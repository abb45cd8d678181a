//! `regseg clicks` (hidden, for studies): the scripted clicker with the click tool on RNR
//! samples from an empty mask, a fixed number of clicks each (not stopping at a target),
//! printed as JSON: per sample the image and mask paths, every click, the IoU after each
//! and the milliseconds each took. `benches/click_region_grabcut_bench.py` drives OpenCV's
//! GrabCut with the same protocol on the same samples from this output.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, bail};
use rayon::prelude::*;
use serde::Serialize;

use regseg_core::click_region::{self, ClickContext, Prompt, Start, Weights};
use regseg_core::mask::Mask;
use regseg_core::sample::Split;
use regseg_core::scripted_annotator::iou;
use regseg_core::scripted_clicker::next_click;
use regseg_core::superpixels::{self, SlicParams};
use regseg_model::train::data::{DataSource, MaskSource};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// RNR-layout folders.
    #[arg(long, num_args = 1.., required = true)]
    pub rnr: Vec<PathBuf>,
    /// val, test, regseg_test or train.
    #[arg(long, default_value = "regseg_test")]
    pub split: String,
    /// At most N samples (the first N of the split, or every --every-th).
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Take every K-th sample of the split.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Clicks per sample.
    #[arg(long, default_value_t = 10)]
    pub clicks: u32,
    /// Stop a sample's clicks once its IoU reaches this (NoC studies; default: never).
    #[arg(long)]
    pub stop_at: Option<f64>,
    /// Only these samples (tokens).
    #[arg(long, value_delimiter = ',')]
    pub tokens: Vec<String>,
    /// Samples at once (1: timings without contention).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Write each sample's final mask as `<token>.png` into this folder.
    #[arg(long)]
    pub masks: Option<PathBuf>,
    /// SLIC grid step for the click tool's superpixels.
    #[arg(long, default_value_t = SlicParams::default().step)]
    pub slic_step: u32,
    /// With --masks: also the mask after every click, as `<token>_<k>.png`.
    #[arg(long)]
    pub every_click: bool,
    /// Start from this model's proposal (as taken, its map as the prior) instead of an
    /// empty mask, as `eval --noc`'s "model" start does.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// With --model: keep each sample's probability map in this folder and read it from
    /// there next time (`<token>.map`).
    #[arg(long, requires = "model")]
    pub maps: Option<PathBuf>,
    /// The engine's weights as JSON (fields of `click_region::Weights`; missing ones
    /// keep their defaults).
    #[arg(long)]
    pub weights: Option<String>,
}

#[derive(Serialize)]
struct ClickJson {
    x: f32,
    y: f32,
    positive: bool,
    /// Offset to the answer it corrected (`click_region::gap`).
    gap: Option<[f32; 2]>,
}

#[derive(Serialize)]
struct SampleJson {
    token: String,
    category: &'static str,
    image: PathBuf,
    mask: Option<PathBuf>,
    width: u32,
    height: u32,
    /// Superpixels and the click context, once per image.
    prepare_ms: f64,
    clicks: Vec<ClickJson>,
    /// IoU after 0, 1, ... clicks.
    ious: Vec<f64>,
    ms: Vec<f64>,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let split = Split::parse(&a.split).with_context(|| format!("--split {:?}", a.split))?;
    anyhow::ensure!(a.every >= 1, "--every must be at least 1");
    let weights: Weights = match &a.weights {
        Some(j) => serde_json::from_str(j).with_context(|| format!("--weights {j}"))?,
        None => Weights::default(),
    };
    let source = DataSource::Rnr {
        dirs: a.rnr.clone(),
    };
    let data = super::data_common::load_data(&source, true)?;
    let samples: Vec<_> = data
        .split(split, None)
        .into_iter()
        .filter(|s| a.tokens.is_empty() || a.tokens.contains(&s.token))
        .step_by(a.every)
        .take(a.max_samples.unwrap_or(usize::MAX))
        .collect();
    if samples.is_empty() {
        bail!("{} has no {split} samples with a mask", source.describe());
    }
    // The model's maps and threshold, as `eval --noc`'s "model" start takes them.
    let maps = match &a.model {
        Some(path) => Some(proposal_maps(a, path, &samples)?),
        None => None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()
        .context("starting the worker threads")?;
    let out: Vec<SampleJson> = pool.install(|| {
        samples
            .par_iter()
            .enumerate()
            .map(|(i, s)| -> anyhow::Result<SampleJson> {
                let bytes = regseg_core::confine::read_regular(&s.image)
                    .with_context(|| format!("reading image {}", s.image.display()))?;
                let img = image::load_from_memory(&bytes)
                    .with_context(|| format!("decoding image {}", s.image.display()))?
                    .to_rgb8();
                let (w, h) = img.dimensions();
                let gt = s.mask.load()?;
                anyhow::ensure!(
                    (gt.width(), gt.height()) == (w, h),
                    "{}: the mask is {} x {}, the image {w} x {h}",
                    s.token,
                    gt.width(),
                    gt.height()
                );
                let t0 = Instant::now();
                let sp = superpixels::compute(
                    img.as_raw(),
                    w,
                    h,
                    SlicParams {
                        step: a.slic_step,
                        ..SlicParams::default()
                    },
                    &AtomicBool::new(false),
                )?;
                let ctx = ClickContext::new(img.as_raw(), Arc::new(sp));
                let prepare_ms = 1000.0 * t0.elapsed().as_secs_f64();
                let map = maps.as_ref().map(|(m, _)| &m[i]);
                let start = match &maps {
                    Some((m, threshold)) => {
                        regseg_core::proposal_cache::mask_from(&m[i], *threshold, w, h)
                    }
                    None => Mask::new(w, h),
                };
                let prior = map.map(|map| click_region::Prior {
                    map,
                    weight: click_region::DEFAULT_PRIOR_WEIGHT,
                });
                let mut mask = start.clone();
                let mut prompt = Prompt::default();
                let mut ious = vec![iou(&mask, &gt)];
                let mut ms = Vec::new();
                for _ in 0..a.clicks {
                    if a.stop_at
                        .is_some_and(|t| ious.last().is_some_and(|&v| v >= t))
                    {
                        break;
                    }
                    let Some(c) = next_click(&mask, &gt) else {
                        break;
                    };
                    prompt.clicks.push(c);
                    let t = Instant::now();
                    // Each click corrects the answer before it, as in the app.
                    let base = Start::first(&start, map.is_some()).next(&mask);
                    mask = click_region::segment_with(&ctx, &prompt, base, prior, &weights);
                    ms.push(1000.0 * t.elapsed().as_secs_f64());
                    ious.push(iou(&mask, &gt));
                    if let (Some(dir), true) = (&a.masks, a.every_click) {
                        std::fs::create_dir_all(dir)
                            .with_context(|| format!("creating {}", dir.display()))?;
                        let p = dir.join(format!("{}_{}.png", s.token, ious.len() - 1));
                        regseg_core::mask_png::write_png_file(&p, &mask)
                            .with_context(|| format!("writing {}", p.display()))?;
                    }
                }
                if let Some(dir) = &a.masks {
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("creating {}", dir.display()))?;
                    let p = dir.join(format!("{}.png", s.token));
                    regseg_core::mask_png::write_png_file(&p, &mask)
                        .with_context(|| format!("writing {}", p.display()))?;
                }
                Ok(SampleJson {
                    token: s.token.clone(),
                    category: s.category.id(),
                    image: s.image.clone(),
                    mask: match &s.mask {
                        MaskSource::File { path } => Some(path.clone()),
                        _ => None,
                    },
                    width: w,
                    height: h,
                    prepare_ms,
                    clicks: prompt
                        .clicks
                        .iter()
                        .map(|c| ClickJson {
                            x: c.x,
                            y: c.y,
                            positive: c.positive,
                            gap: c.gap,
                        })
                        .collect(),
                    ious,
                    ms,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "weights": weights,
            "samples": out,
        }))?
    );
    Ok(())
}

/// Each sample's probability map from `model` and its threshold, read from and kept in
/// `--maps` when given. Kept as the model's f32 values, not the app's 8-bit proposal cache
/// (`core::proposal_cache`), so a run from the kept maps gives what `eval --noc` gives.
fn proposal_maps(
    a: &Args,
    model: &std::path::Path,
    samples: &[regseg_model::train::data::DataSample],
) -> anyhow::Result<(Vec<regseg_core::proposal_cache::ProbabilityMap>, f32)> {
    use regseg_core::proposal_cache::ProbabilityMap;
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let consent = super::consent::for_model(model, false)?;
    let mut pre = regseg_model::preannotate::Preannotator::open(model, device, &consent)
        .with_context(|| format!("loading the model {}", model.display()))?;
    let mut out = Vec::with_capacity(samples.len());
    for s in samples {
        let file = a.maps.as_ref().map(|d| d.join(format!("{}.map", s.token)));
        if let Some(bytes) = file
            .as_ref()
            .and_then(|f| regseg_core::confine::read_regular(f).ok())
        {
            let values: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            let size = (values.len() as f64).sqrt() as usize;
            if size * size == values.len() && size > 0 {
                out.push(ProbabilityMap { size, values });
                continue;
            }
        }
        let (_, _, map) = regseg_model::noc_study::image_truth_and_map(&mut pre, s)?;
        if let Some(f) = &file {
            if let Some(d) = f.parent() {
                std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            }
            let bytes: Vec<u8> = map.values.iter().flat_map(|v| v.to_le_bytes()).collect();
            regseg_core::atomic_file::write_atomic(f, &bytes)
                .with_context(|| format!("writing {}", f.display()))?;
        }
        out.push(map);
    }
    Ok((out, pre.threshold() as f32))
}
