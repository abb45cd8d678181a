//! The annotate canvas: the image fitted to the panel, the mask overlay over it, the
//! referred object's box, and a brush-size cursor; a primary-button drag paints.

use egui::{Color32, PointerButton, Rect, Sense, Stroke, StrokeKind, TextureId, Ui, pos2, vec2};

use crate::core::sample::Sample;

use super::coords::ImageTransform;
use super::overlay_texture::OverlayTexture;
use super::session::EditSession;
use super::tools::Tools;

const BOX_COLOUR: Color32 = Color32::from_rgb(0, 220, 255);

/// What the canvas tells the rest of the view after a frame.
pub struct CanvasOutput {
    pub transform: ImageTransform,
    /// The image pixel under the pointer.
    pub hover: Option<[u32; 2]>,
}

pub fn show(
    ui: &mut Ui,
    image: TextureId,
    size: [u32; 2],
    overlay: &mut OverlayTexture,
    session: &mut EditSession,
    tools: &Tools,
    sample: &Sample,
) -> CanvasOutput {
    let transform = ImageTransform::fit(ui.cursor().min, ui.available_size(), size);
    let (rect, response) = ui.allocate_exact_size(transform.rect().size(), Sense::drag());
    // Same origin as allocated (allocation may round the rect).
    let transform = ImageTransform {
        origin: rect.min,
        ..transform
    };
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Mask canvas"));

    let pointer = ui.input(|i| i.pointer.latest_pos());
    let to_image = |p: egui::Pos2| {
        let q = transform.to_image(p);
        (q.x, q.y)
    };
    if response.drag_started_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        session.begin_stroke(to_image(p), tools.radius, tools.paints());
    } else if response.dragged_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        session.continue_stroke(to_image(p));
    }
    if response.drag_stopped() {
        // The release carries the last position; join it before closing the stroke.
        if let Some(p) = pointer {
            session.continue_stroke(to_image(p));
        }
        session.end_stroke();
    }
    // Upload this frame's strokes before drawing, so they show at once.
    overlay.sync(session.mask_mut());

    let painter = ui.painter_at(rect);
    let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
    painter.image(image, rect, uv, Color32::WHITE);
    painter.image(overlay.id(), rect, uv, Color32::WHITE);
    draw_box(&painter, &transform, sample);

    let hover = response.hover_pos().or_else(|| {
        response
            .is_pointer_button_down_on()
            .then_some(pointer)
            .flatten()
    });
    if let Some(p) = hover {
        let colour = if tools.paints() {
            Color32::WHITE
        } else {
            Color32::from_rgb(255, 120, 120)
        };
        painter.circle_stroke(p, tools.radius * transform.scale, Stroke::new(1.5, colour));
        ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
    }
    CanvasOutput {
        transform,
        hover: hover.and_then(|p| transform.pixel_at(p)),
    }
}

fn draw_box(painter: &egui::Painter, t: &ImageTransform, sample: &Sample) {
    let Some(b) = sample.box2d else {
        return;
    };
    let min = t.to_screen(pos2(b.x as f32, b.y as f32));
    let boxed = Rect::from_min_size(min, vec2(b.w as f32, b.h as f32) * t.scale);
    painter.rect_stroke(
        boxed,
        0.0,
        Stroke::new(2.0, BOX_COLOUR),
        StrokeKind::Outside,
    );
    if let Some(class) = &sample.object_class {
        painter.text(
            boxed.left_top() - vec2(0.0, 2.0),
            egui::Align2::LEFT_BOTTOM,
            class,
            egui::FontId::proportional(14.0),
            BOX_COLOUR,
        );
    }
}
