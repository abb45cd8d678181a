//! Superpixels of a 1600 x 900 frame (budget: ready before the annotator's first stroke,
//! 300 ms on the 2-core machine), on a roughened synthetic scene; and the superpixel fill
//! of its road from one click.

use std::hint::black_box;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_core::horizon::horizon_row;
use regseg_core::mask::Mask;
use regseg_core::paint::superpixel;
use regseg_core::paint::undo::StrokeRecorder;
use regseg_core::superpixels::{self, SlicParams};
use regseg_synth::render_scene;
use regseg_synth::texture::{Roughness, roughen};

fn superpixel_bench(c: &mut Criterion) {
    let (w, h) = (1600, 900);
    let mut scene = render_scene(20210003, 0, (w, h));
    roughen(&mut scene.rgb, w, h, 1, Roughness::default());
    let never = AtomicBool::new(false);
    let mut g = c.benchmark_group("superpixels_1600x900");
    g.sample_size(20);
    g.bench_function("slic", |b| {
        b.iter(|| {
            black_box(superpixels::compute(
                &scene.rgb,
                w,
                h,
                SlicParams::default(),
                &never,
            ))
        })
    });
    let sp = superpixels::compute(&scene.rgb, w, h, SlicParams::default(), &never).unwrap();
    let horizon = horizon_row(h);
    // A click on the road in front of the car.
    let (x, y) = (800, 820);
    g.bench_function("fill_from_one_click", |b| {
        b.iter(|| {
            let mut m = Mask::new(w, h);
            let labels = superpixel::grow(&sp, x, y, superpixel::DEFAULT_TOLERANCE, horizon)
                .unwrap_or_default();
            black_box(superpixel::paint_labels(
                &mut m,
                &mut StrokeRecorder::default(),
                &sp,
                &labels,
                horizon,
                true,
            ))
        })
    });
    g.finish();
}

criterion_group!(benches, superpixel_bench);
criterion_main!(benches);
