//! Steering functions: the exact shortest motion between two poses for a car that only
//! drives forward (Dubins, `dubins_paths`), one that may also reverse (Reeds-Shepp,
//! `reeds_shepp`), and a holonomic point robot (a straight line). Every motion is kept as
//! a few constant-curvature segments, so one sampler serves all three.

use dubins_paths::SegmentType;
use dubins_paths::f64::{DubinsPath, PosRot};
use serde::Serialize;

use super::geometry::{Pose, wrap_angle};

/// How the robot moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum Steering {
    Dubins {
        radius: f64,
    },
    ReedsShepp {
        radius: f64,
    },
    /// A point that moves in any direction: headings are ignored.
    Holonomic,
}

/// The turning radius the issue asks for, metres.
pub const DEFAULT_RADIUS: f64 = 5.0;

impl Steering {
    pub fn name(&self) -> &'static str {
        match self {
            Steering::Dubins { .. } => "dubins",
            Steering::ReedsShepp { .. } => "reeds_shepp",
            Steering::Holonomic => "holonomic",
        }
    }

    /// The state space's dimension (for the RRT* neighbour count).
    pub fn dimension(&self) -> usize {
        match self {
            Steering::Holonomic => 2,
            _ => 3,
        }
    }

    pub fn radius(&self) -> Option<f64> {
        match *self {
            Steering::Dubins { radius } | Steering::ReedsShepp { radius } => Some(radius),
            Steering::Holonomic => None,
        }
    }

    /// The shortest motion from `a` to `b`; `None` when the poses are not finite.
    pub fn connect(&self, a: Pose, b: Pose) -> Option<Motion> {
        let finite = [a.x, a.z, a.heading, b.x, b.z, b.heading]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return None;
        }
        match *self {
            Steering::Dubins { radius } => dubins(a, b, radius),
            Steering::ReedsShepp { radius } => reeds_shepp(a, b, radius),
            Steering::Holonomic => {
                let (dx, dz) = (b.x - a.x, b.z - a.z);
                let len = dx.hypot(dz);
                let heading = if len > 0.0 { dz.atan2(dx) } else { a.heading };
                let mut m = Motion::empty(Pose::new(a.x, a.z, heading));
                m.push(0.0, len);
                Some(m)
            }
        }
    }

    /// The length of the shortest motion (infinite when there is none).
    pub fn distance(&self, a: Pose, b: Pose) -> f64 {
        match *self {
            Steering::Holonomic => a.distance_to(&b),
            _ => self.connect(a, b).map_or(f64::INFINITY, |m| m.length()),
        }
    }

    /// Whether `p` is within `tol` of the goal pose: metres and radians (headings count
    /// except for the point robot).
    pub fn reached(&self, p: Pose, goal: Pose, tol: GoalTolerance) -> bool {
        let near = p.distance_to(&goal) <= tol.metres;
        match self {
            Steering::Holonomic => near,
            _ => near && wrap_angle(p.heading - goal.heading).abs() <= tol.radians,
        }
    }
}

/// How close to the goal pose counts as there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GoalTolerance {
    pub metres: f64,
    pub radians: f64,
}

impl GoalTolerance {
    /// A parked car is where it should be within a quarter metre and ten degrees.
    pub const PARKED: GoalTolerance = GoalTolerance {
        metres: 0.25,
        radians: 10.0 * std::f64::consts::PI / 180.0,
    };
}

fn dubins(a: Pose, b: Pose, radius: f64) -> Option<Motion> {
    let q0 = PosRot::from_floats(a.x, a.z, a.heading);
    let q1 = PosRot::from_floats(b.x, b.z, b.heading);
    let path = DubinsPath::shortest_from(q0, q1, radius).ok()?;
    let mut m = Motion::empty(a);
    for (i, t) in path.path_type.to_segment_types().iter().enumerate() {
        let k = match t {
            SegmentType::L => 1.0 / radius,
            SegmentType::R => -1.0 / radius,
            SegmentType::S => 0.0,
        };
        m.push(k, path.param[i] * radius);
    }
    Some(m)
}

/// The shortest of the Reeds-Shepp words whose end lands on `b` (each candidate is checked
/// by integrating it, so a wrong word can never be taken).
fn reeds_shepp(a: Pose, b: Pose, radius: f64) -> Option<Motion> {
    use reeds_shepp_lib::{Gear, Pose as RsPose, Steering as RsSteer};
    let rs = |p: Pose| RsPose {
        x: p.x / radius,
        y: p.z / radius,
        theta_degree: p.heading.to_degrees(),
    };
    let mut best: Option<Motion> = None;
    for path in reeds_shepp_lib::get_all_paths(rs(a), rs(b)) {
        let mut m = Motion::empty(a);
        if path.len() > MAX_SEGMENTS {
            continue;
        }
        for e in &path {
            let k = match e.steering {
                RsSteer::Left => 1.0 / radius,
                RsSteer::Right => -1.0 / radius,
                RsSteer::Straight => 0.0,
            };
            let sign = if e.gear == Gear::Forward { 1.0 } else { -1.0 };
            m.push(k, sign * e.param * radius);
        }
        let len = m.length();
        if !len.is_finite() || best.as_ref().is_some_and(|b| b.length() <= len) {
            continue;
        }
        let end = m.end();
        if end.distance_to(&b) < 1e-6 * radius.max(1.0)
            && wrap_angle(end.heading - b.heading).abs() < 1e-6
        {
            best = Some(m);
        }
    }
    best
}

/// Reeds-Shepp words have at most five segments.
const MAX_SEGMENTS: usize = 5;

/// A motion: from `start`, segments of constant curvature (1/m, left positive) and signed
/// length (metres, negative in reverse).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    pub start: Pose,
    segs: [(f64, f64); MAX_SEGMENTS],
    n: usize,
}

/// One point along a motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub pose: Pose,
    /// Curvature of the segment there (1/m, left positive).
    pub curvature: f64,
    /// Whether the robot is reversing there.
    pub reverse: bool,
}

fn advance(p: Pose, k: f64, d: f64) -> Pose {
    let h = p.heading + k * d;
    if k == 0.0 {
        Pose::new(
            p.x + d * p.heading.cos(),
            p.z + d * p.heading.sin(),
            p.heading,
        )
    } else {
        Pose::new(
            p.x + (h.sin() - p.heading.sin()) / k,
            p.z - (h.cos() - p.heading.cos()) / k,
            wrap_angle(h),
        )
    }
}

impl Motion {
    pub fn empty(start: Pose) -> Motion {
        Motion {
            start,
            segs: [(0.0, 0.0); MAX_SEGMENTS],
            n: 0,
        }
    }

    /// Appends a segment of curvature `k` and signed length `len` (a sixth is dropped).
    pub fn push(&mut self, k: f64, len: f64) {
        if len.abs() > 1e-12 && self.n < MAX_SEGMENTS {
            self.segs[self.n] = (k, len);
            self.n += 1;
        }
    }

    pub fn segments(&self) -> &[(f64, f64)] {
        &self.segs[..self.n]
    }

    /// Arc length (reversing counts as distance too).
    pub fn length(&self) -> f64 {
        self.segments().iter().map(|s| s.1.abs()).sum()
    }

    /// The point `s` metres along (clamped to the motion).
    pub fn at(&self, s: f64) -> PathPoint {
        let mut p = self.start;
        let mut left = s.max(0.0);
        for &(k, len) in self.segments() {
            let d = left.min(len.abs());
            let signed = d * len.signum();
            if left <= len.abs() {
                return PathPoint {
                    pose: advance(p, k, signed),
                    curvature: k,
                    reverse: len < 0.0,
                };
            }
            p = advance(p, k, signed);
            left -= d;
        }
        let last = self.segments().last().copied().unwrap_or((0.0, 0.0));
        PathPoint {
            pose: p,
            curvature: last.0,
            reverse: last.1 < 0.0,
        }
    }

    pub fn end(&self) -> Pose {
        self.segments()
            .iter()
            .fold(self.start, |p, &(k, len)| advance(p, k, len))
    }

    /// The first `len` metres of the motion.
    pub fn truncated(&self, len: f64) -> Motion {
        let mut m = Motion::empty(self.start);
        let mut left = len.max(0.0);
        for &(k, l) in self.segments() {
            if left <= 0.0 {
                break;
            }
            let d = left.min(l.abs());
            m.push(k, d * l.signum());
            left -= d;
        }
        m
    }

    /// Poses at most `step` metres apart along the motion, both ends included. Walks the
    /// segments once (collision checks take thousands of these per plan).
    pub fn poses(&self, step: f64) -> impl Iterator<Item = Pose> + '_ {
        let len = self.length();
        let n = (len / step).ceil().max(1.0) as usize;
        let mut seg = 0usize;
        let mut seg_start = self.start;
        let mut trig = self.start.heading.sin_cos();
        let mut before = 0.0;
        (0..=n).map(move |i| {
            let s = len * i as f64 / n as f64;
            while seg + 1 < self.n && s > before + self.segs[seg].1.abs() {
                let (k, l) = self.segs[seg];
                seg_start = advance(seg_start, k, l);
                trig = seg_start.heading.sin_cos();
                before += l.abs();
                seg += 1;
            }
            let Some(&(k, l)) = self.segments().get(seg) else {
                return seg_start;
            };
            let d = (s - before).min(l.abs()) * l.signum();
            let (s0, c0) = trig;
            if k == 0.0 {
                Pose::new(
                    seg_start.x + d * c0,
                    seg_start.z + d * s0,
                    seg_start.heading,
                )
            } else {
                let h = seg_start.heading + k * d;
                let (sh, ch) = h.sin_cos();
                Pose::new(seg_start.x + (sh - s0) / k, seg_start.z - (ch - c0) / k, h)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: Pose, b: Pose) -> bool {
        a.distance_to(&b) < 1e-6 && wrap_angle(a.heading - b.heading).abs() < 1e-6
    }

    #[test]
    fn every_steering_ends_on_its_target() {
        let pairs = [
            (
                Pose::new(0.0, -0.3, FRAC_PI_2),
                Pose::new(3.0, 20.0, FRAC_PI_2),
            ),
            (Pose::new(0.0, 0.0, FRAC_PI_2), Pose::new(-12.0, 9.0, 3.0)),
            (Pose::new(1.0, 2.0, 0.3), Pose::new(1.5, 2.0, -2.0)),
            (
                Pose::new(0.0, 0.0, FRAC_PI_2),
                Pose::new(0.0, -6.0, FRAC_PI_2),
            ),
        ];
        for (a, b) in pairs {
            for s in [
                Steering::Dubins { radius: 5.0 },
                Steering::ReedsShepp { radius: 5.0 },
            ] {
                let m = s.connect(a, b).unwrap();
                assert!(close(m.end(), b), "{s:?} {a:?} -> {b:?}: {:?}", m.end());
                assert!(close(m.at(m.length()).pose, b));
                assert!(m.segments().iter().all(|seg| seg.0.abs() <= 0.2 + 1e-12));
            }
            let line = Steering::Holonomic.connect(a, b).unwrap();
            assert!(line.end().distance_to(&b) < 1e-9);
        }
    }

    #[test]
    fn reversing_is_never_longer_than_forward_only() {
        let (a, b) = (
            Pose::new(0.0, 0.0, FRAC_PI_2),
            Pose::new(0.0, -6.0, FRAC_PI_2),
        );
        let d = Steering::Dubins { radius: 5.0 }.distance(a, b);
        let r = Steering::ReedsShepp { radius: 5.0 }.distance(a, b);
        assert!((r - 6.0).abs() < 1e-6, "straight back: {r}");
        assert!(d > 20.0, "a Dubins car must loop round: {d}");
    }

    #[test]
    fn poses_walk_the_motion_as_at_does() {
        let m = Steering::ReedsShepp { radius: 5.0 }
            .connect(Pose::new(0.0, 0.0, FRAC_PI_2), Pose::new(-3.0, 4.0, 2.5))
            .unwrap();
        let len = m.length();
        let poses: Vec<Pose> = m.poses(0.1).collect();
        let n = poses.len() - 1;
        assert!(len / n as f64 <= 0.1 + 1e-12);
        for (i, p) in poses.iter().enumerate() {
            let q = m.at(len * i as f64 / n as f64).pose;
            assert!(p.distance_to(&q) < 1e-9 && wrap_angle(p.heading - q.heading).abs() < 1e-9);
        }
    }

    #[test]
    fn dubins_length_matches_the_crate() {
        let (a, b) = (Pose::new(0.0, 0.0, 0.4), Pose::new(-7.0, 25.0, 2.0));
        let ours = Steering::Dubins { radius: 5.0 }.distance(a, b);
        let theirs = DubinsPath::shortest_from(
            PosRot::from_floats(0.0, 0.0, 0.4),
            PosRot::from_floats(-7.0, 25.0, 2.0),
            5.0,
        )
        .unwrap()
        .length();
        assert!((ours - theirs).abs() < 1e-9);
        let m = Steering::Dubins { radius: 5.0 }.connect(a, b).unwrap();
        let half = m.truncated(m.length() / 2.0);
        assert!((half.length() - m.length() / 2.0).abs() < 1e-9);
        assert!(close(half.end(), m.at(m.length() / 2.0).pose));
    }
}
