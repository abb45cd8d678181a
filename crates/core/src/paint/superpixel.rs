//! Tools over [`Superpixels`]: the superpixel brush paints (or erases) every superpixel a
//! stroke touches, and the superpixel fill grows from the clicked superpixel over
//! neighbours of similar mean colour, stopping where the edge between two superpixels is
//! strong. Neither paints above the camera's horizon, where no road can be. One call is
//! one undo step, as with every tool.

use std::collections::{BTreeSet, VecDeque};

use crate::mask::{Mask, PixelRect};
use crate::superpixels::{Superpixels, delta_e};

use super::fill::FillError;
use super::undo::StrokeRecorder;

/// The superpixel fill's default tolerance: the largest ΔE (CIE76) between a neighbour's
/// mean colour and the region's. Superpixel means average the road's texture out, so
/// road next to road differs by a few units, road next to a kerb or a car by more.
pub const DEFAULT_TOLERANCE: f32 = 8.0;

const NOTHING: PixelRect = PixelRect {
    x0: 0,
    y0: 0,
    x1: 0,
    y1: 0,
};

/// The superpixels under a stroke: every superpixel with a pixel under the brush's disc
/// of `radius` swept along the polyline `points` (probed on a 4-pixel lattice, at the
/// disc's centre and every half radius along the way).
pub fn labels_along(sp: &Superpixels, points: &[(f32, f32)], radius: f32) -> Vec<u32> {
    let mut out = BTreeSet::new();
    let step = (radius / 2.0).max(1.0);
    let lattice = 4.0f32.min(radius.max(1.0));
    let reach = radius.max(0.5);
    let mut probe = |x: f32, y: f32| {
        let n = (reach / lattice).floor() as i32;
        for j in -n..=n {
            for i in -n..=n {
                let (dx, dy) = (i as f32 * lattice, j as f32 * lattice);
                if dx * dx + dy * dy > reach * reach {
                    continue;
                }
                let (px, py) = (x + dx, y + dy);
                if px >= 0.0
                    && py >= 0.0
                    && let Some(l) = sp.label_at(px as u32, py as u32)
                {
                    out.insert(l);
                }
            }
        }
    };
    match points {
        [] => {}
        [p] => probe(p.0, p.1),
        _ => {
            for pair in points.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                let n = (len / step).ceil().max(1.0) as usize;
                for i in 0..=n {
                    let t = i as f32 / n as f32;
                    probe(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
                }
            }
        }
    }
    out.into_iter().collect()
}

/// The superpixels the fill takes from the one under (x, y): breadth first over
/// neighbours whose mean colour is within `tolerance` ΔE of the region's running mean
/// and whose shared edge is no stronger than twice that, and that reach below the
/// `horizon` row.
pub fn grow(
    sp: &Superpixels,
    x: u32,
    y: u32,
    tolerance: f32,
    horizon: u32,
) -> Result<Vec<u32>, FillError> {
    let seed = sp.label_at(x, y).ok_or(FillError::Outside { x, y })?;
    if y < horizon {
        return Err(FillError::AboveHorizon { x, y, horizon });
    }
    let mut taken = vec![false; sp.count()];
    taken[seed as usize] = true;
    let mut region = vec![seed];
    let (mut sum, mut weight) = weighted(sp, seed);
    let mut queue = VecDeque::from([seed]);
    while let Some(l) = queue.pop_front() {
        for &(n, edge) in sp.neighbours(l) {
            if taken[n as usize] || edge > 2.0 * tolerance || sp.bounds(n)[3] <= horizon {
                continue;
            }
            let mean = [sum[0] / weight, sum[1] / weight, sum[2] / weight];
            if delta_e(sp.mean_lab(n), mean) > tolerance {
                continue;
            }
            taken[n as usize] = true;
            region.push(n);
            let (s, w) = weighted(sp, n);
            for k in 0..3 {
                sum[k] += s[k];
            }
            weight += w;
            queue.push_back(n);
        }
    }
    region.sort_unstable();
    Ok(region)
}

fn weighted(sp: &Superpixels, l: u32) -> ([f32; 3], f32) {
    let m = sp.mean_lab(l);
    let w = sp.size(l) as f32;
    ([m[0] * w, m[1] * w, m[2] * w], w)
}

/// Sets (or clears) every pixel of the superpixels `labels` at or below the `horizon`
/// row; returns the rectangle changed (empty when nothing was).
pub fn paint_labels(
    mask: &mut Mask,
    rec: &mut StrokeRecorder,
    sp: &Superpixels,
    labels: &[u32],
    horizon: u32,
    value: bool,
) -> PixelRect {
    let (w, h) = (mask.width(), mask.height());
    if (sp.width(), sp.height()) != (w, h) || labels.is_empty() {
        return NOTHING;
    }
    let mut rect: Option<PixelRect> = None;
    for &l in labels {
        let b = sp.bounds(l);
        let r = PixelRect {
            x0: b[0],
            y0: b[1].max(horizon),
            x1: b[2],
            y1: b[3],
        };
        if r.y0 >= r.y1 {
            continue;
        }
        rect = Some(rect.map_or(r, |u| u.union(&r)));
    }
    let Some(rect) = rect else {
        return NOTHING;
    };
    rec.touch(mask, rect);
    let mut wanted = vec![false; sp.count()];
    for &l in labels {
        wanted[l as usize] = true;
    }
    let all = sp.labels();
    for y in rect.y0..rect.y1 {
        let row_labels = &all[y as usize * w as usize..][..w as usize];
        let row = mask.row_mut(y);
        for x in rect.x0 as usize..rect.x1 as usize {
            if wanted[row_labels[x] as usize] {
                row[x] = value as u8;
            }
        }
    }
    mask.mark_dirty(rect);
    rect
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use super::*;
    use crate::superpixels::{SlicParams, compute};

    /// A noisy dark road (bottom half, left of x = 90) beside a light pavement, under a
    /// sky the same grey as the road: the colour of the sky alone would let a fill in.
    fn scene(w: u32, h: u32) -> Vec<u8> {
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let n = ((x * 31 + y * 17) % 11) as u8;
                let v = if y < h / 2 {
                    70 + n
                } else if x < 90 {
                    64 + n
                } else {
                    190 - n
                };
                rgb.extend_from_slice(&[v, v, v]);
            }
        }
        rgb
    }

    fn superpixels(w: u32, h: u32) -> Superpixels {
        let params = SlicParams {
            step: 10,
            ..SlicParams::default()
        };
        compute(&scene(w, h), w, h, params, &AtomicBool::new(false)).unwrap()
    }

    #[test]
    fn the_fill_takes_the_road_and_stops_at_the_pavement_and_the_horizon() {
        let (w, h) = (140, 80);
        let sp = superpixels(w, h);
        let horizon = h / 2;
        let region = grow(&sp, 30, 60, DEFAULT_TOLERANCE, horizon).unwrap();
        let mut mask = Mask::new(w, h);
        let mut rec = StrokeRecorder::default();
        paint_labels(&mut mask, &mut rec, &sp, &region, horizon, true);
        let (mut road, mut road_px, mut wrong) = (0, 0, 0);
        for y in 0..h {
            for x in 0..w {
                let is_road = y >= h / 2 && x < 90;
                road_px += is_road as u32;
                match (mask.get(x, y), is_road) {
                    (true, true) => road += 1,
                    (true, false) => wrong += 1,
                    _ => {}
                }
            }
        }
        assert!(
            road as f32 >= 0.95 * road_px as f32,
            "{road} of {road_px} road pixels"
        );
        assert!(
            wrong as f32 <= 0.02 * road_px as f32,
            "{wrong} pixels off the road"
        );
        assert!(
            (0..horizon).all(|y| (0..w).all(|x| !mask.get(x, y))),
            "above the horizon"
        );
        assert!(matches!(
            grow(&sp, 30, 10, DEFAULT_TOLERANCE, horizon),
            Err(FillError::AboveHorizon { .. })
        ));
        // Undo gives back the empty mask.
        rec.finish(&mask).undo(&mut mask);
        assert_eq!(mask.count_foreground(), 0);
    }

    #[test]
    fn the_brush_takes_whole_superpixels_along_the_stroke() {
        let (w, h) = (140, 80);
        let sp = superpixels(w, h);
        let labels = labels_along(&sp, &[(20.0, 60.0), (60.0, 60.0)], 2.0);
        assert!(labels.len() >= 3, "{labels:?}");
        let mut mask = Mask::new(w, h);
        let mut rec = StrokeRecorder::default();
        paint_labels(&mut mask, &mut rec, &sp, &labels, 0, true);
        let painted: u64 = labels.iter().map(|&l| sp.size(l) as u64).sum();
        assert_eq!(mask.count_foreground(), painted);
        for &l in &labels {
            let b = sp.bounds(l);
            for y in b[1]..b[3] {
                for x in b[0]..b[2] {
                    if sp.label_at(x, y) == Some(l) {
                        assert!(mask.get(x, y));
                    }
                }
            }
        }
    }
}
