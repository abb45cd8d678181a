//! One painting frame of the annotate view at 1600 x 900, against docs/performance.md
//! (<= 2 ms CPU): the stroke segment since the last pointer sample (with its undo
//! bookkeeping), then the overlay's partial texture update of the dirty rectangle
//! (`TextureHandle::set_partial`, the delta egui hands the renderer). Also the first
//! upload when a sample opens (whole mask), for comparison.

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_app::annotate::overlay_texture::OverlayTexture;
use regseg_app::annotate::session::EditSession;
use regseg_core::mask::Mask;
use std::hint::black_box;

const W: u32 = 1600;
const H: u32 = 900;

fn frame(c: &mut Criterion) {
    let ctx = egui::Context::default();
    let mut session = EditSession::new("bench".into(), Mask::new(W, H), None);
    let mut overlay = None;
    let mut out = ctx.run_ui(Default::default(), |ui| {
        overlay = Some(OverlayTexture::new(ui.ctx(), "bench", session.mask_mut()));
    });
    // Handed to no renderer here: dropped on purpose (egui asserts otherwise).
    out.textures_delta.clear();
    let mut overlay = overlay.unwrap();

    for (name, step, radius) in [
        ("painting_frame_r20_move_12px", 12.0f32, 20.0f32),
        ("painting_frame_r60_move_40px", 40.0, 60.0),
    ] {
        let mut x = 100.0f32;
        let mut y = 300.0f32;
        session.begin_stroke((x, y), radius, true);
        c.bench_function(name, |b| {
            b.iter(|| {
                // A pointer sample per frame, zig-zagging over the image like a real stroke.
                x += step;
                if x > (W - 100) as f32 {
                    x = 100.0;
                    y = if y > 600.0 { 300.0 } else { y + 2.0 * radius };
                    session.end_stroke();
                    session.begin_stroke((x, y), radius, true);
                }
                session.continue_stroke((x, y));
                let uploaded = overlay.sync(session.mask_mut());
                // The renderer takes the delta each frame; drain it as it would.
                let mut delta = ctx.tex_manager().write().take_delta();
                black_box((uploaded, &delta));
                delta.clear();
            })
        });
        session.end_stroke();
    }

    c.bench_function("overlay_full_upload_1600x900", |b| {
        b.iter(|| {
            let mut mask = session.mask().clone();
            let o = OverlayTexture::new(&ctx, "full", &mut mask);
            let mut delta = ctx.tex_manager().write().take_delta();
            black_box((o.id(), &delta));
            delta.clear();
        })
    });
}

criterion_group!(benches, frame);
criterion_main!(benches);
