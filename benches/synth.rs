//! Scenes per second at 1600 x 900: rendering alone (layout, painting, regions), and the
//! whole per-scene pipeline (render, JPEG + mask PNG encode, files written). Scenes cycle
//! through 64 indices so the figure averages over scene content.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use regseg_synth as synth;
use regseg_synth::{SynthConfig, render_scene};

fn synth_scenes(c: &mut Criterion) {
    let mut g = c.benchmark_group("synth_1600x900");
    g.throughput(Throughput::Elements(1));
    g.sample_size(30);
    let mut index = 0u64;
    g.bench_function("render", |b| {
        b.iter(|| {
            index = (index + 1) % 64;
            black_box(render_scene(1, index, (1600, 900)))
        })
    });
    let dir = tempfile::tempdir().expect("temporary folder");
    let mut seed = 0u64;
    g.bench_function("render_encode_write", |b| {
        b.iter(|| {
            seed = (seed + 1) % 64;
            let config = SynthConfig {
                scenes: 1,
                seed,
                ..SynthConfig::default()
            };
            black_box(synth::generate(&config, dir.path()).expect("generate"))
        })
    });
    g.finish();
}

criterion_group!(benches, synth_scenes);
criterion_main!(benches);
