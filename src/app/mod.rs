//! The egui app: small views over core state. Long work runs on worker threads.

pub mod annotate;
pub mod image_loader;
pub mod prefs;
mod queue_view;

use egui::{Color32, Key, KeyboardShortcut, Modifiers, RichText, TextureHandle, TextureOptions};

use crate::core::mask::Mask;
use crate::core::project::Project;
use crate::core::queue::{self, QueueFilter, SampleFacts};
use crate::core::sample_state::SampleState;
use crate::core::workflow::{EventKind, Source, Workflow};

use annotate::coords::ImageTransform;
use annotate::overlay_texture::{self, OverlayTexture};
use annotate::session::EditSession;
use annotate::tools::Tools;
use image_loader::{ImageLoader, Loaded};

/// What the canvas shows for the current sample.
enum ImageSlot {
    Loading,
    Ready(TextureHandle, [u32; 2]),
    Failed(String),
}

/// The mask being edited and its texture; they exist together, once the image is shown.
struct Editing {
    session: EditSession,
    overlay: OverlayTexture,
}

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
    /// The token the image slot belongs to.
    shown: Option<String>,
    image: ImageSlot,
    editing: Option<Editing>,
    tools: Tools,
    notice: Option<Notice>,
    /// Where the canvas drew the image last frame, and the pixel under the pointer.
    transform: Option<ImageTransform>,
    hover: Option<[u32; 2]>,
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
        RegsegApp {
            project,
            workflow,
            user,
            selected: 0,
            filter: QueueFilter::default(),
            queue: Vec::new(),
            queue_for: None,
            loader,
            shown: None,
            image: ImageSlot::Loading,
            editing: None,
            tools: Tools::default(),
            notice: None,
            transform: None,
            hover: None,
        }
    }

    pub fn project(&self) -> &Project {
        &self.project
    }

    /// The mask being edited for the current sample (None until its image is shown).
    pub fn current_mask(&self) -> Option<&Mask> {
        self.editing.as_ref().map(|e| e.session.mask())
    }

    /// Where the canvas drew the image in the last frame (for tests and tools).
    pub fn canvas_transform(&self) -> Option<ImageTransform> {
        self.transform
    }

    pub fn tools(&self) -> &Tools {
        &self.tools
    }

    /// Asks for the selected sample's image when the selection changed.
    fn sync_image_request(&mut self) {
        let Some(sample) = self.project.samples().get(self.selected) else {
            return;
        };
        if self.shown.as_deref() != Some(sample.token.as_str()) {
            self.shown = Some(sample.token.clone());
            self.image = ImageSlot::Loading;
            self.editing = None;
            self.transform = None;
            self.loader
                .request(sample.token.clone(), self.project.image_path(sample));
        }
    }

    fn receive_images(&mut self, ctx: &egui::Context) {
        for Loaded { key, result } in self.loader.poll() {
            // A late answer for a sample no longer shown is dropped.
            if self.shown.as_deref() != Some(key.as_str()) {
                continue;
            }
            self.image = match result {
                Ok(img) => {
                    let size = [img.width, img.height];
                    let color = egui::ColorImage::from_rgba_unmultiplied(
                        [img.width as usize, img.height as usize],
                        &img.rgba,
                    );
                    let tex =
                        ctx.load_texture(format!("image:{key}"), color, TextureOptions::LINEAR);
                    self.start_editing(ctx, &key, size);
                    ImageSlot::Ready(tex, size)
                }
                Err(message) => ImageSlot::Failed(message),
            };
        }
    }

    /// The mask starts from the latest revision's, or empty at the image size.
    fn start_editing(&mut self, ctx: &egui::Context, token: &str, size: [u32; 2]) {
        let latest = self
            .workflow
            .as_ref()
            .ok()
            .and_then(|wf| wf.state().sample(token))
            .and_then(|f| f.latest())
            .map(|r| (r.number, r.mask.clone()));
        let (mut mask, base) = match (&self.workflow, latest) {
            (Ok(wf), Some((number, hash))) => match wf.masks().get(&hash) {
                Ok(m) if [m.width(), m.height()] == size => (m, Some(number)),
                Ok(m) => {
                    self.notice = Some(Notice {
                        text: format!(
                            "revision {number}'s mask is {} x {}, the image {} x {}; starting empty",
                            m.width(),
                            m.height(),
                            size[0],
                            size[1]
                        ),
                        error: true,
                    });
                    (Mask::new(size[0], size[1]), None)
                }
                Err(e) => {
                    self.notice = Some(Notice {
                        text: format!(
                            "revision {number}'s mask cannot be read ({e}); starting empty"
                        ),
                        error: true,
                    });
                    (Mask::new(size[0], size[1]), None)
                }
            },
            _ => (Mask::new(size[0], size[1]), None),
        };
        let overlay = OverlayTexture::new(
            ctx,
            &format!("mask:{token}"),
            &mut mask,
            overlay_texture::DEFAULT_COLOUR,
        );
        self.editing = Some(Editing {
            session: EditSession::new(token.to_string(), mask, base),
            overlay,
        });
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
        Ok(format!("submitted revision {revision} of {token}"))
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

    /// Shortcuts that act on the sample: navigation, undo/redo, submit.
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
        if let Some(e) = &mut self.editing {
            if redo {
                e.session.redo();
            } else if undo {
                e.session.undo();
            }
        }
        if !typing {
            self.tools.handle_keys(ctx);
        }
        if submit {
            self.submit();
        }
    }

    fn top_bar(&self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("regseg");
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
        });
    }

    fn status_bar(&self, ui: &mut egui::Ui) {
        let n = self.project.samples().len();
        ui.horizontal_wrapped(|ui| {
            if let Some(s) = self.project.samples().get(self.selected) {
                ui.label(format!("sample {} ({}/{})", s.token, self.selected + 1, n));
                ui.label(format!("split {}", s.split));
                if let Ok(wf) = &self.workflow {
                    ui.label(format!("state {}", wf.state().state_of(&s.token).id()));
                }
            }
            if let Some(e) = &self.editing {
                ui.label(match e.session.base_revision() {
                    Some(r) => format!("revision {r}"),
                    None => "no revision yet".to_string(),
                });
            }
            let image_state = match &self.image {
                ImageSlot::Loading => "image loading…".to_string(),
                ImageSlot::Ready(_, [w, h]) => format!("image {w} x {h}"),
                ImageSlot::Failed(_) => "image unavailable".to_string(),
            };
            ui.label(image_state);
            ui.label(format!(
                "{} {}",
                match self.tools.tool {
                    annotate::tools::Tool::Brush => "brush",
                    annotate::tools::Tool::Eraser => "eraser",
                },
                self.tools.radius
            ));
            if let Some([x, y]) = self.hover {
                ui.label(format!("x {x} y {y}"));
            }
            if let Some(notice) = &self.notice {
                let colour = if notice.error {
                    Color32::from_rgb(255, 110, 110)
                } else {
                    Color32::from_rgb(120, 220, 120)
                };
                ui.colored_label(colour, &notice.text);
            }
        });
    }
}

impl eframe::App for RegsegApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.receive_images(&ctx);
        self.refresh_queue();
        self.handle_keys(&ctx);
        self.sync_image_request();

        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status_bar").show(ui, |ui| self.status_bar(ui));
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
        let mut submit = false;
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Some(sample) = self.project.samples().get(self.selected) else {
                ui.label("This project has no samples.");
                return;
            };
            ui.label(RichText::new(&sample.command).size(22.0).strong());
            ui.label(format!(
                "suggested category: {} · referred object: {}",
                sample.suggested_category.label(),
                sample.object_class.as_deref().unwrap_or("unknown")
            ));
            ui.horizontal(|ui| {
                self.tools.show(ui);
                ui.separator();
                submit = ui.button("Submit").on_hover_text("Ctrl+Enter").clicked();
            });
            self.hover = None;
            match (&self.image, &mut self.editing) {
                (ImageSlot::Loading, _) => {
                    ui.spinner();
                }
                (ImageSlot::Failed(message), _) => {
                    ui.add_space(40.0);
                    ui.vertical_centered(|ui| {
                        ui.label(RichText::new("Cannot show this sample's image").size(18.0));
                        ui.label(message);
                        ui.label("Use N / P or the queue to move on.");
                    });
                }
                (ImageSlot::Ready(texture, size), Some(editing)) => {
                    let out = annotate::canvas::show(
                        ui,
                        texture.id(),
                        *size,
                        &mut editing.overlay,
                        &mut editing.session,
                        &self.tools,
                        sample,
                    );
                    self.transform = Some(out.transform);
                    self.hover = out.hover;
                }
                (ImageSlot::Ready(..), None) => {
                    ui.spinner();
                }
            }
        });
        if submit {
            self.submit();
        }
    }
}
