//! The full evaluation metrics over a validation-sized set (budget: docs/performance.md:
//! 1,663 predictions at 448 x 448, PGM, Recall@k for the paper's seven k, overall IoU,
//! centre baseline, breakdowns by category and length: <= 0.5 s).
//!
//! Setup generates 1,663 distinct predictions, all kept in memory (1.3 GB of f32 maps and
//! 0.33 GB of masks, far beyond the caches, so the timing includes reading them from
//! memory): road-like ground-truth masks (the road ahead from a horizon row, a lane band,
//! or a small kerb-side parking patch) and smooth probability blobs with a little noise,
//! centred on the mask for about two thirds of the samples (hits, where Recall@k must count
//! the full map) and elsewhere for the rest. Timed: `Evaluator::add_batch` over all of
//! them (rayon, both cores) plus `finish`; also one core, and with two IoU thresholds.
//!
//! It also writes the first 64 predictions to `target/bench-metrics/` as `.npy` (with the
//! categories, commands and our report over 1,663 samples cycling through those 64), so
//! `benches/metrics_reference.py` can compute the same metrics the straightforward numpy
//! way, check that they agree, and time itself for the ratio.
//!
//! Run without `--bench` (as `cargo test --all-targets` does) it evaluates 16 predictions.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rayon::prelude::*;
use regseg_core::category::Category;
use regseg_core::metrics::{
    DEFAULT_KS, EvalReport, Evaluator, IouCounts, SampleInput, SampleMetrics, recall,
};

const SIZE: usize = 448;
const SAMPLES: usize = 1663;
const EXPORTED: usize = 64;

const COMMANDS: [&str; 6] = [
    "park behind the white van",
    "follow the yellow car in the left lane",
    "turn left at the next intersection after the bus stop on the right side",
    "keep going straight in this lane",
    "slow down, there is a cyclist ahead of us and he looks like he is about to turn into our lane so be careful",
    "switch to the middle lane behind the black car",
];

mod common;
use common::{Rng, uniform};

struct Prediction {
    prob: Vec<f32>,
    gt: Vec<u8>,
    category: Category,
    command: &'static str,
}

/// One prediction: a mask of one of three shapes and a probability blob.
fn prediction(i: usize) -> Prediction {
    let mut rng = Rng::new(0x5eed_0000 + i as u64);
    let s = SIZE as f32;
    let mut gt = vec![0u8; SIZE * SIZE];
    // (x0, x1) span of the mask on row y, if any.
    let shape = i % 3;
    let horizon = uniform(&mut rng, 0.45, 0.6) * s;
    let (a, b) = (
        uniform(&mut rng, 0.0, 0.3) * s,
        uniform(&mut rng, 0.7, 1.0) * s,
    );
    let (px, py, pw, ph) = (
        uniform(&mut rng, 0.05, 0.8) * s,
        uniform(&mut rng, 0.55, 0.8) * s,
        uniform(&mut rng, 0.05, 0.15) * s,
        uniform(&mut rng, 0.04, 0.1) * s,
    );
    let span = |y: f32| -> Option<(f32, f32)> {
        match shape {
            // The road ahead: widening from a point near the horizon to the bottom.
            0 if y >= horizon => {
                let t = (y - horizon) / (s - horizon);
                Some((
                    s * 0.5 - (s * 0.5 - a) * t - 4.0,
                    s * 0.5 + (b - s * 0.5) * t + 4.0,
                ))
            }
            // A lane band: a thinner strip, off centre.
            1 if y >= horizon => {
                let t = (y - horizon) / (s - horizon);
                let c = s * 0.5 + (a - s * 0.25) * t;
                Some((c - 6.0 - 0.15 * s * t, c + 6.0 + 0.15 * s * t))
            }
            // A parking patch.
            2 if y >= py && y < py + ph => Some((px, px + pw)),
            _ => None,
        }
    };
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0u64);
    for y in 0..SIZE {
        if let Some((x0, x1)) = span(y as f32) {
            let wobble = (rng.next_u64() % 3) as f32;
            let x0 = (x0 + wobble).clamp(0.0, s) as usize;
            let x1 = (x1 - wobble).clamp(0.0, s) as usize;
            for x in x0..x1 {
                gt[y * SIZE + x] = 1;
                sx += x as f64;
                sy += y as f64;
                n += 1;
            }
        }
    }
    // The blob: on the mask's centroid two times in three, anywhere otherwise.
    let on_target = n > 0 && !rng.next_u64().is_multiple_of(3);
    let (cx, cy) = if on_target {
        (
            (sx / n as f64) as f32 + uniform(&mut rng, -10.0, 10.0),
            (sy / n as f64) as f32 + uniform(&mut rng, -10.0, 10.0),
        )
    } else {
        (uniform(&mut rng, 0.0, s), uniform(&mut rng, 0.3, 1.0) * s)
    };
    let (rx, ry) = (uniform(&mut rng, 20.0, 90.0), uniform(&mut rng, 10.0, 50.0));
    let peak = uniform(&mut rng, 1.0, 4.0);
    let mut prob = vec![0f32; SIZE * SIZE];
    let mut noise = Rng::new(rng.next_u64());
    for y in 0..SIZE {
        for x in 0..SIZE {
            let dx = (x as f32 - cx) / rx;
            let dy = (y as f32 - cy) / ry;
            let logit = peak - 6.0 * (dx * dx + dy * dy) + uniform(&mut noise, -0.3, 0.3);
            prob[y * SIZE + x] = 1.0 / (1.0 + (-logit).exp());
        }
    }
    Prediction {
        prob,
        gt,
        category: Category::ALL[i % 7],
        command: COMMANDS[i % COMMANDS.len()],
    }
}

fn inputs(set: &[Prediction], n: usize) -> Vec<SampleInput<'_>> {
    (0..n)
        .map(|i| {
            let p = &set[i % set.len()];
            SampleInput {
                prob: &p.prob,
                gt: &p.gt,
                width: SIZE,
                height: SIZE,
                category: p.category,
                command: p.command,
            }
        })
        .collect()
}

fn write_npy(path: &Path, descr: &str, shape: &[usize], data: &[u8]) -> std::io::Result<()> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({},), }}",
        dims.join(", ")
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    std::fs::write(path, out)
}

/// The first predictions, and our report over SAMPLES of them taken cyclically, for the
/// Python peer.
fn export(set: &[Prediction]) -> std::io::Result<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-metrics");
    std::fs::create_dir_all(&dir)?;
    let set = &set[..EXPORTED.min(set.len())];
    let probs: Vec<u8> = set
        .iter()
        .flat_map(|p| p.prob.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    let gts: Vec<u8> = set.iter().flat_map(|p| p.gt.iter().copied()).collect();
    write_npy(
        &dir.join("probs.npy"),
        "<f4",
        &[set.len(), SIZE, SIZE],
        &probs,
    )?;
    write_npy(&dir.join("gts.npy"), "|u1", &[set.len(), SIZE, SIZE], &gts)?;
    let mut e = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.1]);
    e.add_batch(&inputs(set, SAMPLES)).expect("sizes match");
    #[derive(serde::Serialize)]
    struct Meta {
        samples: usize,
        categories: Vec<&'static str>,
        commands: Vec<&'static str>,
        report: EvalReport,
    }
    let meta = Meta {
        samples: SAMPLES,
        categories: set.iter().map(|p| p.category.id()).collect(),
        commands: set.iter().map(|p| p.command).collect(),
        report: e.finish(),
    };
    std::fs::write(dir.join("meta.json"), serde_json::to_string_pretty(&meta)?)?;
    Ok(dir)
}

fn metrics(c: &mut Criterion) {
    let benching = std::env::args().any(|a| a == "--bench");
    // Without --bench (a debug build under `cargo test`), a smoke run on a few samples.
    let (distinct, samples) = if benching {
        (SAMPLES, SAMPLES)
    } else {
        (16, 16)
    };
    let set: Vec<Prediction> = (0..distinct).into_par_iter().map(prediction).collect();
    if benching {
        match export(&set) {
            Ok(dir) => eprintln!("wrote {EXPORTED} predictions to {}", dir.display()),
            Err(e) => eprintln!("could not write target/bench-metrics: {e}"),
        }
    }
    let batch = inputs(&set, samples);
    let report = {
        let mut e = Evaluator::default();
        e.add_batch(&batch).unwrap();
        e.finish()
    };
    let fg: usize = set
        .iter()
        .map(|p| p.gt.iter().filter(|&&g| g != 0).count())
        .sum();
    eprintln!(
        "{samples} predictions ({distinct} distinct), {:.1}% foreground: PGM {:.2}, \
         Recall@1000 {:.2}, IoU {:.2}, centre {:.2}",
        100.0 * fg as f64 / (distinct * SIZE * SIZE) as f64,
        report.overall.pgm.unwrap_or(f64::NAN),
        report.overall.recall_at(1000).unwrap_or(f64::NAN),
        report.overall.iou[0].percent.unwrap_or(f64::NAN),
        report.overall.centre_pgm.unwrap_or(f64::NAN),
    );

    let mut g = c.benchmark_group("metrics");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("eval_1663_448x448_rayon", |b| {
        b.iter(|| {
            let mut e = Evaluator::default();
            e.add_batch(black_box(&batch)).unwrap();
            e.finish()
        })
    });
    // The floor: reading every map and mask once, summing their bits (memory bandwidth).
    g.bench_function("read_only_1663_448x448_rayon", |b| {
        b.iter(|| {
            black_box(&batch)
                .par_iter()
                .map(|s| {
                    let p = s.prob.iter().fold(0u32, |a, v| a.wrapping_add(v.to_bits()));
                    let g = s.gt.iter().fold(0u32, |a, &v| a.wrapping_add(v as u32));
                    p.wrapping_add(g)
                })
                .reduce(|| 0, u32::wrapping_add)
        })
    });
    g.bench_function("eval_1663_448x448_two_thresholds_rayon", |b| {
        b.iter(|| {
            let mut e = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.1]);
            e.add_batch(black_box(&batch)).unwrap();
            e.finish()
        })
    });
    // The Python peer's inputs: the first 64 predictions, cycled (they fit in the cache),
    // with its two thresholds.
    let cycled = inputs(&set[..EXPORTED.min(set.len())], samples);
    g.bench_function("eval_1663_cycling_64_two_thresholds_rayon", |b| {
        b.iter(|| {
            let mut e = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.1]);
            e.add_batch(black_box(&cycled)).unwrap();
            e.finish()
        })
    });
    g.bench_function("eval_1663_cycling_64_two_thresholds_one_core", |b| {
        b.iter(|| {
            let mut e = Evaluator::with_thresholds(&DEFAULT_KS, &[0.5, 0.1]);
            for s in black_box(&cycled) {
                e.add(s.prob, s.gt, s.width, s.height, s.category, s.command)
                    .unwrap();
            }
            e.finish()
        })
    });
    g.bench_function("eval_1663_448x448_one_core", |b| {
        b.iter(|| {
            let mut e = Evaluator::default();
            for s in black_box(&batch) {
                e.add(s.prob, s.gt, s.width, s.height, s.category, s.command)
                    .unwrap();
            }
            e.finish()
        })
    });
    g.finish();

    // One prediction (in cache): what each pass costs.
    let p = &set[0];
    let mut g = c.benchmark_group("metrics_one_448x448");
    g.bench_function("sample_metrics", |b| {
        b.iter(|| {
            SampleMetrics::compute(
                black_box(&p.prob),
                black_box(&p.gt),
                SIZE,
                SIZE,
                1000,
                &[0.5],
            )
        })
    });
    g.bench_function("sample_metrics_two_thresholds", |b| {
        b.iter(|| {
            SampleMetrics::compute(
                black_box(&p.prob),
                black_box(&p.gt),
                SIZE,
                SIZE,
                1000,
                &[0.5, 0.1],
            )
        })
    });
    g.bench_function("iou_counts", |b| {
        b.iter(|| IouCounts::of(black_box(&p.prob), black_box(&p.gt), 0.5))
    });
    let best = recall::best_gt_pixel(&p.prob, &p.gt).unwrap_or(0);
    g.bench_function("rank_of_uncapped", |b| {
        b.iter(|| recall::rank_of(black_box(&p.prob), best, usize::MAX))
    });
    g.bench_function("best_gt_pixel_plain", |b| {
        b.iter(|| recall::best_gt_pixel(black_box(&p.prob), black_box(&p.gt)))
    });
    g.finish();
}

criterion_group!(benches, metrics);
criterion_main!(benches);
