//! The TorchScript modules this machine's user said yes to, by content: one file
//! `<data home>/trusted-code/<sha256>` per module (holding where it was first loaded from,
//! for the user's eyes). A module runs code, and the folder it comes from (a project's
//! `models/` included) may be shared and hostile, so a yes is asked once per content and
//! remembered here, never in a project.

use std::io;
use std::path::{Path, PathBuf};

use regseg_core::atomic_file::write_atomic;
use regseg_core::data_home::{DataHomeError, data_home};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TrustedCode {
    dir: PathBuf,
}

impl TrustedCode {
    /// `<data home>/trusted-code`.
    pub fn in_data_home() -> Result<TrustedCode, DataHomeError> {
        Ok(TrustedCode::at(data_home()?.join("trusted-code")))
    }

    pub fn at(dir: impl Into<PathBuf>) -> TrustedCode {
        TrustedCode { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The record of `sha256` (lower-case hex; anything else has none).
    fn record(&self, sha256: &str) -> Option<PathBuf> {
        let hex = sha256.len() == 64
            && sha256
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        hex.then(|| self.dir.join(sha256))
    }

    /// Whether the user said yes to the module with this content before.
    pub fn contains(&self, sha256: &str) -> bool {
        self.record(sha256)
            .and_then(|p| std::fs::symlink_metadata(p).ok())
            .is_some_and(|m| m.is_file())
    }

    /// Remembers the user's yes to the module with this content, first seen at `path`.
    pub fn remember(&self, sha256: &str, path: &Path) -> io::Result<()> {
        let record = self
            .record(sha256)
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a SHA-256 in hex"))?;
        std::fs::create_dir_all(&self.dir)?;
        write_atomic(&record, format!("{}\n", path.display()).as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_yes_is_remembered_by_content_only() {
        let dir = tempfile::tempdir().unwrap();
        let trusted = TrustedCode::at(dir.path().join("trusted-code"));
        let a = "a".repeat(64);
        assert!(!trusted.contains(&a));
        trusted.remember(&a, Path::new("models/x.pt")).unwrap();
        assert!(trusted.contains(&a));
        assert!(!trusted.contains(&"b".repeat(64)));
        assert!(!trusted.contains("../trusted-code"));
        assert!(trusted.remember("../../etc", Path::new("x")).is_err());
    }
}
