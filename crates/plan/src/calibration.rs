//! The per-record choice between Talk2Car's two front-camera calibrations
//! (`regseg_core::talk2car_camera`, the one table of their numbers), as planner cameras.

use serde::Serialize;

use super::boxes;
use regseg_core::camera::Camera;
use regseg_core::sample::{Box2d, Box3d};
use regseg_core::talk2car_camera;

/// The image size both calibrations are given at.
pub const TALK2CAR_SIZE: (u32, u32) = talk2car_camera::IMAGE_SIZE;
/// Above this residual the chosen calibration is reported as a poor fit.
pub const WARN_RESIDUAL_PX: f64 = 3.0;

/// Calibration A (1,057 of the test file's records; the synthetic scenes' intrinsics).
pub fn talk2car_a() -> Camera {
    Camera::talk2car(&talk2car_camera::A)
}

/// Calibration B (1,390 records): about 22 px higher principal point.
pub fn talk2car_b() -> Camera {
    Camera::talk2car(&talk2car_camera::B)
}

/// Which calibration to use for a record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationChoice {
    A,
    B,
    /// The one whose projection of the 3-D box fits the 2-D box best.
    Auto,
}

impl std::str::FromStr for CalibrationChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "a" | "A" => Ok(CalibrationChoice::A),
            "b" | "B" => Ok(CalibrationChoice::B),
            "auto" => Ok(CalibrationChoice::Auto),
            _ => Err(format!("unknown calibration {s:?} (expected a, b or auto)")),
        }
    }
}

/// The largest edge difference, in pixels, between the 2-D box and the image-clipped
/// bounds of the 3-D box's projected corners; `None` when a corner is behind the camera.
pub fn box_residual(cam: &Camera, b3: &Box3d, b2: &Box2d) -> Option<f64> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for c in boxes::corners(b3)? {
        let (u, v) = cam.project_camera(c)?;
        (x0, y0, x1, y1) = (x0.min(u), y0.min(v), x1.max(u), y1.max(v));
    }
    let (w, h) = (cam.width as f64, cam.height as f64);
    let (x0, y0, x1, y1) = (x0.max(0.0), y0.max(0.0), x1.min(w), y1.min(h));
    let edges = [(b2.x, x0), (b2.y, y0), (b2.x + b2.w, x1), (b2.y + b2.h, y1)];
    Some(edges.iter().map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
}

/// The calibration picked for one record, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChosenCamera {
    pub camera: Camera,
    /// The chosen camera's box residual, when the record has both boxes.
    pub residual_px: Option<f64>,
    /// What a reader should know about the choice (no box, poor fit), if anything.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Picks the calibration for a record with these boxes, at the image's size.
pub fn choose(
    choice: CalibrationChoice,
    b3: Option<&Box3d>,
    b2: Option<&Box2d>,
    image_size: (u32, u32),
) -> ChosenCamera {
    let residual = |cam: &Camera| match (b3, b2) {
        (Some(b3), Some(b2)) => box_residual(cam, b3, &scale_box(b2, image_size)),
        _ => None,
    };
    let (a, b) = (talk2car_a(), talk2car_b());
    let (camera, residual_px, mut note) = match choice {
        CalibrationChoice::A => (a.clone(), residual(&a), None),
        CalibrationChoice::B => (b.clone(), residual(&b), None),
        CalibrationChoice::Auto => match (residual(&a), residual(&b)) {
            (Some(ra), Some(rb)) if rb < ra => (b, Some(rb), None),
            (Some(ra), _) => (a, Some(ra), None),
            (None, Some(rb)) => (b, Some(rb), None),
            (None, None) => (
                a,
                None,
                Some(
                    "the record has no usable 3-D and 2-D box pair: calibration A assumed"
                        .to_string(),
                ),
            ),
        },
    };
    if let Some(r) = residual_px.filter(|&r| r > WARN_RESIDUAL_PX) {
        note = Some(format!(
            "{} reprojects the 3-D box {r:.1} px from its 2-D box (above {WARN_RESIDUAL_PX} px): ground distances are uncertain",
            camera.name
        ));
    }
    ChosenCamera {
        camera: camera.scaled_to(image_size.0, image_size.1),
        residual_px,
        note,
    }
}

/// The camera of a record whose folder may declare one (synthetic splits' `camera.json`):
/// the declared camera at the image's size unless a calibration is asked for, else
/// Talk2Car's calibration `choice` (`auto` when none is asked for).
pub fn for_record(
    choice: Option<CalibrationChoice>,
    declared: Option<&Camera>,
    b3: Option<&Box3d>,
    b2: Option<&Box2d>,
    image_size: (u32, u32),
) -> ChosenCamera {
    match (choice, declared) {
        (None, Some(cam)) => ChosenCamera {
            residual_px: match (b3, b2) {
                (Some(b3), Some(b2)) => box_residual(cam, b3, b2),
                _ => None,
            },
            camera: cam.scaled_to(image_size.0, image_size.1),
            note: None,
        },
        (choice, _) => choose(
            choice.unwrap_or(CalibrationChoice::Auto),
            b3,
            b2,
            image_size,
        ),
    }
}

/// A 2-D box given on an image of `size` in Talk2Car's 1600 x 900 pixels (the 3-D box
/// projects there).
fn scale_box(b: &Box2d, size: (u32, u32)) -> Box2d {
    let sx = TALK2CAR_SIZE.0 as f64 / size.0.max(1) as f64;
    let sy = TALK2CAR_SIZE.1 as f64 / size.1.max(1) as f64;
    Box2d {
        x: b.x * sx,
        y: b.y * sy,
        w: b.w * sx,
        h: b.h * sy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_of_the_test_file_fit_their_calibration() {
        // test_commands.json records 0 and 1 (a car at 79 m, a pedestrian at 56 m).
        let car = Box3d {
            translation: [3.1321602166753797, -1.5933223513754353, 79.45209915092123],
            size: [2.001, 4.777, 2.0],
            rotation: [
                -0.501628147282561,
                -0.5236824171855293,
                0.48486296564168646,
                -0.48891086338282025,
            ],
        };
        let car_2d = Box2d {
            x: 847.0,
            y: 448.0,
            w: 36.0,
            h: 35.0,
        };
        let person = Box3d {
            translation: [-9.943723150099162, -0.3225844036916779, 55.85299910593578],
            size: [0.614, 0.566, 1.715],
            rotation: [
                0.5593551907098933,
                0.541960922882232,
                0.4519964727285518,
                -0.434855513171313,
            ],
        };
        let person_2d = Box2d {
            x: 581.0,
            y: 463.0,
            w: 18.0,
            h: 41.0,
        };
        for (b3, b2) in [(&car, &car_2d), (&person, &person_2d)] {
            let c = choose(CalibrationChoice::Auto, Some(b3), Some(b2), (1600, 900));
            let other = if c.camera.name == "talk2car_a" {
                talk2car_b()
            } else {
                talk2car_a()
            };
            let r = c.residual_px.unwrap();
            assert!(r <= 3.0, "{}: {r}", c.camera.name);
            assert!(box_residual(&other, b3, b2).unwrap() >= r);
            assert!(c.note.is_none());
        }
        let none = choose(CalibrationChoice::Auto, None, None, (1600, 900));
        assert_eq!(none.camera.name, "talk2car_a");
        assert!(none.note.unwrap().contains("assumed"));
        let half = choose(
            CalibrationChoice::B,
            Some(&car),
            Some(&Box2d {
                x: 423.5,
                y: 224.0,
                w: 18.0,
                h: 17.5,
            }),
            (800, 450),
        );
        assert_eq!((half.camera.width, half.camera.height), (800, 450));
        assert!((half.camera.fx - 1252.813 / 2.0).abs() < 1e-9);
    }
}
