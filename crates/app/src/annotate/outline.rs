//! The previous revision drawn as an outline over the current mask, so an annotator sees
//! what they are changing; built once per sample.

use egui::{Color32, ColorImage};

use regseg_core::mask::Mask;

/// White on the two pixel rows that straddle every mask edge (a set pixel next to an
/// unset one, or at the image border), transparent elsewhere: thick enough to see when
/// the image is shown smaller than its pixels.
pub fn outline_pixels(mask: &Mask) -> ColorImage {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let bytes = mask.as_bytes();
    let at = |x: isize, y: isize| -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && bytes[y as usize * w + x as usize] != 0
    };
    let mut pixels = vec![Color32::TRANSPARENT; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let me = at(x, y);
            let edge = [(-1, 0), (1, 0), (0, -1), (0, 1)]
                .iter()
                .any(|&(dx, dy)| at(x + dx, y + dy) != me);
            // Beyond the border counts as unset, so a mask touching it is closed there.
            if edge {
                pixels[y as usize * w + x as usize] = Color32::WHITE;
            }
        }
    }
    ColorImage::new([w, h], pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_outline_follows_the_edge_on_both_sides() {
        let mut m = Mask::new(10, 8);
        for y in 2..6 {
            m.fill_span(y, 3, 7, true);
        }
        let img = outline_pixels(&m);
        let on = |x: usize, y: usize| img.pixels[y * 10 + x] == Color32::WHITE;
        // The set square's edge pixels and the unset pixels touching it.
        assert!(on(3, 2) && on(6, 5) && on(2, 3) && on(7, 4) && on(4, 1));
        // The square's inside and pixels far from it stay clear.
        assert!(!on(4, 3) && !on(5, 4) && !on(0, 0) && !on(9, 7));
    }

    #[test]
    fn an_empty_mask_has_no_outline() {
        let img = outline_pixels(&Mask::new(5, 5));
        assert!(img.pixels.iter().all(|&p| p == Color32::TRANSPARENT));
    }
}
