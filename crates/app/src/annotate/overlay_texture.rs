//! The mask as a second texture over the image: uploaded whole once per sample, then
//! only the mask's dirty rectangle per frame (`TextureHandle::set_partial`).
//!
//! The texture is white where the mask is set; the colour and opacity are a tint at draw
//! time, so changing them costs no upload.

use egui::{Color32, ColorImage, TextureHandle, TextureId, TextureOptions};

use regseg_core::mask::{Mask, PixelRect};

/// Nearest sampling keeps mask edges crisp when the image is scaled up.
const OPTIONS: TextureOptions = TextureOptions::NEAREST;

/// Green: rare on road surface, so the road shows through it.
pub const DEFAULT_COLOUR: Color32 = Color32::from_rgb(0, 200, 0);
pub const DEFAULT_OPACITY: f32 = 0.45;

/// How the mask is drawn: colour, opacity, shown or hidden (H), and whether the previous
/// revision's outline is drawn (O).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayStyle {
    pub colour: Color32,
    pub opacity: f32,
    pub visible: bool,
    pub previous_outline: bool,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        OverlayStyle {
            colour: DEFAULT_COLOUR,
            opacity: DEFAULT_OPACITY,
            visible: true,
            previous_outline: true,
        }
    }
}

impl OverlayStyle {
    /// The tint for the white mask texture.
    pub fn tint(&self) -> Color32 {
        let [r, g, b, _] = self.colour.to_srgba_unmultiplied();
        Color32::from_rgba_unmultiplied(r, g, b, (self.opacity.clamp(0.0, 1.0) * 255.0) as u8)
    }
}

pub struct OverlayTexture {
    texture: TextureHandle,
}

impl OverlayTexture {
    /// Uploads the whole mask and clears its dirty rectangle.
    pub fn new(ctx: &egui::Context, name: &str, mask: &mut Mask) -> Self {
        let image = overlay_pixels(mask, mask.full_rect());
        mask.take_dirty();
        OverlayTexture {
            texture: ctx.load_texture(name, image, OPTIONS),
        }
    }

    /// Uploads what changed since the last call; returns the rectangle uploaded.
    pub fn sync(&mut self, mask: &mut Mask) -> Option<PixelRect> {
        let rect = mask.take_dirty()?;
        let image = overlay_pixels(mask, rect);
        self.texture
            .set_partial([rect.x0 as usize, rect.y0 as usize], image, OPTIONS);
        Some(rect)
    }

    pub fn id(&self) -> TextureId {
        self.texture.id()
    }
}

/// The RGBA pixels of `rect`: white where the mask is set, transparent elsewhere.
pub fn overlay_pixels(mask: &Mask, rect: PixelRect) -> ColorImage {
    let mut pixels = Vec::with_capacity(rect.width() as usize * rect.height() as usize);
    for y in rect.y0..rect.y1 {
        let row = &mask.row(y)[rect.x0 as usize..rect.x1 as usize];
        pixels.extend(row.iter().map(|&b| {
            if b != 0 {
                Color32::WHITE
            } else {
                Color32::TRANSPARENT
            }
        }));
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
        let img = overlay_pixels(&m, rect);
        assert_eq!(img.size, [3, 2]);
        assert_eq!(img.pixels[3 + 1], Color32::WHITE);
        assert_eq!(
            img.pixels.iter().filter(|&&p| p == Color32::WHITE).count(),
            1
        );
    }

    #[test]
    fn the_tint_carries_the_chosen_colour_and_opacity() {
        let style = OverlayStyle {
            colour: Color32::from_rgb(200, 0, 100),
            opacity: 0.5,
            ..OverlayStyle::default()
        };
        // Premultiplied storage rounds the colour channels by a step at most.
        let [r, g, b, a] = style.tint().to_srgba_unmultiplied();
        assert_eq!(a, 127);
        for (got, want) in [(r, 200), (g, 0), (b, 100)] {
            assert!(got.abs_diff(want) <= 1, "{got} vs {want}");
        }
    }

    #[test]
    fn after_the_first_upload_only_the_dirty_rect_is_sent() {
        let ctx = egui::Context::default();
        let mut mask = Mask::new(100, 80);
        let mut overlay = None;
        let mut first = ctx.run_ui(Default::default(), |ui| {
            overlay = Some(OverlayTexture::new(ui.ctx(), "overlay", &mut mask));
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
