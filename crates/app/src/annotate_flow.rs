//! The shell's side of annotating: the filtered queue and the selected sample, which
//! image is asked for, what mask editing starts from (draft, latest revision, or empty),
//! submit and category changes through the workflow engine, and the annotate view's
//! panels and status bar.

use std::sync::Arc;
use std::time::Instant;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::queue::{self, QueueFilter, SampleFacts};
use regseg_core::sample::Sample;
use regseg_core::sample_state::SampleState;
use regseg_plan::for_sample;
use regseg_workflow::notes::{decided_rounds, last_round_notes};
use regseg_workflow::{EventKind, rules};

use super::annotate::view::{Action, AnnotateView, ImageSlot, Start};
use super::commands::Command;
use super::draft_flow::{DraftMark, Drafts};
use super::image_loader::DecodedImage;
use super::plan_overlay::{PlanInput, RegionInput};
use super::preannotate_flow::{PreAction, PreannotateFlow};
use super::proposals::Request;
use super::{HistoryPanel, Lasts, Workspace, queue_view, short_time};

#[derive(Default)]
pub(super) struct AnnotateFlow {
    /// The sample shown (index into the project's samples).
    pub(super) selected: usize,
    filter: QueueFilter,
    /// The filtered queue (indices into the project's samples), and what it was built
    /// from: the filter and the number of events folded.
    queue: Vec<usize>,
    queue_for: Option<(QueueFilter, usize)>,
    /// The view: the image, the mask being edited, tools and overlay style.
    pub(super) view: AnnotateView,
    /// The model's proposals: heatmap, threshold, taking one as the mask.
    pre: PreannotateFlow,
    /// The selection changed since proposals were last asked for.
    moved_to_sample: bool,
    /// The queue list's scroll, following the selection.
    follow: queue_view::Follow,
}

impl AnnotateFlow {
    /// The neighbours in the filtered queue, decoded ahead so N and P show at once.
    fn prefetch_neighbours(&self, ws: &mut Workspace) {
        let Some(pos) = self.queue.iter().position(|&i| i == self.selected) else {
            return;
        };
        let around = [pos + 1, pos + 2, pos.wrapping_sub(1)];
        let items = around
            .iter()
            .filter_map(|&p| self.queue.get(p))
            .filter_map(|&i| ws.project.samples().get(i))
            .map(|s| (s.token.clone(), ws.project.image_path(s)))
            .collect();
        ws.loader.prefetch(items);
    }

    pub(super) fn set_proposal_cache(&mut self, dir: std::path::PathBuf) {
        self.pre.cache_root = Some(dir);
    }

    pub(super) fn set_trusted_code(&mut self, trusted: regseg_workflow::trusted_code::TrustedCode) {
        self.pre.trusted = Some(trusted);
    }

    /// The proposal request for queue entry `index`.
    fn proposal_request(ws: &Workspace, index: usize) -> Option<Request> {
        let s = ws.project.samples().get(index)?;
        Some(Request {
            token: s.token.clone(),
            image: ws.project.image_path(s),
            command: s.command.clone(),
        })
    }

    /// Asks the model for the shown sample's proposal, then the next two in the queue.
    fn request_proposals(&mut self, ctx: &egui::Context, ws: &Workspace) {
        let Some(first) = Self::proposal_request(ws, self.selected) else {
            return;
        };
        let pos = self.queue.iter().position(|&i| i == self.selected);
        let then = pos
            .map(|p| {
                [p + 1, p + 2]
                    .iter()
                    .filter_map(|&q| self.queue.get(q))
                    .filter_map(|&i| Self::proposal_request(ws, i))
                    .collect()
            })
            .unwrap_or_default();
        let settings = ws
            .workflow
            .as_ref()
            .map(|wf| wf.state().settings.clone())
            .unwrap_or_default();
        self.pre
            .request(ctx, ws.project.root(), &settings, first, then);
    }

    /// Why this window cannot edit and submit the selected sample, if it cannot: a
    /// read-only window, a user who is not an annotator, a sample in review or accepted.
    /// The tools, the canvas and Submit are greyed out with it, rather than refusing
    /// after the press (and strokes that could never be submitted are not painted).
    pub(super) fn edit_block(&self, ws: &Workspace) -> Option<String> {
        let wf = match &ws.workflow {
            Ok(wf) => wf,
            Err(e) => return Some(format!("the project's log cannot be read: {e}")),
        };
        if let Some(why) = wf.read_only() {
            return Some(format!("this window is read-only: {why}"));
        }
        let token = ws.token_of(self.selected)?;
        rules::may_submit(wf.state(), &ws.user, &token)
            .err()
            .map(|e| e.to_string())
    }

    /// Takes the shown sample's proposal as the mask (one undo step).
    /// Plans the mask on screen once it has settled (the model's proposal while the mask
    /// is empty and one is shown), when the Plan toggle is on.
    fn update_plan(&mut self, ctx: &egui::Context, samples: &[Sample], sample: &Sample) {
        let view = &mut self.view;
        view.plan.forget_unless(&sample.token);
        let Some(e) = view.editing.as_ref().filter(|_| view.plan.enabled) else {
            return;
        };
        let mask = e.session.mask();
        let map = (mask.count_foreground() == 0)
            .then(|| self.pre.ready_map(&sample.token).map(|m| &**m))
            .flatten();
        // The key changes with every edit, and with the threshold while a map is planned.
        let key = match map {
            Some(_) => (1 << 63) | u64::from(self.pre.threshold.to_bits()),
            None => e.session.edits(),
        };
        let threshold = self.pre.threshold;
        view.plan.update(ctx, (sample.token.clone(), key), || {
            let region = match map {
                Some(m) => RegionInput::Map {
                    map: m.clone(),
                    width: mask.width(),
                    height: mask.height(),
                    threshold,
                },
                None => RegionInput::Mask(mask.clone()),
            };
            Some(PlanInput {
                frame: for_sample::frame_of(samples, sample),
                region,
            })
        });
    }

    fn use_proposal(&mut self, ws: &mut Workspace) {
        if let Some(why) = self.edit_block(ws) {
            ws.say(format!("the proposal was not taken: {why}"), true);
            return;
        }
        let Some(e) = &mut self.view.editing else {
            return;
        };
        let token = e.session.token().to_string();
        let size = [e.session.mask().width(), e.session.mask().height()];
        match self.pre.take(&token, size) {
            Some(mask) => {
                let n = mask.count_foreground();
                e.session.replace_with(&mask);
                ws.say_for(
                    format!(
                        "took the model's proposal at threshold {:.2} ({n} pixels); Ctrl+Z undoes it",
                        self.pre.threshold
                    ),
                    false,
                    Lasts::Edits(e.session.edits()),
                );
            }
            None => ws.say("no proposal for this sample yet: press M first", true),
        }
    }

    /// Asks for the selected sample's image when the selection changed.
    pub(super) fn sync_image_request(&mut self, ws: &mut Workspace, drafts: &mut Drafts) {
        let Some(sample) = ws.project.samples().get(self.selected) else {
            return;
        };
        if self.view.shown.as_deref() != Some(sample.token.as_str()) {
            let (token, path) = (sample.token.clone(), ws.project.image_path(sample));
            // What was painted on the sample being left is kept as its draft.
            drafts.autosave(self.view.editing.as_ref(), true);
            // The last sample's news (a submit, a refusal) is not this one's.
            if self.view.shown.is_some() {
                ws.notice = None;
            }
            self.view.switch_to(&token);
            drafts.mark = None;
            ws.loader.request(token, path);
            self.prefetch_neighbours(ws);
            self.moved_to_sample = true;
        }
    }

    /// The loader's answer for `key`: editing starts if it is the sample shown (a late
    /// answer for a sample no longer shown is dropped).
    pub(super) fn image_answered(
        &mut self,
        ctx: &egui::Context,
        ws: &mut Workspace,
        drafts: &mut Drafts,
        key: &str,
        result: Result<Arc<DecodedImage>, String>,
    ) {
        if self.view.shown.as_deref() != Some(key) {
            return;
        }
        match result {
            Ok(img) => {
                // The last sample's textures were freed frames ago: give that memory back.
                super::memory::release_freed();
                let size = [img.width, img.height];
                let start = start_for(ws, drafts, key, size);
                self.view.image_ready(ctx, key, size, &img.rgba, start);
                let edits = self.view.editing.as_ref().map_or(0, |e| e.session.edits());
                drafts.mark = Some(DraftMark {
                    token: key.to_string(),
                    sent_edits: edits,
                    sent_at: Instant::now(),
                    saved_at: None,
                });
            }
            Err(message) => self.view.image_failed(message),
        }
    }

    fn select(&mut self, ws: &Workspace, index: usize) {
        if index < ws.project.samples().len() {
            self.selected = index;
        }
    }

    /// Submits the mask on screen as the sample's next revision through the workflow.
    fn submit(&mut self, ws: &mut Workspace, drafts: &mut Drafts) {
        let result = self.try_submit(ws, drafts);
        ws.say_result(result);
    }

    fn try_submit(&mut self, ws: &mut Workspace, drafts: &mut Drafts) -> Result<String, String> {
        let wf = ws
            .workflow
            .as_mut()
            .map_err(|e| format!("cannot submit: {e}"))?;
        let editing = self
            .view
            .editing
            .as_mut()
            .ok_or("cannot submit: this sample's image is not shown")?;
        editing.session.end_stroke();
        let token = editing.session.token().to_string();
        let category = wf
            .category_of(&token)
            .ok_or_else(|| format!("cannot submit: no sample {token} in the workflow"))?;
        let source = self.pre.source_of(&token, editing.session.mask());
        let event = wf
            .submit_replying(
                &token,
                editing.session.mask(),
                category,
                source,
                editing.session.elapsed_secs(),
                &editing.reply,
            )
            .map_err(|e| format!("not submitted: {e}"))?;
        editing.reply.clear();
        self.pre.submitted(&token);
        let EventKind::Submit { revision, .. } = event.kind else {
            return Err("the workflow answered a submit with another event".into());
        };
        editing.session.submitted(revision);
        drafts.submitted(&token, editing.session.edits());
        Ok(format!("submitted revision {revision} of {token}"))
    }

    fn set_category(&mut self, ws: &mut Workspace, category: Category) {
        let Some(token) = ws.token_of(self.selected) else {
            return;
        };
        let result = match &mut ws.workflow {
            Ok(wf) => wf.set_category(&token, category).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        };
        ws.say_result(
            result
                .map(|_| format!("category of {token} set to {}", category.label()))
                .map_err(|e| format!("category not changed: {e}")),
        );
    }

    /// Deletes the current sample's draft and reloads it from its latest revision.
    fn discard_draft(&mut self, ws: &mut Workspace, drafts: &mut Drafts) {
        let Some(token) = self
            .view
            .editing
            .as_ref()
            .map(|e| e.session.token().to_string())
        else {
            return;
        };
        drafts.discard(&token);
        // Forget the sample so the next frame loads it afresh (the image is cached).
        self.view.shown = None;
        ws.say(format!("discarded your draft of {token}"), false);
    }

    /// Rebuilds the queue when the filter or the workflow changed since the last build.
    pub(super) fn refresh_queue(&mut self, ws: &Workspace) {
        let events = ws
            .workflow
            .as_ref()
            .map(|wf| wf.state().events)
            .unwrap_or(0);
        let key = (self.filter.clone(), events);
        if self.queue_for.as_ref() == Some(&key) {
            return;
        }
        let wf = ws.workflow.as_ref().ok();
        let user = ws.user.as_str();
        self.queue = queue::build(
            ws.project.samples(),
            |s| {
                let flow = wf.and_then(|wf| wf.state().sample(&s.token));
                let state = flow.map(|f| f.state).unwrap_or(SampleState::Unannotated);
                SampleFacts {
                    state,
                    category: wf
                        .and_then(|wf| wf.category_of(&s.token))
                        .unwrap_or(s.suggested_category),
                    own_rework: state == SampleState::NeedsRework
                        && flow
                            .and_then(|f| f.latest())
                            .is_some_and(|r| r.author == user),
                }
            },
            &self.filter,
        );
        if let Some(wf) = wf {
            let queue = std::mem::take(&mut self.queue);
            self.queue =
                regseg_workflow::team_queue::annotate(ws.project.samples(), wf, user, queue);
        }
        self.queue_for = Some(key);
    }

    /// Shortcuts that act on the sample: navigation, undo/redo, submit; then the view's.
    /// Plain-letter shortcuts stay out of the way while a text field is being typed in.
    pub(super) fn handle_keys(
        &mut self,
        ctx: &egui::Context,
        ws: &mut Workspace,
        drafts: &mut Drafts,
    ) {
        let next = Command::NextSample.consume(ctx);
        let prev = Command::PreviousSample.consume(ctx);
        // Redo first: Ctrl+Z also matches Ctrl+Shift+Z (extra Shift is ignored).
        let redo = Command::Redo.presses(ctx);
        let undo = Command::Undo.presses(ctx);
        let submit = Command::Submit.consume(ctx);
        let preannotate = Command::Preannotate.consume(ctx);
        let use_proposal = Command::UseProposal.consume(ctx);
        // N and P move through the queue as filtered, not through every sample.
        if let Some(i) = (next || prev)
            .then(|| queue::step(&self.queue, self.selected, next))
            .flatten()
        {
            self.select(ws, i);
        }
        let editable = self.edit_block(ws).is_none();
        if let Some(e) = &mut self.view.editing
            && editable
        {
            // Every press counts: three quick Ctrl+Z in one slow frame undo three strokes.
            for _ in 0..redo {
                e.session.redo();
            }
            for _ in 0..undo {
                e.undo();
            }
        }
        self.view.handle_keys(ctx);
        if preannotate {
            self.request_proposals(ctx, ws);
        }
        if use_proposal {
            self.use_proposal(ws);
        }
        if submit {
            self.submit(ws, drafts);
        }
    }

    /// The annotate view's part of the status bar.
    pub(super) fn status(&self, ui: &mut egui::Ui, ws: &Workspace, drafts: &Drafts) {
        if let Some(s) = ws.project.samples().get(self.selected) {
            // The position in the queue as filtered, the order N and P follow.
            let n = self.queue.len();
            match self.queue.iter().position(|&i| i == self.selected) {
                Some(at) => ui.label(format!("sample {} ({}/{n})", s.token, at + 1)),
                None => ui.label(format!("sample {} (not in the queue of {n})", s.token)),
            };
            ui.label(format!("split {}", s.split));
            if let Ok(wf) = &ws.workflow {
                ui.label(format!("state {}", wf.state().state_of(&s.token).id()));
            }
        }
        let view = &self.view;
        if let Some(e) = &view.editing {
            ui.label(match e.session.base_revision() {
                Some(r) => format!("revision {r}"),
                None => "no revision yet".to_string(),
            });
        }
        let image_state = match &view.image {
            None | Some(ImageSlot::Loading) => "image loading…".to_string(),
            Some(ImageSlot::Ready(_, [w, h])) => format!("image {w} x {h}"),
            Some(ImageSlot::Failed(_)) => "image unavailable".to_string(),
        };
        ui.label(image_state);
        if let Some(zoom) = view.zoom() {
            ui.label(format!("zoom {:.0} %", zoom * 100.0));
        }
        let tools = &view.tools;
        ui.label(if tools.tool.is_brush() {
            format!("{} {}", tools.tool.label().to_lowercase(), tools.radius)
        } else {
            tools.tool.label().to_lowercase()
        });
        if let Some([x, y]) = view.hover {
            ui.label(format!("x {x} y {y}"));
        }
        if let (Some(m), Some(e)) = (&drafts.mark, &view.editing) {
            if !drafts.writes() {
                ui.label("drafts off (read-only)");
            } else if e.session.edits() != m.sent_edits {
                ui.label("draft unsaved");
            } else if let Some(at) = &m.saved_at {
                ui.label(format!("draft saved {}", short_time(at)));
            }
        }
    }

    /// The queue on the left and the sample being annotated in the middle.
    pub(super) fn panels(
        &mut self,
        ui: &mut egui::Ui,
        ws: &mut Workspace,
        drafts: &mut Drafts,
        history: &mut HistoryPanel,
    ) {
        let mut clicked = None;
        egui::Panel::left("queue")
            .default_size(300.0)
            .show(ui, |ui| {
                let workflow = ws.workflow.as_ref().ok();
                let state_of = |token: &str| {
                    workflow
                        .map(|wf| wf.state().state_of(token).id())
                        .unwrap_or("?")
                };
                clicked = queue_view::show(
                    ui,
                    ws.project.samples(),
                    &self.queue,
                    &mut self.filter,
                    &state_of,
                    self.selected,
                    &mut self.follow,
                );
            });
        if let Some(i) = clicked {
            self.select(ws, i);
            self.sync_image_request(ws, drafts);
        }
        let token = ws.token_of(self.selected);
        let backdrop = match &self.view.image {
            Some(ImageSlot::Ready(t, _)) => Some(t.id()),
            _ => None,
        };
        history.show(ui, ws, token.as_deref(), backdrop);
        let ctx = ui.ctx().clone();
        self.pre.poll(&ctx);
        if std::mem::take(&mut self.moved_to_sample) && self.pre.active() {
            self.request_proposals(&ctx, ws);
        }
        let mut actions = Vec::new();
        let mut pre_action = PreAction::None;
        let block = self.edit_block(ws);
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Some(sample) = ws.project.samples().get(self.selected) else {
                ui.label("This project has no samples.");
                return;
            };
            pre_action =
                self.pre
                    .toolbar(ui, &sample.token, block.as_deref(), ws.project.file.imagery);
            let size = self.view.editing.as_ref().map(|e| {
                let m = e.session.mask();
                [m.width(), m.height()]
            });
            let proposal = self.pre.heatmap_for(ui.ctx(), &sample.token, size);
            self.view.heatmap = proposal.map(|p| p.0);
            self.view.proposal_outline = proposal.map(|p| p.1);
            self.view.prior = self.pre.ready_map(&sample.token).cloned();
            self.view.proposal_taken = self.pre.taken_mask(&sample.token);
            let category = ws
                .workflow
                .as_ref()
                .ok()
                .and_then(|wf| wf.category_of(&sample.token))
                .unwrap_or(sample.suggested_category);
            self.update_plan(ui.ctx(), ws.project.samples(), sample);
            actions = self.view.show(ui, sample, category, block.as_deref());
        });
        match pre_action {
            PreAction::None => {}
            PreAction::Request => self.request_proposals(&ctx, ws),
            PreAction::Cancel => {
                self.pre.cancel();
                ws.say("pre-annotation cancelled", false);
            }
            PreAction::UseProposal => self.use_proposal(ws),
        }
        for action in actions {
            match action {
                Action::Submit => self.submit(ws, drafts),
                Action::SetCategory(c) => self.set_category(ws, c),
                Action::DiscardDraft => self.discard_draft(ws, drafts),
                Action::Message { text, error } => ws.say(text, error),
            }
        }
    }
}

/// Where editing starts: the latest revision's mask (outlined as the previous revision),
/// or empty at the image size; with the last decided round's notes; a draft left over
/// (after a crash, a kill or a move to another sample) takes the place of both.
fn start_for(ws: &mut Workspace, drafts: &mut Drafts, token: &str, size: [u32; 2]) -> Start {
    let empty = || Mask::new(size[0], size[1]);
    let Ok(wf) = &ws.workflow else {
        return Start {
            mask: empty(),
            base_revision: None,
            previous: None,
            notes: None,
            rounds: Vec::new(),
            time_spent: 0.0,
            from_draft: false,
        };
    };
    let flow = wf.state().sample(token);
    let notes = flow.and_then(last_round_notes);
    let rounds = flow.map(decided_rounds).unwrap_or_default();
    let latest = flow.and_then(|f| f.latest());
    let mut problem = None;
    let previous = latest.and_then(|r| match wf.masks().get(&r.mask) {
        Ok(m) if [m.width(), m.height()] == size => Some(m),
        Ok(m) => {
            problem = Some(format!(
                "revision {}'s mask is {} x {}, the image {} x {}; starting empty",
                r.number,
                m.width(),
                m.height(),
                size[0],
                size[1]
            ));
            None
        }
        Err(e) => {
            problem = Some(format!(
                "revision {}'s mask cannot be read ({e}); starting empty",
                r.number
            ));
            None
        }
    });
    let base_revision = previous.as_ref().and(latest.map(|r| r.number));
    let latest_number = latest.map(|r| r.number);
    if let Some(p) = problem {
        ws.say(p, true);
    }
    if let Some(draft) = drafts.restore(ws, token, size, latest_number) {
        return Start {
            mask: draft.mask,
            base_revision: draft.base_revision,
            previous,
            notes,
            rounds,
            time_spent: draft.time_spent,
            from_draft: true,
        };
    }
    Start {
        mask: previous.clone().unwrap_or_else(empty),
        base_revision,
        previous,
        notes,
        rounds,
        time_spent: 0.0,
        from_draft: false,
    }
}
