//! A plan for one project sample with the defaults every caller shares: the app's Plan
//! toggle, `regseg plan --sample` and `regseg eval --plan`. The frame's obstacles are the
//! 3-D boxes of every command on the same nuScenes frame; the camera is chosen per record
//! by how well its 3-D box reprojects (`auto`).

use std::collections::HashMap;

use super::calibration::{self, CalibrationChoice};
use super::goal::GoalMode;
use super::rrt_star::PlannerConfig;
use super::steer::Steering;
use super::{DEFAULT_MARGIN, PlanRequest, Region};
use regseg_core::sample::{Box2d, Box3d, Sample};

/// The car's turning radius the defaults plan with, metres.
pub const DEFAULT_RADIUS: f64 = 5.0;

/// What the planner needs of a sample besides its region: its boxes (the camera is chosen
/// by them) and every 3-D box of its frame (the obstacles, its own among them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleFrame {
    pub box3d: Option<Box3d>,
    pub box2d: Option<Box2d>,
    pub boxes: Vec<Box3d>,
}

/// Which box a sample's 3-D box is: its nuScenes box token, else its position.
fn box_key(s: &Sample, b: &Box3d) -> String {
    s.nuscenes
        .box_token
        .clone()
        .unwrap_or_else(|| format!("{:?}", b.translation))
}

/// The 3-D boxes of every frame (nuScenes sample token), each box once; one pass over the
/// samples, so a whole split's frames cost one index.
#[derive(Debug, Default)]
pub struct FrameIndex {
    frames: HashMap<String, Vec<(String, Box3d)>>,
}

impl FrameIndex {
    pub fn new(samples: &[Sample]) -> FrameIndex {
        let mut frames: HashMap<String, Vec<(String, Box3d)>> = HashMap::new();
        for s in samples {
            if let (Some(frame), Some(b)) = (&s.nuscenes.sample_token, &s.box3d) {
                let key = box_key(s, b);
                let boxes = frames.entry(frame.clone()).or_default();
                if !boxes.iter().any(|(k, _)| *k == key) {
                    boxes.push((key, b.clone()));
                }
            }
        }
        FrameIndex { frames }
    }

    /// `sample`'s frame: its own box first, then the others of the same nuScenes sample.
    pub fn frame_of(&self, sample: &Sample) -> SampleFrame {
        let mut boxes: Vec<Box3d> = sample.box3d.iter().cloned().collect();
        let own = sample.box3d.as_ref().map(|b| box_key(sample, b));
        if let Some(others) = sample
            .nuscenes
            .sample_token
            .as_ref()
            .and_then(|f| self.frames.get(f))
        {
            boxes.extend(
                others
                    .iter()
                    .filter(|(k, _)| Some(k) != own.as_ref())
                    .map(|(_, b)| b.clone()),
            );
        }
        SampleFrame {
            box3d: sample.box3d.clone(),
            box2d: sample.box2d,
            boxes,
        }
    }
}

/// `sample`'s frame among `samples` (one sample: the index is built for it alone).
pub fn frame_of(samples: &[Sample], sample: &Sample) -> SampleFrame {
    let same: Vec<Sample> = match &sample.nuscenes.sample_token {
        Some(f) => samples
            .iter()
            .filter(|s| s.nuscenes.sample_token.as_ref() == Some(f))
            .cloned()
            .collect(),
        None => Vec::new(),
    };
    FrameIndex::new(&same).frame_of(sample)
}

/// The default request for a region at `size`: calibration `auto`, Dubins at 5 m with
/// 2,000 iterations and seed 0, the region's centroid as the goal.
pub fn request<'a>(
    frame: &SampleFrame,
    region: Region<'a>,
    threshold: f32,
    size: (u32, u32),
) -> PlanRequest<'a> {
    let mut notes = Vec::new();
    if frame.box3d.is_none() {
        notes.push("the sample has no 3-D box: its referred object is not an obstacle".into());
    }
    PlanRequest {
        camera: calibration::choose(
            CalibrationChoice::Auto,
            frame.box3d.as_ref(),
            frame.box2d.as_ref(),
            size,
        ),
        region,
        threshold,
        boxes: frame.boxes.clone(),
        road: None,
        margin: DEFAULT_MARGIN,
        goal_mode: GoalMode::RegionCentroid,
        planner: PlannerConfig::new(
            Steering::Dubins {
                radius: DEFAULT_RADIUS,
            },
            0,
        ),
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::PlanStatus;
    use regseg_core::mask::Mask;
    use regseg_core::test_fixtures::sample;

    fn with_box(token: &str, frame: &str, box_token: &str, x: f64) -> Sample {
        let mut s = sample(token);
        s.nuscenes.sample_token = Some(frame.to_string());
        s.nuscenes.box_token = Some(box_token.to_string());
        s.box3d = Some(Box3d {
            translation: [x, 0.8, 20.0],
            size: [1.9, 4.5, 1.5],
            rotation: [0.5, 0.5, 0.5, -0.5],
        });
        s
    }

    #[test]
    fn a_frame_is_its_own_box_first_and_each_box_once() {
        let samples = vec![
            with_box("a", "f1", "b1", -3.0),
            with_box("b", "f1", "b2", 3.0),
            with_box("c", "f1", "b1", -3.0),
            with_box("d", "f2", "b3", 0.0),
        ];
        let index = FrameIndex::new(&samples);
        let f = index.frame_of(&samples[1]);
        assert_eq!(
            f.boxes.len(),
            2,
            "b2 (its own, first), b1 once, not f2's box"
        );
        assert_eq!(f.boxes[0].translation[0], 3.0);
        assert_eq!(index.frame_of(&samples[3]).boxes.len(), 1);
        assert_eq!(frame_of(&samples, &samples[1]), f);
    }

    #[test]
    fn an_empty_mask_is_no_goal_and_a_road_patch_is_solved() {
        let s = with_box("a", "f1", "b1", -6.0);
        let empty = Mask::new(1600, 900);
        let frame = frame_of(std::slice::from_ref(&s), &s);
        let req = request(&frame, Region::Mask(&empty), 0.5, (1600, 900));
        assert_eq!(super::super::plan(&req).report.status, PlanStatus::NoGoal);
        // A patch of road ahead, below the horizon: about 12-20 m ahead of the car.
        let mut m = Mask::new(1600, 900);
        for y in 560..600 {
            for x in 700..900 {
                m.set(x, y, true);
            }
        }
        let req = request(&SampleFrame::default(), Region::Mask(&m), 0.5, (1600, 900));
        let out = super::super::plan(&req);
        assert_eq!(out.report.status, PlanStatus::Solved, "{:?}", out.report);
        assert!(out.report.length_m.unwrap() > 5.0);
    }
}
