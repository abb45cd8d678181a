//! Autosaved unfinished masks, one folder per user: `<project>/drafts/<user>/`.
//!
//! A draft is two files, `<token>.png` (the mask, as `mask_png` writes it) and
//! `<token>.json` (its record: base revision, time spent, when, and the PNG's SHA-256).
//! Each is written atomically, the PNG first and the record last, so the record is the
//! commit point. A save killed between the two writes leaves a new PNG beside the old
//! record (or beside none); the hash in the record tells, and `load` reports it instead
//! of pairing a mask with the wrong revision.

use std::collections::BTreeSet;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::atomic_file::{sync_dir, write_atomic};
use super::mask::Mask;
use super::mask_png::{self, MaskPngError};
use super::mask_store::sha256_hex;
use super::project::Project;

/// The newest draft record format this build reads and writes.
const RECORD_VERSION: u32 = 1;

/// Tokens become file names: keep them well under the usual 255-byte limit, leaving room
/// for the extension and `write_atomic`'s temporary name.
const MAX_TOKEN_LEN: usize = 200;

/// An unfinished mask as it was last autosaved.
#[derive(Clone, Debug, PartialEq)]
pub struct Draft {
    pub token: String,
    pub mask: Mask,
    /// The revision the user started painting from (`None`: from an empty mask).
    pub base_revision: Option<u32>,
    /// Seconds spent editing so far.
    pub time_spent: f64,
    /// When it was saved, RFC 3339 UTC.
    pub saved_at: String,
}

#[derive(Debug, Error)]
pub enum DraftError {
    #[error(
        "draft token {token:?} cannot name a file (use 1 to {MAX_TOKEN_LEN} of A-Z a-z 0-9 _ . -, not starting with a dot)"
    )]
    BadToken { token: String },
    #[error("{path}: cannot save a draft of an empty ({width} x {height}) mask")]
    EmptyMask {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: not a valid draft record: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: draft record version {found} is newer than this regseg reads ({supported})")]
    NewerRecord {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{path}: the record is for sample {found:?}, not {expected:?}")]
    WrongToken {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error(
        "{path}: the draft mask has no record ({record} is missing); its save was interrupted, so its base revision is unknown"
    )]
    MissingRecord { path: PathBuf, record: PathBuf },
    #[error("{path}: the draft mask is missing (its record {record} names it)")]
    MissingMask { path: PathBuf, record: PathBuf },
    #[error(
        "{path}: the draft mask does not match its record {record} (SHA-256 {actual}, recorded {recorded}); a save was interrupted or the file was changed"
    )]
    HashMismatch {
        path: PathBuf,
        record: PathBuf,
        actual: String,
        recorded: String,
    },
    #[error(
        "{path}: the draft mask is {width} x {height}, its record says {record_width} x {record_height}"
    )]
    SizeMismatch {
        path: PathBuf,
        width: u32,
        height: u32,
        record_width: u32,
        record_height: u32,
    },
    #[error("{0}")]
    Decode(#[from] MaskPngError),
}

/// `<token>.json`.
#[derive(Serialize, Deserialize)]
struct Record {
    v: u32,
    token: String,
    png_sha256: String,
    width: u32,
    height: u32,
    base_revision: Option<u32>,
    time_spent: f64,
    saved_at: String,
}

/// Only the version, read first so a newer record is refused before its fields are.
#[derive(Deserialize)]
struct VersionProbe {
    v: u32,
}

/// One user's drafts folder.
#[derive(Clone, Debug)]
pub struct DraftStore {
    dir: PathBuf,
}

impl DraftStore {
    /// The drafts of `user` in `project` (the folder is made on the first save). User
    /// names are escaped into one safe path component.
    pub fn new(project: &Project, user: &str) -> DraftStore {
        DraftStore::at(project.drafts_dir().join(escape_user(user)))
    }

    /// Drafts kept directly in `dir`.
    pub fn at(dir: PathBuf) -> DraftStore {
        DraftStore { dir }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Saves (replaces) the draft of `token`; returns its `saved_at`.
    pub fn save(
        &self,
        token: &str,
        mask: &Mask,
        base_revision: Option<u32>,
        time_spent: f64,
    ) -> Result<String, DraftError> {
        let (png_path, json_path) = self.paths(token)?;
        if mask.width() == 0 || mask.height() == 0 {
            // encode_png cannot represent it (and would panic).
            return Err(DraftError::EmptyMask {
                path: png_path,
                width: mask.width(),
                height: mask.height(),
            });
        }
        fs::create_dir_all(&self.dir).map_err(io_err(&self.dir))?;
        let png = mask_png::encode_png(mask);
        let saved_at = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        let record = Record {
            v: RECORD_VERSION,
            token: token.to_string(),
            png_sha256: sha256_hex(&png),
            width: mask.width(),
            height: mask.height(),
            base_revision,
            // JSON has no NaN or infinity; a bad clock must not make the mask unsavable.
            time_spent: if time_spent.is_finite() {
                time_spent
            } else {
                0.0
            },
            saved_at: saved_at.clone(),
        };
        let json = serde_json::to_vec_pretty(&record).map_err(|source| DraftError::Json {
            path: json_path.clone(),
            source,
        })?;
        write_atomic(&png_path, &png).map_err(io_err(&png_path))?;
        write_atomic(&json_path, &json).map_err(io_err(&json_path))?;
        Ok(saved_at)
    }

    /// The draft of `token`, `Ok(None)` when there is none. The mask is returned at the
    /// size it was saved; checking it against the image is the caller's job.
    pub fn load(&self, token: &str) -> Result<Option<Draft>, DraftError> {
        let (png_path, json_path) = self.paths(token)?;
        let json = match super::confine::read_regular(&json_path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return if png_path.exists() {
                    Err(DraftError::MissingRecord {
                        path: png_path,
                        record: json_path,
                    })
                } else {
                    Ok(None)
                };
            }
            Err(e) => return Err(io_err(&json_path)(e)),
        };
        let json_err = |source| DraftError::Json {
            path: json_path.clone(),
            source,
        };
        let probe: VersionProbe = serde_json::from_slice(&json).map_err(json_err)?;
        if probe.v > RECORD_VERSION {
            return Err(DraftError::NewerRecord {
                path: json_path,
                found: probe.v,
                supported: RECORD_VERSION,
            });
        }
        let record: Record = serde_json::from_slice(&json).map_err(json_err)?;
        if record.token != token {
            return Err(DraftError::WrongToken {
                path: json_path,
                found: record.token,
                expected: token.to_string(),
            });
        }
        let png = match super::confine::read_regular(&png_path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Err(DraftError::MissingMask {
                    path: png_path,
                    record: json_path,
                });
            }
            Err(e) => return Err(io_err(&png_path)(e)),
        };
        let actual = sha256_hex(&png);
        if actual != record.png_sha256 {
            return Err(DraftError::HashMismatch {
                path: png_path,
                record: json_path,
                actual,
                recorded: record.png_sha256,
            });
        }
        // The size is checked in the header, before a pixel is decoded.
        let mask = match mask_png::decode_png_expecting(&png, record.width, record.height) {
            Ok(m) => m,
            Err(mask_png::MaskPngError {
                kind: mask_png::MaskPngErrorKind::WrongSize { width, height, .. },
                ..
            }) => {
                return Err(DraftError::SizeMismatch {
                    path: png_path,
                    width,
                    height,
                    record_width: record.width,
                    record_height: record.height,
                });
            }
            Err(mut e) => {
                e.path = Some(png_path.clone());
                return Err(e.into());
            }
        };
        Ok(Some(Draft {
            token: record.token,
            mask,
            base_revision: record.base_revision,
            time_spent: record.time_spent,
            saved_at: record.saved_at,
        }))
    }

    /// Removes the draft of `token` (after a submit). No draft is not an error.
    pub fn discard(&self, token: &str) -> Result<(), DraftError> {
        let (png_path, json_path) = self.paths(token)?;
        // The record first: without it the draft no longer counts as saved work.
        for path in [&json_path, &png_path] {
            match fs::remove_file(path) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(path)(e)),
            }
        }
        match sync_dir(&self.dir) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => Err(io_err(&self.dir)(e)),
            _ => Ok(()),
        }
    }

    /// The tokens that have a draft (or half of one, which `load` then reports), sorted.
    pub fn tokens(&self) -> Result<Vec<String>, DraftError> {
        let entries = match fs::read_dir(&self.dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(io_err(&self.dir)(e)),
        };
        let mut tokens = BTreeSet::new();
        for entry in entries {
            let entry = entry.map_err(io_err(&self.dir))?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            // Temporary files of an interrupted write start with a dot and fail the check.
            let stem = name
                .strip_suffix(".json")
                .or_else(|| name.strip_suffix(".png"));
            if let Some(token) = stem.filter(|t| valid_token(t)) {
                tokens.insert(token.to_string());
            }
        }
        Ok(tokens.into_iter().collect())
    }

    fn paths(&self, token: &str) -> Result<(PathBuf, PathBuf), DraftError> {
        if !valid_token(token) {
            return Err(DraftError::BadToken {
                token: token.to_string(),
            });
        }
        // A link in place of the folder would carry drafts out of the project.
        if fs::symlink_metadata(&self.dir).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(DraftError::Io {
                path: self.dir.clone(),
                source: io::Error::new(
                    io::ErrorKind::InvalidData,
                    "a symbolic link; drafts are only written into a real folder inside the project",
                ),
            });
        }
        Ok((
            self.dir.join(format!("{token}.png")),
            self.dir.join(format!("{token}.json")),
        ))
    }
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> DraftError + '_ {
    move |source| DraftError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn safe_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-')
}

/// `[A-Za-z0-9_.-]`, not empty, not too long, and no leading dot: that rules out `.`,
/// `..`, hidden files and `write_atomic`'s temporary names.
fn valid_token(token: &str) -> bool {
    !token.is_empty()
        && token.len() <= MAX_TOKEN_LEN
        && !token.starts_with('.')
        && token.bytes().all(safe_byte)
}

/// A user name as one folder name: bytes outside `[A-Za-z0-9_.-]` (and `%` itself, and a
/// leading dot) become `%XX`, so different names stay different folders and none of them
/// climbs out of `drafts/`. The empty name becomes `%`, which no other name escapes to.
pub fn escape_user(user: &str) -> String {
    if user.is_empty() {
        return "%".to_string();
    }
    let mut out = String::with_capacity(user.len());
    for (i, b) in user.bytes().enumerate() {
        if safe_byte(b) && !(i == 0 && b == b'.') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn painted(w: u32, h: u32) -> Mask {
        let mut m = Mask::new(w, h);
        for y in h / 3..h {
            m.fill_span(y, y % 7, w - y % 5, true);
        }
        m.set(1, 1, true);
        m.take_dirty();
        m
    }

    fn store() -> (tempfile::TempDir, DraftStore) {
        let dir = tempfile::tempdir().unwrap();
        let store = DraftStore::at(dir.path().join("drafts").join("ann"));
        (dir, store)
    }

    /// The store's folder, made as a first save would.
    fn store_dir(store: &DraftStore) -> &Path {
        fs::create_dir_all(store.dir()).unwrap();
        store.dir()
    }

    #[test]
    fn round_trip_is_exact() {
        let (_dir, store) = store();
        let mask = painted(160, 90);
        let saved_at = store.save("tok_1", &mask, Some(3), 37.125).unwrap();
        let draft = store.load("tok_1").unwrap().unwrap();
        assert_eq!(draft.token, "tok_1");
        assert_eq!(draft.mask, mask);
        assert_eq!(draft.base_revision, Some(3));
        assert_eq!(draft.time_spent, 37.125);
        assert_eq!(draft.saved_at, saved_at);
        assert!(chrono::DateTime::parse_from_rfc3339(&saved_at).is_ok());
        assert!(saved_at.ends_with('Z'), "{saved_at}");

        // A second save replaces the first.
        let empty = Mask::new(160, 90);
        store.save("tok_1", &empty, None, 40.0).unwrap();
        let draft = store.load("tok_1").unwrap().unwrap();
        assert_eq!((draft.mask, draft.base_revision), (empty, None));
    }

    #[test]
    fn no_draft_is_none_and_tokens_are_sorted() {
        let (_dir, store) = store();
        assert!(store.load("x").unwrap().is_none());
        assert_eq!(store.tokens().unwrap(), Vec::<String>::new());
        for t in ["b2", "a1", "c.3"] {
            store.save(t, &Mask::new(4, 4), None, 0.0).unwrap();
        }
        // Leftovers of an interrupted write are not drafts.
        fs::write(store.dir().join(".a1.json.tmp-1-2"), b"{").unwrap();
        assert_eq!(store.tokens().unwrap(), ["a1", "b2", "c.3"]);
    }

    #[test]
    fn discard_removes_both_files_and_missing_is_fine() {
        let (_dir, store) = store();
        store.discard("never").unwrap();
        store.save("t", &painted(20, 10), Some(1), 5.0).unwrap();
        store.discard("t").unwrap();
        assert!(store.load("t").unwrap().is_none());
        assert_eq!(fs::read_dir(store.dir()).unwrap().count(), 0);
        store.discard("t").unwrap();
    }

    #[test]
    fn a_png_not_matching_its_record_is_an_error_naming_the_file() {
        let (_dir, store) = store();
        store.save("t", &painted(20, 10), Some(1), 5.0).unwrap();
        // As if a later save was killed after writing its PNG: new mask, old record.
        let png_path = store.dir().join("t.png");
        mask_png::write_png_file(&png_path, &Mask::new(20, 10)).unwrap();
        let err = store.load("t").unwrap_err();
        assert!(matches!(err, DraftError::HashMismatch { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(&png_path.display().to_string()), "{msg}");
        assert!(msg.contains("does not match its record"), "{msg}");
    }

    #[test]
    fn a_truncated_png_is_an_error() {
        let (_dir, store) = store();
        store.save("t", &painted(20, 10), None, 1.0).unwrap();
        let png_path = store.dir().join("t.png");
        let bytes = fs::read(&png_path).unwrap();
        fs::write(&png_path, &bytes[..bytes.len() / 2]).unwrap();
        let msg = store.load("t").unwrap_err().to_string();
        assert!(msg.contains("t.png"), "{msg}");
    }

    #[test]
    fn a_truncated_record_is_an_error_naming_the_file() {
        let (_dir, store) = store();
        store.save("t", &painted(20, 10), None, 1.0).unwrap();
        let json_path = store.dir().join("t.json");
        let bytes = fs::read(&json_path).unwrap();
        fs::write(&json_path, &bytes[..bytes.len() / 2]).unwrap();
        let err = store.load("t").unwrap_err();
        assert!(matches!(err, DraftError::Json { .. }), "{err:?}");
        assert!(err.to_string().contains("t.json"), "{err}");
    }

    #[test]
    fn half_pairs_are_reported() {
        let (_dir, store) = store();
        // Killed between the two writes of a first save: a PNG and no record.
        mask_png::write_png_file(&store_dir(&store).join("t.png"), &Mask::new(3, 3)).unwrap();
        let err = store.load("t").unwrap_err();
        assert!(matches!(err, DraftError::MissingRecord { .. }), "{err:?}");
        assert_eq!(store.tokens().unwrap(), ["t"]);

        store.save("u", &Mask::new(3, 3), None, 1.0).unwrap();
        fs::remove_file(store.dir().join("u.png")).unwrap();
        let err = store.load("u").unwrap_err();
        assert!(matches!(err, DraftError::MissingMask { .. }), "{err:?}");
    }

    #[test]
    fn a_newer_record_is_refused() {
        let (_dir, store) = store();
        store.save("t", &Mask::new(3, 3), None, 1.0).unwrap();
        fs::write(store.dir().join("t.json"), br#"{"v": 2, "future": true}"#).unwrap();
        let err = store.load("t").unwrap_err();
        assert!(
            matches!(err, DraftError::NewerRecord { found: 2, .. }),
            "{err:?}"
        );
    }

    #[test]
    fn tokens_that_are_not_plain_file_names_are_refused() {
        let (dir, store) = store();
        let m = Mask::new(3, 3);
        for bad in [
            "../../escape",
            "..",
            ".",
            "a/b",
            "a\\b",
            ".hidden",
            "",
            "nul\0",
            "späť",
        ] {
            let err = store.save(bad, &m, None, 0.0).unwrap_err();
            assert!(
                matches!(err, DraftError::BadToken { .. }),
                "{bad:?}: {err:?}"
            );
            assert!(matches!(store.load(bad), Err(DraftError::BadToken { .. })));
            assert!(matches!(
                store.discard(bad),
                Err(DraftError::BadToken { .. })
            ));
        }
        assert!(!dir.path().join("escape.png").exists());
        assert!(
            store
                .save(&"a".repeat(MAX_TOKEN_LEN + 1), &m, None, 0.0)
                .is_err()
        );
    }

    #[test]
    fn user_names_are_escaped_into_one_component() {
        assert_eq!(escape_user("ann_b-2.x"), "ann_b-2.x");
        assert_eq!(escape_user("../etc"), "%2E.%2Fetc");
        assert_eq!(escape_user(".."), "%2E.");
        assert_eq!(escape_user("a b%"), "a%20b%25");
        assert_eq!(escape_user(""), "%");
        assert_ne!(escape_user("a%20b"), escape_user("a b"));
        let dir = tempfile::tempdir().unwrap();
        let project_drafts = dir.path().join("drafts");
        let store = DraftStore::at(project_drafts.join(escape_user("../../x")));
        store.save("t", &Mask::new(2, 2), None, 0.0).unwrap();
        assert!(store.dir().starts_with(&project_drafts));
        assert!(store.load("t").unwrap().is_some());
    }

    #[test]
    fn a_mask_of_another_size_is_returned_as_saved() {
        let (_dir, store) = store();
        let odd = painted(13, 7);
        store.save("t", &odd, Some(2), 9.5).unwrap();
        let draft = store.load("t").unwrap().unwrap();
        assert_eq!((draft.mask.width(), draft.mask.height()), (13, 7));
        assert_eq!(draft.mask, odd);
    }

    #[test]
    fn empty_masks_and_bad_times_do_not_panic() {
        let (_dir, store) = store();
        let err = store.save("t", &Mask::new(0, 5), None, 0.0).unwrap_err();
        assert!(matches!(err, DraftError::EmptyMask { .. }), "{err:?}");
        store.save("t", &Mask::new(2, 2), None, f64::NAN).unwrap();
        assert_eq!(store.load("t").unwrap().unwrap().time_spent, 0.0);
    }

    #[test]
    fn new_uses_the_projects_drafts_folder() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("p");
        let file = crate::test_fixtures::project_file();
        let project = Project::create(&root, file, &[]).unwrap();
        let store = DraftStore::new(&project, "ann");
        assert_eq!(store.dir(), root.join("drafts").join("ann"));
    }
}
