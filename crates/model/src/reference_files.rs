//! The authors' weight files as `import-reference` takes them: safetensors, or what
//! `torch.save` wrote (zip or legacy, read by `regseg_text::torch_file` without Python),
//! as one safetensors state dict in memory, so every name and shape is then checked by the
//! one rule of [`super::model_file::check`].
//!
//! The layouts (docs/model.md, "The authors' files"): a bare state dict or a checkpoint's
//! `state_dict` entry; `module.` prefixes (`nn.DataParallel`) stripped; and for the
//! backbone, a whole DeepLab checkpoint (`deeplab-resnet.pth.tar`), whose `backbone.*`
//! tensors are the backbone and whose ASPP and decoder tensors are ignored and reported.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use regseg_text::torch_file::{self, Format};
use safetensors::tensor::TensorView;

/// A file's tensors as safetensors bytes, and what was done to get them.
pub struct StateDictFile {
    /// A safetensors file's bytes (the file itself, or the torch file's tensors).
    pub safetensors: Vec<u8>,
    /// What the file was and which of its entries were taken, for the report.
    pub notes: Vec<String>,
    /// Tensors left out by the layout rules (a DeepLab checkpoint's ASPP and decoder).
    pub ignored: Vec<String>,
}

/// Which part of the network a file holds.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Backbone,
    Head,
}

const DEEPLAB_BACKBONE: &str = "backbone.";

/// Reads `path` as the state dict of `role`.
pub fn read(path: &Path, role: Role) -> anyhow::Result<StateDictFile> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if !torch_file::is_torch_file(&bytes) {
        return Ok(StateDictFile {
            safetensors: bytes,
            notes: vec!["safetensors".into()],
            ignored: vec![],
        });
    }
    let sd =
        torch_file::state_dict(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut notes = vec![match sd.format {
        Format::Zip => "torch.save (zip)".to_string(),
        _ => "torch.save (legacy)".to_string(),
    }];
    if !sd.checkpoint_keys.is_empty() {
        notes.push(format!(
            "its state_dict entry (also in the file: {})",
            sd.checkpoint_keys.join(", ")
        ));
    }
    if sd.module_prefixes > 0 {
        notes.push(format!("{} module. prefixes stripped", sd.module_prefixes));
    }
    if !sd.not_tensors.is_empty() {
        notes.push(format!(
            "not tensors, skipped: {}",
            sd.not_tensors.join(", ")
        ));
    }
    let whole_deeplab = role == Role::Backbone
        && sd
            .tensors
            .iter()
            .any(|(n, _)| n.starts_with(DEEPLAB_BACKBONE));
    let mut ignored = Vec::new();
    let mut taken = Vec::new();
    for (name, t) in &sd.tensors {
        let name = if whole_deeplab {
            match name.strip_prefix(DEEPLAB_BACKBONE) {
                Some(n) => n,
                None => {
                    ignored.push(name.clone());
                    continue;
                }
            }
        } else {
            name.as_str()
        };
        let view = TensorView::new(t.dtype, t.shape.clone(), &t.data)
            .map_err(|e| anyhow::anyhow!("{}: tensor {name}: {e:?}", path.display()))?;
        taken.push((name.to_string(), view));
    }
    if whole_deeplab {
        notes.push(format!(
            "a whole DeepLab checkpoint: its {} backbone.* tensors taken, {} others ignored{}",
            taken.len(),
            ignored.len(),
            by_module(&ignored)
        ));
    }
    let safetensors = safetensors::tensor::serialize(taken, &None)
        .map_err(|e| anyhow::anyhow!("{}: {e:?}", path.display()))?;
    Ok(StateDictFile {
        safetensors,
        notes,
        ignored,
    })
}

/// ` (aspp.* 30, decoder.* 10)`: the ignored tensors counted by their first name part.
fn by_module(names: &[String]) -> String {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for n in names {
        *counts.entry(n.split('.').next().unwrap_or("")).or_default() += 1;
    }
    if counts.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = counts.iter().map(|(m, c)| format!("{m}.* {c}")).collect();
    format!(" ({})", parts.join(", "))
}
