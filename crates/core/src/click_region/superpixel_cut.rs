//! The coarse stage: a min-cut on the superpixel graph, re-run for a few rounds with the
//! colour models re-fitted to the last cut (GrabCut's iteration). The first round has no
//! colour term: the clicks, the start and the prior alone say where the region is, and
//! the colours are learned from that.

use super::maxflow::MaxFlow;
use super::terms::Terms;

/// Capacity of a link that must not be cut (a click's superpixel, the horizon, the box).
pub(super) const HARD: f64 = 1e12;

/// Which superpixels are region.
pub(super) fn solve(t: &mut Terms<'_>) -> Vec<bool> {
    let mut region = cut(t);
    for _ in 1..t.w.rounds.max(1) {
        t.fit_colours(&region);
        let next = cut(t);
        if next == region {
            break;
        }
        region = next;
    }
    region
}

fn cut(t: &Terms<'_>) -> Vec<bool> {
    let ctx = t.ctx;
    let n = ctx.sp.count();
    let mut g = MaxFlow::new(n, ctx.edges.len());
    let mut buf = Vec::new();
    for i in 0..n {
        match t.hard[i] {
            Some(true) => g.add_terminal(i, HARD, 0.0),
            Some(false) => g.add_terminal(i, 0.0, HARD),
            None => {
                let u = t.node(i, &mut buf) as f64 * ctx.sp.size(i as u32) as f64;
                // Source side is region: its sink link is what being region costs.
                g.add_terminal(i, u.max(0.0), (-u).max(0.0));
            }
        }
    }
    for e in &ctx.edges {
        let c = e.length as f64 * t.pair(e.strength * e.strength) as f64;
        g.add_edge(e.a as usize, e.b as usize, c, c);
    }
    g.solve();
    (0..n).map(|i| g.is_source_side(i)).collect()
}
