//! The paint tools and their keyboard shortcuts: brush (B), eraser (E), lasso (L), hole
//! fill (F), colour fill (G), superpixel brush (S), superpixel fill (W) and the click tool
//! (C), size ([ and ]); Alt makes the lasso, the fills and the superpixel brush erase.

use egui::Ui;

use crate::commands::Command;
use regseg_core::click_region::DEFAULT_PRIOR_WEIGHT;

use super::click_tool::ClickStatus;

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
    /// Drag: every superpixel the stroke touches is painted whole.
    SuperpixelBrush,
    /// Click: the clicked superpixel and its neighbours of similar colour, up to strong
    /// edges and the horizon.
    SuperpixelFill,
    /// Click "region" (right or Shift: "not region"), or drag a box: the region is cut
    /// from the image and the clicks; click a point to remove it.
    Click,
}

impl Tool {
    pub const ALL: [Tool; 8] = [
        Tool::Brush,
        Tool::Eraser,
        Tool::Lasso,
        Tool::FillHole,
        Tool::ColourFill,
        Tool::SuperpixelBrush,
        Tool::SuperpixelFill,
        Tool::Click,
    ];

    pub fn label(&self) -> &'static str {
        match self {
            Tool::Brush => "Brush",
            Tool::Eraser => "Eraser",
            Tool::Lasso => "Lasso",
            Tool::FillHole => "Fill hole",
            Tool::ColourFill => "Colour fill",
            Tool::SuperpixelBrush => "Superpixel brush",
            Tool::SuperpixelFill => "Superpixel fill",
            Tool::Click => "Click",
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
            Tool::SuperpixelBrush => Command::SuperpixelBrush,
            Tool::SuperpixelFill => Command::SuperpixelFill,
            Tool::Click => Command::ClickRegion,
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
    /// Superpixel fill: the largest ΔE between a neighbour's mean colour and the region's.
    pub superpixel_tolerance: f32,
    /// Click tool: how much the model's proposal counts, where the sample has one.
    pub prior_weight: f32,
}

/// Why tools cannot be used yet, for their disabled buttons (None: usable).
#[derive(Clone, Copy, Debug, Default)]
pub struct Unavailable<'a> {
    /// Why nothing can be edited now (a read-only window or sample): every tool says it.
    pub block: Option<&'a str>,
    pub superpixels: Option<&'a str>,
    pub click: Option<&'a str>,
}

impl Unavailable<'_> {
    pub fn of(&self, tool: Tool) -> Option<&str> {
        self.block.or(match tool {
            Tool::SuperpixelBrush | Tool::SuperpixelFill => self.superpixels,
            Tool::Click => self.click,
            _ => None,
        })
    }
}

/// What the click tool's bar shows beside the tool's state: whether the sample has a
/// model proposal to weigh in.
#[derive(Clone, Copy, Debug, Default)]
pub struct ClickBar {
    pub status: ClickStatus,
    pub has_prior: bool,
}

pub const MIN_RADIUS: f32 = 1.0;
pub const MAX_RADIUS: f32 = 200.0;
pub const DEFAULT_RADIUS: f32 = 8.0;
pub const DEFAULT_TOLERANCE: u8 = regseg_core::paint::fill::DEFAULT_COLOUR_TOLERANCE;

impl Default for Tools {
    fn default() -> Self {
        Tools {
            tool: Tool::Brush,
            radius: DEFAULT_RADIUS,
            tolerance: DEFAULT_TOLERANCE,
            superpixel_tolerance: regseg_core::paint::superpixel::DEFAULT_TOLERANCE,
            prior_weight: DEFAULT_PRIOR_WEIGHT,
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
    /// accessible label; a tool that cannot be used yet is greyed out and says why.
    pub fn show(&mut self, ui: &mut Ui, unavailable: Unavailable<'_>, click: ClickBar) {
        for tool in Tool::ALL {
            let why_not = unavailable.of(tool);
            ui.add_enabled_ui(why_not.is_none(), |ui| {
                ui.selectable_value(&mut self.tool, tool, tool.label())
                    .on_hover_text(tool.command().hint(ui.ctx()))
                    .on_disabled_hover_text(why_not.unwrap_or_default());
            });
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
            Tool::SuperpixelBrush => {
                ui.add(
                    egui::Slider::new(&mut self.radius, MIN_RADIUS..=MAX_RADIUS)
                        .logarithmic(true)
                        .integer()
                        .text("Brush size"),
                )
                .on_hover_text("every superpixel the brush touches is painted whole; Alt erases");
            }
            Tool::SuperpixelFill => {
                ui.add(
                    egui::Slider::new(&mut self.superpixel_tolerance, 1.0..=40.0)
                        .text("Superpixel tolerance"),
                )
                .on_hover_text(
                    "largest colour difference (ΔE) between neighbouring superpixels; \
                     stops at strong edges and the horizon; Alt+click erases",
                );
            }
            Tool::Click => self.click_bar(ui, click, unavailable.click),
        }
    }

    /// The click tool's settings: the model prior's weight (greyed out, saying why, when
    /// the sample has no proposal), the prompt so far and how long the last answer took.
    fn click_bar(&mut self, ui: &mut Ui, bar: ClickBar, why_not: Option<&str>) {
        if let Some(why) = why_not {
            ui.label(why);
            return;
        }
        ui.add_enabled(
            bar.has_prior,
            egui::Slider::new(&mut self.prior_weight, 0.0..=4.0).text("Model prior weight"),
        )
        .on_hover_text("how much the model's proposal counts where no click says otherwise")
        .on_disabled_hover_text("no model proposal for this sample (M pre-annotates)");
        let s = bar.status;
        let mut prompt = crate::counted::counted(s.points, "point");
        if s.has_box {
            prompt += " and a box";
        }
        ui.label(prompt);
        if s.computing {
            ui.spinner().on_hover_text("computing the region…");
        } else if let Some(ms) = s.last_ms {
            ui.weak(format!("{ms:.0} ms"))
                .on_hover_text("how long the last click took to answer");
        }
        // Short, so the tool row never wraps and moves the canvas under the pointer.
        ui.label("right: not region").on_hover_text(
            "a click is region; right-click or Shift+click: not region; drag: a box; \
             a click on a point removes it; Ctrl+Z undoes one click",
        );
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
