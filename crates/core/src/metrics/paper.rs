//! The paper's numbers on Talk2Car-RegSeg (docs/model.md, docs/categories.md,
//! the paper's tables), for a comparison column beside our own results.
//!
//! The paper reports PGM, Recall@k and overall IoU on both splits, the centre baseline's
//! PGM on both, PGM per action category on the test split only, and PGM per command
//! length on the validation split only. The paper does not state its IoU threshold.

use serde::{Deserialize, Serialize};

use crate::category::Category;
use crate::length_bucket::LengthBucket;

/// The paper's two evaluation splits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperSplit {
    /// Talk2Car-RegSeg validation (1,163 samples, long and complex commands).
    Val,
    /// Test-RegSeg (500 samples, simplified commands).
    Test,
}

impl PaperSplit {
    pub fn label(&self) -> &'static str {
        match self {
            PaperSplit::Val => "val",
            PaperSplit::Test => "test",
        }
    }

    /// The paper's split a project split is compared with (val with val, Test-RegSeg
    /// with test; the paper reports nothing on train or Talk2Car test).
    pub fn for_split(split: crate::sample::Split) -> Option<PaperSplit> {
        use crate::sample::Split;
        match split {
            Split::Val => Some(PaperSplit::Val),
            Split::RegsegTest => Some(PaperSplit::Test),
            Split::Train | Split::Test => None,
        }
    }

    pub fn parse(s: &str) -> Option<PaperSplit> {
        match s {
            "val" | "validation" => Some(PaperSplit::Val),
            "test" => Some(PaperSplit::Test),
            _ => None,
        }
    }
}

/// One method's row in the paper: percentages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperMethod {
    pub method: String,
    pub pgm: f64,
    /// (k, Recall@k); k = 1 is the PGM.
    pub recall: Vec<(usize, f64)>,
    pub overall_iou: f64,
    /// PGM per category in `Category::ALL` order without `Other` (test split only).
    pub by_category: Option<Vec<(Category, f64)>>,
    /// PGM per length bucket in `LengthBucket::ALL` order (validation split only).
    pub by_length: Option<Vec<(LengthBucket, f64)>>,
}

impl PaperMethod {
    pub fn recall_at(&self, k: usize) -> Option<f64> {
        self.recall.iter().find(|(x, _)| *x == k).map(|(_, v)| *v)
    }

    pub fn category(&self, c: Category) -> Option<f64> {
        self.by_category
            .as_ref()?
            .iter()
            .find(|(x, _)| *x == c)
            .map(|(_, v)| *v)
    }

    pub fn length(&self, b: LengthBucket) -> Option<f64> {
        self.by_length
            .as_ref()?
            .iter()
            .find(|(x, _)| *x == b)
            .map(|(_, v)| *v)
    }
}

/// What the paper reports for one split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperReference {
    pub split: PaperSplit,
    /// Baseline then TBM.
    pub methods: Vec<PaperMethod>,
    /// The centre baseline's PGM.
    pub centre_pgm: f64,
}

const KS: [usize; 7] = [1, 5, 10, 50, 100, 500, 1000];

fn method(
    name: &str,
    pgm: f64,
    recall: [f64; 6],
    iou: f64,
    by_category: Option<[f64; 6]>,
    by_length: Option<[f64; 3]>,
) -> PaperMethod {
    let mut r = vec![(1, pgm)];
    r.extend(KS[1..].iter().copied().zip(recall));
    PaperMethod {
        method: name.to_string(),
        pgm,
        recall: r,
        overall_iou: iou,
        by_category: by_category.map(|v| Category::ALL[..6].iter().copied().zip(v).collect()),
        by_length: by_length.map(|v| LengthBucket::ALL.iter().copied().zip(v).collect()),
    }
}

/// The paper's numbers for `split`.
pub fn paper_reference(split: PaperSplit) -> PaperReference {
    match split {
        PaperSplit::Val => PaperReference {
            split,
            methods: vec![
                method(
                    "Baseline",
                    49.78,
                    [51.84, 52.71, 55.29, 56.92, 64.49, 69.64],
                    19.88,
                    None,
                    Some([52.09, 48.55, 44.00]),
                ),
                method(
                    "TBM",
                    58.03,
                    [59.67, 60.53, 63.19, 64.91, 72.65, 78.07],
                    22.17,
                    None,
                    Some([60.00, 57.06, 52.00]),
                ),
            ],
            centre_pgm: 5.07,
        },
        PaperSplit::Test => PaperReference {
            split,
            methods: vec![
                method(
                    "Baseline",
                    66.80,
                    [69.80, 69.80, 72.20, 73.80, 79.60, 83.80],
                    29.28,
                    Some([62.83, 72.91, 74.19, 50.00, 76.31, 68.74]),
                    None,
                ),
                method(
                    "TBM",
                    76.60,
                    [77.00, 78.20, 79.60, 81.80, 86.60, 90.20],
                    30.61,
                    Some([75.12, 88.23, 86.59, 83.34, 77.15, 84.62]),
                    None,
                ),
            ],
            centre_pgm: 6.61,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_from_the_spec() {
        let val = paper_reference(PaperSplit::Val);
        let tbm = &val.methods[1];
        assert_eq!(
            (tbm.pgm, tbm.overall_iou, tbm.recall_at(1000)),
            (58.03, 22.17, Some(78.07))
        );
        assert_eq!(tbm.length(LengthBucket::Medium), Some(57.06));
        assert_eq!(tbm.category(Category::Turn), None);
        assert_eq!(val.centre_pgm, 5.07);
        let test = paper_reference(PaperSplit::Test);
        let base = &test.methods[0];
        assert_eq!(
            (base.pgm, base.recall_at(5), base.recall_at(1)),
            (66.80, Some(69.80), Some(66.80))
        );
        assert_eq!(base.category(Category::MaintainCourse), Some(50.00));
        assert_eq!(base.category(Category::Other), None);
        assert_eq!(test.methods[1].category(Category::ChangeLanes), Some(84.62));
        assert_eq!(test.centre_pgm, 6.61);
    }
}
