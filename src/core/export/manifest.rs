//! `manifest.json`: what an export holds, written last (its presence means the export
//! finished). It names the tool and its version, the project (name and creation time,
//! which together say "the same project" when a later export replaces this one), the
//! digest of the state exported, the options, counts per split and category, the samples
//! left out and why, and every file with its size and SHA-256 (links: their target, and
//! the size and hash of what they point at).
//!
//! There is no export time in it, nor anywhere else: exporting the same state with the
//! same options gives a byte-identical folder, manifest included.

use serde::{Deserialize, Serialize};

use crate::core::project::Project;

use super::select::Selection;
use super::{Counts, ExportOptions, ImageMode, Include, IndexMode, OnMissingImage, Skipped};

pub const MANIFEST_FILE: &str = "manifest.json";
/// The manifest's `format` field: what tells a regseg export from any other folder.
pub const MANIFEST_FORMAT: &str = "regseg-export";
pub const MANIFEST_VERSION: u32 = 1;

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

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(self).expect("manifest serialises");
        v.push(b'\n');
        v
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
        serde_json::from_slice(bytes).map_err(|e| format!("invalid manifest: {e}"))
    }
}
