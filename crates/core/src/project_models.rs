//! The model files a project carries (`models/`), and which one pre-annotates: the
//! project setting (an event, `Settings::preannotation_model`), else
//! `models/preannotate.model`, else none (the app then uses the shipped demo model).
//!
//! An installed model is named by its content (`models/preannotate-<12 hex>.model`), so
//! two maintainers installing different models never overwrite each other's file.

use std::io;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::atomic_file::write_atomic;
use super::confine;
use super::project::{ModelSetting, Settings};

/// The project's own default model file, used when no setting names one.
pub const DEFAULT_MODEL: &str = "models/preannotate.model";

/// A model to pre-annotate with, and the digest its bytes must have (when a setting
/// names it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelChoice {
    pub path: PathBuf,
    pub sha256: Option<String>,
    /// Where the choice came from, for messages ("the project setting", ...).
    pub origin: &'static str,
}

/// The project's pre-annotation model, if it names or holds one.
pub fn choose(root: &Path, settings: &Settings) -> Option<ModelChoice> {
    if let Some(m) = &settings.preannotation_model {
        // A setting is followed even when its file is missing: the error names it.
        let path = confine::join_confined(root, &m.path).unwrap_or_else(|_| root.join(&m.path));
        return Some(ModelChoice {
            path,
            sha256: Some(m.sha256.clone()),
            origin: "the project setting",
        });
    }
    let own = root.join(DEFAULT_MODEL);
    own.is_file().then_some(ModelChoice {
        path: own,
        sha256: None,
        origin: DEFAULT_MODEL,
    })
}

/// Copies `source` into the project's `models/` under its content name and returns the
/// setting that names it. A file already there with the same content is kept.
pub fn install(root: &Path, source: &Path) -> io::Result<ModelSetting> {
    let bytes = confine::read_regular(source).map_err(|e| {
        io::Error::new(
            e.kind(),
            format!("{}: cannot read the model: {e}", source.display()),
        )
    })?;
    let sha256 = hex::encode(Sha256::digest(&bytes));
    let rel = format!("models/preannotate-{}.model", &sha256[..12]);
    let dest = root.join(&rel);
    let same = confine::read_regular(&dest)
        .map(|b| hex::encode(Sha256::digest(&b)) == sha256)
        .unwrap_or(false);
    if !same {
        std::fs::create_dir_all(root.join("models"))?;
        write_atomic(&dest, &bytes).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("{}: cannot write the model: {e}", dest.display()),
            )
        })?;
    }
    Ok(ModelSetting { path: rel, sha256 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn install_names_by_content_and_choose_follows_the_setting() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let src = root.join("best.model");
        std::fs::write(&src, b"model bytes").unwrap();
        let mut settings = Settings::default();
        assert_eq!(choose(root, &settings), None);
        std::fs::create_dir_all(root.join("models")).unwrap();
        std::fs::write(root.join(DEFAULT_MODEL), b"own").unwrap();
        assert_eq!(
            choose(root, &settings).unwrap().path,
            root.join(DEFAULT_MODEL)
        );

        let m = install(root, &src).unwrap();
        m.check().unwrap();
        assert!(m.path.starts_with("models/preannotate-") && m.path.ends_with(".model"));
        assert_eq!(std::fs::read(root.join(&m.path)).unwrap(), b"model bytes");
        assert_eq!(
            install(root, &src).unwrap(),
            m,
            "installing again changes nothing"
        );
        settings.preannotation_model = Some(m.clone());
        let c = choose(root, &settings).unwrap();
        assert_eq!(c.path, root.join(&m.path));
        assert_eq!(c.sha256.as_deref(), Some(m.sha256.as_str()));

        let err = install(root, &root.join("missing.model")).unwrap_err();
        assert!(err.to_string().contains("missing.model"), "{err}");
        let bad = ModelSetting {
            path: "../elsewhere.model".into(),
            sha256: m.sha256.clone(),
        };
        assert!(bad.check().is_err());
    }
}
