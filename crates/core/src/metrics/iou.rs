//! Overall IoU: the sum over samples of |pred AND gt| divided by the sum of |pred OR gt|,
//! with pred = probability > threshold (strictly: a pixel at exactly the threshold is
//! background; NaN is background) and gt = byte > 0.
//!
//! A sample with an empty ground truth still counts: its predicted pixels add to the
//! union. When the union over all samples is empty (nothing predicted, nothing annotated)
//! the IoU is undefined: `None`, written as `null` in JSON and "n/a" in tables.

use serde::{Deserialize, Serialize};

use super::LANES;

/// Intersection and union pixel counts, summed over any number of samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IouCounts {
    pub intersection: u64,
    pub union: u64,
}

impl IouCounts {
    /// The counts of one sample at `threshold`. `prob` and `gt` should have the same
    /// length; the shorter one bounds the count.
    pub fn of(prob: &[f32], gt: &[u8], threshold: f32) -> IouCounts {
        super::with_avx2(
            #[inline(always)]
            || IouCounts::of_impl(prob, gt, threshold),
        )
    }

    #[inline(always)]
    pub(super) fn of_impl(prob: &[f32], gt: &[u8], threshold: f32) -> IouCounts {
        let mut counts = IouCounts::default();
        for (pc, gc) in prob.chunks(4096).zip(gt.chunks(4096)) {
            // Fixed-size lanes so the loop vectorises; u32 per block cannot overflow.
            let (mut inter, mut pred, mut fg) = ([0u32; LANES], [0u32; LANES], [0u32; LANES]);
            let (pl, pr) = pc.as_chunks::<LANES>();
            let (gl, gr) = gc.as_chunks::<LANES>();
            for (p, g) in pl.iter().zip(gl) {
                for j in 0..LANES {
                    let is_pred = (p[j] > threshold) as u32;
                    let is_fg = (g[j] != 0) as u32;
                    inter[j] += is_pred & is_fg;
                    pred[j] += is_pred;
                    fg[j] += is_fg;
                }
            }
            let (mut i, mut q, mut f) = (
                inter.iter().sum::<u32>(),
                pred.iter().sum::<u32>(),
                fg.iter().sum::<u32>(),
            );
            for (&p, &g) in pr.iter().zip(gr) {
                let is_pred = (p > threshold) as u32;
                let is_fg = (g != 0) as u32;
                i += is_pred & is_fg;
                q += is_pred;
                f += is_fg;
            }
            counts.intersection += i as u64;
            counts.union += (q + f - i) as u64;
        }
        counts
    }

    pub fn add(&mut self, other: IouCounts) {
        self.intersection += other.intersection;
        self.union += other.union;
    }

    /// intersection / union in [0, 1]; `None` when the union is empty.
    pub fn iou(&self) -> Option<f64> {
        (self.union > 0).then(|| self.intersection as f64 / self.union as f64)
    }
}

/// Overall IoU of a set of samples at `threshold`, as a fraction in [0, 1].
pub fn overall_iou<'a>(
    samples: impl IntoIterator<Item = (&'a [f32], &'a [u8])>,
    threshold: f32,
) -> Option<f64> {
    let mut total = IouCounts::default();
    for (prob, gt) in samples {
        total.add(IouCounts::of(prob, gt, threshold));
    }
    total.iou()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_over_three_samples() {
        // Sample 1: pred {0, 1}, gt {1, 2} -> inter 1, union 3.
        let a = ([0.9, 0.6, 0.2, 0.0], [0u8, 1, 1, 0]);
        // Sample 2: pred {3}, gt {3} -> inter 1, union 1.
        let b = ([0.1, 0.1, 0.1, 0.51], [0u8, 0, 0, 7]);
        // Sample 3: empty gt, pred {0, 2} -> inter 0, union 2.
        let c = ([0.7, 0.0, 1.0, 0.0], [0u8; 4]);
        assert_eq!(
            IouCounts::of(&a.0, &a.1, 0.5),
            IouCounts {
                intersection: 1,
                union: 3
            }
        );
        assert_eq!(
            IouCounts::of(&c.0, &c.1, 0.5),
            IouCounts {
                intersection: 0,
                union: 2
            }
        );
        let iou = overall_iou(
            [
                (&a.0[..], &a.1[..]),
                (&b.0[..], &b.1[..]),
                (&c.0[..], &c.1[..]),
            ],
            0.5,
        );
        assert_eq!(iou, Some(2.0 / 6.0));
        // At 0.1 sample 1 predicts {0, 1, 2}, sample 2 {3} (0.1 is not > 0.1), sample 3 {0, 2}.
        let iou = overall_iou(
            [
                (&a.0[..], &a.1[..]),
                (&b.0[..], &b.1[..]),
                (&c.0[..], &c.1[..]),
            ],
            0.1,
        );
        assert_eq!(iou, Some((2.0 + 1.0) / (3.0 + 1.0 + 2.0)));
    }

    #[test]
    fn probability_at_the_threshold_is_not_predicted() {
        let c = IouCounts::of(&[0.5, 0.5000001, f32::NAN], &[1, 1, 1], 0.5);
        assert_eq!(
            c,
            IouCounts {
                intersection: 1,
                union: 3
            }
        );
    }

    #[test]
    fn empty_union_is_undefined() {
        let c = IouCounts::of(&[0.0, 0.2], &[0, 0], 0.5);
        assert_eq!(c, IouCounts::default());
        assert_eq!(c.iou(), None);
        assert_eq!(overall_iou(std::iter::empty(), 0.5), None);
        // Nothing predicted, something annotated: IoU 0, not undefined.
        assert_eq!(IouCounts::of(&[0.0, 0.2], &[1, 0], 0.5).iou(), Some(0.0));
    }
}
