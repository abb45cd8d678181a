//! `manifest.json`: what an export holds, written last (its presence means the export
//! finished). It names the tool and its version, the project (name and creation time,
//! which together say "the same project" when a later export replaces this one), the
//! digest of the state exported, the options, counts per split and category, the samples
//! left out and why, and every file with its size and SHA-256 (links: their target, and
//! the size and hash of what they point at).
//!
//! There is no export time in it, nor anywhere else: exporting the same state with the
//! same options gives a byte-identical folder, manifest included.
//!
//! `self_sha256` is the SHA-256 of the manifest's own bytes with that value written as 64
//! zeros, so a change anywhere in the manifest (a count, a digest, a listed hash) is
//! caught too, not only changes to the files it lists.

use serde::{Deserialize, Serialize};

use regseg_core::mask_store::sha256_hex;
use regseg_core::project::Project;

use super::select::Selection;
use super::{Counts, ExportOptions, ImageMode, Include, IndexMode, OnMissingImage, Skipped};

pub const MANIFEST_FILE: &str = "manifest.json";
/// The manifest's `format` field: what tells a regseg export from any other folder.
pub const MANIFEST_FORMAT: &str = "regseg-export";
pub const MANIFEST_VERSION: u32 = 1;
const SELF_KEY: &str = "\"self_sha256\": \"";
const ZEROS: &str = "0000000000000000000000000000000000000000000000000000000000000000";

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tool {
    pub name: String,
    pub version: String,
}

/// Which project an export came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProjectId {
    pub name: String,
    /// `project.json`'s creation time: copies of one project share it.
    pub created: String,
}

impl ProjectId {
    pub fn of(project: &Project) -> ProjectId {
        ProjectId {
            name: project.file.name.clone(),
            created: project.file.created.clone(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OptionsRecord {
    pub formats: Vec<String>,
    pub splits: Vec<String>,
    pub include: Include,
    pub images: ImageMode,
    pub on_missing_image: OnMissingImage,
    pub indices: IndexMode,
}

/// One file of the export.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Relative to the export folder, `/`-separated.
    pub path: String,
    pub size: u64,
    pub sha256: String,
    /// For `--images link`: the link's target (the size and hash are the target's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub manifest_version: u32,
    /// See the module comment; filled in by [`Manifest::to_bytes`].
    #[serde(default)]
    pub self_sha256: String,
    pub tool: Tool,
    pub project: ProjectId,
    pub state_digest: String,
    pub options: OptionsRecord,
    pub counts: Counts,
    pub skipped: Vec<Skipped>,
    pub files: Vec<FileEntry>,
}

impl Manifest {
    pub fn new(
        project: &Project,
        sel: &Selection<'_>,
        opts: &ExportOptions,
        files: Vec<FileEntry>,
    ) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT.into(),
            manifest_version: MANIFEST_VERSION,
            self_sha256: String::new(),
            tool: Tool {
                name: env!("CARGO_PKG_NAME").into(),
                version: env!("CARGO_PKG_VERSION").into(),
            },
            project: ProjectId::of(project),
            state_digest: sel.digest.clone(),
            options: OptionsRecord {
                formats: opts.formats.iter().map(|f| f.id().to_string()).collect(),
                splits: opts
                    .effective_splits()
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                include: opts.include,
                images: opts.images,
                on_missing_image: opts.on_missing_image,
                indices: opts.indices,
            },
            counts: sel.counts.clone(),
            skipped: sel.skipped.clone(),
            files,
        }
    }

    /// The file's bytes: pretty JSON with `self_sha256` filled in.
    pub fn to_bytes(&self) -> Vec<u8> {
        let blank = Manifest {
            self_sha256: ZEROS.into(),
            ..self.clone()
        };
        let mut text = serde_json::to_string_pretty(&blank).expect("manifest serialises");
        text.push('\n');
        let hash = sha256_hex(text.as_bytes());
        text.replacen(
            &format!("{SELF_KEY}{ZEROS}"),
            &format!("{SELF_KEY}{hash}"),
            1,
        )
        .into_bytes()
    }

    /// Whether `bytes` (a manifest file) still hash to their `self_sha256`.
    pub fn self_check(bytes: &[u8]) -> Result<(), String> {
        let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8".to_string())?;
        let at = text
            .find(SELF_KEY)
            .ok_or_else(|| "no self_sha256".to_string())?
            + SELF_KEY.len();
        let recorded = text.get(at..at + 64).ok_or("self_sha256 cut short")?;
        let blank = format!("{}{ZEROS}{}", &text[..at], &text[at + 64..]);
        let actual = sha256_hex(blank.as_bytes());
        if actual == recorded {
            Ok(())
        } else {
            Err(format!(
                "the manifest itself was changed (SHA-256 {actual}, it records {recorded})"
            ))
        }
    }

    /// Parses a manifest, refusing files that are not regseg export manifests or that come
    /// from a newer manifest version.
    pub fn parse(bytes: &[u8]) -> Result<Manifest, String> {
        #[derive(Deserialize)]
        struct Probe {
            format: Option<String>,
            manifest_version: Option<u32>,
        }
        let probe: Probe =
            serde_json::from_slice(bytes).map_err(|e| format!("not valid JSON: {e}"))?;
        if probe.format.as_deref() != Some(MANIFEST_FORMAT) {
            return Err(format!(
                "not a regseg export manifest (its \"format\" is not {MANIFEST_FORMAT:?})"
            ));
        }
        match probe.manifest_version {
            Some(v) if v > MANIFEST_VERSION => {
                return Err(format!(
                    "manifest version {v} is newer than this regseg reads ({MANIFEST_VERSION})"
                ));
            }
            None => return Err("no manifest_version".into()),
            _ => {}
        }
        let m: Manifest =
            serde_json::from_slice(bytes).map_err(|e| format!("invalid manifest: {e}"))?;
        // The manifest says what a re-export removes: it may only name files inside.
        for f in &m.files {
            regseg_core::confine::check_relative(&f.path).map_err(|why| {
                format!(
                    "it lists {:?}, which is not a file inside the export ({why}); nothing is removed on its word",
                    f.path
                )
            })?;
            if f.path == MANIFEST_FILE {
                return Err(format!(
                    "it lists itself ({MANIFEST_FILE}) as an exported file"
                ));
            }
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_manifest_checks_itself() {
        let m = Manifest::parse(
            br#"{"format":"regseg-export","manifest_version":1,"tool":{"name":"regseg","version":"0"},
            "project":{"name":"p","created":"c"},"state_digest":"d",
            "options":{"formats":["rnr"],"splits":[],"include":"accepted","images":"none",
            "on_missing_image":"fail","indices":"dense"},
            "counts":{"samples":3,"per_split":{},"per_category":{},"per_split_category":{}},
            "skipped":[],"files":[]}"#,
        )
        .unwrap();
        let bytes = m.to_bytes();
        Manifest::self_check(&bytes).unwrap();
        let again = Manifest::parse(&bytes).unwrap();
        assert_eq!(again.to_bytes(), bytes);
        let text = String::from_utf8(bytes).unwrap();
        let changed = text.replace("\"samples\": 3", "\"samples\": 4");
        assert_ne!(changed, text);
        let e = Manifest::self_check(changed.as_bytes()).unwrap_err();
        assert!(e.contains("manifest itself was changed"), "{e}");
    }
}
