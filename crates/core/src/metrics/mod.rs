//! Evaluation metrics of the paper, on 448 x 448 (or any W x H) probability maps against
//! ground-truth masks: the pointing game (PGM), Recall@k, overall IoU, the centre baseline,
//! and their breakdowns by action category and command length; the paper's tables.
//!
//! One concept a file:
//! - `order.rs`: which pixel is "highest" (descending probability, ties by row-major
//!   index, NaN lowest) and the top-k pixels,
//! - `pointing.rs`: PGM and the centre baseline,
//! - `recall.rs`: Recall@k by the rank of the best ground-truth pixel (no sort),
//! - `iou.rs`: overall IoU (strictly above the threshold; empty union is `None`),
//! - `sample.rs`: one prediction's contribution to every metric,
//! - `breakdown.rs`: counts per group (overall, category, length bucket),
//! - `evaluator.rs`: the streaming accumulator (`Evaluator::add`, `add_batch` on rayon),
//! - `report.rs`: `EvalReport` (serde) and its Markdown tables,
//! - `paper.rs`: the paper's reference numbers for comparison.
//!
//! All percentages in reports are percent (0-100), as in the paper, IoU included.

pub mod breakdown;
pub mod evaluator;
pub mod iou;
pub mod order;
pub mod paper;
pub mod pointing;
pub mod recall;
pub mod report;
pub mod sample;

pub use breakdown::{Breakdown, Tally};
pub use evaluator::{Evaluator, SampleInput};
pub use iou::IouCounts;
pub use paper::{PaperReference, PaperSplit};
pub use report::{EvalReport, GroupScores, ReportOptions};
pub use sample::SampleMetrics;

/// The paper's k values for Recall@k (1 is PGM).
pub const DEFAULT_KS: [usize; 7] = [1, 5, 10, 50, 100, 500, 1000];

/// The default IoU threshold (the paper's; the reference command used 0.1).
pub const DEFAULT_THRESHOLD: f32 = 0.5;

/// Accumulator lanes of the pixel loops: they are written over fixed-size arrays of this
/// many pixels so that they vectorise. 16 is the best of 4 / 8 / 16 / 32 both for AVX2 and
/// for the x86-64 baseline (SSE2) (measured with `cargo bench --bench metrics`; with AVX2,
/// 8 lanes made the fused scan four times slower).
pub(crate) const LANES: usize = 16;

/// Runs `f` compiled for AVX2 when the CPU has it (x86-64; detected once, then cached), as
/// baseline code otherwise. The pixel loops are plain Rust, inlined into `f`; with AVX2 they
/// take about half the time.
#[inline(always)]
pub(crate) fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { run_avx2(f) };
        }
    }
    f()
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum MetricsError {
    #[error("{what} has {len} values, expected {width} x {height}")]
    SizeMismatch {
        what: &'static str,
        len: usize,
        width: usize,
        height: usize,
    },
    #[error("image size {width} x {height} has no pixels")]
    EmptyImage { width: usize, height: usize },
    #[error("evaluators with different k values or thresholds cannot be merged")]
    Incompatible,
}

#[cfg(test)]
mod tests;
