//! The mask being edited for one sample: the strokes in progress and their undo history.
//!
//! No egui here: the canvas turns pointer events into image coordinates and calls these.

use std::sync::Arc;
use std::time::Instant;

use crate::core::horizon::horizon_row;
use crate::core::mask::{Mask, PixelRect};
use crate::core::paint::fill::{self, FillError};
use crate::core::paint::undo::{History, StrokeRecorder};
use crate::core::paint::{brush, lasso, superpixel};
use crate::core::superpixels::Superpixels;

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

pub struct EditSession {
    token: String,
    mask: Mask,
    history: History,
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
            self.history.push(s.recorder.finish(&self.mask));
            self.edits += 1;
        }
    }

    /// Runs one whole-shape edit (fill, lasso, clear) as one undo step.
    fn edit<T>(&mut self, f: impl FnOnce(&mut Mask, &mut StrokeRecorder) -> T) -> T {
        self.end_stroke();
        let mut recorder = StrokeRecorder::default();
        let out = f(&mut self.mask, &mut recorder);
        let patch = recorder.finish(&self.mask);
        if !patch.is_empty() {
            self.history.push(patch);
            self.edits += 1;
        }
        out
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
        self.edit(|m, r| {
            let all = m.full_rect();
            r.touch(m, all);
            for y in 0..m.height() {
                m.row_mut(y).copy_from_slice(with.row(y));
            }
            m.mark_dirty(all);
        });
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
        self.edits += undone as u64;
        undone
    }

    pub fn redo(&mut self) -> bool {
        self.end_stroke();
        let redone = self.history.redo(&mut self.mask);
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
        let horizon = crate::core::horizon::horizon_row(30);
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

    #[test]
    fn undo_during_a_stroke_closes_it_first() {
        let mut s = EditSession::new("t".into(), Mask::new(20, 20), None);
        s.begin_stroke((10.0, 10.0), 2.0, true);
        assert!(s.undo());
        assert!(!s.is_stroking());
        assert_eq!(s.mask().count_foreground(), 0);
    }
}
