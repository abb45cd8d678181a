//! Content-addressed mask files: `masks/<sha256 of the PNG bytes>.png`, never overwritten.
//!
//! Two people saving the same mask write the same name with the same bytes, so copies of a
//! project merge without conflicts; a stored file is never changed, so an event that names
//! a hash always finds the mask it meant.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use thiserror::Error;

use super::atomic_file::write_atomic;
use super::mask::Mask;
use super::mask_png::{self, MaskPngError};

#[derive(Debug, Error)]
pub enum MaskStoreError {
    #[error("{path}: cannot store mask: {source}")]
    Write { path: PathBuf, source: io::Error },
    #[error("{path}: cannot read mask: {source}")]
    Read { path: PathBuf, source: io::Error },
    #[error(
        "{path}: content does not match its name (SHA-256 {actual}); the file was changed or damaged"
    )]
    HashMismatch { path: PathBuf, actual: String },
    #[error("not a mask hash: {0:?} (expected 64 lower-case hex digits)")]
    BadHash(String),
    #[error("{path}: {source}")]
    Decode { path: PathBuf, source: MaskPngError },
}

/// The hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// A project's `masks/` folder.
#[derive(Clone, Debug)]
pub struct MaskStore {
    dir: PathBuf,
}

impl MaskStore {
    pub fn new(dir: impl Into<PathBuf>) -> MaskStore {
        MaskStore { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn path_of(&self, hash: &str) -> Result<PathBuf, MaskStoreError> {
        let valid =
            hash.len() == 64 && hash.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'));
        if !valid {
            return Err(MaskStoreError::BadHash(hash.to_string()));
        }
        Ok(self.dir.join(format!("{hash}.png")))
    }

    /// Encodes and stores `mask`; returns its hash. Storing an existing mask is a no-op.
    pub fn put(&self, mask: &Mask) -> Result<String, MaskStoreError> {
        self.put_png_bytes(&mask_png::encode_png(mask))
    }

    /// Stores already-encoded PNG bytes under their hash.
    pub fn put_png_bytes(&self, png: &[u8]) -> Result<String, MaskStoreError> {
        let hash = sha256_hex(png);
        let path = self.path_of(&hash)?;
        if super::confine::regular_or_absent(&path).map_err(|e| MaskStoreError::Write {
            path: path.clone(),
            source: io::Error::new(io::ErrorKind::InvalidData, e.why),
        })? {
            return Ok(hash);
        }
        fs::create_dir_all(&self.dir).map_err(|source| MaskStoreError::Write {
            path: self.dir.clone(),
            source,
        })?;
        write_atomic(&path, png).map_err(|source| MaskStoreError::Write { path, source })?;
        Ok(hash)
    }

    /// Reads a mask and checks that its bytes still hash to its name.
    pub fn get(&self, hash: &str) -> Result<Mask, MaskStoreError> {
        let path = self.path_of(hash)?;
        let bytes = super::confine::read_regular(&path).map_err(|source| MaskStoreError::Read {
            path: path.clone(),
            source,
        })?;
        let actual = sha256_hex(&bytes);
        if actual != hash {
            return Err(MaskStoreError::HashMismatch { path, actual });
        }
        mask_png::decode_png(&bytes).map_err(|source| MaskStoreError::Decode { path, source })
    }

    pub fn contains(&self, hash: &str) -> bool {
        self.path_of(hash)
            .is_ok_and(|p| super::confine::regular_or_absent(&p) == Ok(true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn put_get_round_trip_and_idempotent() {
        let dir = tempfile::tempdir().unwrap();
        let store = MaskStore::new(dir.path().join("masks"));
        let mut m = Mask::new(40, 30);
        m.fill_span(10, 5, 25, true);
        let h1 = store.put(&m).unwrap();
        let h2 = store.put(&m).unwrap();
        assert_eq!(h1, h2);
        assert_eq!(store.get(&h1).unwrap().as_bytes(), m.as_bytes());
        assert_eq!(fs::read_dir(store.dir()).unwrap().count(), 1);
    }

    #[test]
    fn a_changed_file_is_detected() {
        let dir = tempfile::tempdir().unwrap();
        let store = MaskStore::new(dir.path());
        let h = store.put(&Mask::new(8, 8)).unwrap();
        let p = store.path_of(&h).unwrap();
        let mut bytes = fs::read(&p).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        fs::write(&p, bytes).unwrap();
        let err = store.get(&h).unwrap_err().to_string();
        assert!(err.contains("does not match"), "{err}");
    }

    #[test]
    fn bad_hashes_are_refused() {
        let store = MaskStore::new("/nonexistent");
        assert!(matches!(
            store.path_of("../etc/passwd"),
            Err(MaskStoreError::BadHash(_))
        ));
    }
}
