//! The state dict in a file `torch.save` wrote: the object itself (a bare state dict) or
//! its `state_dict` entry (a checkpoint that also holds the epoch, the optimiser, ...),
//! with the `module.` prefixes of `nn.DataParallel` stripped.

use super::pickle::{Obj, Pickle, Value};
use super::storage::{self, Archive, CopyBudget};
use super::{Format, RawTensor, format_of};

/// The tensors of a state dict, in the file's order, and what was done to find them.
#[derive(Debug)]
pub struct StateDict<'a> {
    pub tensors: Vec<(String, RawTensor<'a>)>,
    /// `torch.save` zip or legacy.
    pub format: Format,
    /// The other entries of a checkpoint whose `state_dict` entry was taken (`epoch`,
    /// `optimizer`, ...): empty for a bare state dict.
    pub checkpoint_keys: Vec<String>,
    /// How many names lost a `module.` prefix.
    pub module_prefixes: usize,
    /// Entries of the state dict that are not tensors: `name (what it is)`.
    pub not_tensors: Vec<String>,
}

/// Reads the state dict of a file `torch.save` wrote.
pub fn state_dict(bytes: &[u8]) -> Result<StateDict<'_>, String> {
    let format = format_of(bytes);
    let archive = match format {
        Format::Zip => storage::zip(bytes)?,
        Format::Legacy => storage::legacy(bytes)?,
        Format::OldTar => {
            return Err(
                "a tar archive (torch < 0.4's format): load it and save it again with a newer \
                 torch"
                    .into(),
            );
        }
        Format::Other => return Err("not a file torch.save wrote (neither zip nor pickle)".into()),
    };
    let Archive { pickle, storages } = archive;
    let top = dict(&pickle, &pickle.root).ok_or_else(|| {
        format!(
            "the file holds {}, not a dict of tensors",
            describe(&pickle, &pickle.root)
        )
    })?;
    let mut checkpoint_keys = Vec::new();
    let mut entries = top;
    if let Some((_, sd)) = top
        .iter()
        .find(|(k, _)| matches!(k, Value::Str(s) if &**s == "state_dict"))
    {
        entries = dict(&pickle, sd).ok_or_else(|| {
            format!(
                "its state_dict entry is {}, not a dict",
                describe(&pickle, sd)
            )
        })?;
        checkpoint_keys = top
            .iter()
            .map(|(k, _)| key_text(k))
            .filter(|k| k != "state_dict")
            .collect();
    }
    let mut budget = CopyBudget(bytes.len());
    let mut tensors = Vec::new();
    let mut not_tensors = Vec::new();
    let mut module_prefixes = 0;
    let mut seen = std::collections::HashSet::new();
    for (k, v) in entries {
        let name = key_text(k);
        let Some(Obj::Tensor(t)) = pickle.obj(v) else {
            not_tensors.push(format!("{name} ({})", describe(&pickle, v)));
            continue;
        };
        let raw = storage::tensor_data(t, &storages, &mut budget)
            .map_err(|e| format!("tensor {name}: {e}"))?;
        let name = match name.strip_prefix("module.") {
            Some(n) => {
                module_prefixes += 1;
                n.to_string()
            }
            None => name,
        };
        if !seen.insert(name.clone()) {
            return Err(format!(
                "tensor {name} appears twice (once with a module. prefix?)"
            ));
        }
        tensors.push((name, raw));
    }
    Ok(StateDict {
        tensors,
        format,
        checkpoint_keys,
        module_prefixes,
        not_tensors,
    })
}

fn dict<'p>(p: &'p Pickle, v: &Value) -> Option<&'p [(Value, Value)]> {
    match p.obj(v) {
        Some(Obj::Dict(d)) => Some(d),
        _ => None,
    }
}

fn key_text(k: &Value) -> String {
    match k {
        Value::Str(s) => s.to_string(),
        Value::Int(i) => i.to_string(),
        other => format!("{other:?}"),
    }
}

/// What a value is, in a few words, for messages.
fn describe(p: &Pickle, v: &Value) -> String {
    match v {
        Value::None => "None".into(),
        Value::Bool(_) => "a bool".into(),
        Value::Int(_) | Value::BigInt(_) => "an int".into(),
        Value::Float(_) => "a float".into(),
        Value::Str(_) => "a string".into(),
        Value::Bytes(_) => "bytes".into(),
        Value::Obj(_) => match p.obj(v) {
            Some(Obj::List(_)) => "a list".into(),
            Some(Obj::Tuple(_)) => "a tuple".into(),
            Some(Obj::Dict(_)) => "a dict".into(),
            Some(Obj::Storage(_)) => "a bare storage".into(),
            Some(Obj::Tensor(_)) => "a tensor".into(),
            Some(Obj::Global { module, name }) => format!("the name {module}.{name}"),
            Some(Obj::Opaque(n)) => format!("a {n} object"),
            None => "nothing".into(),
        },
    }
}
