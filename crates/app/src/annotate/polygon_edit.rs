//! The lasso's last polygon stays editable until another tool is chosen: drag a vertex,
//! click an edge to insert one, right-click a vertex to delete it. Every edit fills the
//! polygon again over the mask as it was before the lasso closed, as one undo step (CVAT
//! records each vertex change as its own undoable action, and so does this).
//!
//! No egui here: hit tests take the polygon already mapped to screen points.

use std::sync::Arc;

use regseg_core::mask::Mask;

/// How close (screen points) a press must be to a vertex to take it.
pub const VERTEX_REACH: f32 = 7.0;
/// How close (screen points) a click must be to an edge to insert a vertex there.
pub const EDGE_REACH: f32 = 5.0;
/// A polygon keeps at least a triangle.
pub const MIN_VERTICES: usize = 3;

/// The polygon a lasso closed, as it is now, and what it was filled over.
#[derive(Clone, Debug)]
pub struct EditablePolygon {
    /// Vertices in image pixels.
    pub points: Vec<(f32, f32)>,
    /// Whether it filled (true) or erased (Alt).
    pub value: bool,
    /// The mask just before the lasso closed: each edit fills the new polygon over it.
    pub base: Arc<Mask>,
}

impl EditablePolygon {
    /// The same polygon with vertex `i` at `to`.
    pub fn moved(&self, i: usize, to: (f32, f32)) -> EditablePolygon {
        let mut p = self.clone();
        if let Some(v) = p.points.get_mut(i) {
            *v = to;
        }
        p
    }

    /// The same polygon with `at` inserted after vertex `i` (on the edge from `i`).
    pub fn inserted(&self, i: usize, at: (f32, f32)) -> EditablePolygon {
        let mut p = self.clone();
        p.points.insert((i + 1).min(p.points.len()), at);
        p
    }

    /// The same polygon without vertex `i`; None when that would leave less than a triangle.
    pub fn removed(&self, i: usize) -> Option<EditablePolygon> {
        if self.points.len() <= MIN_VERTICES || i >= self.points.len() {
            return None;
        }
        let mut p = self.clone();
        p.points.remove(i);
        Some(p)
    }
}

/// The vertex nearest to `at` within `reach`, among `screen` (the vertices on screen).
pub fn vertex_at(screen: &[(f32, f32)], at: (f32, f32), reach: f32) -> Option<usize> {
    screen
        .iter()
        .enumerate()
        .map(|(i, &v)| (i, dist(v, at)))
        .filter(|&(_, d)| d <= reach)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The edge (from vertex `i` to the next, the last closing to the first) nearest to `at`
/// within `reach`, with the point on it closest to `at` (screen points).
pub fn edge_at(screen: &[(f32, f32)], at: (f32, f32), reach: f32) -> Option<(usize, (f32, f32))> {
    if screen.len() < 2 {
        return None;
    }
    (0..screen.len())
        .map(|i| {
            let q = closest_on_segment(screen[i], screen[(i + 1) % screen.len()], at);
            (i, q, dist(q, at))
        })
        .filter(|&(_, _, d)| d <= reach)
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(i, q, _)| (i, q))
}

/// A freehand outline with the vertices that bend it by less than `tolerance` dropped
/// (Ramer-Douglas-Peucker), so its handles can be taken one by one; the first and last
/// vertices stay.
pub fn simplified(points: &[(f32, f32)], tolerance: f32) -> Vec<(f32, f32)> {
    if points.len() < 3 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut spans = vec![(0, points.len() - 1)];
    while let Some((a, b)) = spans.pop() {
        let farthest = (a + 1..b)
            .map(|i| {
                (
                    i,
                    dist(
                        closest_on_segment(points[a], points[b], points[i]),
                        points[i],
                    ),
                )
            })
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((i, d)) = farthest
            && d > tolerance
        {
            keep[i] = true;
            spans.push((a, i));
            spans.push((i, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(&p, k)| k.then_some(p))
        .collect()
}

fn dist(a: (f32, f32), b: (f32, f32)) -> f32 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

fn closest_on_segment(a: (f32, f32), b: (f32, f32), p: (f32, f32)) -> (f32, f32) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 {
        return a;
    }
    let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0);
    (a.0 + t * dx, a.1 + t * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> EditablePolygon {
        EditablePolygon {
            points: vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
            value: true,
            base: Arc::new(Mask::new(4, 4)),
        }
    }

    #[test]
    fn the_nearest_vertex_within_reach_is_taken() {
        let p = square();
        assert_eq!(vertex_at(&p.points, (9.0, 1.0), 3.0), Some(1));
        assert_eq!(vertex_at(&p.points, (5.0, 5.0), 3.0), None);
    }

    #[test]
    fn an_edge_is_found_with_the_point_on_it_and_the_closing_edge_counts() {
        let p = square();
        assert_eq!(edge_at(&p.points, (5.0, 1.0), 2.0), Some((0, (5.0, 0.0))));
        // The edge from the last vertex back to the first.
        assert_eq!(edge_at(&p.points, (-1.0, 4.0), 2.0), Some((3, (0.0, 4.0))));
        assert_eq!(edge_at(&p.points, (5.0, 5.0), 2.0), None);
    }

    #[test]
    fn a_freehand_outline_keeps_its_corners_and_drops_the_points_on_its_sides() {
        let mut outline = Vec::new();
        for i in 0..=10 {
            outline.push((i as f32, 0.02 * (i % 2) as f32));
        }
        for i in 1..=10 {
            outline.push((10.0, i as f32));
        }
        outline.push((0.0, 10.0));
        let s = simplified(&outline, 0.5);
        assert_eq!(s, vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]);
        assert_eq!(simplified(&outline[..2], 0.5), outline[..2].to_vec());
    }

    #[test]
    fn insert_goes_after_the_edge_start_and_delete_keeps_a_triangle() {
        let p = square().inserted(0, (5.0, 0.0));
        assert_eq!(p.points[1], (5.0, 0.0));
        assert_eq!(p.points.len(), 5);
        let p = p.removed(1).unwrap().removed(0).unwrap();
        assert_eq!(p.points.len(), 3);
        assert!(p.removed(0).is_none(), "a triangle keeps its vertices");
        assert_eq!(square().moved(2, (12.0, 12.0)).points[2], (12.0, 12.0));
    }
}
