//! The region keeps a margin inside the lines that bound it: where a row of the region
//! ends on a strong image edge (a lane line, a kerb, a car's outline), the end moves in
//! by `Weights::margin` metres on the ground. A car's path keeps clear of the paint and
//! the kerb, and the regions annotators draw do too; an edge the cut made across plain
//! tarmac (between clicks) is not an image edge and stays where the clicks put it.

use super::context::lab_d2;
use super::terms::Terms;

/// Pixels either side of a run's end searched for the edge it stops at.
const SEARCH: usize = 2;

/// Moves each row-run end of `out` that lies on a colour step of at least
/// `Weights::edge_step` CIELAB units in by the margin (never into a clicked superpixel
/// of the region: those stay whole).
pub(super) fn inset_from_edges(t: &Terms<'_>, out: &mut [u8]) {
    let ctx = t.ctx;
    let (w, h) = (ctx.width as usize, ctx.height as usize);
    if t.w.margin <= 0.0 || w < 2 * SEARCH + 2 {
        return;
    }
    let labels = ctx.sp.labels();
    let step2 = t.w.edge_step * t.w.edge_step;
    let principal = super::context::principal_row(ctx.height);
    let held = |p: usize| t.hard[labels[p] as usize] == Some(true) || t.click_at(p) == Some(true);
    for y in (ctx.horizon as usize).min(h)..h {
        // Lateral metres to pixels at this row: a metre at depth z spans f / z pixels,
        // and z = f * mount / (y - principal row).
        let below = (y as f32 + 0.5 - principal).max(0.0);
        let dx = (t.w.margin * below / super::context::MOUNT_HEIGHT).round() as usize;
        if dx == 0 {
            continue;
        }
        let row = y * w;
        let on_edge = |x: usize| -> bool {
            // A colour step between x - 1 and x, or near it.
            (x.saturating_sub(SEARCH).max(1)..(x + SEARCH + 1).min(w))
                .any(|k| lab_d2(&ctx.lab[row + k - 1], &ctx.lab[row + k]) >= step2)
        };
        let mut x = 0;
        while x < w {
            if out[row + x] == 0 {
                x += 1;
                continue;
            }
            let a = x;
            while x < w && out[row + x] != 0 {
                x += 1;
            }
            let b = x; // the run is a..b
            let cut_left = a > 0 && on_edge(a);
            let cut_right = b < w && on_edge(b);
            if cut_left {
                let end = row + (a + dx).min(b);
                let stop = (row + a..end).find(|&p| held(p)).unwrap_or(end);
                out[row + a..stop].fill(0);
            }
            if cut_right {
                let start = row + b.saturating_sub(dx).max(a);
                let stop = (start..row + b)
                    .rev()
                    .find(|&p| held(p))
                    .map_or(start, |p| p + 1);
                out[stop..row + b].fill(0);
            }
        }
    }
}
