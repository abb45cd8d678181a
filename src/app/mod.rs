//! The egui app: small views over core state. Long work runs on worker threads.

pub mod annotate;
mod counted;
pub mod dashboard;
mod dashboard_flow;
mod draft_flow;
mod draft_writer;
mod history_view;
pub mod image_loader;
pub mod prefs;
mod queue_view;
pub mod review;
mod review_flow;
mod shortcuts;
pub mod start_view;

use egui::{Color32, Key, KeyboardShortcut, Modifiers};

use std::time::{Duration, Instant};

use crate::core::drafts::DraftStore;
use crate::core::mask::Mask;
use crate::core::project::Project;
use crate::core::queue::{self, QueueFilter, SampleFacts};
use crate::core::sample_state::SampleState;
use crate::core::workflow::notes::last_round_notes;
use crate::core::workflow::{EventKind, Source, Workflow};

use annotate::coords::ImageTransform;
use annotate::overlay_texture::OverlayStyle;
use annotate::tools::Tools;
use annotate::view::{Action, AnnotateView, ImageSlot, Start};
use draft_flow::{DraftMark, InFlight};
use draft_writer::DraftWriter;
use image_loader::{ImageLoader, Loaded};
use prefs::Prefs;
use start_view::{StartAction, StartView};

/// The app's views, one at a time (tabs in the top bar).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    #[default]
    Annotate,
    Review,
    Dashboard,
}

/// How often unsaved edits are written as a draft.
pub const AUTOSAVE_EVERY: Duration = Duration::from_secs(3);

/// The last thing the app has to say in the status bar.
struct Notice {
    text: String,
    error: bool,
}

pub struct RegsegApp {
    project: Project,
    /// The workflow opened as the user: the folded review state and the write path.
    workflow: Result<Workflow, String>,
    user: String,
    selected: usize,
    filter: QueueFilter,
    /// The filtered queue (indices into the project's samples), and what it was built
    /// from: the filter and the number of events folded.
    queue: Vec<usize>,
    queue_for: Option<(QueueFilter, usize)>,
    loader: ImageLoader,
    annotate: AnnotateView,
    notice: Option<Notice>,
    shortcuts_open: bool,
    /// The start screen, while it is open over the project.
    start: Option<StartView>,
    view: View,
    /// The review queue (rebuilt when the scope or the events change) and the sample
    /// (index) whose latest revision is shown.
    review: review::view::ReviewView,
    review_scope: review::ReviewScope,
    review_items: Vec<crate::core::review_queue::ReviewItem>,
    review_for: Option<(review::ReviewScope, usize)>,
    review_selected: Option<usize>,
    dashboard: dashboard::DashboardView,
    history: history_view::HistoryView,
    history_open: bool,
    /// Drafts: read here, written by the worker (none in a read-only window).
    draft_store: DraftStore,
    draft_writer: Option<DraftWriter>,
    draft: Option<DraftMark>,
    autosave_every: Duration,
    /// What is remembered between runs, and where (None: nothing is remembered, as in
    /// tests).
    prefs: Option<(std::path::PathBuf, Prefs)>,
    /// A draft just discarded: the reload that follows must not pick it up again before
    /// the writer has deleted it.
    discarded_draft: Option<String>,
    /// Drafts sent to the writer and not yet confirmed (or failed), newest per sample:
    /// coming back to a sample before its save lands, or after a failed save, restores
    /// from here, so nothing painted is lost to the race or the error.
    in_flight: std::collections::HashMap<String, InFlight>,
}

const SUBMIT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Enter);
const UNDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
const REDO: KeyboardShortcut =
    KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);

impl RegsegApp {
    pub fn new(ctx: &egui::Context, project: Project, user: String) -> RegsegApp {
        let wake_ctx = ctx.clone();
        let loader = ImageLoader::spawn(
            move || wake_ctx.request_repaint(),
            image_loader::DEFAULT_CACHE_BYTES,
        );
        let workflow = Workflow::open(&project, Some(&user)).map_err(|e| e.to_string());
        let draft_store = DraftStore::new(&project, &user);
        // A read-only window (another instance of this user is open) leaves drafts to it.
        let writable = workflow.as_ref().is_ok_and(|wf| wf.read_only().is_none());
        let draft_writer = writable.then(|| {
            let ctx = ctx.clone();
            DraftWriter::spawn(draft_store.clone(), move || ctx.request_repaint())
        });
        RegsegApp {
            project,
            workflow,
            user,
            selected: 0,
            filter: QueueFilter::default(),
            queue: Vec::new(),
            queue_for: None,
            loader,
            annotate: AnnotateView::default(),
            notice: None,
            shortcuts_open: false,
            start: None,
            view: View::Annotate,
            review: Default::default(),
            review_scope: Default::default(),
            review_items: Vec::new(),
            review_for: None,
            review_selected: None,
            dashboard: Default::default(),
            history: Default::default(),
            history_open: false,
            draft_store,
            draft_writer,
            draft: None,
            autosave_every: AUTOSAVE_EVERY,
            prefs: None,
            discarded_draft: None,
            in_flight: Default::default(),
        }
        .resume_draft()
    }

    /// Remembers this project, its user and the overlay colour in the prefs file at
    /// `path` (recent projects for the start screen; what plain `regseg` opens next).
    pub fn remember_in(&mut self, path: std::path::PathBuf) {
        let (mut prefs, warning) = Prefs::load(&path);
        if let Some(w) = warning {
            self.notice = Some(Notice {
                text: w,
                error: true,
            });
        }
        prefs.opened(self.project.root(), &self.user);
        if let Some([r, g, b, a]) = prefs.overlay_rgba {
            self.annotate.style.colour = Color32::from_rgb(r, g, b);
            // Stored as a byte: back to the slider's two decimals.
            self.annotate.style.opacity = (a as f32 / 255.0 * 100.0).round() / 100.0;
        }
        self.prefs = Some((path, prefs));
        self.save_prefs();
    }

    fn save_prefs(&mut self) {
        let Some((path, prefs)) = &mut self.prefs else {
            return;
        };
        let [r, g, b, _] = self.annotate.style.colour.to_srgba_unmultiplied();
        prefs.overlay_rgba = Some([r, g, b, (self.annotate.style.opacity * 255.0) as u8]);
        if let Err(e) = prefs.save(path) {
            self.notice = Some(Notice {
                text: format!("preferences not saved: {e}"),
                error: true,
            });
        }
    }

    /// The neighbours in the filtered queue, decoded ahead so N and P show at once.
    fn prefetch_neighbours(&mut self) {
        let Some(pos) = self.queue.iter().position(|&i| i == self.selected) else {
            return;
        };
        let around = [pos + 1, pos + 2, pos.wrapping_sub(1)];
        let items = around
            .iter()
            .filter_map(|&p| self.queue.get(p))
            .filter_map(|&i| self.project.samples().get(i))
            .map(|s| (s.token.clone(), self.project.image_path(s)))
            .collect();
        self.loader.prefetch(items);
    }

    /// Opens the start screen (choose project and user, or import a new project).
    pub fn show_start_screen(&mut self) {
        let recent = self
            .prefs
            .as_ref()
            .map(|(_, p)| p.recent.clone())
            .unwrap_or_default();
        self.start = Some(StartView::new(
            Some(self.project.root()),
            &self.user,
            recent,
        ));
    }

    /// Leaves this project for another (or the same one as another user).
    fn switch_project(
        &mut self,
        ctx: &egui::Context,
        root: &std::path::Path,
        user: String,
    ) -> Result<(), String> {
        let project =
            Project::open(root).map_err(|e| format!("cannot open {}: {e}", root.display()))?;
        // Edits on the sample being left are kept as its draft before the switch.
        self.autosave(true);
        let prefs = self.prefs.take();
        ctx.send_viewport_cmd(egui::ViewportCommand::Title(format!(
            "regseg — {}",
            project.file.name
        )));
        *self = RegsegApp::new(ctx, project, user);
        if let Some((path, _)) = prefs {
            self.remember_in(path);
        }
        Ok(())
    }

    /// The dashboard's review statistics once computed (for tests).
    pub fn dashboard_stats(&self) -> Option<&crate::core::workflow::stats::WorkflowStats> {
        self.dashboard.stats()
    }

    pub fn view(&self) -> View {
        self.view
    }

    /// Switches to another view (the tabs; `regseg gui --view`).
    pub fn set_view(&mut self, view: View) {
        if view != self.view {
            // Edits on the sample being annotated are kept as its draft.
            self.autosave(true);
            self.view = view;
        }
    }

    /// The revision the review view shows (sample token, revision number).
    pub fn review_shown(&self) -> Option<(&str, u32)> {
        self.review
            .shown
            .as_ref()
            .filter(|_| matches!(self.review.image, Some(ImageSlot::Ready(..))))
            .map(|(t, r)| (t.as_str(), *r))
    }

    /// Opens on the sample with `token` (for `regseg gui --sample`); an unknown token is
    /// said in the status bar and the queue's first sample is shown.
    pub fn open_sample(&mut self, token: &str) {
        match self.project.sample_index(token) {
            Some(i) => {
                self.selected = i;
                self.review_selected = Some(i);
            }
            None => {
                self.notice = Some(Notice {
                    text: format!("no sample {token} in this project"),
                    error: true,
                })
            }
        }
    }

    pub fn project(&self) -> &Project {
        &self.project
    }

    /// The mask being edited for the current sample (None until its image is shown).
    pub fn current_mask(&self) -> Option<&Mask> {
        self.annotate.editing.as_ref().map(|e| e.session.mask())
    }

    /// The sample whose mask is being edited (None while its image loads or failed).
    pub fn editing_token(&self) -> Option<&str> {
        self.annotate.editing.as_ref().map(|e| e.session.token())
    }

    /// Where the canvas drew the image in the last frame (for tests and tools).
    pub fn canvas_transform(&self) -> Option<ImageTransform> {
        self.annotate.transform
    }

    pub fn tools(&self) -> &Tools {
        &self.annotate.tools
    }

    pub fn overlay_style(&self) -> &OverlayStyle {
        &self.annotate.style
    }

    /// Asks for the selected sample's image when the selection changed.
    fn sync_image_request(&mut self) {
        let Some(sample) = self.project.samples().get(self.selected) else {
            return;
        };
        if self.annotate.shown.as_deref() != Some(sample.token.as_str()) {
            let (token, path) = (sample.token.clone(), self.project.image_path(sample));
            // What was painted on the sample being left is kept as its draft.
            self.autosave(true);
            // The last sample's news (a submit, a refusal) is not this one's.
            if self.annotate.shown.is_some() {
                self.notice = None;
            }
            self.annotate.switch_to(&token);
            self.draft = None;
            self.loader.request(token, path);
            self.prefetch_neighbours();
        }
    }

    fn receive_images(&mut self, ctx: &egui::Context) {
        for Loaded { key, result } in self.loader.poll() {
            if self.view == View::Review
                && self.review.shown.as_ref().is_some_and(|(t, _)| *t == key)
            {
                match result {
                    Ok(img) => self.review_image_ready(ctx, &img),
                    Err(message) => self.review.image_failed(message),
                }
                continue;
            }
            // A late answer for a sample no longer shown is dropped.
            if self.annotate.shown.as_deref() != Some(key.as_str()) {
                continue;
            }
            match result {
                Ok(img) => {
                    let size = [img.width, img.height];
                    let start = self.start_for(&key, size);
                    self.annotate.image_ready(ctx, &key, size, &img.rgba, start);
                    let edits = self
                        .annotate
                        .editing
                        .as_ref()
                        .map_or(0, |e| e.session.edits());
                    self.draft = Some(DraftMark {
                        token: key.clone(),
                        sent_edits: edits,
                        sent_at: Instant::now(),
                        saved_at: None,
                    });
                }
                Err(message) => self.annotate.image_failed(message),
            }
        }
    }

    /// Where editing starts: the latest revision's mask (outlined as the previous
    /// revision), or empty at the image size; with the last decided round's notes.
    fn start_for(&mut self, token: &str, size: [u32; 2]) -> Start {
        let empty = || Mask::new(size[0], size[1]);
        let Ok(wf) = &self.workflow else {
            return Start {
                mask: empty(),
                base_revision: None,
                previous: None,
                notes: None,
                time_spent: 0.0,
                from_draft: false,
            };
        };
        let flow = wf.state().sample(token);
        let notes = flow.and_then(last_round_notes);
        let latest = flow.and_then(|f| f.latest());
        let previous = latest.and_then(|r| match wf.masks().get(&r.mask) {
            Ok(m) if [m.width(), m.height()] == size => Some(m),
            Ok(m) => {
                self.notice = Some(Notice {
                    text: format!(
                        "revision {}'s mask is {} x {}, the image {} x {}; starting empty",
                        r.number,
                        m.width(),
                        m.height(),
                        size[0],
                        size[1]
                    ),
                    error: true,
                });
                None
            }
            Err(e) => {
                self.notice = Some(Notice {
                    text: format!(
                        "revision {}'s mask cannot be read ({e}); starting empty",
                        r.number
                    ),
                    error: true,
                });
                None
            }
        });
        let base_revision = previous.as_ref().and(latest.map(|r| r.number));
        let latest_number = latest.map(|r| r.number);
        let skip = self.discarded_draft.take_if(|t| t == token).is_some();
        if !skip && let Some(draft) = self.restore_draft(token, size, latest_number) {
            return Start {
                mask: draft.mask,
                base_revision: draft.base_revision,
                previous,
                notes,
                time_spent: draft.time_spent,
                from_draft: true,
            };
        }
        Start {
            mask: previous.clone().unwrap_or_else(empty),
            base_revision,
            previous,
            notes,
            time_spent: 0.0,
            from_draft: false,
        }
    }

    fn select(&mut self, index: usize) {
        if index < self.project.samples().len() {
            self.selected = index;
        }
    }

    /// Submits the mask on screen as the sample's next revision through the workflow.
    fn submit(&mut self) {
        self.notice = Some(match self.try_submit() {
            Ok(text) => Notice { text, error: false },
            Err(text) => Notice { text, error: true },
        });
    }

    fn try_submit(&mut self) -> Result<String, String> {
        let wf = self
            .workflow
            .as_mut()
            .map_err(|e| format!("cannot submit: {e}"))?;
        let editing = self
            .annotate
            .editing
            .as_mut()
            .ok_or("cannot submit: this sample's image is not shown")?;
        editing.session.end_stroke();
        let token = editing.session.token().to_string();
        let category = wf
            .category_of(&token)
            .ok_or_else(|| format!("cannot submit: no sample {token} in the workflow"))?;
        let event = wf
            .submit(
                &token,
                editing.session.mask(),
                category,
                Source::Manual,
                editing.session.elapsed_secs(),
            )
            .map_err(|e| format!("not submitted: {e}"))?;
        let EventKind::Submit { revision, .. } = event.kind else {
            return Err("the workflow answered a submit with another event".into());
        };
        editing.session.submitted(revision);
        let edits = editing.session.edits();
        if let Some(writer) = &self.draft_writer {
            writer.discard(&token);
        }
        self.in_flight.remove(&token);
        if let Some(m) = self.draft.as_mut().filter(|m| m.token == token) {
            m.sent_edits = edits;
            m.saved_at = None;
        }
        Ok(format!("submitted revision {revision} of {token}"))
    }

    fn set_category(&mut self, category: crate::core::category::Category) {
        let Some(token) = self
            .project
            .samples()
            .get(self.selected)
            .map(|s| s.token.clone())
        else {
            return;
        };
        let result = match &mut self.workflow {
            Ok(wf) => wf.set_category(&token, category).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        };
        self.notice = Some(match result {
            Ok(_) => Notice {
                text: format!("category of {token} set to {}", category.label()),
                error: false,
            },
            Err(e) => Notice {
                text: format!("category not changed: {e}"),
                error: true,
            },
        });
    }

    /// Rebuilds the queue when the filter or the workflow changed since the last build.
    fn refresh_queue(&mut self) {
        let events = self
            .workflow
            .as_ref()
            .map(|wf| wf.state().events)
            .unwrap_or(0);
        let key = (self.filter.clone(), events);
        if self.queue_for.as_ref() == Some(&key) {
            return;
        }
        let wf = self.workflow.as_ref().ok();
        let user = self.user.as_str();
        self.queue = queue::build(
            self.project.samples(),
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
        self.queue_for = Some(key);
    }

    /// Keys every view answers: ? / F1 for the shortcuts, F2 / F3 / F4 for the views.
    fn global_keys(&mut self, ctx: &egui::Context) {
        let typing = ctx.egui_wants_keyboard_input();
        let (help, views) = ctx.input_mut(|i| {
            (
                !typing
                    && (i.consume_key(Modifiers::NONE, Key::Questionmark)
                        || i.consume_key(Modifiers::NONE, Key::F1)),
                [
                    (i.consume_key(Modifiers::NONE, Key::F2), View::Annotate),
                    (i.consume_key(Modifiers::NONE, Key::F3), View::Review),
                    (i.consume_key(Modifiers::NONE, Key::F4), View::Dashboard),
                ],
            )
        });
        if help {
            self.shortcuts_open = !self.shortcuts_open;
        }
        if let Some((_, v)) = views.iter().find(|(pressed, _)| *pressed) {
            self.set_view(*v);
        }
    }

    /// Shortcuts that act on the sample: navigation, undo/redo, submit; then the view's.
    fn handle_keys(&mut self, ctx: &egui::Context) {
        // Plain-letter shortcuts stay out of the way while a text field is being typed in.
        let typing = ctx.egui_wants_keyboard_input();
        let (next, prev, redo, undo, submit) = ctx.input_mut(|i| {
            (
                !typing && i.consume_key(Modifiers::NONE, Key::N),
                !typing && i.consume_key(Modifiers::NONE, Key::P),
                // Redo first: Ctrl+Z also matches Ctrl+Shift+Z (extra Shift is ignored).
                i.consume_shortcut(&REDO),
                i.consume_shortcut(&UNDO),
                i.consume_shortcut(&SUBMIT),
            )
        });
        // N and P move through the queue as filtered, not through every sample.
        if let Some(i) = (next || prev)
            .then(|| queue::step(&self.queue, self.selected, next))
            .flatten()
        {
            self.select(i);
        }
        if let Some(e) = &mut self.annotate.editing {
            if redo {
                e.session.redo();
            } else if undo {
                e.session.undo();
            }
        }
        if !typing {
            self.annotate.handle_keys(ctx);
        }
        if submit {
            self.submit();
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("regseg");
            let mut view = self.view;
            for (v, label, key) in [
                (View::Annotate, "Annotate", "F2"),
                (View::Review, "Review", "F3"),
                (View::Dashboard, "Dashboard", "F4"),
            ] {
                ui.selectable_value(&mut view, v, label).on_hover_text(key);
            }
            self.set_view(view);
            ui.separator();
            ui.label(format!(
                "project {} · {} samples",
                self.project.file.name,
                self.project.samples().len()
            ));
            ui.label(format!("user {}", self.user));
            match &self.workflow {
                Ok(wf) => {
                    if let Some(why) = wf.read_only() {
                        ui.colored_label(
                            Color32::from_rgb(255, 170, 0),
                            format!("read-only: {why}"),
                        );
                    }
                }
                Err(e) => {
                    ui.colored_label(
                        Color32::from_rgb(255, 110, 110),
                        format!("workflow unavailable: {e}"),
                    );
                }
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Shortcuts (?)").clicked() {
                    self.shortcuts_open = !self.shortcuts_open;
                }
                ui.toggle_value(&mut self.history_open, "History")
                    .on_hover_text("the sample's rounds, votes and comments");
                if ui
                    .button("Projects…")
                    .on_hover_text("open another project, change user, or import")
                    .clicked()
                {
                    self.show_start_screen();
                }
            });
        });
    }

    fn status_bar(&self, ui: &mut egui::Ui) {
        let n = self.project.samples().len();
        ui.horizontal_wrapped(|ui| {
            if self.view != View::Annotate {
                if self.view == View::Review {
                    match self.review.shown.as_ref() {
                        Some((token, rev)) => ui.label(format!("reviewing {token} revision {rev}")),
                        None => ui.label("nothing to review"),
                    };
                    ui.label(format!("{} in the queue", self.review_items.len()));
                    if let Some(z) = self.review.transform.map(|t| t.scale) {
                        ui.label(format!("zoom {:.0} %", z * 100.0));
                    }
                }
                self.notice_label(ui);
                return;
            }
            if let Some(s) = self.project.samples().get(self.selected) {
                ui.label(format!("sample {} ({}/{})", s.token, self.selected + 1, n));
                ui.label(format!("split {}", s.split));
                if let Ok(wf) = &self.workflow {
                    ui.label(format!("state {}", wf.state().state_of(&s.token).id()));
                }
            }
            if let Some(e) = &self.annotate.editing {
                ui.label(match e.session.base_revision() {
                    Some(r) => format!("revision {r}"),
                    None => "no revision yet".to_string(),
                });
            }
            let image_state = match &self.annotate.image {
                None | Some(ImageSlot::Loading) => "image loading…".to_string(),
                Some(ImageSlot::Ready(_, [w, h])) => format!("image {w} x {h}"),
                Some(ImageSlot::Failed(_)) => "image unavailable".to_string(),
            };
            ui.label(image_state);
            if let Some(zoom) = self.annotate.zoom() {
                ui.label(format!("zoom {:.0} %", zoom * 100.0));
            }
            let tools = &self.annotate.tools;
            ui.label(if tools.tool.is_brush() {
                format!("{} {}", tools.tool.label().to_lowercase(), tools.radius)
            } else {
                tools.tool.label().to_lowercase()
            });
            if let Some([x, y]) = self.annotate.hover {
                ui.label(format!("x {x} y {y}"));
            }
            if let (Some(m), Some(e)) = (&self.draft, &self.annotate.editing) {
                if self.draft_writer.is_none() {
                    ui.label("drafts off (read-only)");
                } else if e.session.edits() != m.sent_edits {
                    ui.label("draft unsaved");
                } else if let Some(at) = &m.saved_at {
                    ui.label(format!("draft saved {}", short_time(at)));
                }
            }
            self.notice_label(ui);
        });
    }

    fn notice_label(&self, ui: &mut egui::Ui) {
        if let Some(notice) = &self.notice {
            let colour = if notice.error {
                Color32::from_rgb(255, 110, 110)
            } else {
                Color32::from_rgb(120, 220, 120)
            };
            ui.colored_label(colour, &notice.text);
        }
    }
}

impl eframe::App for RegsegApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        if let Some(start) = &mut self.start {
            let mut action = None;
            egui::CentralPanel::default_margins().show(ui, |ui| action = start.show(ui));
            match action {
                Some(StartAction::Open { root, user }) => {
                    if let Err(e) = self.switch_project(&ctx, &root, user)
                        && let Some(start) = &mut self.start
                    {
                        start.say(e, true);
                    }
                }
                Some(StartAction::Close) => self.start = None,
                None => {}
            }
            return;
        }
        self.receive_images(&ctx);
        self.receive_drafts();
        self.global_keys(&ctx);
        match self.view {
            View::Annotate => {
                self.refresh_queue();
                self.handle_keys(&ctx);
                self.sync_image_request();
            }
            View::Review => {
                self.refresh_review_queue();
                self.review_keys(&ctx);
                self.sync_review_request();
            }
            View::Dashboard => {}
        }
        // A prefetched image is answered at once: show it this frame, not the next.
        self.receive_images(&ctx);

        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status_bar").show(ui, |ui| self.status_bar(ui));
        match self.view {
            View::Annotate => self.annotate_panels(ui),
            View::Review => self.review_panels(ui),
            View::Dashboard => self.dashboard_panel(ui),
        }
        shortcuts::window(&ctx, &mut self.shortcuts_open);
        self.autosave(false);
        if self
            .draft
            .as_ref()
            .zip(self.annotate.editing.as_ref())
            .is_some_and(|(m, e)| e.session.edits() != m.sent_edits)
        {
            // Come back for the autosave even if the user stops moving.
            ctx.request_repaint_after(self.autosave_every);
        }
    }

    fn on_exit(&mut self) {
        self.save_prefs();
        self.autosave(true);
        if let Some(writer) = &mut self.draft_writer {
            writer.flush();
        }
    }
}

impl RegsegApp {
    /// The history of `token` in a panel on the right, when open.
    fn history_panel(&mut self, ui: &mut egui::Ui, token: Option<&str>) {
        let (true, Some(token), Ok(wf)) = (self.history_open, token, &self.workflow) else {
            return;
        };
        egui::Panel::right("history")
            .default_size(340.0)
            .show(ui, |ui| {
                self.history
                    .show(ui, token, wf.state(), wf.masks(), &self.user);
            });
    }

    /// The queue on the left and the sample being annotated in the middle.
    fn annotate_panels(&mut self, ui: &mut egui::Ui) {
        let mut clicked = None;
        egui::Panel::left("queue")
            .default_size(300.0)
            .show(ui, |ui| {
                let workflow = self.workflow.as_ref().ok();
                let state_of = |token: &str| {
                    workflow
                        .map(|wf| wf.state().state_of(token).id())
                        .unwrap_or("?")
                };
                clicked = queue_view::show(
                    ui,
                    self.project.samples(),
                    &self.queue,
                    &mut self.filter,
                    &state_of,
                    self.selected,
                );
            });
        if let Some(i) = clicked {
            self.select(i);
            self.sync_image_request();
        }
        let token = self
            .project
            .samples()
            .get(self.selected)
            .map(|s| s.token.clone());
        self.history_panel(ui, token.as_deref());
        let mut actions = Vec::new();
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Some(sample) = self.project.samples().get(self.selected) else {
                ui.label("This project has no samples.");
                return;
            };
            let wf = self.workflow.as_ref().ok();
            let category = wf
                .and_then(|wf| wf.category_of(&sample.token))
                .unwrap_or(sample.suggested_category);
            let read_only = wf.is_none_or(|wf| wf.read_only().is_some());
            actions = self.annotate.show(ui, sample, category, read_only);
        });
        for action in actions {
            match action {
                Action::Submit => self.submit(),
                Action::SetCategory(c) => self.set_category(c),
                Action::DiscardDraft => self.discard_draft(),
                Action::Message { text, error } => self.notice = Some(Notice { text, error }),
            }
        }
    }
}

/// `2026-12-13T10:04:05.123Z` -> `10:04:05` (UTC), for the status bar.
fn short_time(rfc3339: &str) -> &str {
    rfc3339.get(11..19).unwrap_or(rfc3339)
}
