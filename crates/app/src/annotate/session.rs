//! The mask being edited for one sample: the strokes in progress and their undo history,
//! and what a step left beside the mask (the click tool's prompt, the lasso's editable
//! polygon), kept in step with that history so an undo takes a click's point back too.
//!
//! No egui here: the canvas turns pointer events into image coordinates and calls these.

use std::sync::Arc;
use std::time::Instant;

use regseg_core::horizon::horizon_row;
use regseg_core::mask::{Mask, PixelRect};
use regseg_core::paint::fill::{self, FillError};
use regseg_core::paint::undo::{History, Patch, StrokeRecorder};
use regseg_core::paint::{brush, lasso, superpixel};
use regseg_core::superpixels::Superpixels;

use super::click_tool::ClickSession;
use super::polygon_edit::EditablePolygon;

/// Undo memory per sample: deep enough for hundreds of brush strokes on a 1600 x 900 mask.
const HISTORY_BYTES: usize = 128 << 20;

struct ActiveStroke {
    recorder: StrokeRecorder,
    last: (f32, f32),
    radius: f32,
    value: bool,
    /// Set for a superpixel-brush stroke: it paints whole superpixels, not a disc.
    superpixels: Option<Arc<Superpixels>>,
}

/// What a step left beside the mask; the state in force is the latest step's.
#[derive(Clone)]
pub enum StepState {
    /// The click tool's prompt and start mask after this click (or box, or removal).
    Click(Arc<ClickSession>),
    /// The lasso's polygon after this fill or vertex edit.
    Polygon(Arc<EditablePolygon>),
}

pub struct EditSession {
    token: String,
    mask: Mask,
    history: History,
    /// One entry per undo step of `history` (None: a step that left nothing beside the
    /// mask), and one per redo step.
    states: Vec<Option<StepState>>,
    redo_states: Vec<Option<StepState>>,
    /// Set when another tool is chosen: the last polygon is no longer editable.
    polygon_sealed: bool,
    stroke: Option<ActiveStroke>,
    /// The revision the mask started from (None: started empty).
    base_revision: Option<u32>,
    /// When work on this sample began, for the submit's `time_spent`.
    started: Instant,
    /// Time spent before this session (a restored draft's).
    prior_secs: f64,
    /// Counts every change to the mask (stroke, fill, undo, redo), so autosave can tell
    /// whether anything changed since it last wrote.
    edits: u64,
}

impl EditSession {
    pub fn new(token: String, mask: Mask, base_revision: Option<u32>) -> EditSession {
        EditSession {
            token,
            mask,
            history: History::new(HISTORY_BYTES),
            states: Vec::new(),
            redo_states: Vec::new(),
            polygon_sealed: false,
            stroke: None,
            base_revision,
            started: Instant::now(),
            prior_secs: 0.0,
            edits: 0,
        }
    }

    pub fn add_time_spent(&mut self, secs: f64) {
        self.prior_secs += secs.max(0.0);
    }

    /// Changes completed so far (a stroke counts once it ends).
    pub fn edits(&self) -> u64 {
        self.edits
    }

    pub fn token(&self) -> &str {
        &self.token
    }
    pub fn mask(&self) -> &Mask {
        &self.mask
    }
    /// For the overlay upload, which takes the dirty rectangle.
    pub fn mask_mut(&mut self) -> &mut Mask {
        &mut self.mask
    }
    pub fn base_revision(&self) -> Option<u32> {
        self.base_revision
    }
    pub fn history(&self) -> &History {
        &self.history
    }
    pub fn is_stroking(&self) -> bool {
        self.stroke.is_some()
    }
    pub fn elapsed_secs(&self) -> f64 {
        self.prior_secs + self.started.elapsed().as_secs_f64()
    }

    /// Starts a stroke with one dab at `at` (image pixels); `value` false erases.
    pub fn begin_stroke(&mut self, at: (f32, f32), radius: f32, value: bool) {
        self.end_stroke();
        let mut recorder = StrokeRecorder::default();
        brush::dab(&mut self.mask, &mut recorder, at.0, at.1, radius, value);
        self.stroke = Some(ActiveStroke {
            recorder,
            last: at,
            radius,
            value,
            superpixels: None,
        });
    }

    /// Starts a superpixel-brush stroke at `at`: the superpixels within `radius` are
    /// painted whole (below the horizon), and so is every one the stroke goes on to touch.
    pub fn begin_superpixel_stroke(
        &mut self,
        sp: Arc<Superpixels>,
        at: (f32, f32),
        radius: f32,
        value: bool,
    ) {
        self.end_stroke();
        let mut recorder = StrokeRecorder::default();
        let labels = superpixel::labels_along(&sp, &[at], radius);
        let horizon = horizon_row(self.mask.height());
        superpixel::paint_labels(&mut self.mask, &mut recorder, &sp, &labels, horizon, value);
        self.stroke = Some(ActiveStroke {
            recorder,
            last: at,
            radius,
            value,
            superpixels: Some(sp),
        });
    }

    /// Joins the last pointer sample to `to`, so fast motion leaves no gaps.
    pub fn continue_stroke(&mut self, to: (f32, f32)) {
        let Some(s) = &mut self.stroke else {
            return;
        };
        if s.last == to {
            return;
        }
        if let Some(sp) = &s.superpixels {
            let labels = superpixel::labels_along(sp, &[s.last, to], s.radius);
            let horizon = horizon_row(self.mask.height());
            superpixel::paint_labels(
                &mut self.mask,
                &mut s.recorder,
                sp,
                &labels,
                horizon,
                s.value,
            );
            s.last = to;
            return;
        }
        brush::segment(
            &mut self.mask,
            &mut s.recorder,
            s.last,
            to,
            s.radius,
            s.value,
        );
        s.last = to;
    }

    /// Closes the stroke in progress as one undo step.
    pub fn end_stroke(&mut self) {
        if let Some(s) = self.stroke.take() {
            let patch = s.recorder.finish(&self.mask);
            self.push(patch, None);
            self.edits += 1;
        }
    }

    /// Records a step: a plain edit only when it changed pixels; a step with a state
    /// (a click, a polygon edit) even when it did not, since its point or vertex changed.
    /// Returns whether a step was recorded.
    fn push(&mut self, patch: Patch, state: Option<StepState>) -> bool {
        match &state {
            None if patch.is_empty() => return false,
            None => self.history.push(patch),
            Some(_) => self.history.push_kept(patch),
        }
        self.states.push(state);
        self.redo_states.clear();
        // The history drops its oldest steps past its memory bound; so do the states.
        let dropped = self.states.len().saturating_sub(self.history.len());
        self.states.drain(..dropped);
        true
    }

    /// Runs one whole-shape edit (fill, lasso, clear) as one undo step.
    fn edit<T>(&mut self, f: impl FnOnce(&mut Mask, &mut StrokeRecorder) -> T) -> T {
        self.edit_with(None, f)
    }

    fn edit_with<T>(
        &mut self,
        state: Option<StepState>,
        f: impl FnOnce(&mut Mask, &mut StrokeRecorder) -> T,
    ) -> T {
        self.end_stroke();
        let mut recorder = StrokeRecorder::default();
        let out = f(&mut self.mask, &mut recorder);
        let patch = recorder.finish(&self.mask);
        if self.push(patch, state) {
            self.edits += 1;
        }
        out
    }

    /// The state the latest step left (None after a plain edit, or with no steps).
    pub fn state(&self) -> Option<&StepState> {
        self.states.last()?.as_ref()
    }

    /// The click tool's session in force: the latest step was a click.
    pub fn click_session(&self) -> Option<&Arc<ClickSession>> {
        match self.state()? {
            StepState::Click(c) => Some(c),
            StepState::Polygon(_) => None,
        }
    }

    /// The click tool's answer for `click`: the mask becomes `result`, one undo step even
    /// when no pixel changed (the point itself is undone). False when the size differs.
    pub fn apply_click(&mut self, result: &Mask, click: ClickSession) -> bool {
        self.replace_step(result, StepState::Click(Arc::new(click)))
    }

    /// Fills (or clears) the polygon through `points` (image pixels) and keeps it
    /// editable until another tool is chosen.
    pub fn fill_polygon_editable(
        &mut self,
        points: &[(f32, f32)],
        value: bool,
    ) -> Option<PixelRect> {
        self.end_stroke();
        let base = Arc::new(self.mask.clone());
        let mut recorder = StrokeRecorder::default();
        let rect = lasso::fill_polygon(&mut self.mask, &mut recorder, points, value)?;
        let polygon = EditablePolygon {
            points: points.to_vec(),
            value,
            base,
        };
        let patch = recorder.finish(&self.mask);
        self.push(patch, Some(StepState::Polygon(Arc::new(polygon))));
        self.edits += 1;
        self.polygon_sealed = false;
        Some(rect)
    }

    /// The lasso's last polygon while it can be edited.
    pub fn editable_polygon(&self) -> Option<&Arc<EditablePolygon>> {
        match self.state()? {
            StepState::Polygon(p) if !self.polygon_sealed => Some(p),
            _ => None,
        }
    }

    /// Another tool was chosen: the last polygon stays as filled, no longer editable.
    pub fn seal_polygon(&mut self) {
        self.polygon_sealed = true;
    }

    /// The editable polygon changed shape: it is filled again over the mask it was first
    /// filled over, as one undo step. False when nothing is editable or the new shape is
    /// degenerate.
    pub fn reshape_polygon(&mut self, polygon: EditablePolygon) -> bool {
        if self.editable_polygon().is_none() {
            return false;
        }
        let mut target = (*polygon.base).clone();
        let mut scratch = StrokeRecorder::default();
        if lasso::fill_polygon(&mut target, &mut scratch, &polygon.points, polygon.value).is_none()
        {
            return false;
        }
        self.replace_step(&target, StepState::Polygon(Arc::new(polygon)))
    }

    /// The mask becomes `with` as one step carrying `state`; only the changed rectangle
    /// is recorded and uploaded.
    fn replace_step(&mut self, with: &Mask, state: StepState) -> bool {
        if (with.width(), with.height()) != (self.mask.width(), self.mask.height()) {
            return false;
        }
        self.edit_with(Some(state), |m, r| copy_changed(m, r, with));
        true
    }

    /// Fills (or clears) the polygon through `points` (image pixels).
    pub fn fill_polygon(&mut self, points: &[(f32, f32)], value: bool) -> Option<PixelRect> {
        self.edit(|m, r| lasso::fill_polygon(m, r, points, value))
    }

    /// Fills the enclosed background gap around (x, y).
    pub fn fill_hole(&mut self, x: u32, y: u32) -> Result<PixelRect, FillError> {
        self.edit(|m, r| fill::fill_hole(m, r, x, y))
    }

    /// Fills (or clears) the image region of similar colour around (x, y); `rgb` is the
    /// image, 3 bytes per pixel, at the mask's size.
    pub fn fill_colour(
        &mut self,
        rgb: &[u8],
        x: u32,
        y: u32,
        tolerance: u8,
        value: bool,
    ) -> Result<PixelRect, FillError> {
        self.edit(|m, r| {
            let horizon = horizon_row(m.height());
            fill::fill_similar_colour(m, r, rgb, x, y, tolerance, horizon, value)
        })
    }

    /// Fills (or clears) the superpixels grown from the one under (x, y): similar mean
    /// colour, no strong edge crossed, nothing above the horizon.
    pub fn fill_superpixels(
        &mut self,
        sp: &Superpixels,
        x: u32,
        y: u32,
        tolerance: f32,
        value: bool,
    ) -> Result<PixelRect, FillError> {
        self.edit(|m, r| {
            let horizon = horizon_row(m.height());
            let labels = superpixel::grow(sp, x, y, tolerance, horizon)?;
            Ok(superpixel::paint_labels(m, r, sp, &labels, horizon, value))
        })
    }

    /// Replaces the whole mask with `with` (a model's proposal), as one undo step; false
    /// when the size differs or nothing would change.
    pub fn replace_with(&mut self, with: &Mask) -> bool {
        if (with.width(), with.height()) != (self.mask.width(), self.mask.height())
            || with.as_bytes() == self.mask.as_bytes()
        {
            return false;
        }
        self.edit(|m, r| copy_changed(m, r, with));
        true
    }

    /// Clears the whole mask (undoable like any stroke); false if it was already empty.
    pub fn clear(&mut self) -> bool {
        if self.mask.count_foreground() == 0 {
            return false;
        }
        self.edit(|m, r| {
            let all = m.full_rect();
            r.touch(m, all);
            for y in 0..m.height() {
                m.row_mut(y).fill(0);
            }
            m.mark_dirty(all);
        });
        true
    }

    pub fn undo(&mut self) -> bool {
        self.end_stroke();
        let undone = self.history.undo(&mut self.mask);
        if undone {
            let state = self.states.pop().flatten();
            self.redo_states.push(state);
        }
        self.edits += undone as u64;
        undone
    }

    pub fn redo(&mut self) -> bool {
        self.end_stroke();
        let redone = self.history.redo(&mut self.mask);
        if redone {
            let state = self.redo_states.pop().flatten();
            self.states.push(state);
        }
        self.edits += redone as u64;
        redone
    }

    /// After a submit, the mask on screen is that revision.
    pub fn submitted(&mut self, revision: u32) {
        self.base_revision = Some(revision);
        self.started = Instant::now();
        self.prior_secs = 0.0;
    }
}

/// Copies `with` into `m` over the rectangle where they differ (recorded for undo first).
fn copy_changed(m: &mut Mask, r: &mut StrokeRecorder, with: &Mask) {
    let Some(rect) = changed_rect(m, with) else {
        return;
    };
    r.touch(m, rect);
    for y in rect.y0..rect.y1 {
        let (x0, x1) = (rect.x0 as usize, rect.x1 as usize);
        m.row_mut(y)[x0..x1].copy_from_slice(&with.row(y)[x0..x1]);
    }
    m.mark_dirty(rect);
}

/// The smallest rectangle holding every pixel where two masks of one size differ.
fn changed_rect(a: &Mask, b: &Mask) -> Option<PixelRect> {
    let mut out: Option<PixelRect> = None;
    for y in 0..a.height() {
        let (ra, rb) = (a.row(y), b.row(y));
        let Some(first) = ra.iter().zip(rb).position(|(p, q)| p != q) else {
            continue;
        };
        let last = ra
            .iter()
            .zip(rb)
            .rposition(|(p, q)| p != q)
            .unwrap_or(first);
        let row = PixelRect {
            x0: first as u32,
            y0: y,
            x1: last as u32 + 1,
            y1: y + 1,
        };
        out = Some(out.map_or(row, |o| o.union(&row)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stroke_is_one_undo_step_and_redo_repaints_it_exactly() {
        let mut s = EditSession::new("t".into(), Mask::new(64, 48), None);
        s.begin_stroke((5.0, 5.0), 3.0, true);
        s.continue_stroke((30.0, 20.0));
        s.continue_stroke((50.0, 40.0));
        s.end_stroke();
        let painted = s.mask().clone();
        assert!(painted.get(30, 20) && painted.get(5, 5) && painted.get(50, 40));
        assert!(!painted.get(60, 5));
        assert_eq!(s.history().len(), 1);

        assert!(s.undo());
        assert_eq!(s.mask().count_foreground(), 0);
        assert!(s.redo());
        assert_eq!(s.mask().as_bytes(), painted.as_bytes());
    }

    #[test]
    fn erasing_clears_what_a_stroke_painted() {
        let mut s = EditSession::new("t".into(), Mask::new(40, 40), None);
        s.begin_stroke((20.0, 20.0), 8.0, true);
        s.end_stroke();
        s.begin_stroke((20.0, 20.0), 10.0, false);
        s.end_stroke();
        assert_eq!(s.mask().count_foreground(), 0);
        assert!(s.undo());
        assert!(s.mask().get(20, 20));
    }

    #[test]
    fn fills_lasso_and_clear_are_one_undo_step_each() {
        let mut s = EditSession::new("t".into(), Mask::new(40, 30), None);
        let square = [(5.0, 5.0), (35.0, 5.0), (35.0, 25.0), (5.0, 25.0)];
        s.fill_polygon(&square, true).unwrap();
        let inner = [(10.0, 10.0), (20.0, 10.0), (20.0, 20.0), (10.0, 20.0)];
        s.fill_polygon(&inner, false).unwrap();
        assert!(!s.mask().get(15, 15));
        s.fill_hole(15, 15).unwrap();
        assert!(s.mask().get(15, 15));
        assert!(s.fill_hole(0, 0).is_err(), "the outside is not a hole");
        let rgb = vec![7u8; 40 * 30 * 3];
        // The colour fill takes everything at or below the horizon, nothing above it,
        // and refuses a click above it.
        let horizon = regseg_core::horizon::horizon_row(30);
        assert!(
            s.fill_colour(&rgb, 0, 0, 0, true).is_err(),
            "above the horizon"
        );
        s.fill_colour(&rgb, 0, 29, 0, true).unwrap();
        let filled = s.mask().count_foreground();
        let below = 40 * (30 - horizon as u64);
        let square_above = 30 * (horizon as u64 - 5);
        assert_eq!(filled, below + square_above);
        assert!(s.clear());
        assert_eq!(s.mask().count_foreground(), 0);
        // Five steps (the refused fills left none), undone one by one.
        assert_eq!(s.history().len(), 5);
        assert!(s.undo());
        assert_eq!(s.mask().count_foreground(), filled);
        assert!(s.undo());
        assert!(s.undo());
        assert!(!s.mask().get(15, 15));
        assert!(s.undo());
        assert!(s.mask().get(5, 5) && s.mask().get(15, 15));
    }

    fn clicked(start: &Mask, n: usize) -> ClickSession {
        use regseg_core::click_region::{Click, Prompt};
        ClickSession {
            prompt: Prompt {
                clicks: (0..n)
                    .map(|i| Click {
                        x: i as f32,
                        y: 1.0,
                        positive: true,
                        gap: None,
                    })
                    .collect(),
                bbox: None,
            },
            start: Arc::new(start.clone()),
            start_is_proposal: false,
        }
    }

    #[test]
    fn a_click_is_one_step_even_when_no_pixel_changes_and_undo_takes_its_point_back() {
        let empty = Mask::new(20, 10);
        let mut s = EditSession::new("t".into(), empty.clone(), None);
        let mut one = empty.clone();
        one.set(3, 3, true);
        assert!(s.apply_click(&one, clicked(&empty, 1)));
        // A second click that changes nothing (a "not region" point outside it).
        assert!(s.apply_click(&one, clicked(&empty, 2)));
        assert_eq!(s.history().len(), 2);
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 2);
        assert!(s.undo());
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 1);
        assert!(s.mask().get(3, 3));
        assert!(s.undo());
        assert!(s.click_session().is_none());
        assert_eq!(s.mask().count_foreground(), 0);
        assert!(s.redo());
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 1);
        // Another tool's edit ends the click session.
        s.begin_stroke((15.0, 5.0), 1.0, true);
        s.end_stroke();
        assert!(s.click_session().is_none());
        assert!(s.undo());
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 1);
    }

    #[test]
    fn a_polygon_edit_fills_over_the_mask_it_was_first_filled_over() {
        let mut s = EditSession::new("t".into(), Mask::new(40, 30), None);
        s.begin_stroke((35.0, 25.0), 2.0, true);
        s.end_stroke();
        let painted = s.mask().count_foreground();
        let square = [(5.0, 5.0), (15.0, 5.0), (15.0, 15.0), (5.0, 15.0)];
        s.fill_polygon_editable(&square, true).unwrap();
        assert_eq!(s.mask().count_foreground(), painted + 100);
        let moved = s.editable_polygon().unwrap().moved(2, (25.0, 15.0));
        assert!(s.reshape_polygon(moved.clone()));
        // The old square's pixels outside the new shape are gone; the stroke stays.
        assert!(s.mask().get(20, 12) && s.mask().get(35, 25));
        assert_eq!(s.editable_polygon().unwrap().points[2], (25.0, 15.0));
        assert!(s.undo());
        assert_eq!(s.editable_polygon().unwrap().points[2], (15.0, 15.0));
        assert_eq!(s.mask().count_foreground(), painted + 100);
        // Once another tool is chosen, the polygon is only pixels.
        s.seal_polygon();
        assert!(s.editable_polygon().is_none());
        assert!(!s.reshape_polygon(moved));
    }

    #[test]
    fn undo_during_a_stroke_closes_it_first() {
        let mut s = EditSession::new("t".into(), Mask::new(20, 20), None);
        s.begin_stroke((10.0, 10.0), 2.0, true);
        assert!(s.undo());
        assert!(!s.is_stroking());
        assert_eq!(s.mask().count_foreground(), 0);
    }
}
