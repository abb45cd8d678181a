//! Showing the next / previous sample, against docs/performance.md: <= 150 ms cold and
//! <= 50 ms with prefetch. Five 1600 x 900 JPEGs of camera-like content (smooth scene
//! plus sensor noise, a few hundred kB each, like Talk2Car's) are written to a temporary
//! folder first.
//!
//! - `cold_request_to_answer`: request -> answer with nothing cached (read + decode).
//! - `prefetched_request_to_answer`: the same once the image was prefetched (cache hit).
//! - `color_image_from_rgba_1600x900`: the `egui::ColorImage` the app builds from the
//!   answer before uploading it; the upload itself (GPU) is not measured here.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::thread;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_app::image_loader::{DEFAULT_CACHE_BYTES, ImageLoader, Loaded};

const W: u32 = 1600;
const H: u32 = 900;
const IMAGES: usize = 5;

mod common;
use common::Rng;

/// Sky, a road and its edges, blocky "buildings", plus per-pixel noise: noise is what
/// makes a real photo cost hundreds of kB as JPEG.
fn write_scene(path: &Path, seed: u64) {
    let mut rng = Rng::new(seed);
    let img = image::RgbImage::from_fn(W, H, |x, y| {
        let n = (rng.next_u64() % 45) as i32 - 22;
        let base: [i32; 3] = if y < H * 2 / 5 {
            let t = (y * 80 / H) as i32;
            [120 + t, 150 + t, 200 + t / 2]
        } else if (x / 97 + y / 61 + seed as u32).is_multiple_of(5) {
            [90, 60 + (x % 50) as i32, 40]
        } else {
            let centre = (x as i32 - W as i32 / 2).abs();
            let half = (y as i32 - H as i32 * 2 / 5) * 2;
            if centre < half {
                [85, 85, 90]
            } else {
                [70, 110, 60]
            }
        };
        image::Rgb(base.map(|c| (c + n).clamp(0, 255) as u8))
    });
    img.save(path).expect("writing a bench image");
}

fn scenes(dir: &Path) -> Vec<(String, PathBuf)> {
    (0..IMAGES)
        .map(|i| {
            let path = dir.join(format!("scene_{i}.jpg"));
            write_scene(&path, i as u64 + 1);
            (format!("s{i}"), path)
        })
        .collect()
}

/// Polls as the app's frames would (but without waiting for a frame) until the answer.
fn wait_answer(loader: &mut ImageLoader) -> Loaded {
    loop {
        if let Some(answer) = loader.poll().pop() {
            return answer;
        }
        thread::yield_now();
    }
}

fn next_sample(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let items = scenes(dir.path());
    let sizes: Vec<u64> = items
        .iter()
        .map(|(_, p)| std::fs::metadata(p).map(|m| m.len() / 1024).unwrap_or(0))
        .collect();
    eprintln!("bench JPEGs, kB: {sizes:?}");

    let mut g = c.benchmark_group("next_sample");
    g.sample_size(30);

    // A zero-byte cache keeps only the current image, so each request decodes.
    let mut cold = ImageLoader::spawn(|| {}, 0);
    let mut i = 0;
    g.bench_function("cold_request_to_answer", |b| {
        b.iter(|| {
            i = (i + 1) % IMAGES;
            let (key, path) = &items[i];
            cold.request(key.clone(), path.clone());
            let answer = wait_answer(&mut cold);
            assert!(answer.result.is_ok(), "{:?}", answer.result.err());
            black_box(answer)
        })
    });
    drop(cold);

    // As many decoded images as the app's cache holds (the shown one and those around it).
    let fit = (DEFAULT_CACHE_BYTES / (W as usize * H as usize * 4)).clamp(1, IMAGES);
    let mut warm = ImageLoader::spawn(|| {}, DEFAULT_CACHE_BYTES);
    warm.prefetch(items[..fit].to_vec());
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while warm.cached_len() < fit {
        assert!(
            std::time::Instant::now() < deadline,
            "the prefetch cached {} of {fit} images in 60 s",
            warm.cached_len()
        );
        warm.poll();
        thread::sleep(Duration::from_millis(1));
    }
    g.bench_function("prefetched_request_to_answer", |b| {
        b.iter(|| {
            i = (i + 1) % fit;
            let (key, path) = &items[i];
            warm.request(key.clone(), path.clone());
            black_box(wait_answer(&mut warm))
        })
    });

    let (_, path) = &items[0];
    warm.request("s0".into(), path.clone());
    let image = wait_answer(&mut warm).result.expect("decoded");
    g.bench_function("color_image_from_rgba_1600x900", |b| {
        b.iter(|| {
            black_box(egui::ColorImage::from_rgba_unmultiplied(
                [image.width as usize, image.height as usize],
                black_box(&image.rgba),
            ))
        })
    });
    g.finish();
}

criterion_group!(benches, next_sample);
criterion_main!(benches);
