//! The sample queue: filters, counts, one row per sample; returns the row clicked.

use egui::Ui;

use regseg_core::category::Category;
use regseg_core::queue::{QueueFilter, StateFilter};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;

/// Where the list is scrolled, kept between frames: which sample it last showed
/// selected, and the rows drawn (those in view).
#[derive(Default)]
pub struct Follow {
    shown: Option<usize>,
    rows: std::ops::Range<usize>,
}

impl Follow {
    /// Whether queue row `row` was drawn whole in the last frame (not cut at an edge).
    fn in_view(&self, row: usize) -> bool {
        row > self.rows.start && row + 1 < self.rows.end
    }
}

/// `queue` holds the indices that pass `filter`; `state_of` gives each sample's workflow
/// state as shown (e.g. `in_review`). A selection made elsewhere (N, P, a link from the
/// dashboard) scrolls its row into the middle of the list unless it is already in view.
pub fn show(
    ui: &mut Ui,
    samples: &[Sample],
    queue: &[usize],
    filter: &mut QueueFilter,
    state_of: &dyn Fn(&str) -> &'static str,
    selected: usize,
    follow: &mut Follow,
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
    // One line a row (elided, in full on hover): the list's arithmetic of rows to pixels
    // holds, so a row can be scrolled to.
    let text_height = ui.text_style_height(&egui::TextStyle::Button);
    let row_height =
        (text_height + 2.0 * ui.spacing().button_padding.y).max(ui.spacing().interact_size.y);
    let mut area = egui::ScrollArea::vertical().auto_shrink([false, false]);
    if follow.shown != Some(selected) {
        if let Some(row) = queue.iter().position(|&i| i == selected)
            && !follow.in_view(row)
        {
            let step = row_height + ui.spacing().item_spacing.y;
            let half = follow.rows.len().max(2) as f32 / 2.0;
            area = area.vertical_scroll_offset(((row as f32 - half + 1.0) * step).max(0.0));
        }
        follow.shown = Some(selected);
    }
    area.show_rows(ui, row_height, queue.len(), |ui, rows| {
        follow.rows = rows.clone();
        for &i in &queue[rows] {
            let s = &samples[i];
            let text = format!(
                "{} · {} · {} · {}",
                state_of(&s.token),
                s.split,
                s.suggested_category.label(),
                s.command
            );
            let row = egui::Button::selectable(i == selected, text.as_str()).truncate();
            if ui.add(row).on_hover_text(&text).clicked() {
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
