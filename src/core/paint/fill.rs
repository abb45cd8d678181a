//! Fills: an enclosed hole of the mask, and a region of similar colour on the image.

use crate::core::mask::{Mask, PixelRect};

use super::undo::StrokeRecorder;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FillError {
    #[error("({x}, {y}) is outside the image")]
    Outside { x: u32, y: u32 },
    #[error("({x}, {y}) is already {what}")]
    AlreadyFilled { x: u32, y: u32, what: &'static str },
    #[error("the region at ({x}, {y}) reaches the image border: it is not an enclosed hole")]
    NotEnclosed { x: u32, y: u32 },
}

/// Marks the 4-connected region around (x, y) for which `inside(x, y)` holds, by scanline
/// spans; returns the region's pixels as one bool per pixel and whether it touched the
/// border.
fn flood(
    width: u32,
    height: u32,
    x: u32,
    y: u32,
    inside: impl Fn(u32, u32) -> bool,
) -> (Vec<bool>, bool, PixelRect) {
    let (w, h) = (width as usize, height as usize);
    let mut seen = vec![false; w * h];
    let mut stack = vec![(x, y)];
    let mut border = false;
    let mut bounds = PixelRect {
        x0: x,
        y0: y,
        x1: x + 1,
        y1: y + 1,
    };
    while let Some((sx, sy)) = stack.pop() {
        let row = sy as usize * w;
        if seen[row + sx as usize] || !inside(sx, sy) {
            continue;
        }
        let mut l = sx;
        while l > 0 && !seen[row + l as usize - 1] && inside(l - 1, sy) {
            l -= 1;
        }
        let mut r = sx;
        while (r as usize) + 1 < w && !seen[row + r as usize + 1] && inside(r + 1, sy) {
            r += 1;
        }
        for px in l..=r {
            seen[row + px as usize] = true;
        }
        border |= l == 0 || r as usize == w - 1 || sy == 0 || sy as usize == h - 1;
        bounds = bounds.union(&PixelRect {
            x0: l,
            y0: sy,
            x1: r + 1,
            y1: sy + 1,
        });
        for ny in [sy.wrapping_sub(1), sy + 1] {
            if ny as usize >= h {
                continue;
            }
            let nrow = ny as usize * w;
            let mut px = l;
            while px <= r {
                if !seen[nrow + px as usize] && inside(px, ny) {
                    stack.push((px, ny));
                    // One seed per run of fillable pixels in the neighbouring row.
                    while px <= r && inside(px, ny) {
                        px += 1;
                    }
                } else {
                    px += 1;
                }
            }
        }
    }
    (seen, border, bounds)
}

fn write_region(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    region: &[bool],
    bounds: PixelRect,
    value: bool,
) {
    rec.touch(mask, bounds);
    let w = mask.width() as usize;
    for y in bounds.y0..bounds.y1 {
        let row = mask.row_mut(y);
        for x in bounds.x0 as usize..bounds.x1 as usize {
            if region[y as usize * w + x] {
                row[x] = value as u8;
            }
        }
    }
    mask.mark_dirty(bounds);
}

/// A byte the hole fill writes while it explores; never left in a mask.
const PENDING: u8 = 2;

/// Fills the background hole around (x, y) with foreground. Refuses a region that
/// reaches the border: that is the outside, not a hole.
///
/// The region is marked in the mask itself (no second bitmap), then either committed or
/// rolled back, so a whole-image hole costs about two passes over it.
pub fn fill_hole(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    x: u32,
    y: u32,
) -> Result<PixelRect, FillError> {
    if x >= mask.width() || y >= mask.height() {
        return Err(FillError::Outside { x, y });
    }
    if mask.get(x, y) {
        return Err(FillError::AlreadyFilled {
            x,
            y,
            what: "inside the mask",
        });
    }
    let (w, h) = (mask.width(), mask.height());
    let mut stack = vec![(x, y)];
    let mut border = false;
    let mut bounds = PixelRect {
        x0: x,
        y0: y,
        x1: x + 1,
        y1: y + 1,
    };
    while let Some((sx, sy)) = stack.pop() {
        let row = mask.row_mut(sy);
        if row[sx as usize] != 0 {
            continue;
        }
        let (mut l, mut r) = (sx as usize, sx as usize);
        while l > 0 && row[l - 1] == 0 {
            l -= 1;
        }
        while r + 1 < w as usize && row[r + 1] == 0 {
            r += 1;
        }
        row[l..=r].fill(PENDING);
        border |= l == 0 || r + 1 == w as usize || sy == 0 || sy + 1 == h;
        bounds = bounds.union(&PixelRect {
            x0: l as u32,
            y0: sy,
            x1: r as u32 + 1,
            y1: sy + 1,
        });
        for ny in [sy.wrapping_sub(1), sy + 1] {
            if ny >= h {
                continue;
            }
            let nrow = mask.row(ny);
            let mut px = l;
            while px <= r {
                if nrow[px] == 0 {
                    stack.push((px as u32, ny));
                    // One seed per run of fillable pixels in the neighbouring row.
                    while px <= r && nrow[px] == 0 {
                        px += 1;
                    }
                } else {
                    px += 1;
                }
            }
        }
    }
    let commit = if border { 0 } else { 1 };
    if !border {
        rec.touch_mapped(mask, bounds, |v| if v == PENDING { 0 } else { v });
    }
    for yy in bounds.y0..bounds.y1 {
        for p in &mut mask.row_mut(yy)[bounds.x0 as usize..bounds.x1 as usize] {
            if *p == PENDING {
                *p = commit;
            }
        }
    }
    if border {
        return Err(FillError::NotEnclosed { x, y });
    }
    mask.mark_dirty(bounds);
    Ok(bounds)
}

/// Paints the region of the image around (x, y) whose colour is within `tolerance`
/// (0–255, max channel difference) of the clicked pixel: road surface in one click.
pub fn fill_similar_colour(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    rgb: &[u8],
    x: u32,
    y: u32,
    tolerance: u8,
    value: bool,
) -> Result<PixelRect, FillError> {
    let (w, h) = (mask.width(), mask.height());
    if x >= w || y >= h || rgb.len() != w as usize * h as usize * 3 {
        return Err(FillError::Outside { x, y });
    }
    let at = |px: u32, py: u32| {
        let i = (py as usize * w as usize + px as usize) * 3;
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    let seed = at(x, y);
    let tol = tolerance as i16;
    let (region, _, bounds) = flood(w, h, x, y, |px, py| {
        let c = at(px, py);
        (0..3).all(|k| (c[k] as i16 - seed[k] as i16).abs() <= tol)
    });
    write_region(mask, rec, &region, bounds, value);
    Ok(bounds)
}
