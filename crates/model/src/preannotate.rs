//! Pre-annotation: a model's proposal for (image, command), with the backbone's features
//! cached per image so a second command on the same image costs only the head.
//!
//! Used by the app's worker thread and by `regseg preannotate`; neither blocks on it
//! while drawing (the caller owns the thread).

use std::path::Path;

use anyhow::Context;
use image::RgbImage;
use sha2::{Digest, Sha256};
use tch::{Device, Kind, Tensor};

use super::feature_cache::{FeatureCache, FeatureKey};
use super::model_file::Model;
use super::net::is_backbone_name;
use super::predict::{self, Prediction, Segmenter};
use super::preprocess;
use super::text_encoder::Words;

/// Default memory for cached features: a `demo` image's take ~1.3 MB at 224, an `rnr`
/// one's ~13 MB at 448.
pub const DEFAULT_CACHE_BYTES: usize = 256 << 20;

/// The demo model shipped with regseg (`assets/models/demo.model`), what pre-annotation
/// uses when a project names none; without the `..` of the crate's folder where the file
/// is there (the Model tab shows this path).
pub fn shipped_demo_model() -> std::path::PathBuf {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/demo.model");
    std::fs::canonicalize(&path).unwrap_or(path)
}

/// A loaded model ready to propose masks.
pub struct Preannotator {
    kind: Kind_,
    /// SHA-256 of the model file: names the model in revisions and proposal caches.
    digest: String,
    features: FeatureCache,
}

enum Kind_ {
    /// A regseg model file: features cached.
    Native { model: Box<Model>, backbone: String },
    /// A TorchScript module: one call per proposal.
    Script(Box<dyn Segmenter>),
}

/// One proposal and how it was made.
pub struct Proposal {
    pub prediction: Prediction,
    /// The backbone's features came from the cache.
    pub features_cached: bool,
}

impl Preannotator {
    /// Opens a model file (or TorchScript module) and names it by its content.
    pub fn open(
        path: &Path,
        device: Device,
        consent: &super::torchscript::CodeConsent,
    ) -> anyhow::Result<Preannotator> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("{}: cannot read the model", path.display()))?;
        let digest = hex::encode(Sha256::digest(&bytes));
        drop(bytes);
        let kind = if super::torchscript::is_torchscript(path) {
            Kind_::Script(predict::open(path, device, consent)?)
        } else {
            let model = Model::load(path, device)?;
            // The digest names the weights as trained (feature caches), so first.
            let backbone = backbone_digest(&model);
            model.net.fold_backbone_batchnorm();
            Kind_::Native {
                model: Box::new(model),
                backbone,
            }
        };
        Ok(Preannotator {
            kind,
            digest,
            features: FeatureCache::new(DEFAULT_CACHE_BYTES),
        })
    }

    /// What the model learned from (`None`: not recorded, or a TorchScript module).
    pub fn trained_on(&self) -> Option<Vec<regseg_text::model_header::TrainedOn>> {
        match &self.kind {
            Kind_::Native { model, .. } => model.provenance.trained_on.clone(),
            Kind_::Script(_) => None,
        }
    }

    /// SHA-256 of the model file.
    pub fn digest(&self) -> &str {
        &self.digest
    }

    pub fn threshold(&self) -> f64 {
        match &self.kind {
            Kind_::Native { model, .. } => Segmenter::threshold(model.as_ref()),
            Kind_::Script(s) => s.threshold(),
        }
    }

    pub fn describe(&self) -> String {
        match &self.kind {
            Kind_::Native { model, .. } => Segmenter::describe(model.as_ref()),
            Kind_::Script(s) => s.describe(),
        }
    }

    /// The features cache (for reports and tests).
    pub fn cache(&self) -> &FeatureCache {
        &self.features
    }

    /// Bounds the features cache at `max_bytes` (the app keeps less than a batch run).
    pub fn set_cache_bytes(&mut self, max_bytes: usize) {
        self.features = FeatureCache::new(max_bytes);
    }

    /// Forgets every cached feature (a cold start, for benchmarks).
    pub fn clear_cache(&mut self) {
        self.features = FeatureCache::new(DEFAULT_CACHE_BYTES);
    }

    /// The proposal for `command` on `image`; `image_hash` names the image's content
    /// (its file's SHA-256) for the feature cache.
    pub fn propose(
        &mut self,
        image: &RgbImage,
        image_hash: &str,
        command: &str,
    ) -> anyhow::Result<Proposal> {
        let (model, backbone) = match &self.kind {
            Kind_::Script(s) => {
                return Ok(Proposal {
                    prediction: predict::predict(s.as_ref(), image, command)?,
                    features_cached: false,
                });
            }
            Kind_::Native { model, backbone } => (model, backbone),
        };
        let p = &model.net.config().preprocessing;
        let key = FeatureKey {
            backbone: backbone.clone(),
            image: image_hash.to_string(),
            grayscale: false,
        };
        let device = model.net.device();
        let (features, cached) = match self.features.get(&key) {
            Some(f) => (f, true),
            None => {
                let images = preprocess::image_tensor(image, p)
                    .unsqueeze(0)
                    .to_device(device);
                let f = tch::no_grad(|| model.net.backbone_features(&images));
                self.features.put(key, &f);
                (f, false)
            }
        };
        let cmd = preprocess::encode_command(command, &model.vocab, p);
        let batch = preprocess::word_batch(std::slice::from_ref(&cmd), model.vocab.dim(), device);
        let words = match (&batch.vectors, &batch.ids) {
            (_, Some(ids)) if model.net.learned_embedding().is_some() => Words::Ids(ids),
            (Some(v), _) => Words::Vectors(v),
            _ => anyhow::bail!("the command was encoded for another vocabulary"),
        };
        let probs = model
            .net
            .probabilities_from_features(&features, words, &batch.mask);
        Ok(Proposal {
            prediction: predict::prediction_from(&probs, p.image_size, cmd)?,
            features_cached: cached,
        })
    }
}

/// SHA-256 over the backbone's variables (names, shapes, values) in name order: what its
/// features depend on (and whether they carry the colour stem's pooled image).
pub fn backbone_digest(model: &Model) -> String {
    let mut vars: Vec<(String, Tensor)> = model
        .net
        .var_store()
        .variables()
        .into_iter()
        .filter(|(n, _)| is_backbone_name(n))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    let mut h = Sha256::new();
    for (name, t) in vars {
        h.update(name.as_bytes());
        h.update(format!("{:?}", t.size()).as_bytes());
        let flat = t.to_device(Device::Cpu).to_kind(Kind::Float).flatten(0, -1);
        if let Ok(v) = Vec::<f32>::try_from(&flat) {
            for x in v {
                h.update(x.to_le_bytes());
            }
        }
    }
    if model.net.config().colour_stem {
        h.update(b"+pixels");
    }
    hex::encode(h.finalize())
}

/// The SHA-256 of an image file's bytes: the image's identity in the caches.
pub fn image_hash(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}
