//! The difference between two revisions as a texture: what the new one added (green),
//! what it removed (red), what both keep (faint white).

use egui::{Color32, ColorImage};

use regseg_core::mask::Mask;

pub const ADDED: Color32 = Color32::from_rgba_premultiplied(0, 200, 60, 200);
pub const REMOVED: Color32 = Color32::from_rgba_premultiplied(210, 30, 30, 200);
pub const KEPT: Color32 = Color32::from_rgba_premultiplied(70, 70, 70, 70);

/// Per pixel of `now` against `before` (same size; a size mismatch shows `now` as all
/// added, which is what it is relative to nothing comparable).
pub fn diff_pixels(before: &Mask, now: &Mask) -> ColorImage {
    let (w, h) = (now.width() as usize, now.height() as usize);
    let comparable = before.width() == now.width() && before.height() == now.height();
    let pixels = (0..w * h)
        .map(|i| {
            let n = now.as_bytes()[i] != 0;
            let b = comparable && before.as_bytes()[i] != 0;
            match (b, n) {
                (false, true) => ADDED,
                (true, false) => REMOVED,
                (true, true) => KEPT,
                (false, false) => Color32::TRANSPARENT,
            }
        })
        .collect();
    ColorImage::new([w, h], pixels)
}

/// Pixels added and removed, for the legend.
pub fn diff_counts(before: &Mask, now: &Mask) -> (u64, u64) {
    if before.width() != now.width() || before.height() != now.height() {
        return (now.count_foreground(), 0);
    }
    before
        .as_bytes()
        .iter()
        .zip(now.as_bytes())
        .fold((0, 0), |(a, r), (&b, &n)| {
            (a + (n != 0 && b == 0) as u64, r + (b != 0 && n == 0) as u64)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn added_removed_and_kept_pixels_are_told_apart() {
        let mut before = Mask::new(4, 1);
        before.set(0, 0, true);
        before.set(1, 0, true);
        let mut now = Mask::new(4, 1);
        now.set(1, 0, true);
        now.set(2, 0, true);
        let img = diff_pixels(&before, &now);
        assert_eq!(img.pixels, vec![REMOVED, KEPT, ADDED, Color32::TRANSPARENT]);
        assert_eq!(diff_counts(&before, &now), (1, 1));
    }
}
