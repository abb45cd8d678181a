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
    pub fn rules(self) -> crate::text::Rules {
        use crate::text::Rules;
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

    /// Checks the config against what the network can be built from and against sane
    /// bounds, before anything is allocated: a model file is read from a folder that may
    /// be hostile, so every size is capped (a crafted `max_words` or `image_size` would
    /// otherwise abort or exhaust memory). The error names the field.
    pub fn validate(&self) -> Result<(), String> {
        self.preprocessing.validate()?;
        let dims = [
            ("channels", self.channels, MAX_WIDTH),
            ("word_dim", self.word_dim, MAX_WORD_DIM),
            ("ff_dim", self.ff_dim, MAX_WIDTH * 4),
            ("aspp_channels", self.aspp_channels, MAX_WIDTH * 2),
            ("head_widths[0]", self.head_widths[0], MAX_WIDTH),
            ("head_widths[1]", self.head_widths[1], MAX_WIDTH),
            ("head_widths[2]", self.head_widths[2], MAX_WIDTH),
            ("aspp_rates[0]", self.aspp_rates[0], MAX_RATE),
            ("aspp_rates[1]", self.aspp_rates[1], MAX_RATE),
            ("aspp_rates[2]", self.aspp_rates[2], MAX_RATE),
        ];
        for (field, value, max) in dims {
            in_range(field, value, 1, max)?;
        }
        if self.channels % 2 != 0 {
            return Err(format!("channels {} must be even", self.channels));
        }
        if self.arch == Arch::Tbm {
            in_range("heads", self.heads, 1, MAX_HEADS)?;
            if self.channels % self.heads != 0 {
                return Err(format!(
                    "channels {} must be divisible by heads {}",
                    self.channels, self.heads
                ));
            }
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout {} must be in [0, 1)", self.dropout));
        }
        if let Embedding::Learned { vocab_size } = self.embedding {
            if vocab_size < 2 {
                return Err(
                    "embedding.vocab_size: a learned embedding needs at least <pad> and <unk>"
                        .into(),
                );
            }
            // word_dim is capped above, so this product does not overflow.
            if vocab_size > MAX_EMBEDDING_VALUES / self.word_dim {
                return Err(format!(
                    "embedding.vocab_size {vocab_size} x word_dim {} is more than the \
                     {MAX_EMBEDDING_VALUES} values a learned embedding may hold",
                    self.word_dim
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            return Err(format!("threshold {} must be in [0, 1]", self.threshold));
        }
        Ok(())
    }
}

/// The widest feature map a config may ask for (the paper's widest is 1024).
pub const MAX_WIDTH: i64 = 4096;
/// Word vectors at most this wide (GloVe's are 300).
pub const MAX_WORD_DIM: i64 = 2048;
pub const MAX_HEADS: i64 = 256;
/// ASPP dilation rates (the paper's are 6, 12, 24).
pub const MAX_RATE: i64 = 256;
/// A learned embedding table's values (vocab_size x word_dim): 1 GiB of f32.
pub const MAX_EMBEDDING_VALUES: i64 = 1 << 28;
/// The largest square input (the paper's is 448).
pub const MAX_IMAGE_SIZE: i64 = 2048;
/// The most words per command (the paper's T is 40).
pub const MAX_WORDS: i64 = 1024;

fn in_range(field: &str, value: i64, min: i64, max: i64) -> Result<(), String> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(format!("{field} {value} must be between {min} and {max}"))
    }
}

impl Preprocessing {
    /// Checks the input size, the words per command and the normalisation: bounded sizes,
    /// finite means and positive, finite std (a std of 0 divides every pixel by zero).
    pub fn validate(&self) -> Result<(), String> {
        if !(64..=MAX_IMAGE_SIZE).contains(&self.image_size) || self.image_size % 32 != 0 {
            return Err(format!(
                "preprocessing.image_size {} must be a multiple of 32 between 64 and {MAX_IMAGE_SIZE}",
                self.image_size
            ));
        }
        in_range("preprocessing.max_words", self.max_words, 1, MAX_WORDS)?;
        for c in 0..3 {
            let (mean, std) = (self.mean[c], self.std[c]);
            if !mean.is_finite() {
                return Err(format!(
                    "preprocessing.mean[{c}] {mean} must be a finite number"
                ));
            }
            if !(std.is_finite() && std >= 1e-6) {
                return Err(format!(
                    "preprocessing.std[{c}] {std} must be a positive number (at least 1e-6)"
                ));
            }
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

    /// The crafted values a hostile model file held (issue 22): each refused, naming its
    /// field, before any tensor is made.
    #[test]
    fn crafted_sizes_and_a_zero_std_are_refused_naming_the_field() {
        type Edit = fn(&mut ModelConfig);
        let cases: [(&str, Edit); 9] = [
            ("preprocessing.max_words", |c| {
                c.preprocessing.max_words = 1_000_000_000
            }),
            ("preprocessing.image_size", |c| {
                c.preprocessing.image_size = 100_000
            }),
            ("preprocessing.std[1]", |c| c.preprocessing.std[1] = 0.0),
            ("preprocessing.std[0]", |c| {
                c.preprocessing.std[0] = f32::NAN
            }),
            ("preprocessing.mean[2]", |c| {
                c.preprocessing.mean[2] = f32::INFINITY
            }),
            ("channels", |c| c.channels = 1 << 40),
            ("word_dim", |c| c.word_dim = i64::MAX),
            ("heads", |c| c.heads = 0),
            ("embedding.vocab_size", |c| {
                c.embedding = Embedding::Learned {
                    vocab_size: i64::MAX,
                }
            }),
        ];
        for (field, edit) in cases {
            let mut c = ModelConfig::demo();
            edit(&mut c);
            let err = c.validate().expect_err(field);
            assert!(err.starts_with(field), "{field}: {err}");
        }
        let mut c = ModelConfig::demo();
        c.preprocessing.image_size = MAX_IMAGE_SIZE;
        c.preprocessing.max_words = MAX_WORDS;
        c.validate().unwrap();
    }
}
