//! `regseg export --verify DIR`: re-reads an export and checks it against its manifest:
//! every listed file present with its size and SHA-256 (a link pointing where it did, at
//! content with the recorded hash), and nothing unlisted. No manifest means the export
//! never finished: incomplete.

use std::collections::HashSet;
use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};

use super::manifest::{FileEntry, MANIFEST_FILE, Manifest, ProjectId};
use super::target_dir::{interrupted_exports, leftover_kind};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerifyStatus {
    /// Every file as the manifest says, nothing else.
    Complete,
    /// No manifest: the export did not finish (or the folder is not an export).
    Incomplete,
    /// Files missing, changed or added since the export.
    Damaged,
    /// There is a manifest, but it is not a regseg export's, or cannot be read.
    NotAnExport,
    /// The folder does not exist.
    Missing,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ChangedFile {
    pub path: String,
    pub problem: String,
}

/// What the manifest says about the export, for the report.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ExportSummary {
    pub tool_version: String,
    pub project: ProjectId,
    pub formats: Vec<String>,
    pub samples: usize,
    pub state_digest: String,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct VerifyReport {
    pub dir: PathBuf,
    pub status: VerifyStatus,
    pub message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub export: Option<ExportSummary>,
    /// Files checked against the manifest.
    pub checked: usize,
    pub missing: Vec<String>,
    pub changed: Vec<ChangedFile>,
    /// Files in the folder that the manifest does not list.
    pub extra: Vec<String>,
    /// Staging folders of interrupted exports beside this one.
    pub interrupted: Vec<PathBuf>,
}

impl VerifyReport {
    pub fn is_complete(&self) -> bool {
        self.status == VerifyStatus::Complete
    }

    pub fn to_text(&self) -> String {
        let mut t = format!("{}: {}\n", self.dir.display(), self.message);
        if let Some(e) = &self.export {
            t += &format!(
                "  {} sample(s) as {} from project {:?}, regseg {}, state digest {}\n",
                e.samples,
                e.formats.join(" + "),
                e.project.name,
                e.tool_version,
                e.state_digest
            );
        }
        for m in self.missing.iter().take(20) {
            t += &format!("  missing: {m}\n");
        }
        for c in self.changed.iter().take(20) {
            t += &format!("  changed: {}: {}\n", c.path, c.problem);
        }
        for x in self.extra.iter().take(20) {
            t += &format!("  not in the manifest: {x}\n");
        }
        let shown =
            self.missing.len().min(20) + self.changed.len().min(20) + self.extra.len().min(20);
        let all = self.missing.len() + self.changed.len() + self.extra.len();
        if all > shown {
            t += &format!("  … and {} more (--json lists all)\n", all - shown);
        }
        for p in &self.interrupted {
            t += &format!(
                "  an interrupted export left {} ({})\n",
                p.display(),
                leftover_kind(p)
            );
        }
        t
    }
}

fn report(dir: &Path, status: VerifyStatus, message: String) -> VerifyReport {
    VerifyReport {
        dir: dir.to_path_buf(),
        status,
        message,
        export: None,
        checked: 0,
        missing: Vec::new(),
        changed: Vec::new(),
        extra: Vec::new(),
        interrupted: interrupted_exports(dir),
    }
}

/// Checks the export in `dir` against its manifest. Never fails: every problem is in the
/// report's status and lists.
pub fn verify(dir: &Path) -> VerifyReport {
    match fs::metadata(dir) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return report(
                dir,
                VerifyStatus::Missing,
                "no export here (the folder does not exist)".into(),
            );
        }
        Err(e) => {
            return report(
                dir,
                VerifyStatus::NotAnExport,
                format!("cannot read the folder: {e}"),
            );
        }
        Ok(m) if !m.is_dir() => {
            return report(dir, VerifyStatus::NotAnExport, "not a folder".into());
        }
        Ok(_) => {}
    }
    let bytes = match fs::read(dir.join(MANIFEST_FILE)) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return report(
                dir,
                VerifyStatus::Incomplete,
                format!(
                    "incomplete export: no {MANIFEST_FILE} (the export did not finish, or this \
                     folder is not an export)"
                ),
            );
        }
        Err(e) => {
            return report(
                dir,
                VerifyStatus::NotAnExport,
                format!("cannot read {MANIFEST_FILE}: {e}"),
            );
        }
    };
    let manifest = match Manifest::parse(&bytes) {
        Ok(m) => m,
        Err(why) => {
            return report(
                dir,
                VerifyStatus::NotAnExport,
                format!("{MANIFEST_FILE}: {why}"),
            );
        }
    };
    let self_check = Manifest::self_check(&bytes);
    let problems: Vec<Option<Result<(), String>>> = manifest
        .files
        .par_iter()
        .map(|f| check_file(dir, f))
        .collect();
    let mut r = report(dir, VerifyStatus::Complete, String::new());
    r.checked = manifest.files.len();
    for (f, p) in manifest.files.iter().zip(problems) {
        match p {
            None => r.missing.push(f.path.clone()),
            Some(Err(problem)) => r.changed.push(ChangedFile {
                path: f.path.clone(),
                problem,
            }),
            Some(Ok(())) => {}
        }
    }
    if let Err(problem) = self_check {
        r.changed.push(ChangedFile {
            path: MANIFEST_FILE.into(),
            problem,
        });
    }
    let listed: HashSet<&str> = manifest.files.iter().map(|f| f.path.as_str()).collect();
    r.extra = unlisted(dir, &listed);
    r.export = Some(ExportSummary {
        tool_version: manifest.tool.version.clone(),
        project: manifest.project.clone(),
        formats: manifest.options.formats.clone(),
        samples: manifest.counts.samples,
        state_digest: manifest.state_digest.clone(),
    });
    if r.missing.is_empty() && r.changed.is_empty() && r.extra.is_empty() {
        r.message = format!(
            "complete export: {} file(s) match the manifest",
            manifest.files.len() + 1
        );
    } else {
        r.status = VerifyStatus::Damaged;
        r.message = format!(
            "damaged export: {} missing, {} changed, {} not in the manifest (of {} listed)",
            r.missing.len(),
            r.changed.len(),
            r.extra.len(),
            manifest.files.len()
        );
    }
    r
}

/// `None` when the file is missing; `Some(Err(why))` when it differs.
fn check_file(dir: &Path, f: &FileEntry) -> Option<Result<(), String>> {
    let rel = Path::new(&f.path);
    if rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return Some(Err("the manifest names a path outside the export".into()));
    }
    let path = dir.join(rel);
    let meta = match fs::symlink_metadata(&path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return None,
        Err(e) => return Some(Err(format!("cannot read: {e}"))),
    };
    let is_link = meta.file_type().is_symlink();
    match (&f.link, is_link) {
        (Some(target), true) => match fs::read_link(&path) {
            Ok(t) if t == Path::new(target) => {}
            Ok(t) => {
                return Some(Err(format!(
                    "the link points at {}, not {target}",
                    t.display()
                )));
            }
            Err(e) => return Some(Err(format!("cannot read the link: {e}"))),
        },
        (Some(_), false) => return Some(Err("should be a link, is a file".into())),
        (None, true) => return Some(Err("should be a file, is a link".into())),
        (None, false) if !meta.is_file() => return Some(Err("is not a file".into())),
        (None, false) if meta.len() != f.size => {
            return Some(Err(format!(
                "{} bytes, the manifest says {}",
                meta.len(),
                f.size
            )));
        }
        (None, false) => {}
    }
    Some(match hash_file(&path) {
        Err(e) => Err(format!("cannot read: {e}")),
        Ok((size, _)) if size != f.size => {
            Err(format!("{size} bytes, the manifest says {}", f.size))
        }
        Ok((_, sha)) if sha != f.sha256 => Err(format!(
            "content changed (SHA-256 {sha}, the manifest says {})",
            f.sha256
        )),
        Ok(_) => Ok(()),
    })
}

fn hash_file(path: &Path) -> io::Result<(u64, String)> {
    let mut file = fs::File::open(path)?;
    let mut h = Sha256::new();
    let n = io::copy(&mut file, &mut h)?;
    Ok((n, hex::encode(h.finalize())))
}

/// Files and links under `dir` that are not listed (nor the manifest itself).
fn unlisted(dir: &Path, listed: &HashSet<&str>) -> Vec<String> {
    let mut extra = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, rel)) = stack.pop() {
        let Ok(rd) = fs::read_dir(&d) else { continue };
        for e in rd.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push((e.path(), r));
            } else if !listed.contains(r.as_str()) && r != MANIFEST_FILE {
                extra.push(r);
            }
        }
    }
    extra.sort();
    extra
}
