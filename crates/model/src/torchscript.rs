//! TorchScript exchange: a traced or scripted module with
//! `forward(image [B,3,S,S] f32, words [B,T,D] f32, word_mask [B,T] bool) -> [B,1,h,w]`
//! and a JSON file beside it (`model.pt` -> `model.json`):
//!
//! ```json
//! {"format": "regseg-torchscript", "output": "probabilities",
//!  "threshold": 0.5, "word_dim": 300, "preprocessing": {...},
//!  "vocabulary": "model.vocab.safetensors"}
//! ```
//!
//! `output` (required) is `probabilities` or `logits` (then a sigmoid is applied);
//! `preprocessing` defaults to the paper's (448, ImageNet statistics, T = 40);
//! `vocabulary` names the word vectors (a regseg vocabulary file or GloVe text, relative
//! to the JSON); without it every word is the zero vector. A module traced from regseg
//! has its batch size fixed at 1, so samples are run one at a time.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tch::{CModule, Device, Kind, Tensor};

use regseg_core::data_home::DataHomeError;
use regseg_workflow::trusted_code::TrustedCode;

use super::import_reference::load_word_vectors;
use super::model_file::{self, Model};
use super::preprocess::{self, EncodedCommand};
use super::segmenter::Segmenter;
use super::text_encoder::Words;
use regseg_text::config::Preprocessing;
use regseg_text::vocab::Vocabulary;

pub const FORMAT: &str = "regseg-torchscript";

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Output {
    Probabilities,
    Logits,
}

fn default_threshold() -> f64 {
    0.5
}
fn default_word_dim() -> usize {
    300
}
fn default_format() -> String {
    FORMAT.to_string()
}

/// The JSON beside the module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    #[serde(default = "default_format")]
    pub format: String,
    pub output: Output,
    #[serde(default = "default_threshold")]
    pub threshold: f64,
    #[serde(default = "default_word_dim")]
    pub word_dim: usize,
    #[serde(default)]
    pub preprocessing: Preprocessing,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vocabulary: Option<String>,
}

impl Sidecar {
    /// The same bounds as a model file's config (`ModelConfig::validate`): the sidecar
    /// sizes the inputs, and may be crafted.
    pub fn validate(&self) -> Result<(), String> {
        self.preprocessing.validate()?;
        if !(1..=regseg_text::config::MAX_WORD_DIM as usize).contains(&self.word_dim) {
            return Err(format!(
                "word_dim {} must be between 1 and {}",
                self.word_dim,
                regseg_text::config::MAX_WORD_DIM
            ));
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            return Err(format!("threshold {} must be in [0, 1]", self.threshold));
        }
        Ok(())
    }
}

/// `model.pt` -> `model.json`.
pub fn sidecar_path(module: &Path) -> PathBuf {
    module.with_extension("json")
}

/// What the app and the CLI say before a TorchScript module is loaded.
pub const RUNS_CODE: &str = "is a TorchScript module: loading it runs the code it contains \
(TorchScript is a program, not only weights)";

/// Whether a TorchScript module may be loaded. Loading one runs the code it holds, and
/// the folder it comes from may be shared and hostile (a project's own `models/` too: a
/// settings event is enough to name a file there), so a module is loaded only with the
/// user's yes (`--allow-torchscript`, a confirmation in the app), asked once per content:
/// with `trusted`, a yes is remembered there by the module's SHA-256 and the same bytes
/// load again without asking. A native `.model` file (safetensors: weights and JSON)
/// needs neither.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CodeConsent {
    /// The user said yes to this load.
    pub granted: bool,
    /// The yeses remembered by content (the data home's); `None`: none is read or kept.
    pub trusted: Option<TrustedCode>,
}

/// A TorchScript module refused for want of the user's yes (the app asks on it).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{} {RUNS_CODE}; you have not said yes to this content (SHA-256 {sha256}) on this \
     machine, so it is loaded only when you say so: pass --allow-torchscript (in the app: \
     confirm the load); the yes is remembered for this content",
    path.display()
)]
pub struct NotConsented {
    pub path: PathBuf,
    pub sha256: String,
}

impl CodeConsent {
    /// Yes to this load, nothing remembered (a caller that asked itself).
    pub const GRANTED: CodeConsent = CodeConsent {
        granted: true,
        trusted: None,
    };
    /// No module at all.
    pub const REFUSED: CodeConsent = CodeConsent {
        granted: false,
        trusted: None,
    };

    /// The user's yes to this load when `granted`, else the yeses remembered in the data
    /// home; a yes given now is remembered there.
    pub fn in_data_home(granted: bool) -> Result<CodeConsent, DataHomeError> {
        Ok(CodeConsent {
            granted,
            trusted: Some(TrustedCode::in_data_home()?),
        })
    }

    /// [`CodeConsent::in_data_home`], with the yeses kept in `trusted` when given (tests,
    /// another data home).
    pub fn remembered_in(
        granted: bool,
        trusted: Option<&TrustedCode>,
    ) -> Result<CodeConsent, DataHomeError> {
        match trusted {
            Some(t) => Ok(CodeConsent {
                granted,
                trusted: Some(t.clone()),
            }),
            None => CodeConsent::in_data_home(granted),
        }
    }

    /// Whether the module with content `sha256` loads without asking.
    pub fn covers(&self, sha256: &str) -> bool {
        self.granted || self.trusted.as_ref().is_some_and(|t| t.contains(sha256))
    }

    /// Refuses the TorchScript module `bytes` (read from `path`) unless this consent covers
    /// its content (with what to do); remembers a yes given now.
    pub fn check(&self, path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
        let sha256 = hex::encode(Sha256::digest(bytes));
        if !self.covers(&sha256) {
            return Err(NotConsented {
                path: path.to_path_buf(),
                sha256,
            }
            .into());
        }
        if self.granted
            && let Some(trusted) = &self.trusted
        {
            trusted.remember(&sha256, path).with_context(|| {
                format!(
                    "{}: remembering your yes to this module in {}",
                    path.display(),
                    trusted.dir().display()
                )
            })?;
        }
        Ok(())
    }
}

/// TorchScript archives are zip files.
pub fn is_torchscript(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok()
        && magic == *b"PK\x03\x04"
}

pub struct TorchScriptModel {
    module: CModule,
    sidecar: Sidecar,
    vocab: Vocabulary,
    device: Device,
    path: PathBuf,
}

impl TorchScriptModel {
    /// Loads the module at `path`, with no consent asked: for a module this program made
    /// (tests, `export`); one from a user goes through [`TorchScriptModel::load_consented`].
    pub fn load(path: &Path, device: Device) -> anyhow::Result<TorchScriptModel> {
        TorchScriptModel::load_consented(path, device, &CodeConsent::GRANTED)
    }

    /// Loads the module at `path` if `consent` covers its content: the bytes checked are
    /// the bytes loaded, so a file swapped after the check is never run.
    pub fn load_consented(
        path: &Path,
        device: Device,
        consent: &CodeConsent,
    ) -> anyhow::Result<TorchScriptModel> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("{}: cannot read the module", path.display()))?;
        consent.check(path, &bytes)?;
        let side = sidecar_path(path);
        let text = std::fs::read_to_string(&side).with_context(|| {
            format!(
                "reading {} (the JSON beside a TorchScript module says whether it returns \
                 probabilities or logits)",
                side.display()
            )
        })?;
        let sidecar: Sidecar =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", side.display()))?;
        if sidecar.format != FORMAT {
            bail!(
                "{}: format {:?}, expected {FORMAT:?}",
                side.display(),
                sidecar.format
            );
        }
        sidecar
            .validate()
            .map_err(|why| anyhow::anyhow!("{}: {why}", side.display()))?;
        let vocab = match &sidecar.vocabulary {
            Some(rel) => {
                let p = side.parent().unwrap_or(Path::new(".")).join(rel);
                load_word_vectors(&p, sidecar.word_dim, None)?
            }
            None => Vocabulary::empty(sidecar.word_dim),
        };
        let mut module = CModule::load_data_on_device(&mut std::io::Cursor::new(bytes), device)
            .with_context(|| format!("loading TorchScript {}", path.display()))?;
        module.set_eval();
        Ok(TorchScriptModel {
            module,
            sidecar,
            vocab,
            device,
            path: path.to_path_buf(),
        })
    }

    pub fn sidecar(&self) -> &Sidecar {
        &self.sidecar
    }
}

impl Segmenter for TorchScriptModel {
    fn preprocessing(&self) -> &Preprocessing {
        &self.sidecar.preprocessing
    }
    fn vocabulary(&self) -> &Vocabulary {
        &self.vocab
    }
    fn threshold(&self) -> f64 {
        self.sidecar.threshold
    }
    fn device(&self) -> Device {
        self.device
    }
    fn probabilities(&self, images: &Tensor, cmds: &[EncodedCommand]) -> anyhow::Result<Tensor> {
        let batch = preprocess::word_batch(cmds, self.vocab.dim(), self.device);
        let words = batch
            .vectors
            .context("a TorchScript module takes word vectors")?;
        let images = images.to_device(self.device).to_kind(Kind::Float);
        let mut outs = Vec::with_capacity(cmds.len());
        for i in 0..cmds.len() as i64 {
            let y = tch::no_grad(|| {
                self.module.forward_ts(&[
                    images.narrow(0, i, 1),
                    words.narrow(0, i, 1),
                    batch.mask.narrow(0, i, 1),
                ])
            })
            .with_context(|| format!("running {}", self.path.display()))?;
            outs.push(match self.sidecar.output {
                Output::Probabilities => y,
                Output::Logits => y.sigmoid(),
            });
        }
        Ok(Tensor::cat(&outs, 0))
    }
    fn describe(&self) -> String {
        format!(
            "TorchScript {} ({:?})",
            self.path.display(),
            self.sidecar.output
        )
    }
}

/// Traces a native model into `out` (+ `out.json` and `out.vocab.safetensors`). The
/// trace fixes B = 1 and T = max_words. Learned embeddings are exported as their table of
/// vectors.
pub fn export(model: &mut Model, out: &Path, output: Output) -> anyhow::Result<()> {
    let config = model.net.config().clone();
    let p = &config.preprocessing;
    let device = model.net.device();
    let vocab = match model.net.learned_embedding() {
        Some(table) => {
            let flat = Vec::<f32>::try_from(table.detach().to_device(Device::Cpu).flatten(0, -1))?;
            model
                .vocab
                .learned_as_vectors(flat)
                .map_err(anyhow::Error::msg)?
        }
        None => model.vocab.clone(),
    };
    let s = p.image_size;
    let t = p.max_words;
    let inputs = [
        Tensor::zeros([1, 3, s, s], (Kind::Float, device)),
        Tensor::zeros([1, t, config.word_dim], (Kind::Float, device)),
        Tensor::ones([1, t], (Kind::Bool, device)),
    ];
    // A traced constant must not require grad.
    model.net.var_store_mut().freeze();
    let net = &model.net;
    let mut closure = |x: &[Tensor]| {
        let y = net.forward_t(&x[0], Words::Vectors(&x[1]), &x[2], false);
        vec![match output {
            Output::Probabilities => y.sigmoid(),
            Output::Logits => y,
        }]
    };
    // The traced constants share the variables' tensors: save before unfreezing them.
    let saved = CModule::create_by_tracing("RegsegModel", "forward", &inputs, &mut closure)
        .context("tracing the model")
        .and_then(|traced| {
            traced
                .save(out)
                .with_context(|| format!("writing {}", out.display()))
        });
    model.net.var_store_mut().unfreeze();
    saved?;
    let stem = out
        .file_stem()
        .context("output needs a file name")?
        .to_string_lossy()
        .to_string();
    let vocab_name = format!("{stem}.vocab.safetensors");
    let vocab_path = out.with_file_name(&vocab_name);
    model_file::save_vocabulary(&vocab_path, &vocab)?;
    let sidecar = Sidecar {
        format: FORMAT.into(),
        output,
        threshold: config.threshold,
        word_dim: config.word_dim as usize,
        preprocessing: config.preprocessing.clone(),
        vocabulary: Some(vocab_name),
    };
    let side = sidecar_path(out);
    std::fs::write(&side, serde_json::to_string_pretty(&sidecar)? + "\n")
        .with_context(|| format!("writing {}", side.display()))?;
    Ok(())
}
