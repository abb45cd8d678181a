//! Brush and eraser: round dabs, and strokes that join pointer samples so fast motion
//! leaves no gaps.

use crate::mask::{Mask, PixelRect};

use super::undo::StrokeRecorder;

/// The pixels a dab of `radius` at (cx, cy) covers (pixel centres within the radius).
pub fn dab_rect(mask: &Mask, cx: f32, cy: f32, radius: f32) -> PixelRect {
    let r = radius.max(0.5);
    let clamp = |v: f32, max: u32| v.floor().clamp(0.0, max as f32) as u32;
    PixelRect {
        x0: clamp(cx - r, mask.width()),
        y0: clamp(cy - r, mask.height()),
        x1: clamp(cx + r + 1.0, mask.width()),
        y1: clamp(cy + r + 1.0, mask.height()),
    }
}

/// Paints (or erases, `value = false`) a disc: one span per row.
pub fn dab(mask: &mut Mask, rec: &mut StrokeRecorder, cx: f32, cy: f32, radius: f32, value: bool) {
    let rect = dab_rect(mask, cx, cy, radius);
    if rect.is_empty() {
        return;
    }
    rec.touch(mask, rect);
    let r = radius.max(0.5);
    let r2 = r * r;
    for y in rect.y0..rect.y1 {
        let dy = y as f32 + 0.5 - cy;
        let rem = r2 - dy * dy;
        if rem < 0.0 {
            continue;
        }
        let half = rem.sqrt();
        // Pixel x is inside when its centre x + 0.5 lies in [cx - half, cx + half].
        let x0 = (cx - half - 0.5).ceil().max(0.0);
        let x1 = (cx + half - 0.5).floor() + 1.0;
        if x1 <= x0 {
            continue;
        }
        mask.fill_span(y, x0 as u32, x1.min(mask.width() as f32) as u32, value);
    }
}

/// A stroke segment from one pointer sample to the next: dabs no farther apart than a
/// quarter radius (at least a pixel), so the painted band has no scallops.
pub fn segment(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    from: (f32, f32),
    to: (f32, f32),
    radius: f32,
    value: bool,
) {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let len = (dx * dx + dy * dy).sqrt();
    let step = (radius / 4.0).max(1.0);
    let n = (len / step).ceil().max(1.0) as u32;
    for i in 1..=n {
        let t = i as f32 / n as f32;
        dab(mask, rec, from.0 + dx * t, from.1 + dy * t, radius, value);
    }
}
