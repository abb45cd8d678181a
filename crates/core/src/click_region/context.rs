//! What every click on one image shares, computed once when the sample opens: CIELAB
//! per pixel, the superpixel graph with each edge's boundary length and colour step, the
//! centroids, and the contrast scale of the image.

use std::sync::Arc;

use crate::horizon::horizon_row;
use crate::superpixels::{Superpixels, to_lab};
use crate::talk2car_camera;

/// One edge of the superpixel graph.
#[derive(Clone, Copy, Debug)]
pub(super) struct Edge {
    pub a: u32,
    pub b: u32,
    /// Mean CIELAB difference across the shared boundary (the superpixels' edge strength).
    pub strength: f32,
    /// Pixel pairs across the boundary: how long it is.
    pub length: f32,
    /// The step between the two centroids on the ground plane (`ground`): lateral and
    /// forward, in camera heights (`span` weighs them).
    pub step: (f32, f32),
}

/// Per-image precomputation for [`super::segment`]; build it on a worker, share it.
pub struct ClickContext {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) sp: Arc<Superpixels>,
    pub(super) lab: Vec<[f32; 3]>,
    pub(super) centroid: Vec<[f32; 2]>,
    pub(super) edges: Vec<Edge>,
    /// Per node, the indices into `edges` that touch it.
    pub(super) incident: Vec<Vec<u32>>,
    /// GrabCut's contrast scale: 1 / (2 <|dLab|^2>) over neighbouring pixels.
    pub(super) beta: f32,
    pub(super) horizon: u32,
}

impl ClickContext {
    /// `rgb`: `width * height * 3` bytes of the image `sp` was computed on. A buffer of
    /// another size is cut or padded with black (the caller's bug, never a panic).
    pub fn new(rgb: &[u8], sp: Arc<Superpixels>) -> ClickContext {
        let (w, h) = (sp.width() as usize, sp.height() as usize);
        let mut bytes = rgb[..rgb.len().min(w * h * 3)].to_vec();
        bytes.resize(w * h * 3, 0);
        let lab = to_lab(&bytes);
        let n = sp.count();
        let labels = sp.labels();
        let mut sum = vec![[0f64; 2]; n];
        let mut lengths: std::collections::HashMap<(u32, u32), u32> =
            std::collections::HashMap::new();
        let (mut d2_sum, mut d2_count) = (0f64, 0u64);
        for y in 0..h {
            for x in 0..w {
                let p = y * w + x;
                let l = labels[p];
                sum[l as usize][0] += x as f64;
                sum[l as usize][1] += y as f64;
                for q in [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
                    .into_iter()
                    .flatten()
                {
                    let m = labels[q];
                    if m != l {
                        *lengths.entry((l.min(m), l.max(m))).or_default() += 1;
                    }
                    if y % 2 == 0 {
                        d2_sum += lab_d2(&lab[p], &lab[q]) as f64;
                        d2_count += 1;
                    }
                }
            }
        }
        let centroid: Vec<[f32; 2]> = sum
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let c = sp.size(i as u32).max(1) as f64;
                [(s[0] / c) as f32, (s[1] / c) as f32]
            })
            .collect();
        let mut edges = Vec::new();
        let mut incident = vec![Vec::new(); n];
        for a in 0..n as u32 {
            for &(b, strength) in sp.neighbours(a) {
                if b <= a {
                    continue;
                }
                let length = lengths.get(&(a, b)).copied().unwrap_or(1) as f32;
                let (ca, cb) = (centroid[a as usize], centroid[b as usize]);
                let (ga, gb) = (
                    ground(sp.width(), sp.height(), (ca[0], ca[1])),
                    ground(sp.width(), sp.height(), (cb[0], cb[1])),
                );
                let step = ((ga.0 - gb.0).abs(), (ga.1 - gb.1).abs());
                let e = edges.len() as u32;
                edges.push(Edge {
                    a,
                    b,
                    strength,
                    length,
                    step,
                });
                incident[a as usize].push(e);
                incident[b as usize].push(e);
            }
        }
        let mean_d2 = if d2_count > 0 {
            d2_sum / d2_count as f64
        } else {
            1.0
        };
        ClickContext {
            width: sp.width(),
            height: sp.height(),
            horizon: horizon_row(sp.height()),
            sp,
            lab,
            centroid,
            edges,
            incident,
            beta: (1.0 / (2.0 * mean_d2.max(1e-3))) as f32,
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn superpixels(&self) -> &Superpixels {
        &self.sp
    }

    /// The other end of edge `e` seen from node `i`.
    pub(super) fn other(&self, e: u32, i: u32) -> u32 {
        let e = &self.edges[e as usize];
        if e.a == i { e.b } else { e.a }
    }
}

/// Height of Talk2Car's front camera over the road, metres (calibration A, the one the
/// synthetic scenes render with).
pub(super) const MOUNT_HEIGHT: f32 = talk2car_camera::A.height_m as f32;

/// The row of the camera's principal point (the level horizon) at this image height.
pub(super) fn principal_row(height: u32) -> f32 {
    (talk2car_camera::A.cy * height as f64 / talk2car_camera::IMAGE_SIZE.1 as f64) as f32
}

/// The column of the camera's principal point (where the road's lines meet) at this width.
pub(super) fn principal_col(width: u32) -> f32 {
    (talk2car_camera::A.cx * width as f64 / talk2car_camera::IMAGE_SIZE.0 as f64) as f32
}

/// The camera's focal length in pixels at this image width.
pub(super) fn focal_px(width: u32) -> f32 {
    (talk2car_camera::A.focal / talk2car_camera::IMAGE_SIZE.0 as f64) as f32 * width as f32
}

/// Where pixel (x, y) lies on the ground plane of a level front camera, in camera
/// heights: (lateral, forward). A step of one pixel near the horizon covers far more road
/// than one at the bottom of the image, so distances between clicks are measured here:
/// a click on a distant region reaches few pixels, one in front of the car many. Rows at
/// or above the horizon are held a few rows below it (they hold no road anyway).
pub(super) fn ground(width: u32, height: u32, (x, y): (f32, f32)) -> (f32, f32) {
    let below = (y - principal_row(height)).max(4.0 * height as f32 / 900.0);
    let f = focal_px(width);
    ((x - width as f32 / 2.0) / below, f / below)
}

/// The ground-plane distance between two pixels, the lateral part weighed `lateral`
/// times the forward one (`Weights::lateral`).
pub(super) fn ground_distance(
    width: u32,
    height: u32,
    a: (f32, f32),
    b: (f32, f32),
    lateral: f32,
) -> f32 {
    let (ga, gb) = (ground(width, height, a), ground(width, height, b));
    span((ga.0 - gb.0, ga.1 - gb.1), lateral)
}

/// The length of a ground-plane step (lateral, forward), the lateral part weighed
/// `lateral` times.
pub(super) fn span((dl, df): (f32, f32), lateral: f32) -> f32 {
    ((dl * lateral).powi(2) + df.powi(2)).sqrt()
}

pub(super) fn lab_d2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}
