//! The seeded streams of a training run. Every random draw is a pure function of the
//! seed and the position in the run: the epoch's sample order and grayscale draws come
//! from SplitMix64 streams keyed by (seed, epoch), and before each batch libtorch's
//! generator is re-seeded from (seed, epoch, batch), so dropout draws the same masks in a
//! resumed run.

use super::data::PlanItem;
use regseg_core::rng::Rng;

/// A stream key from (seed, a, b, c).
pub fn stream_seed(seed: u64, a: u64, b: u64, c: u64) -> u64 {
    let mut r = Rng::new(seed);
    let mut x = r.next_u64();
    for v in [a, b, c] {
        x = Rng::new(x ^ v.wrapping_mul(0xd134_2543_de82_ef95)).next_u64();
    }
    x
}

const STREAM_ORDER: u64 = 1;
const STREAM_GRAY: u64 = 2;
const STREAM_DROPOUT: u64 = 3;

/// The batches of an epoch: a seeded shuffle of the `n` samples, cut into batches of
/// `batch`, each sample grayscale with probability `p`. A last batch of one sample is
/// dropped (see `TrainOptions::validate`).
pub fn epoch_plan(seed: u64, epoch: u64, n: usize, batch: usize, p: f64) -> Vec<Vec<PlanItem>> {
    let mut order: Vec<usize> = (0..n).collect();
    Rng::new(stream_seed(seed, STREAM_ORDER, epoch, 0)).shuffle(&mut order);
    let mut g = Rng::new(stream_seed(seed, STREAM_GRAY, epoch, 0));
    let items: Vec<PlanItem> = order
        .into_iter()
        .map(|index| PlanItem {
            index,
            grayscale: g.f64() < p,
        })
        .collect();
    let mut plan: Vec<Vec<PlanItem>> = items.chunks(batch.max(1)).map(<[_]>::to_vec).collect();
    if plan.last().is_some_and(|b| b.len() < 2) {
        plan.pop();
    }
    plan
}

/// libtorch's seed before batch `batch` (0-based) of `epoch`.
pub fn dropout_seed(seed: u64, epoch: u64, batch: usize) -> i64 {
    (stream_seed(seed, STREAM_DROPOUT, epoch, batch as u64) >> 1) as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_are_seeded_permutations() {
        let a = epoch_plan(7, 1, 10, 4, 0.3);
        assert_eq!(a, epoch_plan(7, 1, 10, 4, 0.3));
        assert_ne!(a, epoch_plan(7, 2, 10, 4, 0.3));
        assert_eq!(a.iter().map(Vec::len).collect::<Vec<_>>(), [4, 4, 2]);
        let mut idx: Vec<usize> = a.iter().flatten().map(|i| i.index).collect();
        idx.sort();
        assert_eq!(idx, (0..10).collect::<Vec<_>>());
        // A single leftover sample is dropped.
        assert_eq!(epoch_plan(7, 1, 9, 4, 0.0).len(), 2);
        // Grayscale draws follow p.
        let plan = epoch_plan(3, 1, 10_000, 100, 0.3);
        let gray = plan.iter().flatten().filter(|i| i.grayscale).count();
        assert!((2700..3300).contains(&gray), "{gray}");
        assert!(
            epoch_plan(3, 1, 100, 10, 0.0)
                .iter()
                .flatten()
                .all(|i| !i.grayscale)
        );
    }
}
