//! 3-D points, headings, ground rectangles and boxes in the camera frame (x right, y down,
//! z forward, metres). Headings are unit vectors, never angles: everything here uses only
//! IEEE-exact operations (+ - * / sqrt), so a seed gives the same bytes on every platform.

use std::ops::{Add, Mul, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    pub const fn new(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3 { x, y, z }
    }
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

/// A direction on the ground plane, (x, z), unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading {
    pub x: f64,
    pub z: f64,
}

impl Heading {
    pub const FORWARD: Heading = Heading { x: 0.0, z: 1.0 };
    pub const BACKWARD: Heading = Heading { x: 0.0, z: -1.0 };
    pub const RIGHT: Heading = Heading { x: 1.0, z: 0.0 };
    pub const LEFT: Heading = Heading { x: -1.0, z: 0.0 };

    /// Turned towards the right by a small amount: `slope` metres sideways per metre ahead.
    pub fn tilted(self, slope: f64) -> Heading {
        let (rx, rz) = self.right();
        let (x, z) = (self.x + rx * slope, self.z + rz * slope);
        let n = (x * x + z * z).sqrt();
        Heading { x: x / n, z: z / n }
    }

    /// The unit vector 90 degrees to the right (clockwise seen from above).
    pub fn right(self) -> (f64, f64) {
        (self.z, -self.x)
    }

    /// The box rotation as a quaternion (w, x, y, z) in Talk2Car's camera-frame convention:
    /// the box's length runs along its local x, width along local y, height along local z,
    /// and local z points up (camera -y). A car driving straight ahead gives
    /// (0.5, 0.5, -0.5, 0.5), as the real records do (up to sign).
    pub fn quaternion(self) -> [f64; 4] {
        // Yaw about camera y: forward (0, 0, 1) turns to (x, 0, z); half-angle by identities.
        let c = ((1.0 + self.z) / 2.0).max(0.0).sqrt();
        let s = ((1.0 - self.z) / 2.0).max(0.0).sqrt();
        let s = if self.x < 0.0 { -s } else { s };
        let yaw = [c, 0.0, s, 0.0];
        let base = [0.5, 0.5, -0.5, 0.5];
        hamilton(yaw, base)
    }
}

fn hamilton(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// An axis-aligned rectangle on the ground plane: `x0..x1` across, `z0..z1` ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundRect {
    pub x0: f64,
    pub x1: f64,
    pub z0: f64,
    pub z1: f64,
}

impl GroundRect {
    pub fn new(x0: f64, x1: f64, z0: f64, z1: f64) -> GroundRect {
        GroundRect { x0, x1, z0, z1 }
    }
    pub fn overlaps(&self, o: &GroundRect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.z0 < o.z1 && o.z0 < self.z1
    }
    pub fn grown(&self, m: f64) -> GroundRect {
        GroundRect::new(self.x0 - m, self.x1 + m, self.z0 - m, self.z1 + m)
    }
    /// Corners in order around the rectangle, as (x, z).
    pub fn corners(&self) -> [(f64, f64); 4] {
        [
            (self.x0, self.z0),
            (self.x1, self.z0),
            (self.x1, self.z1),
            (self.x0, self.z1),
        ]
    }
}

/// An oriented rectangle on the ground: an object's footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub x: f64,
    pub z: f64,
    pub heading: Heading,
    pub length: f64,
    pub width: f64,
}

impl Footprint {
    /// Corners rear-left, rear-right, front-right, front-left, as (x, z).
    pub fn corners(&self) -> [(f64, f64); 4] {
        let (hx, hz) = (
            self.heading.x * self.length / 2.0,
            self.heading.z * self.length / 2.0,
        );
        let (rx, rz) = self.heading.right();
        let (rx, rz) = (rx * self.width / 2.0, rz * self.width / 2.0);
        [
            (self.x - hx - rx, self.z - hz - rz),
            (self.x - hx + rx, self.z - hz + rz),
            (self.x + hx + rx, self.z + hz + rz),
            (self.x + hx - rx, self.z + hz - rz),
        ]
    }

    pub fn bounds(&self) -> GroundRect {
        let c = self.corners();
        let (x, z) = c[0];
        c[1..]
            .iter()
            .fold(GroundRect::new(x, x, z, z), |r, &(x, z)| {
                GroundRect::new(r.x0.min(x), r.x1.max(x), r.z0.min(z), r.z1.max(z))
            })
    }

    /// The same footprint scaled about its centre, e.g. an underbody or a shadow.
    pub fn scaled(&self, length: f64, width: f64) -> Footprint {
        Footprint {
            length: self.length * length,
            width: self.width * width,
            ..*self
        }
    }

    /// Moved along its heading by `d` metres.
    pub fn shifted(&self, d: f64) -> Footprint {
        Footprint {
            x: self.x + self.heading.x * d,
            z: self.z + self.heading.z * d,
            ..*self
        }
    }

    /// Ground distance from the camera to the nearest point of the footprint's bounds:
    /// the painter's order key (farther objects are drawn first).
    pub fn distance(&self) -> f64 {
        let b = self.bounds();
        let dx = if b.x0 > 0.0 {
            b.x0
        } else if b.x1 < 0.0 {
            -b.x1
        } else {
            0.0
        };
        let dz = b.z0.max(0.0);
        (dx * dx + dz * dz).sqrt()
    }
}

/// Which face of a box, seen from outside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    Rear,
    Right,
    Front,
    Left,
    Top,
    Bottom,
}

/// A box standing on (or floating above) the ground: a footprint between two heights above
/// the ground plane. Methods take `ground_y`, the camera-frame y of the ground (the camera
/// height).
#[derive(Clone, Copy, Debug)]
pub struct Block {
    pub foot: Footprint,
    pub bottom: f64,
    pub top: f64,
}

/// One face as a quad: bottom-start, bottom-end, top-end, top-start (for the top face: the
/// four top corners), plus its outward direction.
#[derive(Clone, Copy, Debug)]
pub struct FaceQuad {
    pub face: Face,
    pub quad: [Vec3; 4],
    pub normal: Vec3,
}

impl FaceQuad {
    /// A point on the face: `u` along the first edge, `v` up the face, both 0..1 across it;
    /// values outside 0..1 extend the face's plane (a wheel below a body, say).
    pub fn at(&self, u: f64, v: f64) -> Vec3 {
        let [a, b, _, d] = self.quad;
        a + (b - a) * u + (d - a) * v
    }
    pub fn centre(&self) -> Vec3 {
        self.at(0.5, 0.5)
    }
}

impl Block {
    pub fn new(foot: Footprint, bottom: f64, top: f64) -> Block {
        Block { foot, bottom, top }
    }

    /// The 8 corners, bottom four then top four, in footprint corner order.
    pub fn corners(&self, ground_y: f64) -> [Vec3; 8] {
        let c = self.foot.corners();
        let mut out = [Vec3::new(0.0, 0.0, 0.0); 8];
        for (i, (x, z)) in c.into_iter().enumerate() {
            out[i] = Vec3::new(x, ground_y - self.bottom, z);
            out[i + 4] = Vec3::new(x, ground_y - self.top, z);
        }
        out
    }

    /// The faces the camera at the origin sees (at most three, never overlapping each other
    /// in the image because the box is convex).
    pub fn visible_faces(&self, ground_y: f64) -> Vec<FaceQuad> {
        let k = self.corners(ground_y);
        let centre = (k[0] + k[6]) * 0.5;
        let side = |face, a: usize, b: usize| FaceQuad {
            face,
            quad: [k[a], k[b], k[b + 4], k[a + 4]],
            normal: Vec3::new(0.0, 0.0, 0.0),
        };
        let mut faces = [
            side(Face::Rear, 0, 1),
            side(Face::Right, 1, 2),
            side(Face::Front, 2, 3),
            side(Face::Left, 3, 0),
            FaceQuad {
                face: Face::Top,
                quad: [k[4], k[5], k[6], k[7]],
                normal: Vec3::new(0.0, 0.0, 0.0),
            },
            FaceQuad {
                face: Face::Bottom,
                quad: [k[0], k[1], k[2], k[3]],
                normal: Vec3::new(0.0, 0.0, 0.0),
            },
        ];
        for f in &mut faces {
            let n = f.centre() - centre;
            let len = n.length();
            f.normal = if len > 0.0 { n * (1.0 / len) } else { n };
        }
        faces
            .into_iter()
            .filter(|f| f.normal.dot(Vec3::new(0.0, 0.0, 0.0) - f.centre()) > 1e-9)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(q: [f64; 4], v: Vec3) -> Vec3 {
        let [w, x, y, z] = q;
        let r = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        Vec3::new(
            r[0][0] * v.x + r[0][1] * v.y + r[0][2] * v.z,
            r[1][0] * v.x + r[1][1] * v.y + r[1][2] * v.z,
            r[2][0] * v.x + r[2][1] * v.y + r[2][2] * v.z,
        )
    }

    #[test]
    fn quaternion_maps_box_length_to_heading_and_height_to_up() {
        for h in [
            Heading::FORWARD,
            Heading::BACKWARD,
            Heading::LEFT,
            Heading::RIGHT,
            Heading::FORWARD.tilted(0.05),
            Heading::BACKWARD.tilted(-0.03),
        ] {
            let q = h.quaternion();
            let len = rotate(q, Vec3::new(1.0, 0.0, 0.0));
            let up = rotate(q, Vec3::new(0.0, 0.0, 1.0));
            assert!((len - Vec3::new(h.x, 0.0, h.z)).length() < 1e-12, "{h:?}");
            assert!((up - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-12, "{h:?}");
        }
        assert_eq!(Heading::FORWARD.quaternion(), [0.5, 0.5, -0.5, 0.5]);
    }

    #[test]
    fn a_box_ahead_shows_rear_and_top_only() {
        let foot = Footprint {
            x: 0.0,
            z: 20.0,
            heading: Heading::FORWARD,
            length: 4.5,
            width: 1.8,
        };
        let faces: Vec<Face> = Block::new(foot, 0.2, 1.4)
            .visible_faces(1.5)
            .iter()
            .map(|f| f.face)
            .collect();
        assert_eq!(faces, vec![Face::Rear, Face::Top]);
        let right_of_us = Footprint { x: 4.0, ..foot };
        let faces: Vec<Face> = Block::new(right_of_us, 0.2, 1.4)
            .visible_faces(1.5)
            .iter()
            .map(|f| f.face)
            .collect();
        assert_eq!(faces, vec![Face::Rear, Face::Left, Face::Top]);
    }
}
