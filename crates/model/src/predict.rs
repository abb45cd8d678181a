//! Prediction: image + command -> the S x S probability map, the thresholded mask at the
//! image's size, an overlay. The same for the native model and a TorchScript module
//! (`Segmenter`), so pre-annotation does not care which one it has.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use image::RgbImage;
use tch::{Device, Kind, Tensor};

use super::model_file::Model;
use super::preprocess::{self, EncodedCommand};

pub use super::segmenter::Segmenter;

/// Opens a model file or a TorchScript module (told apart by content: TorchScript
/// archives are zip files); a module only as far as `consent` allows.
pub fn open(
    path: &Path,
    device: Device,
    consent: &super::torchscript::CodeConsent,
) -> anyhow::Result<Box<dyn Segmenter>> {
    if super::torchscript::is_torchscript(path) {
        Ok(Box::new(
            super::torchscript::TorchScriptModel::load_consented(path, device, consent)?,
        ))
    } else {
        let model = Model::load(path, device)?;
        model.net.fold_backbone_batchnorm();
        Ok(Box::new(model))
    }
}

/// One prediction.
pub struct Prediction {
    /// S (448).
    pub size: usize,
    /// S x S probabilities, row-major.
    pub probabilities: Vec<f32>,
    pub command: EncodedCommand,
}

impl Prediction {
    /// The (row, column) and value of the highest probability (first in row-major order).
    pub fn argmax(&self) -> (usize, usize, f32) {
        let mut best = (0, f32::NEG_INFINITY);
        for (i, &p) in self.probabilities.iter().enumerate() {
            if p > best.1 {
                best = (i, p);
            }
        }
        (best.0 / self.size, best.0 % self.size, best.1)
    }

    /// Probabilities resized (bilinear, align_corners = false) to `width` x `height`,
    /// row-major.
    pub fn probabilities_at(&self, width: u32, height: u32) -> Vec<f32> {
        let s = self.size as i64;
        if width as i64 == s && height as i64 == s {
            return self.probabilities.clone();
        }
        let t = Tensor::from_slice(&self.probabilities)
            .view([1, 1, s, s])
            .upsample_bilinear2d([height as i64, width as i64], false, None, None);
        Vec::<f32>::try_from(t.flatten(0, -1)).expect("f32 map")
    }

    /// The mask `p > threshold` at `width` x `height`.
    pub fn mask_at(&self, threshold: f64, width: u32, height: u32) -> regseg_core::mask::Mask {
        let p = self.probabilities_at(width, height);
        let t = threshold as f32;
        let bytes: Vec<u8> = p.iter().map(|&v| u8::from(v > t)).collect();
        regseg_core::mask::Mask::from_vec(width, height, bytes).expect("sized mask")
    }
}

/// Predicts one image and command.
pub fn predict(seg: &dyn Segmenter, image: &RgbImage, command: &str) -> anyhow::Result<Prediction> {
    let p = seg.preprocessing();
    let cmd = preprocess::encode_command(command, seg.vocabulary(), p);
    let images = preprocess::image_tensor(image, p).unsqueeze(0);
    let probs = seg.probabilities(&images, std::slice::from_ref(&cmd))?;
    prediction_from(&probs, p.image_size, cmd)
}

/// One [1,1,S,S] probability map (any device) as a `Prediction`.
pub(crate) fn prediction_from(
    probs: &Tensor,
    s: i64,
    command: EncodedCommand,
) -> anyhow::Result<Prediction> {
    anyhow::ensure!(
        probs.size() == [1, 1, s, s],
        "the model returned {:?}, expected [1, 1, {s}, {s}]",
        probs.size()
    );
    let probabilities = Vec::<f32>::try_from(
        probs
            .to_device(Device::Cpu)
            .to_kind(Kind::Float)
            .flatten(0, -1),
    )?;
    Ok(Prediction {
        size: s as usize,
        probabilities,
        command,
    })
}

/// The image with the mask tinted in `color` at `alpha`, and its outline drawn opaque.
pub fn overlay(
    image: &RgbImage,
    mask: &regseg_core::mask::Mask,
    color: [u8; 3],
    alpha: f32,
) -> RgbImage {
    let mut out = image.clone();
    let (w, h) = (image.width(), image.height());
    for y in 0..h {
        for x in 0..w {
            if !mask.get(x, y) {
                continue;
            }
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || !mask.get(x - 1, y)
                || !mask.get(x + 1, y)
                || !mask.get(x, y - 1)
                || !mask.get(x, y + 1);
            let px = out.get_pixel_mut(x, y);
            let a = if edge { 1.0 } else { alpha };
            for (v, &c) in px.0.iter_mut().zip(&color) {
                *v = (*v as f32 * (1.0 - a) + c as f32 * a).round() as u8;
            }
        }
    }
    out
}

/// Writes a little-endian float32 `.npy` file (format 1.0, C order).
pub fn write_npy_f32(path: &Path, data: &[f32], shape: &[usize]) -> anyhow::Result<()> {
    let n: usize = shape.iter().product();
    anyhow::ensure!(n == data.len(), "{} values for shape {shape:?}", data.len());
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_str = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_str}, }}");
    // magic (6) + version (2) + header length (2) + header, padded to 64 with '\n' last.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + data.len() * 4);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let mut f =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    f.write_all(&bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_text::config::Preprocessing;
    use regseg_text::vocab::Vocabulary;

    #[test]
    fn npy_header_is_aligned_and_parsable() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        write_npy_f32(&p, &[1.0, 2.0, 3.0, 4.5, 5.0, 6.0], &[2, 3]).unwrap();
        let b = std::fs::read(&p).unwrap();
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + hl]).unwrap();
        assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"));
        assert!(header.ends_with('\n'));
        assert_eq!(b.len(), 10 + hl + 24);
        assert_eq!(
            f32::from_le_bytes(b[10 + hl + 12..10 + hl + 16].try_into().unwrap()),
            4.5
        );
    }

    #[test]
    fn mask_resizes_and_thresholds() {
        let pred = Prediction {
            size: 2,
            probabilities: vec![0.9, 0.1, 0.1, 0.1],
            command: preprocess::encode_command(
                "",
                &Vocabulary::empty(1),
                &Preprocessing::default(),
            ),
        };
        assert_eq!(pred.argmax(), (0, 0, 0.9));
        let m = pred.mask_at(0.5, 4, 4);
        assert!(m.get(0, 0));
        assert!(!m.get(3, 3));
        let img = RgbImage::from_pixel(4, 4, image::Rgb([0, 0, 0]));
        let o = overlay(&img, &m, [255, 0, 0], 0.5);
        assert_eq!(o.get_pixel(0, 0).0, [255, 0, 0]);
        assert_eq!(o.get_pixel(3, 3).0, [0, 0, 0]);
    }
}
