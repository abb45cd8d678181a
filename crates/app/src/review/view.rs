//! The reviewer's view of one revision: the image with the mask shown filled, as an
//! outline, or as the difference from the previous revision; the votes the reviewer may
//! see (blind until they vote, per project setting); a comment and pins; Accept (A) or
//! Send back (R). Keyboard-only review: A, R (focuses the comment when it is empty, then
//! Ctrl+Enter sends back), N / P to skip.

use egui::{
    Color32, PointerButton, Rect, RichText, Sense, Stroke, TextureHandle, TextureOptions, Ui, pos2,
};

use crate::commands::Command;
use crate::plan_overlay::{PlanInput, PlanOverlay, RegionInput};
use regseg_core::mask::Mask;
use regseg_core::sample::Sample;
use regseg_workflow::notes::ReviewNote;
use regseg_workflow::state::VoteRecord;
use regseg_workflow::{Pin, Scribble, Verdict};

use crate::annotate::canvas::{
    DragStep, draw_box, draw_earlier_pins, draw_pins, draw_scribbles, navigate, primary_drag_steps,
};
use crate::annotate::coords::ImageTransform;
use crate::annotate::outline::outline_pixels;
use crate::annotate::overlay_texture::{OverlayStyle, overlay_pixels};
use crate::annotate::view::ImageSlot;
use crate::annotate::viewport::Viewport;
use crate::counted::counted;

use super::diff::{ADDED, REMOVED, diff_counts, diff_pixels};

const OUTLINE_COLOUR: Color32 = Color32::from_rgb(255, 210, 0);

/// How the revision's mask is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MaskMode {
    #[default]
    Fill,
    Outline,
    /// Added and removed pixels against the previous revision.
    Diff,
}

/// What is on screen for the revision under review.
struct Layers {
    fill: TextureHandle,
    outline: TextureHandle,
    previous_outline: Option<TextureHandle>,
    diff: Option<(TextureHandle, (u64, u64))>,
}

/// What the reviewer asked for this frame.
pub enum ReviewAction {
    Vote {
        verdict: Verdict,
        comment: String,
        pins: Vec<Pin>,
        scribbles: Vec<Scribble>,
    },
    Message {
        text: String,
        error: bool,
    },
}

/// The revision being looked at, as the shell describes it.
pub struct Showing<'a> {
    pub sample: &'a Sample,
    pub revision: u32,
    pub author: &'a str,
    pub time_spent: f64,
    /// The votes this reviewer may see, and how many were cast in all.
    pub visible_votes: Vec<&'a VoteRecord>,
    pub votes_cast: usize,
    pub can_vote: Result<(), String>,
    /// The author's reply to the previous round's notes ("" for none).
    pub reply: &'a str,
    /// This reviewer's own notes on earlier revisions of the sample (revision, note).
    pub own_earlier: Vec<(u32, ReviewNote)>,
}

#[derive(Default)]
pub struct ReviewView {
    /// The sample and revision the image slot belongs to.
    pub shown: Option<(String, u32)>,
    pub image: Option<ImageSlot>,
    layers: Option<Layers>,
    pub style: OverlayStyle,
    pub mode: MaskMode,
    viewport: Viewport,
    pub comment: String,
    pub pins: Vec<Pin>,
    pub scribbles: Vec<Scribble>,
    /// The scribble being drawn (primary-button drag on the image).
    stroke: Option<Scribble>,
    /// This reviewer's pins on earlier revisions (revision, pin), drawn hollow.
    earlier_pins: Vec<(u32, Pin)>,
    focus_comment: bool,
    /// The comment field gives up the keyboard on the next frame: after a vote the next
    /// revision opens, and A / R must act on it rather than type into its comment.
    release_comment: bool,
    pub transform: Option<ImageTransform>,
    /// The revision's mask, for the Plan toggle.
    region: Option<Mask>,
    /// The Plan toggle (T): the path to the revision's mask, and the bird's-eye panel.
    pub plan: PlanOverlay,
}

impl ReviewView {
    /// Plans the revision's mask when the Plan toggle is on (`frame`: the sample's and its
    /// frame's boxes, asked for only when a plan starts).
    pub fn update_plan(
        &mut self,
        ctx: &egui::Context,
        sample: &Sample,
        frame: impl FnOnce() -> regseg_plan::for_sample::SampleFrame,
    ) {
        self.plan.forget_unless(&sample.token);
        let (Some((token, rev)), Some(mask)) = (&self.shown, &self.region) else {
            return;
        };
        if token != &sample.token {
            return;
        }
        self.plan.update(ctx, (token.clone(), u64::from(*rev)), || {
            Some(PlanInput {
                frame: frame(),
                region: RegionInput::Mask(mask.clone()),
            })
        });
    }

    pub fn switch_to(&mut self, token: &str, revision: u32) {
        self.shown = Some((token.to_string(), revision));
        self.image = Some(ImageSlot::Loading);
        self.layers = None;
        self.region = None;
        self.viewport = Viewport::Fit;
        self.comment.clear();
        self.pins.clear();
        self.scribbles.clear();
        self.stroke = None;
        self.release_comment = true;
        self.transform = None;
    }

    pub fn image_failed(&mut self, message: String) {
        self.image = Some(ImageSlot::Failed(message));
    }

    /// The image and the masks to compare: textures built once per revision.
    pub fn image_ready(
        &mut self,
        ctx: &egui::Context,
        size: [u32; 2],
        rgba: &[u8],
        mask: &Mask,
        previous: Option<&Mask>,
    ) {
        let Some((token, rev)) = self.shown.clone() else {
            return;
        };
        let name = format!("review:{token}:{rev}");
        let color =
            egui::ColorImage::from_rgba_unmultiplied([size[0] as usize, size[1] as usize], rgba);
        let image = ctx.load_texture(format!("{name}:image"), color, TextureOptions::LINEAR);
        let load = |what: &str, img: egui::ColorImage, options| {
            ctx.load_texture(format!("{name}:{what}"), img, options)
        };
        self.layers = Some(Layers {
            fill: load(
                "fill",
                overlay_pixels(mask, mask.full_rect()),
                TextureOptions::NEAREST,
            ),
            outline: load("outline", outline_pixels(mask), TextureOptions::LINEAR),
            previous_outline: previous
                .map(|p| load("previous", outline_pixels(p), TextureOptions::LINEAR)),
            diff: previous.map(|p| {
                (
                    load("diff", diff_pixels(p, mask), TextureOptions::NEAREST),
                    diff_counts(p, mask),
                )
            }),
        });
        self.region = Some(mask.clone());
        if previous.is_none() && self.mode == MaskMode::Diff {
            self.mode = MaskMode::Fill;
        }
        self.image = Some(ImageSlot::Ready(image, size));
    }

    /// A, R and Ctrl+Enter (send back with the comment typed), H, O, D and the display
    /// modes; plain letters only while no text field has the keyboard.
    fn keys(&mut self, ui: &Ui, can_vote: bool, actions: &mut Vec<ReviewAction>) {
        let ctx = ui.ctx();
        let accept = Command::Accept.consume(ctx);
        let send_back = Command::SendBack.consume(ctx);
        let send_typed = Command::SendBackWithComment.consume(ctx);
        let hide = Command::ReviewToggleMask.consume(ctx);
        if Command::ReviewTogglePlan.presses(ctx) % 2 == 1 {
            self.plan.enabled = !self.plan.enabled;
        }
        let fill = Command::ShowFill.consume(ctx);
        let outline = Command::ShowOutline.consume(ctx);
        let diff = Command::ShowDiff.consume(ctx);
        if hide {
            self.style.visible = !self.style.visible;
        }
        let has_previous = self.layers.as_ref().is_some_and(|l| l.diff.is_some());
        for (pressed, mode) in [
            (fill, MaskMode::Fill),
            (outline, MaskMode::Outline),
            (diff && has_previous, MaskMode::Diff),
        ] {
            if pressed {
                self.mode = mode;
            }
        }
        if !can_vote {
            return;
        }
        if accept {
            actions.push(self.vote(Verdict::Accept));
        }
        if send_back || send_typed {
            if self.comment.trim().is_empty() {
                // The engine refuses a send-back without a comment: ask for one first.
                self.focus_comment = true;
                actions.push(ReviewAction::Message {
                    text: "a send-back needs a comment: type it, then Ctrl+Enter".into(),
                    error: true,
                });
            } else {
                actions.push(self.vote(Verdict::SendBack));
            }
        }
    }

    fn vote(&self, verdict: Verdict) -> ReviewAction {
        ReviewAction::Vote {
            verdict,
            comment: self.comment.trim().to_string(),
            pins: self.pins.clone(),
            scribbles: self.scribbles.clone(),
        }
    }

    pub fn show(&mut self, ui: &mut Ui, showing: Showing<'_>) -> Vec<ReviewAction> {
        let mut actions = Vec::new();
        let can_vote = showing.can_vote.is_ok();
        self.keys(ui, can_vote, &mut actions);
        let sample = showing.sample;
        ui.label(RichText::new(&sample.command).size(24.0).strong());
        ui.label(format!(
            "revision {} by {} · {:.0} s spent · referred object: {}",
            showing.revision,
            showing.author,
            showing.time_spent,
            sample.object_class.as_deref().unwrap_or("unknown")
        ));
        votes_line(ui, &showing);
        earlier_context(ui, &showing);
        self.earlier_pins = showing
            .own_earlier
            .iter()
            .flat_map(|(rev, n)| n.pins.iter().map(|p| (*rev, *p)))
            .collect();
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut self.style.visible, "Mask")
                .on_hover_text("H");
            ui.selectable_value(&mut self.mode, MaskMode::Fill, "Filled")
                .on_hover_text("1");
            ui.selectable_value(&mut self.mode, MaskMode::Outline, "Outline")
                .on_hover_text("2");
            let has_previous = self.layers.as_ref().is_some_and(|l| l.diff.is_some());
            ui.add_enabled_ui(has_previous, |ui| {
                ui.selectable_value(&mut self.mode, MaskMode::Diff, "Diff with previous")
                    .on_hover_text("3: green added, red removed")
                    .on_disabled_hover_text("the first revision has nothing to compare with");
            });
            ui.add(egui::Slider::new(&mut self.style.opacity, 0.05..=1.0).text("Opacity"));
            ui.add_enabled(
                has_previous,
                egui::Checkbox::new(&mut self.style.previous_outline, "Previous revision"),
            );
            if let Some((_, (added, removed))) = self.layers.as_ref().and_then(|l| l.diff.as_ref())
            {
                ui.colored_label(ADDED, format!("+{added}"));
                ui.colored_label(REMOVED, format!("-{removed}"));
            }
            ui.checkbox(&mut self.plan.enabled, "Plan")
                .on_hover_text("T: the path a car would drive to this mask, and a bird's-eye view");
            if ui.button("Fit").clicked() {
                self.viewport = Viewport::Fit;
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("Comment");
            let edit = ui.add(
                egui::TextEdit::singleline(&mut self.comment)
                    .desired_width(520.0)
                    .hint_text(
                        "required to send back; click the image to pin a spot, drag to scribble",
                    ),
            );
            let edit = edit.labelled_by(label.id);
            if std::mem::take(&mut self.release_comment) {
                edit.surrender_focus();
            }
            if std::mem::take(&mut self.focus_comment) {
                edit.request_focus();
            }
            ui.label(counted(self.pins.len(), "pin"));
            if !self.scribbles.is_empty() {
                ui.label(counted(self.scribbles.len(), "scribble"));
            }
            if !(self.pins.is_empty() && self.scribbles.is_empty())
                && ui.button("Clear marks").clicked()
            {
                self.pins.clear();
                self.scribbles.clear();
            }
        });
        ui.horizontal(|ui| {
            let why = showing.can_vote.clone().err().unwrap_or_default();
            let accept = ui
                .add_enabled(can_vote, egui::Button::new("Accept"))
                .on_hover_text("A")
                .on_disabled_hover_text(&why);
            if accept.clicked() {
                actions.push(self.vote(Verdict::Accept));
            }
            let back = ui
                .add_enabled(can_vote, egui::Button::new("Send back"))
                .on_hover_text("R, or Ctrl+Enter in the comment")
                .on_disabled_hover_text(&why);
            if back.clicked() {
                if self.comment.trim().is_empty() {
                    self.focus_comment = true;
                    actions.push(ReviewAction::Message {
                        text: "a send-back needs a comment".into(),
                        error: true,
                    });
                } else {
                    actions.push(self.vote(Verdict::SendBack));
                }
            }
            if let Err(why) = &showing.can_vote {
                ui.colored_label(Color32::from_rgb(255, 170, 0), why);
            }
        });
        self.canvas(ui, sample);
        actions
    }

    /// Scribbles from the drag's pointer events (as the brush reads them). A press on the
    /// image starts one; a release keeps it if it went anywhere, else the press was a
    /// click (a pin).
    fn scribble_input(
        &mut self,
        ui: &Ui,
        response: &egui::Response,
        rect: Rect,
        t: &ImageTransform,
    ) {
        let at = |p: egui::Pos2| {
            let q = t.to_image(p);
            Pin { x: q.x, y: q.y }
        };
        for step in primary_drag_steps(ui, response, rect) {
            match step {
                DragStep::Press(pos) if t.pixel_at(pos).is_some() => {
                    self.stroke = Some(vec![at(pos)]);
                }
                DragStep::Move(pos) | DragStep::Release(pos) => {
                    if let Some(s) = &mut self.stroke {
                        let p = at(pos);
                        let last = s[s.len() - 1];
                        // Points closer than a screen pixel or so add nothing to the line.
                        if (p.x - last.x).hypot(p.y - last.y) * t.scale >= 1.5 {
                            s.push(p);
                        }
                    }
                    if matches!(step, DragStep::Release(_)) {
                        self.finish_scribble(t.scale);
                    }
                }
                DragStep::Lost => self.finish_scribble(t.scale),
                DragStep::Press(_) => {}
            }
        }
    }

    /// Keeps the scribble being drawn if it reached further than a click may move
    /// (egui's click tolerance, 6 screen px).
    fn finish_scribble(&mut self, scale: f32) {
        let Some(s) = self.stroke.take() else {
            return;
        };
        let a = s[0];
        let reach = s
            .iter()
            .map(|p| (p.x - a.x).hypot(p.y - a.y))
            .fold(0.0, f32::max);
        if s.len() >= 2 && reach * scale > 6.0 {
            self.scribbles.push(s);
        }
    }

    /// Removes the pin or scribble nearest to `p` (screen).
    fn remove_nearest_mark(&mut self, t: &ImageTransform, p: egui::Pos2) {
        let dist = |pin: &Pin| (t.to_screen(pos2(pin.x, pin.y)) - p).length();
        let pin = self
            .pins
            .iter()
            .enumerate()
            .map(|(i, pin)| (i, dist(pin)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let scribble = self
            .scribbles
            .iter()
            .enumerate()
            .map(|(i, s)| (i, s.iter().map(dist).fold(f32::INFINITY, f32::min)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match (pin, scribble) {
            (Some((i, dp)), Some((_, ds))) if dp <= ds => {
                self.pins.remove(i);
            }
            (_, Some((j, _))) => {
                self.scribbles.remove(j);
            }
            (Some((i, _)), None) => {
                self.pins.remove(i);
            }
            (None, None) => {}
        }
    }

    fn canvas(&mut self, ui: &mut Ui, sample: &Sample) {
        let (texture, size) = match &self.image {
            Some(ImageSlot::Ready(t, s)) if self.layers.is_some() => (t.id(), *s),
            Some(ImageSlot::Failed(message)) => {
                ui.add_space(40.0);
                ui.vertical_centered(|ui| {
                    ui.label(RichText::new("Cannot show this sample's image").size(18.0));
                    ui.label(message);
                });
                return;
            }
            _ => {
                ui.spinner();
                return;
            }
        };
        self.plan.side_panel(ui, "review_plan", &sample.token);
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        response
            .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Review canvas"));
        let space = ui.input(|i| Command::Pan.held(i));
        let space = navigate(ui, &mut self.viewport, &response, rect, size, space);
        let t = self.viewport.transform(rect, size);
        self.transform = Some(t);
        // A click pins a spot, a drag scribbles; a right-click removes the nearest mark.
        if !space {
            self.scribble_input(ui, &response, rect, &t);
        }
        if response.clicked_by(PointerButton::Primary)
            && let Some(p) = response.interact_pointer_pos()
            && t.pixel_at(p).is_some()
        {
            let q = t.to_image(p);
            self.pins.push(Pin { x: q.x, y: q.y });
        }
        if response.clicked_by(PointerButton::Secondary)
            && let Some(p) = response.interact_pointer_pos()
        {
            self.remove_nearest_mark(&t, p);
        }
        let Some(layers) = &self.layers else {
            return;
        };
        let painter = ui.painter_at(rect);
        let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
        let image_rect = t.rect();
        painter.rect_filled(rect, 0.0, Color32::from_gray(24));
        painter.image(texture, image_rect, uv, Color32::WHITE);
        if self.style.visible {
            match (self.mode, &layers.diff) {
                (MaskMode::Diff, Some((diff, _))) => {
                    let alpha = (self.style.opacity.clamp(0.0, 1.0) * 255.0) as u8;
                    painter.image(diff.id(), image_rect, uv, Color32::from_white_alpha(alpha));
                }
                (MaskMode::Outline, _) => {
                    painter.image(layers.outline.id(), image_rect, uv, self.style.tint());
                }
                _ => {
                    painter.image(layers.fill.id(), image_rect, uv, self.style.tint());
                }
            }
        }
        if self.style.previous_outline
            && let Some(prev) = &layers.previous_outline
        {
            painter.image(prev.id(), image_rect, uv, OUTLINE_COLOUR);
        }
        draw_box(&painter, &t, sample);
        self.plan.draw_on_image(&painter, &t, &sample.token);
        draw_scribbles(&painter, &t, &self.scribbles);
        if let Some(s) = &self.stroke {
            draw_scribbles(&painter, &t, std::slice::from_ref(s));
        }
        draw_earlier_pins(&painter, &t, &self.earlier_pins);
        draw_pins(&painter, &t, &self.pins);
        if response.hovered() {
            ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
            if let Some(p) = response.hover_pos() {
                painter.circle_stroke(p, 6.0, Stroke::new(1.0, Color32::WHITE));
            }
        }
    }
}

/// Who voted what so far, or that the votes stay hidden until this reviewer votes.
fn votes_line(ui: &mut Ui, showing: &Showing<'_>) {
    if showing.votes_cast == 0 {
        ui.weak("no votes yet");
        return;
    }
    if showing.visible_votes.is_empty() {
        ui.weak(format!(
            "{} vote(s) cast, hidden until you vote (blind review)",
            showing.votes_cast
        ));
        return;
    }
    for v in &showing.visible_votes {
        let (tag, colour) = match v.verdict {
            Verdict::Accept => ("accepted", Color32::from_rgb(120, 220, 120)),
            Verdict::SendBack => ("sent back", Color32::from_rgb(255, 150, 90)),
        };
        ui.horizontal_wrapped(|ui| {
            ui.colored_label(colour, format!("{} {tag}", v.user));
            if !v.comment.is_empty() {
                ui.label(&v.comment);
            }
            if !v.pins.is_empty() {
                ui.weak(counted(v.pins.len(), "pin"));
            }
            if !v.scribbles.is_empty() {
                ui.weak(counted(v.scribbles.len(), "scribble"));
            }
        });
    }
}

/// The author's reply to the last round, and what this reviewer said on earlier
/// revisions (their pins are drawn hollow on the image, labelled with the revision).
fn earlier_context(ui: &mut Ui, showing: &Showing<'_>) {
    if showing.reply.is_empty() && showing.own_earlier.is_empty() {
        return;
    }
    egui::Frame::group(ui.style()).show(ui, |ui| {
        if !showing.reply.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.strong(format!("{} replies:", showing.author));
                ui.label(showing.reply);
            });
        }
        for (rev, note) in &showing.own_earlier {
            let said = match note.verdict {
                Some(Verdict::Accept) => "you accepted",
                Some(Verdict::SendBack) => "you sent back",
                None => "you commented",
            };
            ui.horizontal_wrapped(|ui| {
                ui.weak(format!("revision {rev}: {said}"));
                if !note.text.is_empty() {
                    ui.label(format!("\u{201c}{}\u{201d}", note.text));
                }
                if !note.pins.is_empty() {
                    ui.weak(counted(note.pins.len(), "pin"));
                }
                if !note.scribbles.is_empty() {
                    ui.weak(counted(note.scribbles.len(), "scribble"));
                }
            });
        }
    });
}
