//! The fine stage: the superpixel cut's outline is re-cut at pixel level in a narrow band
//! around it, with the same terms per pixel, so the edge follows the image (a kerb, a lane
//! line) rather than the superpixels' outline, and a cut across a flat road is straight.
//! Pixels outside the band keep the coarse answer and hold the band's edges in place; a
//! clicked superpixel, the rows above the horizon and the outside of the box are fixed.

use super::context::{ground_distance, lab_d2};
use super::maxflow::MaxFlow;
use super::superpixel_cut::HARD;
use super::terms::Terms;
use crate::mask::Mask;
use rayon::prelude::*;

const NONE: u32 = u32::MAX;
/// About the most pixels the band holds (`band_width`).
const BAND_NODES: usize = 16_000;

/// One band pixel's terms: its log-odds (`Err`: a click's answer on its own pixel) and,
/// per 4-neighbour, the neighbour and the pair term to it.
struct MemberTerms {
    u: Result<f64, bool>,
    pairs: [Option<(usize, f64)>; 4],
}

/// The mask for a superpixel labelling `region`, refined along its outline.
pub(super) fn refine(t: &Terms<'_>, region: &[bool]) -> Mask {
    let ctx = t.ctx;
    let (w, h) = (ctx.width as usize, ctx.height as usize);
    let labels = ctx.sp.labels();
    let horizon = ctx.horizon as usize;
    let mut out: Vec<u8> = labels
        .iter()
        .map(|&l| u8::from(region[l as usize]))
        .collect();
    let fixed = |p: usize| -> bool {
        let (x, y) = (p % w, p / w);
        y < horizon
            || t.hard[labels[p] as usize].is_some()
            || t.bbox.is_some_and(|r| {
                (x as u32) < r.x0 || (x as u32) >= r.x1 || (y as u32) < r.y0 || (y as u32) >= r.y1
            })
    };
    // Pixels on the coarse outline: a 4-neighbour with the other answer.
    let mut frontier: Vec<usize> = Vec::new();
    for y in horizon.saturating_sub(1)..h {
        for x in 0..w {
            let p = y * w + x;
            let v = out[p];
            if (x + 1 < w && out[p + 1] != v) || (y + 1 < h && out[p + w] != v) {
                frontier.push(p);
            }
        }
    }
    // A superpixel clicked both ways is cut whole at pixel level.
    if t.split.iter().any(|&s| s) {
        for (p, &l) in labels.iter().enumerate() {
            if t.split[l as usize] && p / w >= horizon {
                frontier.push(p);
            }
        }
    }
    frontier.sort_unstable();
    frontier.dedup();
    let band = band_width(t.w.band as usize, frontier.len());
    if !frontier.is_empty() && band > 0 {
        // The band: within `band` steps (8-connected) of the outline, inside a box.
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for &p in &frontier {
            x0 = x0.min(p % w);
            x1 = x1.max(p % w);
            y0 = y0.min(p / w);
            y1 = y1.max(p / w);
        }
        let (x0, y0) = (x0.saturating_sub(band + 1), y0.saturating_sub(band + 1));
        let (x1, y1) = ((x1 + band + 2).min(w), (y1 + band + 2).min(h));
        let bw = x1 - x0;
        let local = |p: usize| (p / w - y0) * bw + (p % w - x0);
        let mut dist = vec![u8::MAX; bw * (y1 - y0)];
        let mut queue = std::collections::VecDeque::new();
        for &p in &frontier {
            dist[local(p)] = 0;
            queue.push_back(p);
        }
        let mut members: Vec<usize> = Vec::new();
        while let Some(p) = queue.pop_front() {
            let d = dist[local(p)];
            if !fixed(p) {
                members.push(p);
            }
            if d as usize >= band {
                continue;
            }
            let (x, y) = (p % w, p / w);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < x0 as i64 || ny < y0 as i64 || nx >= x1 as i64 || ny >= y1 as i64 {
                        continue;
                    }
                    let q = ny as usize * w + nx as usize;
                    let lq = local(q);
                    if dist[lq] == u8::MAX {
                        dist[lq] = d + 1;
                        queue.push_back(q);
                    }
                }
            }
        }
        let mut index = vec![NONE; dist.len()];
        for (k, &p) in members.iter().enumerate() {
            index[local(p)] = k as u32;
        }
        // The terms per member, on every core (most of the build's time): its log-odds
        // (or a click's answer on its own pixel) and the pair term to each 4-neighbour.
        let terms: Vec<MemberTerms> = members
            .par_iter()
            .map_init(Vec::new, |buf, &p| {
                let u = match t.click_at(p) {
                    Some(kind) => Err(kind),
                    None => Ok(pixel(t, p, buf) as f64),
                };
                let pairs = crate::pieces::neighbours(p, w, h)
                    .map(|q| q.map(|q| (q, t.pair(lab_d2(&ctx.lab[p], &ctx.lab[q])) as f64)));
                MemberTerms { u, pairs }
            })
            .collect();
        let mut g = MaxFlow::new(members.len(), members.len() * 2);
        for (k, MemberTerms { u, pairs }) in terms.iter().enumerate() {
            match *u {
                Err(true) => g.add_terminal(k, HARD, 0.0),
                Err(false) => g.add_terminal(k, 0.0, HARD),
                Ok(u) => g.add_terminal(k, u.max(0.0), (-u).max(0.0)),
            }
            for &(q, c) in pairs.iter().flatten() {
                let inside = (q % w) >= x0 && (q % w) < x1 && (q / w) >= y0 && (q / w) < y1;
                let j = if inside { index[local(q)] } else { NONE };
                if j == NONE {
                    // A neighbour outside the band holds its answer (fixed pixels hard
                    // enough through the pair term already, since they never move).
                    if out[q] != 0 {
                        g.add_terminal(k, c, 0.0);
                    } else {
                        g.add_terminal(k, 0.0, c);
                    }
                } else if (j as usize) > k {
                    g.add_edge(k, j as usize, c, c);
                }
            }
        }
        g.solve();
        for (k, &p) in members.iter().enumerate() {
            out[p] = u8::from(g.is_source_side(k));
        }
    }
    super::inset::inset_from_edges(t, &mut out);
    if super::ground_box::snap(t, &mut out) {
        hold_clicked(t, &mut out);
    }
    // The guarantees, whatever the cut said: nothing above the horizon or outside the box.
    for v in out.iter_mut().take(horizon.min(h) * w) {
        *v = 0;
    }
    if let Some(r) = t.bbox {
        for y in 0..h {
            for x in 0..w {
                if (x as u32) < r.x0
                    || (x as u32) >= r.x1
                    || (y as u32) < r.y0
                    || (y as u32) >= r.y1
                {
                    out[y * w + x] = 0;
                }
            }
        }
    }
    let mut m = Mask::from_vec(ctx.width, ctx.height, out)
        .unwrap_or_else(|| Mask::new(ctx.width, ctx.height));
    m.mark_dirty(m.full_rect());
    m
}

/// The band's half-width along an outline of `outline` pixels: `band`, narrowed along a
/// long outline so that the band holds about `BAND_NODES` pixels at most and a click's
/// time stays bounded whatever the image (the max-flow's work grows faster than its
/// nodes; a region filling a photo's road has an outline of 2,000 to 2,500 pixels). 0: none.
fn band_width(band: usize, outline: usize) -> usize {
    band.min((BAND_NODES / outline.max(1)).saturating_sub(1) / 2)
}

/// Clicked superpixels keep their answers over a later stage's (`ground_box`): wholly for
/// one clicked one way, the clicks' own pixels for one clicked both ways.
fn hold_clicked(t: &Terms<'_>, out: &mut [u8]) {
    let sp = &t.ctx.sp;
    let (w, labels) = (t.ctx.width as usize, sp.labels());
    for (i, hard) in t.hard.iter().enumerate() {
        let kind = match hard {
            Some(kind) => Some(*kind),
            None if t.split[i] => None,
            None => continue,
        };
        let [x0, y0, x1, y1] = sp.bounds(i as u32).map(|v| v as usize);
        // (Rows above the horizon are cleared after this anyway.)
        for y in y0.max(t.ctx.horizon as usize)..y1 {
            for x in x0..x1 {
                let p = y * w + x;
                if labels[p] as usize != i {
                    continue;
                }
                if let Some(v) = kind.or_else(|| t.click_at(p)) {
                    out[p] = u8::from(v);
                }
            }
        }
    }
}

/// One pixel's log-odds: the node terms with this pixel's own colour, start and prior
/// value, and its distance from each click (the straight line, stretched as the path to
/// its superpixel is).
fn pixel(t: &Terms<'_>, p: usize, buf: &mut Vec<f32>) -> f32 {
    let ctx = t.ctx;
    let w = ctx.width as usize;
    let (x, y) = ((p % w) as f32 + 0.5, (p / w) as f32 + 0.5);
    let i = ctx.sp.labels()[p];
    buf.clear();
    buf.extend(t.seeds.iter().map(|seed| {
        ground_distance(
            ctx.width,
            ctx.height,
            (x, y),
            (seed.click.x, seed.click.y),
            t.w.lateral,
        ) * seed.stretch[i as usize]
    }));
    let s = if t.start.width() == ctx.width && t.start.height() == ctx.height {
        f32::from(t.start.as_bytes()[p] != 0)
    } else {
        0.0
    };
    let prior = t.prior.as_ref().filter(|_| !t.prior_in_start || s != 0.0);
    let prior = prior.map_or(f32::NAN, |pr| {
        if pr.map.size > 0 && pr.map.values.len() == pr.map.size * pr.map.size {
            pr.map.at_image(
                p as u32 % ctx.width,
                p as u32 / ctx.width,
                ctx.width,
                ctx.height,
            )
        } else {
            f32::NAN
        }
    });
    let (u, pull) = t.click_and_start(buf, s);
    u + t.colour(ctx.lab[p], pull) + t.prior_term(prior) + t.box_term(x, y)
}

#[cfg(test)]
mod tests {
    use super::{BAND_NODES, band_width};

    /// A short outline gets the whole band; a long one a narrower band whose pixels stay
    /// within `BAND_NODES`; one too long for any, none (the superpixel cut stands).
    #[test]
    fn the_band_narrows_along_a_long_outline() {
        assert_eq!(band_width(5, 400), 5);
        assert_eq!(band_width(5, 1_000), 5);
        for outline in [2_000, 2_512, 4_000, 5_000] {
            let b = band_width(5, outline);
            assert!((1..5).contains(&b), "outline {outline}: band {b}");
            assert!(
                (2 * b + 1) * outline <= BAND_NODES,
                "outline {outline}: band {b}"
            );
        }
        assert_eq!(band_width(5, BAND_NODES), 0);
        assert_eq!(band_width(5, 0), 5);
    }
}
