//! Recall@k: at least one of the k highest-probability pixels lies inside the ground truth.
//!
//! "The k highest" are the first k pixels of the order in `order.rs` (descending
//! probability, ties by ascending row-major index, NaN lowest), so the set is always
//! exactly `min(k, pixels)` pixels and does not depend on how a sort breaks ties. With
//! k at least the image size every pixel is in it.
//!
//! No sort is needed: one of the top k pixels is in the ground truth exactly when the best
//! ground-truth pixel (in the same order) has fewer than k pixels before it. So a sample
//! costs one pass to find that pixel and one counting pass (which stops once the count
//! reaches the largest k), whatever k and however many k are asked for. `top_k_indices`
//! in `order.rs` is the straightforward definition the tests check this against.

/// Pixels per block in the vectorised loops.
const BLOCK: usize = 4096;

/// The index of the best ground-truth pixel in the order of `order.rs` (the first one in
/// row-major order among equals). `None` when the ground truth is empty.
///
/// `prob` and `gt` should have the same length (the shorter one bounds the scan).
pub fn best_gt_pixel(prob: &[f32], gt: &[u8]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, (&p, &g)) in prob.iter().zip(gt).enumerate() {
        if g != 0 && best.is_none_or(|b| better(p, prob[b])) {
            best = Some(i);
        }
    }
    best
}

/// Whether `a` ranks strictly before `b` when `a` comes later in row-major order: larger,
/// or a number against a NaN.
#[inline]
fn better(a: f32, b: f32) -> bool {
    a > b || (b.is_nan() && !a.is_nan())
}

/// How many pixels come before pixel `index` in the order of `order.rs`, counting up to
/// `cap`: the result is exact when below `cap`, and `cap` means "`cap` or more".
pub fn rank_of(prob: &[f32], index: usize, cap: usize) -> usize {
    super::with_avx2(
        #[inline(always)]
        || rank_of_impl(prob, index, cap),
    )
}

#[inline(always)]
pub(super) fn rank_of_impl(prob: &[f32], index: usize, cap: usize) -> usize {
    let Some(&value) = prob.get(index) else {
        return 0;
    };
    let (before, after) = (&prob[..index], &prob[index + 1..]);
    let mut count = 0usize;
    if value.is_nan() {
        // Every pixel before it ranks before it (numbers are better, NaNs tie and come
        // first); after it, only numbers do.
        count += before.len();
        for chunk in after.chunks(BLOCK) {
            if count >= cap {
                return cap;
            }
            count += chunk.iter().map(|&p| !p.is_nan() as u32).sum::<u32>() as usize;
        }
        return count.min(cap);
    }
    // Before the pixel, equal values come first too; after it only larger ones. NaN
    // compares false: never before.
    for chunk in before.chunks(BLOCK) {
        if count >= cap {
            return cap;
        }
        count += chunk.iter().map(|&p| (p >= value) as u32).sum::<u32>() as usize;
    }
    for chunk in after.chunks(BLOCK) {
        if count >= cap {
            return cap;
        }
        count += chunk.iter().map(|&p| (p > value) as u32).sum::<u32>() as usize;
    }
    count.min(cap)
}

/// The rank (0-based, capped at `cap` as in [`rank_of`]) of the best ground-truth pixel:
/// the sample is a hit at Recall@k exactly when `rank < k` (k <= `cap`), and a pointing
/// game hit when it is 0. `None` when the ground truth is empty (a miss at every k).
pub fn gt_rank(prob: &[f32], gt: &[u8], cap: usize) -> Option<usize> {
    best_gt_pixel(prob, gt).map(|i| rank_of(prob, i, cap))
}

/// Whether a sample whose best ground-truth pixel has rank `rank` (from [`gt_rank`] with a
/// cap of at least `k`) is a hit at Recall@k.
pub fn recall_hit(rank: Option<usize>, k: usize) -> bool {
    rank.is_some_and(|r| r < k)
}

/// Recall@k of one sample: is any of the top `k` pixels inside the ground truth?
pub fn recall_at_k(prob: &[f32], gt: &[u8], k: usize) -> bool {
    recall_hit(gt_rank(prob, gt, k), k)
}

#[cfg(test)]
mod tests {
    use super::super::order::top_k_indices;
    use super::*;
    use crate::rng::Rng;

    fn naive(prob: &[f32], gt: &[u8], k: usize) -> bool {
        top_k_indices(prob, k).into_iter().any(|i| gt[i] != 0)
    }

    #[test]
    fn rank_path_agrees_with_top_k_definition() {
        let mut rng = Rng::new(7);
        for case in 0..300 {
            let n = 1 + (rng.next_u64() % 3000) as usize;
            // Few distinct values, so ties are everywhere; some NaN.
            let levels = 1 + rng.next_u64() % 6;
            let prob: Vec<f32> = (0..n)
                .map(|_| match rng.next_u64() % 50 {
                    0 => f32::NAN,
                    1 => f32::NEG_INFINITY,
                    2 => -0.0,
                    _ => (rng.next_u64() % levels) as f32 / levels as f32,
                })
                .collect();
            let density = rng.next_u64() % 40;
            let gt: Vec<u8> = (0..n)
                .map(|_| (rng.next_u64() % 1000 < density) as u8)
                .collect();
            for k in [1, 2, 5, 10, 50, 100, 500, 1000, 5000] {
                assert_eq!(
                    recall_at_k(&prob, &gt, k),
                    naive(&prob, &gt, k),
                    "case {case}, n {n}, k {k}"
                );
            }
        }
    }

    #[test]
    fn rank_counts_ties_before_the_pixel_only() {
        let p = [0.5, 0.5, 0.5, 0.9];
        // Pixel 2 (0.5): pixel 3 is better, pixels 0 and 1 tie but come first.
        assert_eq!(rank_of(&p, 2, 100), 3);
        assert_eq!(rank_of(&p, 0, 100), 1);
        assert_eq!(rank_of(&p, 3, 100), 0);
        assert_eq!(rank_of(&p, 2, 2), 2);
        let p = [f32::NAN, 0.1, f32::NAN, f32::NEG_INFINITY, f32::NAN];
        assert_eq!(rank_of(&p, 2, 100), 2 + 1);
        assert_eq!(rank_of(&p, 0, 100), 2);
        assert_eq!(rank_of(&p, 3, 100), 1);
        assert_eq!(rank_of(&[-0.0, 0.0], 1, 100), 1);
    }

    #[test]
    fn best_gt_pixel_is_first_among_equals() {
        let p = vec![0.7; 5000];
        let mut gt = vec![0u8; 5000];
        gt[3000] = 1;
        gt[4500] = 1;
        assert_eq!(best_gt_pixel(&p, &gt), Some(3000));
        assert_eq!(best_gt_pixel(&p, &[0u8; 5000]), None);
        let nan = vec![f32::NAN; 10];
        assert_eq!(
            best_gt_pixel(&nan, &[0, 0, 1, 1, 0, 0, 0, 0, 0, 0]),
            Some(2)
        );
        let p = [f32::NAN, f32::NEG_INFINITY, f32::NAN, f32::NEG_INFINITY];
        assert_eq!(best_gt_pixel(&p, &[1, 0, 1, 1]), Some(3));
    }
}
