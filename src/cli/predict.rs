//! `regseg predict`: one image and command through a model file (or TorchScript module):
//! the S x S probability map as .npy, the thresholded mask PNG at the image's size, an
//! overlay PNG.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;

use regseg_model::predict;
use regseg_model::preprocess::load_image;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A regseg model file, or a TorchScript module with its JSON beside it.
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long, help = super::consent::FLAG_HELP)]
    pub allow_torchscript: bool,
    #[arg(long)]
    pub image: PathBuf,
    #[arg(long)]
    pub command: String,
    /// The S x S float32 probability map (NumPy .npy).
    #[arg(long)]
    pub out_npy: Option<PathBuf>,
    /// The binary mask (p > threshold) at the image's size, as a 1-bit PNG.
    #[arg(long)]
    pub out_mask: Option<PathBuf>,
    /// The image with the mask tinted over it (PNG).
    #[arg(long)]
    pub out_overlay: Option<PathBuf>,
    /// Mask threshold (default: the model's).
    #[arg(long)]
    pub threshold: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct PredictJson {
    model: String,
    tokens: Vec<String>,
    unknown_words: Vec<String>,
    truncated_words: usize,
    threshold: f64,
    max_probability: f32,
    /// (row, column) of the highest probability in the S x S map.
    argmax: (usize, usize),
    /// Share of image pixels in the mask.
    mask_fraction: f64,
    seconds: f64,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
    let consent = super::consent::for_model(&a.model, a.allow_torchscript)?;
    let seg = predict::open(&a.model, device, &consent)?;
    let image = load_image(&a.image)?;
    let threshold = a.threshold.unwrap_or(seg.threshold());
    anyhow::ensure!(
        (0.0..=1.0).contains(&threshold),
        "--threshold {threshold} is not in [0, 1]"
    );
    let t0 = Instant::now();
    let pred = predict::predict(seg.as_ref(), &image, &a.command)?;
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(p) = &a.out_npy {
        predict::write_npy_f32(p, &pred.probabilities, &[pred.size, pred.size])?;
    }
    let mask = pred.mask_at(threshold, image.width(), image.height());
    if let Some(p) = &a.out_mask {
        regseg_core::mask_png::write_png_file(p, &mask)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &a.out_overlay {
        predict::overlay(&image, &mask, [0, 220, 90], 0.45)
            .save_with_format(p, image::ImageFormat::Png)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let (row, col, max) = pred.argmax();
    let fraction = mask.count_foreground() as f64 / (image.width() as f64 * image.height() as f64);
    let j = PredictJson {
        model: seg.describe(),
        tokens: pred.command.tokens.clone(),
        unknown_words: pred.command.unknown.clone(),
        truncated_words: pred.command.truncated,
        threshold,
        max_probability: max,
        argmax: (row, col),
        mask_fraction: fraction,
        seconds,
    };
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&j)?)?;
    } else {
        outln!("model: {}", j.model)?;
        outln!(
            "{} words ({} unknown{})",
            j.tokens.len(),
            j.unknown_words.len(),
            if j.truncated_words > 0 {
                format!(", {} truncated", j.truncated_words)
            } else {
                String::new()
            }
        )?;
        outln!(
            "max probability {:.4} at row {row}, column {col} of {s}x{s}; mask (p > {threshold}) \
             covers {:.2}% of the image; {seconds:.2} s",
            max,
            100.0 * fraction,
            s = pred.size
        )?;
    }
    Ok(())
}
