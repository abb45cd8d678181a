//! Hit counts per group of samples: overall, per action category, per command length.

use serde::{Deserialize, Serialize};

use super::iou::IouCounts;
use super::sample::SampleMetrics;
use crate::category::Category;
use crate::length_bucket::LengthBucket;

/// Counts over a group of samples, enough to compute every metric for the group.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tally {
    pub samples: u64,
    /// Samples whose ground truth is empty (misses for PGM and Recall@k).
    pub empty_gt: u64,
    pub pointing_hits: u64,
    pub centre_hits: u64,
    /// Hits per k, in the evaluator's k order.
    pub recall_hits: Vec<u64>,
    /// Summed intersection and union per threshold, in the evaluator's threshold order.
    pub iou: Vec<IouCounts>,
}

impl Tally {
    pub fn new(ks: usize, thresholds: usize) -> Tally {
        Tally {
            recall_hits: vec![0; ks],
            iou: vec![IouCounts::default(); thresholds],
            ..Tally::default()
        }
    }

    /// Adds one sample; `ks` are the evaluator's k values (as many as `recall_hits`).
    pub fn add(&mut self, sample: &SampleMetrics, ks: &[usize]) {
        self.samples += 1;
        self.empty_gt += sample.gt_rank.is_none() as u64;
        self.pointing_hits += sample.pointing_hit() as u64;
        self.centre_hits += sample.centre_hit as u64;
        for (hits, &k) in self.recall_hits.iter_mut().zip(ks) {
            *hits += sample.recall_hit(k) as u64;
        }
        for (total, &counts) in self.iou.iter_mut().zip(&sample.iou) {
            total.add(counts);
        }
    }

    /// Adds another group's counts (same ks and thresholds).
    pub fn merge(&mut self, other: &Tally) {
        self.samples += other.samples;
        self.empty_gt += other.empty_gt;
        self.pointing_hits += other.pointing_hits;
        self.centre_hits += other.centre_hits;
        for (a, b) in self.recall_hits.iter_mut().zip(&other.recall_hits) {
            *a += b;
        }
        for (a, b) in self.iou.iter_mut().zip(&other.iou) {
            a.add(*b);
        }
    }
}

/// The overall tally and one per category (all seven, in `Category::ALL` order) and per
/// length bucket (`LengthBucket::ALL` order).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Breakdown {
    pub overall: Tally,
    pub by_category: Vec<(Category, Tally)>,
    pub by_length: Vec<(LengthBucket, Tally)>,
}

impl Breakdown {
    pub fn new(ks: usize, thresholds: usize) -> Breakdown {
        Breakdown {
            overall: Tally::new(ks, thresholds),
            by_category: Category::ALL
                .iter()
                .map(|&c| (c, Tally::new(ks, thresholds)))
                .collect(),
            by_length: LengthBucket::ALL
                .iter()
                .map(|&b| (b, Tally::new(ks, thresholds)))
                .collect(),
        }
    }

    pub fn add(
        &mut self,
        sample: &SampleMetrics,
        ks: &[usize],
        category: Category,
        bucket: LengthBucket,
    ) {
        self.overall.add(sample, ks);
        if let Some((_, t)) = self.by_category.iter_mut().find(|(c, _)| *c == category) {
            t.add(sample, ks);
        }
        if let Some((_, t)) = self.by_length.iter_mut().find(|(b, _)| *b == bucket) {
            t.add(sample, ks);
        }
    }

    /// Adds another breakdown built with the same ks and thresholds.
    pub fn merge(&mut self, other: &Breakdown) {
        self.overall.merge(&other.overall);
        for ((_, a), (_, b)) in self.by_category.iter_mut().zip(&other.by_category) {
            a.merge(b);
        }
        for ((_, a), (_, b)) in self.by_length.iter_mut().zip(&other.by_length) {
            a.merge(b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(rank: Option<usize>, centre: bool) -> SampleMetrics {
        SampleMetrics {
            gt_rank: rank,
            rank_cap: 10,
            centre_hit: centre,
            iou: vec![IouCounts {
                intersection: 1,
                union: 2,
            }],
        }
    }

    #[test]
    fn counts_land_in_their_groups() {
        let ks = [1, 5, 10];
        let mut b = Breakdown::new(3, 1);
        b.add(
            &sample(Some(0), true),
            &ks,
            Category::Turn,
            LengthBucket::Short,
        );
        b.add(
            &sample(Some(3), false),
            &ks,
            Category::Turn,
            LengthBucket::Long,
        );
        b.add(
            &sample(None, false),
            &ks,
            Category::Other,
            LengthBucket::Long,
        );
        b.add(
            &sample(Some(10), false),
            &ks,
            Category::Follow,
            LengthBucket::Medium,
        );
        assert_eq!(b.overall.samples, 4);
        assert_eq!(b.overall.empty_gt, 1);
        assert_eq!(b.overall.pointing_hits, 1);
        assert_eq!(b.overall.centre_hits, 1);
        assert_eq!(b.overall.recall_hits, vec![1, 2, 2]);
        assert_eq!(
            b.overall.iou[0],
            IouCounts {
                intersection: 4,
                union: 8
            }
        );
        let cat = |c: Category| &b.by_category.iter().find(|(x, _)| *x == c).unwrap().1;
        assert_eq!(cat(Category::Turn).samples, 2);
        assert_eq!(cat(Category::Turn).recall_hits, vec![1, 2, 2]);
        assert_eq!(cat(Category::Other).empty_gt, 1);
        assert_eq!(cat(Category::StopPark).samples, 0);
        let per_len: Vec<u64> = b.by_length.iter().map(|(_, t)| t.samples).collect();
        assert_eq!(per_len, vec![1, 1, 2]);
        assert_eq!(b.by_category.len(), 7);

        let mut twice = b.clone();
        twice.merge(&b);
        assert_eq!(twice.overall.samples, 8);
        assert_eq!(twice.by_length[2].1.samples, 4);
    }
}
