//! The streaming evaluator: predictions go in one at a time (or a batch at a time, measured
//! in parallel on rayon) and only counts are kept, so an eval loop never holds more than
//! the batch it is working on.

use rayon::prelude::*;

use super::breakdown::Breakdown;
use super::report::EvalReport;
use super::sample::SampleMetrics;
use super::{DEFAULT_KS, DEFAULT_THRESHOLD, MetricsError};
use crate::category::Category;
use crate::length_bucket::LengthBucket;

/// One prediction with what the breakdowns need, for [`Evaluator::add_batch`].
#[derive(Clone, Copy, Debug)]
pub struct SampleInput<'a> {
    /// Probabilities, `width * height`, row-major.
    pub prob: &'a [f32],
    /// Ground truth, same layout; bytes > 0 are foreground.
    pub gt: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub category: Category,
    /// The command (its length in whitespace-separated words picks the length bucket).
    pub command: &'a str,
}

/// Accumulates PGM, Recall@k, overall IoU at one or more thresholds, the centre baseline,
/// and their breakdowns by category and command length.
#[derive(Clone, Debug)]
pub struct Evaluator {
    ks: Vec<usize>,
    thresholds: Vec<f32>,
    rank_cap: usize,
    counts: Breakdown,
}

impl Default for Evaluator {
    /// The paper's metrics: k in {1, 5, 10, 50, 100, 500, 1000}, IoU at p > 0.5.
    fn default() -> Evaluator {
        Evaluator::new(&DEFAULT_KS, DEFAULT_THRESHOLD)
    }
}

impl Evaluator {
    /// Recall@k for each of `ks` (sorted and de-duplicated; k = 0 is allowed and never
    /// hits) and IoU at `threshold`.
    pub fn new(ks: &[usize], threshold: f32) -> Evaluator {
        Evaluator::with_thresholds(ks, &[threshold])
    }

    /// As [`Evaluator::new`], with IoU at each of `thresholds` (kept in the given order,
    /// duplicates included). Each extra threshold costs one more pass over the map, from
    /// cache.
    pub fn with_thresholds(ks: &[usize], thresholds: &[f32]) -> Evaluator {
        let mut ks = ks.to_vec();
        ks.sort_unstable();
        ks.dedup();
        let rank_cap = ks.last().copied().unwrap_or(0);
        Evaluator {
            counts: Breakdown::new(ks.len(), thresholds.len()),
            ks,
            thresholds: thresholds.to_vec(),
            rank_cap,
        }
    }

    pub fn ks(&self) -> &[usize] {
        &self.ks
    }

    pub fn thresholds(&self) -> &[f32] {
        &self.thresholds
    }

    /// How many samples have been added.
    pub fn samples(&self) -> u64 {
        self.counts.overall.samples
    }

    /// Measures one sample. A size mismatch is an error and adds nothing.
    pub fn add(
        &mut self,
        prob: &[f32],
        gt: &[u8],
        width: usize,
        height: usize,
        category: Category,
        command: &str,
    ) -> Result<(), MetricsError> {
        let metrics = self.measure(prob, gt, width, height)?;
        self.add_metrics(&metrics, category, LengthBucket::of(command));
        Ok(())
    }

    /// Measures a batch in parallel (rayon). All or nothing: if any sample has the wrong
    /// size, the first such error is returned and none of the batch is added.
    pub fn add_batch(&mut self, batch: &[SampleInput<'_>]) -> Result<(), MetricsError> {
        let measured: Vec<SampleMetrics> = batch
            .par_iter()
            .map(|s| self.measure(s.prob, s.gt, s.width, s.height))
            .collect::<Result<_, _>>()?;
        for (m, s) in measured.iter().zip(batch) {
            self.add_metrics(m, s.category, LengthBucket::of(s.command));
        }
        Ok(())
    }

    /// Measures one sample with this evaluator's ks and thresholds, adding nothing (for
    /// callers that measure on their own threads and add later with `add_metrics`).
    pub fn measure(
        &self,
        prob: &[f32],
        gt: &[u8],
        width: usize,
        height: usize,
    ) -> Result<SampleMetrics, MetricsError> {
        SampleMetrics::compute(prob, gt, width, height, self.rank_cap, &self.thresholds)
    }

    /// Adds a sample measured by [`Evaluator::measure`] (of this evaluator or one with the
    /// same ks and thresholds).
    pub fn add_metrics(
        &mut self,
        metrics: &SampleMetrics,
        category: Category,
        bucket: LengthBucket,
    ) {
        self.counts.add(metrics, &self.ks, category, bucket);
    }

    /// Adds the counts of another evaluator with the same ks and thresholds (e.g. one per
    /// worker thread).
    pub fn merge(&mut self, other: &Evaluator) -> Result<(), MetricsError> {
        if self.ks != other.ks || self.thresholds != other.thresholds {
            return Err(MetricsError::Incompatible);
        }
        self.counts.merge(&other.counts);
        Ok(())
    }

    /// The raw counts so far.
    pub fn counts(&self) -> &Breakdown {
        &self.counts
    }

    /// The report of what has been added so far (the evaluator can go on).
    pub fn report(&self) -> EvalReport {
        EvalReport::from_counts(&self.ks, &self.thresholds, &self.counts)
    }

    /// The final report.
    pub fn finish(self) -> EvalReport {
        self.report()
    }
}
