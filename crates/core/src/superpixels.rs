//! Superpixels of an RGB image by SLIC (Achanta et al., "SLIC Superpixels Compared to
//! State-of-the-Art Superpixel Methods", TPAMI 2012): k-means in (CIELAB, x, y) with each
//! pixel compared only to the centres whose 2S x 2S window holds it (the 4 grid cells
//! nearest it, `near_cells`), then connected components enforced. The annotate view computes them on a worker
//! thread when a sample opens; the superpixel brush and fill work over them, so strokes
//! snap to colour edges on real frames where the road is not one flat colour.
//!
//! Pure over a byte buffer: no egui, no tch. Rows go through rayon.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

/// SLIC's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlicParams {
    /// Grid step S in pixels: superpixels are about S x S.
    pub step: u32,
    /// m: how much position weighs against colour (SLIC's usual 10).
    pub compactness: f32,
    /// k-means rounds (SLIC converges in about 5 on natural images).
    pub iterations: u32,
}

impl Default for SlicParams {
    fn default() -> Self {
        SlicParams {
            step: 20,
            compactness: 10.0,
            iterations: 5,
        }
    }
}

/// A labelling of every pixel, with each superpixel's mean colour, extent and its
/// neighbours with the strength of the edge between them.
#[derive(Clone, Debug)]
pub struct Superpixels {
    width: u32,
    height: u32,
    labels: Vec<u32>,
    /// Mean CIELAB colour per superpixel.
    mean: Vec<[f32; 3]>,
    /// Pixel bounds per superpixel (x0, y0, x1, y1), end exclusive.
    bounds: Vec<[u32; 4]>,
    /// Pixel count per superpixel.
    size: Vec<u32>,
    /// Adjacent superpixels and the mean CIELAB difference across the shared boundary.
    neighbours: Vec<Vec<(u32, f32)>>,
}

/// Why no superpixels came out.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SuperpixelError {
    #[error("the image buffer holds {got} bytes, not {want} for {width} x {height} RGB")]
    WrongSize {
        width: u32,
        height: u32,
        got: usize,
        want: usize,
    },
    #[error("superpixels cancelled")]
    Cancelled,
}

impl Superpixels {
    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn count(&self) -> usize {
        self.mean.len()
    }
    /// The superpixel of pixel (x, y).
    pub fn label_at(&self, x: u32, y: u32) -> Option<u32> {
        (x < self.width && y < self.height)
            .then(|| self.labels[y as usize * self.width as usize + x as usize])
    }
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }
    pub fn mean_lab(&self, label: u32) -> [f32; 3] {
        self.mean[label as usize]
    }
    pub fn bounds(&self, label: u32) -> [u32; 4] {
        self.bounds[label as usize]
    }
    pub fn size(&self, label: u32) -> u32 {
        self.size[label as usize]
    }
    pub fn neighbours(&self, label: u32) -> &[(u32, f32)] {
        &self.neighbours[label as usize]
    }
    /// Whether a pixel lies on a boundary between two superpixels (right or below
    /// neighbour differs): for drawing the outlines.
    pub fn is_boundary(&self, x: u32, y: u32) -> bool {
        let Some(l) = self.label_at(x, y) else {
            return false;
        };
        let right = x + 1 < self.width && self.label_at(x + 1, y) != Some(l);
        let below = y + 1 < self.height && self.label_at(x, y + 1) != Some(l);
        right || below
    }
}

/// sRGB byte to linear light.
fn linear_lut() -> [f32; 256] {
    let mut lut = [0.0; 256];
    for (i, v) in lut.iter_mut().enumerate() {
        let c = i as f32 / 255.0;
        *v = if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        };
    }
    lut
}

fn lab_f(t: f32) -> f32 {
    if t > 0.008_856 {
        t.cbrt()
    } else {
        7.787 * t + 16.0 / 116.0
    }
}

/// CIELAB (D65) of every pixel.
pub fn to_lab(rgb: &[u8]) -> Vec<[f32; 3]> {
    let lut = linear_lut();
    rgb.par_chunks_exact(3)
        .map(|p| {
            let (r, g, b) = (lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]);
            let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
            let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
            let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
            let (fx, fy, fz) = (lab_f(x), lab_f(y), lab_f(z));
            [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
        })
        .collect()
}

fn lab_distance2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// The grid cells (along one axis) whose starting centres lie within one step of
/// coordinate `v`: SLIC's 2S x 2S search window around each centre, seen from the pixel.
/// Its own cell and the neighbour on the side of the cell's middle it lies on, so a
/// pixel is compared with 4 centres, not the 9 of its 3 x 3 cells (2.25 times fewer
/// distances: the assignment is most of the time).
fn near_cells(v: usize, step: usize, cells: usize) -> std::ops::RangeInclusive<usize> {
    let i = v / step;
    if v % step < step / 2 {
        i.saturating_sub(1)..=i
    } else {
        i..=(i + 1).min(cells - 1)
    }
}

/// SLIC superpixels of `rgb` (`width * height * 3` bytes). `cancel` is checked between
/// rounds.
pub fn compute(
    rgb: &[u8],
    width: u32,
    height: u32,
    params: SlicParams,
    cancel: &AtomicBool,
) -> Result<Superpixels, SuperpixelError> {
    let (w, h) = (width as usize, height as usize);
    let want = w * h * 3;
    if rgb.len() != want || w == 0 || h == 0 {
        return Err(SuperpixelError::WrongSize {
            width,
            height,
            got: rgb.len(),
            want,
        });
    }
    let step = params.step.max(2) as usize;
    let lab = to_lab(rgb);
    let (gx, gy) = (w.div_ceil(step), h.div_ceil(step));
    // Centres start at the cells' middles: (l, a, b, x, y).
    let mut centres: Vec<[f32; 5]> = (0..gx * gy)
        .map(|k| {
            let (i, j) = (k % gx, k / gx);
            let x = ((i * step + step / 2).min(w - 1)) as f32;
            let y = ((j * step + step / 2).min(h - 1)) as f32;
            let c = lab[y as usize * w + x as usize];
            [c[0], c[1], c[2], x, y]
        })
        .collect();
    let spatial = (params.compactness / step as f32).powi(2);
    let mut labels = vec![0u32; w * h];
    for _ in 0..params.iterations.max(1) {
        if cancel.load(Ordering::Relaxed) {
            return Err(SuperpixelError::Cancelled);
        }
        labels.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let rows = near_cells(y, step, gy);
            for (x, out) in row.iter_mut().enumerate() {
                let cols = near_cells(x, step, gx);
                let c = &lab[y * w + x];
                let mut best = (f32::INFINITY, 0u32);
                for jj in rows.clone() {
                    for ii in cols.clone() {
                        let k = jj * gx + ii;
                        let m = &centres[k];
                        let d = lab_distance2(c, &[m[0], m[1], m[2]])
                            + spatial * ((x as f32 - m[3]).powi(2) + (y as f32 - m[4]).powi(2));
                        if d < best.0 {
                            best = (d, k as u32);
                        }
                    }
                }
                *out = best.1;
            }
        });
        // New centres: the mean of each cluster, summed per band of rows.
        let sums = labels
            .par_chunks(w * 16)
            .enumerate()
            .fold(
                || vec![[0f64; 6]; centres.len()],
                |mut acc, (band, chunk)| {
                    for (n, &l) in chunk.iter().enumerate() {
                        let p = band * w * 16 + n;
                        let c = &lab[p];
                        let s = &mut acc[l as usize];
                        s[0] += c[0] as f64;
                        s[1] += c[1] as f64;
                        s[2] += c[2] as f64;
                        s[3] += (p % w) as f64;
                        s[4] += (p / w) as f64;
                        s[5] += 1.0;
                    }
                    acc
                },
            )
            .reduce(
                || vec![[0f64; 6]; centres.len()],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        for k in 0..6 {
                            x[k] += y[k];
                        }
                    }
                    a
                },
            );
        for (c, s) in centres.iter_mut().zip(&sums) {
            if s[5] > 0.0 {
                for k in 0..5 {
                    c[k] = (s[k] / s[5]) as f32;
                }
            }
        }
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(SuperpixelError::Cancelled);
    }
    let labels = enforce_connectivity(&labels, w, h, (step * step / 4).max(1));
    Ok(finish(labels, &lab, width, height))
}

/// Relabels so every superpixel is one 4-connected piece; pieces smaller than `min_size`
/// join the piece scanned just before them (SLIC's own rule).
fn enforce_connectivity(labels: &[u32], w: usize, h: usize, min_size: usize) -> Vec<u32> {
    const UNSET: u32 = u32::MAX;
    let mut out = vec![UNSET; w * h];
    let mut next = 0u32;
    let mut piece: Vec<usize> = Vec::new();
    for start in 0..w * h {
        if out[start] != UNSET {
            continue;
        }
        let old = labels[start];
        // The label of an already numbered 4-neighbour of the first pixel, for merging.
        let (x, y) = (start % w, start / w);
        let adjacent = [(x > 0).then(|| start - 1), (y > 0).then(|| start - w)]
            .into_iter()
            .flatten()
            .map(|q| out[q])
            .find(|&l| l != UNSET);
        piece.clear();
        piece.push(start);
        out[start] = next;
        let mut at = 0;
        while at < piece.len() {
            let p = piece[at];
            at += 1;
            for q in crate::pieces::neighbours(p, w, h).into_iter().flatten() {
                if out[q] == UNSET && labels[q] == old {
                    out[q] = next;
                    piece.push(q);
                }
            }
        }
        match adjacent {
            Some(a) if piece.len() < min_size => {
                for &p in &piece {
                    out[p] = a;
                }
            }
            _ => next += 1,
        }
    }
    out
}

/// Means, bounds, sizes and the adjacency graph of a final labelling.
fn finish(labels: Vec<u32>, lab: &[[f32; 3]], width: u32, height: u32) -> Superpixels {
    let (w, h) = (width as usize, height as usize);
    let n = labels.iter().copied().max().map_or(0, |m| m as usize + 1);
    let mut sum = vec![[0f64; 3]; n];
    let mut size = vec![0u32; n];
    let mut bounds = vec![[u32::MAX, u32::MAX, 0, 0]; n];
    // Boundary strength per unordered pair: summed |Lab difference| and pixel pairs.
    let mut edges: HashMap<(u32, u32), (f32, u32)> = HashMap::new();
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            let l = labels[p] as usize;
            for k in 0..3 {
                sum[l][k] += lab[p][k] as f64;
            }
            size[l] += 1;
            let b = &mut bounds[l];
            b[0] = b[0].min(x as u32);
            b[1] = b[1].min(y as u32);
            b[2] = b[2].max(x as u32 + 1);
            b[3] = b[3].max(y as u32 + 1);
            for q in [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
                .into_iter()
                .flatten()
            {
                let m = labels[q];
                if m as usize != l {
                    let key = (m.min(l as u32), m.max(l as u32));
                    let e = edges.entry(key).or_insert((0.0, 0));
                    e.0 += lab_distance2(&lab[p], &lab[q]).sqrt();
                    e.1 += 1;
                }
            }
        }
    }
    let mean = sum
        .iter()
        .zip(&size)
        .map(|(s, &c)| {
            let c = c.max(1) as f64;
            [(s[0] / c) as f32, (s[1] / c) as f32, (s[2] / c) as f32]
        })
        .collect();
    let mut neighbours = vec![Vec::new(); n];
    let mut pairs: Vec<_> = edges.into_iter().collect();
    // A fixed order, so the same image always gives the same graph.
    pairs.sort_by_key(|(k, _)| *k);
    for ((a, b), (s, c)) in pairs {
        let strength = s / c.max(1) as f32;
        neighbours[a as usize].push((b, strength));
        neighbours[b as usize].push((a, strength));
    }
    Superpixels {
        width,
        height,
        labels,
        mean,
        bounds,
        size,
        neighbours,
    }
}

/// ΔE (CIE76) between two CIELAB colours.
pub fn delta_e(a: [f32; 3], b: [f32; 3]) -> f32 {
    lab_distance2(&a, &b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Left half dark grey, right half light, with a little deterministic noise.
    fn two_tone(w: u32, h: u32) -> Vec<u8> {
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let n = ((x * 7 + y * 13) % 9) as u8;
                let v = if x < w / 2 { 60 + n } else { 200 - n };
                rgb.extend_from_slice(&[v, v, v]);
            }
        }
        rgb
    }

    #[test]
    fn superpixels_follow_a_colour_edge_and_are_connected() {
        let (w, h) = (120, 60);
        let rgb = two_tone(w, h);
        let sp = compute(&rgb, w, h, SlicParams::default(), &AtomicBool::new(false)).unwrap();
        assert!(
            sp.count() >= 6 && sp.count() <= 40,
            "{} superpixels",
            sp.count()
        );
        // No superpixel straddles the edge at x = 60.
        for y in 0..h {
            for x in 0..w {
                let l = sp.label_at(x, y).unwrap();
                let b = sp.bounds(l);
                assert!(
                    b[2] <= 60 || b[0] >= 60,
                    "superpixel {l} crosses the edge: {b:?}"
                );
            }
        }
        // Each label is one 4-connected piece: a flood from one pixel reaches its size.
        for l in 0..sp.count() as u32 {
            let b = sp.bounds(l);
            let start = (b[0]..b[2])
                .flat_map(|x| (b[1]..b[3]).map(move |y| (x, y)))
                .find(|&(x, y)| sp.label_at(x, y) == Some(l))
                .unwrap();
            let mut seen = std::collections::HashSet::from([start]);
            let mut todo = vec![start];
            while let Some((x, y)) = todo.pop() {
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx >= 0 && ny >= 0 {
                        let q = (nx as u32, ny as u32);
                        if sp.label_at(q.0, q.1) == Some(l) && seen.insert(q) {
                            todo.push(q);
                        }
                    }
                }
            }
            assert_eq!(seen.len() as u32, sp.size(l), "superpixel {l} is in pieces");
        }
        // Across the edge the boundary is strong; inside a half it is weak.
        let left = sp.label_at(59, 30).unwrap();
        let right = sp.label_at(60, 30).unwrap();
        let across = sp.neighbours(left).iter().find(|n| n.0 == right).unwrap().1;
        assert!(across > 40.0, "edge strength {across}");
        assert!(delta_e(sp.mean_lab(left), sp.mean_lab(right)) > 40.0);
    }

    #[test]
    fn the_same_image_gives_the_same_labels_and_a_wrong_buffer_is_refused() {
        let rgb = two_tone(64, 40);
        let stop = AtomicBool::new(false);
        let a = compute(&rgb, 64, 40, SlicParams::default(), &stop).unwrap();
        let b = compute(&rgb, 64, 40, SlicParams::default(), &stop).unwrap();
        assert_eq!(a.labels(), b.labels());
        assert!(matches!(
            compute(&rgb[..10], 64, 40, SlicParams::default(), &stop),
            Err(SuperpixelError::WrongSize { .. })
        ));
        assert_eq!(
            compute(&rgb, 64, 40, SlicParams::default(), &AtomicBool::new(true)).unwrap_err(),
            SuperpixelError::Cancelled
        );
    }

    /// The cells a pixel is compared with (along one axis) are those whose starting
    /// centre (the cell's middle, the last cell's clamped into the image) lies less than
    /// a step from it, plus at most one exactly a step away: SLIC's window, at the
    /// image's edges and with a short last cell too.
    #[test]
    fn a_pixel_meets_the_centres_whose_window_holds_it() {
        for (len, step) in [(100usize, 20usize), (95, 20), (7, 3), (41, 2), (1, 5)] {
            let cells = len.div_ceil(step);
            let middle = |i: usize| (i * step + step / 2).min(len - 1);
            for v in 0..len {
                let got: Vec<usize> = near_cells(v, step, cells).collect();
                assert!(got.len() <= 2, "{len} {step} {v}: {got:?}");
                for i in 0..cells {
                    let d = v.abs_diff(middle(i));
                    if d < step {
                        assert!(got.contains(&i), "{len} {step} {v}: {got:?} lacks {i}");
                    } else if d > step {
                        assert!(!got.contains(&i), "{len} {step} {v}: {got:?} has {i}");
                    }
                }
            }
        }
    }
}
