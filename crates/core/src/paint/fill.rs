//! Fills: an enclosed hole of the mask, and a region of similar colour on the image.

use crate::mask::{Mask, PixelRect};

use super::undo::StrokeRecorder;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FillError {
    #[error("({x}, {y}) is outside the image")]
    Outside { x: u32, y: u32 },
    #[error("({x}, {y}) is already {what}")]
    AlreadyFilled { x: u32, y: u32, what: &'static str },
    #[error("the region at ({x}, {y}) reaches the image border: it is not an enclosed hole")]
    NotEnclosed { x: u32, y: u32 },
    #[error("({x}, {y}) is above the horizon (row {horizon}): no road is up there")]
    AboveHorizon { x: u32, y: u32, horizon: u32 },
}

/// What a scanline flood explores: whether a pixel may join the region (not yet taken),
/// and taking a horizontal run of pixels.
trait Grid {
    fn fillable(&self, x: u32, y: u32) -> bool;
    fn take(&mut self, y: u32, x0: u32, x1: u32);
}

/// The 4-connected scanline flood both fills share: takes the region around (x, y) run by
/// run; returns whether it reached the image border, and its bounds.
fn flood(grid: &mut impl Grid, width: u32, height: u32, x: u32, y: u32) -> (bool, PixelRect) {
    let mut stack = vec![(x, y)];
    let mut border = false;
    let mut bounds = PixelRect {
        x0: x,
        y0: y,
        x1: x + 1,
        y1: y + 1,
    };
    while let Some((sx, sy)) = stack.pop() {
        if !grid.fillable(sx, sy) {
            continue;
        }
        let (mut l, mut r) = (sx, sx);
        while l > 0 && grid.fillable(l - 1, sy) {
            l -= 1;
        }
        while r + 1 < width && grid.fillable(r + 1, sy) {
            r += 1;
        }
        grid.take(sy, l, r + 1);
        border |= l == 0 || r + 1 == width || sy == 0 || sy + 1 == height;
        bounds = bounds.union(&PixelRect {
            x0: l,
            y0: sy,
            x1: r + 1,
            y1: sy + 1,
        });
        for ny in [sy.wrapping_sub(1), sy + 1] {
            if ny >= height {
                continue;
            }
            let mut px = l;
            while px <= r {
                if grid.fillable(px, ny) {
                    stack.push((px, ny));
                    // One seed per run of fillable pixels in the neighbouring row.
                    while px <= r && grid.fillable(px, ny) {
                        px += 1;
                    }
                } else {
                    px += 1;
                }
            }
        }
    }
    (border, bounds)
}

/// A byte the hole fill writes while it explores; never left in a mask.
const PENDING: u8 = 2;

/// The hole fill marks the region in the mask itself: no second bitmap.
struct Hole<'a>(&'a mut Mask);

impl Grid for Hole<'_> {
    fn fillable(&self, x: u32, y: u32) -> bool {
        self.0.row(y)[x as usize] == 0
    }
    fn take(&mut self, y: u32, x0: u32, x1: u32) {
        self.0.row_mut(y)[x0 as usize..x1 as usize].fill(PENDING);
    }
}

/// Fills the background hole around (x, y) with foreground. Refuses a region that
/// reaches the border: that is the outside, not a hole.
///
/// The region is marked in place, then committed or rolled back, so a whole-image hole
/// costs about two passes over it.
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
    let (border, bounds) = flood(&mut Hole(mask), w, h, x, y);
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

/// The colour fill's default tolerance: road asphalt in the Talk2Car photos varies by
/// about this much within a lane.
pub const DEFAULT_COLOUR_TOLERANCE: u8 = 24;

/// The colour fill explores the image, keeping what it took in a bitmap of its own (the
/// mask may already hold the value it paints).
struct SimilarColour<'a> {
    rgb: &'a [u8],
    width: usize,
    seed: [u8; 3],
    tolerance: i16,
    /// Rows above this are never taken: on real frames the grey road and a grey sky or
    /// building would otherwise join.
    horizon: u32,
    taken: Vec<bool>,
}

impl Grid for SimilarColour<'_> {
    fn fillable(&self, x: u32, y: u32) -> bool {
        let p = y as usize * self.width + x as usize;
        if y < self.horizon || self.taken[p] {
            return false;
        }
        let c = &self.rgb[p * 3..p * 3 + 3];
        (0..3).all(|k| (c[k] as i16 - self.seed[k] as i16).abs() <= self.tolerance)
    }
    fn take(&mut self, y: u32, x0: u32, x1: u32) {
        let row = y as usize * self.width;
        self.taken[row + x0 as usize..row + x1 as usize].fill(true);
    }
}

/// Paints the region of the image around (x, y) whose colour is within `tolerance`
/// (0–255, max channel difference) of the clicked pixel, at or below the `horizon` row
/// (0: the whole image): road surface in one click.
#[allow(clippy::too_many_arguments)]
pub fn fill_similar_colour(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    rgb: &[u8],
    x: u32,
    y: u32,
    tolerance: u8,
    horizon: u32,
    value: bool,
) -> Result<PixelRect, FillError> {
    let (w, h) = (mask.width(), mask.height());
    if x >= w || y >= h || rgb.len() != w as usize * h as usize * 3 {
        return Err(FillError::Outside { x, y });
    }
    if y < horizon {
        return Err(FillError::AboveHorizon { x, y, horizon });
    }
    let i = (y as usize * w as usize + x as usize) * 3;
    let mut grid = SimilarColour {
        rgb,
        width: w as usize,
        seed: [rgb[i], rgb[i + 1], rgb[i + 2]],
        tolerance: tolerance as i16,
        horizon,
        taken: vec![false; w as usize * h as usize],
    };
    let (_, bounds) = flood(&mut grid, w, h, x, y);
    rec.touch(mask, bounds);
    for yy in bounds.y0..bounds.y1 {
        let taken = &grid.taken[yy as usize * w as usize..][..w as usize];
        let row = mask.row_mut(yy);
        for px in bounds.x0 as usize..bounds.x1 as usize {
            if taken[px] {
                row[px] = value as u8;
            }
        }
    }
    mask.mark_dirty(bounds);
    Ok(bounds)
}
