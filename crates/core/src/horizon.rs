//! The image row of the camera's horizon, above which no road can be: the region tools
//! (colour fill, superpixel fill and brush) paint nothing above it.
//!
//! Talk2Car frames come from nuScenes' front camera, nearly level (pitch within half a
//! degree); its principal point row is 491.5 at 900 rows (calibration A of
//! `talk2car_camera`, which the synthetic scenes render with). Half a degree of pitch moves
//! the horizon about 11 rows at that focal length, so the limit sits that far above the
//! principal point.

use crate::talk2car_camera;

/// Principal point row of the Talk2Car front camera at 900 rows.
const REF_CY: f32 = talk2car_camera::A.cy as f32;
const REF_HEIGHT: f32 = talk2car_camera::IMAGE_SIZE.1 as f32;
/// Rows (at 900) above the principal point still allowed: half a degree of pitch.
const PITCH_MARGIN: f32 = 11.0;

/// The first row at or below the horizon for an image `height` rows tall: rows above it
/// hold no road.
pub fn horizon_row(height: u32) -> u32 {
    let row = (REF_CY - PITCH_MARGIN) * height as f32 / REF_HEIGHT;
    (row.floor().max(0.0) as u32).min(height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_horizon_scales_with_the_image() {
        assert_eq!(horizon_row(900), 480);
        assert_eq!(horizon_row(360), 192);
        assert_eq!(horizon_row(0), 0);
    }
}
