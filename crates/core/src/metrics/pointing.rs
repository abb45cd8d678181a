//! The pointing game (PGM) and the centre baseline.
//!
//! A sample is a pointing-game hit when its highest-probability pixel lies inside the
//! ground truth. The highest pixel is the *first* maximum in row-major order, NaN lowest
//! (`order.rs`); an empty ground truth is always a miss. PGM is Recall@1 (`recall.rs`):
//! the same order, the same pixel.
//!
//! The centre baseline "predicts" the centre pixel (row h/2, column w/2, integer
//! division: (224, 224) at 448 x 448); its PGM is the share of masks that cover it.

use super::order::first_max_index;

/// Whether the first maximum of `prob` (row-major, NaN lowest) is a foreground pixel of
/// `gt` (bytes > 0). False for an empty map or an empty ground truth.
pub fn pointing_hit(prob: &[f32], gt: &[u8]) -> bool {
    first_max_index(prob).is_some_and(|i| gt.get(i).is_some_and(|&g| g != 0))
}

/// The row-major index of the centre pixel (row `height / 2`, column `width / 2`).
pub fn centre_index(width: usize, height: usize) -> usize {
    (height / 2) * width + width / 2
}

/// Whether the ground truth covers the centre pixel.
pub fn centre_hit(gt: &[u8], width: usize, height: usize) -> bool {
    gt.get(centre_index(width, height)).is_some_and(|&g| g != 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_to_the_first_maximum_in_row_major_order() {
        // 3 x 2 map; maxima at (row 0, col 2) and (row 1, col 0).
        let prob = [0.1, 0.2, 0.8, 0.8, 0.3, 0.0];
        assert!(pointing_hit(&prob, &[0, 0, 1, 0, 0, 0]));
        assert!(!pointing_hit(&prob, &[0, 0, 0, 1, 0, 0]));
    }

    #[test]
    fn empty_ground_truth_is_a_miss_and_all_zero_map_points_at_pixel_zero() {
        assert!(!pointing_hit(&[0.9, 0.1], &[0, 0]));
        assert!(pointing_hit(&[0.0; 4], &[1, 0, 0, 0]));
        assert!(!pointing_hit(&[0.0; 4], &[0, 1, 1, 1]));
        assert!(!pointing_hit(&[], &[]));
    }

    #[test]
    fn nan_is_never_the_maximum_unless_everything_is_nan() {
        let prob = [f32::NAN, 0.2, f32::NAN, 0.1];
        assert!(pointing_hit(&prob, &[0, 1, 0, 0]));
        assert!(!pointing_hit(&prob, &[1, 0, 1, 0]));
        assert!(pointing_hit(&[f32::NAN; 3], &[1, 0, 0]));
        // -inf still beats NaN.
        assert!(pointing_hit(&[f32::NAN, f32::NEG_INFINITY], &[0, 1]));
    }

    #[test]
    fn centre_pixel() {
        assert_eq!(centre_index(448, 448), 224 * 448 + 224);
        assert_eq!(centre_index(3, 3), 4);
        assert_eq!(centre_index(4, 2), 6);
        let mut gt = vec![0u8; 448 * 448];
        assert!(!centre_hit(&gt, 448, 448));
        gt[224 * 448 + 224] = 255;
        assert!(centre_hit(&gt, 448, 448));
        assert!(!centre_hit(&[], 0, 0));
    }
}
