//! `regseg model import-reference`: the reference implementation's weights, two state
//! dicts (the backbone's and the rest: text encoder, level convs, transformer, fusion,
//! head) with exactly the names and shapes of
//! `tests/data/reference/rnr_{backbone,tbm}_state_dict.tsv`, become one model file. Each
//! is a file as the authors published it (`torch.save`, zip or legacy, in the layouts of
//! [`super::reference_files`]) or safetensors.
//!
//! Every name and shape is checked: a missing tensor, a wrong shape or dtype, and (unless
//! allowed) an unexpected tensor refuse the import, naming the tensors. Float tensors in
//! f16/bf16/f64 are converted to f32, i32 counters to i64.

use std::collections::HashSet;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use tch::Device;

use super::layers::InitMode;
use super::model_file::{self, Model, Provenance};
use super::net::{Net, VarSpec, is_backbone_name};
use super::reference_files::{self, Role};
use regseg_text::config::{Embedding, ModelConfig};
use regseg_text::vocab::Vocabulary;

pub struct ImportOptions {
    /// The architecture the files belong to (the `rnr` preset by default).
    pub config: ModelConfig,
    /// Ignore (and report) tensors the network does not have, instead of refusing.
    pub allow_unexpected: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            config: ModelConfig::rnr(),
            allow_unexpected: false,
        }
    }
}

/// What an import did.
pub struct ImportReport {
    pub backbone_tensors: usize,
    pub head_tensors: usize,
    /// Tensors ignored: by the layout rules (a DeepLab checkpoint's ASPP and decoder) and
    /// under `allow_unexpected`.
    pub ignored: Vec<String>,
    /// Per file (its path): what it was and which of its entries were taken.
    pub notes: Vec<(String, Vec<String>)>,
}

/// Reads word vectors: a regseg vocabulary file (safetensors, as `model export` or a
/// GloVe cache writes it) or the GloVe text format (streamed; only the words in `keep`
/// are kept when given, and that subset is cached in [`glove_cache_dir`]).
pub fn load_word_vectors(
    path: &Path,
    dim: usize,
    keep: Option<&HashSet<String>>,
) -> anyhow::Result<Vocabulary> {
    load_word_vectors_cached_in(&glove_cache_dir()?, path, dim, keep)
}

/// The GloVe subset cache: `<data home>/glove-cache/`.
pub fn glove_cache_dir() -> anyhow::Result<PathBuf> {
    Ok(regseg_core::data_home::data_home()?.join("glove-cache"))
}

/// [`load_word_vectors`] with the subset cached in `cache_dir`.
pub fn load_word_vectors_cached_in(
    cache_dir: &Path,
    path: &Path,
    dim: usize,
    keep: Option<&HashSet<String>>,
) -> anyhow::Result<Vocabulary> {
    if model_file::is_model_file(path) || is_regseg_vocabulary(path) {
        let v = model_file::load_vocabulary(path, dim)?;
        if v.is_learned() {
            bail!("{}: holds a learned word list, not vectors", path.display());
        }
        return Ok(v);
    }
    // GloVe 840B is 5.6 GB: stream it once per vocabulary, then read the cached subset.
    let cache = keep.and_then(|k| glove_cache_path(cache_dir, path, dim, k));
    if let Some(c) = &cache
        && c.exists()
        && let Ok(v) = model_file::load_vocabulary(c, dim)
    {
        return Ok(v);
    }
    let f = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let v = Vocabulary::read_glove_text(BufReader::with_capacity(1 << 20, f), dim, keep)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if let Some(c) = &cache {
        // A cache that cannot be written costs the next run a re-read, nothing more.
        let written = c
            .parent()
            .map(std::fs::create_dir_all)
            .transpose()
            .map_err(anyhow::Error::from)
            .and_then(|_| model_file::save_vocabulary(c, &v));
        if let Err(e) = written {
            eprintln!("warning: GloVe subset not cached in {}: {e:#}", c.display());
        }
    }
    Ok(v)
}

/// Where in `cache_dir` the subset of `glove` for `vocab` is cached: named by the GloVe
/// file's path, size and modification time and the vocabulary (sorted), so a changed file
/// or vocabulary is read afresh.
pub fn glove_cache_path(
    cache_dir: &Path,
    glove: &Path,
    dim: usize,
    vocab: &HashSet<String>,
) -> Option<PathBuf> {
    use sha2::{Digest, Sha256};
    let meta = std::fs::metadata(glove).ok()?;
    let modified = meta
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_nanos();
    let mut words: Vec<&String> = vocab.iter().collect();
    words.sort();
    let mut h = Sha256::new();
    h.update(
        std::fs::canonicalize(glove)
            .ok()?
            .to_string_lossy()
            .as_bytes(),
    );
    h.update(format!("\0{}\0{modified}\0{dim}", meta.len()).as_bytes());
    for w in words {
        h.update(b"\0");
        h.update(w.as_bytes());
    }
    let key = hex::encode(&h.finalize()[..16]);
    Some(cache_dir.join(format!("{key}.safetensors")))
}

fn is_regseg_vocabulary(path: &Path) -> bool {
    use std::io::Read;
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let mut head = [0u8; 4096];
    let n = f.read(&mut head).unwrap_or(0);
    n > 8 && String::from_utf8_lossy(&head[8..n]).contains("regseg.vocabulary")
}

/// Reads one word a line (blank lines and duplicates ignored).
pub fn read_word_list(path: &Path) -> anyhow::Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut seen = HashSet::new();
    Ok(text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .filter(|l| !l.trim().is_empty() && seen.insert(l.to_string()))
        .map(str::to_string)
        .collect())
}

/// Reads a file and compares its tensors with `expected`; the problems, if any, as one
/// line naming the file and the tensors. Returns the tensors as safetensors bytes.
fn read_checked(
    path: &Path,
    role: Role,
    expected: &[VarSpec],
    allow_unexpected: bool,
    report: &mut ImportReport,
) -> anyhow::Result<Result<Vec<u8>, String>> {
    let file = reference_files::read(path, role)?;
    report.ignored.extend(file.ignored);
    report.notes.push((path.display().to_string(), file.notes));
    let st = model_file::parse(&file.safetensors, path)?;
    let mut m = model_file::check(expected, &st, &[]);
    if allow_unexpected {
        report.ignored.append(&mut m.unexpected);
    }
    if !m.is_empty() {
        let role = match role {
            Role::Backbone => "backbone",
            Role::Head => "head",
        };
        return Ok(Err(format!(
            "{} ({role}) does not match the reference names and shapes: {m}",
            path.display()
        )));
    }
    Ok(Ok(file.safetensors))
}

/// Imports the two reference files into a model (on `device`).
pub fn import_reference(
    backbone: &Path,
    head: &Path,
    vocab: Vocabulary,
    opts: &ImportOptions,
    device: Device,
) -> anyhow::Result<(Model, ImportReport)> {
    let net = Net::new(&opts.config, device, InitMode::Zeros).map_err(anyhow::Error::msg)?;
    if matches!(opts.config.embedding, Embedding::Learned { .. }) {
        bail!("the reference uses GloVe vectors; import into a GloVe config");
    }
    let (bb, rest): (Vec<VarSpec>, Vec<VarSpec>) = net
        .var_specs()
        .into_iter()
        .partition(|v| is_backbone_name(&v.name));
    // Both files are checked before anything is copied, so one run reports every problem.
    let mut report = ImportReport {
        backbone_tensors: bb.len(),
        head_tensors: rest.len(),
        ignored: Vec::new(),
        notes: Vec::new(),
    };
    let files = [(backbone, Role::Backbone, &bb), (head, Role::Head, &rest)];
    let mut checked = Vec::new();
    let mut problems = Vec::new();
    for (path, role, expected) in files {
        match read_checked(path, role, expected, opts.allow_unexpected, &mut report)? {
            Ok(bytes) => checked.push((path, expected, bytes)),
            Err(p) => problems.push(p),
        }
    }
    if !problems.is_empty() {
        bail!("{}", problems.join("\n"));
    }
    for (path, expected, bytes) in checked {
        let st = model_file::parse(&bytes, path)?;
        let names: Vec<&str> = expected.iter().map(|v| v.name.as_str()).collect();
        model_file::copy_into(&net, &st, &names).with_context(|| path.display().to_string())?;
    }
    let provenance = Provenance::now(
        "import-reference",
        vec![
            format!("backbone: {}", backbone.display()),
            format!("head: {}", head.display()),
            format!("vocabulary: {} words", vocab.len()),
        ],
    );
    let mut provenance = provenance;
    provenance.trained_on = Some(vec![regseg_text::model_header::rnr_release()]);
    let model = Model::new(net, vocab, provenance)?;
    Ok((model, report))
}

/// Loads backbone weights (e.g. an ImageNet ResNet as torchvision publishes it, or
/// converted to safetensors, with torchvision names) into a network; tensors outside the
/// backbone (`fc.*`) are ignored.
pub fn load_backbone_weights(net: &Net, path: &Path) -> anyhow::Result<usize> {
    let bb: Vec<VarSpec> = net
        .var_specs()
        .into_iter()
        .filter(|v| is_backbone_name(&v.name))
        .collect();
    let mut report = ImportReport {
        backbone_tensors: bb.len(),
        head_tensors: 0,
        ignored: Vec::new(),
        notes: Vec::new(),
    };
    let bytes =
        read_checked(path, Role::Backbone, &bb, true, &mut report)?.map_err(anyhow::Error::msg)?;
    let st = model_file::parse(&bytes, path)?;
    let names: Vec<&str> = bb.iter().map(|v| v.name.as_str()).collect();
    model_file::copy_into(net, &st, &names)?;
    Ok(names.len())
}
