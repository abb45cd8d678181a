//! The annotate canvas: the image with the mask overlay, the previous revision's outline,
//! the referred object's box, reviewers' pins and the tool cursor. A primary-button drag
//! uses the tool in hand; the wheel zooms about the cursor; middle-drag or Space+drag pans.

use egui::{
    Color32, PointerButton, Pos2, Rect, Response, Sense, Stroke, StrokeKind, TextureId, Ui, pos2,
    vec2,
};

use crate::commands::Command;
use std::sync::Arc;

use regseg_core::sample::Sample;
use regseg_core::superpixels::Superpixels;
use regseg_workflow::{Pin, Scribble};

use super::click_tool::{ClickTool, PriorInput};
use super::coords::ImageTransform;
use super::overlay_texture::{OverlayStyle, OverlayTexture};
use super::polygon_edit::{self, EDGE_REACH, VERTEX_REACH};
use super::session::EditSession;
use super::tools::{Tool, Tools};
use super::viewport::Viewport;
use crate::plan_overlay::PlanOverlay;

const BOX_COLOUR: Color32 = Color32::from_rgb(0, 220, 255);
const OUTLINE_COLOUR: Color32 = Color32::from_rgb(255, 210, 0);
/// What U would take: white, seen over the faintest heat and apart from the yellow outline.
pub const PROPOSAL_EDGE_COLOUR: Color32 = Color32::from_rgb(245, 245, 255);
const PIN_COLOUR: Color32 = Color32::from_rgb(255, 60, 60);
const LASSO_COLOUR: Color32 = Color32::from_rgb(255, 255, 255);
const POSITIVE_COLOUR: Color32 = Color32::from_rgb(40, 200, 70);
const NEGATIVE_COLOUR: Color32 = Color32::from_rgb(230, 50, 50);
const CLICK_BOX_COLOUR: Color32 = Color32::from_rgb(255, 170, 0);
/// A click point's radius on screen, and how close a click must be to remove it.
const POINT_RADIUS: f32 = 6.0;
const POINT_REACH: f32 = 8.0;
/// A click this close (screen points) to the first vertex closes the polygon.
const CLOSE_DISTANCE: f32 = 8.0;

/// Canvas state that outlives a frame: zoom and pan, and a lasso being drawn.
#[derive(Default)]
pub struct CanvasView {
    pub viewport: Viewport,
    /// Vertices so far, in image pixels.
    lasso: Vec<(f32, f32)>,
    /// Whether the lasso is a freehand drag (closed on release) rather than clicks.
    lasso_dragging: bool,
    /// The editable polygon's vertex being dragged, and where it is now (image pixels).
    vertex_drag: Option<(usize, (f32, f32))>,
    /// Where a click tool's box drag began (image pixels).
    box_from: Option<(f32, f32)>,
}

impl CanvasView {
    /// A new sample starts fitted, with no lasso open.
    pub fn reset(&mut self) {
        *self = CanvasView::default();
    }

    pub fn lasso_points(&self) -> &[(f32, f32)] {
        &self.lasso
    }
}

/// What is drawn: the image and the layers over it.
pub struct Layers<'a> {
    pub image: TextureId,
    pub size: [u32; 2],
    pub overlay: &'a mut OverlayTexture,
    pub outline: Option<TextureId>,
    /// The model's proposal as a heatmap (S x S, stretched over the image).
    pub heatmap: Option<TextureId>,
    /// The edge of the proposal above the threshold, at the image's size (what U takes).
    pub proposal_outline: Option<TextureId>,
    pub style: OverlayStyle,
    /// The image as RGB, for the colour fill.
    pub rgb: &'a [u8],
    pub pins: &'a [Pin],
    pub scribbles: &'a [Scribble],
    /// The sample's superpixels once computed, and their outline when shown.
    pub superpixels: Option<&'a Arc<Superpixels>>,
    pub superpixel_outline: Option<TextureId>,
    /// The Plan toggle's path, drawn when it is on.
    pub plan: &'a PlanOverlay,
    /// The click tool's work for this sample, and the model's map to weigh in.
    pub click: &'a mut ClickTool,
    pub prior: Option<PriorInput>,
}

/// What the canvas tells the rest of the view after a frame.
pub struct CanvasOutput {
    pub rect: Rect,
    pub transform: ImageTransform,
    /// The image pixel under the pointer.
    pub hover: Option<[u32; 2]>,
    /// Why a click did nothing (e.g. a fill outside an enclosed hole).
    pub message: Option<String>,
}

pub fn show(
    ui: &mut Ui,
    view: &mut CanvasView,
    layers: Layers<'_>,
    session: &mut EditSession,
    tools: &Tools,
    sample: &Sample,
    paint: bool,
) -> CanvasOutput {
    let size = layers.size;
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Mask canvas"));

    let (space, alt, pointer) = ui.input(|i| {
        (
            Command::Pan.held(i),
            Command::EraseModifier.held(i),
            i.pointer.latest_pos(),
        )
    });
    let space = navigate(ui, &mut view.viewport, &response, rect, size, space);
    let transform = view.viewport.transform(rect, size);
    let to_image = |p: Pos2| {
        let q = transform.to_image(p);
        (q.x, q.y)
    };

    let mut message = None;
    // A window that cannot submit does not paint: strokes it could never save would only
    // vanish later (pan and zoom still work).
    if !space && paint {
        match tools.tool {
            Tool::Brush | Tool::Eraser => {
                brush_input(ui, &response, rect, session, tools, &to_image)
            }
            Tool::Lasso => {
                if !edit_polygon_input(view, &response, session, &transform, pointer) {
                    lasso_input(ui, view, &response, session, &transform, !alt);
                }
            }
            Tool::Click => {
                message = click_input(
                    ui,
                    view,
                    &response,
                    session,
                    layers.click,
                    layers.prior.clone(),
                    &transform,
                    pointer,
                );
            }
            Tool::FillHole | Tool::ColourFill => {
                if response.clicked_by(PointerButton::Primary)
                    && let Some(p) = response.interact_pointer_pos()
                {
                    message = click_fill(session, tools, &transform, p, layers.rgb, !alt);
                }
            }
            // Without superpixels yet (computing, or failed) these do nothing; the tool
            // bar says why.
            Tool::SuperpixelBrush => {
                if let Some(sp) = layers.superpixels {
                    superpixel_brush_input(
                        ui, &response, rect, session, tools, sp, !alt, &to_image,
                    );
                }
            }
            Tool::SuperpixelFill => {
                if let Some(sp) = layers.superpixels
                    && response.clicked_by(PointerButton::Primary)
                    && let Some([x, y]) = response
                        .interact_pointer_pos()
                        .and_then(|p| transform.pixel_at(p))
                {
                    message = session
                        .fill_superpixels(sp, x, y, tools.superpixel_tolerance, !alt)
                        .err()
                        .map(|e| format!("nothing filled: {e}"));
                }
            }
        }
    }
    // Upload this frame's edits before drawing, so they show at once.
    layers.overlay.sync(session.mask_mut());

    let painter = ui.painter_at(rect);
    let image_rect = transform.rect();
    let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
    painter.rect_filled(rect, 0.0, Color32::from_gray(24));
    painter.image(layers.image, image_rect, uv, Color32::WHITE);
    if let Some(heatmap) = layers.heatmap {
        painter.image(heatmap, image_rect, uv, Color32::WHITE);
    }
    if let Some(edge) = layers.proposal_outline {
        painter.image(edge, image_rect, uv, PROPOSAL_EDGE_COLOUR);
    }
    if layers.style.visible {
        painter.image(layers.overlay.id(), image_rect, uv, layers.style.tint());
    }
    if let Some(outline) = layers.superpixel_outline {
        painter.image(outline, image_rect, uv, Color32::WHITE);
    }
    if layers.style.previous_outline
        && let Some(outline) = layers.outline
    {
        painter.image(outline, image_rect, uv, OUTLINE_COLOUR);
    }
    draw_box(&painter, &transform, sample);
    layers
        .plan
        .draw_on_image(&painter, &transform, &sample.token);
    draw_scribbles(&painter, &transform, layers.scribbles);
    draw_pins(&painter, &transform, layers.pins);
    draw_lasso(&painter, &transform, view, pointer);
    if tools.tool == Tool::Lasso && view.lasso.is_empty() {
        draw_editable_polygon(&painter, &transform, view, session);
    }
    if tools.tool == Tool::Click {
        draw_click_prompt(&painter, &transform, view, layers.click, session, pointer);
    }

    let hover = response.hover_pos().or_else(|| {
        response
            .is_pointer_button_down_on()
            .then_some(pointer)
            .flatten()
    });
    if let Some(p) = hover {
        if space || response.dragged_by(PointerButton::Middle) {
            ui.ctx().set_cursor_icon(egui::CursorIcon::Grabbing);
        } else if !paint {
            ui.ctx().set_cursor_icon(egui::CursorIcon::NotAllowed);
        } else {
            if tools.tool.is_brush() || tools.tool == Tool::SuperpixelBrush {
                let colour = if tools.paints() {
                    Color32::WHITE
                } else {
                    Color32::from_rgb(255, 120, 120)
                };
                painter.circle_stroke(p, tools.radius * transform.scale, Stroke::new(1.5, colour));
            }
            ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
        }
    }
    CanvasOutput {
        rect,
        transform,
        hover: hover.and_then(|p| transform.pixel_at(p)),
        message,
    }
}

/// Wheel zoom about the cursor, Ctrl+wheel / pinch zoom, and panning drags. Returns
/// whether primary drags pan this frame: a press made with Space down stays a pan until
/// the button is released, even when Space comes up first (a quick Space + drag), so
/// the rest of that drag never paints.
pub(crate) fn navigate(
    ui: &Ui,
    viewport: &mut Viewport,
    response: &Response,
    rect: Rect,
    size: [u32; 2],
    space: bool,
) -> bool {
    if let Some(at) = response.hover_pos() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        if zoom != 1.0 {
            viewport.zoom_by(rect, size, at, zoom);
        } else if scroll != 0.0 {
            viewport.wheel(rect, size, at, scroll);
        }
    }
    let latch = response.id.with("space-pan");
    let (pressed, down) = ui.input(|i| (i.pointer.primary_pressed(), i.pointer.primary_down()));
    let mut latched = ui.data(|d| d.get_temp::<bool>(latch)).unwrap_or(false);
    if space && (pressed || response.drag_started_by(PointerButton::Primary)) {
        latched = true;
    }
    let space_pan = space || latched;
    let panning = response.dragged_by(PointerButton::Middle)
        || (space_pan && response.dragged_by(PointerButton::Primary));
    // Pan by where the pointer is against where it was last applied (from the press on),
    // not by the frame's drag delta: egui starts a drag only past a threshold, and a slow
    // frame coalesces motion, so summed deltas fall short of the pointer's travel.
    let from_id = response.id.with("pan-from");
    if panning {
        let now = ui.input(|i| i.pointer.latest_pos());
        let from = ui
            .data(|d| d.get_temp::<Pos2>(from_id))
            .or_else(|| ui.input(|i| i.pointer.press_origin()));
        match (now, from) {
            (Some(now), Some(from)) => {
                viewport.pan(rect, size, now - from);
                ui.data_mut(|d| d.insert_temp(from_id, now));
            }
            _ => viewport.pan(rect, size, response.drag_delta()),
        }
    } else {
        ui.data_mut(|d| d.remove::<Pos2>(from_id));
    }
    // The latch lasts while the button is held (a release this frame still pans).
    ui.data_mut(|d| d.insert_temp(latch, latched && down));
    space_pan
}

/// One step of a primary-button drag.
pub(crate) enum DragStep {
    Press(Pos2),
    Move(Pos2),
    /// The release carries the last position.
    Release(Pos2),
    /// The pointer left the window, or the window lost focus: no release will come.
    Lost,
}

/// The frame's primary-button drag steps from its raw pointer events, not egui's
/// per-frame drag state: when frames are slow (a busy machine, a software renderer) a
/// whole drag may arrive in one frame, and every sample still counts, in order. Only
/// presses that land on the canvas itself (in `rect`, not on a popup over it) are given.
pub(crate) fn primary_drag_steps(ui: &Ui, response: &Response, rect: Rect) -> Vec<DragStep> {
    let ours = response.hovered() || response.is_pointer_button_down_on();
    ui.input(|i| {
        i.events
            .iter()
            .filter_map(|event| match *event {
                egui::Event::PointerButton {
                    pos,
                    button: PointerButton::Primary,
                    pressed: true,
                    ..
                } if ours && rect.contains(pos) => Some(DragStep::Press(pos)),
                egui::Event::PointerMoved(pos) => Some(DragStep::Move(pos)),
                egui::Event::PointerButton {
                    pos,
                    button: PointerButton::Primary,
                    pressed: false,
                    ..
                } => Some(DragStep::Release(pos)),
                egui::Event::PointerGone | egui::Event::WindowFocused(false) => {
                    Some(DragStep::Lost)
                }
                _ => None,
            })
            .collect()
    })
}

/// Brush strokes, one sample per pointer event of the drag.
fn brush_input(
    ui: &Ui,
    response: &Response,
    rect: Rect,
    session: &mut EditSession,
    tools: &Tools,
    to_image: &dyn Fn(Pos2) -> (f32, f32),
) {
    for step in primary_drag_steps(ui, response, rect) {
        match step {
            DragStep::Press(pos) => {
                session.begin_stroke(to_image(pos), tools.radius, tools.paints());
            }
            DragStep::Move(pos) if session.is_stroking() => {
                session.continue_stroke(to_image(pos));
            }
            DragStep::Release(pos) if session.is_stroking() => {
                // Join the release position before closing.
                session.continue_stroke(to_image(pos));
                session.end_stroke();
            }
            DragStep::Lost if session.is_stroking() => session.end_stroke(),
            _ => {}
        }
    }
}

/// Superpixel brush: like the brush, but each pointer step paints the superpixels it
/// touches whole; the stroke is one undo step.
#[allow(clippy::too_many_arguments)]
fn superpixel_brush_input(
    ui: &Ui,
    response: &Response,
    rect: Rect,
    session: &mut EditSession,
    tools: &Tools,
    sp: &Arc<Superpixels>,
    value: bool,
    to_image: &dyn Fn(Pos2) -> (f32, f32),
) {
    for step in primary_drag_steps(ui, response, rect) {
        match step {
            DragStep::Press(pos) => {
                session.begin_superpixel_stroke(Arc::clone(sp), to_image(pos), tools.radius, value);
            }
            DragStep::Move(pos) if session.is_stroking() => session.continue_stroke(to_image(pos)),
            DragStep::Release(pos) if session.is_stroking() => {
                session.continue_stroke(to_image(pos));
                session.end_stroke();
            }
            DragStep::Lost if session.is_stroking() => session.end_stroke(),
            _ => {}
        }
    }
}

/// Freehand: drag and release. Polygon: click vertices, then Enter, a double-click, or a
/// click on the first vertex. Esc drops it.
fn lasso_input(
    ui: &Ui,
    view: &mut CanvasView,
    response: &Response,
    session: &mut EditSession,
    t: &ImageTransform,
    value: bool,
) {
    let image_point = |p: Pos2| {
        let q = t.to_image(p);
        (q.x, q.y)
    };
    let mut close = false;
    if response.drag_started_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        let origin = press_origin(response).unwrap_or(p);
        view.lasso = vec![image_point(origin), image_point(p)];
        view.lasso_dragging = true;
    } else if view.lasso_dragging
        && response.dragged_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        let q = image_point(p);
        // Skip samples less than a screen point apart: they add vertices, not shape.
        if view.lasso.last().is_none_or(|&l| {
            (t.to_screen(pos2(l.0, l.1)) - t.to_screen(pos2(q.0, q.1))).length() >= 1.0
        }) {
            view.lasso.push(q);
        }
    }
    if (view.lasso_dragging && response.drag_stopped_by(PointerButton::Primary))
        || response.double_clicked_by(PointerButton::Primary)
    {
        close = true;
    } else if response.clicked_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        let first = view.lasso.first().map(|&(x, y)| t.to_screen(pos2(x, y)));
        if view.lasso.len() >= 3 && first.is_some_and(|f| (f - p).length() <= CLOSE_DISTANCE) {
            close = true;
        } else {
            view.lasso.push(image_point(p));
        }
    }
    if !view.lasso.is_empty() {
        let enter = Command::CloseLasso.consume(ui.ctx());
        let escape = Command::CancelLasso.consume(ui.ctx());
        close |= enter;
        if escape {
            view.lasso.clear();
            view.lasso_dragging = false;
        }
    }
    if close {
        let mut points = std::mem::take(&mut view.lasso);
        if view.lasso_dragging {
            // A drag leaves a vertex per screen point: fewer handles for editing, the
            // outline within half a screen point of what was drawn.
            points = polygon_edit::simplified(&points, 0.5 / t.scale);
        }
        view.lasso_dragging = false;
        session.fill_polygon_editable(&points, value);
    }
}

/// Edits the lasso's last polygon while no new outline is being drawn: a press on a
/// vertex drags it, a right-click on one deletes it, a click on an edge inserts one. Each
/// edit fills the polygon again (one undo step). Returns whether the pointer was taken,
/// so the lasso does not also start a new outline.
fn edit_polygon_input(
    view: &mut CanvasView,
    response: &Response,
    session: &mut EditSession,
    t: &ImageTransform,
    pointer: Option<Pos2>,
) -> bool {
    if !view.lasso.is_empty() {
        return false;
    }
    let Some(polygon) = session.editable_polygon().cloned() else {
        view.vertex_drag = None;
        return false;
    };
    let screen: Vec<(f32, f32)> = polygon
        .points
        .iter()
        .map(|&(x, y)| {
            let p = t.to_screen(pos2(x, y));
            (p.x, p.y)
        })
        .collect();
    let image_point = |p: Pos2| {
        let q = t.to_image(p);
        (q.x, q.y)
    };
    if response.drag_started_by(PointerButton::Primary)
        && let Some(origin) = press_origin(response)
        && let Some(i) = polygon_edit::vertex_at(&screen, (origin.x, origin.y), VERTEX_REACH)
    {
        view.vertex_drag = Some((i, polygon.points[i]));
    }
    if let Some((i, at)) = &mut view.vertex_drag {
        if let Some(p) = response.interact_pointer_pos().or(pointer) {
            *at = image_point(p);
        }
        if response.drag_stopped() || !response.dragged() {
            let (i, at) = (*i, *at);
            view.vertex_drag = None;
            session.reshape_polygon(polygon.moved(i, at));
        }
        return true;
    }
    let hit = |p: Pos2| polygon_edit::vertex_at(&screen, (p.x, p.y), VERTEX_REACH);
    if response.clicked_by(PointerButton::Secondary)
        && let Some(p) = response.interact_pointer_pos()
    {
        if let Some(smaller) = hit(p).and_then(|i| polygon.removed(i)) {
            session.reshape_polygon(smaller);
        }
        return true;
    }
    if response.clicked_by(PointerButton::Primary)
        && let Some(p) = response.interact_pointer_pos()
    {
        if hit(p).is_some() {
            return true;
        }
        if let Some((i, q)) = polygon_edit::edge_at(&screen, (p.x, p.y), EDGE_REACH) {
            session.reshape_polygon(polygon.inserted(i, image_point(pos2(q.0, q.1))));
            return true;
        }
    }
    // A press on a vertex that has not yet moved far enough to be a drag is not the start
    // of a new outline either.
    response.is_pointer_button_down_on() && press_origin(response).is_some_and(|o| hit(o).is_some())
}

/// The click tool: a click is "region", a right-click or Shift+click "not region", a
/// click on a point removes it, and a drag is a box. Each is answered on a worker; until
/// the tool is ready, a click says why it did nothing.
#[allow(clippy::too_many_arguments)]
fn click_input(
    ui: &Ui,
    view: &mut CanvasView,
    response: &Response,
    session: &EditSession,
    click: &mut ClickTool,
    prior: Option<PriorInput>,
    t: &ImageTransform,
    pointer: Option<Pos2>,
) -> Option<String> {
    let ctx = ui.ctx();
    let clamp = |p: Pos2| {
        let q = t.to_image(p);
        (
            q.x.clamp(0.0, t.size[0] as f32),
            q.y.clamp(0.0, t.size[1] as f32),
        )
    };
    if response.drag_started_by(PointerButton::Primary) {
        view.box_from = press_origin(response)
            .or(response.interact_pointer_pos())
            .map(clamp);
    }
    if view.box_from.is_some() && (response.drag_stopped() || !response.dragged()) {
        let from = view.box_from.take();
        if let (Some(from), Some(p)) = (from, response.interact_pointer_pos().or(pointer))
            && let Some(bbox) = pixel_box(from, clamp(p), t.size)
            && !click.drag_box(ctx, session, bbox, prior)
        {
            return click
                .unavailable()
                .map(|why| format!("nothing done: {why}"));
        }
        return None;
    }
    let negative = ui.input(|i| Command::NegativeClick.held(i));
    let positive = if response.clicked_by(PointerButton::Primary) {
        Some(!negative)
    } else if response.clicked_by(PointerButton::Secondary) {
        Some(false)
    } else {
        None
    };
    if let Some(positive) = positive
        && let Some(p) = response.interact_pointer_pos()
        && t.pixel_at(p).is_some()
    {
        let q = t.to_image(p);
        let reach = POINT_REACH / t.scale;
        if !click.click(ctx, session, (q.x, q.y), positive, reach, prior) {
            return click
                .unavailable()
                .map(|why| format!("nothing done: {why}"));
        }
    }
    None
}

/// The pixels between two corners (image pixels), if the box is at least 2 x 2.
fn pixel_box(a: (f32, f32), b: (f32, f32), size: [u32; 2]) -> Option<regseg_core::mask::PixelRect> {
    let rect = regseg_core::mask::PixelRect {
        x0: a.0.min(b.0).floor().max(0.0) as u32,
        y0: a.1.min(b.1).floor().max(0.0) as u32,
        x1: (a.0.max(b.0).ceil() as u32).min(size[0]),
        y1: (a.1.max(b.1).ceil() as u32).min(size[1]),
    };
    (rect.width() >= 2 && rect.height() >= 2).then_some(rect)
}

fn press_origin(response: &Response) -> Option<Pos2> {
    response.ctx.input(|i| i.pointer.press_origin())
}

fn click_fill(
    session: &mut EditSession,
    tools: &Tools,
    t: &ImageTransform,
    at: Pos2,
    rgb: &[u8],
    value: bool,
) -> Option<String> {
    let [x, y] = t.pixel_at(at)?;
    let result = match tools.tool {
        Tool::FillHole => session.fill_hole(x, y),
        Tool::ColourFill => session.fill_colour(rgb, x, y, tools.tolerance, value),
        _ => return None,
    };
    result.err().map(|e| format!("nothing filled: {e}"))
}

pub(crate) fn draw_box(painter: &egui::Painter, t: &ImageTransform, sample: &Sample) {
    let Some(b) = sample.box2d else {
        return;
    };
    let min = t.to_screen(pos2(b.x as f32, b.y as f32));
    let boxed = Rect::from_min_size(min, vec2(b.w as f32, b.h as f32) * t.scale);
    painter.rect_stroke(
        boxed,
        0.0,
        Stroke::new(2.0, BOX_COLOUR),
        StrokeKind::Outside,
    );
    if let Some(class) = &sample.object_class {
        painter.text(
            boxed.left_top() - vec2(0.0, 2.0),
            egui::Align2::LEFT_BOTTOM,
            class,
            egui::FontId::proportional(14.0),
            BOX_COLOUR,
        );
    }
}

/// Reviewers' scribbles: freehand lines over the image, in the pins' colour.
pub(crate) fn draw_scribbles(painter: &egui::Painter, t: &ImageTransform, scribbles: &[Scribble]) {
    for s in scribbles {
        let points: Vec<Pos2> = s.iter().map(|p| t.to_screen(pos2(p.x, p.y))).collect();
        // A white edge under the line keeps it visible on red and dark surfaces alike.
        painter.line(points.clone(), Stroke::new(4.5, Color32::WHITE));
        painter.line(points, Stroke::new(2.5, PIN_COLOUR));
    }
}

/// Reviewers' pins, numbered in the order the notes list them.
pub(crate) fn draw_pins(painter: &egui::Painter, t: &ImageTransform, pins: &[Pin]) {
    for (i, pin) in pins.iter().enumerate() {
        let at = t.to_screen(pos2(pin.x, pin.y));
        painter.circle(at, 9.0, PIN_COLOUR, Stroke::new(1.5, Color32::WHITE));
        painter.text(
            at,
            egui::Align2::CENTER_CENTER,
            (i + 1).to_string(),
            egui::FontId::proportional(12.0),
            Color32::WHITE,
        );
    }
}

/// A reviewer's own pins from earlier revisions: hollow and grey, labelled with the
/// revision (`r1`), so they read as context beside this round's filled pins.
pub(crate) fn draw_earlier_pins(painter: &egui::Painter, t: &ImageTransform, pins: &[(u32, Pin)]) {
    let grey = Color32::from_gray(215);
    for (rev, pin) in pins {
        let at = t.to_screen(pos2(pin.x, pin.y));
        painter.circle_stroke(at, 9.0, Stroke::new(2.5, Color32::BLACK));
        painter.circle_stroke(at, 9.0, Stroke::new(1.5, grey));
        painter.text(
            at + egui::vec2(0.0, -17.0),
            egui::Align2::CENTER_CENTER,
            format!("r{rev}"),
            egui::FontId::proportional(12.0),
            grey,
        );
    }
}

fn draw_lasso(
    painter: &egui::Painter,
    t: &ImageTransform,
    view: &CanvasView,
    pointer: Option<Pos2>,
) {
    if view.lasso.is_empty() {
        return;
    }
    let mut points: Vec<Pos2> = view
        .lasso
        .iter()
        .map(|&(x, y)| t.to_screen(pos2(x, y)))
        .collect();
    if !view.lasso_dragging
        && let Some(p) = pointer
    {
        // The edge the next click would add.
        points.push(p);
    }
    painter.add(egui::Shape::line(points, Stroke::new(1.5, LASSO_COLOUR)));
    let first = view.lasso[0];
    painter.circle_stroke(
        t.to_screen(pos2(first.0, first.1)),
        CLOSE_DISTANCE,
        Stroke::new(1.0, LASSO_COLOUR),
    );
}

/// The editable polygon: its outline and a handle on every vertex (the one being dragged
/// where the pointer is).
fn draw_editable_polygon(
    painter: &egui::Painter,
    t: &ImageTransform,
    view: &CanvasView,
    session: &EditSession,
) {
    let Some(polygon) = session.editable_polygon() else {
        return;
    };
    let mut points = polygon.points.clone();
    if let Some((i, at)) = view.vertex_drag
        && let Some(v) = points.get_mut(i)
    {
        *v = at;
    }
    let screen: Vec<Pos2> = points
        .iter()
        .map(|&(x, y)| t.to_screen(pos2(x, y)))
        .collect();
    painter.add(egui::Shape::closed_line(
        screen.clone(),
        Stroke::new(1.5, LASSO_COLOUR),
    ));
    for p in screen {
        painter.rect_filled(Rect::from_center_size(p, vec2(6.0, 6.0)), 1.0, LASSO_COLOUR);
        painter.rect_stroke(
            Rect::from_center_size(p, vec2(6.0, 6.0)),
            1.0,
            Stroke::new(1.0, Color32::BLACK),
            StrokeKind::Outside,
        );
    }
}

/// The click tool's prompt: green points (region), red points (not region), the box, and
/// the box being dragged.
fn draw_click_prompt(
    painter: &egui::Painter,
    t: &ImageTransform,
    view: &CanvasView,
    click: &ClickTool,
    session: &EditSession,
    pointer: Option<Pos2>,
) {
    let corners = |a: (f32, f32), b: (f32, f32)| {
        Rect::from_two_pos(t.to_screen(pos2(a.0, a.1)), t.to_screen(pos2(b.0, b.1)))
    };
    if let Some(shown) = click.shown(session) {
        if let Some(b) = shown.prompt.bbox {
            painter.rect_stroke(
                corners((b.x0 as f32, b.y0 as f32), (b.x1 as f32, b.y1 as f32)),
                0.0,
                Stroke::new(2.0, CLICK_BOX_COLOUR),
                StrokeKind::Outside,
            );
        }
        for c in &shown.prompt.clicks {
            let colour = if c.positive {
                POSITIVE_COLOUR
            } else {
                NEGATIVE_COLOUR
            };
            // A dark ring outside the white one, and a + or − inside, so a point reads on
            // the mask's colour as well as on the image.
            let at = t.to_screen(pos2(c.x, c.y));
            painter.circle_stroke(at, POINT_RADIUS + 1.5, Stroke::new(1.5, Color32::BLACK));
            painter.circle(at, POINT_RADIUS, colour, Stroke::new(1.5, Color32::WHITE));
            let arm = POINT_RADIUS * 0.55;
            let sign = Stroke::new(1.5, Color32::WHITE);
            painter.line_segment([at - vec2(arm, 0.0), at + vec2(arm, 0.0)], sign);
            if c.positive {
                painter.line_segment([at - vec2(0.0, arm), at + vec2(0.0, arm)], sign);
            }
        }
    }
    if let (Some(from), Some(p)) = (view.box_from, pointer) {
        let q = t.to_image(p);
        painter.rect_stroke(
            corners(from, (q.x, q.y)),
            0.0,
            Stroke::new(1.5, CLICK_BOX_COLOUR),
            StrokeKind::Outside,
        );
    }
}
