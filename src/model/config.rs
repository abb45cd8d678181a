//! `ModelConfig`: everything that fixes the network's shape and how inputs are prepared.
//! Two presets: `rnr` (the paper's TBM, ResNet-101, C = 512, the reference's names and
//! shapes) and `demo` (ResNet-18, C = 128: small enough to train and run on a CPU).
//!
//! The config is stored as JSON inside every model file, so a file always says how to
//! build the network that its tensors belong to and how to preprocess for it.

use serde::{Deserialize, Serialize};

/// The fusion model: the paper's transformer-based model or its baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Arch {
    Tbm,
    Baseline,
}

/// The frozen visual backbone (DeepLab-style ResNet at output stride 16).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum BackboneKind {
    Resnet18,
    Resnet34,
    Resnet50,
    Resnet101,
}

impl BackboneKind {
    /// Blocks per stage (layer1..layer4).
    pub fn blocks(self) -> [usize; 4] {
        match self {
            BackboneKind::Resnet18 => [2, 2, 2, 2],
            BackboneKind::Resnet34 | BackboneKind::Resnet50 => [3, 4, 6, 3],
            BackboneKind::Resnet101 => [3, 4, 23, 3],
        }
    }

    /// Bottleneck blocks (expansion 4) or basic blocks (expansion 1).
    pub fn bottleneck(self) -> bool {
        matches!(self, BackboneKind::Resnet50 | BackboneKind::Resnet101)
    }

    /// Output channels of layer1..layer4.
    pub fn stage_channels(self) -> [i64; 4] {
        let e = if self.bottleneck() { 4 } else { 1 };
        [64 * e, 128 * e, 256 * e, 512 * e]
    }
}

/// Where the 300-d (or `word_dim`) word vectors come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Embedding {
    /// Fixed GloVe vectors; the model file carries the vocabulary subset it needs.
    Glove,
    /// A trainable table `text_encoder.embedding.weight` [vocab_size, word_dim]; ids 0 and
    /// 1 are `<pad>` and `<unk>`.
    Learned { vocab_size: i64 },
}

/// How a command is split into words (`core::text`, through `vocab::tokenize`). Model
/// files name it in their config, so the two earlier rule sets stay for files saved with
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Tokenizer {
    /// spaCy's English tokenizer (`spacy.blank("en")`, as the RNR authors' loader):
    /// "don't" -> "do", "n't"; "car." -> "car", "."; "u-turn" -> "u", "-", "turn";
    /// "St." stays one token. Default.
    Spacy,
    /// Split on whitespace, then split leading and trailing punctuation off each piece as
    /// tokens of their own ("car." -> "car", "."). The default before `spacy`.
    WordsPunct,
    /// Split on whitespace only.
    Whitespace,
}

impl Tokenizer {
    /// The `core::text` rule set.
    pub fn rules(self) -> crate::core::text::Rules {
        use crate::core::text::Rules;
        match self {
            Tokenizer::Spacy => Rules::Spacy,
            Tokenizer::WordsPunct => Rules::WordsPunct,
            Tokenizer::Whitespace => Rules::Whitespace,
        }
    }
}

/// How images and commands are turned into tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preprocessing {
    /// Square input size (448): images are resized to `image_size` x `image_size`.
    pub image_size: i64,
    /// ImageNet mean and std, per RGB channel, applied to [0,1] pixel values.
    pub mean: [f32; 3],
    pub std: [f32; 3],
    /// Words per command (T = 40): longer commands are truncated, shorter ones padded.
    pub max_words: i64,
    pub tokenizer: Tokenizer,
    /// Lower-case before looking words up (off: GloVe 840B is cased).
    pub lowercase: bool,
}

impl Default for Preprocessing {
    fn default() -> Self {
        Preprocessing {
            image_size: 448,
            mean: [0.485, 0.456, 0.406],
            std: [0.229, 0.224, 0.225],
            max_words: 40,
            tokenizer: Tokenizer::Spacy,
            lowercase: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    /// The preset this config started from (informational).
    pub preset: String,
    pub arch: Arch,
    pub backbone: BackboneKind,
    /// A small trainable conv stem on the input image (pooled 4 x 4), its output joined to
    /// layer2's before the level conv: low-level colour and edges that a frozen backbone
    /// at random weights keeps poorly. Off in files saved before it (and in `rnr`).
    #[serde(default)]
    pub colour_stem: bool,
    /// C: visual and linguistic feature width.
    pub channels: i64,
    /// Width of the word vectors fed to the LSTM (300 for GloVe).
    pub word_dim: i64,
    pub embedding: Embedding,
    /// Attention heads (C must be divisible by it).
    pub heads: i64,
    /// Transformer feed-forward width.
    pub ff_dim: i64,
    /// Dropout in the transformer and Dropout2d in the head.
    pub dropout: f64,
    /// ASPP output channels and its three dilation rates.
    pub aspp_channels: i64,
    pub aspp_rates: [i64; 3],
    /// Widths of the three upsampling stages.
    pub head_widths: [i64; 3],
    /// Probability threshold for the binary mask.
    pub threshold: f64,
    pub preprocessing: Preprocessing,
}

impl ModelConfig {
    /// The paper's TBM with the reference implementation's names and shapes.
    pub fn rnr() -> ModelConfig {
        ModelConfig {
            preset: "rnr".into(),
            arch: Arch::Tbm,
            backbone: BackboneKind::Resnet101,
            colour_stem: false,
            channels: 512,
            word_dim: 300,
            embedding: Embedding::Glove,
            heads: 8,
            ff_dim: 512,
            dropout: 0.25,
            aspp_channels: 1024,
            aspp_rates: [6, 12, 24],
            head_widths: [512, 256, 128],
            threshold: 0.5,
            preprocessing: Preprocessing::default(),
        }
    }

    /// The paper's baseline at full size (ResNet-101, C = 512).
    pub fn rnr_baseline() -> ModelConfig {
        ModelConfig {
            preset: "rnr-baseline".into(),
            arch: Arch::Baseline,
            ..ModelConfig::rnr()
        }
    }

    /// Small and fast on a CPU: ResNet-18, C = 128, ASPP 256, head 128/64/32, at 224 x 224
    /// (a 7 x 7 fused grid): a quarter of the 448 input's compute, so the shipped model
    /// trains within an hour on two cores and proposes a mask in well under 0.2 s.
    pub fn demo() -> ModelConfig {
        ModelConfig {
            preset: "demo".into(),
            arch: Arch::Tbm,
            backbone: BackboneKind::Resnet18,
            colour_stem: false,
            channels: 128,
            word_dim: 300,
            embedding: Embedding::Glove,
            heads: 8,
            ff_dim: 256,
            dropout: 0.25,
            aspp_channels: 256,
            aspp_rates: [6, 12, 24],
            head_widths: [128, 64, 32],
            threshold: 0.5,
            preprocessing: Preprocessing {
                image_size: 224,
                ..Preprocessing::default()
            },
        }
    }

    /// The paper's baseline fusion at the demo's size: the shipped model's recipe with
    /// the other fusion, for the comparison docs/model.md reports.
    pub fn demo_baseline() -> ModelConfig {
        ModelConfig {
            preset: "demo-baseline".into(),
            arch: Arch::Baseline,
            ..ModelConfig::demo()
        }
    }

    /// The demo with the colour stem (`colour_stem`): the same TBM, with trainable
    /// low-level features beside the frozen backbone's.
    pub fn demo_colour() -> ModelConfig {
        ModelConfig {
            preset: "demo-colour".into(),
            colour_stem: true,
            ..ModelConfig::demo()
        }
    }

    /// `demo-colour` with the baseline fusion.
    pub fn demo_colour_baseline() -> ModelConfig {
        ModelConfig {
            preset: "demo-colour-baseline".into(),
            arch: Arch::Baseline,
            ..ModelConfig::demo_colour()
        }
    }

    pub fn preset(name: &str) -> Option<ModelConfig> {
        match name {
            "rnr" => Some(ModelConfig::rnr()),
            "rnr-baseline" => Some(ModelConfig::rnr_baseline()),
            "demo" => Some(ModelConfig::demo()),
            "demo-baseline" => Some(ModelConfig::demo_baseline()),
            "demo-colour" => Some(ModelConfig::demo_colour()),
            "demo-colour-baseline" => Some(ModelConfig::demo_colour_baseline()),
            _ => None,
        }
    }

    pub const PRESETS: [&'static str; 6] = [
        "rnr",
        "rnr-baseline",
        "demo",
        "demo-baseline",
        "demo-colour",
        "demo-colour-baseline",
    ];

    /// Side of the fused feature grid (14 at 448: output stride 32 after the level convs).
    pub fn grid(&self) -> i64 {
        self.preprocessing.image_size / 32
    }

    /// Checks the combinations that the network cannot be built from.
    pub fn validate(&self) -> Result<(), String> {
        let p = &self.preprocessing;
        if p.image_size < 64 || p.image_size % 32 != 0 {
            return Err(format!(
                "image_size {} must be a multiple of 32, at least 64",
                p.image_size
            ));
        }
        if p.max_words < 1 {
            return Err("max_words must be at least 1".into());
        }
        if self.channels < 2 || self.channels % 2 != 0 {
            return Err(format!("channels {} must be even", self.channels));
        }
        if self.arch == Arch::Tbm && (self.heads < 1 || self.channels % self.heads != 0) {
            return Err(format!(
                "channels {} must be divisible by heads {}",
                self.channels, self.heads
            ));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout {} must be in [0, 1)", self.dropout));
        }
        if self.word_dim < 1 || self.ff_dim < 1 || self.aspp_channels < 1 {
            return Err("word_dim, ff_dim and aspp_channels must be positive".into());
        }
        if self.head_widths.iter().any(|&w| w < 1) || self.aspp_rates.iter().any(|&r| r < 1) {
            return Err("head widths and ASPP rates must be positive".into());
        }
        if let Embedding::Learned { vocab_size } = self.embedding
            && vocab_size < 2
        {
            return Err("a learned embedding needs at least <pad> and <unk>".into());
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            return Err(format!("threshold {} must be in [0, 1]", self.threshold));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_round_trip_through_json() {
        for name in ModelConfig::PRESETS {
            let c = ModelConfig::preset(name).unwrap();
            c.validate().unwrap();
            let json = serde_json::to_string(&c).unwrap();
            let back: ModelConfig = serde_json::from_str(&json).unwrap();
            assert_eq!(back, c);
        }
        let mut c = ModelConfig::demo();
        c.embedding = Embedding::Learned { vocab_size: 10 };
        let json = serde_json::to_string(&c).unwrap();
        assert!(json.contains(r#""embedding":{"kind":"learned","vocab_size":10}"#));
        assert_eq!(serde_json::from_str::<ModelConfig>(&json).unwrap(), c);
    }

    #[test]
    fn invalid_configs_are_refused() {
        let mut c = ModelConfig::demo();
        c.heads = 3;
        assert!(c.validate().is_err());
        let mut c = ModelConfig::demo();
        c.preprocessing.image_size = 100;
        assert!(c.validate().is_err());
    }
}
