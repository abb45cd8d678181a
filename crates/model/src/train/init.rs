//! A new run's first model (no `--init`): preset, word table, seeded weights.

use std::collections::HashSet;
use std::path::Path;

use anyhow::Context;

use super::words_of;
use crate::data::DataSample;
use crate::layers::InitMode;
use crate::model_file::{Model, Provenance};
use crate::net::Net;
use regseg_text::config::{Embedding, ModelConfig};
use regseg_text::vocab::Vocabulary;

/// What a new model is made of.
pub struct NewModel<'a> {
    /// A preset of [`ModelConfig::preset`].
    pub preset: &'a str,
    /// GloVe word vectors (a text file or its cached subset); a learned embedding if none.
    pub glove: Option<&'a Path>,
    /// The backbone's pretrained weights (the reference's safetensors state dict).
    pub backbone_weights: Option<&'a Path>,
}

/// A new model to train from: a preset's network, seeded and randomly initialised, over
/// GloVe vectors of the samples' words (`glove`) or a learned embedding of the training
/// words, with the backbone's pretrained weights when given; its provenance says so.
pub fn new_model(
    spec: &NewModel<'_>,
    seed: u64,
    train: &[DataSample],
    val: &[DataSample],
    device: tch::Device,
) -> anyhow::Result<Model> {
    let name = spec.preset;
    let mut config = ModelConfig::preset(name).with_context(|| {
        format!(
            "unknown preset {name:?}; one of {}",
            ModelConfig::PRESETS.join(", ")
        )
    })?;
    let dim = config.word_dim as usize;
    let mut details = vec![format!("preset {name}, seed {seed}")];
    let vocab = match spec.glove {
        Some(g) => {
            let mut all = train.to_vec();
            all.extend_from_slice(val);
            let keep: HashSet<String> = words_of(&all, &config).into_iter().collect();
            config.embedding = Embedding::Glove;
            details.push(format!("word vectors: {}", g.display()));
            crate::import_reference::load_word_vectors(g, dim, Some(&keep))?
        }
        None => {
            let v = Vocabulary::learned(words_of(train, &config), dim);
            config.embedding = Embedding::Learned {
                vocab_size: v.len() as i64,
            };
            details.push(format!(
                "learned embedding over the {} training words",
                v.len() - 2
            ));
            v
        }
    };
    tch::manual_seed(seed as i64);
    let net = Net::new(&config, device, InitMode::Random).map_err(anyhow::Error::msg)?;
    if let Some(w) = spec.backbone_weights {
        let n = crate::import_reference::load_backbone_weights(&net, w)?;
        details.push(format!("backbone weights: {} ({n} tensors)", w.display()));
    }
    let mut provenance = Provenance::now("new", details);
    provenance.trained_on = Some(Vec::new());
    Model::new(net, vocab, provenance)
}
