//! What the robot may not touch: obstacle footprints (inflated by a margin), and, when the
//! plan is confined to the road, the ground cells off it. A car pose is checked exactly
//! (separating axes against every obstacle, its outline against the road cells) unless
//! the clearance map proves it free at a glance.

use super::edt;
use super::geometry::{OrientedRect, Pose};
use super::grid::GridSpec;
use super::steer::Motion;
use std::ops::Not;

/// The ego car: 4.8 x 1.9 m.
pub const CAR_LENGTH: f64 = 4.8;
pub const CAR_WIDTH: f64 = 1.9;
/// Where the car's centre starts: nuScenes' CAM_FRONT sits 1.70 m ahead of the rear axle,
/// and a 4.8 m car with a 1.0 m rear overhang has its centre 1.4 m ahead of the axle, so
/// the centre is 0.3 m behind the camera.
pub const START_Z: f64 = -0.3;
/// The start's rear bumper: nothing goes behind it.
const REAR_LIMIT: f64 = START_Z - CAR_LENGTH / 2.0 - 1e-9;
/// Poses along a motion are checked at most this far apart.
pub const CHECK_STEP: f64 = 0.1;
/// The road's edge is kept this far from the car's outline: between two checked poses a
/// corner moves at most CHECK_STEP (1 + 2.58 m / 5 m) = 0.152 m, so it is never more than
/// half that from where it was checked. (Obstacles need no such slack: their margin is
/// larger.)
pub const ROAD_SLACK: f64 = 0.08;

/// What moves: the car's rectangle, or a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Robot {
    Car,
    Point,
}

/// The car's rectangle at a pose (the pose is its centre).
pub fn car_rect(p: &Pose) -> OrientedRect {
    OrientedRect::new(p.x, p.z, p.heading, CAR_LENGTH / 2.0, CAR_WIDTH / 2.0)
}

#[derive(Clone, Debug)]
pub struct World {
    pub spec: GridSpec,
    pub robot: Robot,
    /// Inflated obstacle footprints.
    pub obstacles: Vec<OrientedRect>,
    /// Cells the robot may not enter (off the road), when confined to it.
    pub off_road: Option<Vec<bool>>,
    /// Metres from each cell's centre to the nearest cell an obstacle touches.
    clearance: Vec<f32>,
    /// Metres from each cell's centre to the nearest cell off the road (when confined).
    road_clearance: Option<Vec<f32>>,
    /// The obstacles with their axes worked out once.
    prepared: Vec<Prepared>,
    /// Clearance a disc needs beyond its radius to be free for sure: the point is within
    /// half a cell diagonal of its cell's centre, an obstacle within half a diagonal of
    /// the blocked centre nearest it.
    slack: f64,
    /// Take the clearance map's word when it proves a pose free (off: exact tests only).
    fast: bool,
}

/// An obstacle ready for many tests.
#[derive(Clone, Debug)]
struct Prepared {
    cx: f64,
    cz: f64,
    half_length: f64,
    half_width: f64,
    axes: [(f64, f64); 2],
    reach: f64,
}

/// The car is covered by three discs along its length (each over a third of it): a pose
/// is free at a glance when each disc's centre has clearance beyond its radius.
const DISC_OFFSETS: [f64; 3] = [-CAR_LENGTH / 3.0, 0.0, CAR_LENGTH / 3.0];
fn disc_radius() -> f64 {
    (CAR_LENGTH / 6.0).hypot(CAR_WIDTH / 2.0)
}

impl World {
    /// `obstacles` already inflated; `off_road` one flag per cell of `spec`.
    pub fn new(
        spec: GridSpec,
        robot: Robot,
        obstacles: Vec<OrientedRect>,
        off_road: Option<Vec<bool>>,
    ) -> World {
        let half_diag = spec.cell * std::f64::consts::FRAC_1_SQRT_2;
        let mut blocked = vec![false; spec.len()];
        for o in &obstacles {
            // Every cell the rectangle touches: its centre lies within half a diagonal.
            mark_rect(&spec, &o.inflated(half_diag), &mut blocked);
        }
        let clearance = edt::distance_to_set(&blocked, spec.nx, spec.nz, spec.cell);
        let road_clearance = off_road
            .as_ref()
            .map(|off| edt::distance_to_set(off, spec.nx, spec.nz, spec.cell));
        let prepared = obstacles
            .iter()
            .map(|o| Prepared {
                cx: o.cx,
                cz: o.cz,
                half_length: o.half_length,
                half_width: o.half_width,
                axes: o.axes(),
                reach: o.bound_radius(),
            })
            .collect();
        World {
            spec,
            robot,
            obstacles,
            off_road,
            clearance,
            road_clearance,
            prepared,
            slack: 2.0 * half_diag + 1e-6,
            fast: true,
        }
    }

    /// Clearance (metres) from obstacles and, when confined, the road's edge at a point
    /// in the grid; `None` outside it.
    pub fn clearance_at(&self, x: f64, z: f64) -> Option<f64> {
        self.spec.index(x, z).map(|i| {
            let road = self.road_clearance.as_ref().map_or(f32::INFINITY, |r| r[i]);
            self.clearance[i].min(road) as f64
        })
    }

    /// Whether discs of `radius` at these points are clear of `map` for sure.
    fn discs_clear(&self, map: &[f32], points: &[(f64, f64)], radius: f64) -> bool {
        let need = (radius + self.slack) as f32;
        points
            .iter()
            .all(|&(x, z)| self.spec.index(x, z).is_some_and(|i| map[i] > need))
    }

    fn off_road_at(&self, x: f64, z: f64) -> bool {
        // Between the car's rear and the grid's near edge the grid's first row holds.
        let z = z.max(self.spec.z0 + self.spec.cell / 2.0);
        match (&self.off_road, self.spec.index(x, z)) {
            (Some(off), Some(i)) => off[i],
            _ => false,
        }
    }

    /// Whether a point is inside the planning area: across the grid, not beyond its far
    /// end, and not behind the car's rear where it starts (nothing is known there).
    fn in_bounds(&self, x: f64, z: f64) -> bool {
        x >= self.spec.x0 && x <= self.spec.x_max() && z <= self.spec.z_max() && z >= REAR_LIMIT
    }

    /// Whether the robot at `p` touches nothing.
    pub fn pose_free(&self, p: &Pose) -> bool {
        match self.robot {
            Robot::Point => self.point_free(p.x, p.z),
            Robot::Car => self.car_free(p),
        }
    }

    fn point_free(&self, x: f64, z: f64) -> bool {
        if !self.in_bounds(x, z) {
            return false;
        }
        if self.fast && self.clearance_at(x, z).is_some_and(|c| c > self.slack) {
            return true;
        }
        !self.off_road_at(x, z)
            && !self.prepared.iter().any(|o| {
                let (dx, dz) = (x - o.cx, z - o.cz);
                (dx * o.axes[0].0 + dz * o.axes[0].1).abs() <= o.half_length
                    && (dx * o.axes[1].0 + dz * o.axes[1].1).abs() <= o.half_width
            })
    }

    fn car_free(&self, p: &Pose) -> bool {
        let car = car_rect(p);
        let ca = car.axes();
        let (hl, hw) = (car.half_length, car.half_width);
        let corner = |a: f64, b: f64| {
            (
                p.x + ca[0].0 * a + ca[1].0 * b,
                p.z + ca[0].1 * a + ca[1].1 * b,
            )
        };
        let corners = [
            corner(hl, hw),
            corner(-hl, hw),
            corner(-hl, -hw),
            corner(hl, -hw),
        ];
        if !corners.iter().all(|&(x, z)| self.in_bounds(x, z)) {
            return false;
        }
        let discs = DISC_OFFSETS.map(|d| (p.x + ca[0].0 * d, p.z + ca[0].1 * d));
        let obstacles_clear = self.fast && self.discs_clear(&self.clearance, &discs, disc_radius());
        let road_clear = match &self.road_clearance {
            None => true,
            Some(map) => self.fast && self.discs_clear(map, &discs, disc_radius() + ROAD_SLACK),
        };
        let r = car.bound_radius();
        for o in self.prepared.iter().filter(|_| !obstacles_clear) {
            let reach = r + o.reach;
            if (o.cx - p.x).powi(2) + (o.cz - p.z).powi(2) <= reach * reach
                && separated(&car, &ca, o).not()
            {
                return false;
            }
        }
        if road_clear {
            return true;
        }
        let (gl, gw) = (hl + ROAD_SLACK, hw + ROAD_SLACK);
        let grown = [
            corner(gl, gw),
            corner(-gl, gw),
            corner(-gl, -gw),
            corner(gl, -gw),
        ];
        self.outline_on_road(&grown, p)
    }

    /// Whether the car's outline (and centre) stays on road cells: off-road ground can only
    /// come under the car by crossing its outline. Each edge is walked in steps of half a
    /// cell, striding further where the road clearance proves the stretch ahead on road.
    fn outline_on_road(&self, corners: &[(f64, f64); 4], p: &Pose) -> bool {
        let Some(road) = &self.road_clearance else {
            return true;
        };
        let step = self.spec.cell / 2.0;
        let lookup = |x: f64, z: f64| {
            let z = z.max(self.spec.z0 + self.spec.cell / 2.0);
            self.spec.index(x, z)
        };
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            let (dx, dz) = ((b.0 - a.0) / len, (b.1 - a.1) / len);
            let mut t: f64 = 0.0;
            loop {
                let t_here = t.min(len);
                let (x, z) = (a.0 + dx * t_here, a.1 + dz * t_here);
                let Some(i) = lookup(x, z) else {
                    // Beside the grid: in_bounds already refused it.
                    return false;
                };
                if self.off_road.as_ref().is_some_and(|off| off[i]) {
                    return false;
                }
                if t_here >= len {
                    break;
                }
                t += step.max(road[i] as f64 - self.slack);
            }
        }
        !self.off_road_at(p.x, p.z)
    }

    /// Whether every pose along the motion, at most [`CHECK_STEP`] apart, is free.
    pub fn motion_free(&self, m: &Motion) -> bool {
        m.poses(CHECK_STEP).all(|p| self.pose_free(&p))
    }
}

/// Whether a separating axis (of the car's or the obstacle's edges) parts the two.
fn separated(car: &OrientedRect, ca: &[(f64, f64); 2], o: &Prepared) -> bool {
    let (dx, dz) = (o.cx - car.cx, o.cz - car.cz);
    ca.iter().chain(o.axes.iter()).any(|&(ax, az)| {
        let rc = car.half_length * (ca[0].0 * ax + ca[0].1 * az).abs()
            + car.half_width * (ca[1].0 * ax + ca[1].1 * az).abs();
        let ro = o.half_length * (o.axes[0].0 * ax + o.axes[0].1 * az).abs()
            + o.half_width * (o.axes[1].0 * ax + o.axes[1].1 * az).abs();
        (dx * ax + dz * az).abs() > rc + ro
    })
}

/// Sets the flag of every cell whose centre lies in the rectangle.
pub fn mark_rect(spec: &GridSpec, r: &OrientedRect, flags: &mut [bool]) {
    let c = r.corners();
    let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, z) in &c {
        (x0, x1, z0, z1) = (x0.min(x), x1.max(x), z0.min(z), z1.max(z));
    }
    let ix0 = (((x0 - spec.x0) / spec.cell).floor().max(0.0)) as usize;
    let iz0 = (((z0 - spec.z0) / spec.cell).floor().max(0.0)) as usize;
    let ix1 = (((x1 - spec.x0) / spec.cell).ceil().max(0.0) as usize).min(spec.nx);
    let iz1 = (((z1 - spec.z0) / spec.cell).ceil().max(0.0) as usize).min(spec.nz);
    for iz in iz0..iz1 {
        for ix in ix0..ix1 {
            let i = iz * spec.nx + ix;
            let (x, z) = spec.centre(i);
            if r.contains(x, z) {
                flags[i] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn world(obstacles: Vec<OrientedRect>) -> World {
        World::new(GridSpec::default(), Robot::Car, obstacles, None)
    }

    #[test]
    fn the_fast_path_agrees_with_the_exact_test() {
        let spec = GridSpec::default();
        let off: Vec<bool> = (0..spec.len()).map(|i| spec.centre(i).0 < -4.0).collect();
        for robot in [Robot::Car, Robot::Point] {
            for road in [None, Some(off.clone())] {
                let w = World::new(
                    spec,
                    robot,
                    vec![OrientedRect::new(1.0, 12.0, 0.3, 2.3, 1.0)],
                    road,
                );
                let bare = World {
                    fast: false,
                    ..w.clone()
                };
                for iz in 0..120 {
                    for ix in 0..100 {
                        let p = Pose::new(
                            -6.0 + ix as f64 * 0.1,
                            5.0 + iz as f64 * 0.1,
                            FRAC_PI_2 + 0.2,
                        );
                        assert_eq!(w.pose_free(&p), bare.pose_free(&p), "{robot:?} {p:?}");
                    }
                }
            }
        }
        let w = world(vec![OrientedRect::new(1.0, 12.0, 0.3, 2.3, 1.0)]);
        assert!(w.pose_free(&Pose::new(0.0, START_Z, FRAC_PI_2)));
        assert!(!w.pose_free(&Pose::new(1.0, 12.0, 0.0)));
        assert!(
            !w.pose_free(&Pose::new(24.5, 12.0, FRAC_PI_2)),
            "sticks out of the grid"
        );
        assert!(
            !w.pose_free(&Pose::new(0.0, -1.0, FRAC_PI_2)),
            "behind where it stands"
        );
    }

    #[test]
    fn off_road_cells_under_the_outline_block_the_car() {
        let spec = GridSpec::default();
        let off: Vec<bool> = (0..spec.len()).map(|i| spec.centre(i).0 > 3.0).collect();
        let w = World::new(spec, Robot::Car, vec![], Some(off));
        assert!(w.pose_free(&Pose::new(1.9, 10.0, FRAC_PI_2)));
        assert!(!w.pose_free(&Pose::new(2.2, 10.0, FRAC_PI_2)));
        assert!(
            !w.pose_free(&Pose::new(1.0, 10.0, 0.0)),
            "turned across, its nose is off"
        );
    }
}
