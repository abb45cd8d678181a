//! Talk2Car's front cameras: the one table of their numbers.
//!
//! Talk2Car's frames come from nuScenes' CAM_FRONT. Reprojecting each real record's 3-D
//! box against its `2d_box` fits one of two intrinsics (measured on Talk2Car's test file,
//! issue 16): A (1,057 of the test file's records; the synthetic scenes render with its
//! intrinsics, and the horizon of the region tools is its principal point row) and B
//! (1,390 records, about 22 px higher principal point). Heights and pitches come from the
//! same fit over the ground; they only matter for back-projection, not for the residual
//! (the boxes are in the camera frame).

/// The image size both calibrations are given at.
pub const IMAGE_SIZE: (u32, u32) = (1600, 900);

/// One calibration at [`IMAGE_SIZE`]: square pixels, no roll.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// `talk2car_a` or `talk2car_b`, as plans record it.
    pub name: &'static str,
    /// Focal length in pixels (fx = fy).
    pub focal: f64,
    pub cx: f64,
    pub cy: f64,
    /// Metres from the road up to the optical centre.
    pub height_m: f64,
    /// Degrees the optical axis points below the horizon (negative: above).
    pub pitch_deg: f64,
}

/// Calibration A.
pub const A: Calibration = Calibration {
    name: "talk2car_a",
    focal: 1266.417,
    cx: 816.267,
    cy: 491.507,
    height_m: 1.511,
    pitch_deg: 0.32,
};

/// Calibration B.
pub const B: Calibration = Calibration {
    name: "talk2car_b",
    focal: 1252.813,
    cx: 826.588,
    cy: 469.985,
    height_m: 1.495,
    pitch_deg: -0.49,
};
