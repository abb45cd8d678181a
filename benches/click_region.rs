//! One click of the click tool at 1600 x 900 with the superpixels and the click context
//! ready (budget: 50 ms on the 2-core machine): on a synthetic scene, and on the real
//! Talk2Car example frame scaled to 1600 x 900. The clicks are those the scripted
//! clicker places on the scene's first command (the third of them, so the cut has clicks
//! of both kinds to weigh); each click starts from the answer to those before it, as in
//! the app. The context's build is measured beside it.

use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_core::click_region::{Click, ClickContext, Prompt, Start, segment};
use regseg_core::mask::Mask;
use regseg_core::scripted_clicker;
use regseg_core::superpixels::{self, SlicParams};
use regseg_synth::render_scene;

fn bench_image(c: &mut Criterion, name: &str, rgb: &[u8], w: u32, h: u32, clicks: &[Click]) {
    let never = AtomicBool::new(false);
    let sp = Arc::new(superpixels::compute(rgb, w, h, SlicParams::default(), &never).unwrap());
    let mut g = c.benchmark_group(format!("click_region_{name}"));
    g.sample_size(20);
    g.bench_function("context", |b| {
        b.iter(|| black_box(ClickContext::new(rgb, sp.clone())))
    });
    let ctx = ClickContext::new(rgb, sp.clone());
    let empty = Mask::new(w, h);
    // The n-th click starts from the answer to the clicks before it, as in the app.
    let mut shown = empty.clone();
    let mut prompt = Prompt::default();
    for (k, &click) in clicks.iter().take(3).enumerate() {
        prompt.clicks.push(click);
        let start = Start::first(&empty, false).next(&shown);
        if k == 0 || k == 2 {
            g.bench_function(format!("segment_{}_clicks", k + 1), |b| {
                b.iter(|| black_box(segment(&ctx, &prompt, start, None)))
            });
        }
        shown = segment(&ctx, &prompt, start, None);
    }
    g.finish();
}

fn click_bench(c: &mut Criterion) {
    let (w, h) = (1600, 900);
    let scene = render_scene(20210003, 0, (w, h));
    let never = AtomicBool::new(false);
    let sp =
        Arc::new(superpixels::compute(&scene.rgb, w, h, SlicParams::default(), &never).unwrap());
    let ctx = ClickContext::new(&scene.rgb, sp);
    let gt = &scene.commands[0].region;
    let trace = scripted_clicker::run(
        &ctx,
        Start::first(&Mask::new(w, h), false),
        gt,
        None,
        2.0,
        3,
    );
    bench_image(c, "synth_1600x900", &scene.rgb, w, h, &trace.clicks);

    // The real frame, scaled to the Talk2Car size; clicks on its road, near to far.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/talk2car/example_frame.png"
    );
    if let Ok(img) = image::open(path) {
        let img =
            image::imageops::resize(&img.to_rgb8(), w, h, image::imageops::FilterType::Triangle);
        let clicks = [
            Click {
                x: 800.0,
                y: 820.0,
                positive: true,
                gap: None,
            },
            Click {
                x: 800.0,
                y: 600.0,
                positive: false,
                gap: None,
            },
            Click {
                x: 1100.0,
                y: 760.0,
                positive: true,
                gap: None,
            },
        ];
        bench_image(c, "talk2car_1600x900", img.as_raw(), w, h, &clicks);
    }
}

criterion_group!(benches, click_bench);
criterion_main!(benches);
