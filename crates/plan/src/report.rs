//! `plan.json`: what was planned, from what, and the path every 0.1 m. Numbers are rounded
//! to 0.1 mm (0.0001 rad) so the file is small and the same on every machine.

use serde::Serialize;

use super::PlanRequest;
use super::calibration::ChosenCamera;
use super::geometry::Pose;
use super::goal::Goal;
use super::rrt_star::Planned;
use super::steer::{GoalTolerance, Motion, Steering};

/// Spacing of the path's points, metres.
pub const PATH_STEP: f64 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// The path ends at the goal.
    Solved,
    /// No path reached the goal in the budget: it ends at the node closest to it.
    Approximate,
    /// The region gives no goal (none on the ground, none with room for the car).
    NoGoal,
    /// The car overlaps an obstacle where it stands.
    StartInCollision,
}

impl PlanStatus {
    pub fn as_str(&self) -> &'static str {
        match self {
            PlanStatus::Solved => "solved",
            PlanStatus::Approximate => "approximate",
            PlanStatus::NoGoal => "no_goal",
            PlanStatus::StartInCollision => "start_in_collision",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathPoint {
    /// Metres along the path.
    pub s: f64,
    pub x: f64,
    pub z: f64,
    pub heading: f64,
    /// 1/m, positive turning left.
    pub curvature: f64,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub reverse: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanReport {
    pub status: PlanStatus,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    pub camera: ChosenCamera,
    pub steering: Steering,
    pub seed: u64,
    pub iterations: usize,
    pub nodes: usize,
    /// Poses the parking manoeuvre search expanded, when RRT* left the goal unreached.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parking_expanded: Option<usize>,
    pub obstacles: usize,
    pub margin_m: f64,
    pub confined_to_road: bool,
    pub start: Pose,
    pub goal: Option<Goal>,
    pub goal_tolerance: GoalTolerance,
    pub length_m: Option<f64>,
    /// How far the path's end is from the goal (within the goal tolerance when solved).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_gap_m: Option<f64>,
    /// What a reader should know: the camera choice, boxes skipped, where the region came
    /// from.
    pub notes: Vec<String>,
    pub path: Vec<PathPoint>,
}

pub fn round(v: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    let r = (v * s).round() / s;
    if r == 0.0 { 0.0 } else { r }
}

fn rounded(p: Pose) -> Pose {
    Pose::new(round(p.x, 4), round(p.z, 4), round(p.heading, 4))
}

impl PlanReport {
    pub fn new(req: &PlanRequest, start: Pose, notes: Vec<String>) -> PlanReport {
        let mut notes = notes;
        if let Some(n) = &req.camera.note {
            notes.insert(0, n.clone());
        }
        let mut camera = req.camera.clone();
        camera.residual_px = camera.residual_px.map(|r| round(r, 3));
        PlanReport {
            status: PlanStatus::NoGoal,
            reason: None,
            camera,
            steering: req.planner.steering,
            seed: req.planner.seed,
            iterations: 0,
            nodes: 0,
            parking_expanded: None,
            obstacles: req.boxes.len(),
            margin_m: req.margin,
            confined_to_road: req.road.is_some(),
            start: rounded(start),
            goal: None,
            goal_tolerance: GoalTolerance {
                metres: req.planner.goal_tolerance.metres,
                radians: round(req.planner.goal_tolerance.radians, 4),
            },
            length_m: None,
            goal_gap_m: None,
            notes,
            path: Vec::new(),
        }
    }

    pub fn set_plan(&mut self, goal: &Goal, planned: &Planned) {
        self.status = if planned.solved {
            PlanStatus::Solved
        } else {
            PlanStatus::Approximate
        };
        match (planned.solved, planned.parking_expanded) {
            (false, manoeuvre) => {
                let nor = manoeuvre
                    .map(|n| format!(", nor a parking manoeuvre in {n} poses"))
                    .unwrap_or_default();
                self.reason = Some(format!(
                    "no path reached the goal in {} iterations{nor}: the path ends {:.2} m from it",
                    planned.iterations, planned.goal_gap
                ))
            }
            (true, Some(n)) => self.notes.push(format!(
                "RRT* left the goal unreached in {} iterations; a parking manoeuvre (Hybrid A*, reversing) reached it after {n} poses",
                planned.iterations
            )),
            (true, None) => {}
        }
        self.parking_expanded = planned.parking_expanded;
        self.goal_gap_m = Some(round(planned.goal_gap, 4));
        let mut g = goal.clone();
        g.pose = rounded(g.pose);
        g.centroid = (round(g.centroid.0, 4), round(g.centroid.1, 4));
        g.region_area_m2 = round(g.region_area_m2, 2);
        self.goal = Some(g);
        self.iterations = planned.iterations;
        self.nodes = planned.nodes;
        self.length_m = Some(round(planned.length, 4));
        self.path = sample_path(&planned.motions)
            .into_iter()
            .map(|mut p| {
                p.s = round(p.s, 4);
                p.x = round(p.x, 4);
                p.z = round(p.z, 4);
                p.heading = round(p.heading, 4);
                p.curvature = round(p.curvature, 4);
                p
            })
            .collect();
    }

    pub fn to_json(&self) -> String {
        // A report holds only plain numbers, strings and enums: serialising cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// Points every [`PATH_STEP`] metres along consecutive motions, the end included.
pub fn sample_path(motions: &[Motion]) -> Vec<PathPoint> {
    let mut out = Vec::new();
    let total: f64 = motions.iter().map(Motion::length).sum();
    let n = (total / PATH_STEP).ceil() as usize;
    let (mut m, mut before) = (0usize, 0.0);
    for i in 0..=n {
        let s = (i as f64 * PATH_STEP).min(total);
        while m + 1 < motions.len() && s > before + motions[m].length() {
            before += motions[m].length();
            m += 1;
        }
        let Some(motion) = motions.get(m) else {
            break;
        };
        let p = motion.at(s - before);
        out.push(PathPoint {
            s,
            x: p.pose.x,
            z: p.pose.z,
            heading: p.pose.heading,
            curvature: p.curvature,
            reverse: p.reverse,
        });
    }
    out
}
