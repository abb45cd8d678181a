//! A measured replay of the annotate view on a 10,000-sample project (docs/performance.md:
//! next / previous sample <= 50 ms with prefetch, <= 150 ms cold; <= 500 MB resident with
//! the project open). It drives the real app through egui_kittest, one frame at a time,
//! pressing N the way an annotator does, and reports medians from the frames' clock. The
//! GPU upload is not in it (no renderer here); the real-window figure is in docs/performance.md.
//!
//! `cargo bench --bench app_replay` (`REGSEG_REPLAY_DIR=DIR` keeps the project in DIR/p).

use std::time::{Duration, Instant};

use egui_kittest::Harness;
use regseg_app::RegsegApp;
use regseg_core::project::{Project, Role};
use regseg_core::sample::{Sample, Split};

mod common;

const SAMPLES: usize = 10_000;
const IMAGES: usize = 40;
const STEPS: usize = 60;

/// A photo-sized JPEG with enough texture to compress like a street scene (~300 kB).
fn image(seed: u32) -> image::RgbImage {
    image::RgbImage::from_fn(1600, 900, |x, y| {
        let n = (x.wrapping_mul(374_761_393) ^ y.wrapping_mul(668_265_263) ^ seed)
            .wrapping_mul(1_274_126_177);
        let road = if y > 450 { 90 } else { 160 };
        let v = road + (n >> 28) as u8;
        image::Rgb([
            v,
            v.wrapping_add((x / 50) as u8),
            v.wrapping_sub((y / 60) as u8),
        ])
    })
}

fn project(dir: &std::path::Path) -> Project {
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    for i in 0..IMAGES {
        image(i as u32)
            .save(images.join(format!("img_train_{i}.jpg")))
            .unwrap();
    }
    let samples: Vec<Sample> = (0..SAMPLES)
        .map(|i| {
            let image = format!("img_train_{}.jpg", i % IMAGES);
            common::sample(i, Split::Train, image, &common::COMMANDS[..1])
        })
        .collect();
    let images_dir = images.display().to_string();
    let file = common::project_file("replay", &[("ann", &[Role::Annotator])], &images_dir);
    Project::create(&dir.join("p"), file, &samples).unwrap()
}

/// Frames until the sample after `from` is on the canvas; the time it took.
fn next(harness: &mut Harness<'_, RegsegApp>, from: &str) -> Duration {
    let start = Instant::now();
    harness.key_press(egui::Key::N);
    loop {
        harness.step();
        if harness.state().editing_token().is_some_and(|t| t != from) {
            return start.elapsed();
        }
        std::thread::sleep(Duration::from_micros(500));
    }
}

fn resident_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn median(mut v: Vec<Duration>) -> (Duration, Duration) {
    v.sort();
    (v[v.len() / 2], v[v.len() * 95 / 100])
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs this too: keep it short then.
    let quick = !std::env::args().any(|a| a == "--bench");
    let steps = if quick { 3 } else { STEPS };
    // REGSEG_REPLAY_DIR keeps the generated project (to open it in a real window after).
    let dir = tempfile::tempdir().unwrap();
    let base = std::env::var_os("REGSEG_REPLAY_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| dir.path().to_path_buf());
    let project = project(&base);
    let opened = Instant::now();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1440.0, 900.0))
        .build_eframe(|cc| RegsegApp::new(&cc.egui_ctx, project, "ann".into()));
    while harness.state().editing_token().is_none() {
        harness.step();
        std::thread::sleep(Duration::from_micros(500));
    }
    let first = opened.elapsed();

    // The annotator looks at each sample for a moment (prefetch has time to work).
    let mut warm = Vec::new();
    for _ in 0..steps {
        let from = harness.state().editing_token().unwrap().to_string();
        std::thread::sleep(Duration::from_millis(150));
        harness.step();
        warm.push(next(&mut harness, &from));
    }
    // Holding N: no time for prefetch to get ahead.
    let mut cold = Vec::new();
    for _ in 0..steps {
        let from = harness.state().editing_token().unwrap().to_string();
        cold.push(next(&mut harness, &from));
    }
    // A frame with nothing to do: the harness's own cost (layout, accessibility tree).
    let mut idle = Vec::new();
    for _ in 0..steps {
        let t = Instant::now();
        harness.step();
        idle.push(t.elapsed());
    }
    let (idle_med, _) = median(idle);
    let (warm_med, warm_p95) = median(warm);
    let (cold_med, cold_p95) = median(cold);
    println!("app replay, {SAMPLES} samples, 1600 x 900 JPEGs, {steps} steps each:");
    println!(
        "  open -> first image shown: {:.1} ms",
        first.as_secs_f64() * 1e3
    );
    println!(
        "  next sample, prefetched:   median {:.1} ms, p95 {:.1} ms (budget 50 ms)",
        warm_med.as_secs_f64() * 1e3,
        warm_p95.as_secs_f64() * 1e3
    );
    println!(
        "  next sample, held N:       median {:.1} ms, p95 {:.1} ms (budget 150 ms)",
        cold_med.as_secs_f64() * 1e3,
        cold_p95.as_secs_f64() * 1e3
    );
    println!(
        "  an idle frame (layout + kittest's accessibility tree): median {:.1} ms",
        idle_med.as_secs_f64() * 1e3
    );
    println!(
        "  resident memory: {} MiB now, {} MiB peak (budget 500 MB)",
        resident_kib("VmRSS:") / 1024,
        resident_kib("VmHWM:") / 1024
    );
}
