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
use super::paint::undo::StrokeRecorder;
use super::paint::{brush, fill, superpixel};
use super::superpixels::Superpixels;

/// How the annotator works.
#[derive(Clone, Copy, Debug)]
pub struct Script {
    /// Stop at this IoU (0.9 for NoC@90).
    pub target_iou: f64,
    /// Give up after this many strokes (the papers' 20).
    pub max_strokes: u32,
    /// The largest brush, in pixels.
    pub max_radius: f32,
    /// A lower IoU whose stroke count is noted on the way (0.85 for NoC@85).
    pub milestone_iou: f64,
}

impl Default for Script {
    fn default() -> Self {
        Script {
            target_iou: 0.9,
            max_strokes: 20,
            max_radius: 48.0,
            milestone_iou: 0.85,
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
    /// Strokes when the IoU first reached `Script::milestone_iou` (None: never).
    pub at_milestone: Option<u32>,
}

/// IoU of two masks of one size (1 when both are empty).
pub fn iou(a: &Mask, b: &Mask) -> f64 {
    match a.intersection_union(b) {
        Some((_, 0)) | None => 1.0,
        Some((i, u)) => i as f64 / u as f64,
    }
}

/// Corrects `start` towards `gt` (same size) as `script` says, with the brush and the
/// eraser only.
pub fn correct(start: &Mask, gt: &Mask, script: &Script) -> Effort {
    correct_with(start, gt, script, Primary::Brush)
}

/// The tool the annotator reaches for first to add a missed region; the eraser takes
/// spurious ones away, and the brush steps in where the tool made things worse.
#[derive(Clone, Copy)]
pub enum Primary<'a> {
    Brush,
    /// A colour-fill click at the missed region's innermost pixel (`rgb`: the image).
    ColourFill {
        rgb: &'a [u8],
        tolerance: u8,
        horizon: u32,
    },
    /// A superpixel-brush stroke along the missed region's interior.
    SuperpixelBrush {
        sp: &'a Superpixels,
        horizon: u32,
    },
    /// A superpixel-fill click at the missed region's innermost pixel.
    SuperpixelFill {
        sp: &'a Superpixels,
        tolerance: f32,
        horizon: u32,
    },
}

/// Corrects `start` towards `gt` with `primary` first. Every stroke, click and undo
/// counts as one action (`Effort::strokes`): a fill that spilled (more of what it added
/// lies outside the ground truth than inside) is undone, two actions spent, and the
/// brush does that region instead, as a person would.
pub fn correct_with(start: &Mask, gt: &Mask, script: &Script, primary: Primary<'_>) -> Effort {
    let mut mask = start.clone();
    // Outside the box around both masks (grown by each change) nothing differs, so
    // every measure is taken inside it.
    let mut rect = bounds(&mask).union(&bounds(gt));
    let mut effort = Effort {
        strokes: 0,
        painted: 0,
        iou: 1.0,
        reached: false,
        at_milestone: None,
    };
    loop {
        effort.iou = iou_in(&mask, gt, rect);
        if effort.iou >= script.milestone_iou && effort.at_milestone.is_none() {
            effort.at_milestone = Some(effort.strokes);
        }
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
        let before = mask.clone();
        // The tool is for areas, the brush for slivers (a person switches too): it is
        // tried on a missed region at least `MIN_TOOL_DEPTH` deep, while there is room
        // for it, its undo and a stroke.
        let tool_rect = if region.paint
            && effort.strokes + 2 < script.max_strokes
            && depth(&region) >= MIN_TOOL_DEPTH
        {
            apply_primary(&mut mask, &region, script.max_radius, primary)
        } else {
            None
        };
        if let Some(changed) = tool_rect {
            effort.strokes += 1;
            let (inside, outside) = added_split(&before, &mask, gt);
            if inside > outside {
                effort.painted += inside + outside;
                rect = rect.union(&changed);
                continue;
            }
            // Spilled (or took nothing): undo it, and stroke with the brush instead.
            mask = before.clone();
            effort.strokes += 1;
        }

        let grown = grow(rect, script.max_radius + 2.0, &mask);
        stroke(&mut mask, &region, script.max_radius);
        effort.strokes += 1;
        let changed = changed_pixels(&before, &mask);
        effort.painted += changed;
        rect = grown;
        if changed == 0 {
            // A region too thin for any stroke: a person would zoom in; the script stops.
            return effort;
        }
    }
}

/// How deep (pixels from its edge) a missed region must be for the annotator to reach
/// for the region tool rather than the brush: half a superpixel.
const MIN_TOOL_DEPTH: f32 = 10.0;

/// The region's largest distance from its edge.
fn depth(r: &Region) -> f32 {
    distances(r).into_iter().fold(0.0, f32::max)
}

/// Pixels set in `after` but not in `before`, inside and outside `gt`.
fn added_split(before: &Mask, after: &Mask, gt: &Mask) -> (u64, u64) {
    let (mut inside, mut outside) = (0, 0);
    for ((b, a), g) in before
        .as_bytes()
        .iter()
        .zip(after.as_bytes())
        .zip(gt.as_bytes())
    {
        if *a != 0 && *b == 0 {
            if *g != 0 {
                inside += 1;
            } else {
                outside += 1;
            }
        }
    }
    (inside, outside)
}

fn changed_pixels(a: &Mask, b: &Mask) -> u64 {
    a.as_bytes()
        .iter()
        .zip(b.as_bytes())
        .filter(|(p, q)| (**p != 0) != (**q != 0))
        .count() as u64
}

/// The primary tool on a missed region; the rectangle it may have changed, or None for
/// the plain brush (the caller strokes).
fn apply_primary(
    mask: &mut Mask,
    region: &Region,
    max_radius: f32,
    primary: Primary<'_>,
) -> Option<PixelRect> {
    let mut rec = StrokeRecorder::default();
    match primary {
        Primary::Brush => None,
        Primary::ColourFill {
            rgb,
            tolerance,
            horizon,
        } => {
            let (x, y) = innermost(region);
            Some(
                fill::fill_similar_colour(mask, &mut rec, rgb, x, y, tolerance, horizon, true)
                    .unwrap_or(NOTHING),
            )
        }
        Primary::SuperpixelFill {
            sp,
            tolerance,
            horizon,
        } => {
            let (x, y) = innermost(region);
            let labels = superpixel::grow(sp, x, y, tolerance, horizon).unwrap_or_default();
            Some(superpixel::paint_labels(
                mask, &mut rec, sp, &labels, horizon, true,
            ))
        }
        Primary::SuperpixelBrush { sp, horizon } => {
            let (ends, radius) = ridge_ends(region, max_radius)?;
            let labels = superpixel::labels_along(sp, &[ends.0, ends.1], radius);
            Some(superpixel::paint_labels(
                mask, &mut rec, sp, &labels, horizon, true,
            ))
        }
    }
}

const NOTHING: PixelRect = PixelRect {
    x0: 0,
    y0: 0,
    x1: 0,
    y1: 0,
};

/// The region's pixel farthest from its edge: where a person clicks a fill.
pub(crate) fn innermost(r: &Region) -> (u32, u32) {
    let d = distances(r);
    let w = r.rect.width() as usize;
    let i = d
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    (r.rect.x0 + (i % w) as u32, r.rect.y0 + (i / w) as u32)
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
pub(crate) fn iou_in(a: &Mask, b: &Mask, rect: PixelRect) -> f64 {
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
pub(crate) struct Region {
    pub(crate) rect: PixelRect,
    pub(crate) pixels: Vec<u8>,
    pub(crate) paint: bool,
    pub(crate) size: usize,
}

/// The largest 4-connected region where `mask` and `gt` differ, within the box around
/// both (only there can they differ).
pub(crate) fn largest_error(mask: &Mask, gt: &Mask, rect: PixelRect) -> Option<Region> {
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
    // The first of the largest, in scan order.
    let best = crate::pieces::pieces(&err, rw).into_iter().fold(
        None::<Vec<usize>>,
        |best, p| match best {
            Some(b) if b.len() >= p.len() => Some(b),
            _ => Some(p),
        },
    )?;
    let mut pixels = vec![0u8; rw * rh];
    for &i in &best {
        pixels[i] = 1;
    }
    Some(Region {
        rect,
        pixels,
        paint: err[best[0]] == 1,
        size: best.len(),
    })
}

/// The box around a mask's foreground (empty for an empty mask).
pub(crate) fn bounds(m: &Mask) -> PixelRect {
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

/// The two ends of the region's interior along its longest axis, and the brush radius
/// that stays inside (see the module comment); None for an empty region.
/// A straight stroke: its two ends (image pixels) and its radius.
type StrokeLine = (((f32, f32), (f32, f32)), f32);

fn ridge_ends(r: &Region, max_radius: f32) -> Option<StrokeLine> {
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
        return None;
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
    Some(((lo, hi), radius))
}

/// One brush (or eraser) stroke along the region's interior.
fn stroke(mask: &mut Mask, r: &Region, max_radius: f32) {
    let Some(((lo, hi), radius)) = ridge_ends(r, max_radius) else {
        return;
    };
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

    /// A trapezoid of road on a textured image: the superpixel fill gets there in one
    /// click where the brush needs several strokes; a colour fill that floods is undone.
    #[test]
    fn a_fill_that_fits_takes_one_click_and_one_that_floods_is_undone() {
        let (w, h) = (200u32, 120u32);
        let mut gt = Mask::new(w, h);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        for y in 0..h {
            // The road widens towards the bottom, from x 80..120 at row 60.
            let half = 20 + (y.saturating_sub(60)) * 3 / 2;
            for x in 0..w {
                let road = y >= 60 && x + half >= 100 && x < 100 + half;
                if road {
                    gt.set(x, y, true);
                }
                let n = ((x * 37 + y * 11) % 13) as u8;
                let v = if road { 70 + n } else { 150 + n };
                let i = ((y * w + x) * 3) as usize;
                rgb[i..i + 3].copy_from_slice(&[v, v, v]);
            }
        }
        let sp = crate::superpixels::compute(
            &rgb,
            w,
            h,
            crate::superpixels::SlicParams {
                step: 10,
                ..Default::default()
            },
            &std::sync::atomic::AtomicBool::new(false),
        )
        .unwrap();
        let empty = Mask::new(w, h);
        let script = Script::default();
        let brush = correct(&empty, &gt, &script);
        let fill = correct_with(
            &empty,
            &gt,
            &script,
            Primary::SuperpixelFill {
                sp: &sp,
                tolerance: 8.0,
                horizon: 0,
            },
        );
        assert!(brush.reached && fill.reached, "{brush:?} {fill:?}");
        assert_eq!(fill.strokes, 1, "{fill:?}");
        assert!(brush.strokes > fill.strokes, "{brush:?}");
        // A colour fill with a tolerance that takes the whole image floods: undone, and
        // the brush does the rest.
        let flood = correct_with(
            &empty,
            &gt,
            &script,
            Primary::ColourFill {
                rgb: &rgb,
                tolerance: 255,
                horizon: 0,
            },
        );
        assert!(flood.strokes > brush.strokes, "{flood:?} vs {brush:?}");
        assert!(
            flood.painted <= brush.painted * 2,
            "the floods were undone: {flood:?}"
        );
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
