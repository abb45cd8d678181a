//! The shell's side of reviewing: the review queue, which revision is shown, its image and
//! masks, and votes through the workflow engine (refusals shown, nothing written).

use std::sync::Arc;

use regseg_core::project::Role;
use regseg_workflow::Verdict;
use regseg_workflow::notes::own_earlier_notes;
use regseg_workflow::review_queue::{self, ReviewItem};

use super::annotate::view::ImageSlot;
use super::commands::Command;
use super::image_loader::DecodedImage;
use super::review::view::{ReviewAction, ReviewView, Showing};
use super::review::{self, ReviewScope};
use super::{HistoryPanel, Workspace};

#[derive(Default)]
pub(super) struct ReviewFlow {
    view: ReviewView,
    scope: ReviewScope,
    /// The review queue, rebuilt when the scope or the events change, and what it was
    /// built for.
    items: Vec<ReviewItem>,
    built_for: Option<(ReviewScope, usize)>,
    /// The sample (index) whose latest revision is shown.
    pub(super) selected: Option<usize>,
}

impl ReviewFlow {
    /// The revision shown once its image is up (sample token, revision number).
    pub(super) fn shown(&self) -> Option<(&str, u32)> {
        self.view
            .shown
            .as_ref()
            .filter(|_| matches!(self.view.image, Some(ImageSlot::Ready(..))))
            .map(|(t, r)| (t.as_str(), *r))
    }

    /// Whether the revision shown (or loading) is of the sample `token`.
    /// The plan the review view draws (the Plan toggle), once computed.
    pub(super) fn plan_picture(&self) -> Option<&super::plan_overlay::PlanPicture> {
        self.view.plan.picture()
    }

    pub(super) fn shows(&self, token: &str) -> bool {
        self.view.shown.as_ref().is_some_and(|(t, _)| t == token)
    }

    /// Rebuilds the review queue when the scope or the workflow changed.
    pub(super) fn refresh_queue(&mut self, ws: &Workspace) {
        let Ok(wf) = &ws.workflow else {
            self.items.clear();
            return;
        };
        let key = (self.scope, wf.state().events);
        if self.built_for == Some(key) {
            return;
        }
        self.items = match self.scope {
            ReviewScope::AwaitingMe => regseg_workflow::team_queue::review(
                ws.project.samples(),
                wf,
                &ws.user,
                review_queue::awaiting_vote(ws.project.samples(), wf.state(), &ws.user),
            ),
            ReviewScope::AllInReview => {
                review_queue::in_review(ws.project.samples(), wf.state(), None)
            }
        };
        self.built_for = Some(key);
        // The item shown stays while it is in the queue; otherwise the next one opens.
        let still = self
            .selected
            .is_some_and(|i| self.items.iter().any(|it| it.index == i));
        if !still {
            self.selected = self.items.first().map(|it| it.index);
        }
    }

    /// N / P through the review queue.
    pub(super) fn keys(&mut self, ctx: &egui::Context) {
        let next = Command::NextSample.consume(ctx);
        let prev = Command::PreviousSample.consume(ctx);
        if !(next || prev) {
            return;
        }
        let indices: Vec<usize> = self.items.iter().map(|it| it.index).collect();
        let at = self.selected.unwrap_or(usize::MAX);
        if let Some(i) = regseg_core::queue::step(&indices, at, next) {
            self.selected = Some(i);
        }
    }

    fn selected_item(&self) -> Option<&ReviewItem> {
        self.selected
            .and_then(|i| self.items.iter().find(|it| it.index == i))
    }

    /// Asks for the image of the revision to show when it changed.
    pub(super) fn sync_request(&mut self, ws: &mut Workspace) {
        let Some(item) = self.selected_item() else {
            return;
        };
        let Some(sample) = ws.project.samples().get(item.index) else {
            return;
        };
        let want = (sample.token.clone(), item.revision);
        if self.view.shown.as_ref() != Some(&want) {
            self.view.switch_to(&want.0, want.1);
            ws.loader
                .request(sample.token.clone(), ws.project.image_path(sample));
        }
    }

    /// The loader's answer for the revision shown.
    pub(super) fn image_answered(
        &mut self,
        ctx: &egui::Context,
        ws: &Workspace,
        result: Result<Arc<DecodedImage>, String>,
    ) {
        match result {
            Ok(img) => self.image_ready(ctx, ws, &img),
            Err(message) => self.view.image_failed(message),
        }
    }

    /// The decoded image for the revision under review: load its mask and the previous
    /// revision's, then hand all three to the view.
    fn image_ready(&mut self, ctx: &egui::Context, ws: &Workspace, img: &DecodedImage) {
        let Some((token, rev)) = self.view.shown.clone() else {
            return;
        };
        let Ok(wf) = &ws.workflow else {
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
                self.view.image_ready(
                    ctx,
                    [img.width, img.height],
                    &img.rgba,
                    &mask,
                    previous.as_ref(),
                );
            }
            Some(Ok(mask)) => self.view.image_failed(format!(
                "revision {rev}'s mask is {} x {}, the image {} x {}",
                mask.width(),
                mask.height(),
                img.width,
                img.height
            )),
            Some(Err(e)) => self
                .view
                .image_failed(format!("revision {rev}'s mask cannot be read: {e}")),
            None => self
                .view
                .image_failed(format!("{token} has no revision {rev}")),
        }
    }

    /// The review view's part of the status bar.
    pub(super) fn status(&self, ui: &mut egui::Ui) {
        // Once the queue is empty, the last revision shown is no longer under review.
        match self.selected.and(self.view.shown.as_ref()) {
            Some((token, rev)) => ui.label(format!("reviewing {token} revision {rev}")),
            None => ui.label("nothing to review"),
        };
        ui.label(format!("{} in the queue", self.items.len()));
        if let Some(z) = self.view.transform.map(|t| t.scale) {
            ui.label(format!("zoom {:.0} %", z * 100.0));
        }
    }

    /// The review queue on the left and the revision in the middle.
    pub(super) fn panels(
        &mut self,
        ui: &mut egui::Ui,
        ws: &mut Workspace,
        history: &mut HistoryPanel,
    ) {
        let mut clicked = None;
        egui::Panel::left("review_queue")
            .default_size(300.0)
            .show(ui, |ui| {
                clicked = review::queue_panel(
                    ui,
                    ws.project.samples(),
                    &self.items,
                    &mut self.scope,
                    self.selected,
                );
            });
        if let Some(i) = clicked {
            self.selected = Some(i);
            self.sync_request(ws);
        }
        let token = self.selected.and_then(|i| ws.token_of(i));
        let backdrop = match &self.view.image {
            Some(ImageSlot::Ready(t, _)) => Some(t.id()),
            _ => None,
        };
        history.show(ui, ws, token.as_deref(), backdrop);
        let mut actions = Vec::new();
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let selected = self.selected;
            let Some(item) = selected.and_then(|i| self.items.iter().find(|it| it.index == i))
            else {
                nothing_to_review(ui, ws);
                return;
            };
            let (Some(sample), Ok(wf)) = (ws.project.samples().get(item.index), &ws.workflow)
            else {
                return;
            };
            let flow = wf.state().sample(&sample.token);
            let rev = flow.and_then(|f| f.latest());
            let can_vote = match wf.read_only() {
                Some(why) => Err(format!("read-only: {why}")),
                None => Ok(()),
            };
            let showing = Showing {
                sample,
                revision: item.revision,
                author: &item.author,
                time_spent: rev.map_or(0.0, |r| r.time_spent),
                visible_votes: wf.state().visible_votes(&sample.token, &ws.user),
                votes_cast: rev.map_or(0, |r| r.votes.len()),
                can_vote,
                reply: rev.map_or("", |r| r.reply.as_str()),
                own_earlier: flow
                    .map(|f| own_earlier_notes(f, &ws.user, item.revision))
                    .unwrap_or_default(),
            };
            let samples = ws.project.samples();
            self.view.update_plan(ui.ctx(), sample, || {
                regseg_plan::for_sample::frame_of(samples, sample)
            });
            actions = self.view.show(ui, showing);
        });
        for action in actions {
            match action {
                ReviewAction::Vote {
                    verdict,
                    comment,
                    pins,
                    scribbles,
                } => self.cast_vote(ws, verdict, &comment, pins, scribbles),
                ReviewAction::Message { text, error } => ws.say(text, error),
            }
        }
    }

    /// One vote through the engine; on success the next revision opens at once.
    fn cast_vote(
        &mut self,
        ws: &mut Workspace,
        verdict: Verdict,
        comment: &str,
        pins: Vec<regseg_workflow::Pin>,
        scribbles: Vec<regseg_workflow::Scribble>,
    ) {
        let Some((token, revision)) = self.view.shown.clone() else {
            return;
        };
        let result = match &mut ws.workflow {
            Ok(wf) => wf
                .vote_marked(&token, revision, verdict, comment, pins, scribbles)
                .map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        };
        let said = match result {
            Ok(_) => {
                let did = match verdict {
                    Verdict::Accept => "accepted",
                    Verdict::SendBack => "sent back",
                };
                // Move on: the next item in the queue as it was, else the first.
                let index = ws.project.sample_index(&token);
                let pos = self.items.iter().position(|it| Some(it.index) == index);
                self.selected = pos.and_then(|p| self.items.get(p + 1)).map(|it| it.index);
                Ok(format!("{did} revision {revision} of {token}"))
            }
            Err(e) => Err(format!("vote not recorded: {e}")),
        };
        ws.say_result(said);
    }
}

/// The review view with an empty queue: say why, or a non-reviewer waits for a queue that
/// never fills.
fn nothing_to_review(ui: &mut egui::Ui, ws: &Workspace) {
    let reviewer = ws
        .workflow
        .as_ref()
        .is_ok_and(|wf| wf.state().has_role(&ws.user, Role::Reviewer));
    ui.add_space(40.0);
    ui.vertical_centered(|ui| {
        ui.heading("Nothing to review");
        if reviewer {
            ui.label("Revisions appear here when they are submitted and await your vote.");
        } else {
            ui.label(format!(
                "{} is not a reviewer on this project's roster: votes would be \
                 refused. Open the project as a reviewer (Projects…), or ask a \
                 maintainer to add the role (the Dashboard's Team and settings tab).",
                ws.user
            ));
        }
    });
}
