//! Which model proposes best on a project: the models it can use (the shipped demo model,
//! the `.model` files in its `models/`, the best checkpoints of its training runs), each
//! evaluated on the same samples with `regseg eval`'s numbers, beside what each learned
//! from and how many of those samples it trained on (a fine-tuned model scored on its own
//! training samples flatters itself). The Model tab's comparison and `regseg model
//! compare` show it.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde::Serialize;
use sha2::{Digest, Sha256};

use regseg_core::metrics::EvalReport;
use regseg_text::model_header::{Provenance, describe_trained_on, synthetic_only};

use super::data::DataSample;
use super::eval::{self, EvalOptions};
use super::model_file::Model;
use super::preannotate::shipped_demo_model;
use super::train::BEST_MODEL;

/// At most this many models are compared (the newest runs first): a shared folder may
/// hold any number of files.
pub const MAX_MODELS: usize = 12;

/// Model files larger than this are listed with an error instead of being read (the
/// `rnr` preset's file is about 200 MB).
const MAX_MODEL_BYTES: u64 = 2 << 30;

/// A model the project can use, and where it was found.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Candidate {
    pub path: PathBuf,
    /// "shipped with regseg", "the project's models/", "training run 20261224-101500".
    pub found: String,
}

/// The folder of a project's training runs under the data home's `runs/`:
/// `<runs>/<project name, with anything but [A-Za-z0-9_-] as _>`.
pub fn project_runs(runs: &Path, project_name: &str) -> PathBuf {
    let safe: String = project_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    runs.join(safe)
}

/// The models a project can use: the shipped demo model, the regular `.model` files in
/// `project/models/` (links are skipped: the folder may be shared), then the
/// `best.model` of each run under `runs` (the project's runs folder), newest first; one
/// entry per content (an installed copy of a run's model is the same model), at most
/// [`MAX_MODELS`].
pub fn available(project: &Path, runs: Option<&Path>) -> Vec<Candidate> {
    let mut found = vec![Candidate {
        path: shipped_demo_model(),
        found: "shipped with regseg".into(),
    }];
    let mut own: Vec<PathBuf> = regular_files(&project.join("models"))
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "model"))
        .collect();
    own.sort();
    found.extend(own.into_iter().map(|path| Candidate {
        path,
        found: "the project's models/".into(),
    }));
    if let Some(runs) = runs {
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(runs)
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        dirs.retain(|d| d.symlink_metadata().is_ok_and(|m| m.is_dir()));
        // Run folders are named by their UTC start time: newest first.
        dirs.sort();
        dirs.reverse();
        for dir in dirs {
            let best = dir.join(BEST_MODEL);
            if best.symlink_metadata().is_ok_and(|m| m.is_file()) {
                let name = dir.file_name().unwrap_or_default().to_string_lossy();
                found.push(Candidate {
                    path: best,
                    found: format!("training run {name}"),
                });
            }
        }
    }
    distinct(found)
}

/// The regular files directly in `dir` (none when it is missing).
fn regular_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.symlink_metadata().is_ok_and(|m| m.is_file()))
                .collect()
        })
        .unwrap_or_default()
}

/// One candidate per content, the first found kept (its place named by the later ones
/// too), at most [`MAX_MODELS`].
fn distinct(found: Vec<Candidate>) -> Vec<Candidate> {
    let mut seen: Vec<(String, usize)> = Vec::new();
    let mut out: Vec<Candidate> = Vec::new();
    for c in found {
        let digest = digest_of(&c.path).unwrap_or_else(|| c.path.display().to_string());
        match seen.iter().find(|(d, _)| *d == digest) {
            Some((_, i)) => {
                let first = &mut out[*i];
                first.found = format!("{}; also {}", first.found, c.found);
            }
            None if out.len() < MAX_MODELS => {
                seen.push((digest, out.len()));
                out.push(c);
            }
            None => {}
        }
    }
    out
}

/// The SHA-256 of a file of bounded size, streamed.
fn digest_of(path: &Path) -> Option<String> {
    let meta = path.symlink_metadata().ok()?;
    if !meta.is_file() || meta.len() > MAX_MODEL_BYTES {
        return None;
    }
    let mut f = std::fs::File::open(path).ok()?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h).ok()?;
    Some(hex::encode(h.finalize()))
}

/// One model's row of the comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Compared {
    pub candidate: Candidate,
    /// "demo (Tbm)" and the like; empty when it could not be read.
    pub name: String,
    /// What it learned from, in words (`describe_trained_on`).
    pub trained_on: String,
    /// Whether it learned from synthetic scenes alone (`None`: not known).
    pub synthetic_only: Option<bool>,
    /// How many of the compared samples it trained on (its provenance's training tokens).
    pub trained_on_compared: usize,
    /// How many of them chose its best epoch (its validation tokens): a milder flattery.
    pub validated_on_compared: usize,
    /// `regseg eval`'s report at the model's own threshold; `None` when it failed.
    pub report: Option<EvalReport>,
    pub seconds: f64,
    /// Why it could not be evaluated.
    pub error: Option<String>,
}

/// Evaluates every candidate on `samples` in turn; `progress(model, models, done, total)`
/// after each batch. A model that cannot be read or run gets its error on its row and
/// the others go on; the cancel flag stops the comparison (`eval::Cancelled`).
pub fn compare(
    candidates: &[Candidate],
    samples: &[DataSample],
    device: tch::Device,
    cancel: Arc<AtomicBool>,
    progress: &mut dyn FnMut(usize, usize, usize, usize),
) -> anyhow::Result<Vec<Compared>> {
    let tokens: HashSet<&str> = samples.iter().map(|s| s.token.as_str()).collect();
    let mut rows = Vec::with_capacity(candidates.len());
    for (i, c) in candidates.iter().enumerate() {
        let mut row = Compared {
            candidate: c.clone(),
            name: String::new(),
            trained_on: String::new(),
            synthetic_only: None,
            trained_on_compared: 0,
            validated_on_compared: 0,
            report: None,
            seconds: 0.0,
            error: None,
        };
        let loaded = match c.path.symlink_metadata() {
            Ok(m) if m.len() > MAX_MODEL_BYTES => Err(anyhow::anyhow!(
                "{}: {} bytes, more than a model file holds",
                c.path.display(),
                m.len()
            )),
            _ => Model::load(&c.path, device),
        };
        match loaded {
            Err(e) => row.error = Some(format!("{e:#}")),
            Ok(model) => {
                let config = model.net.config();
                row.name = format!("{} ({:?})", config.preset, config.arch);
                let t = model.provenance.trained_on.as_deref();
                row.trained_on = describe_trained_on(t);
                row.synthetic_only = synthetic_only(t);
                let among = |key: &str| {
                    run_tokens(&model.provenance, key)
                        .iter()
                        .filter(|t| tokens.contains(t.as_str()))
                        .count()
                };
                row.trained_on_compared = among("train_tokens");
                row.validated_on_compared = among("val_tokens");
                let opts = EvalOptions {
                    threshold: config.threshold as f32,
                    cancel: Some(Arc::clone(&cancel)),
                    ..Default::default()
                };
                match eval::evaluate_model(&model, samples, &opts, &mut |d, t| {
                    progress(i, candidates.len(), d, t)
                }) {
                    Ok(r) => {
                        row.seconds = r.seconds;
                        row.report = Some(r.report);
                    }
                    Err(e) if e.is::<eval::Cancelled>() => return Err(e),
                    Err(e) => row.error = Some(format!("{}: {e:#}", c.path.display())),
                }
            }
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The samples a model's training run used, `train_tokens` or `val_tokens` (its best
/// checkpoint's provenance; none for a model not trained by regseg).
fn run_tokens(p: &Provenance, key: &str) -> Vec<String> {
    p.training
        .as_ref()
        .and_then(|t| t.get(key))
        .and_then(|t| t.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// The row with the highest PGM (the first of equals), if any was evaluated.
pub fn best(rows: &[Compared]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in rows.iter().enumerate() {
        if let Some(p) = r.report.as_ref().and_then(|r| r.overall.pgm)
            && best.is_none_or(|(_, b)| p > b)
        {
            best = Some((i, p));
        }
    }
    best.map(|(i, _)| i)
}

/// The IoU (%) at the report's first threshold (the model's own).
pub fn iou(scores: &regseg_core::metrics::GroupScores) -> Option<f64> {
    scores.iou.first().and_then(|s| s.percent)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_folders_are_named_safely() {
        let r = project_runs(Path::new("/runs"), "../a b/ü");
        assert_eq!(r, Path::new("/runs/___a_b__"));
    }

    #[test]
    fn the_same_model_twice_is_one_row_naming_both_places() {
        let dir = tempfile::tempdir().unwrap();
        let models = dir.path().join("models");
        std::fs::create_dir_all(&models).unwrap();
        std::fs::write(models.join("a.model"), b"one").unwrap();
        std::fs::write(models.join("b.model"), b"one").unwrap();
        std::fs::write(models.join("c.model"), b"two").unwrap();
        std::fs::write(models.join("notes.txt"), b"three").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink("/etc/passwd", models.join("d.model")).unwrap();
        let runs = dir.path().join("runs");
        for (run, bytes) in [("20260101-000000", b"two"), ("20260202-000000", b"new")] {
            std::fs::create_dir_all(runs.join(run)).unwrap();
            std::fs::write(runs.join(run).join(BEST_MODEL), bytes).unwrap();
        }
        let c = available(dir.path(), Some(&runs));
        let names: Vec<String> = c
            .iter()
            .map(|c| c.path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            ["demo.model", "a.model", "c.model", "best.model"],
            "{c:?}"
        );
        assert_eq!(
            c[1].found,
            "the project's models/; also the project's models/"
        );
        assert_eq!(
            c[2].found,
            "the project's models/; also training run 20260101-000000"
        );
        assert_eq!(c[3].found, "training run 20260202-000000");
    }

    #[test]
    fn a_runs_samples_are_read_from_its_provenance() {
        let mut p = Provenance::now("train", vec![]);
        assert!(run_tokens(&p, "train_tokens").is_empty());
        p.training = Some(serde_json::json!({
            "train_tokens": ["a", "b"],
            "val_tokens": ["c"],
        }));
        assert_eq!(run_tokens(&p, "train_tokens"), ["a", "b"]);
        assert_eq!(run_tokens(&p, "val_tokens"), ["c"]);
    }

    #[test]
    fn at_most_max_models_are_listed() {
        let dir = tempfile::tempdir().unwrap();
        let models = dir.path().join("models");
        std::fs::create_dir_all(&models).unwrap();
        for i in 0..30 {
            std::fs::write(models.join(format!("{i:02}.model")), format!("{i}")).unwrap();
        }
        assert_eq!(available(dir.path(), None).len(), MAX_MODELS);
    }
}
