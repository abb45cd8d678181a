//! The model file's header, without tch: the safetensors header and the regseg metadata
//! in it (format, version, config, vocabulary words, provenance), checked in the order
//! [`super::model_file::Model::load`] needs them. Pure, so the fuzzers (`fuzz/`) build it
//! with the core and without libtorch.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, bail};
use safetensors::tensor::SafeTensors;
use serde::{Deserialize, Serialize};

use super::config::ModelConfig;
use regseg_core::imagery::Imagery;

pub const FORMAT: &str = "regseg-model";
pub const FORMAT_VERSION: u32 = 1;
pub const VOCAB_TENSOR: &str = "vocabulary.vectors";
pub const KEY_FORMAT: &str = "regseg.format";
pub const KEY_VERSION: &str = "regseg.format_version";
pub const KEY_CONFIG: &str = "regseg.config";
pub const KEY_VOCAB: &str = "regseg.vocabulary";
pub const KEY_PROVENANCE: &str = "regseg.provenance";

/// Where a model file came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `regseg <version>`.
    pub created_by: String,
    /// RFC 3339.
    pub created_at: String,
    /// What made it: `new`, `import-reference`, `train`, ...
    pub source: String,
    /// Free-form details (seed, input files, ...).
    #[serde(default)]
    pub details: Vec<String>,
    /// Set by the training loop: data, schedule, epochs, best metrics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<serde_json::Value>,
    /// What the weights learned from, a fine-tuned model's parent's first; empty for
    /// random weights; `None` in files from before regseg recorded it (not known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trained_on: Option<Vec<TrainedOn>>,
}

/// One source a model's weights learned from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainedOn {
    /// What it was: `the RNR release`, `project NAME`, `RNR folders DIRS`, ...
    pub data: String,
    /// What its images were; `None` when not known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imagery: Option<Imagery>,
}

/// The authors' weights (`model import-reference`): trained on Talk2Car's photos.
pub fn rnr_release() -> TrainedOn {
    TrainedOn {
        data: "the RNR release (the authors' weights, trained on Talk2Car)".into(),
        imagery: Some(Imagery::Photos),
    }
}

/// Whether a model learned from synthetic scenes alone (`None`: not known).
pub fn synthetic_only(trained_on: Option<&[TrainedOn]>) -> Option<bool> {
    let t = trained_on?;
    if t.iter()
        .any(|s| matches!(s.imagery, Some(Imagery::Photos | Imagery::Mixed)))
    {
        return Some(false);
    }
    if t.iter().any(|s| s.imagery.is_none()) {
        return None;
    }
    Some(!t.is_empty())
}

/// What a model learned from, in words: "nothing (random weights)", "synthetic scenes
/// (RNR folders a, b)", ..., "not recorded".
pub fn describe_trained_on(trained_on: Option<&[TrainedOn]>) -> String {
    match trained_on {
        None => "not recorded".into(),
        Some([]) => "nothing (random weights)".into(),
        Some(t) => t
            .iter()
            .map(|s| match s.imagery {
                Some(i) => format!("{} ({})", i.describe(), s.data),
                None => format!("{} (images not known)", s.data),
            })
            .collect::<Vec<_>>()
            .join(", then "),
    }
}

impl Provenance {
    pub fn now(source: &str, details: Vec<String>) -> Provenance {
        Provenance {
            created_by: format!("regseg {}", env!("CARGO_PKG_VERSION")),
            created_at: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
            source: source.to_string(),
            details,
            training: None,
            trained_on: None,
        }
    }
}

/// `regseg.vocabulary`: the words (the vectors are the `vocabulary.vectors` tensor).
#[derive(Serialize, Deserialize)]
pub struct VocabMeta {
    pub kind: String,
    #[serde(default)]
    pub dim: Option<usize>,
    pub words: Vec<String>,
    pub unknown_row: Option<usize>,
}

/// Parses `regseg.vocabulary`, refusing vectors of another size than `dim`.
pub fn vocab_meta(meta_json: &str, dim: usize) -> anyhow::Result<VocabMeta> {
    let meta: VocabMeta = serde_json::from_str(meta_json).context("vocabulary metadata")?;
    if let Some(d) = meta.dim
        && d != dim
    {
        bail!("the vocabulary holds {d}-d vectors, {dim}-d expected");
    }
    Ok(meta)
}

pub fn parse<'a>(bytes: &'a [u8], path: &Path) -> anyhow::Result<SafeTensors<'a>> {
    SafeTensors::deserialize(bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a safetensors file ({e:?})", path.display()))
}

/// The header metadata of a safetensors file.
pub fn metadata_of(bytes: &[u8], path: &Path) -> anyhow::Result<HashMap<String, String>> {
    let (_, meta) = SafeTensors::read_metadata(bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a safetensors file ({e:?})", path.display()))?;
    Ok(meta.metadata().clone().unwrap_or_default())
}

/// A model file's metadata, read and checked: what [`super::model_file::Model::load`]
/// builds the network and the vocabulary from.
pub struct Header {
    pub config: ModelConfig,
    pub provenance: Provenance,
    pub vocab: VocabMeta,
}

impl Header {
    /// Reads the header of the model file `bytes` (read from `path`, named in errors):
    /// refuses other formats, newer versions, a config out of bounds
    /// ([`ModelConfig::validate`]) and unreadable config, provenance or vocabulary.
    pub fn read(bytes: &[u8], path: &Path) -> anyhow::Result<Header> {
        let meta = metadata_of(bytes, path)?;
        let get = |k: &str| {
            meta.get(k).with_context(|| {
                format!(
                    "{}: not a regseg model file (no {k} in the header)",
                    path.display()
                )
            })
        };
        if get(KEY_FORMAT)? != FORMAT {
            bail!("{}: not a regseg model file", path.display());
        }
        let version: u32 = get(KEY_VERSION)?.parse().unwrap_or(u32::MAX);
        if version > FORMAT_VERSION {
            bail!(
                "{}: format version {version} is newer than this regseg reads ({FORMAT_VERSION})",
                path.display()
            );
        }
        let config: ModelConfig = serde_json::from_str(get(KEY_CONFIG)?)
            .with_context(|| format!("{}: model config", path.display()))?;
        // Before anything is sized from it: the file may be crafted.
        config
            .validate()
            .map_err(|why| anyhow::anyhow!("{}: model config: {why}", path.display()))?;
        let provenance: Provenance = serde_json::from_str(get(KEY_PROVENANCE)?)
            .with_context(|| format!("{}: provenance", path.display()))?;
        let vocab = get(KEY_VOCAB).and_then(|v| vocab_meta(v, config.word_dim as usize));
        let vocab = vocab.with_context(|| format!("{}: vocabulary", path.display()))?;
        Ok(Header {
            config,
            provenance,
            vocab,
        })
    }
}

#[cfg(test)]
mod trained_on_tests {
    use super::*;

    fn src(imagery: Option<Imagery>) -> TrainedOn {
        TrainedOn {
            data: "d".into(),
            imagery,
        }
    }

    #[test]
    fn only_synthetic_sources_make_a_synthetic_only_model() {
        use Imagery::*;
        assert_eq!(synthetic_only(None), None);
        assert_eq!(synthetic_only(Some(&[])), Some(false));
        assert_eq!(synthetic_only(Some(&[src(Some(Synthetic))])), Some(true));
        // Fine-tuned on photos: no longer synthetic only.
        let tuned = [src(Some(Synthetic)), src(Some(Photos))];
        assert_eq!(synthetic_only(Some(&tuned)), Some(false));
        assert_eq!(
            synthetic_only(Some(&[src(Some(Synthetic)), src(None)])),
            None
        );
    }

    #[test]
    fn an_old_provenance_without_the_field_reads_as_not_recorded() {
        let p: Provenance = serde_json::from_str(
            r#"{"created_by": "regseg 0.1.0", "created_at": "2026-12-22T04:03:42Z", "source": "train"}"#,
        )
        .unwrap();
        assert_eq!(p.trained_on, None);
        assert_eq!(describe_trained_on(p.trained_on.as_deref()), "not recorded");
        let back = serde_json::to_string(&p).unwrap();
        assert!(!back.contains("trained_on"), "{back}");
    }
}
