//! Per-level visual features `conv_3x3.layer{2,3,4}`: adaptive max-pool to 2H x 2W (28 at
//! 448), conv 3x3 stride 2 pad 1 with bias to C channels, BatchNorm, LeakyReLU(0.01)
//! -> [B,C,H,W] (14 x 14).
//!
//! With the colour stem (`ModelConfig::colour_stem`), `colour_stem` (three conv 3x3 +
//! BatchNorm + ReLU, the second at stride 2) turns the 4 x 4-pooled image into
//! `STEM_CHANNELS` features at layer2's size, joined to layer2's channels before its level
//! conv: trainable colour and edges beside the frozen backbone's features, so a command's
//! "the yellow sedan" can find its object.

use tch::Tensor;

use super::backbone::Features;
use super::layers::{Act, ConvBnAct, ConvOpts, Params};

/// Output channels of the colour stem.
pub const STEM_CHANNELS: i64 = 64;

#[derive(Debug)]
pub struct LevelConvs {
    levels: [ConvBnAct; 3],
    stem: Option<[ConvBnAct; 3]>,
    grid: i64,
}

impl LevelConvs {
    /// `in_channels`: channels of layer2, layer3 and layer4; `grid`: H (= W) of the output.
    pub fn new(
        p: &Params,
        in_channels: [i64; 3],
        channels: i64,
        grid: i64,
        colour_stem: bool,
    ) -> LevelConvs {
        let stem = colour_stem.then(|| {
            let s = p.sub("colour_stem");
            let one = |i: usize, cin: i64, cout: i64, stride: i64| {
                let opts = ConvOpts::default().stride(stride).padding(1);
                ConvBnAct::with_indices(&s, (3 * i, 3 * i + 1), cin, cout, 3, opts, Act::Relu)
            };
            [
                one(0, 3, STEM_CHANNELS / 2, 1),
                one(1, STEM_CHANNELS / 2, STEM_CHANNELS, 2),
                one(2, STEM_CHANNELS, STEM_CHANNELS, 1),
            ]
        });
        let mut in_channels = in_channels;
        if stem.is_some() {
            in_channels[0] += STEM_CHANNELS;
        }
        let p = p.sub("conv_3x3");
        let opts = ConvOpts::default().stride(2).padding(1).bias(true);
        let level = |i: usize| {
            ConvBnAct::new(
                &p.sub(format!("layer{}", i + 2)),
                in_channels[i],
                channels,
                3,
                opts,
                Act::Leaky,
            )
        };
        LevelConvs {
            levels: [level(0), level(1), level(2)],
            stem,
            grid,
        }
    }

    /// # Panics
    /// With the colour stem, on features without `pixels` (`Net::backbone_features` adds
    /// them).
    pub fn forward_t(&self, f: &Features, train: bool) -> [Tensor; 3] {
        let pooled = 2 * self.grid;
        let one = |i: usize, x: &Tensor| {
            let s = x.size();
            let x = if s[2] == pooled && s[3] == pooled {
                x.shallow_clone()
            } else {
                x.adaptive_max_pool2d([pooled, pooled]).0
            };
            self.levels[i].forward_t(&x, train)
        };
        let layer2 = match &self.stem {
            None => f.layer2.shallow_clone(),
            Some(stem) => {
                let pixels = f
                    .pixels
                    .as_ref()
                    .expect("a colour-stem model's features carry the pooled image");
                let mut x = pixels.shallow_clone();
                for c in stem {
                    x = c.forward_t(&x, train);
                }
                let s = f.layer2.size();
                if x.size()[2..] != s[2..] {
                    x = x.adaptive_max_pool2d([s[2], s[3]]).0;
                }
                Tensor::cat(&[&f.layer2, &x], 1)
            }
        };
        [one(0, &layer2), one(1, &f.layer3), one(2, &f.layer4)]
    }
}
