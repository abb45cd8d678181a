//! How far a click is from the edge of the answer it corrects. An annotator, like the
//! scripted clicker, clicks in the middle of the part that is wrong: a click "region" on
//! a strip the answer missed sits about as far from the answer's edge as from the
//! region's true edge beyond it, and a click "not region" on a strip too many as far from
//! the answer's edge as from the true edge inside it. So the gap, read off the answer on
//! screen when the click is made, says how far the region runs on past the click (or
//! stops short of it), where no image edge says so (`ground_box`).

use crate::mask::Mask;

/// Gaps beyond this many pixels are not read: a click that far from the answer is on a
/// part of its own, not on a strip along the answer's edge.
pub const GAP_MAX: f32 = 160.0;

/// The offset (pixels, dx and dy) from click point (x, y) to the nearest pixel of `answer`
/// of the other kind: for a click "region" (`positive`), the nearest pixel in the answer; for
/// "not region", the nearest pixel outside it (the image's edge counts as outside). None
/// when there is none within `GAP_MAX`, the point is off the image, or the point already
/// has the click's answer.
pub fn gap(answer: &Mask, x: f32, y: f32, positive: bool) -> Option<[f32; 2]> {
    let (w, h) = (answer.width() as i64, answer.height() as i64);
    if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
        return None;
    }
    let (cx, cy) = (x as i64, y as i64);
    if cx >= w || cy >= h || answer.get(cx as u32, cy as u32) == positive {
        return None;
    }
    let r = GAP_MAX as i64;
    let mut best = f32::INFINITY;
    let mut at = [0.0f32; 2];
    if !positive {
        // The image's edge: outside it nothing is region.
        let edge = [
            (x, [-x, 0.0]),
            (y, [0.0, -y]),
            (w as f32 - x, [w as f32 - x, 0.0]),
            (h as f32 - y, [0.0, h as f32 - y]),
        ];
        for (d, v) in edge {
            if d < best {
                (best, at) = (d, v);
            }
        }
    }
    for py in (cy - r).max(0)..(cy + r + 1).min(h) {
        let dy = (py as f32 + 0.5 - y).abs();
        if dy >= best {
            continue;
        }
        let row = answer.row(py as u32);
        for px in (cx - r).max(0)..(cx + r + 1).min(w) {
            if (row[px as usize] != 0) == positive {
                let (dx, dy) = (px as f32 + 0.5 - x, py as f32 + 0.5 - y);
                let d = dx.hypot(dy);
                if d < best {
                    (best, at) = (d, [dx, dy]);
                }
            }
        }
    }
    (best <= GAP_MAX).then_some(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_click_reads_its_distance_to_the_answer_of_the_other_kind() {
        let mut m = Mask::new(100, 80);
        for y in 20..40 {
            m.fill_span(y, 10, 60, true);
        }
        // 10.5 rows below the answer's last row (39, centre 39.5).
        assert_eq!(gap(&m, 30.5, 50.0, true), Some([0.0, -10.5]));
        // Inside, 5.5 from the first row outside (row 19's centre is 19.5).
        assert_eq!(gap(&m, 30.5, 25.0, false), Some([0.0, -5.5]));
        // Near the image's edge, which counts as outside.
        assert_eq!(gap(&m, 12.0, 30.5, false), Some([-2.5, 0.0]));
        // Already the click's answer, or nothing of the other kind near.
        assert_eq!(gap(&m, 30.5, 25.0, true), None);
        assert_eq!(gap(&Mask::new(100, 80), 30.5, 25.0, true), None);
        // Off the image.
        assert_eq!(gap(&m, 130.0, 25.0, true), None);
    }
}
