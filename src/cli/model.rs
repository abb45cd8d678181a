//! `regseg model`: inspect, create, import and export RNR models.
//!
//! - `info (--preset P | --model FILE) [--json]`: parameter counts per module (trainable,
//!   frozen, BatchNorm buffers), the config, vocabulary and provenance.
//! - `new --preset demo --out MODEL [--seed S]`: a randomly initialised model file.
//! - `import-reference --backbone FILE --head FILE [--glove FILE [--vocab-from PROJECT]]
//!   --out MODEL`: the reference implementation's files (as `torch.save` wrote them, or
//!   safetensors) -> one model file.
//! - `export-torchscript --model FILE --out MODEL.pt`: a traced module + JSON + vocabulary.
//! - `half --model FILE --out FILE`: fp16 storage.
//! - `compare --project P [--split S] [--runs DIR] [--json]`: `model_compare`.

use std::collections::HashSet;
use std::path::PathBuf;

use anyhow::{Context, bail};
use serde::Serialize;

use regseg_model::import_reference::{self, ImportOptions};
use regseg_model::layers::InitMode;
use regseg_model::model_file::{Model, Provenance};
use regseg_model::net::{ModuleCount, Net};
use regseg_model::torchscript::{self, Output};
use regseg_text::config::{Arch, BackboneKind, Embedding, ModelConfig};
use regseg_text::vocab::Vocabulary;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: ModelCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum ModelCommand {
    /// Parameter counts per module (trainable, frozen) and what a model file holds.
    Info(InfoArgs),
    /// Write a randomly initialised model file (a test fixture or a training start).
    New(NewArgs),
    /// The reference's state dicts (backbone + head; torch.save files or safetensors) -> one
    /// model file.
    ImportReference(ImportArgs),
    /// Trace a model file into TorchScript (+ a JSON and a vocabulary file beside it).
    ExportTorchscript(ExportArgs),
    /// Store a model file's float tensors in fp16 (half the size; it loads as f32, so
    /// evaluate the half file, not the original).
    Half(HalfArgs),
    /// Every model the project can use on the same accepted samples: PGM and IoU overall
    /// and per action category.
    Compare(super::model_compare::CompareArgs),
}

#[derive(clap::Args, Debug)]
pub struct HalfArgs {
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A preset: rnr, rnr-baseline or demo.
    #[arg(long, conflicts_with = "model", required_unless_present = "model")]
    pub preset: Option<String>,
    /// A model file.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args, Debug)]
pub struct NewArgs {
    #[arg(long, default_value = "demo")]
    pub preset: String,
    #[arg(long)]
    pub out: PathBuf,
    /// Seed for libtorch's generator (the same seed gives the same weights).
    #[arg(long, default_value_t = 0)]
    pub seed: i64,
    /// Override the preset's fusion.
    #[arg(long)]
    pub arch: Option<Arch>,
    /// Override the preset's backbone.
    #[arg(long)]
    pub backbone: Option<BackboneKind>,
    /// Override C.
    #[arg(long)]
    pub channels: Option<i64>,
    /// Word vectors: GloVe text or a regseg vocabulary file (GloVe embedding).
    #[arg(long, conflicts_with = "vocab")]
    pub glove: Option<PathBuf>,
    /// One word a line: a learned embedding over these words (plus <pad>, <unk>). With
    /// --glove: keep only these words of the GloVe file.
    #[arg(long)]
    pub vocab: Option<PathBuf>,
    /// Backbone weights (safetensors with torchvision names, e.g. an ImageNet ResNet);
    /// tensors outside the backbone are ignored.
    #[arg(long)]
    pub backbone_weights: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// The backbone's state dict (conv1.*, bn1.*, layer1..4.*): a torch.save file (zip or
    /// legacy; a whole DeepLab checkpoint such as deeplab-resnet.pth.tar gives its
    /// backbone.* tensors) or safetensors.
    #[arg(long)]
    pub backbone: PathBuf,
    /// Everything else (text_encoder.*, conv_3x3.*, transformer_encoder.*, conv_fuse.*,
    /// aspp_decoder.*, conv_upsample.*): the joint model's .pth (bare or under
    /// state_dict, module. prefixes stripped) or safetensors.
    #[arg(long)]
    pub head: PathBuf,
    /// GloVe vectors (text format, streamed, or a regseg vocabulary file).
    #[arg(long)]
    pub glove: Option<PathBuf>,
    /// One word a line: keep only these words of --glove.
    #[arg(long, requires = "glove", conflicts_with = "vocab_from")]
    pub vocab: Option<PathBuf>,
    /// Keep only the words of this project's commands (every token, as the model splits
    /// them) of --glove.
    #[arg(long, requires = "glove")]
    pub vocab_from: Option<PathBuf>,
    /// The architecture the files were trained as.
    #[arg(long, default_value = "rnr")]
    pub preset: String,
    /// Ignore tensors the model does not have (listed), instead of refusing.
    #[arg(long)]
    pub allow_unexpected: bool,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    #[arg(long)]
    pub model: PathBuf,
    /// The TorchScript file to write (the JSON and vocabulary go beside it).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value = "probabilities")]
    pub output: Output,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    match &a.command {
        ModelCommand::Info(a) => info(a),
        ModelCommand::New(a) => new(a),
        ModelCommand::ImportReference(a) => import(a),
        ModelCommand::ExportTorchscript(a) => export(a),
        ModelCommand::Half(a) => half(a),
        ModelCommand::Compare(a) => super::model_compare::run(a),
    }
}

fn half(a: &HalfArgs) -> anyhow::Result<()> {
    let model = Model::load(&a.model, tch::Device::Cpu)?;
    model.save_half(&a.out)?;
    let size = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    outln!(
        "wrote {} ({:.1} MB; {} was {:.1} MB)",
        a.out.display(),
        size(&a.out) as f64 / 1e6,
        a.model.display(),
        size(&a.model) as f64 / 1e6
    )?;
    Ok(())
}

fn preset(name: &str) -> anyhow::Result<ModelConfig> {
    ModelConfig::preset(name).with_context(|| {
        format!(
            "unknown preset {name:?}; one of {}",
            ModelConfig::PRESETS.join(", ")
        )
    })
}

fn device() -> anyhow::Result<tch::Device> {
    regseg_model::device::choose().map_err(anyhow::Error::msg)
}

#[derive(Serialize)]
struct InfoJson<'a> {
    config: &'a ModelConfig,
    modules: Vec<ModuleCount>,
    trainable: i64,
    frozen: i64,
    buffers: i64,
    tensors: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    vocabulary: Option<VocabInfo>,
    #[serde(skip_serializing_if = "Option::is_none")]
    provenance: Option<&'a Provenance>,
}

#[derive(Serialize)]
struct VocabInfo {
    kind: &'static str,
    words: usize,
    dim: usize,
}

fn thousands(n: i64) -> String {
    let s = n.abs().to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    if n < 0 { format!("-{out}") } else { out }
}

fn info(a: &InfoArgs) -> anyhow::Result<()> {
    let model;
    let net_only;
    let (net, vocab, provenance) = match (&a.preset, &a.model) {
        (Some(p), _) => {
            let c = preset(p)?;
            net_only =
                Net::new(&c, tch::Device::Cpu, InitMode::Zeros).map_err(anyhow::Error::msg)?;
            (&net_only, None, None)
        }
        (None, Some(path)) => {
            model = Model::load(path, tch::Device::Cpu)?;
            (&model.net, Some(&model.vocab), Some(&model.provenance))
        }
        (None, None) => bail!("give --preset or --model"),
    };
    let modules = net.parameter_summary();
    let trainable: i64 = modules.iter().map(|m| m.trainable).sum();
    let frozen: i64 = modules.iter().map(|m| m.frozen).sum();
    let buffers: i64 = modules.iter().map(|m| m.buffers).sum();
    let vocab_info = vocab.map(|v| VocabInfo {
        kind: if v.is_learned() { "learned" } else { "vectors" },
        words: v.len(),
        dim: v.dim(),
    });
    if a.json {
        let j = InfoJson {
            config: net.config(),
            modules,
            trainable,
            frozen,
            buffers,
            tensors: net.var_specs().len(),
            vocabulary: vocab_info,
            provenance,
        };
        outln!("{}", serde_json::to_string_pretty(&j)?)?;
        return Ok(());
    }
    let c = net.config();
    outln!(
        "{} preset: {:?} fusion, {:?} backbone (frozen), C = {}, {} x {} input, T = {}",
        c.preset,
        c.arch,
        c.backbone,
        c.channels,
        c.preprocessing.image_size,
        c.preprocessing.image_size,
        c.preprocessing.max_words
    )?;
    outln!(
        "{:<22} {:>14} {:>14} {:>10}",
        "module",
        "trainable",
        "frozen",
        "buffers"
    )?;
    for m in &modules {
        outln!(
            "{:<22} {:>14} {:>14} {:>10}",
            m.module,
            thousands(m.trainable),
            thousands(m.frozen),
            thousands(m.buffers)
        )?;
    }
    outln!(
        "{:<22} {:>14} {:>14} {:>10}",
        "total",
        thousands(trainable),
        thousands(frozen),
        thousands(buffers)
    )?;
    outln!("trainable parameters: {}", thousands(trainable))?;
    outln!("frozen parameters: {}", thousands(frozen))?;
    if let Some(v) = vocab_info {
        outln!("vocabulary: {} {} words ({}-d)", v.words, v.kind, v.dim)?;
    }
    if let Some(p) = provenance {
        outln!(
            "provenance: {} by {} at {}",
            p.source,
            p.created_by,
            p.created_at
        )?;
        for d in &p.details {
            outln!("  {d}")?;
        }
        outln!(
            "trained on: {}",
            regseg_text::model_header::describe_trained_on(p.trained_on.as_deref())
        )?;
    }
    Ok(())
}

fn new(a: &NewArgs) -> anyhow::Result<()> {
    let mut c = preset(&a.preset)?;
    if let Some(arch) = a.arch {
        c.arch = arch;
    }
    if let Some(b) = a.backbone {
        c.backbone = b;
    }
    if let Some(ch) = a.channels {
        c.channels = ch;
    }
    let dim = c.word_dim as usize;
    let words = a
        .vocab
        .as_deref()
        .map(import_reference::read_word_list)
        .transpose()?;
    let vocab = match (&a.glove, words) {
        (Some(g), words) => {
            let keep: Option<HashSet<String>> = words.map(|w| w.into_iter().collect());
            c.embedding = Embedding::Glove;
            import_reference::load_word_vectors(g, dim, keep.as_ref())?
        }
        (None, Some(words)) => {
            let v = Vocabulary::learned(words, dim);
            c.embedding = Embedding::Learned {
                vocab_size: v.len() as i64,
            };
            v
        }
        (None, None) => match c.embedding {
            Embedding::Glove => Vocabulary::empty(dim),
            Embedding::Learned { .. } => {
                let v = Vocabulary::learned(Vec::new(), dim);
                c.embedding = Embedding::Learned {
                    vocab_size: v.len() as i64,
                };
                v
            }
        },
    };
    tch::manual_seed(a.seed);
    let net = Net::new(&c, tch::Device::Cpu, InitMode::Random).map_err(anyhow::Error::msg)?;
    let mut details = vec![format!("preset {}, seed {}", a.preset, a.seed)];
    if let Some(w) = &a.backbone_weights {
        let n = import_reference::load_backbone_weights(&net, w)?;
        details.push(format!("backbone weights: {} ({n} tensors)", w.display()));
    }
    if let Some(g) = &a.glove {
        details.push(format!("word vectors: {}", g.display()));
    }
    let mut provenance = Provenance::now("new", details);
    provenance.trained_on = Some(Vec::new());
    let model = Model::new(net, vocab, provenance)?;
    model.save(&a.out)?;
    let (t, f) = model.net.parameter_totals();
    outln!(
        "wrote {} ({} preset, {:?}, {} trainable + {} frozen parameters, {} words)",
        a.out.display(),
        c.preset,
        c.arch,
        thousands(t),
        thousands(f),
        model.vocab.len()
    )?;
    Ok(())
}

fn import(a: &ImportArgs) -> anyhow::Result<()> {
    let config = preset(&a.preset)?;
    let dim = config.word_dim as usize;
    let vocab = match &a.glove {
        Some(g) => {
            let mut keep: Option<HashSet<String>> = a
                .vocab
                .as_deref()
                .map(import_reference::read_word_list)
                .transpose()?
                .map(|w| w.into_iter().collect());
            if let Some(p) = &a.vocab_from {
                let project = regseg_core::project::Project::open(p)
                    .with_context(|| format!("opening the project {}", p.display()))?;
                let pre = &config.preprocessing;
                keep = Some(
                    project
                        .samples()
                        .iter()
                        .flat_map(|s| {
                            regseg_text::vocab::tokenize(&s.command, pre.tokenizer, pre.lowercase)
                        })
                        .collect(),
                );
            }
            import_reference::load_word_vectors(g, dim, keep.as_ref())?
        }
        None => {
            eprintln!(
                "regseg: warning: no --glove: every word will be the zero vector until a \
                 vocabulary is added"
            );
            Vocabulary::empty(dim)
        }
    };
    let opts = ImportOptions {
        config,
        allow_unexpected: a.allow_unexpected,
    };
    let (model, report) =
        import_reference::import_reference(&a.backbone, &a.head, vocab, &opts, tch::Device::Cpu)?;
    model.save(&a.out)?;
    for (file, notes) in &report.notes {
        outln!("{file}: {}", notes.join("; "))?;
    }
    for n in &report.ignored {
        eprintln!("regseg: ignored tensor {n}");
    }
    outln!(
        "wrote {}: {} backbone + {} head tensors, {} words; nothing missing or unexpected{}",
        a.out.display(),
        report.backbone_tensors,
        report.head_tensors,
        model.vocab.len(),
        if report.ignored.is_empty() {
            String::new()
        } else {
            format!(" ({} ignored)", report.ignored.len())
        }
    )?;
    Ok(())
}

fn export(a: &ExportArgs) -> anyhow::Result<()> {
    let mut model = Model::load(&a.model, device()?)?;
    torchscript::export(&mut model, &a.out, a.output)?;
    outln!(
        "wrote {} and {}",
        a.out.display(),
        torchscript::sidecar_path(&a.out).display()
    )?;
    Ok(())
}
