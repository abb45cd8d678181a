//! Zoom and pan of the canvas: fitted to the panel until the user zooms, then a scale and
//! an offset that the wheel (about the cursor) and drags change.
//!
//! Pure over egui's geometry types, so the maths is unit-tested without a frame.

use egui::{Pos2, Rect, Vec2};

use super::coords::ImageTransform;

/// The largest zoom: 32 screen points per image pixel, enough to place single pixels.
pub const MAX_SCALE: f32 = 32.0;
/// Zoom steps per wheel notch (one notch is about 50 points of scroll in egui).
const WHEEL_ZOOM_PER_POINT: f32 = 1.0 / 250.0;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Viewport {
    /// The whole image, as large as the panel allows, centred.
    #[default]
    Fit,
    /// `scale` points per image pixel; the image's top-left at `offset` from the panel's.
    Manual { scale: f32, offset: Vec2 },
}

impl Viewport {
    /// Where the image lies in `panel` this frame.
    pub fn transform(&self, panel: Rect, size: [u32; 2]) -> ImageTransform {
        match *self {
            Viewport::Fit => {
                let t = ImageTransform::fit(panel.min, panel.size(), size);
                // Centred: the spare room is split on both sides.
                let spare = panel.size() - t.rect().size();
                ImageTransform {
                    origin: panel.min + (spare / 2.0).max(Vec2::ZERO),
                    ..t
                }
            }
            Viewport::Manual { scale, offset } => ImageTransform {
                origin: panel.min + offset,
                scale,
                size,
            },
        }
    }

    /// The smallest zoom: a quarter of the fitted size (never below 1 %).
    fn min_scale(panel: Rect, size: [u32; 2]) -> f32 {
        (ImageTransform::fit(panel.min, panel.size(), size).scale / 4.0).max(0.01)
    }

    /// Sets the scale, keeping the image point under `anchor` (a screen point) in place.
    pub fn zoom_to(&mut self, panel: Rect, size: [u32; 2], anchor: Pos2, scale: f32) {
        let t = self.transform(panel, size);
        let scale = scale.clamp(Self::min_scale(panel, size), MAX_SCALE);
        let under = t.to_image(anchor);
        let origin = anchor - under.to_vec2() * scale;
        *self = Viewport::Manual {
            scale,
            offset: origin - panel.min,
        };
    }

    /// Zooms by `factor` about `anchor`.
    pub fn zoom_by(&mut self, panel: Rect, size: [u32; 2], anchor: Pos2, factor: f32) {
        let scale = self.transform(panel, size).scale * factor;
        self.zoom_to(panel, size, anchor, scale);
    }

    /// The wheel: scrolling up (positive `delta_y` points) zooms in about the cursor.
    pub fn wheel(&mut self, panel: Rect, size: [u32; 2], anchor: Pos2, delta_y: f32) {
        if delta_y != 0.0 {
            let factor = (delta_y * WHEEL_ZOOM_PER_POINT).exp();
            self.zoom_by(panel, size, anchor, factor);
        }
    }

    /// Moves the image by `delta` screen points.
    pub fn pan(&mut self, panel: Rect, size: [u32; 2], delta: Vec2) {
        let t = self.transform(panel, size);
        *self = Viewport::Manual {
            scale: t.scale,
            offset: t.origin - panel.min + delta,
        };
    }

    /// One screen point per image pixel, about `anchor` (the cursor, or the panel centre).
    pub fn actual_size(&mut self, panel: Rect, size: [u32; 2], anchor: Option<Pos2>) {
        let anchor = anchor.unwrap_or_else(|| panel.center());
        self.zoom_to(panel, size, anchor, 1.0);
    }

    /// The scale shown in the status bar, relative to the image's pixels (1.0 = 1:1).
    pub fn scale(&self, panel: Rect, size: [u32; 2]) -> f32 {
        self.transform(panel, size).scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::{pos2, vec2};

    const PANEL: Rect = Rect {
        min: pos2(100.0, 50.0),
        max: pos2(900.0, 650.0),
    };
    const SIZE: [u32; 2] = [1600, 900];

    #[test]
    fn fit_centres_the_image_in_the_panel() {
        let t = Viewport::Fit.transform(PANEL, SIZE);
        assert_eq!(t.scale, 0.5);
        // 800 x 450 in an 800 x 600 panel: 75 points above and below.
        assert_eq!(t.origin, pos2(100.0, 125.0));
    }

    #[test]
    fn zooming_keeps_the_point_under_the_cursor_still() {
        let mut v = Viewport::Fit;
        let cursor = pos2(400.0, 300.0);
        let before = v.transform(PANEL, SIZE).to_image(cursor);
        v.zoom_by(PANEL, SIZE, cursor, 3.0);
        let t = v.transform(PANEL, SIZE);
        assert!((t.scale - 1.5).abs() < 1e-6);
        let after = t.to_image(cursor);
        assert!((after - before).length() < 1e-3, "{before:?} -> {after:?}");
    }

    #[test]
    fn zoom_reaches_eight_times_and_is_clamped() {
        let mut v = Viewport::Fit;
        for _ in 0..100 {
            v.wheel(PANEL, SIZE, PANEL.center(), 50.0);
        }
        assert_eq!(v.scale(PANEL, SIZE), MAX_SCALE);
        const { assert!(MAX_SCALE >= 8.0) };
        for _ in 0..200 {
            v.wheel(PANEL, SIZE, PANEL.center(), -50.0);
        }
        assert_eq!(v.scale(PANEL, SIZE), 0.5 / 4.0);
    }

    #[test]
    fn pan_moves_the_image_by_the_drag_and_one_to_one_is_native() {
        let mut v = Viewport::Fit;
        let before = v.transform(PANEL, SIZE).origin;
        v.pan(PANEL, SIZE, vec2(30.0, -20.0));
        assert_eq!(v.transform(PANEL, SIZE).origin, before + vec2(30.0, -20.0));
        v.actual_size(PANEL, SIZE, None);
        assert_eq!(v.scale(PANEL, SIZE), 1.0);
    }
}
