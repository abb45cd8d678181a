//! The annotate view: the command, its category, the reviewers' last notes, the tool bars
//! and the canvas, over the sample being edited. The app shell decides which sample and
//! what mask it starts from; this view edits it and reports what the user asked for.

use std::sync::Arc;

use egui::{Color32, Rect, RichText, TextureHandle, TextureOptions, Ui};

use crate::commands::Command;
use crate::plan_overlay::PlanOverlay;
use crate::task::Task;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::sample::Sample;
use regseg_core::superpixels::{self, SlicParams, Superpixels};
use regseg_workflow::notes::{ReviewNote, Round};
use regseg_workflow::state::Decision;
use regseg_workflow::{Pin, Scribble, Verdict};

use super::canvas::{self, CanvasView, Layers};
use super::click_tool::{ClickTool, PriorInput};
use super::coords::ImageTransform;
use super::outline::outline_pixels;
use super::overlay_texture::{OverlayStyle, OverlayTexture};
use super::session::EditSession;
use super::tools::{ClickBar, Tool, Tools, Unavailable};
use regseg_core::proposal_cache::ProbabilityMap;

/// What the canvas shows for the current sample.
pub enum ImageSlot {
    Loading,
    Ready(TextureHandle, [u32; 2]),
    Failed(String),
}

/// Where editing a sample starts: the mask, the revision it is based on, the previous
/// revision to outline, and the last round's notes.
pub struct Start {
    pub mask: Mask,
    pub base_revision: Option<u32>,
    pub previous: Option<Mask>,
    pub notes: Option<(u32, Vec<ReviewNote>)>,
    /// Every decided round, the latest first (shown as rounds, older ones folded).
    pub rounds: Vec<Round>,
    /// Seconds already spent on a restored draft.
    pub time_spent: f64,
    /// Whether the mask is a restored draft (it can then be discarded).
    pub from_draft: bool,
}

/// The sample's superpixels: computed on a worker thread when the image arrives.
pub enum SuperpixelSlot {
    Computing(Task<Result<(Superpixels, egui::ColorImage), String>>),
    /// The superpixels and their outline texture.
    Ready(Arc<Superpixels>, TextureHandle),
    Failed(String),
}

impl SuperpixelSlot {
    /// Starts SLIC over `rgb` on a worker; the outline image is made there too, so the
    /// UI thread only uploads it.
    fn spawn(ctx: &egui::Context, rgb: Vec<u8>, size: [u32; 2]) -> SuperpixelSlot {
        SuperpixelSlot::Computing(Task::spawn("superpixels", ctx, move |r| {
            let sp = superpixels::compute(
                &rgb,
                size[0],
                size[1],
                SlicParams::default(),
                r.cancel_flag(),
            )
            .map_err(|e| e.to_string())?;
            let outline = superpixel_outline(&sp);
            Ok((sp, outline))
        }))
    }

    pub fn ready(&self) -> Option<&Arc<Superpixels>> {
        match self {
            SuperpixelSlot::Ready(sp, _) => Some(sp),
            _ => None,
        }
    }
}

/// Superpixel boundaries as a white, half-transparent overlay.
fn superpixel_outline(sp: &Superpixels) -> egui::ColorImage {
    let (w, h) = (sp.width(), sp.height());
    let mut pixels = vec![Color32::TRANSPARENT; w as usize * h as usize];
    for y in 0..h {
        for x in 0..w {
            if sp.is_boundary(x, y) {
                pixels[y as usize * w as usize + x as usize] = Color32::from_white_alpha(150);
            }
        }
    }
    egui::ColorImage::new([w as usize, h as usize], pixels)
}

/// The mask being edited and what is drawn with it; they exist once the image is shown.
pub struct Editing {
    pub session: EditSession,
    overlay: OverlayTexture,
    outline: Option<TextureHandle>,
    /// The image as RGB, for the colour fill.
    rgb: Vec<u8>,
    notes: Option<(u32, Vec<ReviewNote>)>,
    rounds: Vec<Round>,
    pins: Vec<Pin>,
    scribbles: Vec<Scribble>,
    from_draft: bool,
    /// The annotator's answer to the notes, sent with the next submit.
    pub reply: String,
    pub superpixels: SuperpixelSlot,
    /// The click tool's engine context and the clicks being computed.
    pub click: ClickTool,
}

impl Editing {
    /// One undo: a click still being computed goes first, else the last step.
    pub fn undo(&mut self) -> bool {
        self.click.undo_pending() || self.session.undo()
    }

    /// Takes the superpixels once the worker is done (the outline is uploaded here).
    fn poll_superpixels(&mut self, ctx: &egui::Context, token: &str) {
        let SuperpixelSlot::Computing(task) = &mut self.superpixels else {
            return;
        };
        let Some(answer) = task.poll() else {
            return;
        };
        self.superpixels = match answer {
            Ok(Ok((sp, outline))) => {
                let texture = ctx.load_texture(
                    format!("superpixels:{token}"),
                    outline,
                    TextureOptions::NEAREST,
                );
                let sp = Arc::new(sp);
                self.click
                    .build_context(ctx, self.rgb.clone(), Arc::clone(&sp));
                SuperpixelSlot::Ready(sp, texture)
            }
            Ok(Err(why)) => SuperpixelSlot::Failed(why),
            Err(e) => SuperpixelSlot::Failed(e.to_string()),
        };
        if let SuperpixelSlot::Failed(why) = &self.superpixels {
            self.click.superpixels_failed(why);
        }
    }

    /// The superpixels, once computed.
    pub fn superpixels(&self) -> Option<&Arc<Superpixels>> {
        self.superpixels.ready()
    }
}

/// What the user asked of the app this frame.
pub enum Action {
    Submit,
    SetCategory(Category),
    /// Throw the restored draft away and start again from the latest revision.
    DiscardDraft,
    Message {
        text: String,
        error: bool,
    },
}

#[derive(Default)]
pub struct AnnotateView {
    /// The token the image slot belongs to.
    pub shown: Option<String>,
    pub image: Option<ImageSlot>,
    pub editing: Option<Editing>,
    pub tools: Tools,
    pub style: OverlayStyle,
    pub canvas: CanvasView,
    /// Where the canvas drew the image last frame, and the pixel under the pointer.
    pub transform: Option<ImageTransform>,
    pub canvas_rect: Option<Rect>,
    pub hover: Option<[u32; 2]>,
    /// The model's proposal to draw over the image this frame (set by the shell).
    pub heatmap: Option<egui::TextureId>,
    /// The edge of what U would take (p above the threshold), drawn with the heatmap.
    pub proposal_outline: Option<egui::TextureId>,
    /// Whether the superpixel outlines are drawn (V).
    pub show_superpixels: bool,
    /// The Plan toggle (T): the path to the mask on screen, and the bird's-eye panel.
    pub plan: PlanOverlay,
    /// The model's map for the shown sample, when a proposal exists (set by the shell):
    /// the click tool weighs it in.
    pub prior: Option<Arc<ProbabilityMap>>,
    /// The proposal as taken as the shown sample's mask (set by the shell), if it was.
    pub proposal_taken: Option<Arc<Mask>>,
    /// The tool in hand last frame: choosing another ends the lasso polygon's editing.
    last_tool: Option<Tool>,
}

impl AnnotateView {
    /// Forgets the previous sample; the image for `token` is on its way.
    pub fn switch_to(&mut self, token: &str) {
        if let Some(Editing {
            superpixels: SuperpixelSlot::Computing(task),
            ..
        }) = &self.editing
        {
            task.cancel();
        }
        self.shown = Some(token.to_string());
        self.image = Some(ImageSlot::Loading);
        self.editing = None;
        self.transform = None;
        self.canvas.reset();
    }

    pub fn image_failed(&mut self, message: String) {
        self.image = Some(ImageSlot::Failed(message));
    }

    /// The decoded image is here: one texture upload for it, one for the mask.
    pub fn image_ready(
        &mut self,
        ctx: &egui::Context,
        token: &str,
        size: [u32; 2],
        rgba: &[u8],
        start: Start,
    ) {
        let color =
            egui::ColorImage::from_rgba_unmultiplied([size[0] as usize, size[1] as usize], rgba);
        let texture = ctx.load_texture(format!("image:{token}"), color, TextureOptions::LINEAR);
        let mut mask = start.mask;
        let overlay = OverlayTexture::new(ctx, &format!("mask:{token}"), &mut mask);
        let outline = start.previous.as_ref().map(|prev| {
            ctx.load_texture(
                format!("outline:{token}"),
                outline_pixels(prev),
                TextureOptions::LINEAR,
            )
        });
        let mut rgb = Vec::with_capacity(rgba.len() / 4 * 3);
        for p in rgba.chunks_exact(4) {
            rgb.extend_from_slice(&p[..3]);
        }
        let superpixels = SuperpixelSlot::spawn(ctx, rgb.clone(), size);
        let pins = start
            .notes
            .iter()
            .flat_map(|(_, notes)| notes.iter().flat_map(|n| n.pins.iter().copied()))
            .collect();
        let scribbles = start
            .notes
            .iter()
            .flat_map(|(_, notes)| notes.iter().flat_map(|n| n.scribbles.iter().cloned()))
            .collect();
        let mut session = EditSession::new(token.to_string(), mask, start.base_revision);
        session.add_time_spent(start.time_spent);
        self.editing = Some(Editing {
            session,
            overlay,
            outline,
            rgb,
            notes: start.notes,
            rounds: start.rounds,
            pins,
            scribbles,
            from_draft: start.from_draft,
            reply: String::new(),
            superpixels,
            click: ClickTool::default(),
        });
        self.image = Some(ImageSlot::Ready(texture, size));
    }

    /// Zoom and the display keys: H hides the mask, O the previous outline, 0 fits,
    /// 1 shows 1:1; then the tool keys. Plain keys only, and never while typing.
    pub fn handle_keys(&mut self, ctx: &egui::Context) {
        if Command::ToggleSuperpixels.presses(ctx) % 2 == 1 {
            self.show_superpixels = !self.show_superpixels;
        }
        if Command::TogglePlan.presses(ctx) % 2 == 1 {
            self.plan.enabled = !self.plan.enabled;
        }
        let hide = Command::ToggleMask.consume(ctx);
        let outline = Command::ToggleOutline.consume(ctx);
        let fit = Command::ZoomFit.consume(ctx);
        let one = Command::ZoomOne.consume(ctx);
        if hide {
            self.style.visible = !self.style.visible;
        }
        if outline {
            self.style.previous_outline = !self.style.previous_outline;
        }
        if fit {
            self.canvas.viewport = Default::default();
        }
        if one {
            self.actual_size(ctx.input(|i| i.pointer.latest_pos()));
        }
        self.tools.handle_keys(ctx);
        self.tool_changed();
    }

    /// Another tool was chosen (by key or button): the lasso's polygon is no longer
    /// editable.
    fn tool_changed(&mut self) {
        let tool = self.tools.tool;
        if self.last_tool.is_some_and(|t| t != tool)
            && let Some(e) = &mut self.editing
        {
            e.session.seal_polygon();
        }
        self.last_tool = Some(tool);
    }

    fn actual_size(&mut self, anchor: Option<egui::Pos2>) {
        if let (Some(rect), Some(ImageSlot::Ready(_, size))) = (self.canvas_rect, &self.image) {
            let anchor = anchor.filter(|p| rect.contains(*p));
            self.canvas.viewport.actual_size(rect, *size, anchor);
        }
    }

    /// The zoom shown in the status bar (1.0 = one screen point per image pixel).
    pub fn zoom(&self) -> Option<f32> {
        self.transform.map(|t| t.scale)
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        sample: &Sample,
        category: Category,
        block: Option<&str>,
    ) -> Vec<Action> {
        let editable = block.is_none();
        let mut actions = Vec::new();
        if let Some(e) = &mut self.editing {
            e.poll_superpixels(ui.ctx(), &sample.token);
            if let Some(text) = e.click.poll(&mut e.session) {
                actions.push(Action::Message { text, error: true });
            }
        }
        ui.label(RichText::new(&sample.command).size(24.0).strong());
        ui.horizontal(|ui| {
            let mut chosen = category;
            egui::ComboBox::new("category", "Action category")
                .selected_text(chosen.label())
                .show_ui(ui, |ui| {
                    for c in Category::ALL {
                        ui.selectable_value(&mut chosen, c, c.label());
                    }
                });
            if chosen != category {
                actions.push(Action::SetCategory(chosen));
            }
            if category != sample.suggested_category {
                ui.label(format!(
                    "(suggested: {})",
                    sample.suggested_category.label()
                ));
            }
            ui.separator();
            ui.label(format!(
                "referred object: {}",
                sample.object_class.as_deref().unwrap_or("unknown")
            ));
        });
        if let Some(editing) = &mut self.editing {
            notes_list(ui, editing);
            if editable && editing.notes.as_ref().is_some_and(|(_, n)| !n.is_empty()) {
                ui.horizontal(|ui| {
                    let label = ui.label("Reply to the reviewers");
                    ui.add(
                        egui::TextEdit::singleline(&mut editing.reply)
                            .hint_text("optional: what you changed, or why not")
                            .desired_width(520.0),
                    )
                    .labelled_by(label.id);
                });
            }
        }
        let superpixels = match self.editing.as_ref().map(|e| &e.superpixels) {
            Some(SuperpixelSlot::Ready(..)) => Ok(()),
            Some(SuperpixelSlot::Failed(why)) => Err(format!("no superpixels: {why}")),
            _ => Err("superpixels are being computed…".to_string()),
        };
        let click_unavailable = self.editing.as_ref().and_then(|e| e.click.unavailable());
        let click_bar = ClickBar {
            status: self
                .editing
                .as_ref()
                .map(|e| e.click.status(&e.session))
                .unwrap_or_default(),
            has_prior: self.prior.is_some(),
        };
        ui.add_enabled_ui(editable, |ui| {
            // Two rows are kept for the tools and their settings whether or not they wrap,
            // so choosing a tool with a longer bar never moves the canvas under the pointer.
            let row = ui.spacing().interact_size.y + ui.spacing().item_spacing.y;
            ui.set_min_height(2.0 * row);
            ui.horizontal_wrapped(|ui| {
                // A window or sample that cannot be edited greys out every tool, and each
                // says why.
                let unavailable = Unavailable {
                    block,
                    superpixels: superpixels.as_ref().err().map(String::as_str),
                    click: click_unavailable.as_deref(),
                };
                self.tools.show(ui, unavailable, click_bar);
                ui.separator();
                ui.add_enabled(
                    superpixels.is_ok(),
                    egui::Checkbox::new(&mut self.show_superpixels, "Superpixels"),
                )
                .on_hover_text("V: outline the superpixels")
                .on_disabled_hover_text(superpixels.as_ref().err().cloned().unwrap_or_default());
            });
        });
        self.tool_changed();
        ui.horizontal_wrapped(|ui| {
            self.display_bar(ui);
            ui.separator();
            if let Some(e) = &mut self.editing {
                if ui
                    .add_enabled(
                        editable
                            && (e.session.history().can_undo()
                                || e.click.status(&e.session).computing),
                        egui::Button::new("Undo"),
                    )
                    .on_hover_text("Ctrl+Z")
                    .on_disabled_hover_text(block.unwrap_or("nothing to undo"))
                    .clicked()
                {
                    e.undo();
                }
                if ui
                    .add_enabled(
                        editable && e.session.history().can_redo(),
                        egui::Button::new("Redo"),
                    )
                    .on_hover_text("Ctrl+Shift+Z")
                    .on_disabled_hover_text(block.unwrap_or("nothing to redo"))
                    .clicked()
                {
                    e.session.redo();
                }
                if ui
                    .add_enabled(editable, egui::Button::new("Clear"))
                    .on_hover_text("clears the whole mask (undoable)")
                    .on_disabled_hover_text(block.unwrap_or_default())
                    .clicked()
                {
                    e.session.clear();
                }
                if e.from_draft
                    && ui
                        .button("Discard draft")
                        .on_hover_text("start again from the latest revision")
                        .clicked()
                {
                    actions.push(Action::DiscardDraft);
                }
            }
            ui.separator();
            let submit = ui
                .add_enabled(editable, egui::Button::new("Submit"))
                .on_hover_text("Ctrl+Enter")
                .on_disabled_hover_text(block.unwrap_or_default());
            if submit.clicked() {
                actions.push(Action::Submit);
            }
        });
        self.hover = None;
        match (&self.image, &mut self.editing) {
            (None | Some(ImageSlot::Loading), _) | (Some(ImageSlot::Ready(..)), None) => {
                ui.spinner();
            }
            (Some(ImageSlot::Failed(message)), _) => {
                ui.add_space(40.0);
                ui.vertical_centered(|ui| {
                    ui.label(RichText::new("Cannot show this sample's image").size(18.0));
                    ui.label(message);
                    ui.label("Use N / P or the queue to move on.");
                });
            }
            (Some(ImageSlot::Ready(texture, size)), Some(editing)) => {
                self.plan.side_panel(ui, "annotate_plan", &sample.token);
                let out = canvas::show(
                    ui,
                    &mut self.canvas,
                    Layers {
                        image: texture.id(),
                        size: *size,
                        overlay: &mut editing.overlay,
                        outline: editing.outline.as_ref().map(|t| t.id()),
                        heatmap: self.heatmap,
                        proposal_outline: self.proposal_outline,
                        style: self.style,
                        rgb: &editing.rgb,
                        pins: &editing.pins,
                        scribbles: &editing.scribbles,
                        superpixels: editing.superpixels.ready(),
                        superpixel_outline: match &editing.superpixels {
                            SuperpixelSlot::Ready(_, t) if self.show_superpixels => Some(t.id()),
                            _ => None,
                        },
                        plan: &self.plan,
                        click: &mut editing.click,
                        prior: self.prior.clone().map(|map| PriorInput {
                            map,
                            weight: self.tools.prior_weight,
                            taken: self.proposal_taken.clone(),
                        }),
                    },
                    &mut editing.session,
                    &self.tools,
                    sample,
                    editable,
                );
                self.transform = Some(out.transform);
                self.canvas_rect = Some(out.rect);
                self.hover = out.hover;
                if let Some(text) = out.message {
                    actions.push(Action::Message { text, error: true });
                }
            }
        }
        actions
    }

    /// Overlay colour and opacity, hide (H), previous outline (O), fit (0) and 1:1 (1).
    fn display_bar(&mut self, ui: &mut Ui) {
        ui.checkbox(&mut self.style.visible, "Mask")
            .on_hover_text("H");
        let label = ui.label("Mask colour");
        ui.color_edit_button_srgba(&mut self.style.colour)
            .labelled_by(label.id)
            .on_hover_text("mask colour");
        ui.add(egui::Slider::new(&mut self.style.opacity, 0.05..=1.0).text("Opacity"));
        let has_outline = self.editing.as_ref().is_some_and(|e| e.outline.is_some());
        ui.add_enabled(
            has_outline,
            egui::Checkbox::new(&mut self.style.previous_outline, "Previous revision"),
        )
        .on_hover_text("O: the outline of the last submitted revision");
        ui.checkbox(&mut self.plan.enabled, "Plan")
            .on_hover_text("T: the path a car would drive to the mask (or to the model's proposal while the mask is empty), and a bird's-eye view");
        ui.separator();
        if ui.button("Fit").on_hover_text("0").clicked() {
            self.canvas.viewport = Default::default();
        }
        if ui.button("1:1").on_hover_text("1").clicked() {
            self.actual_size(None);
        }
    }
}

/// The decided rounds, the latest first and open: who said what, each pin numbered as on
/// the canvas; the rounds before it folded, so old notes do not read as current.
fn notes_list(ui: &mut Ui, editing: &Editing) {
    let Some((latest, older)) = editing.rounds.split_first() else {
        return;
    };
    egui::Frame::group(ui.style()).show(ui, |ui| {
        ui.label(RichText::new(round_title(latest)).strong());
        if latest.notes.is_empty() {
            ui.weak("no comments");
        }
        note_lines(ui, &latest.notes, true);
        for round in older {
            egui::CollapsingHeader::new(round_title(round))
                .id_salt(("round", round.revision))
                .default_open(false)
                .show(ui, |ui| {
                    if round.notes.is_empty() {
                        ui.weak("no comments");
                    }
                    note_lines(ui, &round.notes, false);
                });
        }
    });
}

/// "Reviewers on revision 3: accepted".
fn round_title(round: &Round) -> String {
    let how = match round.decision {
        Decision::Accepted => "accepted",
        Decision::SentBack => "sent back",
    };
    format!("Reviewers on revision {}: {how}", round.revision)
}

/// One line a note; `numbered`: the pins carry the numbers the canvas shows.
fn note_lines(ui: &mut Ui, notes: &[ReviewNote], numbered: bool) {
    let mut pin = 0;
    for note in notes {
        let (tag, colour) = match note.verdict {
            Some(Verdict::Accept) => ("accepted", Color32::from_rgb(120, 220, 120)),
            Some(Verdict::SendBack) => ("sent back", Color32::from_rgb(255, 150, 90)),
            None => ("comment", Color32::GRAY),
        };
        let pins: Vec<String> = note
            .pins
            .iter()
            .map(|_| {
                pin += 1;
                format!("#{pin}")
            })
            .collect();
        ui.horizontal_wrapped(|ui| {
            ui.colored_label(colour, format!("{} {tag}:", note.user));
            ui.label(&note.text);
            if numbered && !pins.is_empty() {
                ui.weak(format!("pins {}", pins.join(" ")));
            } else if !pins.is_empty() {
                ui.weak(crate::counted::counted(pins.len(), "pin"));
            }
            if !note.scribbles.is_empty() {
                ui.weak(crate::counted::counted(note.scribbles.len(), "scribble"));
            }
        });
    }
}
