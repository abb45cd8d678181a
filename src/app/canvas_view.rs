//! The image fitted to the available space, with the referred object's box drawn on it.

use egui::{Color32, Rect, Sense, Stroke, StrokeKind, TextureHandle, Ui, pos2, vec2};

use crate::core::sample::Sample;

pub fn show(ui: &mut Ui, texture: &TextureHandle, size: [u32; 2], sample: &Sample) {
    let avail = ui.available_size();
    let scale = (avail.x / size[0] as f32)
        .min(avail.y / size[1] as f32)
        .max(0.01);
    let shown = vec2(size[0] as f32 * scale, size[1] as f32 * scale);
    let (rect, _response) = ui.allocate_exact_size(shown, Sense::hover());
    let painter = ui.painter_at(rect);
    painter.image(
        texture.id(),
        rect,
        Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
        Color32::WHITE,
    );
    if let Some(b) = sample.box2d {
        let to_screen = |x: f64, y: f64| rect.min + vec2(x as f32 * scale, y as f32 * scale);
        let boxed = Rect::from_min_max(to_screen(b.x, b.y), to_screen(b.x + b.w, b.y + b.h));
        let colour = Color32::from_rgb(0, 220, 255);
        painter.rect_stroke(boxed, 0.0, Stroke::new(2.0, colour), StrokeKind::Outside);
        if let Some(class) = &sample.object_class {
            painter.text(
                boxed.left_top() - vec2(0.0, 2.0),
                egui::Align2::LEFT_BOTTOM,
                class,
                egui::FontId::proportional(14.0),
                colour,
            );
        }
    }
}
