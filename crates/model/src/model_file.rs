//! The model file: ONE safetensors file holding everything a prediction needs.
//!
//! - tensors: every variable of the network under its var-store name (the reference's
//!   names for the `rnr` preset: `conv1.weight`, `layer3.22.bn2.running_var`,
//!   `transformer_encoder.layers.0.self_attn.in_proj_weight`, ...), BatchNorm buffers
//!   included; plus `vocabulary.vectors` [V, word_dim] f32 for a vector (GloVe)
//!   vocabulary (absent when V = 0 or the embedding is learned).
//! - header metadata (string -> string, JSON values):
//!   - `regseg.format` = `regseg-model`, `regseg.format_version` = `1`
//!   - `regseg.config`: the `ModelConfig` (architecture, sizes, preprocessing, threshold)
//!   - `regseg.vocabulary`: `{"kind": "vectors"|"learned", "words": [...],
//!     "unknown_row": null|n}`
//!   - `regseg.provenance`: who made it, when, from what, and (later) training details.
//!
//! Loading builds the network from the config and checks every name, shape and dtype
//! against it: anything missing, unexpected or of the wrong shape is refused with the
//! tensor names in the message. Writing goes through a temporary file and a rename.

use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::Path;

use anyhow::{Context, bail};
use safetensors::tensor::{Dtype, SafeTensors, View};
use tch::{Device, Kind, Tensor};

use super::layers::InitMode;
use super::net::{Net, VarSpec};
use regseg_text::config::{Embedding, ModelConfig};
pub use regseg_text::model_header::{
    FORMAT, FORMAT_VERSION, Provenance, VOCAB_TENSOR, metadata_of, parse,
};
use regseg_text::model_header::{
    Header, KEY_CONFIG, KEY_FORMAT, KEY_PROVENANCE, KEY_VERSION, KEY_VOCAB, VocabMeta, vocab_meta,
};
use regseg_text::vocab::Vocabulary;

/// A network with its vocabulary and provenance: what a model file holds.
pub struct Model {
    pub net: Net,
    pub vocab: Vocabulary,
    pub provenance: Provenance,
}

/// What did not match between a file's tensors and the network's variables.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mismatch {
    pub missing: Vec<String>,
    pub unexpected: Vec<String>,
    /// `name: expected [..] f32, found [..] f16`.
    pub wrong: Vec<String>,
}

impl Mismatch {
    pub fn is_empty(&self) -> bool {
        self.missing.is_empty() && self.unexpected.is_empty() && self.wrong.is_empty()
    }
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        let list = |v: &[String]| {
            let shown: Vec<&str> = v.iter().take(20).map(String::as_str).collect();
            let more = if v.len() > 20 {
                format!(", ... ({} more)", v.len() - 20)
            } else {
                String::new()
            };
            format!("{}{more}", shown.join(", "))
        };
        if !self.missing.is_empty() {
            parts.push(format!(
                "{} missing: {}",
                self.missing.len(),
                list(&self.missing)
            ));
        }
        if !self.wrong.is_empty() {
            parts.push(format!(
                "{} with the wrong shape or type: {}",
                self.wrong.len(),
                list(&self.wrong)
            ));
        }
        if !self.unexpected.is_empty() {
            parts.push(format!(
                "{} unexpected: {}",
                self.unexpected.len(),
                list(&self.unexpected)
            ));
        }
        write!(f, "{}", parts.join("; "))
    }
}

fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Float => "f32",
        Kind::Int64 => "i64",
        _ => "other",
    }
}

fn dtype_name(d: Dtype) -> String {
    format!("{d:?}").to_lowercase()
}

/// Can a stored dtype be loaded into a variable of `kind` (converted if needed)?
fn compatible(kind: Kind, d: Dtype) -> bool {
    match kind {
        Kind::Float => matches!(d, Dtype::F32 | Dtype::F16 | Dtype::BF16 | Dtype::F64),
        Kind::Int64 => matches!(d, Dtype::I64 | Dtype::I32),
        _ => false,
    }
}

fn shape_str(s: &[i64]) -> String {
    format!("{s:?}")
}

/// Compares a file's tensors with the expected variables. Names in `ignore` are neither
/// expected nor unexpected.
pub fn check(expected: &[VarSpec], st: &SafeTensors, ignore: &[&str]) -> Mismatch {
    let mut m = Mismatch::default();
    let want: HashSet<&str> = expected.iter().map(|v| v.name.as_str()).collect();
    for v in expected {
        match st.tensor(&v.name) {
            Err(_) => m.missing.push(v.name.clone()),
            Ok(view) => {
                let shape: Vec<i64> = view.shape().iter().map(|&d| d as i64).collect();
                if shape != v.shape || !compatible(v.kind, view.dtype()) {
                    m.wrong.push(format!(
                        "{}: expected {} {}, found {} {}",
                        v.name,
                        shape_str(&v.shape),
                        kind_name(v.kind),
                        shape_str(&shape),
                        dtype_name(view.dtype())
                    ));
                }
            }
        }
    }
    let mut names: Vec<&String> = st.names();
    names.sort();
    for n in names {
        if !want.contains(n.as_str()) && !ignore.contains(&n.as_str()) {
            m.unexpected.push(n.clone());
        }
    }
    m
}

fn dtype_kind(d: Dtype) -> anyhow::Result<Kind> {
    Ok(match d {
        Dtype::F32 => Kind::Float,
        Dtype::F16 => Kind::Half,
        Dtype::BF16 => Kind::BFloat16,
        Dtype::F64 => Kind::Double,
        Dtype::I64 => Kind::Int64,
        Dtype::I32 => Kind::Int,
        d => bail!("unsupported dtype {d:?}"),
    })
}

/// A stored tensor as a CPU tch tensor.
pub fn read_tensor(st: &SafeTensors, name: &str) -> anyhow::Result<Tensor> {
    let view = st
        .tensor(name)
        .map_err(|e| anyhow::anyhow!("tensor {name}: {e}"))?;
    let shape: Vec<i64> = view.shape().iter().map(|&d| d as i64).collect();
    let kind = dtype_kind(view.dtype()).with_context(|| format!("tensor {name}"))?;
    Tensor::f_from_data_size(view.data(), &shape, kind).with_context(|| format!("tensor {name}"))
}

/// Copies the named tensors of `st` into the network's variables (converting dtype).
/// Call `check` first: this assumes every name is there with the right shape.
pub fn copy_into(net: &Net, st: &SafeTensors, names: &[&str]) -> anyhow::Result<()> {
    let vars = net.var_store().variables();
    for &name in names {
        let var = vars
            .get(name)
            .with_context(|| format!("the network has no variable {name}"))?;
        let src = read_tensor(st, name)?
            .to_kind(var.kind())
            .to_device(var.device());
        tch::no_grad(|| {
            let mut v = var.shallow_clone();
            v.f_copy_(&src)
        })
        .with_context(|| format!("copying {name}"))?;
    }
    Ok(())
}

/// A tch tensor as a safetensors view (data copied out lazily, one tensor at a time).
struct TchView {
    tensor: Tensor,
    shape: Vec<usize>,
    dtype: Dtype,
}

impl TchView {
    fn new(t: &Tensor) -> anyhow::Result<TchView> {
        let tensor = t.detach().to_device(Device::Cpu).contiguous();
        let dtype = match tensor.kind() {
            Kind::Float => Dtype::F32,
            Kind::Half => Dtype::F16,
            Kind::Int64 => Dtype::I64,
            k => bail!("cannot store a {k:?} tensor"),
        };
        let shape = tensor.size().iter().map(|&d| d as usize).collect();
        Ok(TchView {
            tensor,
            shape,
            dtype,
        })
    }
}

impl View for TchView {
    fn dtype(&self) -> Dtype {
        self.dtype
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        let mut out = vec![0u8; self.data_len()];
        self.tensor.copy_data_u8(&mut out, self.tensor.numel());
        Cow::Owned(out)
    }
    fn data_len(&self) -> usize {
        self.tensor.numel() * self.tensor.kind().elt_size_in_bytes()
    }
}

/// Writes named tensors and metadata to `path` atomically (temporary file, fsync,
/// rename).
pub fn write_tensors(
    path: &Path,
    tensors: Vec<(String, Tensor)>,
    metadata: HashMap<String, String>,
) -> anyhow::Result<()> {
    let views = tensors
        .iter()
        .map(|(n, t)| Ok((n.clone(), TchView::new(t).with_context(|| n.clone())?)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    regseg_core::atomic_file::write_atomic_with(path, |tmp| {
        safetensors::tensor::serialize_to_file(views, &Some(metadata), tmp)
            .map_err(|e| anyhow::anyhow!("{e:?}"))
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// The vocabulary as metadata (words) and an optional tensor (vectors).
pub fn vocab_parts(vocab: &Vocabulary) -> anyhow::Result<(String, Option<Tensor>)> {
    let meta = VocabMeta {
        kind: if vocab.is_learned() {
            "learned"
        } else {
            "vectors"
        }
        .into(),
        dim: Some(vocab.dim()),
        words: vocab.words().to_vec(),
        unknown_row: vocab.unknown_row(),
    };
    let tensor = match vocab.table() {
        Some(t) if !vocab.is_empty() => {
            Some(Tensor::from_slice(t).view([vocab.len() as i64, vocab.dim() as i64]))
        }
        _ => None,
    };
    Ok((serde_json::to_string(&meta)?, tensor))
}

/// The vocabulary back from metadata and the file's tensors.
pub fn vocab_from_parts(
    meta_json: &str,
    st: &SafeTensors,
    dim: usize,
) -> anyhow::Result<Vocabulary> {
    vocab_from_meta(vocab_meta(meta_json, dim)?, st, dim)
}

/// The vocabulary from its parsed metadata and the file's tensors.
fn vocab_from_meta(meta: VocabMeta, st: &SafeTensors, dim: usize) -> anyhow::Result<Vocabulary> {
    match meta.kind.as_str() {
        "learned" => {
            let v = Vocabulary::learned(meta.words.iter().skip(2).cloned(), dim);
            if v.words() != meta.words.as_slice() {
                bail!("a learned vocabulary must start with <pad>, <unk> and have no repeats");
            }
            Ok(v)
        }
        "vectors" => {
            let flat = if meta.words.is_empty() {
                Vec::new()
            } else {
                let t = read_tensor(st, VOCAB_TENSOR)?;
                let want = vec![meta.words.len() as i64, dim as i64];
                if t.size() != want {
                    bail!(
                        "{VOCAB_TENSOR}: expected {want:?} for {} words, found {:?}",
                        meta.words.len(),
                        t.size()
                    );
                }
                Vec::<f32>::try_from(t.to_kind(Kind::Float).flatten(0, -1))?
            };
            Vocabulary::vectors(meta.words, flat, dim)
                .and_then(|v| v.with_unknown_row(meta.unknown_row))
                .map_err(anyhow::Error::msg)
        }
        k => bail!("unknown vocabulary kind {k:?}"),
    }
}

/// Does the vocabulary suit the config's embedding?
pub fn check_vocab(config: &ModelConfig, vocab: &Vocabulary) -> anyhow::Result<()> {
    if vocab.dim() as i64 != config.word_dim {
        bail!(
            "the vocabulary has {}-d vectors, the model takes {}-d words",
            vocab.dim(),
            config.word_dim
        );
    }
    match config.embedding {
        Embedding::Glove if vocab.is_learned() => {
            bail!("a GloVe model needs a vector vocabulary, not a learned word list")
        }
        Embedding::Learned { vocab_size } => {
            if !vocab.is_learned() {
                bail!("a learned-embedding model needs a word list, not vectors");
            }
            if vocab.len() as i64 != vocab_size {
                bail!(
                    "the embedding has {vocab_size} rows, the vocabulary {} words",
                    vocab.len()
                );
            }
        }
        Embedding::Glove => {}
    }
    Ok(())
}

/// Reads a whole safetensors file.
pub fn read_file(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("reading {}", path.display()))
}

impl Model {
    /// Builds a model after checking that the vocabulary suits the config.
    pub fn new(net: Net, vocab: Vocabulary, provenance: Provenance) -> anyhow::Result<Model> {
        check_vocab(net.config(), &vocab)?;
        Ok(Model {
            net,
            vocab,
            provenance,
        })
    }

    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        self.save_as(path, false)
    }

    /// Saves with every f32 tensor stored as fp16 (loaded back as f32): half the size.
    pub fn save_half(&self, path: &Path) -> anyhow::Result<()> {
        self.save_as(path, true)
    }

    fn save_as(&self, path: &Path, half: bool) -> anyhow::Result<()> {
        let mut tensors: Vec<(String, Tensor)> = self
            .net
            .var_store()
            .variables()
            .into_iter()
            .map(|(n, t)| {
                let t = if half && t.kind() == Kind::Float {
                    t.to_kind(Kind::Half)
                } else {
                    t
                };
                (n, t)
            })
            .collect();
        tensors.sort_by(|a, b| a.0.cmp(&b.0));
        let (vocab_meta, vocab_tensor) = vocab_parts(&self.vocab)?;
        if let Some(t) = vocab_tensor {
            tensors.push((VOCAB_TENSOR.to_string(), t));
        }
        let metadata = HashMap::from([
            (KEY_FORMAT.to_string(), FORMAT.to_string()),
            (KEY_VERSION.to_string(), FORMAT_VERSION.to_string()),
            (
                KEY_CONFIG.to_string(),
                serde_json::to_string(self.net.config())?,
            ),
            (KEY_VOCAB.to_string(), vocab_meta),
            (
                KEY_PROVENANCE.to_string(),
                serde_json::to_string(&self.provenance)?,
            ),
        ]);
        write_tensors(path, tensors, metadata)
    }

    /// Loads a model file onto `device`, checking every tensor against the config.
    pub fn load(path: &Path, device: Device) -> anyhow::Result<Model> {
        let bytes = read_file(path)?;
        let Header {
            config,
            provenance,
            vocab,
        } = Header::read(&bytes, path)?;
        let st = parse(&bytes, path)?;
        let vocab = vocab_from_meta(vocab, &st, config.word_dim as usize)
            .with_context(|| format!("{}: vocabulary", path.display()))?;
        let net = Net::new(&config, device, InitMode::Zeros).map_err(anyhow::Error::msg)?;
        let expected = net.var_specs();
        let mismatch = check(&expected, &st, &[VOCAB_TENSOR]);
        if !mismatch.is_empty() {
            bail!(
                "{}: the tensors do not match its {} config: {mismatch}",
                path.display(),
                config.preset
            );
        }
        let names: Vec<&str> = expected.iter().map(|v| v.name.as_str()).collect();
        copy_into(&net, &st, &names)?;
        let mut provenance = provenance;
        if provenance.trained_on.is_none() {
            provenance.trained_on = super::trained_on::known(&bytes);
        }
        Model::new(net, vocab, provenance).with_context(|| path.display().to_string())
    }
}

/// Writes a vocabulary alone (words in the header, vectors as `vocabulary.vectors`): the
/// word table beside an exported TorchScript module, or a GloVe subset.
pub fn save_vocabulary(path: &Path, vocab: &Vocabulary) -> anyhow::Result<()> {
    let (meta, tensor) = vocab_parts(vocab)?;
    let metadata = HashMap::from([
        (KEY_FORMAT.to_string(), "regseg-vocabulary".to_string()),
        (KEY_VERSION.to_string(), FORMAT_VERSION.to_string()),
        (KEY_VOCAB.to_string(), meta),
    ]);
    let tensors = tensor
        .map(|t| vec![(VOCAB_TENSOR.to_string(), t)])
        .unwrap_or_default();
    write_tensors(path, tensors, metadata)
}

/// Reads a vocabulary file written by `save_vocabulary` (or the vocabulary of a model
/// file).
pub fn load_vocabulary(path: &Path, dim: usize) -> anyhow::Result<Vocabulary> {
    let bytes = read_file(path)?;
    let meta = metadata_of(&bytes, path)?;
    let st = parse(&bytes, path)?;
    let v = meta
        .get(KEY_VOCAB)
        .with_context(|| format!("{}: no {KEY_VOCAB} in the header", path.display()))?;
    vocab_from_parts(v, &st, dim).with_context(|| format!("{}: vocabulary", path.display()))
}

/// Does this file look like a regseg model file (safetensors with our header)?
pub fn is_model_file(path: &Path) -> bool {
    use std::io::Read;
    let mut f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(_) => return false,
    };
    let mut n = [0u8; 8];
    if f.read_exact(&mut n).is_err() {
        return false;
    }
    let n = u64::from_le_bytes(n);
    if n > 200_000_000 {
        return false;
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header).is_ok()
        && String::from_utf8_lossy(&header).contains(&format!("\"{KEY_FORMAT}\""))
}
