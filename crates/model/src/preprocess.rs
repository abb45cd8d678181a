//! Inputs as the model wants them.
//!
//! - Image: RGB, resized to S x S (aspect ratio not kept) with a triangle (bilinear,
//!   antialiased when shrinking, like PIL's BILINEAR that torchvision's Resize uses),
//!   scaled to [0,1], normalised with the ImageNet mean and std -> [3,S,S] f32.
//! - Command: tokenised (`vocab::tokenize`), truncated or padded to T words; each word is
//!   its vector (vector vocabularies; unknown words and padding get the zero vector, or
//!   the unknown row of a table exported from a learned embedding) or its id (learned
//!   embeddings; padding is id 0); `mask` is true for real words.

use image::RgbImage;
use image::imageops::FilterType;
use tch::{Device, Kind, Tensor};

use regseg_text::config::Preprocessing;
use regseg_text::vocab::{Vocabulary, tokenize};

/// The image as a [3,S,S] tensor (CPU).
pub fn image_tensor(img: &RgbImage, p: &Preprocessing) -> Tensor {
    let s = p.image_size as u32;
    let resized;
    let img = if img.width() == s && img.height() == s {
        img
    } else {
        resized = image::imageops::resize(img, s, s, FilterType::Triangle);
        &resized
    };
    let n = (s * s) as usize;
    let mut chw = vec![0f32; 3 * n];
    for (i, px) in img.pixels().enumerate() {
        for c in 0..3 {
            chw[c * n + i] = (px.0[c] as f32 / 255.0 - p.mean[c]) / p.std[c];
        }
    }
    Tensor::from_slice(&chw).view([3, s as i64, s as i64])
}

/// Reads an image file (PNG or JPEG) as RGB.
pub fn load_image(path: &std::path::Path) -> anyhow::Result<RgbImage> {
    use anyhow::Context;
    Ok(image::open(path)
        .with_context(|| format!("reading image {}", path.display()))?
        .to_rgb8())
}

/// One command, encoded.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodedCommand {
    /// The tokens the model sees (at most T).
    pub tokens: Vec<String>,
    /// Tokens dropped by truncation.
    pub truncated: usize,
    /// Tokens missing from the vocabulary.
    pub unknown: Vec<String>,
    /// [T]: true for real words.
    pub mask: Vec<bool>,
    /// [T, dim] word vectors (vector vocabularies).
    pub vectors: Option<Vec<f32>>,
    /// [T] ids (learned vocabularies).
    pub ids: Option<Vec<i64>>,
}

pub fn encode_command(text: &str, vocab: &Vocabulary, p: &Preprocessing) -> EncodedCommand {
    let t = p.max_words as usize;
    let mut tokens = tokenize(text, p.tokenizer, p.lowercase);
    let truncated = tokens.len().saturating_sub(t);
    tokens.truncate(t);
    let unknown = tokens
        .iter()
        .filter(|w| !vocab.contains(w))
        .cloned()
        .collect();
    let mut mask = vec![false; t];
    mask[..tokens.len()].iter_mut().for_each(|m| *m = true);
    let (vectors, ids) = if vocab.is_learned() {
        let mut ids = vec![0i64; t];
        for (i, w) in tokens.iter().enumerate() {
            ids[i] = vocab.id(w);
        }
        (None, Some(ids))
    } else {
        let d = vocab.dim();
        let mut v = vec![0f32; t * d];
        for (i, w) in tokens.iter().enumerate() {
            if let Some(x) = vocab.vector(w) {
                v[i * d..(i + 1) * d].copy_from_slice(x);
            }
        }
        (Some(v), None)
    };
    EncodedCommand {
        tokens,
        truncated,
        unknown,
        mask,
        vectors,
        ids,
    }
}

/// A batch of encoded commands as tensors on `device`.
pub struct WordBatch {
    /// [B,T,dim] f32, for vector vocabularies.
    pub vectors: Option<Tensor>,
    /// [B,T] i64, for learned vocabularies.
    pub ids: Option<Tensor>,
    /// [B,T] bool.
    pub mask: Tensor,
}

pub fn word_batch(cmds: &[EncodedCommand], dim: usize, device: Device) -> WordBatch {
    let b = cmds.len() as i64;
    let t = cmds.first().map_or(0, |c| c.mask.len()) as i64;
    let mask: Vec<bool> = cmds.iter().flat_map(|c| c.mask.iter().copied()).collect();
    let mask = Tensor::from_slice(&mask).view([b, t]).to_device(device);
    let vectors = cmds.iter().all(|c| c.vectors.is_some()).then(|| {
        let v: Vec<f32> = cmds
            .iter()
            .flat_map(|c| c.vectors.as_ref().unwrap().iter().copied())
            .collect();
        Tensor::from_slice(&v)
            .view([b, t, dim as i64])
            .to_device(device)
    });
    let ids = cmds.iter().all(|c| c.ids.is_some()).then(|| {
        let v: Vec<i64> = cmds
            .iter()
            .flat_map(|c| c.ids.as_ref().unwrap().iter().copied())
            .collect();
        Tensor::from_slice(&v).view([b, t]).to_device(device)
    });
    WordBatch { vectors, ids, mask }
}

/// Images as a [B,3,S,S] batch on `device`.
pub fn image_batch(imgs: &[&RgbImage], p: &Preprocessing, device: Device) -> Tensor {
    let ts: Vec<Tensor> = imgs.iter().map(|i| image_tensor(i, p)).collect();
    Tensor::stack(&ts, 0).to_kind(Kind::Float).to_device(device)
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_text::config::Tokenizer;

    #[test]
    fn image_is_resized_and_normalised() {
        let p = Preprocessing {
            image_size: 64,
            ..Default::default()
        };
        let img = RgbImage::from_pixel(100, 50, image::Rgb([255, 0, 128]));
        let t = image_tensor(&img, &p);
        assert_eq!(t.size(), vec![3, 64, 64]);
        let r = t.double_value(&[0, 10, 10]);
        let g = t.double_value(&[1, 63, 0]);
        let b = t.double_value(&[2, 0, 63]);
        assert!((r - (1.0 - 0.485) / 0.229).abs() < 1e-5, "{r}");
        assert!((g - (0.0 - 0.456) / 0.224).abs() < 1e-5, "{g}");
        assert!((b - (128.0 / 255.0 - 0.406) / 0.225).abs() < 1e-5, "{b}");
    }

    #[test]
    fn command_is_padded_truncated_and_looked_up() {
        let vocab =
            Vocabulary::vectors(vec!["car".into(), ".".into()], vec![1.0, 2.0, 3.0, 4.0], 2)
                .unwrap();
        let p = Preprocessing {
            max_words: 4,
            tokenizer: Tokenizer::WordsPunct,
            ..Default::default()
        };
        let e = encode_command("the car.", &vocab, &p);
        assert_eq!(e.tokens, ["the", "car", "."]);
        assert_eq!(e.unknown, ["the"]);
        assert_eq!(e.mask, [true, true, true, false]);
        assert_eq!(
            e.vectors.as_ref().unwrap(),
            &[0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 0.0]
        );
        let e = encode_command("a b c d e f", &vocab, &p);
        assert_eq!(e.truncated, 2);
        assert_eq!(e.mask, [true; 4]);
        let learned = Vocabulary::learned(["car".to_string()], 2);
        let e = encode_command("car tree", &learned, &p);
        assert_eq!(e.ids.as_ref().unwrap(), &[2, 1, 0, 0]);
        let b = word_batch(&[e.clone(), e], 2, Device::Cpu);
        assert_eq!(b.ids.unwrap().size(), vec![2, 4]);
        assert!(b.vectors.is_none());
    }
}
