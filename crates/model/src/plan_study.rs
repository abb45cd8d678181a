//! Whether the model's regions are ones a car can drive to (`regseg eval --plan`): for
//! each sample the planner (`core::plan`, the defaults of `core::plan::for_sample`) runs
//! on the model's probability map, and once on the ground-truth mask for reference. A
//! sample succeeds when the path from the map is solved and its goal, seen through the
//! camera, lies inside the ground-truth region.

use serde::Serialize;

use super::noc_study::truth_and_map;
use super::preannotate::Preannotator;
use super::train::data::DataSample;
use regseg_core::mask::Mask;
use regseg_plan as plan;
use regseg_plan::report::PlanStatus;
use regseg_plan::{PlanOutcome, Region, for_sample};

/// One sample's two plans.
#[derive(Clone, Debug, Serialize)]
pub struct PlanSample {
    pub token: String,
    /// The plan to the model's map.
    pub status: &'static str,
    /// Its goal lies inside the ground-truth region.
    pub goal_in_region: bool,
    pub success: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// The plan to the ground-truth mask.
    pub ground_truth_status: &'static str,
}

#[derive(Clone, Debug, Serialize)]
pub struct PlanStudy {
    pub samples: usize,
    pub threshold: f32,
    /// Share of samples whose map's planned goal lies inside the ground-truth region.
    pub goal_in_region: f64,
    /// Share whose map's plan is solved (reaches its own goal).
    pub solved: f64,
    /// Share solved with the goal inside the ground-truth region.
    pub success: f64,
    /// Share of ground-truth masks the planner solves: the ceiling of `success`.
    pub ground_truth_solved: f64,
    pub seconds: f64,
    pub per_sample: Vec<PlanSample>,
}

/// Whether `outcome`'s goal, projected into the image, falls on a region pixel of `gt`.
pub fn goal_in(outcome: &PlanOutcome, gt: &Mask) -> bool {
    let Some(g) = &outcome.goal else {
        return false;
    };
    let cam = &outcome.report.camera.camera;
    match cam.ground_to_pixel(g.pose.x, g.pose.z) {
        Some((u, v)) if u >= 0.0 && v >= 0.0 => {
            let (x, y) = (u as u32, v as u32);
            x < gt.width() && y < gt.height() && gt.get(x, y)
        }
        _ => false,
    }
}

/// Runs the study over `samples`; `progress(done, total)` after each.
pub fn run(
    pre: &mut Preannotator,
    samples: &[DataSample],
    threshold: f32,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<PlanStudy> {
    let started = std::time::Instant::now();
    let mut per_sample = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let (gt, map) = truth_and_map(pre, s)?;
        let (w, h) = (gt.width(), gt.height());
        let values = map.at_size(w, h);
        let from_map = plan::plan(&for_sample::request(
            &s.frame,
            Region::Map(&values),
            threshold,
            (w, h),
        ));
        let from_gt = plan::plan(&for_sample::request(
            &s.frame,
            Region::Mask(&gt),
            0.5,
            (w, h),
        ));
        let solved = from_map.report.status == PlanStatus::Solved;
        let inside = goal_in(&from_map, &gt);
        per_sample.push(PlanSample {
            token: s.token.clone(),
            status: from_map.report.status.as_str(),
            goal_in_region: inside,
            success: solved && inside,
            length_m: from_map.report.length_m,
            ground_truth_status: from_gt.report.status.as_str(),
        });
        progress(i + 1, samples.len());
    }
    let n = per_sample.len().max(1) as f64;
    let share =
        |f: &dyn Fn(&PlanSample) -> bool| per_sample.iter().filter(|s| f(s)).count() as f64 / n;
    Ok(PlanStudy {
        samples: per_sample.len(),
        threshold,
        goal_in_region: share(&|s| s.goal_in_region),
        solved: share(&|s| s.status == PlanStatus::Solved.as_str()),
        success: share(&|s| s.success),
        ground_truth_solved: share(&|s| s.ground_truth_status == PlanStatus::Solved.as_str()),
        seconds: started.elapsed().as_secs_f64(),
        per_sample,
    })
}

impl PlanStudy {
    /// The summary as a Markdown table, PGM beside it.
    pub fn to_markdown(&self, pgm: f64) -> String {
        format!(
            "### Planning to the model's regions ({} samples, map p >= {}, Dubins RRT* r = 5 m, 2,000 iterations)\n\n\
             | PGM | goal inside the ground truth | path solved | success (solved, goal inside) | ground truth solved |\n\
             |---|---|---|---|---|\n\
             | {:.2} | {:.1} % | {:.1} % | {:.1} % | {:.1} % |\n\n\
             {:.1} s for the plans and the model's maps.\n",
            self.samples,
            self.threshold,
            pgm,
            100.0 * self.goal_in_region,
            100.0 * self.solved,
            100.0 * self.success,
            100.0 * self.ground_truth_solved,
            self.seconds
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_plan::for_sample::SampleFrame;

    #[test]
    fn the_goal_of_a_patch_lies_in_it_and_not_in_another() {
        let patch = |x0: u32, x1: u32| {
            let mut m = Mask::new(1600, 900);
            for y in 560..600 {
                for x in x0..x1 {
                    m.set(x, y, true);
                }
            }
            m
        };
        let here = patch(700, 900);
        let out = plan::plan(&for_sample::request(
            &SampleFrame::default(),
            Region::Mask(&here),
            0.5,
            (1600, 900),
        ));
        assert!(goal_in(&out, &here));
        assert!(!goal_in(&out, &patch(1000, 1200)));
        let none = plan::plan(&for_sample::request(
            &SampleFrame::default(),
            Region::Mask(&Mask::new(1600, 900)),
            0.5,
            (1600, 900),
        ));
        assert!(!goal_in(&none, &here), "no goal is never inside");
    }
}
