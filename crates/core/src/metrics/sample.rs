//! Everything the metrics need from one prediction, computed in a few passes over it.

use serde::{Deserialize, Serialize};

use super::iou::IouCounts;
use super::pointing::centre_hit;
use super::recall::{best_gt_pixel, rank_of_impl};
use super::{LANES, MetricsError};

/// Pixels per block of the fused scan.
const BLOCK: usize = 4096;

/// One sample's contribution to every metric. Small (no pixels), so the evaluator can
/// compute these in parallel and fold them in any order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SampleMetrics {
    /// How many pixels rank before the best ground-truth pixel (order of `order.rs`),
    /// counted up to `rank_cap` (`rank_cap` itself means "that many or more"). `None` when
    /// the ground truth is empty: a miss for PGM and every Recall@k.
    pub gt_rank: Option<usize>,
    /// The count limit used for `gt_rank` (the largest k the caller cares about).
    pub rank_cap: usize,
    /// Whether the ground truth covers the centre pixel (the centre baseline's hit).
    pub centre_hit: bool,
    /// Intersection and union at each threshold, in the caller's order.
    pub iou: Vec<IouCounts>,
}

impl SampleMetrics {
    /// Measures one `width` x `height` prediction (`prob`, row-major) against its ground
    /// truth (`gt`, bytes > 0 are foreground, same layout). `rank_cap` should be the
    /// largest k of Recall@k; `thresholds` are the IoU thresholds.
    pub fn compute(
        prob: &[f32],
        gt: &[u8],
        width: usize,
        height: usize,
        rank_cap: usize,
        thresholds: &[f32],
    ) -> Result<SampleMetrics, MetricsError> {
        check_sizes(prob.len(), gt.len(), width, height)?;
        Ok(super::with_avx2(
            #[inline(always)]
            || measure(prob, gt, width, height, rank_cap, thresholds),
        ))
    }

    /// The pointing game: the first maximum lies inside the ground truth.
    pub fn pointing_hit(&self) -> bool {
        self.gt_rank == Some(0)
    }

    /// Recall@k, exact for `k <= rank_cap` (beyond the cap a rank at the cap counts as a
    /// miss).
    pub fn recall_hit(&self, k: usize) -> bool {
        // A rank below the cap is exact; one at the cap is only known to be >= cap.
        self.gt_rank.is_some_and(|r| r < k && r < self.rank_cap)
    }
}

#[inline(always)]
fn measure(
    prob: &[f32],
    gt: &[u8],
    width: usize,
    height: usize,
    rank_cap: usize,
    thresholds: &[f32],
) -> SampleMetrics {
    // One pass finds the best ground-truth pixel and the IoU counts at the first
    // threshold; the counting pass for the rank and any further thresholds read the
    // map again, from cache.
    let (best, first_iou) = scan(prob, gt, thresholds.first().copied().unwrap_or(f32::NAN));
    let mut iou = Vec::with_capacity(thresholds.len());
    if !thresholds.is_empty() {
        iou.push(first_iou);
    }
    iou.extend(
        thresholds
            .iter()
            .skip(1)
            .map(|&t| IouCounts::of(prob, gt, t)),
    );
    SampleMetrics {
        gt_rank: best.map(|i| rank_of_impl(prob, i, rank_cap)),
        rank_cap,
        centre_hit: centre_hit(gt, width, height),
        iou,
    }
}

/// The fused pass: the index of the best ground-truth pixel (as `recall::best_gt_pixel`)
/// and the IoU counts at `threshold` (as `IouCounts::of`).
#[inline(always)]
fn scan(prob: &[f32], gt: &[u8], threshold: f32) -> (Option<usize>, IouCounts) {
    let mut counts = IouCounts::default();
    // The best ground-truth value of the block that first reached it.
    let mut best: Option<(f32, usize)> = None;
    for (b, (pc, gc)) in prob.chunks(BLOCK).zip(gt.chunks(BLOCK)).enumerate() {
        let mut max = [f32::NEG_INFINITY; LANES];
        let mut fg = [0u32; LANES];
        let mut inter = [0u32; LANES];
        let mut pred = [0u32; LANES];
        let (pl, pr) = pc.as_chunks::<LANES>();
        let (gl, gr) = gc.as_chunks::<LANES>();
        for (p, g) in pl.iter().zip(gl) {
            for j in 0..LANES {
                let inside = g[j] != 0;
                let v = if inside { p[j] } else { f32::NEG_INFINITY };
                // NaN compares false: never the maximum.
                max[j] = if v > max[j] { v } else { max[j] };
                let is_pred = p[j] > threshold;
                fg[j] += inside as u32;
                inter[j] += (is_pred & inside) as u32;
                pred[j] += is_pred as u32;
            }
        }
        let mut m = max
            .into_iter()
            .fold(f32::NEG_INFINITY, |a, v| if v > a { v } else { a });
        let (mut f, mut i, mut q) = (
            fg.iter().sum::<u32>(),
            inter.iter().sum::<u32>(),
            pred.iter().sum::<u32>(),
        );
        for (&p, &g) in pr.iter().zip(gr) {
            let inside = g != 0;
            if inside && p > m {
                m = p;
            }
            let is_pred = p > threshold;
            f += inside as u32;
            i += (is_pred & inside) as u32;
            q += is_pred as u32;
        }
        counts.intersection += i as u64;
        counts.union += (q + f - i) as u64;
        if f > 0 && best.is_none_or(|(bm, _)| m > bm) {
            best = Some((m, b));
        }
    }
    let index = match best {
        None => None,
        // Every ground-truth pixel is -inf or NaN: the plain search orders those.
        Some((m, _)) if m == f32::NEG_INFINITY => best_gt_pixel(prob, gt),
        Some((m, b)) => {
            let start = b * BLOCK;
            let end = (start + BLOCK).min(prob.len());
            (start..end).find(|&i| gt[i] != 0 && prob[i] == m)
        }
    };
    (index, counts)
}

pub(crate) fn check_sizes(
    prob: usize,
    gt: usize,
    width: usize,
    height: usize,
) -> Result<(), MetricsError> {
    let pixels = width
        .checked_mul(height)
        .filter(|&n| n > 0)
        .ok_or(MetricsError::EmptyImage { width, height })?;
    if prob != pixels {
        return Err(MetricsError::SizeMismatch {
            what: "probability map",
            len: prob,
            width,
            height,
        });
    }
    if gt != pixels {
        return Err(MetricsError::SizeMismatch {
            what: "ground-truth mask",
            len: gt,
            width,
            height,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::recall::gt_rank;
    use crate::rng::Rng;

    #[test]
    fn fused_scan_agrees_with_the_plain_definitions() {
        let mut rng = Rng::new(3);
        for case in 0..400 {
            let w = 1 + (rng.next_u64() % 150) as usize;
            let h = 1 + (rng.next_u64() % 90) as usize;
            let levels = 1 + rng.next_u64() % 8;
            let specials = rng.next_u64() % 4;
            let prob: Vec<f32> = (0..w * h)
                .map(|_| match (specials, rng.next_u64() % 20) {
                    (1.., 0) => f32::NAN,
                    (2.., 1) => f32::NEG_INFINITY,
                    (3, _) => f32::NAN,
                    _ => (rng.next_u64() % levels) as f32 / levels as f32,
                })
                .collect();
            let density = rng.next_u64() % 30;
            let gt: Vec<u8> = (0..w * h)
                .map(|_| (rng.next_u64() % 100 < density) as u8 * 255)
                .collect();
            let thresholds = [0.5, 0.25];
            let m = SampleMetrics::compute(&prob, &gt, w, h, 1000, &thresholds).unwrap();
            assert_eq!(m.gt_rank, gt_rank(&prob, &gt, 1000), "case {case}");
            assert_eq!(m.iou[0], IouCounts::of(&prob, &gt, 0.5), "case {case}");
            assert_eq!(m.iou[1], IouCounts::of(&prob, &gt, 0.25), "case {case}");
            assert_eq!(
                scan(&prob, &gt, 0.5).0,
                best_gt_pixel(&prob, &gt),
                "case {case}"
            );
        }
    }

    #[test]
    fn no_thresholds_means_no_iou() {
        let m = SampleMetrics::compute(&[0.2, 0.9], &[0, 1], 2, 1, 10, &[]).unwrap();
        assert_eq!((m.gt_rank, m.iou.len()), (Some(0), 0));
        assert!(m.pointing_hit() && m.recall_hit(1));
        let m = SampleMetrics::compute(&[0.2, 0.9], &[1, 0], 2, 1, 10, &[]).unwrap();
        assert!(!m.pointing_hit() && !m.recall_hit(1) && m.recall_hit(2));
    }
}
