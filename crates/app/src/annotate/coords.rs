//! Screen <-> image coordinates for an image drawn scaled (aspect kept) on screen.
//!
//! One small pure type, so painting, the cursor and tests all map points the same way.

use egui::{Pos2, Rect, Vec2, pos2, vec2};

/// Where the image lies on screen: its top-left corner and points per image pixel.
/// Image coordinates are continuous: pixel (x, y) covers `x..x+1` by `y..y+1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageTransform {
    pub origin: Pos2,
    pub scale: f32,
    pub size: [u32; 2],
}

impl ImageTransform {
    /// The image of `size` pixels fitted into `avail` points with its top-left at `origin`.
    pub fn fit(origin: Pos2, avail: Vec2, size: [u32; 2]) -> ImageTransform {
        let (w, h) = (size[0].max(1) as f32, size[1].max(1) as f32);
        // A floor keeps a collapsed panel from producing a zero (non-invertible) scale.
        let scale = (avail.x / w).min(avail.y / h).max(0.01);
        ImageTransform {
            origin,
            scale,
            size,
        }
    }

    /// The screen rectangle the whole image covers.
    pub fn rect(&self) -> Rect {
        Rect::from_min_size(
            self.origin,
            vec2(
                self.size[0] as f32 * self.scale,
                self.size[1] as f32 * self.scale,
            ),
        )
    }

    pub fn to_image(&self, screen: Pos2) -> Pos2 {
        pos2(
            (screen.x - self.origin.x) / self.scale,
            (screen.y - self.origin.y) / self.scale,
        )
    }

    pub fn to_screen(&self, image: Pos2) -> Pos2 {
        pos2(
            self.origin.x + image.x * self.scale,
            self.origin.y + image.y * self.scale,
        )
    }

    /// The pixel under a screen point, if it is on the image.
    pub fn pixel_at(&self, screen: Pos2) -> Option<[u32; 2]> {
        let p = self.to_image(screen);
        let inside =
            p.x >= 0.0 && p.y >= 0.0 && p.x < self.size[0] as f32 && p.y < self.size[1] as f32;
        inside.then_some([p.x as u32, p.y as u32])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_keeps_aspect_and_maps_both_ways() {
        let t = ImageTransform::fit(pos2(100.0, 50.0), vec2(800.0, 900.0), [160, 90]);
        assert_eq!(t.scale, 5.0);
        assert_eq!(
            t.rect(),
            Rect::from_min_size(pos2(100.0, 50.0), vec2(800.0, 450.0))
        );
        assert_eq!(t.to_image(pos2(100.0, 50.0)), pos2(0.0, 0.0));
        assert_eq!(t.to_image(pos2(112.5, 60.0)), pos2(2.5, 2.0));
        assert_eq!(t.to_screen(pos2(2.5, 2.0)), pos2(112.5, 60.0));
        assert_eq!(t.pixel_at(pos2(112.5, 60.0)), Some([2, 2]));
        assert_eq!(t.pixel_at(pos2(99.0, 60.0)), None);
        assert_eq!(t.pixel_at(pos2(900.0, 60.0)), None);
    }

    #[test]
    fn a_tiny_panel_still_gives_an_invertible_transform() {
        let t = ImageTransform::fit(pos2(0.0, 0.0), vec2(0.0, 0.0), [1600, 900]);
        assert!(t.scale > 0.0);
        let p = pos2(3.0, 4.0);
        assert_eq!(t.to_image(t.to_screen(p)), p);
    }
}
