//! The sample queue: filters, counts, one row per sample; returns the row clicked.

use egui::Ui;

use crate::core::category::Category;
use crate::core::queue::{QueueFilter, StateFilter};
use crate::core::sample::{Sample, Split};
use crate::core::sample_state::SampleState;

/// `queue` holds the indices that pass `filter`; `state_of` gives each sample's workflow
/// state as shown (e.g. `in_review`).
pub fn show(
    ui: &mut Ui,
    samples: &[Sample],
    queue: &[usize],
    filter: &mut QueueFilter,
    state_of: &dyn Fn(&str) -> &'static str,
    selected: usize,
) -> Option<usize> {
    ui.heading("Queue");
    filters(ui, filter);
    ui.label(format!(
        "showing {} of {} samples",
        queue.len(),
        samples.len()
    ));
    ui.separator();
    let mut clicked = None;
    let row_height = ui.text_style_height(&egui::TextStyle::Body) + 4.0;
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show_rows(ui, row_height, queue.len(), |ui, rows| {
            for &i in &queue[rows] {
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

fn filters(ui: &mut Ui, f: &mut QueueFilter) {
    let mut states = vec![StateFilter::All, StateFilter::ToDo];
    states.extend(SampleState::ALL.map(StateFilter::Only));
    egui::ComboBox::from_label("State")
        .selected_text(f.state.label())
        .show_ui(ui, |ui| {
            for s in states {
                ui.selectable_value(&mut f.state, s, s.label());
            }
        });
    egui::ComboBox::from_label("Split")
        .selected_text(f.split.map(|s| s.as_str()).unwrap_or("all splits"))
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut f.split, None, "all splits");
            for s in Split::ALL {
                ui.selectable_value(&mut f.split, Some(s), s.as_str());
            }
        });
    egui::ComboBox::from_label("Category")
        .selected_text(f.category.map(|c| c.label()).unwrap_or("all categories"))
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut f.category, None, "all categories");
            for c in Category::ALL {
                ui.selectable_value(&mut f.category, Some(c), c.label());
            }
        });
    ui.horizontal(|ui| {
        let label = ui.label("Search");
        ui.add(egui::TextEdit::singleline(&mut f.text).hint_text("command or token"))
            .labelled_by(label.id);
    });
}
