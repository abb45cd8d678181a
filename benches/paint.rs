//! Painting tools on a 1600 x 900 mask, against docs/performance.md: a brush dab
//! (radius 20, dirty-rect and undo bookkeeping) <= 10 us; flood fill of a whole region
//! <= 5 ms; a 200-vertex lasso <= 2 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_core::mask::Mask;
use regseg_core::paint::brush::{dab, segment};
use regseg_core::paint::fill::{fill_hole, fill_similar_colour};
use regseg_core::paint::lasso::fill_polygon;
use regseg_core::paint::undo::StrokeRecorder;
use std::hint::black_box;

const W: u32 = 1600;
const H: u32 = 900;

fn paint(c: &mut Criterion) {
    let mut mask = Mask::new(W, H);
    let mut rec = StrokeRecorder::default();
    let mut i = 0u32;
    c.bench_function("brush_dab_r20_1600x900", |b| {
        b.iter(|| {
            // Walk across the image so dabs keep touching new tiles, as a stroke does.
            i = (i + 7) % (W - 40);
            dab(&mut mask, &mut rec, 20.0 + i as f32, 450.0, 20.0, true);
            black_box(mask.take_dirty())
        })
    });

    c.bench_function("stroke_segment_30px_r20_with_undo_patch", |b| {
        b.iter(|| {
            let mut m = Mask::new(W, H);
            let mut rec = StrokeRecorder::default();
            segment(&mut m, &mut rec, (800.0, 450.0), (830.0, 460.0), 20.0, true);
            black_box(rec.finish(&m).bytes())
        })
    });

    // A one-pixel frame: the hole is the whole interior (1.43 M pixels).
    let mut framed = Mask::new(W, H);
    framed.fill_span(0, 0, W, true);
    framed.fill_span(H - 1, 0, W, true);
    for y in 0..H {
        framed.set(0, y, true);
        framed.set(W - 1, y, true);
    }
    c.bench_function("flood_fill_whole_1600x900_region", |b| {
        b.iter_batched(
            || framed.clone(),
            |mut m| black_box(fill_hole(&mut m, &mut StrokeRecorder::default(), 800, 450)),
            criterion::BatchSize::LargeInput,
        )
    });

    let polygon: Vec<(f32, f32)> = (0..200)
        .map(|k| {
            let t = k as f32 / 200.0 * std::f32::consts::TAU;
            let r = 380.0 + 60.0 * (5.0 * t).sin();
            (800.0 + 1.9 * r * t.cos(), 450.0 + r * t.sin())
        })
        .collect();
    c.bench_function("lasso_fill_200_vertices", |b| {
        b.iter_batched(
            || Mask::new(W, H),
            |mut m| {
                black_box(fill_polygon(
                    &mut m,
                    &mut StrokeRecorder::default(),
                    &polygon,
                    true,
                ))
            },
            criterion::BatchSize::LargeInput,
        )
    });

    // A road-grey lower half with mild noise, sky above.
    let rgb: Vec<u8> = (0..W * H)
        .flat_map(|p| {
            let (x, y) = (p % W, p / W);
            if y > 450 {
                [96 + (x * 7 + y * 3) as u8 % 6, 98, 100]
            } else {
                [120, 170, 230]
            }
        })
        .collect();
    c.bench_function("colour_fill_road_half_1600x900", |b| {
        b.iter_batched(
            || Mask::new(W, H),
            |mut m| {
                black_box(fill_similar_colour(
                    &mut m,
                    &mut StrokeRecorder::default(),
                    &rgb,
                    800,
                    700,
                    8,
                    0,
                    true,
                ))
            },
            criterion::BatchSize::LargeInput,
        )
    });
}

criterion_group!(benches, paint);
criterion_main!(benches);
