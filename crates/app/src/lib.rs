//! The egui app: small views over core state. Long work runs on worker threads
//! ([`task::Task`]).
//!
//! The shell ([`RegsegApp`]) holds what every view shares, the [`Workspace`] (the open
//! project, the workflow as the user, the image loader, the status-bar notice), and one
//! struct per concern, each owning its fields and methods: [`AnnotateFlow`]
//! (`annotate_flow.rs`), [`Drafts`] (`draft_flow.rs`), [`ReviewFlow`] (`review_flow.rs`),
//! the dashboard, the history panel. A new view adds a struct and a [`View`] variant.

pub mod annotate;
mod annotate_flow;
pub mod commands;
mod counted;
pub mod dashboard;
mod dashboard_flow;
mod draft_flow;
mod draft_writer;
mod history_view;
pub mod image_loader;
pub mod memory;
pub mod plan_overlay;
mod preannotate_flow;
pub mod prefs;
pub mod proposals;
mod queue_view;
pub mod review;
mod review_flow;
pub mod start_view;
pub mod task;
mod user_menu;

use egui::Color32;

use std::time::Duration;

use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_workflow::{Workflow, WorkflowError};

use annotate::coords::ImageTransform;
use annotate::overlay_texture::OverlayStyle;
use annotate::tools::{MAX_RADIUS, MIN_RADIUS, Tools};
use annotate_flow::AnnotateFlow;
use commands::Command;
use draft_flow::Drafts;
use image_loader::{ImageLoader, Loaded};
use prefs::Prefs;
use review_flow::ReviewFlow;
use start_view::{StartAction, StartView};
use user_menu::user_menu;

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
    /// How long it holds.
    lasts: Lasts,
}

/// How long a notice is true.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lasts {
    /// Until another replaces it or the view changes (what an action in this view said).
    View,
    /// As long as the mask being edited has this edit count: "Ctrl+Z undoes it" is
    /// stale after that Ctrl+Z, or after the next stroke.
    Edits(u64),
    /// Until another replaces it (forged lines in the log: true for the whole window).
    Window,
}

/// What every view works on: the open project, as whom, the workflow opened as them, the
/// image loader, and the status bar's last message.
struct Workspace {
    project: Project,
    /// The workflow opened as the user: the folded review state and the write path.
    workflow: Result<Workflow, String>,
    user: String,
    loader: ImageLoader,
    notice: Option<Notice>,
}

impl Workspace {
    fn say(&mut self, text: impl Into<String>, error: bool) {
        self.say_for(text, error, Lasts::View);
    }

    fn say_for(&mut self, text: impl Into<String>, error: bool, lasts: Lasts) {
        self.notice = Some(Notice {
            text: text.into(),
            error,
            lasts,
        });
    }

    /// Drops the notice once what it says is no longer so: `edits` is the edit count of
    /// the mask on screen, `view_changed` whether the view just changed.
    fn expire_notice(&mut self, edits: Option<u64>, view_changed: bool) {
        let stale = match self.notice.as_ref().map(|n| n.lasts) {
            Some(Lasts::Edits(at)) => view_changed || edits != Some(at),
            Some(Lasts::View) => view_changed,
            Some(Lasts::Window) | None => false,
        };
        if stale {
            self.notice = None;
        }
    }

    /// The result of an action as the status bar's message.
    fn say_result(&mut self, result: Result<String, String>) {
        match result {
            Ok(text) => self.say(text, false),
            Err(text) => self.say(text, true),
        }
    }

    fn token_of(&self, index: usize) -> Option<String> {
        self.project.samples().get(index).map(|s| s.token.clone())
    }

    fn notice_label(&self, ui: &mut egui::Ui) {
        if let Some(notice) = &self.notice {
            let colour = if notice.error {
                Color32::from_rgb(255, 110, 110)
            } else {
                Color32::from_rgb(120, 220, 120)
            };
            let text = egui::RichText::new(&notice.text).color(colour);
            ui.add(egui::Label::new(text).truncate());
        }
    }
}

/// The sample history panel on the right, when open.
#[derive(Default)]
struct HistoryPanel {
    view: history_view::HistoryView,
    open: bool,
}

impl HistoryPanel {
    /// `backdrop`: the shown sample's image, drawn under the revisions' thumbnails.
    fn show(
        &mut self,
        ui: &mut egui::Ui,
        ws: &Workspace,
        token: Option<&str>,
        backdrop: Option<egui::TextureId>,
    ) {
        if !self.open {
            return;
        }
        egui::Panel::right("history")
            .default_size(340.0)
            .show(ui, |ui| match (token, &ws.workflow) {
                (Some(token), Ok(wf)) => {
                    self.view
                        .show(ui, token, wf.state(), wf.masks(), &ws.user, backdrop);
                }
                // An open panel says why it is empty rather than showing nothing.
                (None, _) => {
                    ui.heading("History");
                    ui.label("No sample selected: the queue is empty.");
                }
                (Some(_), Err(e)) => {
                    ui.heading("History");
                    ui.label(format!("The project's log cannot be read: {e}"));
                }
            });
    }
}

pub struct RegsegApp {
    ws: Workspace,
    view: View,
    annotate: AnnotateFlow,
    drafts: Drafts,
    review: ReviewFlow,
    dashboard: dashboard::DashboardView,
    history: HistoryPanel,
    /// The start screen, while it is open over the project.
    start: Option<StartView>,
    shortcuts_open: bool,
    /// What is remembered between runs, and where (None: nothing is remembered, as in
    /// tests).
    prefs: Option<(std::path::PathBuf, Prefs)>,
}

impl RegsegApp {
    pub fn new(ctx: &egui::Context, project: Project, user: String) -> RegsegApp {
        let loader = ImageLoader::spawn(
            {
                let ctx = ctx.clone();
                move || ctx.request_repaint()
            },
            image_loader::DEFAULT_CACHE_BYTES,
        );
        let workflow = Workflow::open(&project, Some(&user)).map_err(|e| e.to_string());
        // A read-only window (another instance of this user is open) leaves drafts to it.
        let writable = workflow.as_ref().is_ok_and(|wf| wf.read_only().is_none());
        let untrusted = workflow.as_ref().ok().and_then(Workflow::untrusted_hint);
        let drafts = Drafts::new(ctx, &project, &user, writable);
        // A reviewer who does not annotate lands where their work is.
        let reviews_only = workflow.as_ref().is_ok_and(|wf| {
            let st = wf.state();
            st.has_role(&user, Role::Reviewer) && !st.has_role(&user, Role::Annotator)
        });
        let mut annotate = AnnotateFlow::default();
        // After a crash or kill, open on the sample whose draft was saved last.
        if let Some(i) = drafts.newest().and_then(|t| project.sample_index(&t)) {
            annotate.selected = i;
        }
        RegsegApp {
            ws: Workspace {
                project,
                workflow,
                user,
                loader,
                // Forged or foreign lines say so at once, not only in `regseg verify`.
                notice: untrusted.map(|text| Notice {
                    text,
                    error: true,
                    lasts: Lasts::Window,
                }),
            },
            view: if reviews_only {
                View::Review
            } else {
                View::Annotate
            },
            annotate,
            drafts,
            review: ReviewFlow::default(),
            dashboard: Default::default(),
            history: Default::default(),
            start: None,
            shortcuts_open: false,
            prefs: None,
        }
    }

    /// Remembers this project, its user and the overlay colour in the prefs file at
    /// `path` (recent projects for the start screen; what plain `regseg` opens next).
    pub fn remember_in(&mut self, path: std::path::PathBuf) {
        let (mut prefs, warning) = Prefs::load(&path);
        if let Some(w) = warning {
            self.ws.say(w, true);
        }
        prefs.opened(self.ws.project.root(), &self.ws.user);
        if let Some([r, g, b, a]) = prefs.overlay_rgba {
            let style = &mut self.annotate.view.style;
            style.colour = Color32::from_rgb(r, g, b);
            // Stored as a byte: back to the slider's two decimals.
            style.opacity = (a as f32 / 255.0 * 100.0).round() / 100.0;
        }
        if let Some(r) = prefs.brush_radius.filter(|r| r.is_finite()) {
            self.annotate.view.tools.radius = r.clamp(MIN_RADIUS, MAX_RADIUS);
        }
        self.prefs = Some((path, prefs));
        self.save_prefs();
    }

    /// The overlay colour and brush size as the prefs file holds them.
    fn remembered_look(&self) -> (Option<[u8; 4]>, Option<f32>) {
        let style = &self.annotate.view.style;
        let [r, g, b, _] = style.colour.to_srgba_unmultiplied();
        let rgba = [r, g, b, (style.opacity * 255.0) as u8];
        (Some(rgba), Some(self.annotate.view.tools.radius))
    }

    /// Saves the prefs once the brush size or the overlay changed and no button is held
    /// (a slider being dragged is saved when it is let go), so a crash keeps them too.
    fn save_prefs_if_changed(&mut self, ctx: &egui::Context) {
        let look = self.remembered_look();
        let Some((_, prefs)) = &self.prefs else {
            return;
        };
        let changed = (prefs.overlay_rgba, prefs.brush_radius) != look;
        if changed && !ctx.input(|i| i.pointer.any_down()) {
            self.save_prefs();
        }
    }

    fn save_prefs(&mut self) {
        let (overlay_rgba, brush_radius) = self.remembered_look();
        let Some((path, prefs)) = &mut self.prefs else {
            return;
        };
        prefs.overlay_rgba = overlay_rgba;
        prefs.brush_radius = brush_radius;
        if let Err(e) = prefs.save(path) {
            self.ws.say(format!("preferences not saved: {e}"), true);
        }
    }

    /// Opens the start screen (choose project and user, or import a new project).
    pub fn show_start_screen(&mut self) {
        let recent = self
            .prefs
            .as_ref()
            .map(|(_, p)| p.recent.clone())
            .unwrap_or_default();
        self.start = Some(StartView::new(
            Some(self.ws.project.root()),
            &self.ws.user,
            recent,
        ));
    }

    /// The start screen while it is open (tests replace what its import runs).
    pub fn start_screen_mut(&mut self) -> Option<&mut StartView> {
        self.start.as_mut()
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

    /// Reopens this project as `user` (a roster member chosen in the read-only notice).
    fn become_user(&mut self, ctx: &egui::Context, user: String) {
        let root = self.ws.project.root().to_path_buf();
        if let Err(e) = self.switch_project(ctx, &root, user) {
            self.ws.say(e, true);
        }
    }

    /// The current sample's edits, sent to the draft writer if due (`now`: at once).
    fn autosave(&mut self, now: bool) {
        self.drafts
            .autosave(self.annotate.view.editing.as_ref(), now);
    }

    /// The dashboard's review statistics once computed (for tests).
    pub fn dashboard(&self) -> &dashboard::DashboardView {
        &self.dashboard
    }

    pub fn dashboard_mut(&mut self) -> &mut dashboard::DashboardView {
        &mut self.dashboard
    }

    pub fn dashboard_stats(&self) -> Option<&regseg_workflow::stats::WorkflowStats> {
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
            // What the last view said (a refusal, a result) is not about this one.
            self.ws.expire_notice(None, true);
            // The list is of the view it was opened over.
            self.shortcuts_open = false;
        }
    }

    /// The revision the review view shows (sample token, revision number).
    pub fn review_shown(&self) -> Option<(&str, u32)> {
        self.review.shown()
    }

    /// Opens on the sample with `token` (for `regseg gui --sample`); an unknown token is
    /// said in the status bar and the queue's first sample is shown.
    pub fn open_sample(&mut self, token: &str) {
        match self.ws.project.sample_index(token) {
            Some(i) => {
                self.annotate.selected = i;
                self.review.selected = Some(i);
            }
            None => self
                .ws
                .say(format!("no sample {token} in this project"), true),
        }
    }

    pub fn project(&self) -> &Project {
        &self.ws.project
    }

    /// The mask being edited for the current sample (None until its image is shown).
    pub fn current_mask(&self) -> Option<&Mask> {
        self.annotate
            .view
            .editing
            .as_ref()
            .map(|e| e.session.mask())
    }

    /// The plan the shown view draws (the Plan toggle, T), once computed.
    pub fn plan_picture(&self) -> Option<&plan_overlay::PlanPicture> {
        match self.view {
            View::Review => self.review.plan_picture(),
            _ => self.annotate.view.plan.picture(),
        }
    }

    /// The shown sample's superpixels, once the worker has computed them.
    pub fn superpixels(&self) -> Option<&std::sync::Arc<regseg_core::superpixels::Superpixels>> {
        self.annotate.view.editing.as_ref()?.superpixels()
    }

    /// The click tool's prompt on screen (the latest click, even while it is computed).
    pub fn click_prompt(&self) -> Option<&regseg_core::click_region::Prompt> {
        let e = self.annotate.view.editing.as_ref()?;
        e.click.shown(&e.session).map(|c| &c.prompt)
    }

    /// Whether the shown click session started from the model's proposal as taken (for
    /// tests: such a start the clicks may reshape).
    pub fn click_starts_from_proposal(&self) -> Option<bool> {
        let e = self.annotate.view.editing.as_ref()?;
        e.click.shown(&e.session).map(|c| c.start_is_proposal)
    }

    /// Whether the click tool can be used (its context is built) and has no click in flight.
    pub fn click_idle(&self) -> bool {
        self.annotate.view.editing.as_ref().is_some_and(|e| {
            e.click.unavailable().is_none() && !e.click.status(&e.session).computing
        })
    }

    /// The lasso's last polygon while it can be edited (image pixels).
    pub fn editable_polygon(&self) -> Option<&[(f32, f32)]> {
        let e = self.annotate.view.editing.as_ref()?;
        e.session.editable_polygon().map(|p| p.points.as_slice())
    }

    /// The sample whose mask is being edited (None while its image loads or failed).
    pub fn editing_token(&self) -> Option<&str> {
        self.annotate
            .view
            .editing
            .as_ref()
            .map(|e| e.session.token())
    }

    /// Where the canvas drew the image in the last frame (for tests and tools).
    pub fn canvas_transform(&self) -> Option<ImageTransform> {
        self.annotate.view.transform
    }

    /// Keeps model proposals under `dir` instead of the data home's `proposals/` (tests).
    pub fn set_proposal_cache(&mut self, dir: std::path::PathBuf) {
        self.annotate.set_proposal_cache(dir);
    }

    /// Keeps the yeses to TorchScript modules in `trusted` instead of the data home's
    /// (tests).
    pub fn set_trusted_code(&mut self, trusted: regseg_workflow::trusted_code::TrustedCode) {
        self.annotate.set_trusted_code(trusted.clone());
        self.dashboard.model_tab_mut().set_trusted_code(trusted);
    }

    pub fn tools(&self) -> &Tools {
        &self.annotate.view.tools
    }

    pub fn overlay_style(&self) -> &OverlayStyle {
        &self.annotate.view.style
    }

    /// How often edits are autosaved (tests use a short interval).
    pub fn set_autosave_interval(&mut self, every: Duration) {
        self.drafts.autosave_every = every;
    }

    /// Decoded images to the view that asked for them.
    fn receive_images(&mut self, ctx: &egui::Context) {
        for Loaded { key, result } in self.ws.loader.poll() {
            if self.view == View::Review && self.review.shows(&key) {
                self.review.image_answered(ctx, &self.ws, result);
            } else {
                self.annotate
                    .image_answered(ctx, &mut self.ws, &mut self.drafts, &key, result);
            }
        }
    }

    /// Keys every view answers: ? / F1 for the shortcuts, F2 / F3 / F4 for the views,
    /// Ctrl+Q to close.
    fn global_keys(&mut self, ctx: &egui::Context) {
        // Through the window's own close request, so it is kept as any close is.
        if Command::Quit.consume(ctx) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        if Command::ToggleShortcuts.consume(ctx) {
            self.shortcuts_open = !self.shortcuts_open;
        }
        // Escape belongs to the list while it is open (the lasso's cancel otherwise).
        if self.shortcuts_open && Command::CloseShortcuts.consume(ctx) {
            self.shortcuts_open = false;
        }
        for (command, view) in [
            (Command::ViewAnnotate, View::Annotate),
            (Command::ViewReview, View::Review),
            (Command::ViewDashboard, View::Dashboard),
        ] {
            if command.consume(ctx) {
                self.set_view(view);
            }
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("regseg");
            let mut view = self.view;
            for (v, label, command) in [
                (View::Annotate, "Annotate", Command::ViewAnnotate),
                (View::Review, "Review", Command::ViewReview),
                (View::Dashboard, "Dashboard", Command::ViewDashboard),
            ] {
                ui.selectable_value(&mut view, v, label)
                    .on_hover_text(command.hint(ui.ctx()));
            }
            self.set_view(view);
            ui.separator();
            let ws = &self.ws;
            // The name alone: "project project" read oddly for a project named "project".
            ui.label(format!(
                "{} · {}",
                ws.project.file.name,
                counted::counted(ws.project.samples().len(), "sample")
            ))
            .on_hover_text(format!("project folder {}", ws.project.root().display()));
            let switch_to = user_menu(ui, ws);
            match &ws.workflow {
                Ok(wf) => {
                    if let Some(why) = wf.read_only() {
                        let text = match why {
                            // Said in full, with the names to work as, in the bar below.
                            WorkflowError::NotAMember { .. } => "read-only".to_string(),
                            why => format!("read-only: {why}"),
                        };
                        ui.colored_label(Color32::from_rgb(255, 170, 0), text);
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
                ui.toggle_value(&mut self.history.open, "History")
                    .on_hover_text("the sample's rounds, votes and comments");
                if ui
                    .button("Projects…")
                    .on_hover_text("open another project, change user, or import")
                    .clicked()
                {
                    self.show_start_screen();
                }
            });
            if let Some(user) = switch_to {
                let ctx = ui.ctx().clone();
                self.become_user(&ctx, user);
            }
        });
    }

    /// One line, whatever it holds: a bar that wrapped would move the canvas under the
    /// pointer mid-stroke. The message takes the room left and is elided, in full on hover.
    fn status_bar(&self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            match self.view {
                View::Annotate => self.annotate.status(ui, &self.ws, &self.drafts),
                View::Review => self.review.status(ui),
                View::Dashboard => {}
            }
            self.ws.notice_label(ui);
        });
    }

    /// The status bar's fixed height: one line of widgets, the panel's margins and line.
    fn status_bar_height(ui: &egui::Ui) -> f32 {
        let line = ui
            .spacing()
            .interact_size
            .y
            .max(ui.text_style_height(&egui::TextStyle::Body));
        line + 8.0
    }
}

impl eframe::App for RegsegApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
        // The window's close button, Alt+F4 or the window manager: keep everything now,
        // in the frame that saw the request, not only in `on_exit` (the process may be
        // gone before it runs, and a kill never reaches it).
        if ui.ctx().input(|i| i.viewport().close_requested()) {
            self.keep_state();
        }
    }

    fn on_exit(&mut self) {
        self.keep_state();
    }
}

/// A panic that unwinds through the window (winit panics when the X window is destroyed
/// under it, as `xdotool windowclose` does) never reaches `on_exit`: keep the state while
/// the app is dropped on the way out.
impl Drop for RegsegApp {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.keep_state();
        }
    }
}

impl RegsegApp {
    /// Saves what must outlive the window: the preferences (brush size, overlay colour),
    /// the current sample's edits as its draft, and every draft queued, written.
    fn keep_state(&mut self) {
        self.save_prefs();
        self.autosave(true);
        self.drafts.flush();
    }

    /// One frame of the window.
    fn frame(&mut self, ui: &mut egui::Ui) {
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
        self.drafts.receive(&mut self.ws);
        self.global_keys(&ctx);
        match self.view {
            View::Annotate => {
                self.annotate.refresh_queue(&self.ws);
                self.annotate
                    .handle_keys(&ctx, &mut self.ws, &mut self.drafts);
                self.annotate
                    .sync_image_request(&mut self.ws, &mut self.drafts);
            }
            View::Review => {
                self.review.refresh_queue(&self.ws);
                self.review.keys(&ctx);
                self.review.sync_request(&mut self.ws);
            }
            View::Dashboard => {}
        }
        // A prefetched image is answered at once: show it this frame, not the next.
        self.receive_images(&ctx);

        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui));
        let become_user = self.not_a_member_bar(ui);
        egui::Panel::bottom("status_bar")
            .exact_size(Self::status_bar_height(ui))
            .show(ui, |ui| self.status_bar(ui));
        match self.view {
            View::Annotate => {
                self.annotate
                    .panels(ui, &mut self.ws, &mut self.drafts, &mut self.history)
            }
            View::Review => self.review.panels(ui, &mut self.ws, &mut self.history),
            View::Dashboard => {
                if let Some(token) = dashboard_flow::panel(ui, &mut self.dashboard, &mut self.ws) {
                    self.open_sample(&token);
                    self.set_view(View::Annotate);
                }
            }
        }
        if self.view == View::Annotate {
            let edits = self
                .annotate
                .view
                .editing
                .as_ref()
                .map(|e| e.session.edits());
            self.ws.expire_notice(edits, false);
        }
        commands::window(&ctx, &mut self.shortcuts_open);
        if let Some(user) = become_user {
            self.become_user(&ctx, user);
            return;
        }
        self.autosave(false);
        self.save_prefs_if_changed(&ctx);
        if self.drafts.unsaved(self.annotate.view.editing.as_ref()) {
            // Come back for the autosave even if the user stops moving.
            ctx.request_repaint_after(self.drafts.autosave_every);
        }
    }
    /// For a user who is not on the roster, a bar under the top bar: why nothing can be
    /// written, and the roster's members as buttons, one click from working as one of
    /// them. Answers the member clicked.
    fn not_a_member_bar(&mut self, ui: &mut egui::Ui) -> Option<String> {
        let Ok(wf) = &self.ws.workflow else {
            return None;
        };
        let Some(why @ WorkflowError::NotAMember { .. }) = wf.read_only() else {
            return None;
        };
        let mut chosen = None;
        egui::Panel::top("not_a_member").show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(Color32::from_rgb(255, 170, 0), format!("read-only: {why}."));
                ui.label("Work as:");
                for (name, roles) in &wf.state().roster {
                    if roles.is_empty() {
                        continue;
                    }
                    let roles: Vec<String> = roles
                        .iter()
                        .map(|r| format!("{r:?}").to_lowercase())
                        .collect();
                    if ui
                        .button(name)
                        .on_hover_text(format!(
                            "open this project as {name} ({})",
                            roles.join(", ")
                        ))
                        .clicked()
                    {
                        chosen = Some(name.clone());
                    }
                }
            });
        });
        chosen
    }
}

/// `2026-12-13T10:04:05.123Z` -> `10:04:05` (UTC), for the status bar.
fn short_time(rfc3339: &str) -> &str {
    rfc3339.get(11..19).unwrap_or(rfc3339)
}
