//! The paint tools and their keyboard shortcuts: brush (B), eraser (E), size ([ and ]).

use egui::{Key, Modifiers, Ui};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tool {
    Brush,
    Eraser,
}

/// The tool in hand and its size; the radius is in image pixels, so what a stroke covers
/// does not depend on how large the image is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tools {
    pub tool: Tool,
    pub radius: f32,
}

pub const MIN_RADIUS: f32 = 1.0;
pub const MAX_RADIUS: f32 = 200.0;
pub const DEFAULT_RADIUS: f32 = 8.0;

impl Default for Tools {
    fn default() -> Self {
        Tools {
            tool: Tool::Brush,
            radius: DEFAULT_RADIUS,
        }
    }
}

impl Tools {
    /// Whether a stroke sets pixels (brush) or clears them (eraser).
    pub fn paints(&self) -> bool {
        self.tool == Tool::Brush
    }

    /// One step up: about a quarter larger, at least a pixel, so small sizes still move.
    pub fn grow(&mut self) {
        self.radius = (self.radius * 1.25)
            .round()
            .max(self.radius + 1.0)
            .clamp(MIN_RADIUS, MAX_RADIUS);
    }

    pub fn shrink(&mut self) {
        self.radius = (self.radius / 1.25)
            .round()
            .min(self.radius - 1.0)
            .clamp(MIN_RADIUS, MAX_RADIUS);
    }

    /// Applies B, E, [ and ] pressed this frame (plain keys only, so Ctrl+E etc. stay free).
    pub fn handle_keys(&mut self, ctx: &egui::Context) {
        ctx.input_mut(|i| {
            if i.consume_key(Modifiers::NONE, Key::B) {
                self.tool = Tool::Brush;
            }
            if i.consume_key(Modifiers::NONE, Key::E) {
                self.tool = Tool::Eraser;
            }
            if i.consume_key(Modifiers::NONE, Key::OpenBracket) {
                self.shrink();
            }
            if i.consume_key(Modifiers::NONE, Key::CloseBracket) {
                self.grow();
            }
        });
    }

    /// The tool bar: tool choice and size, each with an accessible label.
    pub fn show(&mut self, ui: &mut Ui) {
        ui.selectable_value(&mut self.tool, Tool::Brush, "Brush")
            .on_hover_text("B");
        ui.selectable_value(&mut self.tool, Tool::Eraser, "Eraser")
            .on_hover_text("E");
        ui.add(
            egui::Slider::new(&mut self.radius, MIN_RADIUS..=MAX_RADIUS)
                .logarithmic(true)
                .integer()
                .text("Brush size"),
        )
        .on_hover_text("radius in image pixels; [ and ] change it");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_steps_move_at_least_a_pixel_and_stay_in_range() {
        let mut t = Tools {
            tool: Tool::Brush,
            radius: 1.0,
        };
        t.grow();
        assert_eq!(t.radius, 2.0);
        t.shrink();
        assert_eq!(t.radius, 1.0);
        t.shrink();
        assert_eq!(t.radius, MIN_RADIUS);
        t.radius = 8.0;
        t.grow();
        assert_eq!(t.radius, 10.0);
        t.radius = MAX_RADIUS;
        t.grow();
        assert_eq!(t.radius, MAX_RADIUS);
    }
}
