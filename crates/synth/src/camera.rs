//! The scenes' camera (regseg-core's [`Camera`], level): projection, clipping of
//! ground-plane polygons at the near plane and to a guard band around the image, and
//! rasterisation of regions into a [`Mask`].

use super::geom::{GroundRect, Vec3};
use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::talk2car_camera;

/// Nothing closer than this is projected: polygons are clipped here first.
pub const NEAR: f64 = 0.5;

/// The nuScenes CAM_FRONT intrinsics at 1600 x 900, which Talk2Car's boxes use (checked
/// against the real records: a box's 3-D centre projects onto its 2-D box centre):
/// Talk2Car's calibration A.
const REF: talk2car_camera::Calibration = talk2car_camera::A;
const REF_WIDTH: f64 = talk2car_camera::IMAGE_SIZE.0 as f64;
const REF_HEIGHT: f64 = talk2car_camera::IMAGE_SIZE.1 as f64;
/// Height of the synthetic car's camera over the road, metres (calibration A's fit, 1.511,
/// to the centimetre); the ground plane is `y = height_m`.
const MOUNT_HEIGHT: f64 = 1.51;

/// The scenes' camera: the reference camera scaled to an image size (square pixels, focal
/// scaled by width), level (no pitch or roll), so its horizon is the row `cy` and the
/// scenes' level frame is its camera frame. Named `synth`, as `camera.json` reads back.
pub fn for_image(width: u32, height: u32) -> Camera {
    let s = width as f64 / REF_WIDTH;
    Camera {
        name: "synth".to_string(),
        width,
        height,
        fx: REF.focal * s,
        fy: REF.focal * s,
        cx: REF.cx * s,
        // Scaled as (cy * height) / 900, not cy * (height / 900): the scenes' bytes depend
        // on the last bit.
        cy: REF.cy * height as f64 / REF_HEIGHT,
        height_m: MOUNT_HEIGHT,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    }
}

/// What the scenes ask of the camera: level-frame points (x right, y down, z forward,
/// the road at `y = height_m`) into the image, clipped and rasterised.
pub trait SceneCamera {
    /// A point `lift` metres above the road at ground position (x, z).
    fn ground(&self, x: f64, z: f64, lift: f64) -> Vec3;
    /// Image position of a point in front of the camera (`p.z > 0`).
    fn project(&self, p: Vec3) -> (f64, f64);
    /// Pixels per metre at depth `z`.
    fn scale_at(&self, z: f64) -> f64;
    /// Projects a planar polygon: clipped at the near plane, projected, then clipped to a
    /// guard band of one image size around the image so painters and rasterisers only
    /// see coordinates of sane magnitude. Empty when nothing is left.
    fn project_polygon(&self, poly: &[Vec3]) -> Vec<(f64, f64)>;
    /// Image polygon of a ground rectangle `lift` metres above the road.
    fn project_ground_rect(&self, r: &GroundRect, lift: f64) -> Vec<(f64, f64)>;
    /// Adds ground rectangles (on the road surface) to a mask: a pixel is set when its
    /// centre falls inside one of them.
    fn fill_ground_rects(&self, mask: &mut Mask, rects: &[GroundRect]);
    /// The 2-D box `[x, y, w, h]` (ints, top-left origin) of 3-D points all in front of the
    /// camera, clipped to the image; `None` when nothing of it is inside.
    fn box_2d(&self, points: &[Vec3]) -> Option<[u32; 4]>;
}

impl SceneCamera for Camera {
    fn ground(&self, x: f64, z: f64, lift: f64) -> Vec3 {
        Vec3::new(x, self.height_m - lift, z)
    }

    fn project(&self, p: Vec3) -> (f64, f64) {
        // Through the camera's rotation, the identity for the level camera (exactly so:
        // the scenes stay byte-identical).
        self.pixel_of(self.to_camera([p.x, p.y, p.z]))
    }

    fn scale_at(&self, z: f64) -> f64 {
        self.fx / z
    }

    fn project_polygon(&self, poly: &[Vec3]) -> Vec<(f64, f64)> {
        let front = clip_near(poly);
        if front.len() < 3 {
            return Vec::new();
        }
        let pts: Vec<(f64, f64)> = front.iter().map(|p| self.project(*p)).collect();
        let (w, h) = (self.width as f64, self.height as f64);
        clip_rect(&pts, (-w, -h), (2.0 * w, 2.0 * h))
    }

    fn project_ground_rect(&self, r: &GroundRect, lift: f64) -> Vec<(f64, f64)> {
        let poly: Vec<Vec3> = r
            .corners()
            .iter()
            .map(|&(x, z)| self.ground(x, z, lift))
            .collect();
        self.project_polygon(&poly)
    }

    fn fill_ground_rects(&self, mask: &mut Mask, rects: &[GroundRect]) {
        for r in rects {
            fill_polygon(mask, &self.project_ground_rect(r, 0.0));
        }
    }

    fn box_2d(&self, points: &[Vec3]) -> Option<[u32; 4]> {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points {
            if p.z <= NEAR {
                return None;
            }
            let (x, y) = self.project(*p);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let (w, h) = (self.width as f64, self.height as f64);
        let (x0, y0) = (x0.max(0.0).floor(), y0.max(0.0).floor());
        let (x1, y1) = (x1.min(w).ceil(), y1.min(h).ceil());
        if x1 <= x0 || y1 <= y0 {
            return None;
        }
        Some([x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32])
    }
}

/// Sutherland-Hodgman against `z >= NEAR`.
fn clip_near(poly: &[Vec3]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for (i, &a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        let (ina, inb) = (a.z >= NEAR, b.z >= NEAR);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let t = (NEAR - a.z) / (b.z - a.z);
            out.push(a + (b - a) * t);
        }
    }
    out
}

/// Sutherland-Hodgman against an axis-aligned rectangle, one edge at a time.
fn clip_rect(pts: &[(f64, f64)], lo: (f64, f64), hi: (f64, f64)) -> Vec<(f64, f64)> {
    let mut poly = pts.to_vec();
    // (axis, bound, keep-if-greater)
    for (axis, bound, keep_ge) in [
        (0, lo.0, true),
        (0, hi.0, false),
        (1, lo.1, true),
        (1, hi.1, false),
    ] {
        if poly.len() < 3 {
            return Vec::new();
        }
        let coord = |p: &(f64, f64)| if axis == 0 { p.0 } else { p.1 };
        let inside = |p: &(f64, f64)| {
            if keep_ge {
                coord(p) >= bound
            } else {
                coord(p) <= bound
            }
        };
        let mut out = Vec::with_capacity(poly.len() + 2);
        for (i, a) in poly.iter().enumerate() {
            let b = &poly[(i + 1) % poly.len()];
            let (ina, inb) = (inside(a), inside(b));
            if ina {
                out.push(*a);
            }
            if ina != inb {
                let t = (bound - coord(a)) / (coord(b) - coord(a));
                out.push((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
            }
        }
        poly = out;
    }
    if poly.len() < 3 { Vec::new() } else { poly }
}

/// Even-odd scanline fill sampling pixel centres: pixel (x, y) is set when
/// (x + 0.5, y + 0.5) lies inside. Adds to what the mask holds.
pub fn fill_polygon(mask: &mut Mask, pts: &[(f64, f64)]) {
    if pts.len() < 3 {
        return;
    }
    let (w, h) = (mask.width(), mask.height());
    let ymin = pts.iter().map(|p| p.1).fold(f64::MAX, f64::min);
    let ymax = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    let row0 = (ymin - 0.5).ceil().max(0.0) as u32;
    let row1 = ((ymax - 0.5).floor() + 1.0).clamp(0.0, h as f64) as u32;
    let mut xs = Vec::with_capacity(8);
    for y in row0..row1 {
        let yc = y as f64 + 0.5;
        xs.clear();
        for (i, a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            if (a.1 <= yc && yc < b.1) || (b.1 <= yc && yc < a.1) {
                xs.push(a.0 + (yc - a.1) * (b.0 - a.0) / (b.1 - a.1));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Pixels whose centre lies in [xa, xb).
            let x0 = (pair[0] - 0.5).ceil().clamp(0.0, w as f64) as u32;
            let x1 = (pair[1] - 0.5).ceil().clamp(0.0, w as f64) as u32;
            mask.fill_span(y, x0, x1, true);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_camera_matches_a_real_talk2car_record() {
        // test_commands.json record 0: translation [3.132, -1.593, 79.452], 2d_box
        // [847, 448, 36, 35]: the centre projects to the box centre within a pixel.
        let cam = for_image(1600, 900);
        let (u, v) = cam.project(Vec3::new(3.1321602, -1.5933224, 79.452099));
        assert!((u - (847.0 + 18.0)).abs() < 1.5, "{u}");
        assert!((v - (448.0 + 17.5)).abs() < 1.5, "{v}");
    }

    #[test]
    fn ground_rect_fill_samples_pixel_centres() {
        let mut m = Mask::new(10, 10);
        fill_polygon(&mut m, &[(2.0, 2.0), (5.0, 2.0), (5.0, 4.0), (2.0, 4.0)]);
        assert_eq!(m.count_foreground(), 6);
        assert!(m.get(2, 2) && m.get(4, 3) && !m.get(5, 2) && !m.get(2, 4));
    }

    #[test]
    fn road_ahead_is_clipped_at_near_plane_and_ends_below_horizon() {
        let cam = for_image(160, 90);
        let mut m = Mask::new(160, 90);
        cam.fill_ground_rects(&mut m, &[GroundRect::new(-1.8, 1.8, 0.0, 100.0)]);
        let horizon = cam.cy.floor() as u32;
        assert!(m.count_foreground() > 100);
        for y in 0..=horizon {
            assert!(
                m.row(y).iter().all(|&b| b == 0),
                "row {y} above the horizon"
            );
        }
        assert!(m.get(80, 89), "bottom centre is road");
    }

    #[test]
    fn box_2d_is_clipped_to_the_image() {
        let cam = for_image(1600, 900);
        let pts = [Vec3::new(-30.0, 1.5, 5.0), Vec3::new(1.0, -1.0, 10.0)];
        let b = cam.box_2d(&pts).unwrap();
        assert_eq!(b[0], 0);
        assert!(b[0] + b[2] <= 1600 && b[1] + b[3] <= 900);
        assert_eq!(cam.box_2d(&[Vec3::new(0.0, 0.0, 0.1)]), None);
    }
}
