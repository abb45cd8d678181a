//! The evaluation report: every metric overall and per group (serde), and the paper's
//! tables rendered as Markdown with an optional comparison against the paper's numbers.
//!
//! All scores are percentages (0-100), IoU included, as in the paper. A score that is
//! undefined (a group without samples, an IoU with an empty union) is `None`: `null` in
//! JSON, "n/a" in the tables. "–" in a paper row means the paper does not report it.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::breakdown::{Breakdown, Tally};
use super::paper::{PaperReference, PaperSplit, paper_reference};
use crate::category::Category;
use crate::length_bucket::LengthBucket;

/// Recall@k of a group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecallScore {
    pub k: usize,
    pub hits: u64,
    pub percent: Option<f64>,
}

/// Overall IoU of a group at one threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IouScore {
    pub threshold: f32,
    pub intersection: u64,
    pub union: u64,
    pub percent: Option<f64>,
}

/// Every metric for one group of samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupScores {
    pub samples: u64,
    /// Samples with an empty ground-truth mask (misses for PGM and Recall@k).
    pub empty_gt: u64,
    pub pgm_hits: u64,
    pub pgm: Option<f64>,
    pub recall: Vec<RecallScore>,
    pub iou: Vec<IouScore>,
    pub centre_hits: u64,
    /// The centre baseline's PGM.
    pub centre_pgm: Option<f64>,
}

impl GroupScores {
    pub fn from_tally(ks: &[usize], thresholds: &[f32], t: &Tally) -> GroupScores {
        let percent = |hits: u64| (t.samples > 0).then(|| 100.0 * hits as f64 / t.samples as f64);
        GroupScores {
            samples: t.samples,
            empty_gt: t.empty_gt,
            pgm_hits: t.pointing_hits,
            pgm: percent(t.pointing_hits),
            recall: ks
                .iter()
                .zip(&t.recall_hits)
                .map(|(&k, &hits)| RecallScore {
                    k,
                    hits,
                    percent: percent(hits),
                })
                .collect(),
            iou: thresholds
                .iter()
                .zip(&t.iou)
                .map(|(&threshold, c)| IouScore {
                    threshold,
                    intersection: c.intersection,
                    union: c.union,
                    percent: c.iou().map(|v| 100.0 * v),
                })
                .collect(),
            centre_hits: t.centre_hits,
            centre_pgm: percent(t.centre_hits),
        }
    }

    /// Recall@k in percent, if k was measured and the group has samples.
    pub fn recall_at(&self, k: usize) -> Option<f64> {
        self.recall.iter().find(|r| r.k == k)?.percent
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CategoryScores {
    pub category: Category,
    pub label: String,
    #[serde(flatten)]
    pub scores: GroupScores,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LengthScores {
    pub bucket: LengthBucket,
    pub label: String,
    #[serde(flatten)]
    pub scores: GroupScores,
}

/// What `Evaluator::finish` returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub samples: u64,
    pub ks: Vec<usize>,
    pub thresholds: Vec<f32>,
    pub overall: GroupScores,
    /// All seven categories in `Category::ALL` order (the paper's six, then Other).
    pub by_category: Vec<CategoryScores>,
    /// `LengthBucket::ALL` order.
    pub by_length: Vec<LengthScores>,
}

/// How to render a report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportOptions {
    /// The name of our row in the tables.
    pub model: String,
    /// Which of the paper's splits this is, to add the paper's rows; `None` for none.
    pub split: Option<PaperSplit>,
}

impl Default for ReportOptions {
    fn default() -> ReportOptions {
        ReportOptions {
            model: "ours".to_string(),
            split: None,
        }
    }
}

/// The JSON form: the report, plus the paper's numbers when a split is named.
#[derive(Serialize)]
struct JsonReport<'a> {
    #[serde(flatten)]
    report: &'a EvalReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    paper: Option<PaperReference>,
}

impl EvalReport {
    pub fn from_counts(ks: &[usize], thresholds: &[f32], counts: &Breakdown) -> EvalReport {
        EvalReport {
            samples: counts.overall.samples,
            ks: ks.to_vec(),
            thresholds: thresholds.to_vec(),
            overall: GroupScores::from_tally(ks, thresholds, &counts.overall),
            by_category: counts
                .by_category
                .iter()
                .map(|(c, t)| CategoryScores {
                    category: *c,
                    label: c.label().to_string(),
                    scores: GroupScores::from_tally(ks, thresholds, t),
                })
                .collect(),
            by_length: counts
                .by_length
                .iter()
                .map(|(b, t)| LengthScores {
                    bucket: *b,
                    label: b.label().to_string(),
                    scores: GroupScores::from_tally(ks, thresholds, t),
                })
                .collect(),
        }
    }

    pub fn category(&self, c: Category) -> Option<&GroupScores> {
        self.by_category
            .iter()
            .find(|s| s.category == c)
            .map(|s| &s.scores)
    }

    pub fn length(&self, b: LengthBucket) -> Option<&GroupScores> {
        self.by_length
            .iter()
            .find(|s| s.bucket == b)
            .map(|s| &s.scores)
    }

    /// Pretty JSON; with `split`, a `paper` object holds the paper's numbers for it.
    pub fn to_json(&self, split: Option<PaperSplit>) -> String {
        let out = JsonReport {
            report: self,
            paper: split.map(paper_reference),
        };
        serde_json::to_string_pretty(&out).expect("reports serialise")
    }

    /// The paper's tables in Markdown: overall PGM / Recall@k / IoU, the centre baseline,
    /// PGM per category (the paper's column order, then Other), PGM per command length.
    pub fn to_markdown(&self, options: &ReportOptions) -> String {
        let paper = options.split.map(paper_reference);
        let split_name = options.split.map(|s| s.label()).unwrap_or("");
        let paper_row = |m: &str| format!("Paper {m} ({split_name})");
        let mut out = String::new();
        let _ = writeln!(out, "### PGM, Recall@k and overall IoU\n");
        let _ = writeln!(out, "{} samples.", self.samples);
        if self.overall.empty_gt > 0 {
            let _ = writeln!(
                out,
                "{} of them have an empty ground-truth mask (misses for PGM and Recall@k).",
                self.overall.empty_gt
            );
        }
        out.push('\n');

        // Columns: PGM (= Recall@1), Recall@k for the other k, IoU per threshold.
        let ks: Vec<usize> = self.ks.iter().copied().filter(|&k| k != 1).collect();
        let mut header = vec!["method".to_string(), "PGM".to_string()];
        header.extend(ks.iter().map(|k| format!("Recall@{k}")));
        header.extend(self.thresholds.iter().enumerate().map(|(i, t)| {
            if i == 0 {
                format!("Overall IoU (p > {t})")
            } else {
                format!("IoU (p > {t})")
            }
        }));
        table_header(&mut out, &header);
        let mut row = vec![options.model.clone(), pct(self.overall.pgm)];
        row.extend(ks.iter().map(|&k| pct(self.overall.recall_at(k))));
        row.extend(self.overall.iou.iter().map(|s| pct(s.percent)));
        table_row(&mut out, &row);
        if let Some(paper) = &paper {
            for m in paper.methods.iter().rev() {
                let mut row = vec![paper_row(&m.method), pct(Some(m.pgm))];
                row.extend(ks.iter().map(|&k| reported(m.recall_at(k))));
                row.extend(
                    (0..self.thresholds.len()).map(|i| reported((i == 0).then_some(m.overall_iou))),
                );
                table_row(&mut out, &row);
            }
        }
        out.push('\n');
        let _ = write!(
            out,
            "Centre baseline (the centre pixel, row h/2 and column w/2, as the prediction): PGM {}",
            pct(self.overall.centre_pgm)
        );
        if let Some(paper) = &paper {
            let _ = write!(out, " (paper, {split_name}: {:.2})", paper.centre_pgm);
        }
        out.push_str(".\n");
        if paper.is_some() && !self.thresholds.is_empty() {
            out.push_str(
                "The paper does not state its IoU threshold; its overall IoU is shown under \
                 the first threshold.\n",
            );
        }

        // Per category.
        let _ = writeln!(out, "\n### PGM by action category\n");
        let mut header = vec!["method".to_string()];
        header.extend(Category::ALL.iter().map(|c| c.label().to_string()));
        table_header(&mut out, &header);
        let mut row = vec![options.model.clone()];
        row.extend(
            Category::ALL
                .iter()
                .map(|&c| pct(self.category(c).and_then(|s| s.pgm))),
        );
        table_row(&mut out, &row);
        let mut row = vec!["samples".to_string()];
        row.extend(
            Category::ALL
                .iter()
                .map(|&c| self.category(c).map_or(0, |s| s.samples).to_string()),
        );
        table_row(&mut out, &row);
        if let Some(paper) = &paper {
            for m in paper
                .methods
                .iter()
                .rev()
                .filter(|m| m.by_category.is_some())
            {
                let mut row = vec![paper_row(&m.method)];
                row.extend(Category::ALL.iter().map(|&c| reported(m.category(c))));
                table_row(&mut out, &row);
            }
            if paper.methods.iter().all(|m| m.by_category.is_none()) {
                out.push_str("\nThe paper reports PGM per category on the test split only.\n");
            }
        }

        // Per command length.
        let _ = writeln!(out, "\n### PGM by command length (T words)\n");
        let mut header = vec!["method".to_string()];
        header.extend(LengthBucket::ALL.iter().map(|b| b.label().to_string()));
        table_header(&mut out, &header);
        let mut row = vec![options.model.clone()];
        row.extend(
            LengthBucket::ALL
                .iter()
                .map(|&b| pct(self.length(b).and_then(|s| s.pgm))),
        );
        table_row(&mut out, &row);
        let mut row = vec!["samples".to_string()];
        row.extend(
            LengthBucket::ALL
                .iter()
                .map(|&b| self.length(b).map_or(0, |s| s.samples).to_string()),
        );
        table_row(&mut out, &row);
        if let Some(paper) = &paper {
            for m in paper.methods.iter().rev().filter(|m| m.by_length.is_some()) {
                let mut row = vec![paper_row(&m.method)];
                row.extend(LengthBucket::ALL.iter().map(|&b| reported(m.length(b))));
                table_row(&mut out, &row);
            }
            if paper.methods.iter().all(|m| m.by_length.is_none()) {
                out.push_str(
                    "\nThe paper reports PGM per command length on the validation split only.\n",
                );
            }
        }
        out
    }
}

/// A metric's value as every report prints it: two decimals, "n/a" when undefined.
pub fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.2}"))
}

/// A paper value: "–" when the paper does not report it.
fn reported(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |v| format!("{v:.2}"))
}

fn table_header(out: &mut String, cells: &[String]) {
    table_row(out, cells);
    let rule: Vec<String> = cells.iter().map(|_| "---".to_string()).collect();
    table_row(out, &rule);
}

fn table_row(out: &mut String, cells: &[String]) {
    let _ = writeln!(out, "| {} |", cells.join(" | "));
}
