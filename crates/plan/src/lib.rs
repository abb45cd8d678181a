//! The downstream planner (the paper's "Navigation and Planning"): a region in the image
//! is put on the ground through the camera, its centre becomes the goal, and RRT* finds a
//! path for the car around the boxes' footprints. Pure: no egui, no tch.
//!
//! The camera is regseg-core's `camera::Camera` (pinhole with pitch and roll, pixel <->
//! ground); `calibration` (Talk2Car's two front cameras, chosen per record), `boxes` (3-D box corners and footprints),
//! `grid` (the 0.1 m ground grid), `goal`, `geometry` (poses, separating axes), `edt`
//! (distance transform), `world` (what the car may not touch), `steer` (Dubins,
//! Reeds-Shepp, straight lines), `rrt_star`, `parking` (the Hybrid A* manoeuvre when RRT*
//! leaves the goal unreached), `report` (`plan.json`), `map_file` (a probability map
//! file at the image's size), `render` (the path
//! on the image and from above), `for_sample` (a project sample's frame boxes and the
//! default request the app, `regseg plan` and `regseg eval --plan` share).

pub mod boxes;
pub mod calibration;
pub mod edt;
pub mod for_sample;
pub mod geometry;
pub mod goal;
pub mod grid;
pub mod map_file;
pub mod parking;
pub mod render;
pub mod report;
pub mod rrt_star;
pub mod scene_file;
pub mod steer;
pub mod world;

use calibration::ChosenCamera;
use geometry::{OrientedRect, Pose};
use goal::{Goal, GoalMode};
use grid::{GridSpec, GroundGrid, Projection};
use report::{PlanReport, PlanStatus};
use rrt_star::{Planned, PlannerConfig};
use world::{Robot, World};

use regseg_core::mask::Mask;
use regseg_core::sample::Box3d;

/// The region to plan to, as the image has it.
#[derive(Clone, Copy, Debug)]
pub enum Region<'a> {
    Mask(&'a Mask),
    /// Probabilities in [0, 1], row-major at the camera's image size.
    Map(&'a [f32]),
}

/// Everything one plan needs.
#[derive(Clone, Debug)]
pub struct PlanRequest<'a> {
    /// The camera at the region's image size.
    pub camera: ChosenCamera,
    pub region: Region<'a>,
    /// Cells at or above this probability are region.
    pub threshold: f32,
    /// Obstacles: 3-D boxes in the camera frame.
    pub boxes: Vec<Box3d>,
    /// Confine the car to this road mask (image size), when given.
    pub road: Option<&'a Mask>,
    /// Metres every obstacle footprint grows by.
    pub margin: f64,
    pub goal_mode: GoalMode,
    pub planner: PlannerConfig,
    /// Notes the caller wants in the report (e.g. a box it could not read).
    pub notes: Vec<String>,
}

/// Default obstacle margin, metres.
pub const DEFAULT_MARGIN: f64 = 0.3;
/// Default region threshold for probability maps.
pub const DEFAULT_THRESHOLD: f32 = 0.5;

/// The plan and what it was made from (the renderers draw these).
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    pub report: PlanReport,
    pub start: Pose,
    pub goal: Option<Goal>,
    pub planned: Option<Planned>,
    pub grid: GroundGrid,
    pub projection: Projection,
    pub world: World,
    /// Cells at or above this are region.
    pub threshold: f32,
}

/// The start pose: the ego car, straight ahead, its centre just behind the camera.
pub fn start_pose() -> Pose {
    Pose::new(0.0, world::START_Z, std::f64::consts::FRAC_PI_2)
}

/// Builds the world (obstacles, road) for a request.
pub fn build_world(
    req: &PlanRequest,
    projection: &Projection,
    robot: Robot,
    notes: &mut Vec<String>,
) -> World {
    let cam = &req.camera.camera;
    let mut obstacles: Vec<OrientedRect> = Vec::new();
    for (i, b) in req.boxes.iter().enumerate() {
        match boxes::footprint(b, cam) {
            Some(f) => obstacles.push(f.inflated(req.margin)),
            None => notes.push(format!(
                "box {i} has no usable size or rotation: not an obstacle"
            )),
        }
    }
    if robot == Robot::Point {
        // The point stands for the car's centre: keep half its width off everything.
        obstacles = obstacles
            .iter()
            .map(|o| o.inflated(world::CAR_WIDTH / 2.0))
            .collect();
    }
    let off_road = req.road.map(|road| off_road_cells(projection, road));
    World::new(projection.spec, robot, obstacles, off_road)
}

/// Which cells are off the road, from a road mask in the image. The car stands on ground
/// the image does not see (the bottom edge cuts it off, ~4.7 m ahead, wider further up):
/// there the road runs on towards the car, so an unseen cell nearer than its column's
/// first seen cell takes that cell's value. Unseen cells beyond it are off the road.
pub fn off_road_cells(projection: &Projection, road: &Mask) -> Vec<bool> {
    let g = projection.sample_mask(road);
    let spec = projection.spec;
    let mut off: Vec<bool> = g.values.iter().map(|&v| v.is_nan() || v < 0.5).collect();
    for ix in 0..spec.nx {
        let Some(first) = (0..spec.nz).find(|&iz| projection.known(iz * spec.nx + ix)) else {
            continue;
        };
        let value = off[first * spec.nx + ix];
        for iz in 0..first {
            off[iz * spec.nx + ix] = value;
        }
    }
    off
}

/// Plans for one request. Never panics on its input: every failure is a status.
pub fn plan(req: &PlanRequest) -> PlanOutcome {
    let cam = &req.camera.camera;
    let projection = Projection::new(GridSpec::default(), cam);
    let grid = match req.region {
        Region::Mask(m) => projection.sample_mask(m),
        Region::Map(p) => projection.sample_map(p),
    };
    let mut notes = req.notes.clone();
    let robot = match req.planner.steering {
        steer::Steering::Holonomic => Robot::Point,
        _ => Robot::Car,
    };
    let world = build_world(req, &projection, robot, &mut notes);
    let start = start_pose();
    let mut report = PlanReport::new(req, start, notes);
    let finish = |report: PlanReport, goal: Option<Goal>, planned: Option<Planned>| PlanOutcome {
        report,
        start,
        goal,
        planned,
        grid: grid.clone(),
        projection: projection.clone(),
        world: world.clone(),
        threshold: req.threshold,
    };
    if !world.pose_free(&start) {
        report.status = PlanStatus::StartInCollision;
        report.reason =
            Some("an obstacle (with its margin) overlaps the car where it stands".to_string());
        return finish(report, None, None);
    }
    let centre = match (req.goal_mode, req.region) {
        (GoalMode::ImageCentre, region) => {
            region_centre_pixel(region, req.threshold, cam.width, cam.height)
                .and_then(|(u, v)| cam.pixel_to_ground(u, v))
        }
        _ => None,
    };
    let goal = match goal::choose_goal(&grid, req.threshold, &world, &start, req.goal_mode, centre)
    {
        Ok(g) => g,
        Err(reason) => {
            report.status = PlanStatus::NoGoal;
            report.reason = Some(reason);
            return finish(report, None, None);
        }
    };
    let planned = rrt_star::plan(&world, start, goal.pose, &req.planner);
    let planned = parking::or_manoeuvre(&world, start, goal.pose, &req.planner, planned);
    report.set_plan(&goal, &planned);
    finish(report, Some(goal), Some(planned))
}

/// The probability-weighted centre pixel of the region in the image.
fn region_centre_pixel(
    region: Region,
    threshold: f32,
    width: u32,
    height: u32,
) -> Option<(f64, f64)> {
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    let w = width as usize;
    let mut add = |i: usize, p: f64| {
        let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        (sw, su, sv) = (sw + p, su + p * u, sv + p * v);
    };
    match region {
        Region::Mask(m) => m
            .as_bytes()
            .iter()
            .enumerate()
            .filter(|(_, b)| **b != 0)
            .for_each(|(i, _)| add(i, 1.0)),
        Region::Map(p) => p
            .iter()
            .take(w * height as usize)
            .enumerate()
            .filter(|(_, p)| **p >= threshold)
            .for_each(|(i, p)| add(i, *p as f64)),
    }
    (sw > 0.0).then(|| (su / sw, sv / sw))
}
