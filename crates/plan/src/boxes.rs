//! Talk2Car 3-D boxes: their eight corners in the camera frame and their footprint on the
//! ground (the obstacle the planner avoids).

use super::geometry::OrientedRect;
use regseg_core::camera::Camera;
use regseg_core::sample::Box3d;

/// Rotates `v` by the unit quaternion (w, x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let (w, u) = (q[0], [q[1], q[2], q[3]]);
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

/// The box's rotation normalised, `None` when it is not a usable quaternion.
fn unit_rotation(b: &Box3d) -> Option<[f64; 4]> {
    let n = b.rotation.iter().map(|v| v * v).sum::<f64>().sqrt();
    let finite = b.rotation.iter().chain(&b.translation).chain(&b.size);
    (n > 1e-9 && finite.clone().all(|v| v.is_finite()) && b.size.iter().all(|&s| s > 0.0))
        .then(|| b.rotation.map(|v| v / n))
}

/// The eight corners in the camera frame. nuScenes' box frame: length along local x,
/// width along local y, height along local z; `size` is [w, l, h].
pub fn corners(b: &Box3d) -> Option<[[f64; 3]; 8]> {
    let q = unit_rotation(b)?;
    let [w, l, h] = b.size;
    let mut out = [[0.0; 3]; 8];
    for (i, c) in out.iter_mut().enumerate() {
        let sg = |bit: usize| if i & bit == 0 { -0.5 } else { 0.5 };
        let p = rotate(q, [sg(1) * l, sg(2) * w, sg(4) * h]);
        *c = [
            b.translation[0] + p[0],
            b.translation[1] + p[1],
            b.translation[2] + p[2],
        ];
    }
    Some(out)
}

/// The box's footprint on the ground of `cam`'s level frame: its centre and length axis
/// taken from the corners, so a box tilted with the camera lies flat.
pub fn footprint(b: &Box3d, cam: &Camera) -> Option<OrientedRect> {
    let q = unit_rotation(b)?;
    let c = cam.to_level(b.translation);
    let axis = cam.to_level(rotate(q, [1.0, 0.0, 0.0]));
    let n = axis[0].hypot(axis[2]);
    // A box standing on its end has no length direction on the ground: use its width.
    let heading = if n > 1e-6 {
        axis[2].atan2(axis[0])
    } else {
        let side = cam.to_level(rotate(q, [0.0, 1.0, 0.0]));
        side[2].atan2(side[0]) + std::f64::consts::FRAC_PI_2
    };
    Some(OrientedRect::new(
        c[0],
        c[2],
        heading,
        b.size[1] / 2.0,
        b.size[0] / 2.0,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_core::talk2car_camera;

    fn level() -> Camera {
        Camera {
            name: "t".into(),
            width: 1600,
            height: 900,
            fx: talk2car_camera::A.focal,
            fy: talk2car_camera::A.focal,
            cx: talk2car_camera::A.cx,
            cy: talk2car_camera::A.cy,
            height_m: 1.51,
            pitch_deg: 0.0,
            roll_deg: 0.0,
        }
    }

    #[test]
    fn a_car_driving_ahead_has_its_length_along_z() {
        // The real records' rotation for a car heading straight ahead.
        let b = Box3d {
            translation: [2.0, 0.7, 20.0],
            size: [1.9, 4.5, 1.6],
            rotation: [0.5, 0.5, -0.5, 0.5],
        };
        let f = footprint(&b, &level()).unwrap();
        let c = f.corners();
        let (zmin, zmax) = c
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
        let (xmin, xmax) = c
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
        assert!((zmax - zmin - 4.5).abs() < 1e-9 && (xmax - xmin - 1.9).abs() < 1e-9);
        let k = corners(&b).unwrap();
        let ys: Vec<f64> = k.iter().map(|p| p[1]).collect();
        let span = ys.iter().cloned().fold(f64::MIN, f64::max)
            - ys.iter().cloned().fold(f64::MAX, f64::min);
        assert!((span - 1.6).abs() < 1e-9, "height runs along camera y");
    }

    #[test]
    fn bad_boxes_are_none() {
        let b = Box3d {
            translation: [0.0, 0.0, 10.0],
            size: [1.0, 1.0, 1.0],
            rotation: [0.0; 4],
        };
        assert!(corners(&b).is_none() && footprint(&b, &level()).is_none());
        let nan = Box3d {
            translation: [f64::NAN, 0.0, 10.0],
            rotation: [1.0, 0.0, 0.0, 0.0],
            ..b
        };
        assert!(corners(&nan).is_none());
    }
}
