//! A project folder on disk (see `docs/workflow.md`):
//!
//! ```text
//! project.json          schema version, name, settings, initial roster, image folders
//! samples/samples.jsonl the imported samples, one per line, written once at import
//! events/               per-user append-only logs
//! masks/                content-addressed mask PNGs
//! drafts/               autosaved unfinished work
//! ```

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::atomic_file::{write_atomic, write_atomic_stream};
use super::mask_store::MaskStore;
use super::sample::Sample;
use super::team_settings::TeamSettings;
use super::{confine, names};

/// The newest `project.json` schema this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

pub const PROJECT_FILE: &str = "project.json";
pub const SAMPLES_FILE: &str = "samples/samples.jsonl";
/// Written into every new project: its files are data, byte for byte (hash chains,
/// content-addressed masks), never text for git to convert.
pub const GITATTRIBUTES: &str = "# regseg: event logs are hash-chained and masks content-addressed; keep every byte.\n* -text\n";

#[derive(Debug, Error)]
pub enum ProjectError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: not a regseg project (no project.json); create one with `regseg import`")]
    NotAProject { path: PathBuf },
    #[error("{path}: invalid JSON: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: line {line}: invalid sample record: {message}")]
    BadSample {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error(
        "{path}: the project has schema version {found}, newer than this regseg understands ({supported}); \
         open it with a newer regseg (nothing was changed)"
    )]
    NewerSchema {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{path}: line {line}: sample token {token:?} appears twice")]
    DuplicateToken {
        path: PathBuf,
        line: usize,
        token: String,
    },
    #[error("{path}: refusing to create a project in a folder that is not empty")]
    NotEmpty { path: PathBuf },
    #[error("{path}: {why} (nothing was read or written; fix the file by hand)")]
    BadProjectFile { path: PathBuf, why: String },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> ProjectError + '_ {
    move |source| ProjectError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Review panel settings.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Settings {
    /// Reviewers per revision (N).
    pub panel_size: u32,
    /// Accepts needed to accept a revision (Q).
    pub quorum: u32,
    /// Whether a reviewer sees the others' votes only after casting their own (older
    /// projects, without the field, are blind: the paper's process).
    #[serde(default = "blind_by_default")]
    pub blind_votes: bool,
    /// The model the app pre-annotates with, a file in the project (absent: the project's
    /// `models/preannotate.model` if there is one, else the shipped demo model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preannotation_model: Option<ModelSetting>,
    /// Gold rate, quality thresholds, queues (`team_settings.rs`); absent: the defaults.
    #[serde(default, skip_serializing_if = "TeamSettings::is_default")]
    pub team: TeamSettings,
}

fn blind_by_default() -> bool {
    true
}

/// A model file the project names, with the SHA-256 of its bytes (so a teammate whose
/// copy differs is told, not served another model's proposals).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSetting {
    /// Relative to the project folder (the path rule of `confine`).
    pub path: String,
    pub sha256: String,
}

impl ModelSetting {
    pub fn check(&self) -> Result<(), String> {
        crate::confine::check_relative(&self.path)
            .map_err(|e| format!("pre-annotation model {:?}: {e}", self.path))?;
        if self.sha256.len() != 64 || !self.sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!(
                "pre-annotation model {:?}: {:?} is not a SHA-256 in hex",
                self.path, self.sha256
            ));
        }
        Ok(())
    }
}

impl Settings {
    /// `1 <= quorum <= panel_size`: a quorum of 0 would accept every revision unseen,
    /// one above the panel could never be met.
    pub fn check(&self) -> Result<(), String> {
        if self.quorum == 0 || self.quorum > self.panel_size {
            return Err(format!(
                "settings: quorum {} with a panel of {}; the quorum must be at least 1 and at most the panel size",
                self.quorum, self.panel_size
            ));
        }
        if let Some(m) = &self.preannotation_model {
            m.check()?;
        }
        self.team.check()
    }
}

/// Checks an initial roster: every name in the grammar ([`names::check_user`]), none twice.
pub fn check_roster(roster: &[Member]) -> Result<(), String> {
    let mut seen = std::collections::HashSet::new();
    for m in roster {
        names::check_user(&m.name).map_err(|e| format!("roster: {e}"))?;
        if !seen.insert(m.name.as_str()) {
            return Err(format!(
                "roster: {:?} is listed twice (which roles would count is ambiguous)",
                m.name
            ));
        }
    }
    Ok(())
}

/// Checks what a sample record may hold before anything uses it as a file name or path:
/// its token, its image path (relative, inside its image folder) and its box.
pub fn check_sample(s: &Sample) -> Result<(), String> {
    names::check_token(&s.token).map_err(|e| e.to_string())?;
    confine::check_relative(&s.image).map_err(|why| format!("image {:?}: {why}", s.image))?;
    if let Some(b) = &s.box2d {
        let finite = [b.x, b.y, b.w, b.h].iter().all(|v| v.is_finite());
        if !finite || b.w < 0.0 || b.h < 0.0 {
            return Err(format!(
                "box2d [{}, {}, {}, {}]: a box needs finite numbers and a width and height of at least 0",
                b.x, b.y, b.w, b.h
            ));
        }
    }
    if let Some([w, h]) = s.image_size
        && (w == 0 || h == 0)
    {
        return Err(format!("image_size {w} x {h}: an image is never empty"));
    }
    Ok(())
}

impl ProjectFile {
    /// The checks `project.json` must pass on load and before it is written.
    pub fn check(&self) -> Result<(), String> {
        self.settings.check()?;
        check_roster(&self.roster)
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            panel_size: 3,
            quorum: 2,
            blind_votes: true,
            preannotation_model: None,
            team: TeamSettings::default(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Annotator,
    Reviewer,
    Maintainer,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Member {
    pub name: String,
    pub roles: Vec<Role>,
}

impl Member {
    pub fn new(name: impl Into<String>, roles: &[Role]) -> Member {
        Member {
            name: name.into(),
            roles: roles.to_vec(),
        }
    }
}

/// The contents of `project.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProjectFile {
    pub schema_version: u32,
    pub name: String,
    /// RFC 3339 UTC.
    pub created: String,
    pub settings: Settings,
    /// The roster at creation; later changes are events.
    pub roster: Vec<Member>,
    /// Named image folders; a sample's `image` is relative to one of them (`main` unless
    /// the sample says otherwise). Relative folders are relative to the project folder.
    pub image_roots: BTreeMap<String, String>,
    /// What the images are, as the import found them (`None`: not known, a project made
    /// before regseg recorded it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imagery: Option<super::imagery::Imagery>,
}

impl ProjectFile {
    /// A `project.json` of this build's schema, created now, with the default settings,
    /// `roster` and one image folder, `main` = `images` (inside the project). Change the
    /// rest with struct update syntax: `ProjectFile { settings, ..ProjectFile::new(…) }`.
    pub fn new(name: impl Into<String>, roster: Vec<Member>) -> ProjectFile {
        ProjectFile {
            imagery: None,
            schema_version: SCHEMA_VERSION,
            name: name.into(),
            created: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
            settings: Settings::default(),
            roster,
            image_roots: BTreeMap::from([("main".to_string(), "images".to_string())]),
        }
    }
}

/// Only the version, read first so a newer file is refused before anything else is parsed.
#[derive(Deserialize)]
struct VersionProbe {
    schema_version: u32,
}

/// An open project: its settings and samples, indexed by token.
#[derive(Debug)]
pub struct Project {
    root: PathBuf,
    pub file: ProjectFile,
    samples: Vec<Sample>,
    by_token: HashMap<String, usize>,
}

impl Project {
    /// Creates a project folder with its samples. The folder must not exist or be empty.
    pub fn create(
        root: &Path,
        file: ProjectFile,
        samples: &[Sample],
    ) -> Result<Project, ProjectError> {
        if root.exists() {
            let mut entries = fs::read_dir(root).map_err(io_err(root))?;
            if entries.next().is_some() {
                return Err(ProjectError::NotEmpty {
                    path: root.to_path_buf(),
                });
            }
        }
        let project_path = root.join(PROJECT_FILE);
        file.check().map_err(|why| ProjectError::BadProjectFile {
            path: project_path.clone(),
            why,
        })?;
        let samples_path = root.join(SAMPLES_FILE);
        for (i, s) in samples.iter().enumerate() {
            check_sample(s).map_err(|message| ProjectError::BadSample {
                path: samples_path.clone(),
                line: i + 1,
                message,
            })?;
        }
        for sub in ["samples", "events", "masks", "drafts"] {
            let dir = root.join(sub);
            fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        }
        write_samples(&samples_path, samples)?;
        // Logs and masks are bytes whose hashes matter: a git checkout with `autocrlf`
        // must not rewrite their line endings.
        let attributes = root.join(".gitattributes");
        write_atomic(&attributes, GITATTRIBUTES.as_bytes()).map_err(io_err(&attributes))?;
        // project.json last: a folder without it is not a project, so a crash mid-import
        // never leaves something that opens as a complete project.
        let json = serde_json::to_vec_pretty(&file).map_err(|source| ProjectError::Json {
            path: project_path.clone(),
            source,
        })?;
        write_atomic(&project_path, &json).map_err(io_err(&project_path))?;
        Project::open(root)
    }

    /// Opens a project folder, refusing schema versions newer than this build's.
    pub fn open(root: &Path) -> Result<Project, ProjectError> {
        let project_path = root.join(PROJECT_FILE);
        let bytes = match confine::read_regular(&project_path) {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Err(ProjectError::NotAProject {
                    path: root.to_path_buf(),
                });
            }
            Err(e) => return Err(io_err(&project_path)(e)),
        };
        let probe: VersionProbe =
            serde_json::from_slice(&bytes).map_err(|source| ProjectError::Json {
                path: project_path.clone(),
                source,
            })?;
        if probe.schema_version > SCHEMA_VERSION {
            return Err(ProjectError::NewerSchema {
                path: project_path,
                found: probe.schema_version,
                supported: SCHEMA_VERSION,
            });
        }
        let file: ProjectFile =
            serde_json::from_slice(&bytes).map_err(|source| ProjectError::Json {
                path: project_path.clone(),
                source,
            })?;
        file.check().map_err(|why| ProjectError::BadProjectFile {
            path: project_path.clone(),
            why,
        })?;
        for sub in ["samples", "events", "masks", "drafts"] {
            let dir = root.join(sub);
            if fs::symlink_metadata(&dir).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(ProjectError::BadProjectFile {
                    path: dir,
                    why: "a symbolic link; a project's own folders must be real folders inside it"
                        .into(),
                });
            }
        }
        let samples_path = root.join(SAMPLES_FILE);
        let samples = read_samples(&samples_path)?;
        let mut by_token = HashMap::with_capacity(samples.len());
        for (i, s) in samples.iter().enumerate() {
            if by_token.insert(s.token.clone(), i).is_some() {
                return Err(ProjectError::DuplicateToken {
                    path: samples_path,
                    line: i + 1,
                    token: s.token.clone(),
                });
            }
        }
        Ok(Project {
            root: root.to_path_buf(),
            file,
            samples,
            by_token,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }
    pub fn sample(&self, token: &str) -> Option<&Sample> {
        self.by_token.get(token).map(|&i| &self.samples[i])
    }
    pub fn sample_index(&self, token: &str) -> Option<usize> {
        self.by_token.get(token).copied()
    }
    pub fn masks(&self) -> MaskStore {
        MaskStore::new(self.root.join("masks"))
    }
    pub fn events_dir(&self) -> PathBuf {
        self.root.join("events")
    }
    pub fn drafts_dir(&self) -> PathBuf {
        self.root.join("drafts")
    }

    /// Where a sample's image lives on this machine. A sample whose image folder the
    /// project does not name (e.g. Test-RegSeg imported without `--regseg-test-images`)
    /// looks in `main`, as the importer did when it checked the image.
    pub fn image_path(&self, sample: &Sample) -> PathBuf {
        self.image_dir(sample).join(&sample.image)
    }

    /// The image folder a sample's image lies in (see [`Project::image_path`]).
    pub fn image_dir(&self, sample: &Sample) -> PathBuf {
        let roots = &self.file.image_roots;
        let root = roots
            .get(sample.image_root())
            .or_else(|| roots.get("main"))
            .map(String::as_str)
            .unwrap_or(".");
        let root = Path::new(root);
        if root.is_absolute() {
            root.to_path_buf()
        } else {
            self.root.join(root)
        }
    }

    /// The sample's image for copying or linking out of the project: an existing regular
    /// file inside its image folder (no symbolic link on the way leaves the folder).
    pub fn image_file(&self, sample: &Sample) -> Result<PathBuf, confine::PathError> {
        confine::regular_file_in(&self.image_dir(sample), &sample.image)
    }
}

fn write_samples(path: &Path, samples: &[Sample]) -> Result<(), ProjectError> {
    write_atomic_stream(path, |out| {
        for s in samples {
            // A sample serialises to JSON without error; what can fail is the write.
            serde_json::to_writer(&mut *out, s)?;
            out.write_all(b"\n")?;
        }
        io::Result::Ok(())
    })
    .map_err(io_err(path))
}

fn read_samples(path: &Path) -> Result<Vec<Sample>, ProjectError> {
    let text = confine::read_regular(path).map_err(io_err(path))?;
    let mut samples = Vec::with_capacity(text.len() / 400);
    for (i, line) in text.split(|&b| b == b'\n').enumerate() {
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let bad = |message: String| ProjectError::BadSample {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        let sample: Sample = serde_json::from_slice(line).map_err(|e| bad(e.to_string()))?;
        check_sample(&sample).map_err(bad)?;
        samples.push(sample);
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_fixtures::{project_file, sample};

    #[test]
    fn create_then_open_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("p");
        let p = Project::create(&root, project_file(), &[sample("a"), sample("b")]).unwrap();
        assert_eq!(p.samples().len(), 2);
        let p = Project::open(&root).unwrap();
        assert_eq!(p.sample("b").unwrap().token, "b");
        assert_eq!(
            p.image_path(p.sample("a").unwrap()),
            root.join("images/img_val_0.jpg")
        );
        for sub in ["events", "masks", "drafts"] {
            assert!(root.join(sub).is_dir());
        }
    }

    #[test]
    fn an_unnamed_image_root_falls_back_to_main() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = sample("a");
        s.image_root = Some("regseg_test".into());
        let p = Project::create(dir.path(), project_file(), &[s]).unwrap();
        assert_eq!(
            p.image_path(p.sample("a").unwrap()),
            dir.path().join("images/img_val_0.jpg")
        );
    }

    #[test]
    fn newer_schema_is_refused_with_a_clear_message() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        Project::create(root, project_file(), &[sample("a")]).unwrap();
        let mut v: serde_json::Value =
            serde_json::from_slice(&fs::read(root.join(PROJECT_FILE)).unwrap()).unwrap();
        v["schema_version"] = 99.into();
        v["a_field_from_the_future"] = true.into();
        fs::write(root.join(PROJECT_FILE), v.to_string()).unwrap();
        let msg = Project::open(root).unwrap_err().to_string();
        assert!(
            msg.contains("schema version 99") && msg.contains("newer"),
            "{msg}"
        );
    }

    #[test]
    fn refuses_non_empty_folder_and_missing_project() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join("x"), "x").unwrap();
        assert!(matches!(
            Project::create(dir.path(), project_file(), &[]),
            Err(ProjectError::NotEmpty { .. })
        ));
        assert!(matches!(
            Project::open(dir.path()),
            Err(ProjectError::NotAProject { .. })
        ));
    }

    #[test]
    fn a_broken_sample_line_names_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        Project::create(dir.path(), project_file(), &[sample("a")]).unwrap();
        let p = dir.path().join(SAMPLES_FILE);
        let mut text = fs::read_to_string(&p).unwrap();
        text.push_str("{\"token\": 5}\n");
        fs::write(&p, text).unwrap();
        let msg = Project::open(dir.path()).unwrap_err().to_string();
        assert!(msg.contains("samples.jsonl: line 2"), "{msg}");
    }
}
