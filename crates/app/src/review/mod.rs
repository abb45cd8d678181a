//! The reviewer's side: the queue of revisions awaiting a vote, and the view of one.

pub mod diff;
pub mod view;

use egui::Ui;

use regseg_core::sample::Sample;
use regseg_workflow::review_queue::ReviewItem;

/// Which revisions the review queue lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReviewScope {
    /// In review, not mine, not yet voted on by me: what I have to do.
    #[default]
    AwaitingMe,
    /// Everything in review (to look; the engine still decides who may vote).
    AllInReview,
}

/// The queue panel; returns the sample index clicked.
pub fn queue_panel(
    ui: &mut Ui,
    samples: &[Sample],
    items: &[ReviewItem],
    scope: &mut ReviewScope,
    selected: Option<usize>,
) -> Option<usize> {
    ui.heading("Review queue");
    ui.horizontal(|ui| {
        ui.selectable_value(scope, ReviewScope::AwaitingMe, "Awaiting my vote");
        ui.selectable_value(scope, ReviewScope::AllInReview, "All in review");
    });
    ui.label(format!("{} revisions", items.len()));
    ui.separator();
    let mut clicked = None;
    let row_height = ui.text_style_height(&egui::TextStyle::Body) * 2.0 + 6.0;
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show_rows(ui, row_height, items.len(), |ui, rows| {
            for item in &items[rows] {
                let Some(s) = samples.get(item.index) else {
                    continue;
                };
                let text = format!(
                    "rev {} by {} · {}\n{}",
                    item.revision, item.author, s.split, s.command
                );
                if ui
                    .selectable_label(selected == Some(item.index), text)
                    .clicked()
                {
                    clicked = Some(item.index);
                }
            }
        });
    if items.is_empty() {
        ui.weak(match scope {
            ReviewScope::AwaitingMe => "nothing awaits your vote",
            ReviewScope::AllInReview => "nothing is in review",
        });
    }
    clicked
}
