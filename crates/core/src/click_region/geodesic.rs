//! Geodesic distance from clicks over the superpixel graph (Dijkstra): each step costs
//! the distance between the two centroids on the ground plane (`context::ground`, so a
//! click far up the road reaches as far in metres as one in front of the car), stretched
//! by the colour step between them, so
//! on a uniform surface the distance is the plain distance (two clicks of opposite kind
//! split it along their bisector, straight across the road) and across a kerb, a lane
//! line or a car's outline it is many times longer (the region stops there).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::context::{ClickContext, ground_distance, lab_d2, span};

/// A colour step of this many CIELAB units between two superpixels' means doubles the
/// cost of crossing between them; the stretch grows with the square of the step.
pub(super) const COLOUR_STEP: f32 = 4.0;

/// How much crossing edge `e` stretches a path: 1 on a flat surface.
pub(super) fn stretch(ctx: &ClickContext, e: usize) -> f32 {
    let edge = &ctx.edges[e];
    let step = lab_d2(&ctx.sp.mean_lab(edge.a), &ctx.sp.mean_lab(edge.b))
        .sqrt()
        .max(0.5 * edge.strength);
    1.0 + (step / COLOUR_STEP).powi(2)
}

/// Per edge, its geodesic length (span x stretch), the lateral part of a span weighed
/// `lateral` times.
pub(super) fn edge_lengths(ctx: &ClickContext, lateral: f32) -> Vec<f32> {
    (0..ctx.edges.len())
        .map(|e| span(ctx.edges[e].step, lateral) * stretch(ctx, e))
        .collect()
}

/// The geodesic distance from a click at `(x, y)` on node `seed` to every node, and how
/// much the path to each was stretched (its geodesic length over its plain length; 1 on a
/// flat surface). Dijkstra's paths through centroids zig-zag, so the distance taken is
/// the straight line times the stretch: on a flat road it is the plain distance (the
/// bisector of two clicks is straight), across an edge it grows as the path's does.
/// Infinite where nothing reaches.
pub(super) fn from_click(
    ctx: &ClickContext,
    lengths: &[f32],
    seed: u32,
    (x, y): (f32, f32),
    lateral: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = ctx.centroid.len();
    let mut d = vec![f32::INFINITY; n];
    let mut plain = vec![0f32; n];
    let mut heap = BinaryHeap::new();
    if (seed as usize) < n {
        d[seed as usize] = 0.0;
        heap.push(Reverse((Ordered(0.0), seed)));
    }
    while let Some(Reverse((Ordered(di), i))) = heap.pop() {
        if di > d[i as usize] {
            continue;
        }
        for &e in &ctx.incident[i as usize] {
            let j = ctx.other(e, i);
            let nd = di + lengths[e as usize];
            if nd < d[j as usize] {
                d[j as usize] = nd;
                plain[j as usize] = plain[i as usize] + span(ctx.edges[e as usize].step, lateral);
                heap.push(Reverse((Ordered(nd), j)));
            }
        }
    }
    let stretch: Vec<f32> = (0..n)
        .map(|i| {
            if !d[i].is_finite() {
                f32::INFINITY
            } else if plain[i] > 0.0 {
                (d[i] / plain[i]).max(1.0)
            } else {
                1.0
            }
        })
        .collect();
    let dist = (0..n)
        .map(|i| {
            let c = ctx.centroid[i];
            ground_distance(ctx.width, ctx.height, (x, y), (c[0], c[1]), lateral) * stretch[i]
        })
        .collect();
    (dist, stretch)
}

/// An f32 with a total order, for the heap.
#[derive(Clone, Copy, PartialEq)]
struct Ordered(f32);

impl Eq for Ordered {}

impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
