//! Mask codec benchmarks at the real size, 1600 x 900 (budget: docs/performance.md).
//!
//! Two masks: a road-like region (a trapezoid over ~30% of the image with ragged edges
//! and a few specks, what annotators produce) and uniform random noise (the worst case
//! for run-length coding). Both are also written to `target/bench-masks/` with our RLE
//! strings, so `benches/rle_pycocotools_bench.py` can time pycocotools on the very same
//! masks, check that it produces the same strings, and print the ratio.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_core::mask::Mask;
use regseg_core::{mask_png, rle};

const W: u32 = 1600;
const H: u32 = 900;

mod common;
use common::Rng;

/// The road ahead: rows 450..900 filled between two converging edges that wobble by a
/// few pixels, plus specks along the edges like a brush leaves.
fn road_mask() -> Mask {
    let mut rng = Rng::new(1);
    let mut m = Mask::new(W, H);
    for y in 450..H {
        let t = (y - 450) as f64 / (H - 450) as f64;
        let left = 650.0 * (1.0 - t) + rng.below(5) as f64;
        let right = 950.0 + 650.0 * t - rng.below(5) as f64;
        m.fill_span(y, left as u32, right as u32, true);
        for _ in 0..3 {
            let x = left as u32 + rng.below(40) as u32;
            m.set(x.saturating_sub(20), y, rng.below(2) == 0);
            let x = right as u32 + rng.below(40) as u32;
            m.set(x.saturating_sub(20), y, rng.below(2) == 0);
        }
    }
    m.take_dirty();
    m
}

fn noise_mask() -> Mask {
    let mut rng = Rng::new(2);
    let bytes: Vec<u8> = (0..W * H).map(|_| (rng.next_u64() >> 63) as u8).collect();
    Mask::from_vec(W, H, bytes).expect("W * H bytes")
}

/// Writes `<name>.u8` (row-major 0/1 bytes) and `<name>.json` (size and our RLE string).
fn export(name: &str, mask: &Mask) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-masks");
    let meta = serde_json::json!({
        "height": mask.height(),
        "width": mask.width(),
        "counts": rle::encode(mask).to_string_counts(),
    });
    let written = std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(dir.join(format!("{name}.u8")), mask.as_bytes()))
        .and_then(|()| std::fs::write(dir.join(format!("{name}.json")), meta.to_string()));
    if let Err(e) = written {
        eprintln!("could not write {}: {e}", dir.display());
    }
}

fn codecs(c: &mut Criterion) {
    for (name, mask) in [("road", road_mask()), ("noise", noise_mask())] {
        export(name, &mask);
        let png = mask_png::encode_png(&mask);
        let rle = rle::encode(&mask);
        let counts = rle.to_string_counts();
        eprintln!(
            "{name}: {:.1}% foreground, PNG {} bytes, {} runs, RLE string {} bytes",
            100.0 * mask.count_foreground() as f64 / (W * H) as f64,
            png.len(),
            rle.counts.len(),
            counts.len()
        );
        let mut g = c.benchmark_group(name);
        g.bench_function("png_encode", |b| {
            b.iter(|| mask_png::encode_png(black_box(&mask)))
        });
        g.bench_function("png_decode", |b| {
            b.iter(|| mask_png::decode_png(black_box(&png)))
        });
        g.bench_function("rle_encode", |b| b.iter(|| rle::encode(black_box(&mask))));
        // What pycocotools' `mask.encode` does: runs, then the string form.
        g.bench_function("rle_encode_to_string", |b| {
            b.iter(|| rle::encode(black_box(&mask)).to_string_counts())
        });
        g.bench_function("rle_to_string", |b| {
            b.iter(|| black_box(&rle).to_string_counts())
        });
        g.bench_function("rle_from_string", |b| {
            b.iter(|| rle::Rle::from_string_counts(H, W, black_box(&counts)))
        });
        g.bench_function("rle_decode", |b| b.iter(|| rle::decode(black_box(&rle))));
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3));
    targets = codecs
}
criterion_main!(benches);
