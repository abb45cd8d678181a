//! Poses and oriented rectangles on the ground plane (x right, z forward, metres), and the
//! separating-axis test between rectangles.
//!
//! Headings are radians from the +x axis towards +z: straight ahead is pi/2, and a growing
//! heading turns left (counter-clockwise seen from above with z up the page).

use serde::Serialize;
use std::f64::consts::{PI, TAU};

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pose {
    pub x: f64,
    pub z: f64,
    pub heading: f64,
}

impl Pose {
    pub fn new(x: f64, z: f64, heading: f64) -> Pose {
        Pose { x, z, heading }
    }
    pub fn distance_to(&self, o: &Pose) -> f64 {
        (self.x - o.x).hypot(self.z - o.z)
    }
}

/// An angle in [-pi, pi).
pub fn wrap_angle(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// A rectangle with its centre, heading (of its length axis) and half sizes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OrientedRect {
    pub cx: f64,
    pub cz: f64,
    pub heading: f64,
    pub half_length: f64,
    pub half_width: f64,
}

impl OrientedRect {
    pub fn new(cx: f64, cz: f64, heading: f64, half_length: f64, half_width: f64) -> OrientedRect {
        OrientedRect {
            cx,
            cz,
            heading,
            half_length,
            half_width,
        }
    }

    /// Grown by `m` metres on every side.
    pub fn inflated(&self, m: f64) -> OrientedRect {
        OrientedRect {
            half_length: self.half_length + m,
            half_width: self.half_width + m,
            ..*self
        }
    }

    /// Unit vectors along the length and the width.
    pub fn axes(&self) -> [(f64, f64); 2] {
        let (s, c) = self.heading.sin_cos();
        [(c, s), (-s, c)]
    }

    /// Radius of the circle through the corners.
    pub fn bound_radius(&self) -> f64 {
        self.half_length.hypot(self.half_width)
    }

    /// Corners in order around the rectangle.
    pub fn corners(&self) -> [(f64, f64); 4] {
        let [(lx, lz), (wx, wz)] = self.axes();
        let (a, b) = (self.half_length, self.half_width);
        [
            (self.cx + lx * a + wx * b, self.cz + lz * a + wz * b),
            (self.cx - lx * a + wx * b, self.cz - lz * a + wz * b),
            (self.cx - lx * a - wx * b, self.cz - lz * a - wz * b),
            (self.cx + lx * a - wx * b, self.cz + lz * a - wz * b),
        ]
    }

    /// Whether the point lies inside or on the boundary.
    pub fn contains(&self, x: f64, z: f64) -> bool {
        let [(lx, lz), (wx, wz)] = self.axes();
        let (dx, dz) = (x - self.cx, z - self.cz);
        (dx * lx + dz * lz).abs() <= self.half_length
            && (dx * wx + dz * wz).abs() <= self.half_width
    }

    /// Separating-axis test: two rectangles overlap unless one of their four edge normals
    /// separates their projections.
    pub fn overlaps(&self, o: &OrientedRect) -> bool {
        let (dx, dz) = (o.cx - self.cx, o.cz - self.cz);
        let (sa, oa) = (self.axes(), o.axes());
        for &(ax, az) in sa.iter().chain(oa.iter()) {
            let r = |rect: &OrientedRect, axes: &[(f64, f64); 2]| {
                rect.half_length * (axes[0].0 * ax + axes[0].1 * az).abs()
                    + rect.half_width * (axes[1].0 * ax + axes[1].1 * az).abs()
            };
            if (dx * ax + dz * az).abs() > r(self, &sa) + r(o, &oa) {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separating_axes_find_rotated_overlaps_and_gaps() {
        let a = OrientedRect::new(0.0, 0.0, 0.0, 2.0, 1.0);
        assert!(a.overlaps(&OrientedRect::new(3.5, 0.0, 0.0, 2.0, 1.0)));
        assert!(!a.overlaps(&OrientedRect::new(4.1, 0.0, 0.0, 2.0, 1.0)));
        // A diamond whose corner would touch an axis-aligned bounds test but not the box.
        let d = OrientedRect::new(2.0 + 1.0 + 0.05, 1.0 + 1.0, PI / 4.0, 1.0, 1.0);
        let bounds_overlap = 2.0 + 1.0 + 0.05 - 2f64.sqrt() < 2.0 && 2.0 - 2f64.sqrt() < 1.0;
        assert!(bounds_overlap && !a.overlaps(&d));
        assert!(a.contains(1.9, 0.9) && !a.contains(2.1, 0.0));
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        for a in [-7.0, -PI, 0.0, PI, 3.0 * PI, 100.0] {
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w));
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9);
        }
    }
}
