//! The one camera type: a pinhole with pitch and roll over a flat road. Pixels go to the
//! ground plane and back; a ray at or above the horizon never meets the ground. The
//! planner uses it with Talk2Car's calibrations (`Camera::talk2car`), the synthetic scenes
//! with their level camera (regseg-synth's `camera::for_image`: pitch = roll = 0).
//!
//! Frames: the camera frame is the tilted camera's own (x right, y down, z along the optical
//! axis), the one Talk2Car's 3-D boxes are given in. The level frame has the same origin
//! with y straight down and z forward along the road; the ground is `y = height_m` there,
//! and the planner works on its (x, z) plane.

use serde::Serialize;

use crate::talk2car_camera;

/// Rays whose downward component is below this never reach the ground in practice (the
/// hit would be kilometres away): treated as at the horizon.
const MIN_DOWN: f64 = 1e-6;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Camera {
    /// Which calibration this is (`talk2car_a`, `synth`, ...), for the record.
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Metres from the road up to the optical centre.
    pub height_m: f64,
    /// Degrees the optical axis points below the horizon (negative: above).
    pub pitch_deg: f64,
    /// Degrees the image is turned clockwise about the optical axis.
    pub roll_deg: f64,
}

/// The rotation from the level frame to the camera frame, as the camera's axes written in
/// the level frame (rows): `p_cam = [x·p, y·p, z·p]`.
#[derive(Clone, Copy, Debug)]
struct Axes {
    x: [f64; 3],
    y: [f64; 3],
    z: [f64; 3],
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Camera {
    /// One of Talk2Car's calibrations at its image size ([`talk2car_camera::IMAGE_SIZE`]).
    pub fn talk2car(c: &talk2car_camera::Calibration) -> Camera {
        Camera {
            name: c.name.to_string(),
            width: talk2car_camera::IMAGE_SIZE.0,
            height: talk2car_camera::IMAGE_SIZE.1,
            fx: c.focal,
            fy: c.focal,
            cx: c.cx,
            cy: c.cy,
            height_m: c.height_m,
            pitch_deg: c.pitch_deg,
            roll_deg: 0.0,
        }
    }

    /// Refuses a camera no image was taken with, naming the field: a focal length that is
    /// not positive (every pixel would map to one ground point), a mounting height at or
    /// under the road, a tilt of 90 degrees or more, a principal point that is not a
    /// number. A camera read from a file (`camera.json`) is checked before it is used.
    pub fn check(&self) -> Result<(), String> {
        let positive = [("fx", self.fx), ("fy", self.fy)];
        for (field, v) in positive {
            if !(v.is_finite() && v >= 1.0) {
                return Err(format!(
                    "{field} {v} must be a focal length of at least 1 pixel"
                ));
            }
        }
        for (field, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(format!("{field} {v} must be a number"));
            }
        }
        if !(self.height_m.is_finite() && self.height_m > 0.0 && self.height_m <= 100.0) {
            return Err(format!(
                "camera_height_m {} must be above the road: more than 0 and at most 100 metres",
                self.height_m
            ));
        }
        for (field, v) in [("pitch_deg", self.pitch_deg), ("roll_deg", self.roll_deg)] {
            if !(v.is_finite() && v.abs() < 90.0) {
                return Err(format!("{field} {v} must be between -90 and 90 degrees"));
            }
        }
        if self.width == 0 || self.height == 0 {
            return Err(format!(
                "image size {}x{} is empty",
                self.width, self.height
            ));
        }
        Ok(())
    }

    fn axes(&self) -> Axes {
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        // Pitch about x (down is positive y), then roll about the optical axis.
        let x0 = [1.0, 0.0, 0.0];
        let y0 = [0.0, cp, -sp];
        let z = [0.0, sp, cp];
        let x = [
            cr * x0[0] + sr * y0[0],
            cr * x0[1] + sr * y0[1],
            cr * x0[2] + sr * y0[2],
        ];
        let y = [
            -sr * x0[0] + cr * y0[0],
            -sr * x0[1] + cr * y0[1],
            -sr * x0[2] + cr * y0[2],
        ];
        Axes { x, y, z }
    }

    /// The same camera for an image of another size (focal scaled by width, the principal
    /// point by each axis), as the synthetic scenes scale the reference camera.
    pub fn scaled_to(&self, width: u32, height: u32) -> Camera {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Camera {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sx,
            cx: self.cx * sx,
            cy: self.cy * sy,
            ..self.clone()
        }
    }

    /// A camera-frame point in the level frame.
    pub fn to_level(&self, p: [f64; 3]) -> [f64; 3] {
        let a = self.axes();
        [
            a.x[0] * p[0] + a.y[0] * p[1] + a.z[0] * p[2],
            a.x[1] * p[0] + a.y[1] * p[1] + a.z[1] * p[2],
            a.x[2] * p[0] + a.y[2] * p[1] + a.z[2] * p[2],
        ]
    }

    /// A level-frame point in the camera frame.
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let a = self.axes();
        [dot(a.x, p), dot(a.y, p), dot(a.z, p)]
    }

    /// Image position of a camera-frame point; `None` behind (or at) the camera.
    pub fn project_camera(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        (p[2] > 1e-6).then(|| self.pixel_of(p))
    }

    /// Image position of a camera-frame point the caller knows to be in front of the
    /// camera (clipped at a near plane): the pinhole itself, unchecked.
    pub fn pixel_of(&self, p: [f64; 3]) -> (f64, f64) {
        (
            self.cx + self.fx * p[0] / p[2],
            self.cy + self.fy * p[1] / p[2],
        )
    }

    /// Image position of the ground point (x, z); `None` when it is behind the camera.
    pub fn ground_to_pixel(&self, x: f64, z: f64) -> Option<(f64, f64)> {
        self.project_camera(self.to_camera([x, self.height_m, z]))
    }

    /// Where the ray through image position (u, v) meets the ground, as (x, z); `None`
    /// when the ray is at or above the horizon.
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let ray = self.to_level([(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0]);
        // NaN (a non-finite pixel) is rejected too.
        if ray[1].is_nan() || ray[1] <= MIN_DOWN {
            return None;
        }
        let t = self.height_m / ray[1];
        Some((t * ray[0], t * ray[2]))
    }

    /// A compact [`GroundToPixel`] for projecting many ground points.
    pub fn ground_projector(&self) -> GroundToPixel {
        let a = self.axes();
        GroundToPixel {
            a,
            h: self.height_m,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }
}

/// Ground-to-pixel with the rotation computed once (the grid projects ~300,000 cells).
#[derive(Clone, Copy, Debug)]
pub struct GroundToPixel {
    a: Axes,
    h: f64,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
}

impl GroundToPixel {
    #[inline]
    pub fn project(&self, x: f64, z: f64) -> Option<(f64, f64)> {
        let p = [x, self.h, z];
        let (cx, cy, cz) = (dot(self.a.x, p), dot(self.a.y, p), dot(self.a.z, p));
        (cz > 1e-6).then(|| (self.cx + self.fx * cx / cz, self.cy + self.fy * cy / cz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(pitch: f64, roll: f64) -> Camera {
        Camera {
            name: "test".into(),
            width: 1600,
            height: 900,
            fx: 1266.4,
            fy: 1266.4,
            cx: 816.3,
            cy: 491.5,
            height_m: 1.51,
            pitch_deg: pitch,
            roll_deg: roll,
        }
    }

    #[test]
    fn ground_pixel_ground_round_trip() {
        for (pitch, roll) in [(0.0, 0.0), (0.32, 0.0), (-0.49, 0.0), (2.0, 1.5)] {
            let c = cam(pitch, roll);
            for &(x, z) in &[(0.0, 5.0), (-3.2, 12.0), (7.5, 40.0), (-20.0, 59.0)] {
                let (u, v) = c.ground_to_pixel(x, z).unwrap();
                let (x2, z2) = c.pixel_to_ground(u, v).unwrap();
                assert!(
                    (x - x2).abs() < 1e-6 && (z - z2).abs() < 1e-6,
                    "{x},{z} -> {x2},{z2}"
                );
                let fast = c.ground_projector().project(x, z).unwrap();
                assert!((fast.0 - u).abs() < 1e-9 && (fast.1 - v).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn rays_at_or_above_the_horizon_are_rejected() {
        let c = cam(0.0, 0.0);
        assert_eq!(c.pixel_to_ground(800.0, c.cy), None);
        assert_eq!(c.pixel_to_ground(800.0, 100.0), None);
        assert!(c.pixel_to_ground(800.0, c.cy + 1.0).is_some());
        // Pitched down, the horizon rises above cy.
        let down = cam(1.0, 0.0);
        assert!(down.pixel_to_ground(800.0, down.cy - 5.0).is_some());
        assert_eq!(c.ground_to_pixel(0.0, -3.0), None, "behind the camera");
    }

    #[test]
    fn level_and_camera_frames_are_inverse() {
        let c = cam(3.0, -2.0);
        let p = [1.0, -2.0, 30.0];
        let q = c.to_camera(c.to_level(p));
        assert!((0..3).all(|i| (p[i] - q[i]).abs() < 1e-12));
    }
}
