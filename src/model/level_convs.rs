//! Per-level visual features `conv_3x3.layer{2,3,4}`: adaptive max-pool to 2H x 2W (28 at
//! 448), conv 3x3 stride 2 pad 1 with bias to C channels, BatchNorm, LeakyReLU(0.01)
//! -> [B,C,H,W] (14 x 14).

use tch::Tensor;

use super::backbone::Features;
use super::layers::{Act, ConvBnAct, ConvOpts, Params};

#[derive(Debug)]
pub struct LevelConvs {
    levels: [ConvBnAct; 3],
    grid: i64,
}

impl LevelConvs {
    /// `in_channels`: channels of layer2, layer3 and layer4; `grid`: H (= W) of the output.
    pub fn new(p: &Params, in_channels: [i64; 3], channels: i64, grid: i64) -> LevelConvs {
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
            grid,
        }
    }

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
        [one(0, &f.layer2), one(1, &f.layer3), one(2, &f.layer4)]
    }
}
