//! The whole network: image [B,3,S,S], words (vectors [B,T,D] or ids [B,T]) and word_mask
//! [B,T] bool -> logits [B,1,S,S].
//!
//! One `VarStore`: the frozen backbone's variables at the root (`conv1`, `bn1`,
//! `layer1..4`), created non-trainable, so `vs.trainable_variables()` is exactly the part a
//! training loop optimises (text encoder, level convs, fusion, head). `forward_t(train)`
//! switches dropout and BatchNorm of the trainable part; the backbone always runs in eval
//! mode without gradient.

use std::collections::BTreeMap;

use serde::Serialize;
use tch::nn::VarStore;
use tch::{Device, Kind, Reduction, Tensor};

use super::backbone::{Backbone, Features};
use super::baseline::Baseline;
use super::head::Head;
use super::layers::{InitMode, Params};
use super::level_convs::LevelConvs;
use super::preprocess::WordBatch;
use super::tbm::Tbm;
use super::text_encoder::{TextEncoder, Words};
use regseg_text::config::{Arch, Embedding, ModelConfig};

enum Fusion {
    Tbm(Tbm),
    Baseline(Baseline),
}

pub struct Net {
    config: ModelConfig,
    vs: VarStore,
    backbone: Backbone,
    level_convs: LevelConvs,
    text: TextEncoder,
    fusion: Fusion,
    head: Head,
}

/// Top-level names of the frozen backbone's variables.
pub const BACKBONE_MODULES: [&str; 6] = ["conv1", "bn1", "layer1", "layer2", "layer3", "layer4"];

/// Modules in the order `model info` lists them.
pub const MODULES: [&str; 8] = [
    "backbone",
    "colour_stem",
    "text_encoder",
    "conv_3x3",
    "transformer_encoder",
    "conv_fuse",
    "aspp_decoder",
    "conv_upsample",
];

/// Is this variable part of the frozen backbone?
pub fn is_backbone_name(name: &str) -> bool {
    let top = name.split('.').next().unwrap_or("");
    BACKBONE_MODULES.contains(&top)
}

/// BatchNorm statistics (not parameters: neither trained nor frozen).
pub fn is_buffer_name(name: &str) -> bool {
    let last = name.rsplit('.').next().unwrap_or("");
    matches!(last, "running_mean" | "running_var" | "num_batches_tracked")
}

/// The module a variable belongs to, as `model info` groups them.
pub fn module_of(name: &str) -> &str {
    if is_backbone_name(name) {
        "backbone"
    } else {
        name.split('.').next().unwrap_or(name)
    }
}

/// Parameter counts of one module.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ModuleCount {
    pub module: String,
    pub trainable: i64,
    pub frozen: i64,
    /// BatchNorm running statistics and counters.
    pub buffers: i64,
}

/// One variable's name, shape and kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VarSpec {
    pub name: String,
    pub shape: Vec<i64>,
    pub kind: Kind,
}

impl Net {
    /// Builds the network on `device`; `InitMode::Random` uses libtorch's generator (seed it
    /// with `tch::manual_seed`), `InitMode::Zeros` is for weights about to be loaded.
    pub fn new(config: &ModelConfig, device: Device, init: InitMode) -> Result<Net, String> {
        config.validate()?;
        let vs = VarStore::new(device);
        let root = vs.root();
        let frozen = Params::new(root.clone(), false, init);
        let trainable = Params::new(root, true, init);
        let backbone = Backbone::new(&frozen, config.backbone);
        let ch = config.backbone.stage_channels();
        let c = config.channels;
        let grid = config.grid();
        let level_convs = LevelConvs::new(
            &trainable,
            [ch[1], ch[2], ch[3]],
            c,
            grid,
            config.colour_stem,
        );
        let vocab_size = match config.embedding {
            Embedding::Glove => None,
            Embedding::Learned { vocab_size } => Some(vocab_size),
        };
        let text = TextEncoder::new(&trainable, config.word_dim, c, vocab_size);
        let fusion = match config.arch {
            Arch::Tbm => Fusion::Tbm(Tbm::new(
                &trainable,
                c,
                config.heads,
                config.ff_dim,
                config.dropout,
                grid,
                config.preprocessing.max_words,
            )),
            Arch::Baseline => Fusion::Baseline(Baseline::new(&trainable, c)),
        };
        let head = Head::new(
            &trainable,
            3 * c,
            config.aspp_channels,
            config.aspp_rates,
            config.head_widths,
            config.dropout,
        );
        Ok(Net {
            config: config.clone(),
            vs,
            backbone,
            level_convs,
            text,
            fusion,
            head,
        })
    }

    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    pub fn var_store(&self) -> &VarStore {
        &self.vs
    }

    pub fn var_store_mut(&mut self) -> &mut VarStore {
        &mut self.vs
    }

    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// The learned embedding table, if the config has one.
    pub fn learned_embedding(&self) -> Option<&Tensor> {
        self.text.embedding()
    }

    /// Word vectors for the input (ids looked up in the learned table).
    pub fn word_vectors(&self, words: Words) -> Result<Tensor, String> {
        self.text.vectors(words)
    }

    /// Logits [B,1,S,S]. `train` turns on dropout and batch statistics in the trainable
    /// part; gradients flow to the trainable variables unless called under `no_grad`.
    ///
    /// # Panics
    /// On token ids for a model without a learned embedding (see `word_vectors`).
    pub fn forward_t(
        &self,
        image: &Tensor,
        words: Words,
        word_mask: &Tensor,
        train: bool,
    ) -> Tensor {
        let features = self.backbone_features(image);
        self.forward_from_features_t(&features, words, word_mask, train)
    }

    /// Folds the frozen backbone's BatchNorms into its convs in place (see
    /// [`Backbone::fold_batchnorm_in_place`]): for a model that is only run.
    pub fn fold_backbone_batchnorm(&self) {
        self.backbone.fold_batchnorm_in_place();
    }

    /// The frozen backbone's level features for images [B,3,S,S]: no gradient, eval
    /// mode, and the same for an image whatever the command, so they can be cached
    /// (see `feature_cache.rs`). With the colour stem they also carry the image
    /// average-pooled 4 x 4, the stem's input.
    pub fn backbone_features(&self, image: &Tensor) -> Features {
        let mut f = self.backbone.forward(&channels_last(image));
        if self.config.colour_stem {
            f.pixels = Some(tch::no_grad(|| {
                channels_last(&image.avg_pool2d([4, 4], [4, 4], [0, 0], false, true, None))
            }));
        }
        f
    }

    /// Logits [B,1,S,S] from backbone features (what `forward_t` does after the backbone).
    ///
    /// # Panics
    /// As `forward_t`.
    pub fn forward_from_features_t(
        &self,
        features: &Features,
        words: Words,
        word_mask: &Tensor,
        train: bool,
    ) -> Tensor {
        let levels = self.level_convs.forward_t(features, train);
        let vectors = self.text.vectors(words).unwrap_or_else(|e| panic!("{e}"));
        let word_features = self.text.forward(&vectors);
        let word_mask = word_mask.to_kind(Kind::Bool);
        let fused = match &self.fusion {
            Fusion::Tbm(t) => t.forward_t(&levels, &word_features, &word_mask, train),
            Fusion::Baseline(b) => b.forward_t(&levels, &word_features, &word_mask, train),
        };
        self.head
            .forward_t(&fused, self.config.preprocessing.image_size, train)
    }

    /// Probability map [B,1,S,S] in eval mode, without gradient.
    pub fn probabilities(&self, image: &Tensor, words: Words, word_mask: &Tensor) -> Tensor {
        tch::no_grad(|| self.forward_t(image, words, word_mask, false).sigmoid())
    }

    /// The same from cached backbone features.
    pub fn probabilities_from_features(
        &self,
        features: &Features,
        words: Words,
        word_mask: &Tensor,
    ) -> Tensor {
        tch::no_grad(|| {
            self.forward_from_features_t(features, words, word_mask, false)
                .sigmoid()
        })
    }

    /// Every variable (parameters and buffers), sorted by name.
    pub fn var_specs(&self) -> Vec<VarSpec> {
        let mut v: Vec<VarSpec> = self
            .vs
            .variables()
            .into_iter()
            .map(|(name, t)| VarSpec {
                name,
                shape: t.size(),
                kind: t.kind(),
            })
            .collect();
        v.sort_by(|a, b| a.name.cmp(&b.name));
        v
    }

    /// Trainable, frozen and buffer element counts per module, in `MODULES` order (modules
    /// the config does not have are left out).
    pub fn parameter_summary(&self) -> Vec<ModuleCount> {
        let mut by: BTreeMap<String, ModuleCount> = BTreeMap::new();
        for (name, t) in self.vs.variables() {
            let m = by.entry(module_of(&name).to_string()).or_default();
            let n = t.numel() as i64;
            if is_buffer_name(&name) {
                m.buffers += n;
            } else if t.requires_grad() {
                m.trainable += n;
            } else {
                m.frozen += n;
            }
        }
        let mut out = Vec::new();
        for name in MODULES {
            if let Some(mut m) = by.remove(name) {
                m.module = name.to_string();
                out.push(m);
            }
        }
        for (name, mut m) in by {
            m.module = name;
            out.push(m);
        }
        out
    }

    /// (trainable, frozen) parameter totals.
    pub fn parameter_totals(&self) -> (i64, i64) {
        self.parameter_summary()
            .iter()
            .fold((0, 0), |(t, f), m| (t + m.trainable, f + m.frozen))
    }
}

/// The same values in channels-last (NHWC) memory order. libtorch's oneDNN convolutions
/// follow the input's layout and run about 10% faster this way on the CPU; every
/// following conv, BatchNorm and pooling keeps the layout.
pub fn channels_last(x: &Tensor) -> Tensor {
    x.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2])
}

/// Binary cross-entropy with logits, mean over pixels and batch, against a target mask
/// [B,1,S,S] (any value > 0 is foreground).
pub fn bce_with_logits_loss(logits: &Tensor, target: &Tensor) -> Tensor {
    let target = target.gt(0.0).to_kind(logits.kind());
    logits.binary_cross_entropy_with_logits::<Tensor>(&target, None, None, Reduction::Mean)
}

/// The word input of a batch for this network.
pub fn words_for<'a>(net: &Net, wb: &'a WordBatch) -> anyhow::Result<Words<'a>> {
    match (&wb.vectors, &wb.ids) {
        (_, Some(ids)) if net.learned_embedding().is_some() => Ok(Words::Ids(ids)),
        (Some(v), _) if net.learned_embedding().is_none() => Ok(Words::Vectors(v)),
        _ => anyhow::bail!("the commands were encoded for another vocabulary"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn tiny_config() -> ModelConfig {
        let mut c = ModelConfig::demo();
        c.channels = 16;
        c.heads = 4;
        c.ff_dim = 32;
        c.aspp_channels = 16;
        c.head_widths = [16, 8, 8];
        c.preprocessing.image_size = 64;
        c.preprocessing.max_words = 6;
        c
    }

    fn inputs(c: &ModelConfig, b: i64, t: i64) -> (Tensor, Tensor, Tensor) {
        let s = c.preprocessing.image_size;
        let image = Tensor::randn([b, 3, s, s], (Kind::Float, Device::Cpu));
        let words = Tensor::randn([b, t, c.word_dim], (Kind::Float, Device::Cpu));
        let mask = Tensor::ones([b, t], (Kind::Bool, Device::Cpu));
        (image, words, mask)
    }

    #[test]
    fn shapes_and_trainable_split() {
        tch::manual_seed(1);
        let c = tiny_config();
        let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
        let (image, words, mask) = inputs(&c, 2, 6);
        let logits = net.forward_t(&image, Words::Vectors(&words), &mask, false);
        assert_eq!(logits.size(), vec![2, 1, 64, 64]);
        let (trainable, frozen) = net.parameter_totals();
        let n_trainable: i64 = net
            .var_store()
            .trainable_variables()
            .iter()
            .map(|t| t.numel() as i64)
            .sum();
        assert_eq!(trainable, n_trainable);
        assert!(frozen > 11_000_000, "ResNet-18 backbone, got {frozen}");
        // Gradients reach the trainable part only.
        let target = Tensor::zeros([2, 1, 64, 64], (Kind::Float, Device::Cpu));
        let loss = bce_with_logits_loss(
            &net.forward_t(&image, Words::Vectors(&words), &mask, true),
            &target,
        );
        loss.backward();
        for (name, t) in net.var_store().variables() {
            if is_backbone_name(&name) {
                assert!(!t.requires_grad(), "{name}");
            }
        }
        let vars = net.var_store().trainable_variables();
        assert!(vars.iter().any(|t| t.grad().defined()));
    }

    #[test]
    fn baseline_and_learned_embedding_build_and_run() {
        tch::manual_seed(2);
        let mut c = tiny_config();
        c.arch = Arch::Baseline;
        c.embedding = Embedding::Learned { vocab_size: 7 };
        let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
        let (image, _, mask) = inputs(&c, 1, 6);
        let ids = Tensor::from_slice(&[2i64, 3, 4, 0, 0, 0]).view([1, 6]);
        let p = net.probabilities(&image, Words::Ids(&ids), &mask);
        assert_eq!(p.size(), vec![1, 1, 64, 64]);
        let names: Vec<String> = net.var_specs().into_iter().map(|v| v.name).collect();
        assert!(names.contains(&"text_encoder.embedding.weight".to_string()));
        assert!(names.contains(&"conv_fuse.0.weight".to_string()));
        assert!(!names.iter().any(|n| n.starts_with("transformer_encoder")));
    }

    /// Appending padding words with arbitrary vectors changes nothing (masked mean and key
    /// padding mask), for both fusions.
    #[test]
    fn padding_words_change_nothing() {
        for arch in [Arch::Tbm, Arch::Baseline] {
            tch::manual_seed(3);
            let mut c = tiny_config();
            c.arch = arch;
            let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
            let (image, words, _) = inputs(&c, 2, 4);
            // Sample 0 has 3 real words, sample 1 has 4.
            let mask =
                Tensor::from_slice(&[true, true, true, false, true, true, true, true]).view([2, 4]);
            let logits = |w: &Tensor, m: &Tensor| {
                tch::no_grad(|| net.forward_t(&image, Words::Vectors(w), m, false))
            };
            let a = logits(&words, &mask);
            let scale = a.abs().max().double_value(&[]).max(1.0);
            // Replace sample 0's padding vector and append three padding positions.
            let junk = Tensor::randn([2, 3, c.word_dim], (Kind::Float, Device::Cpu)) * 10.0;
            let words2 = Tensor::cat(&[words.shallow_clone(), junk], 1);
            words2.narrow(1, 3, 1).narrow(0, 0, 1).copy_(&Tensor::randn(
                [1, 1, c.word_dim],
                (Kind::Float, Device::Cpu),
            ));
            let pad = Tensor::zeros([2, 3], (Kind::Bool, Device::Cpu));
            let mask2 = Tensor::cat(&[mask.shallow_clone(), pad], 1);
            let b = logits(&words2, &mask2);
            let diff = (&a - &b).abs().max().double_value(&[]) / scale;
            assert!(
                diff < 1e-5,
                "{arch:?}: padding changed the logits by {diff}"
            );
            // ...while a real word does change it.
            let mask3 = Tensor::ones([2, 7], (Kind::Bool, Device::Cpu));
            let d = logits(&words2, &mask3);
            let change = (&a - &d).abs().max().double_value(&[]) / scale;
            assert!(
                change > 1e-6 && change > 10.0 * diff,
                "{arch:?}: a real word changed the logits by {change} only"
            );
        }
    }

    /// The colour stem's variables train, its input travels with the cached features,
    /// and a prediction from cached features equals one from the image.
    #[test]
    fn colour_stem_trains_and_rides_with_the_features() {
        tch::manual_seed(4);
        let mut c = tiny_config();
        c.colour_stem = true;
        let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
        let (image, words, mask) = inputs(&c, 2, 6);
        let f = net.backbone_features(&image);
        let pixels = f.pixels.as_ref().expect("the pooled image");
        assert_eq!(pixels.size(), vec![2, 3, 16, 16]);
        let direct = net.probabilities(&image, Words::Vectors(&words), &mask);
        let cached = net.probabilities_from_features(&f, Words::Vectors(&words), &mask);
        assert!((&direct - &cached).abs().max().double_value(&[]) < 1e-6);
        // A colour change that the frozen backbone sees too changes the stem's input.
        let other = net.backbone_features(&(&image + 0.5));
        assert!(
            (pixels - other.pixels.unwrap())
                .abs()
                .max()
                .double_value(&[])
                > 0.4
        );
        let target = Tensor::ones([2, 1, 64, 64], (Kind::Float, Device::Cpu));
        let loss = bce_with_logits_loss(
            &net.forward_t(&image, Words::Vectors(&words), &mask, true),
            &target,
        );
        loss.backward();
        let stem: Vec<(String, Tensor)> = net
            .var_store()
            .variables()
            .into_iter()
            .filter(|(n, _)| n.starts_with("colour_stem."))
            .collect();
        assert_eq!(stem.len(), 3 * 6, "three conv weights and BatchNorms");
        for (name, t) in &stem {
            if !is_buffer_name(name) {
                assert!(t.requires_grad(), "{name}");
                assert!(t.grad().defined(), "{name} got no gradient");
            }
        }
        let summary = net.parameter_summary();
        assert_eq!(summary[1].module, "colour_stem");
        assert!(summary[1].trainable > 0 && summary[1].frozen == 0);
    }

    #[test]
    fn a_net_can_move_to_a_worker_thread() {
        fn send<T: Send>() {}
        send::<Net>();
    }

    #[test]
    fn bce_loss_matches_formula() {
        let logits = Tensor::from_slice(&[0f32, 2.0, -1.0, 3.0]).view([1, 1, 2, 2]);
        let target = Tensor::from_slice(&[0f32, 255.0, 0.0, 1.0]).view([1, 1, 2, 2]);
        let l = bce_with_logits_loss(&logits, &target).double_value(&[]);
        let sig = |x: f64| 1.0 / (1.0 + (-x).exp());
        let want =
            -((1.0 - sig(0.0)).ln() + sig(2.0).ln() + (1.0 - sig(-1.0)).ln() + sig(3.0).ln()) / 4.0;
        assert!((l - want).abs() < 1e-6, "{l} vs {want}");
    }
}
