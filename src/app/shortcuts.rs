//! The shortcuts overlay (? or F1): every key the annotate view answers to, in one place.

/// (keys, what they do), in the order an annotator learns them.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("B / E", "brush / eraser"),
    ("[ / ]", "brush size smaller / larger"),
    (
        "L",
        "lasso: drag an outline, or click vertices and press Enter",
    ),
    ("F", "fill the enclosed hole under a click"),
    (
        "G",
        "colour fill: the region of similar colour under a click",
    ),
    ("Alt + click", "lasso and colour fill erase instead"),
    ("Ctrl+Z / Ctrl+Shift+Z", "undo / redo one stroke"),
    ("Wheel", "zoom about the cursor"),
    ("Middle drag, Space + drag", "pan"),
    ("0 / 1", "fit the image / one image pixel per screen pixel"),
    ("H", "hide or show the mask"),
    ("O", "hide or show the previous revision's outline"),
    ("N / P", "next / previous sample in the queue"),
    ("Ctrl+Enter", "submit the mask for review"),
    ("? or F1", "this list"),
];

pub fn window(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Keyboard shortcuts")
        .open(open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
        .show(ctx, |ui| {
            egui::Grid::new("shortcuts")
                .num_columns(2)
                .striped(true)
                .show(ui, |ui| {
                    for (keys, what) in SHORTCUTS {
                        ui.strong(*keys);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
        });
}
