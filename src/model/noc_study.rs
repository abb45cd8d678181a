//! What the model saves a person, measured as interactive-segmentation papers do: the
//! scripted annotator (`core::scripted_annotator`) corrects each sample's mask until its
//! IoU with the ground truth reaches 90 %, once from an empty mask and once from the
//! model's proposal (`p > threshold`, at the image's size, as the app's "Use as mask"
//! gives it). Strokes and painted pixels per sample, and the share needing no stroke.

use anyhow::Context;
use serde::Serialize;

use super::preannotate::{Preannotator, image_hash};
use super::train::data::DataSample;
use crate::core::mask::Mask;
use crate::core::proposal_cache::{ProbabilityMap, mask_from};
use crate::core::scripted_annotator::{Effort, Script, correct};

/// One sample's two corrections.
#[derive(Clone, Debug, Serialize)]
pub struct NocSample {
    pub token: String,
    pub from_empty: EffortJson,
    pub from_model: EffortJson,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct EffortJson {
    pub strokes: u32,
    pub painted: u64,
    pub iou: f64,
    pub reached: bool,
}

impl From<Effort> for EffortJson {
    fn from(e: Effort) -> Self {
        EffortJson {
            strokes: e.strokes,
            painted: e.painted,
            iou: e.iou,
            reached: e.reached,
        }
    }
}

/// Median and mean of one measure over the samples.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Spread {
    pub median: f64,
    pub mean: f64,
}

fn spread(v: &mut [f64]) -> Spread {
    if v.is_empty() {
        return Spread {
            median: f64::NAN,
            mean: f64::NAN,
        };
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    };
    Spread {
        median,
        mean: v.iter().sum::<f64>() / n as f64,
    }
}

/// One start's figures.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct StartSummary {
    pub strokes: Spread,
    pub painted: Spread,
    /// Share of samples that reached the target IoU within the stroke limit.
    pub reached: f64,
    /// Share that needed no stroke at all.
    pub no_stroke: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct NocReport {
    pub samples: usize,
    pub target_iou: f64,
    pub max_strokes: u32,
    pub threshold: f32,
    pub from_empty: StartSummary,
    pub from_model: StartSummary,
    pub per_sample: Vec<NocSample>,
}

fn summary(efforts: &[EffortJson]) -> StartSummary {
    let n = efforts.len().max(1) as f64;
    let mut strokes: Vec<f64> = efforts.iter().map(|e| e.strokes as f64).collect();
    let mut painted: Vec<f64> = efforts.iter().map(|e| e.painted as f64).collect();
    StartSummary {
        strokes: spread(&mut strokes),
        painted: spread(&mut painted),
        reached: efforts.iter().filter(|e| e.reached).count() as f64 / n,
        no_stroke: efforts
            .iter()
            .filter(|e| e.strokes == 0 && e.reached)
            .count() as f64
            / n,
    }
}

/// One sample's ground truth (checked to be at the image's size) and the model's map
/// for its image and command: what the scripted annotator and the planner study start from.
pub fn truth_and_map(
    pre: &mut Preannotator,
    s: &DataSample,
) -> anyhow::Result<(Mask, ProbabilityMap)> {
    let bytes = crate::core::confine::read_regular(&s.image)
        .with_context(|| format!("reading image {}", s.image.display()))?;
    let image = image::load_from_memory(&bytes)
        .with_context(|| format!("decoding image {}", s.image.display()))?
        .to_rgb8();
    let gt = s.mask.load()?;
    let (w, h) = image.dimensions();
    anyhow::ensure!(
        (gt.width(), gt.height()) == (w, h),
        "{}: the mask is {} x {}, the image {w} x {h}",
        s.token,
        gt.width(),
        gt.height()
    );
    let proposal = pre.propose(&image, &image_hash(&bytes), &s.command)?;
    let map = ProbabilityMap {
        size: proposal.prediction.size,
        values: proposal.prediction.probabilities,
    };
    Ok((gt, map))
}

/// Runs the study over `samples`; `progress(done, total)` after each.
pub fn run(
    pre: &mut Preannotator,
    samples: &[DataSample],
    threshold: f32,
    script: &Script,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<NocReport> {
    let mut per_sample = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let (gt, map) = truth_and_map(pre, s)?;
        let (w, h) = (gt.width(), gt.height());
        let start = mask_from(&map, threshold, w, h);
        per_sample.push(NocSample {
            token: s.token.clone(),
            from_empty: correct(&Mask::new(w, h), &gt, script).into(),
            from_model: correct(&start, &gt, script).into(),
        });
        progress(i + 1, samples.len());
    }
    let empty: Vec<EffortJson> = per_sample.iter().map(|s| s.from_empty).collect();
    let model: Vec<EffortJson> = per_sample.iter().map(|s| s.from_model).collect();
    Ok(NocReport {
        samples: per_sample.len(),
        target_iou: script.target_iou,
        max_strokes: script.max_strokes,
        threshold,
        from_empty: summary(&empty),
        from_model: summary(&model),
        per_sample,
    })
}

impl NocReport {
    /// The summary as a Markdown table.
    pub fn to_markdown(&self) -> String {
        let row = |name: &str, s: &StartSummary| {
            format!(
                "| {name} | {:.1} | {:.2} | {:.0} | {:.0} | {:.1} % | {:.1} % |\n",
                s.strokes.median,
                s.strokes.mean,
                s.painted.median,
                s.painted.mean,
                100.0 * s.reached,
                100.0 * s.no_stroke
            )
        };
        format!(
            "### Scripted annotator to IoU >= {:.0} % ({} samples, at most {} strokes, proposal p > {})\n\n\
             | start | strokes (median) | strokes (mean) | pixels painted (median) | pixels painted (mean) | reached | no stroke needed |\n\
             |---|---|---|---|---|---|---|\n{}{}",
            100.0 * self.target_iou,
            self.samples,
            self.max_strokes,
            self.threshold,
            row("empty mask", &self.from_empty),
            row("model's proposal", &self.from_model),
        )
    }
}
