//! A scripted annotator, the way interactive-segmentation papers count effort (NoC@90:
//! the number of corrections to reach 90 % IoU): it looks at where its mask and the
//! ground truth disagree, takes the largest region of disagreement, and corrects it with
//! one brush stroke (a missed region) or one eraser stroke (a spurious one), the app's own
//! tools, until the IoU reaches the target or it gives up.
//!
//! One stroke: the region's interior (pixels at least `r` from its edge, `r` = 0.8 of its
//! largest inscribed radius, at most `max_radius`) is traced from one end to the other
//! along its longest axis with a brush of radius `r`, as a person drags along a lane. The
//! stroke may spill over a curved region's edge; the next corrections pay for that, as
//! they would for a person.

use super::mask::{Mask, PixelRect};
use super::paint::brush;
use super::paint::undo::StrokeRecorder;

/// How the annotator works.
#[derive(Clone, Copy, Debug)]
pub struct Script {
    /// Stop at this IoU (0.9 for NoC@90).
    pub target_iou: f64,
    /// Give up after this many strokes (the papers' 20).
    pub max_strokes: u32,
    /// The largest brush, in pixels.
    pub max_radius: f32,
}

impl Default for Script {
    fn default() -> Self {
        Script {
            target_iou: 0.9,
            max_strokes: 20,
            max_radius: 48.0,
        }
    }
}

/// What correcting one mask took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effort {
    pub strokes: u32,
    /// Pixels the strokes changed.
    pub painted: u64,
    /// The IoU reached (1 when mask and ground truth are both empty).
    pub iou: f64,
    pub reached: bool,
}

/// IoU of two masks of one size (1 when both are empty).
pub fn iou(a: &Mask, b: &Mask) -> f64 {
    match a.intersection_union(b) {
        Some((_, 0)) | None => 1.0,
        Some((i, u)) => i as f64 / u as f64,
    }
}

/// Corrects `start` towards `gt` (same size) as `script` says.
pub fn correct(start: &Mask, gt: &Mask, script: &Script) -> Effort {
    let mut mask = start.clone();
    // Outside the box around both masks (grown by each stroke) nothing differs, so
    // every measure is taken inside it.
    let mut rect = bounds(&mask).union(&bounds(gt));
    let mut effort = Effort {
        strokes: 0,
        painted: 0,
        iou: 1.0,
        reached: false,
    };
    loop {
        effort.iou = iou_in(&mask, gt, rect);
        if effort.iou >= script.target_iou {
            effort.reached = true;
            return effort;
        }
        if effort.strokes >= script.max_strokes {
            return effort;
        }
        let Some(region) = largest_error(&mask, gt, rect) else {
            return effort;
        };
        let grown = grow(rect, script.max_radius + 2.0, &mask);
        let before = mask.copy_rect(grown);
        stroke(&mut mask, &region, script.max_radius);
        effort.strokes += 1;
        let changed = before
            .iter()
            .zip(mask.copy_rect(grown))
            .filter(|(a, b)| (**a != 0) != (*b != 0))
            .count() as u64;
        effort.painted += changed;
        rect = grown;
        if changed == 0 {
            // A region too thin for any stroke: a person would zoom in; the script stops.
            return effort;
        }
    }
}

/// `rect` grown by `by` pixels on every side, within the mask.
fn grow(rect: PixelRect, by: f32, m: &Mask) -> PixelRect {
    let by = by.ceil() as u32;
    PixelRect {
        x0: rect.x0.saturating_sub(by),
        y0: rect.y0.saturating_sub(by),
        x1: (rect.x1 + by).min(m.width()),
        y1: (rect.y1 + by).min(m.height()),
    }
}

/// IoU counted inside `rect` (1 when both are empty there).
fn iou_in(a: &Mask, b: &Mask, rect: PixelRect) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for y in rect.y0..rect.y1 {
        let (ra, rb) = (a.row(y), b.row(y));
        for x in rect.x0 as usize..rect.x1 as usize {
            let (p, q) = (ra[x] != 0, rb[x] != 0);
            inter += u64::from(p && q);
            union += u64::from(p || q);
        }
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

/// One region of disagreement: its pixels (inside `rect`, row-major, 1 = in the region)
/// and whether the ground truth has it (a miss to paint) or not (to erase).
struct Region {
    rect: PixelRect,
    pixels: Vec<u8>,
    paint: bool,
    size: usize,
}

/// The largest 4-connected region where `mask` and `gt` differ, within the box around
/// both (only there can they differ).
fn largest_error(mask: &Mask, gt: &Mask, rect: PixelRect) -> Option<Region> {
    let w = mask.width() as usize;
    if rect.is_empty() {
        return None;
    }
    let (x0, y0) = (rect.x0 as usize, rect.y0 as usize);
    let (rw, rh) = (rect.width() as usize, rect.height() as usize);
    let (mb, gb) = (mask.as_bytes(), gt.as_bytes());
    // 0: agree; 1: missed (gt only); 2: spurious (mask only).
    let mut err = vec![0u8; rw * rh];
    for y in 0..rh {
        for x in 0..rw {
            let i = (y0 + y) * w + x0 + x;
            let (m, g) = (mb[i] != 0, gb[i] != 0);
            err[y * rw + x] = match (m, g) {
                (false, true) => 1,
                (true, false) => 2,
                _ => 0,
            };
        }
    }
    let mut label = vec![0u32; rw * rh];
    let mut best: Option<(u32, usize, u8)> = None;
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..rw * rh {
        if err[start] == 0 || label[start] != 0 {
            continue;
        }
        next += 1;
        let kind = err[start];
        let mut size = 0;
        label[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = (i % rw, i / rw);
            let mut visit = |j: usize| {
                if err[j] == kind && label[j] == 0 {
                    label[j] = next;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < rw {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - rw);
            }
            if y + 1 < rh {
                visit(i + rw);
            }
        }
        if best.is_none_or(|(_, s, _)| size > s) {
            best = Some((next, size, kind));
        }
    }
    let (id, size, kind) = best?;
    Some(Region {
        rect,
        pixels: label.iter().map(|&l| u8::from(l == id)).collect(),
        paint: kind == 1,
        size,
    })
}

/// The box around a mask's foreground (empty for an empty mask).
fn bounds(m: &Mask) -> PixelRect {
    let (w, h) = (m.width(), m.height());
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        let row = m.row(y);
        if let Some(first) = row.iter().position(|&v| v != 0) {
            let last = row.iter().rposition(|&v| v != 0).unwrap_or(first);
            x0 = x0.min(first as u32);
            x1 = x1.max(last as u32 + 1);
            y0 = y0.min(y);
            y1 = y1.max(y + 1);
        }
    }
    if x1 <= x0 {
        return PixelRect {
            x0: 0,
            y0: 0,
            x1: 0,
            y1: 0,
        };
    }
    PixelRect { x0, y0, x1, y1 }
}

/// Distance (chamfer 3-4, in pixels) from each region pixel to the nearest pixel outside
/// it (the box's edge counts as outside).
fn distances(r: &Region) -> Vec<f32> {
    let (w, h) = (r.rect.width() as usize, r.rect.height() as usize);
    let inf = u32::MAX / 4;
    let mut d: Vec<u32> = r
        .pixels
        .iter()
        .map(|&p| if p != 0 { inf } else { 0 })
        .collect();
    let at = |d: &[u32], x: isize, y: isize| -> u32 {
        if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
            0
        } else {
            d[y as usize * w + x as usize]
        }
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let v = (at(&d, x - 1, y) + 3)
                .min(at(&d, x, y - 1) + 3)
                .min(at(&d, x - 1, y - 1) + 4)
                .min(at(&d, x + 1, y - 1) + 4);
            d[i] = d[i].min(v);
        }
    }
    for y in (0..h as isize).rev() {
        for x in (0..w as isize).rev() {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let v = (at(&d, x + 1, y) + 3)
                .min(at(&d, x, y + 1) + 3)
                .min(at(&d, x + 1, y + 1) + 4)
                .min(at(&d, x - 1, y + 1) + 4);
            d[i] = d[i].min(v);
        }
    }
    d.into_iter().map(|v| v as f32 / 3.0).collect()
}

/// One stroke along the region's interior (see the module comment).
fn stroke(mask: &mut Mask, r: &Region, max_radius: f32) {
    let d = distances(r);
    let w = r.rect.width() as usize;
    let deepest = d.iter().copied().fold(0.0f32, f32::max);
    let radius = (0.8 * deepest).clamp(0.5, max_radius);
    // The interior: pixels at least `radius` deep (at least the deepest one).
    let ridge: Vec<(f32, f32)> = d
        .iter()
        .enumerate()
        .filter(|(_, v)| **v >= radius.min(deepest))
        .map(|(i, _)| {
            (
                (r.rect.x0 as usize + i % w) as f32 + 0.5,
                (r.rect.y0 as usize + i / w) as f32 + 0.5,
            )
        })
        .collect();
    if ridge.is_empty() || r.size == 0 {
        return;
    }
    // Its longest axis (principal component) and the two ends along it.
    let n = ridge.len() as f32;
    let (mx, my) = ridge
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut sxx, mut syy, mut sxy) = (0.0f32, 0.0f32, 0.0f32);
    for (x, y) in &ridge {
        let (dx, dy) = (x - mx, y - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (ux, uy) = (angle.cos(), angle.sin());
    let proj = |p: &(f32, f32)| (p.0 - mx) * ux + (p.1 - my) * uy;
    let lo = ridge
        .iter()
        .min_by(|a, b| proj(a).total_cmp(&proj(b)))
        .copied()
        .unwrap_or((mx, my));
    let hi = ridge
        .iter()
        .max_by(|a, b| proj(a).total_cmp(&proj(b)))
        .copied()
        .unwrap_or((mx, my));
    let mut rec = StrokeRecorder::default();
    brush::dab(mask, &mut rec, lo.0, lo.1, radius, r.paint);
    brush::segment(mask, &mut rec, lo, hi, radius, r.paint);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect_mask(w: u32, h: u32, x0: u32, y0: u32, x1: u32, y1: u32) -> Mask {
        let mut m = Mask::new(w, h);
        for y in y0..y1 {
            m.fill_span(y, x0, x1, true);
        }
        m
    }

    #[test]
    fn a_perfect_start_needs_no_stroke() {
        let gt = rect_mask(200, 100, 40, 50, 160, 80);
        let e = correct(&gt, &gt, &Script::default());
        assert_eq!((e.strokes, e.painted, e.reached), (0, 0, true));
    }

    #[test]
    fn a_lane_from_nothing_takes_few_strokes_and_a_near_miss_fewer() {
        // A lane-like band, 120 x 30 px.
        let gt = rect_mask(320, 180, 100, 120, 220, 150);
        let empty = Mask::new(320, 180);
        let from_empty = correct(&empty, &gt, &Script::default());
        assert!(from_empty.reached, "{from_empty:?}");
        assert!(
            from_empty.strokes >= 1 && from_empty.strokes <= 6,
            "{from_empty:?}"
        );
        assert!(from_empty.painted as f64 >= 0.9 * 120.0 * 30.0 * 0.9);
        // A proposal shifted by 8 px: an eraser stroke and a brush stroke or so.
        let near = rect_mask(320, 180, 108, 120, 228, 150);
        let from_near = correct(&near, &gt, &Script::default());
        assert!(from_near.reached, "{from_near:?}");
        assert!(from_near.strokes < from_empty.strokes || from_near.painted < from_empty.painted);
        // A spurious blob is erased.
        let mut extra = gt.clone();
        for y in 10..60 {
            extra.fill_span(y, 10, 90, true);
        }
        let e = correct(&extra, &gt, &Script::default());
        assert!(e.reached && e.strokes >= 1, "{e:?}");
    }

    #[test]
    fn it_gives_up_after_max_strokes() {
        // A checkerboard of single pixels cannot be painted with round strokes in 3.
        let mut gt = Mask::new(40, 40);
        for y in 0..40 {
            for x in 0..40 {
                if (x + y) % 2 == 0 {
                    gt.set(x, y, true);
                }
            }
        }
        let e = correct(
            &Mask::new(40, 40),
            &gt,
            &Script {
                max_strokes: 3,
                ..Script::default()
            },
        );
        assert!(!e.reached && e.strokes <= 3, "{e:?}");
    }
}
