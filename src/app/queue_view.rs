//! The sample queue: one row per sample; returns the row clicked.

use egui::Ui;

use crate::core::sample::Sample;

/// `state_of` gives each sample's workflow state as shown (e.g. `in_review`).
pub fn show(
    ui: &mut Ui,
    samples: &[Sample],
    state_of: &dyn Fn(&str) -> &'static str,
    selected: usize,
) -> Option<usize> {
    let mut clicked = None;
    ui.heading("Queue");
    let row_height = ui.text_style_height(&egui::TextStyle::Body) + 4.0;
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show_rows(ui, row_height, samples.len(), |ui, rows| {
            for i in rows {
                let s = &samples[i];
                let text = format!(
                    "{} · {} · {} · {}",
                    state_of(&s.token),
                    s.split,
                    s.suggested_category.label(),
                    s.command
                );
                if ui.selectable_label(i == selected, text).clicked() {
                    clicked = Some(i);
                }
            }
        });
    clicked
}
