//! The order in which pixels compete for "highest probability".
//!
//! Pixels are ranked by descending probability, then by ascending row-major index: among
//! equal probabilities the first pixel in row-major order comes first. That makes the
//! pointing-game pixel the *first* maximum in row-major order, and the top-k pixels the
//! first k of a stable sort by descending probability.
//!
//! NaN ranks below every number, `-inf` included (a NaN pixel is never the maximum unless
//! every pixel is NaN, and then the first one is). `-0.0` and `+0.0` are equal.
//!
//! The order is implemented with an integer key per pixel so that the hot loops are
//! branch-free and vectorise: a larger key is a better pixel.

/// The key of a NaN: below the key of every number.
pub const NAN_KEY: i32 = i32::MIN;

/// An `i32` whose signed order is the probability order above (NaN lowest, `-0.0 == 0.0`).
#[inline(always)]
pub fn key(p: f32) -> i32 {
    // Adding +0.0 turns -0.0 into +0.0 (IEEE round-to-nearest) and leaves all else alone.
    let bits = (p + 0.0).to_bits() as i32;
    // Negative floats: flip the magnitude bits so that more negative is smaller.
    let k = bits ^ (((bits >> 31) as u32) >> 1) as i32;
    if p.is_nan() { NAN_KEY } else { k }
}

/// The index of the best pixel: the first maximum in row-major order (NaN lowest).
/// `None` for an empty slice.
pub fn first_max_index(prob: &[f32]) -> Option<usize> {
    let best = prob.iter().map(|&p| key(p)).max()?;
    prob.iter().position(|&p| key(p) == best)
}

/// The indices of the `k` best pixels in rank order (descending probability, ties by
/// ascending index; NaN lowest); all pixels when `k >= prob.len()`.
///
/// Uses `select_nth_unstable` on (key, index) pairs, then sorts only the selected `k`:
/// O(n + k log k). The metrics themselves do not need it (see `recall.rs`); it is here
/// for callers that want the pixels, and as the straightforward definition tests check
/// the fast path against.
pub fn top_k_indices(prob: &[f32], k: usize) -> Vec<usize> {
    let k = k.min(prob.len());
    if k == 0 {
        return Vec::new();
    }
    // Sort key: (descending key, ascending index) as one ascending u64.
    let packed = |i: usize, p: f32| -> u64 {
        let descending = !((key(p) as u32) ^ 0x8000_0000);
        ((descending as u64) << 32) | i as u64
    };
    let mut all: Vec<u64> = prob
        .iter()
        .enumerate()
        .map(|(i, &p)| packed(i, p))
        .collect();
    if k < all.len() {
        all.select_nth_unstable(k - 1);
        all.truncate(k);
    }
    all.sort_unstable();
    all.into_iter()
        .map(|v| (v & 0xffff_ffff) as usize)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_orders_like_floats_with_nan_lowest() {
        let values = [
            f32::NEG_INFINITY,
            -1.0e30,
            -1.0,
            -f32::MIN_POSITIVE,
            0.0,
            f32::MIN_POSITIVE,
            0.25,
            1.0,
            f32::INFINITY,
        ];
        for pair in values.windows(2) {
            assert!(key(pair[0]) < key(pair[1]), "{} < {}", pair[0], pair[1]);
        }
        for v in values {
            assert!(key(f32::NAN) < key(v));
            assert!(key(-f32::NAN) < key(v));
        }
        assert_eq!(key(-0.0), key(0.0));
    }

    #[test]
    fn first_max_is_first_in_row_major_order() {
        assert_eq!(first_max_index(&[]), None);
        assert_eq!(first_max_index(&[0.1, 0.9, 0.3, 0.9]), Some(1));
        assert_eq!(first_max_index(&[f32::NAN, 0.0, f32::NAN]), Some(1));
        assert_eq!(first_max_index(&[f32::NAN, f32::NAN]), Some(0));
        assert_eq!(first_max_index(&[-0.0, 0.0]), Some(0));
    }

    #[test]
    fn top_k_is_a_stable_descending_sort() {
        let p = [0.5, 0.9, 0.5, f32::NAN, 0.9, 0.1];
        assert_eq!(top_k_indices(&p, 0), Vec::<usize>::new());
        assert_eq!(top_k_indices(&p, 1), vec![1]);
        assert_eq!(top_k_indices(&p, 3), vec![1, 4, 0]);
        assert_eq!(top_k_indices(&p, 100), vec![1, 4, 0, 2, 5, 3]);
    }
}
