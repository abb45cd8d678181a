//! Lasso / polygon fill: the pixels whose centres lie inside a polygon (even-odd rule),
//! one sorted list of edge crossings per row.

use crate::mask::{Mask, PixelRect};

use super::undo::StrokeRecorder;

/// Fills (or clears) the polygon given by its vertices in image pixels. Returns the
/// rectangle written, or `None` for a degenerate polygon.
pub fn fill_polygon(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    points: &[(f32, f32)],
    value: bool,
) -> Option<PixelRect> {
    if points.len() < 3 {
        return None;
    }
    let (w, h) = (mask.width() as f32, mask.height() as f32);
    let min_y = points
        .iter()
        .map(|p| p.1)
        .fold(f32::INFINITY, f32::min)
        .max(0.0);
    let max_y = points
        .iter()
        .map(|p| p.1)
        .fold(f32::NEG_INFINITY, f32::max)
        .min(h);
    let min_x = points
        .iter()
        .map(|p| p.0)
        .fold(f32::INFINITY, f32::min)
        .max(0.0);
    let max_x = points
        .iter()
        .map(|p| p.0)
        .fold(f32::NEG_INFINITY, f32::max)
        .min(w);
    if !(min_y < max_y && min_x < max_x) {
        return None;
    }
    let rect = PixelRect {
        x0: min_x.floor() as u32,
        y0: min_y.floor() as u32,
        x1: (max_x.ceil() as u32).min(mask.width()),
        y1: (max_y.ceil() as u32).min(mask.height()),
    };
    rec.touch(mask, rect);
    let mut xs: Vec<f32> = Vec::with_capacity(points.len());
    for y in rect.y0..rect.y1 {
        let cy = y as f32 + 0.5;
        xs.clear();
        for i in 0..points.len() {
            let (a, b) = (points[i], points[(i + 1) % points.len()]);
            // Half-open on y so a vertex on the scanline counts once.
            if (a.1 <= cy) != (b.1 <= cy) {
                xs.push(a.0 + (cy - a.1) / (b.1 - a.1) * (b.0 - a.0));
            }
        }
        xs.sort_by(f32::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Pixel x is inside when its centre x + 0.5 is in [x_in, x_out).
            let x0 = (pair[0] - 0.5).ceil().max(0.0) as u32;
            let x1 = ((pair[1] - 0.5).ceil().max(0.0) as u32).min(mask.width());
            mask.fill_span(y, x0, x1, value);
        }
    }
    Some(rect)
}
