//! The transformer-based model's fusion (TBM), after DETR's encoder.
//!
//! For each level: image tokens (the H x W map, row-major) followed by the T word tokens go
//! through ONE shared pre-norm encoder layer `transformer_encoder.layers.0` and the final
//! `transformer_encoder.norm`:
//!
//! ```text
//! x = x + Drop(MHA(q = k = LN1(x) + pos, v = LN1(x), key_padding_mask))
//! x = x + Drop(W2 Drop(ReLU(W1 LN2(x))))
//! x = LN(x)
//! ```
//!
//! MHA has PyTorch's packed `in_proj_weight` [3C, C] / `in_proj_bias` (order q, k, v) and
//! `out_proj`; the key-padding mask is `not(word_mask)` for word tokens, image tokens are
//! always valid. The output is split back into the image map and the word tokens; the words
//! are averaged over real words only, tiled over the grid and concatenated after the image
//! map (image channels first) -> [B,2C,H,W] -> `conv_fuse` (conv 3x3 2C -> C with bias,
//! BatchNorm, LeakyReLU), shared across levels.

use tch::{Kind, Tensor};

use super::layers::{Act, ConvBnAct, ConvOpts, LayerNorm, Linear, Params, fan_in_uniform};
use super::posenc;

#[derive(Debug)]
pub struct EncoderLayer {
    in_proj_weight: Tensor,
    in_proj_bias: Tensor,
    out_proj: Linear,
    linear1: Linear,
    linear2: Linear,
    norm1: LayerNorm,
    norm2: LayerNorm,
    heads: i64,
    dropout: f64,
}

impl EncoderLayer {
    pub fn new(p: &Params, c: i64, heads: i64, ff: i64, dropout: f64) -> EncoderLayer {
        let a = p.sub("self_attn");
        // PyTorch: xavier_uniform for in_proj, zero biases for in_proj and out_proj.
        let xavier = (6.0 / (c + 3 * c) as f64).sqrt();
        let in_proj_weight = a.param(
            "in_proj_weight",
            &[3 * c, c],
            tch::nn::Init::Uniform {
                lo: -xavier,
                up: xavier,
            },
            0.0,
        );
        let in_proj_bias = a.param("in_proj_bias", &[3 * c], tch::nn::Init::Const(0.0), 0.0);
        let o = a.sub("out_proj");
        let out_proj = Linear {
            weight: o.param("weight", &[c, c], fan_in_uniform(c), 0.0),
            bias: o.param("bias", &[c], tch::nn::Init::Const(0.0), 0.0),
        };
        EncoderLayer {
            in_proj_weight,
            in_proj_bias,
            out_proj,
            linear1: Linear::new(&p.sub("linear1"), c, ff),
            linear2: Linear::new(&p.sub("linear2"), ff, c),
            norm1: LayerNorm::new(&p.sub("norm1"), c),
            norm2: LayerNorm::new(&p.sub("norm2"), c),
            heads,
            dropout,
        }
    }

    /// Multi-head attention, batch-first: `qk` and `v` [B,N,C]; `key_padding` [B,N] bool,
    /// true where a key must be ignored.
    fn attention(&self, qk: &Tensor, v: &Tensor, key_padding: &Tensor, train: bool) -> Tensor {
        let s = v.size();
        let (b, n, c) = (s[0], s[1], s[2]);
        let h = self.heads;
        let dh = c / h;
        let w = self.in_proj_weight.chunk(3, 0);
        let bias = self.in_proj_bias.chunk(3, 0);
        let split = |x: Tensor| x.view([b, n, h, dh]).transpose(1, 2); // [B,h,N,dh]
        let q = split(qk.linear(&w[0], Some(&bias[0]))) * (1.0 / (dh as f64).sqrt());
        let k = split(qk.linear(&w[1], Some(&bias[1])));
        let v = split(v.linear(&w[2], Some(&bias[2])));
        let scores = q.matmul(&k.transpose(-2, -1)); // [B,h,N,N]
        let scores = scores.masked_fill(&key_padding.view([b, 1, 1, n]), f64::NEG_INFINITY);
        let attn = scores.softmax(-1, Kind::Float).dropout(self.dropout, train);
        let out = attn.matmul(&v).transpose(1, 2).reshape([b, n, c]);
        self.out_proj.forward(&out)
    }

    /// `x` [B,N,C], `pos` [N,C] (broadcast over the batch), `key_padding` [B,N] bool.
    pub fn forward_t(&self, x: &Tensor, pos: &Tensor, key_padding: &Tensor, train: bool) -> Tensor {
        let x2 = self.norm1.forward(x);
        let qk = &x2 + pos;
        let x = x + self
            .attention(&qk, &x2, key_padding, train)
            .dropout(self.dropout, train);
        let x2 = self.norm2.forward(&x);
        let ff = self.linear2.forward(
            &self
                .linear1
                .forward(&x2)
                .relu()
                .dropout(self.dropout, train),
        );
        &x + ff.dropout(self.dropout, train)
    }
}

#[derive(Debug)]
pub struct Tbm {
    layer: EncoderLayer,
    norm: LayerNorm,
    conv_fuse: ConvBnAct,
    channels: i64,
    /// The encodings, made once: [grid*grid, C] for the image tokens and [T', C] for up to
    /// T' words. (Made here rather than in the forward pass, so a TorchScript trace keeps
    /// them as constants: a tensor built from Rust data inside a trace is not recorded.)
    grid: i64,
    pos_image: Tensor,
    pos_words: Tensor,
}

/// Word encodings kept ready (commands with more positions get theirs computed).
const CACHED_WORD_POSITIONS: i64 = 128;

impl Tbm {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        p: &Params,
        c: i64,
        heads: i64,
        ff: i64,
        dropout: f64,
        grid: i64,
        max_words: i64,
    ) -> Tbm {
        let t = p.sub("transformer_encoder");
        let device = p.path.device();
        let g = grid as usize;
        let pos_image = Tensor::from_slice(&posenc::sine_2d(c as usize, g, g))
            .view([c, grid * grid])
            .transpose(0, 1)
            .contiguous()
            .to_device(device);
        let tw = max_words.max(CACHED_WORD_POSITIONS);
        let pos_words = Tensor::from_slice(&posenc::sine_1d(c as usize, tw as usize))
            .view([tw, c])
            .to_device(device);
        Tbm {
            grid,
            pos_image,
            pos_words,
            layer: EncoderLayer::new(&t.sub("layers").sub(0), c, heads, ff, dropout),
            norm: LayerNorm::new(&t.sub("norm"), c),
            conv_fuse: ConvBnAct::new(
                &p.sub("conv_fuse"),
                2 * c,
                c,
                3,
                ConvOpts::k3(1).bias(true),
                Act::Leaky,
            ),
            channels: c,
        }
    }

    /// The three levels [B,C,H,W], word features [B,T,C], word_mask [B,T] bool
    /// -> [B,3C,H,W]. The shared encoder runs once on the three levels stacked along the
    /// batch (the same result as three runs); `conv_fuse` runs per level, so that in
    /// training its BatchNorm sees each level's statistics as in the reference.
    pub fn forward_t(
        &self,
        levels: &[Tensor; 3],
        words: &Tensor,
        word_mask: &Tensor,
        train: bool,
    ) -> Tensor {
        let s = levels[0].size();
        let (b, c, h, w) = (s[0], s[1], s[2], s[3]);
        debug_assert_eq!(c, self.channels);
        let hw = h * w;
        let t = words.size()[1];
        let seq: Vec<Tensor> = levels
            .iter()
            .map(|v| Tensor::cat(&[v.flatten(2, 3).transpose(1, 2), words.shallow_clone()], 1))
            .collect();
        let x = Tensor::cat(&seq, 0); // [3B, HW+T, C]
        let pos = if h == self.grid && w == self.grid && t <= self.pos_words.size()[0] {
            Tensor::cat(&[&self.pos_image, &self.pos_words.narrow(0, 0, t)], 0)
        } else {
            posenc::sequence(c as usize, h as usize, w as usize, t as usize, x.device())
        };
        let image_valid = Tensor::zeros([b, hw], (Kind::Bool, x.device()));
        let key_padding = Tensor::cat(&[image_valid, word_mask.logical_not()], 1).repeat([3, 1]);
        let y = self
            .norm
            .forward(&self.layer.forward_t(&x, &pos, &key_padding, train));
        let fused: Vec<Tensor> = (0..3)
            .map(|i| {
                let yi = y.narrow(0, i * b, b);
                let img = yi.narrow(1, 0, hw).transpose(1, 2).reshape([b, c, h, w]);
                let txt = super::layers::masked_mean(&yi.narrow(1, hw, t), word_mask);
                let m = Tensor::cat(&[img, super::layers::tile(&txt, h, w)], 1);
                self.conv_fuse.forward_t(&m, train)
            })
            .collect();
        Tensor::cat(&fused, 1)
    }
}
