//! The paint tools and their keyboard shortcuts: brush (B), eraser (E), lasso (L), hole
//! fill (F), colour fill (G), size ([ and ]); Alt makes the lasso and colour fill erase.

use egui::Ui;

use crate::app::commands::Command;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tool {
    Brush,
    Eraser,
    /// Drag a freehand outline, or click polygon vertices (Enter or a click on the first
    /// vertex closes it); the inside is filled.
    Lasso,
    /// Click inside a background region enclosed by the mask to fill it.
    FillHole,
    /// Click the image: the connected region of similar colour is filled.
    ColourFill,
}

impl Tool {
    pub const ALL: [Tool; 5] = [
        Tool::Brush,
        Tool::Eraser,
        Tool::Lasso,
        Tool::FillHole,
        Tool::ColourFill,
    ];

    pub fn label(&self) -> &'static str {
        match self {
            Tool::Brush => "Brush",
            Tool::Eraser => "Eraser",
            Tool::Lasso => "Lasso",
            Tool::FillHole => "Fill hole",
            Tool::ColourFill => "Colour fill",
        }
    }

    /// The command (and so the key) that picks the tool.
    pub fn command(&self) -> Command {
        match self {
            Tool::Brush => Command::Brush,
            Tool::Eraser => Command::Eraser,
            Tool::Lasso => Command::Lasso,
            Tool::FillHole => Command::FillHole,
            Tool::ColourFill => Command::ColourFill,
        }
    }

    /// Whether the tool draws a round footprint that follows the pointer.
    pub fn is_brush(&self) -> bool {
        matches!(self, Tool::Brush | Tool::Eraser)
    }
}

/// The tool in hand and its settings; the radius is in image pixels, so what a stroke
/// covers does not depend on how large the image is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tools {
    pub tool: Tool,
    pub radius: f32,
    /// Colour fill: the largest per-channel difference from the clicked pixel (0–255).
    pub tolerance: u8,
}

pub const MIN_RADIUS: f32 = 1.0;
pub const MAX_RADIUS: f32 = 200.0;
pub const DEFAULT_RADIUS: f32 = 8.0;
/// Road asphalt in the Talk2Car photos varies by about this much within a lane.
pub const DEFAULT_TOLERANCE: u8 = 24;

impl Default for Tools {
    fn default() -> Self {
        Tools {
            tool: Tool::Brush,
            radius: DEFAULT_RADIUS,
            tolerance: DEFAULT_TOLERANCE,
        }
    }
}

impl Tools {
    /// Whether a brush stroke sets pixels (brush) or clears them (eraser).
    pub fn paints(&self) -> bool {
        self.tool != Tool::Eraser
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

    /// Applies tool keys and [ ] pressed this frame (plain keys only, so Ctrl+E etc.
    /// stay free; not while typing).
    pub fn handle_keys(&mut self, ctx: &egui::Context) {
        for tool in Tool::ALL {
            if tool.command().consume(ctx) {
                self.tool = tool;
            }
        }
        for _ in 0..Command::SmallerBrush.presses(ctx) {
            self.shrink();
        }
        for _ in 0..Command::LargerBrush.presses(ctx) {
            self.grow();
        }
    }

    /// The tool bar: tool choice and the settings of the tool in hand, each with an
    /// accessible label.
    pub fn show(&mut self, ui: &mut Ui) {
        for tool in Tool::ALL {
            ui.selectable_value(&mut self.tool, tool, tool.label())
                .on_hover_text(tool.command().hint(ui.ctx()));
        }
        ui.separator();
        match self.tool {
            Tool::Brush | Tool::Eraser => {
                ui.add(
                    egui::Slider::new(&mut self.radius, MIN_RADIUS..=MAX_RADIUS)
                        .logarithmic(true)
                        .integer()
                        .text("Brush size"),
                )
                .on_hover_text("radius in image pixels; [ and ] change it");
            }
            Tool::ColourFill => {
                ui.add(egui::Slider::new(&mut self.tolerance, 0..=128).text("Tolerance"))
                    .on_hover_text(
                        "largest colour difference from the clicked pixel; Alt+click erases",
                    );
            }
            Tool::Lasso => {
                ui.label("drag, or click vertices; Enter closes, Esc cancels, Alt erases");
            }
            Tool::FillHole => {
                ui.label("click inside a gap enclosed by the mask");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_steps_move_at_least_a_pixel_and_stay_in_range() {
        let mut t = Tools {
            radius: 1.0,
            ..Tools::default()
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

    #[test]
    fn every_tool_has_its_own_command() {
        let mut commands: Vec<_> = Tool::ALL.iter().map(|t| t.command()).collect();
        commands.dedup();
        assert_eq!(commands.len(), Tool::ALL.len());
    }
}
