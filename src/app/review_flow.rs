//! The shell's side of reviewing: the review queue, which revision is shown, its image and
//! masks, and votes through the workflow engine (refusals shown, nothing written).

use egui::{Key, Modifiers};

use crate::core::project::Role;
use crate::core::review_queue;
use crate::core::workflow::Verdict;

use super::image_loader::DecodedImage;
use super::review::view::{ReviewAction, Showing};
use super::review::{self, ReviewScope};
use super::{Notice, RegsegApp};

impl RegsegApp {
    /// Rebuilds the review queue when the scope or the workflow changed.
    pub(super) fn refresh_review_queue(&mut self) {
        let Ok(wf) = &self.workflow else {
            self.review_items.clear();
            return;
        };
        let key = (self.review_scope, wf.state().events);
        if self.review_for == Some(key) {
            return;
        }
        self.review_items = match self.review_scope {
            ReviewScope::AwaitingMe => {
                review_queue::awaiting_vote(self.project.samples(), wf.state(), &self.user)
            }
            ReviewScope::AllInReview => {
                review_queue::in_review(self.project.samples(), wf.state(), None)
            }
        };
        self.review_for = Some(key);
        // The item shown stays while it is in the queue; otherwise the next one opens.
        let still = self
            .review_selected
            .is_some_and(|i| self.review_items.iter().any(|it| it.index == i));
        if !still {
            self.review_selected = self.review_items.first().map(|it| it.index);
        }
    }

    /// N / P through the review queue.
    pub(super) fn review_keys(&mut self, ctx: &egui::Context) {
        let typing = ctx.egui_wants_keyboard_input();
        let (next, prev) = ctx.input_mut(|i| {
            (
                !typing && i.consume_key(Modifiers::NONE, Key::N),
                !typing && i.consume_key(Modifiers::NONE, Key::P),
            )
        });
        if !(next || prev) {
            return;
        }
        let indices: Vec<usize> = self.review_items.iter().map(|it| it.index).collect();
        let at = self.review_selected.unwrap_or(usize::MAX);
        if let Some(i) = crate::core::queue::step(&indices, at, next) {
            self.review_selected = Some(i);
        }
    }

    /// Asks for the image of the revision to show when it changed.
    pub(super) fn sync_review_request(&mut self) {
        let Some(item) = self
            .review_selected
            .and_then(|i| self.review_items.iter().find(|it| it.index == i))
        else {
            return;
        };
        let Some(sample) = self.project.samples().get(item.index) else {
            return;
        };
        let want = (sample.token.clone(), item.revision);
        if self.review.shown.as_ref() != Some(&want) {
            self.review.switch_to(&want.0, want.1);
            self.loader
                .request(sample.token.clone(), self.project.image_path(sample));
        }
    }

    /// The decoded image for the revision under review: load its mask and the previous
    /// revision's, then hand all three to the view.
    pub(super) fn review_image_ready(&mut self, ctx: &egui::Context, img: &DecodedImage) {
        let Some((token, rev)) = self.review.shown.clone() else {
            return;
        };
        let Ok(wf) = &self.workflow else {
            return;
        };
        let flow = wf.state().sample(&token);
        let find = |n: u32| flow.and_then(|f| f.revisions.iter().find(|r| r.number == n));
        let load = |n: u32| find(n).map(|r| wf.masks().get(&r.mask));
        match load(rev) {
            Some(Ok(mask)) if [mask.width(), mask.height()] == [img.width, img.height] => {
                let previous = match rev.checked_sub(1).and_then(load) {
                    Some(Ok(p)) => Some(p),
                    _ => None,
                };
                self.review.image_ready(
                    ctx,
                    [img.width, img.height],
                    &img.rgba,
                    &mask,
                    previous.as_ref(),
                );
            }
            Some(Ok(mask)) => self.review.image_failed(format!(
                "revision {rev}'s mask is {} x {}, the image {} x {}",
                mask.width(),
                mask.height(),
                img.width,
                img.height
            )),
            Some(Err(e)) => self
                .review
                .image_failed(format!("revision {rev}'s mask cannot be read: {e}")),
            None => self
                .review
                .image_failed(format!("{token} has no revision {rev}")),
        }
    }

    /// The review queue on the left and the revision in the middle.
    pub(super) fn review_panels(&mut self, ui: &mut egui::Ui) {
        let mut clicked = None;
        egui::Panel::left("review_queue")
            .default_size(300.0)
            .show(ui, |ui| {
                clicked = review::queue_panel(
                    ui,
                    self.project.samples(),
                    &self.review_items,
                    &mut self.review_scope,
                    self.review_selected,
                );
            });
        if let Some(i) = clicked {
            self.review_selected = Some(i);
            self.sync_review_request();
        }
        let token = self
            .review_selected
            .and_then(|i| self.project.samples().get(i))
            .map(|s| s.token.clone());
        self.history_panel(ui, token.as_deref());
        let mut actions = Vec::new();
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Some(item) = self
                .review_selected
                .and_then(|i| self.review_items.iter().find(|it| it.index == i))
            else {
                let reviewer = self
                    .workflow
                    .as_ref()
                    .is_ok_and(|wf| wf.state().has_role(&self.user, Role::Reviewer));
                ui.add_space(40.0);
                ui.vertical_centered(|ui| {
                    ui.heading("Nothing to review");
                    if reviewer {
                        ui.label(
                            "Revisions appear here when they are submitted and await your vote.",
                        );
                    } else {
                        // Say why, or a non-reviewer waits for a queue that never fills.
                        ui.label(format!(
                            "{} is not a reviewer on this project's roster: votes would be \
                             refused. Open the project as a reviewer (Projects…), or ask a \
                             maintainer to add the role (the Dashboard's Team and settings tab).",
                            self.user
                        ));
                    }
                });
                return;
            };
            let (Some(sample), Ok(wf)) = (self.project.samples().get(item.index), &self.workflow)
            else {
                return;
            };
            let flow = wf.state().sample(&sample.token);
            let rev = flow.and_then(|f| f.latest());
            let can_vote = match wf.read_only() {
                Some(why) => Err(format!("read-only: {why}")),
                None => Ok(()),
            };
            actions = self.review.show(
                ui,
                Showing {
                    sample,
                    revision: item.revision,
                    author: &item.author,
                    time_spent: rev.map_or(0.0, |r| r.time_spent),
                    visible_votes: wf.state().visible_votes(&sample.token, &self.user),
                    votes_cast: rev.map_or(0, |r| r.votes.len()),
                    can_vote,
                },
            );
        });
        for action in actions {
            match action {
                ReviewAction::Vote {
                    verdict,
                    comment,
                    pins,
                    scribbles,
                } => self.cast_vote(verdict, &comment, pins, scribbles),
                ReviewAction::Message { text, error } => self.notice = Some(Notice { text, error }),
            }
        }
    }

    /// One vote through the engine; on success the next revision opens at once.
    fn cast_vote(
        &mut self,
        verdict: Verdict,
        comment: &str,
        pins: Vec<crate::core::workflow::Pin>,
        scribbles: Vec<crate::core::workflow::Scribble>,
    ) {
        let Some((token, revision)) = self.review.shown.clone() else {
            return;
        };
        let result = match &mut self.workflow {
            Ok(wf) => wf
                .vote_marked(&token, revision, verdict, comment, pins, scribbles)
                .map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        };
        self.notice = Some(match result {
            Ok(_) => {
                let did = match verdict {
                    Verdict::Accept => "accepted",
                    Verdict::SendBack => "sent back",
                };
                // Move on: the next item in the queue as it was, else the first.
                let index = self.project.sample_index(&token);
                let pos = self
                    .review_items
                    .iter()
                    .position(|it| Some(it.index) == index);
                let next = pos
                    .and_then(|p| self.review_items.get(p + 1))
                    .map(|it| it.index);
                self.review_selected = next;
                Notice {
                    text: format!("{did} revision {revision} of {token}"),
                    error: false,
                }
            }
            Err(e) => Notice {
                text: format!("vote not recorded: {e}"),
                error: true,
            },
        });
    }
}
