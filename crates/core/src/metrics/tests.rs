//! The evaluator end to end on hand-built maps.

use super::order::top_k_indices;
use super::pointing::pointing_hit;
use super::*;
use crate::category::Category;
use crate::length_bucket::LengthBucket;
use crate::rng::Rng;

const SHORT: &str = "park here";
const MEDIUM: &str = "turn left at the next corner after the white van please";
const LONG: &str = "w w w w w w w w w w w w w w w w w w w w w w";

fn map(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Vec<f32> {
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect()
}

fn mask(w: usize, h: usize, f: impl Fn(usize, usize) -> bool) -> Vec<u8> {
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y) as u8)
        .collect()
}

fn assert_close(got: Option<f64>, want: f64) {
    let got = got.expect("a value");
    assert!((got - want).abs() < 1e-9, "{got} != {want}");
}

#[test]
fn ties_take_the_first_maximum_in_row_major_order() {
    // 4 x 3; the maximum 0.9 at (x 3, y 0) and (x 0, y 1): row-major, (3, 0) is first.
    let prob = map(4, 3, |x, y| {
        if (x, y) == (3, 0) || (x, y) == (0, 1) {
            0.9
        } else {
            0.1
        }
    });
    let mut e = Evaluator::default();
    e.add(
        &prob,
        &mask(4, 3, |x, y| (x, y) == (3, 0)),
        4,
        3,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    e.add(
        &prob,
        &mask(4, 3, |x, y| (x, y) == (0, 1)),
        4,
        3,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    let r = e.finish();
    assert_eq!(r.overall.pgm_hits, 1);
    assert_eq!(r.overall.pgm, Some(50.0));
    // The second sample's pixel is second in the order: a hit from k = 5 on.
    assert_eq!(r.overall.recall_at(5), Some(100.0));
}

#[test]
fn empty_ground_truth_misses_everything_and_adds_its_prediction_to_the_union() {
    let prob = map(10, 10, |x, _| if x < 5 { 0.8 } else { 0.2 });
    let mut e = Evaluator::default();
    e.add(&prob, &[0u8; 100], 10, 10, Category::Other, SHORT)
        .unwrap();
    let r = e.report();
    assert_eq!(r.overall.empty_gt, 1);
    assert_eq!(r.overall.pgm, Some(0.0));
    assert!(r.overall.recall.iter().all(|s| s.hits == 0));
    assert_eq!(
        (r.overall.iou[0].intersection, r.overall.iou[0].union),
        (0, 50)
    );
    assert_eq!(r.overall.iou[0].percent, Some(0.0));
    // A second, perfect sample: IoU = 20 / (50 + 20).
    let gt = mask(10, 10, |x, y| x < 5 && y < 4);
    let prob2 = map(10, 10, |x, y| if x < 5 && y < 4 { 0.9 } else { 0.0 });
    e.add(&prob2, &gt, 10, 10, Category::Other, SHORT).unwrap();
    let r = e.finish();
    assert_eq!(r.overall.pgm, Some(50.0));
    assert_close(r.overall.iou[0].percent, 100.0 * 20.0 / 70.0);
}

#[test]
fn all_zero_map_points_at_the_first_pixel_and_predicts_nothing() {
    let prob = vec![0.0f32; 6 * 4];
    let mut e = Evaluator::new(&[1, 3, 100], 0.5);
    e.add(
        &prob,
        &mask(6, 4, |x, y| x == 0 && y == 0),
        6,
        4,
        Category::Follow,
        SHORT,
    )
    .unwrap();
    // Pixel 0 is first of the all-equal order; pixel (2, 0) is third.
    e.add(
        &prob,
        &mask(6, 4, |x, y| x == 2 && y == 0),
        6,
        4,
        Category::Follow,
        SHORT,
    )
    .unwrap();
    e.add(
        &prob,
        &mask(6, 4, |_, y| y == 3),
        6,
        4,
        Category::Follow,
        SHORT,
    )
    .unwrap();
    let r = e.finish();
    assert_eq!(r.overall.pgm_hits, 1);
    assert_eq!(
        r.overall.recall.iter().map(|s| s.hits).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    // Nothing predicted: union = ground truth only, intersection 0.
    assert_eq!(
        (r.overall.iou[0].intersection, r.overall.iou[0].union),
        (0, 1 + 1 + 6)
    );
}

#[test]
fn k_larger_than_the_image_takes_every_pixel() {
    let prob = map(5, 5, |x, y| (x + 5 * y) as f32 / 25.0);
    let mut e = Evaluator::new(&[1, 24, 25, 26, 1000], 0.5);
    // The worst pixel (0, 0) is the only foreground one: rank 24.
    e.add(
        &prob,
        &mask(5, 5, |x, y| x == 0 && y == 0),
        5,
        5,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    let r = e.finish();
    let hits: Vec<u64> = r.overall.recall.iter().map(|s| s.hits).collect();
    assert_eq!(hits, vec![0, 0, 1, 1, 1]);
    assert_eq!(top_k_indices(&prob, 1000).len(), 25);
}

#[test]
fn recall_is_monotone_in_k_and_recall_at_1_is_pgm() {
    let (w, h) = (64, 48);
    let mut rng = Rng::new(11);
    let mut e = Evaluator::default();
    let mut pgm_direct = 0u64;
    for i in 0..60 {
        let levels = 1 + rng.next_u64() % 20;
        let prob: Vec<f32> = (0..w * h)
            .map(|_| (rng.next_u64() % levels) as f32 / levels as f32)
            .collect();
        let (cx, cy) = (
            (rng.next_u64() % w as u64) as usize,
            (rng.next_u64() % h as u64) as usize,
        );
        let r = (rng.next_u64() % 12) as usize;
        let gt = mask(w, h, |x, y| x.abs_diff(cx) + y.abs_diff(cy) < r);
        pgm_direct += pointing_hit(&prob, &gt) as u64;
        let cat = Category::ALL[i % 7];
        e.add(&prob, &gt, w, h, cat, [SHORT, MEDIUM, LONG][i % 3])
            .unwrap();
    }
    let r = e.finish();
    assert_eq!(r.overall.pgm_hits, pgm_direct);
    assert_eq!(r.overall.recall[0].k, 1);
    assert_eq!(r.overall.recall[0].hits, r.overall.pgm_hits);
    let hits: Vec<u64> = r.overall.recall.iter().map(|s| s.hits).collect();
    assert!(hits.windows(2).all(|p| p[0] <= p[1]), "{hits:?}");
    for group in r
        .by_category
        .iter()
        .map(|c| &c.scores)
        .chain(r.by_length.iter().map(|l| &l.scores))
    {
        assert_eq!(group.recall[0].hits, group.pgm_hits);
        assert!(group.recall.windows(2).all(|p| p[0].hits <= p[1].hits));
    }
}

#[test]
fn iou_over_three_samples_by_hand() {
    let mut e = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.25]);
    // 2 x 2 each. Sample A: pred {0,1} (0.5 is not > 0.5 -> pixel 2 out), gt {1,2}.
    e.add(
        &[0.9, 0.6, 0.5, 0.0],
        &[0, 1, 1, 0],
        2,
        2,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    // Sample B: pred {3}, gt {2,3}.
    e.add(
        &[0.1, 0.2, 0.3, 0.7],
        &[0, 0, 1, 1],
        2,
        2,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    // Sample C: empty gt, pred {0}.
    e.add(
        &[0.8, 0.0, 0.0, 0.0],
        &[0, 0, 0, 0],
        2,
        2,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    let r = e.finish();
    // 0.5: inter 1 + 1 + 0, union 3 + 2 + 1.
    assert_eq!(
        (r.overall.iou[0].intersection, r.overall.iou[0].union),
        (2, 6)
    );
    assert_close(r.overall.iou[0].percent, 100.0 * 2.0 / 6.0);
    // 0.25: A pred {0,1,2}: inter 2, union 3; B pred {2,3}: 2, 2; C: 0, 1.
    assert_eq!(
        (r.overall.iou[1].intersection, r.overall.iou[1].union),
        (4, 6)
    );
    assert_eq!(r.thresholds, vec![0.5, 0.25]);
}

#[test]
fn threshold_edge_is_strict() {
    let mut e = Evaluator::new(&DEFAULT_KS, 0.5);
    e.add(&[0.5, 0.5], &[1, 1], 2, 1, Category::Turn, SHORT)
        .unwrap();
    let r = e.report();
    assert_eq!(
        (r.overall.iou[0].intersection, r.overall.iou[0].union),
        (0, 2)
    );
    let mut e = Evaluator::new(&DEFAULT_KS, 0.49999997);
    e.add(&[0.5, 0.5], &[1, 1], 2, 1, Category::Turn, SHORT)
        .unwrap();
    assert_eq!(e.finish().overall.iou[0].percent, Some(100.0));
}

#[test]
fn empty_union_overall_is_null() {
    let mut e = Evaluator::default();
    e.add(&[0.1, 0.2, 0.3], &[0, 0, 0], 3, 1, Category::Turn, SHORT)
        .unwrap();
    let r = e.finish();
    assert_eq!(r.overall.iou[0].percent, None);
    let json: serde_json::Value = serde_json::from_str(&r.to_json(None)).unwrap();
    assert!(json["overall"]["iou"][0]["percent"].is_null());
    assert!(json.get("paper").is_none());
    assert!(r.to_markdown(&ReportOptions::default()).contains("n/a"));
    // No samples at all: every score undefined, nothing panics.
    let r = Evaluator::default().finish();
    assert_eq!((r.overall.pgm, r.overall.centre_pgm), (None, None));
    assert!(
        r.to_markdown(&ReportOptions::default())
            .contains("0 samples")
    );
}

#[test]
fn nan_probabilities_rank_lowest_and_are_never_predicted() {
    let mut e = Evaluator::new(&[1, 2, 3], 0.5);
    // The NaN at pixel 0 is not the maximum; 0.3 at pixel 2 is.
    e.add(
        &[f32::NAN, 0.1, 0.3],
        &[0, 0, 1],
        3,
        1,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    // The gt pixel is NaN: it comes after both numbers (rank 2).
    e.add(
        &[0.7, f32::NAN, 0.0],
        &[0, 1, 0],
        3,
        1,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    // All NaN: the first pixel is the maximum.
    e.add(&[f32::NAN; 3], &[1, 0, 0], 3, 1, Category::Turn, SHORT)
        .unwrap();
    let r = e.finish();
    let hits: Vec<u64> = r.overall.recall.iter().map(|s| s.hits).collect();
    assert_eq!(hits, vec![2, 2, 3]);
    // Predicted: only the 0.7; gt {2}, {1}, {0}: inter 0, union 4.
    assert_eq!(
        (r.overall.iou[0].intersection, r.overall.iou[0].union),
        (0, 4)
    );
}

#[test]
fn breakdowns_count_every_sample_once() {
    let mut e = Evaluator::default();
    let gt = [1u8, 0, 0, 0];
    let hit = [0.9f32, 0.1, 0.1, 0.1];
    let miss = [0.1f32, 0.9, 0.1, 0.1];
    e.add(&hit, &gt, 2, 2, Category::StopPark, SHORT).unwrap();
    e.add(&miss, &gt, 2, 2, Category::StopPark, MEDIUM).unwrap();
    e.add(&hit, &gt, 2, 2, Category::ChangeLanes, LONG).unwrap();
    e.add(&hit, &gt, 2, 2, Category::Other, LONG).unwrap();
    let r = e.finish();
    assert_eq!(r.by_category.len(), 7);
    assert_eq!(
        r.by_category.iter().map(|c| c.scores.samples).sum::<u64>(),
        4
    );
    assert_eq!(r.by_length.iter().map(|c| c.scores.samples).sum::<u64>(), 4);
    let park = r.category(Category::StopPark).unwrap();
    assert_eq!((park.samples, park.pgm), (2, Some(50.0)));
    assert_eq!(r.category(Category::Follow).unwrap().pgm, None);
    assert_eq!(r.length(LengthBucket::Short).unwrap().pgm, Some(100.0));
    assert_eq!(r.length(LengthBucket::Medium).unwrap().pgm, Some(0.0));
    assert_eq!(r.length(LengthBucket::Long).unwrap().samples, 2);
    // Centre of 2 x 2 is (1, 1), not in this gt.
    assert_eq!(r.overall.centre_pgm, Some(0.0));
    let labels: Vec<&str> = r.by_category.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(
        labels[..6],
        [
            "Stop/Park",
            "Follow",
            "Turn",
            "Maintain Course",
            "Go Slow/Fast",
            "Change lanes"
        ]
    );
}

#[test]
fn centre_baseline_counts_masks_covering_the_centre() {
    let mut e = Evaluator::default();
    let prob = vec![0.0f32; 448 * 448];
    let centre = mask(448, 448, |x, y| (x, y) == (224, 224));
    let off = mask(448, 448, |x, y| (x, y) == (223, 224));
    e.add(&prob, &centre, 448, 448, Category::Turn, SHORT)
        .unwrap();
    e.add(&prob, &off, 448, 448, Category::Turn, SHORT).unwrap();
    let r = e.finish();
    assert_eq!(
        (r.overall.centre_hits, r.overall.centre_pgm),
        (1, Some(50.0))
    );
}

#[test]
fn wrong_sizes_are_errors_and_add_nothing() {
    let mut e = Evaluator::default();
    assert_eq!(
        e.add(&[0.0; 5], &[0; 6], 3, 2, Category::Turn, SHORT),
        Err(MetricsError::SizeMismatch {
            what: "probability map",
            len: 5,
            width: 3,
            height: 2
        })
    );
    assert!(matches!(
        e.add(&[0.0; 6], &[0; 5], 3, 2, Category::Turn, SHORT),
        Err(MetricsError::SizeMismatch {
            what: "ground-truth mask",
            ..
        })
    ));
    assert!(matches!(
        e.add(&[], &[], 0, 7, Category::Turn, SHORT),
        Err(MetricsError::EmptyImage { .. })
    ));
    let good = [0.5f32; 6];
    let gt = [1u8; 6];
    let batch = [
        SampleInput {
            prob: &good,
            gt: &gt,
            width: 3,
            height: 2,
            category: Category::Turn,
            command: SHORT,
        },
        SampleInput {
            prob: &good[..5],
            gt: &gt,
            width: 3,
            height: 2,
            category: Category::Turn,
            command: SHORT,
        },
    ];
    assert!(e.add_batch(&batch).is_err());
    assert_eq!(e.samples(), 0);
}

#[test]
fn batch_and_merge_agree_with_one_at_a_time() {
    let (w, h) = (40, 30);
    let mut rng = Rng::new(5);
    let data: Vec<(Vec<f32>, Vec<u8>, Category, &str)> = (0..40)
        .map(|i| {
            let prob: Vec<f32> = (0..w * h)
                .map(|_| (rng.next_u64() % 1000) as f32 / 1000.0)
                .collect();
            let y0 = (rng.next_u64() % h as u64) as usize;
            (
                prob,
                mask(w, h, |_, y| y >= y0),
                Category::ALL[i % 7],
                [SHORT, MEDIUM, LONG][i % 3],
            )
        })
        .collect();
    let mut one = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.9]);
    for (p, g, c, cmd) in &data {
        one.add(p, g, w, h, *c, cmd).unwrap();
    }
    let batch: Vec<SampleInput> = data
        .iter()
        .map(|(p, g, c, cmd)| SampleInput {
            prob: p,
            gt: g,
            width: w,
            height: h,
            category: *c,
            command: cmd,
        })
        .collect();
    let mut par = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.9]);
    par.add_batch(&batch[..25]).unwrap();
    let mut rest = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.9]);
    rest.add_batch(&batch[25..]).unwrap();
    par.merge(&rest).unwrap();
    assert_eq!(par.report(), one.report());
    assert_eq!(
        par.merge(&Evaluator::default()),
        Err(MetricsError::Incompatible)
    );
}

#[test]
fn ks_are_sorted_and_deduplicated() {
    let e = Evaluator::new(&[10, 1, 5, 10], 0.5);
    assert_eq!(e.ks(), &[1, 5, 10]);
}

#[test]
fn report_json_round_trips_and_markdown_has_the_paper_tables() {
    let mut e = Evaluator::default();
    e.add(
        &[0.9, 0.1, 0.1, 0.1],
        &[1, 0, 0, 0],
        2,
        2,
        Category::Turn,
        SHORT,
    )
    .unwrap();
    let r = e.finish();
    let back: EvalReport = serde_json::from_str(&r.to_json(None)).unwrap();
    assert_eq!(back, r);
    let json: serde_json::Value = serde_json::from_str(&r.to_json(Some(PaperSplit::Test))).unwrap();
    assert_eq!(json["paper"]["centre_pgm"], 6.61);
    assert_eq!(json["by_category"][2]["category"], "turn");
    assert_eq!(json["by_category"][2]["pgm"], 100.0);

    let md = r.to_markdown(&ReportOptions {
        model: "TBM (ours)".into(),
        split: Some(PaperSplit::Test),
    });
    assert!(md.contains("| method | PGM | Recall@5 | Recall@10 | Recall@50 | Recall@100 | Recall@500 | Recall@1000 | Overall IoU (p > 0.5) |"), "{md}");
    assert!(md.contains("| TBM (ours) | 100.00 |"));
    assert!(
        md.contains(
            "| Paper TBM (test) | 76.60 | 77.00 | 78.20 | 79.60 | 81.80 | 86.60 | 90.20 | 30.61 |"
        ),
        "{md}"
    );
    assert!(md.contains("| method | Stop/Park | Follow | Turn | Maintain Course | Go Slow/Fast | Change lanes | Other |"));
    assert!(
        md.contains(
            "| Paper Baseline (test) | 62.83 | 72.91 | 74.19 | 50.00 | 76.31 | 68.74 | – |"
        ),
        "{md}"
    );
    assert!(md.contains("(paper, test: 6.61)"));
    assert!(md.contains("validation split only"));
    let md = r.to_markdown(&ReportOptions {
        model: "x".into(),
        split: Some(PaperSplit::Val),
    });
    assert!(
        md.contains("| Paper TBM (val) | 60.00 | 57.06 | 52.00 |"),
        "{md}"
    );
    assert!(md.contains("test split only"));
    let md = r.to_markdown(&ReportOptions::default());
    assert!(!md.contains("Paper"));
}
