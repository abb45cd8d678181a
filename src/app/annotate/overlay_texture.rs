//! The mask as a second texture over the image: uploaded whole once per sample, then
//! only the mask's dirty rectangle per frame (`TextureHandle::set_partial`).

use egui::{Color32, ColorImage, TextureHandle, TextureId, TextureOptions};

use crate::core::mask::{Mask, PixelRect};

/// Nearest sampling keeps mask edges crisp when the image is scaled up.
const OPTIONS: TextureOptions = TextureOptions::NEAREST;

/// Green (0, 200, 0) at 45 % opacity, premultiplied: the road shows through, and green is
/// rare on road surface.
pub const DEFAULT_COLOUR: Color32 = Color32::from_rgba_premultiplied(0, 90, 0, 115);

pub struct OverlayTexture {
    texture: TextureHandle,
    colour: Color32,
}

impl OverlayTexture {
    /// Uploads the whole mask and clears its dirty rectangle.
    pub fn new(ctx: &egui::Context, name: &str, mask: &mut Mask, colour: Color32) -> Self {
        let image = overlay_pixels(mask, mask.full_rect(), colour);
        mask.take_dirty();
        OverlayTexture {
            texture: ctx.load_texture(name, image, OPTIONS),
            colour,
        }
    }

    /// Uploads what changed since the last call; returns the rectangle uploaded.
    pub fn sync(&mut self, mask: &mut Mask) -> Option<PixelRect> {
        let rect = mask.take_dirty()?;
        let image = overlay_pixels(mask, rect, self.colour);
        self.texture
            .set_partial([rect.x0 as usize, rect.y0 as usize], image, OPTIONS);
        Some(rect)
    }

    pub fn id(&self) -> TextureId {
        self.texture.id()
    }
}

/// The RGBA pixels of `rect`: `colour` where the mask is set, transparent elsewhere.
pub fn overlay_pixels(mask: &Mask, rect: PixelRect, colour: Color32) -> ColorImage {
    let mut pixels = Vec::with_capacity(rect.width() as usize * rect.height() as usize);
    for y in rect.y0..rect.y1 {
        let row = &mask.row(y)[rect.x0 as usize..rect.x1 as usize];
        pixels.extend(
            row.iter()
                .map(|&b| if b != 0 { colour } else { Color32::TRANSPARENT }),
        );
    }
    ColorImage::new([rect.width() as usize, rect.height() as usize], pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_follow_the_mask_inside_the_rect() {
        let mut m = Mask::new(8, 6);
        m.set(3, 2, true);
        let rect = PixelRect {
            x0: 2,
            y0: 1,
            x1: 5,
            y1: 3,
        };
        let img = overlay_pixels(&m, rect, DEFAULT_COLOUR);
        assert_eq!(img.size, [3, 2]);
        assert_eq!(img.pixels[3 + 1], DEFAULT_COLOUR);
        assert_eq!(
            img.pixels.iter().filter(|&&p| p == DEFAULT_COLOUR).count(),
            1
        );
    }

    #[test]
    fn after_the_first_upload_only_the_dirty_rect_is_sent() {
        let ctx = egui::Context::default();
        let mut mask = Mask::new(100, 80);
        let mut overlay = None;
        let mut first = ctx.run_ui(Default::default(), |ui| {
            overlay = Some(OverlayTexture::new(
                ui.ctx(),
                "overlay",
                &mut mask,
                DEFAULT_COLOUR,
            ));
        });
        let mut overlay = overlay.unwrap();
        // Taken out of the delta: a delta dropped with changes in it panics (by design).
        let full = std::mem::take(&mut first.textures_delta.set)[&overlay.id()].clone();
        assert_eq!(full.len(), 1);
        assert_eq!(full[0].pos, None);

        mask.fill_span(10, 20, 30, true);
        let mut out = ctx.run_ui(Default::default(), |_| {
            assert!(overlay.sync(&mut mask).is_some());
            assert!(overlay.sync(&mut mask).is_none());
        });
        let partial = std::mem::take(&mut out.textures_delta.set)[&overlay.id()].clone();
        assert_eq!(partial.len(), 1);
        assert_eq!(partial[0].pos, Some([20, 10]));
        assert_eq!(partial[0].image.size(), [10, 1]);
    }
}
