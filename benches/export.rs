//! Export of 10,000 accepted 1600 x 900 samples (budget: 20 s on 2 cores, RNR layout +
//! RefCOCO JSON + RLE), `--images none`: what is timed is the whole `core::export::export`
//! call (selection, every mask read and hash-checked, RNR mask files, RLE of every mask,
//! the JSON files, the manifest, `syncfs`, the swap into place) into a fresh folder each
//! time; images are left out so the figure is the export's own work, not a copy of 10,000
//! JPEGs.
//!
//! The project is generated here: 8,000 train, 1,000 val and 1,000 Test-RegSeg samples,
//! each with its own road-like mask (a road narrowing to a vanishing point that moves per
//! sample, a car-shaped hole, a side lane on some), all accepted. The masks and the
//! maintainer's log are written directly (the same bytes the store and the log writer
//! produce), which is much faster than 20,000 fsync'd writes.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use rayon::prelude::*;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_png::encode_png;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Member, Project, ProjectFile, Role};
use regseg_core::sample::{Box2d, Proposal, Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::event::{EVENT_VERSION, GENESIS};
use regseg_workflow::export::{self, ExportOptions, Format, ImageMode, Progress};
use regseg_workflow::{Event, EventKind, Source, Workflow};

const SAMPLES: usize = 10_000;
/// Under `cargo test --all-targets` (no `--bench`) criterion runs each bench once, in a
/// debug build: a small project keeps that a quick smoke test of the same code.
const SMOKE_SAMPLES: usize = 200;

fn sample_count() -> usize {
    if std::env::args().any(|a| a == "--bench") {
        SAMPLES
    } else {
        SMOKE_SAMPLES
    }
}
const W: u32 = 1600;
const H: u32 = 900;

fn split_of(i: usize) -> Split {
    match i % 10 {
        0..=7 => Split::Train,
        8 => Split::Val,
        _ => Split::RegsegTest,
    }
}

fn samples(n: usize) -> Vec<Sample> {
    let commands = [
        "park behind the red van on the right",
        "follow the white car in the left lane",
        "turn right at the intersection after the bus",
        "switch to the left lane behind the silver truck",
        "slow down, the pedestrian is crossing",
        "keep going straight past the parked cars",
    ];
    let mut per_split: BTreeMap<Split, u32> = BTreeMap::new();
    (0..n)
        .map(|i| {
            let split = split_of(i);
            let idx = per_split.entry(split).or_default();
            let rnr_index = *idx;
            *idx += 1;
            let token = match split {
                Split::RegsegTest => format!("regseg_test_{rnr_index}"),
                _ => format!("{:032x}", i as u128 * 0x9e37_79b9_7f4a_7c15),
            };
            let image = match split {
                Split::RegsegTest => format!("img_test_{rnr_index}.jpg"),
                _ => format!("img_{split}_{rnr_index}.jpg"),
            };
            Sample {
                image_size: Some([W, H]),
                box2d: Some(Box2d {
                    x: 600.0 + (i % 300) as f64,
                    y: 420.0,
                    w: 80.0,
                    h: 60.0,
                }),
                object_class: Some("vehicle.car".into()),
                rnr_index: Some(rnr_index),
                proposals: (0..8)
                    .map(|k| Proposal {
                        bbox: Box2d {
                            x: 100.0 * k as f64,
                            y: 400.0,
                            w: 90.0,
                            h: 70.0,
                        },
                        score: 0.9 - 0.1 * k as f64,
                    })
                    .collect(),
                ..Sample::new(token, split, image, commands[i % commands.len()])
            }
        })
        .collect()
}

/// Sample `i`'s navigable region: a road from the bottom edge to a vanishing point that
/// moves with `i`, minus a car, plus a side lane on every third sample.
fn road(i: usize) -> Mask {
    let mut m = Mask::new(W, H);
    let horizon = 430 + (i % 60) as u32;
    let vx = 500.0 + (i * 37 % 600) as f64;
    let (left, right) = (150.0 + (i % 90) as f64, 1450.0 - (i % 110) as f64);
    let car = (vx as u32 + 40, horizon + 120 + (i % 50) as u32);
    for y in horizon..H {
        let t = (y - horizon) as f64 / (H - horizon) as f64;
        let x0 = (vx + (left - vx) * t).max(0.0) as u32;
        let x1 = (vx + (right - vx) * t).min(W as f64) as u32;
        if x1 > x0 {
            m.fill_span(y, x0, x1, true);
        }
        if (car.1..car.1 + 70).contains(&y) {
            m.fill_span(y, car.0.min(W - 1), (car.0 + 110).min(W), false);
        }
        if i.is_multiple_of(3) && y > horizon + 80 {
            let lane = (x1 + 20).min(W);
            m.fill_span(y, lane, (lane + 60 + (y - horizon) / 4).min(W), true);
        }
    }
    m.take_dirty();
    m
}

fn build(root: &Path, n: usize) -> Project {
    let file = ProjectFile {
        created: "2026-12-13T00:00:00Z".into(),
        ..ProjectFile::new(
            "bench-export",
            vec![Member::new("boss", &[Role::Annotator, Role::Maintainer])],
        )
    };
    let samples = samples(n);
    let project = Project::create(root, file, &samples).expect("create");
    let masks_dir = project.masks().dir().to_path_buf();
    let hashes: Vec<String> = (0..n)
        .into_par_iter()
        .map(|i| {
            let png = encode_png(&road(i));
            let hash = sha256_hex(&png);
            fs::write(masks_dir.join(format!("{hash}.png")), &png).expect("write mask");
            hash
        })
        .collect();
    let mut log = Vec::new();
    let mut prev = GENESIS.to_string();
    for (i, (s, hash)) in samples.iter().zip(&hashes).enumerate() {
        let event = Event {
            v: EVENT_VERSION,
            user: "boss".into(),
            seq: i as u64 + 1,
            clock: i as u64 + 1,
            time: "2026-12-13T08:00:00.000Z".into(),
            prev: prev.clone(),
            kind: EventKind::Submit {
                sample: s.token.clone(),
                revision: 1,
                mask: hash.clone(),
                category: if i % 17 == 0 {
                    Category::Other
                } else {
                    s.suggested_category
                },
                source: Source::Manual,
                time_spent: 40.0,
                pre_accepted: true,
                reply: String::new(),
            },
        };
        let line = serde_json::to_vec(&event).expect("serialise");
        prev = sha256_hex(&line);
        log.extend_from_slice(&line);
        log.push(b'\n');
    }
    fs::write(project.events_dir().join("boss.jsonl"), log).expect("write log");
    project
}

fn bench_export(c: &mut Criterion) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let started = Instant::now();
    let n = sample_count();
    let project = build(&tmp.path().join("project"), n);
    let wf = Workflow::open(&project, None).expect("workflow");
    let accepted = project
        .samples()
        .iter()
        .filter(|s| wf.state().state_of(&s.token) == SampleState::Accepted)
        .count();
    assert_eq!(accepted, n, "every sample is accepted");
    eprintln!(
        "export bench: generated {n} accepted samples in {:.1} s",
        started.elapsed().as_secs_f64()
    );

    let mut group = c.benchmark_group("export_10k_accepted_1600x900");
    // One export is seconds: ten samples of as few iterations as fit, no long warm-up.
    group.sample_size(10);
    group.sampling_mode(SamplingMode::Flat);
    group.warm_up_time(Duration::from_millis(1));
    group.measurement_time(Duration::from_secs(20));
    let cases: [(&str, &[Format]); 3] = [
        ("rnr+refcoco_images_none", &[Format::Rnr, Format::Refcoco]),
        ("rnr_images_none", &[Format::Rnr]),
        ("refcoco_images_none", &[Format::Refcoco]),
    ];
    for (name, formats) in cases {
        let mut opts = ExportOptions::new(formats.iter().copied());
        opts.images = ImageMode::None;
        let mut run = 0;
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    run += 1;
                    let out = tmp.path().join(format!("out-{run}"));
                    let t = Instant::now();
                    let report = export::export(
                        &project,
                        &wf,
                        &out,
                        &opts,
                        &Progress::new(),
                        &AtomicBool::new(false),
                    )
                    .expect("export");
                    total += t.elapsed();
                    assert_eq!(report.counts.samples, n);
                    fs::remove_dir_all(&out).expect("remove export");
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_export);
criterion_main!(benches);
