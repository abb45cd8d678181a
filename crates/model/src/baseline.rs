//! The paper's baseline fusion: the word features averaged over real words, tiled over the
//! grid and concatenated after each level's visual map (visual channels first), then a
//! 1x1 conv 2C -> C (with bias) + BatchNorm + LeakyReLU, shared across levels and named
//! `conv_fuse.0` / `conv_fuse.1` like the TBM's. No transformer.

use tch::Tensor;

use super::layers::{Act, ConvBnAct, ConvOpts, Params, masked_mean, tile};

#[derive(Debug)]
pub struct Baseline {
    conv_fuse: ConvBnAct,
}

impl Baseline {
    pub fn new(p: &Params, c: i64) -> Baseline {
        Baseline {
            conv_fuse: ConvBnAct::new(
                &p.sub("conv_fuse"),
                2 * c,
                c,
                1,
                ConvOpts::default().bias(true),
                Act::Leaky,
            ),
        }
    }

    /// Levels [B,C,H,W] x 3, word features [B,T,C], word_mask [B,T] -> [B,3C,H,W].
    pub fn forward_t(
        &self,
        levels: &[Tensor; 3],
        words: &Tensor,
        word_mask: &Tensor,
        train: bool,
    ) -> Tensor {
        let avg = masked_mean(words, word_mask);
        let fused: Vec<Tensor> = levels
            .iter()
            .map(|v| {
                let s = v.size();
                let m = Tensor::cat(&[v.shallow_clone(), tile(&avg, s[2], s[3])], 1);
                self.conv_fuse.forward_t(&m, train)
            })
            .collect();
        Tensor::cat(&fused, 1)
    }
}
