//! What the model saves a person, measured as interactive-segmentation papers do: the
//! scripted annotator (`core::scripted_annotator`) corrects each sample's mask until its
//! IoU with the ground truth reaches 90 %, once from an empty mask and once from the
//! model's proposal (`p > threshold`, at the image's size, as the app's "Use as mask"
//! gives it). Strokes and painted pixels per sample, and the share needing no stroke.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;

use super::preannotate::{Preannotator, image_hash};
use super::train::data::DataSample;
use regseg_core::category::Category;
use regseg_core::click_region::{ClickContext, DEFAULT_PRIOR_WEIGHT, Prior, Start};
use regseg_core::horizon::horizon_row;
use regseg_core::mask::Mask;
use regseg_core::paint::superpixel;
use regseg_core::proposal_cache::{ProbabilityMap, mask_from};
use regseg_core::scripted_annotator::{Effort, Primary, Script, correct, correct_with};
use regseg_core::scripted_clicker;
use regseg_core::superpixels::{self, SlicParams};

/// The region tools compared, in the tables' order, and the two starts.
pub const TOOLS: [&str; 3] = ["brush", "superpixel fill", "click"];
pub const STARTS: [&str; 2] = ["empty", "model"];

/// One sample's two corrections.
#[derive(Clone, Debug, Serialize)]
pub struct NocSample {
    pub token: String,
    pub category: &'static str,
    pub from_empty: EffortJson,
    pub from_model: EffortJson,
    /// Each tool from each start, `TOOLS` x `STARTS` in order.
    pub tools: Vec<ToolOutcome>,
}

/// One tool from one start on one sample.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ToolOutcome {
    pub tool: &'static str,
    pub start: &'static str,
    /// Actions to IoU 0.85 and 0.9 (the limit when never reached).
    pub noc85: u32,
    pub noc90: u32,
    pub reached90: bool,
    /// Actions taken and the seconds they took (the tool's own computing).
    pub actions: u32,
    pub seconds: f64,
}

/// One tool from one start over all samples.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ToolSummary {
    pub tool: &'static str,
    pub start: &'static str,
    /// Means over the samples.
    pub noc85: f64,
    pub noc90: f64,
    pub median90: f64,
    /// Share of samples reaching IoU 0.9 within the limit.
    pub reached90: f64,
    pub ms_per_action: f64,
}

/// NoC@90 means of one action category, `TOOLS` x `STARTS` in order.
#[derive(Clone, Debug, Serialize)]
pub struct CategoryNoc {
    pub category: &'static str,
    pub samples: usize,
    pub noc90: Vec<f64>,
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
    pub tools: Vec<ToolSummary>,
    pub by_category: Vec<CategoryNoc>,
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
    image_truth_and_map(pre, s).map(|(_, gt, map)| (gt, map))
}

/// [`truth_and_map`] with the decoded image.
pub fn image_truth_and_map(
    pre: &mut Preannotator,
    s: &DataSample,
) -> anyhow::Result<(image::RgbImage, Mask, ProbabilityMap)> {
    let bytes = regseg_core::confine::read_regular(&s.image)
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
    Ok((image, gt, map))
}

/// Runs the study over `samples`; `progress(done, total)` after each. The model runs
/// one sample at a time; the tools run on a few samples at once (rayon).
pub fn run(
    pre: &mut Preannotator,
    samples: &[DataSample],
    threshold: f32,
    script: &Script,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<NocReport> {
    let mut per_sample = Vec::with_capacity(samples.len());
    let chunk = rayon::current_num_threads().max(1) * 2;
    for group in samples.chunks(chunk) {
        let inputs = group
            .iter()
            .map(|s| image_truth_and_map(pre, s).map(|(img, gt, map)| (s, img, gt, map)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let done: Vec<NocSample> = inputs
            .into_par_iter()
            .map(|(s, img, gt, map)| {
                let (w, h) = (gt.width(), gt.height());
                let start = mask_from(&map, threshold, w, h);
                let t0 = Instant::now();
                let from_empty = correct(&Mask::new(w, h), &gt, script);
                let t1 = Instant::now();
                let from_model = correct(&start, &gt, script);
                let brush = [
                    (from_empty, (t1 - t0).as_secs_f64()),
                    (from_model, t1.elapsed().as_secs_f64()),
                ];
                NocSample {
                    token: s.token.clone(),
                    category: s.category.id(),
                    from_empty: from_empty.into(),
                    from_model: from_model.into(),
                    tools: tools(img.as_raw(), &gt, &start, &map, script, brush),
                }
            })
            .collect();
        per_sample.extend(done);
        progress(per_sample.len(), samples.len());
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
        tools: tool_summaries(&per_sample, script.max_strokes),
        by_category: by_category(&per_sample),
        per_sample,
    })
}

/// Each tool from each start on one sample (`TOOLS` x `STARTS`); the brush's two runs
/// (and their seconds) are done already.
fn tools(
    rgb: &[u8],
    gt: &Mask,
    model_start: &Mask,
    map: &ProbabilityMap,
    script: &Script,
    brush: [(Effort, f64); 2],
) -> Vec<ToolOutcome> {
    let (w, h) = (gt.width(), gt.height());
    let never = AtomicBool::new(false);
    let Ok(sp) = superpixels::compute(rgb, w, h, SlicParams::default(), &never) else {
        return Vec::new();
    };
    let sp = Arc::new(sp);
    let horizon = horizon_row(h);
    let ctx = ClickContext::new(rgb, sp.clone());
    let empty = Mask::new(w, h);
    let limit = script.max_strokes;
    let mut out = Vec::new();
    for tool in TOOLS {
        for start_name in STARTS {
            let start = if start_name == "empty" {
                &empty
            } else {
                model_start
            };
            let outcome = match tool {
                "click" => {
                    // The model start is the proposal as taken: the clicks may reshape it.
                    let prior = (start_name == "model").then_some(Prior {
                        map,
                        weight: DEFAULT_PRIOR_WEIGHT,
                    });
                    let start = Start::first(start, start_name == "model");
                    let t = scripted_clicker::run(&ctx, start, gt, prior, script.target_iou, limit);
                    ToolOutcome {
                        tool,
                        start: start_name,
                        noc85: t.noc(0.85, limit),
                        noc90: t.noc(script.target_iou, limit),
                        reached90: t.reached(script.target_iou),
                        actions: t.clicks.len() as u32,
                        seconds: t.seconds.iter().sum(),
                    }
                }
                _ => {
                    let (e, seconds) = if tool == "brush" {
                        brush[usize::from(start_name == "model")]
                    } else {
                        let primary = Primary::SuperpixelFill {
                            sp: &sp,
                            tolerance: superpixel::DEFAULT_TOLERANCE,
                            horizon,
                        };
                        let t0 = Instant::now();
                        let e = correct_with(start, gt, script, primary);
                        (e, t0.elapsed().as_secs_f64())
                    };
                    ToolOutcome {
                        tool,
                        start: start_name,
                        noc85: e.at_milestone.map_or(limit, |k| k.min(limit)),
                        noc90: if e.reached {
                            e.strokes.min(limit)
                        } else {
                            limit
                        },
                        reached90: e.reached,
                        actions: e.strokes,
                        seconds,
                    }
                }
            };
            out.push(outcome);
        }
    }
    out
}

fn tool_summaries(per_sample: &[NocSample], limit: u32) -> Vec<ToolSummary> {
    let mut rows = Vec::new();
    for (k, (tool, start)) in TOOLS
        .iter()
        .flat_map(|t| STARTS.iter().map(move |s| (*t, *s)))
        .enumerate()
    {
        let got: Vec<&ToolOutcome> = per_sample.iter().filter_map(|s| s.tools.get(k)).collect();
        let n = got.len().max(1) as f64;
        let mut n90: Vec<f64> = got.iter().map(|o| o.noc90.min(limit) as f64).collect();
        let actions: u32 = got.iter().map(|o| o.actions).sum();
        let seconds: f64 = got.iter().map(|o| o.seconds).sum();
        rows.push(ToolSummary {
            tool,
            start,
            noc85: got.iter().map(|o| o.noc85 as f64).sum::<f64>() / n,
            noc90: n90.iter().sum::<f64>() / n,
            median90: spread(&mut n90).median,
            reached90: got.iter().filter(|o| o.reached90).count() as f64 / n,
            ms_per_action: if actions > 0 {
                1000.0 * seconds / actions as f64
            } else {
                0.0
            },
        });
    }
    rows
}

fn by_category(per_sample: &[NocSample]) -> Vec<CategoryNoc> {
    Category::ALL
        .iter()
        .filter_map(|c| {
            let of: Vec<&NocSample> = per_sample.iter().filter(|s| s.category == c.id()).collect();
            if of.is_empty() {
                return None;
            }
            let cols = TOOLS.len() * STARTS.len();
            let noc90 = (0..cols)
                .map(|k| {
                    let v: Vec<f64> = of
                        .iter()
                        .filter_map(|s| s.tools.get(k))
                        .map(|o| o.noc90 as f64)
                        .collect();
                    v.iter().sum::<f64>() / v.len().max(1) as f64
                })
                .collect();
            Some(CategoryNoc {
                category: c.id(),
                samples: of.len(),
                noc90,
            })
        })
        .collect()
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
        ) + &self.tools_markdown()
    }

    /// The tools' table and NoC@90 per category.
    fn tools_markdown(&self) -> String {
        let mut md = format!(
            "\n### Region tools, NoC to IoU 85 % / 90 % (a sample not reaching it counts {})\n\n\
             | tool | start | NoC@85 (mean) | NoC@90 (mean) | NoC@90 (median) | reached 90 % | ms per action |\n\
             |---|---|---|---|---|---|---|\n",
            self.max_strokes
        );
        for t in &self.tools {
            md += &format!(
                "| {} | {} | {:.2} | {:.2} | {:.1} | {:.1} % | {:.1} |\n",
                t.tool,
                t.start,
                t.noc85,
                t.noc90,
                t.median90,
                100.0 * t.reached90,
                t.ms_per_action
            );
        }
        md += "\n### NoC@90 (mean) per action category\n\n| category | samples |";
        for tool in TOOLS {
            for start in STARTS {
                md += &format!(" {tool} ({start}) |");
            }
        }
        md += "\n|---|---|";
        md += &"---|".repeat(TOOLS.len() * STARTS.len());
        md += "\n";
        for c in &self.by_category {
            md += &format!("| {} | {} |", c.category, c.samples);
            for v in &c.noc90 {
                md += &format!(" {v:.2} |");
            }
            md += "\n";
        }
        md
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(k: usize, noc90: u32, reached90: bool) -> ToolOutcome {
        ToolOutcome {
            tool: TOOLS[k / STARTS.len()],
            start: STARTS[k % STARTS.len()],
            noc85: noc90.saturating_sub(1),
            noc90,
            reached90,
            actions: noc90,
            seconds: 0.01 * noc90 as f64,
        }
    }

    fn sample(category: &'static str, nocs: [(u32, bool); 6]) -> NocSample {
        let e = EffortJson {
            strokes: 1,
            painted: 10,
            iou: 0.95,
            reached: true,
        };
        NocSample {
            token: "t".into(),
            category,
            from_empty: e,
            from_model: e,
            tools: nocs
                .iter()
                .enumerate()
                .map(|(k, &(n, r))| outcome(k, n, r))
                .collect(),
        }
    }

    /// The tools' rows: means and medians over the samples with a sample that never got
    /// there counting the limit, the share reaching 0.9, the time per action; and one row
    /// per category that has samples, in the tools' order.
    #[test]
    fn tool_rows_count_a_miss_as_the_limit_and_categories_split_them() {
        let samples = [
            sample(
                "stop_park",
                [
                    (2, true),
                    (1, true),
                    (4, true),
                    (3, true),
                    (20, false),
                    (5, true),
                ],
            ),
            sample(
                "stop_park",
                [
                    (4, true),
                    (1, true),
                    (6, true),
                    (3, true),
                    (20, false),
                    (1, true),
                ],
            ),
            sample(
                "follow",
                [
                    (6, true),
                    (1, true),
                    (8, true),
                    (3, true),
                    (2, true),
                    (3, true),
                ],
            ),
        ];
        let rows = tool_summaries(&samples, 20);
        assert_eq!(rows.len(), 6);
        let click_empty = &rows[4];
        assert_eq!((click_empty.tool, click_empty.start), ("click", "empty"));
        assert!((click_empty.noc90 - 14.0).abs() < 1e-9, "{click_empty:?}");
        assert_eq!(click_empty.median90, 20.0);
        assert!((click_empty.reached90 - 1.0 / 3.0).abs() < 1e-9);
        assert!((click_empty.ms_per_action - 10.0).abs() < 1e-6);
        assert_eq!((rows[0].noc90, rows[0].median90), (4.0, 4.0));
        let cats = by_category(&samples);
        assert_eq!(cats.len(), 2);
        assert_eq!((cats[0].category, cats[0].samples), ("stop_park", 2));
        assert_eq!(cats[0].noc90[4], 20.0);
        assert_eq!(cats[1].noc90[0], 6.0);
    }
}
