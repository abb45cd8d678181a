//! Where an export may be written, and how it lands there.
//!
//! - The target must not exist, be empty, or be a previous export of the same project
//!   (its `manifest.json` names the project, and it holds nothing the manifest does not
//!   list). Anything else is refused before a byte is written.
//! - Everything is written into a fresh staging folder beside the target
//!   (`.<name>.export-<pid>-<n>`, same file system), the manifest last; then the staging
//!   folder takes the target's place in one step (Linux `renameat2(RENAME_EXCHANGE)`; two
//!   renames elsewhere). A reader sees the old export or the new one, never a mix.
//! - The previous export is then removed file by file, only the files its manifest lists;
//!   anything else found there is left in place and reported.
//! - On an error the staging folder (ours alone) is removed; after a kill it stays, without
//!   a manifest, and `regseg export --verify` calls it incomplete.

use std::collections::HashSet;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::ExportError;
use super::manifest::{MANIFEST_FILE, Manifest, ProjectId};

/// What the target held before the export.
#[derive(Debug)]
enum Previous {
    Nothing,
    Empty,
    Export(Box<Manifest>),
}

/// A staging folder for one export, and where it will go.
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    target: PathBuf,
    previous: Previous,
    notes: Vec<String>,
    /// The target's export lock, held until the staging folder is committed or removed.
    _lock: ExportLock,
}

/// What committing did.
#[derive(Debug, Default)]
pub struct Committed {
    pub replaced_previous: bool,
    pub notes: Vec<String>,
}

/// The prefix of staging (and set-aside) folders for `target`: `.<name>.export-`.
pub fn staging_prefix(target: &Path) -> Option<String> {
    let name = target.file_name()?.to_string_lossy();
    Some(format!(".{name}.export-"))
}

/// The lock file an export into `target` holds (`.<name>.export.lock`, beside it).
pub fn lock_path(target: &Path) -> Option<PathBuf> {
    let name = target.file_name()?.to_string_lossy();
    Some(parent_of(target)?.join(format!(".{name}.export.lock")))
}

/// An export's hold on its target: an OS lock on `.<name>.export.lock`, which is removed
/// (while still locked) when the export ends, so nothing is left beside the target.
#[derive(Debug)]
pub struct ExportLock {
    path: PathBuf,
    _file: fs::File,
}

impl Drop for ExportLock {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

/// Takes the target's export lock: one export into a folder at a time. `Ok(None)`:
/// another process holds it.
fn try_lock(target: &Path) -> Result<Option<ExportLock>, ExportError> {
    let Some(path) = lock_path(target) else {
        return Ok(None);
    };
    // A holder removes the file when it is done; one who locked the removed file must
    // try again on the new one, or two exports would each hold "the" lock.
    for _ in 0..8 {
        let mut opts = fs::OpenOptions::new();
        opts.create(true).truncate(false).write(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.custom_flags(libc::O_NOFOLLOW);
        }
        let file = opts
            .open(&path)
            .map_err(ExportError::io(&path, "cannot create the export lock"))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => return Ok(None),
            Err(fs::TryLockError::Error(e)) => {
                return Err(ExportError::io(&path, "cannot take the export lock")(e));
            }
        }
        if same_file(&file, &path) {
            return Ok(Some(ExportLock { path, _file: file }));
        }
    }
    Ok(None)
}

#[cfg(unix)]
fn same_file(file: &fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &fs::File, path: &Path) -> bool {
    path.exists()
}

/// Whether an export into `target` is running now (another process holds its lock).
pub fn export_running(target: &Path) -> bool {
    let Some(path) = lock_path(target) else {
        return false;
    };
    let Ok(file) = fs::OpenOptions::new().read(true).open(&path) else {
        return false;
    };
    matches!(file.try_lock_shared(), Err(fs::TryLockError::WouldBlock))
}

/// Leftover folders of earlier, interrupted exports to `target`: staging folders (no
/// manifest: incomplete) and, from an export killed just after its swap, the previous
/// export set aside (a manifest: a complete copy of the old export). None while an export
/// into `target` is running: its staging folder is live.
pub fn interrupted_exports(target: &Path) -> Vec<PathBuf> {
    let (Some(prefix), Some(parent)) = (staging_prefix(target), parent_of(target)) else {
        return Vec::new();
    };
    if export_running(target) {
        return Vec::new();
    }
    interrupted_listing(&prefix, &parent)
}

fn interrupted_listing(prefix: &str, parent: &Path) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(parent) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    found.sort();
    found
}

/// What a folder [`interrupted_exports`] found holds, for people.
pub fn leftover_kind(dir: &Path) -> &'static str {
    if dir.join(MANIFEST_FILE).exists() {
        "a copy of the export it replaced, set aside and not removed; it can be removed"
    } else {
        "no manifest: incomplete; it can be removed"
    }
}

fn parent_of(target: &Path) -> Option<PathBuf> {
    let parent = target.parent()?;
    Some(if parent.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        parent.to_path_buf()
    })
}

fn unique() -> String {
    static N: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!(
        "{}-{}-{nanos}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

impl Staging {
    /// Checks the target against the rules and creates the staging folder.
    pub fn prepare(target: &Path, project: &ProjectId) -> Result<Staging, ExportError> {
        let not_a_folder = |what: &str| ExportError::NotAFolder {
            path: target.to_path_buf(),
            what: what.to_string(),
        };
        let (Some(prefix), Some(parent)) = (staging_prefix(target), parent_of(target)) else {
            return Err(not_a_folder("does not name a folder"));
        };
        let previous = match fs::symlink_metadata(target) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => Previous::Nothing,
            Err(e) => return Err(ExportError::io(target, "cannot look at the folder")(e)),
            Ok(m) if m.file_type().is_symlink() => {
                return Err(not_a_folder("is a symbolic link; name the folder itself"));
            }
            Ok(m) if !m.is_dir() => return Err(not_a_folder("is not a folder")),
            Ok(_) => check_previous(target, project)?,
        };
        fs::create_dir_all(&parent)
            .map_err(ExportError::io(&parent, "cannot create the folder"))?;
        let Some(lock) = try_lock(target)? else {
            return Err(ExportError::Busy {
                path: target.to_path_buf(),
                lock: lock_path(target).unwrap_or_default(),
            });
        };
        let notes = interrupted_listing(&prefix, &parent)
            .into_iter()
            .map(|p| {
                format!(
                    "{} was left by an interrupted export ({})",
                    p.display(),
                    leftover_kind(&p)
                )
            })
            .collect();
        let dir = parent.join(format!("{prefix}{}", unique()));
        fs::create_dir(&dir).map_err(ExportError::io(
            &dir,
            "cannot create the staging folder beside the target",
        ))?;
        Ok(Staging {
            dir,
            target: target.to_path_buf(),
            previous,
            notes,
            _lock: lock,
        })
    }

    /// The folder to write into.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Removes the staging folder (only ever our own, made fresh by `prepare`).
    pub fn abort(self) {
        let _ = fs::remove_dir_all(&self.dir);
    }

    /// Puts the finished staging folder in the target's place and removes the previous
    /// export's files.
    pub fn commit(self) -> Result<Committed, ExportError> {
        // The lock is held until this returns: the old export is gone by then.
        let Staging {
            dir,
            target,
            previous,
            mut notes,
            _lock,
        } = self;
        let parent = parent_of(&target).unwrap_or_else(|| PathBuf::from("."));
        // Where the previous contents are once the new export is in place.
        let old = match &previous {
            Previous::Nothing => {
                if let Err(e) = fs::rename(&dir, &target) {
                    let _ = fs::remove_dir_all(&dir);
                    return Err(ExportError::io(
                        &target,
                        "cannot move the finished export here",
                    )(e));
                }
                None
            }
            Previous::Empty | Previous::Export(_) => match exchange(&dir, &target) {
                Ok(()) => Some(dir.clone()),
                Err(e) if exchange_unsupported(&e) => {
                    let aside = parent.join(format!(
                        "{}old-{}",
                        staging_prefix(&target).unwrap_or_default(),
                        unique()
                    ));
                    if let Err(e) = fs::rename(&target, &aside) {
                        let _ = fs::remove_dir_all(&dir);
                        return Err(ExportError::io(
                            &target,
                            "cannot move the previous export aside",
                        )(e));
                    }
                    if let Err(e) = fs::rename(&dir, &target) {
                        let _ = fs::rename(&aside, &target);
                        let _ = fs::remove_dir_all(&dir);
                        return Err(ExportError::io(
                            &target,
                            "cannot move the finished export here",
                        )(e));
                    }
                    Some(aside)
                }
                Err(e) => {
                    let _ = fs::remove_dir_all(&dir);
                    return Err(ExportError::io(
                        &target,
                        "cannot swap in the finished export",
                    )(e));
                }
            },
        };
        let _ = regseg_core::atomic_file::sync_dir(&parent);
        let replaced_previous = matches!(previous, Previous::Export(_));
        if let Some(old) = old {
            let manifest = match previous {
                Previous::Export(m) => Some(m),
                _ => None,
            };
            if let Some(left) = remove_previous(&old, manifest.as_deref()) {
                notes.push(left);
            }
        }
        Ok(Committed {
            replaced_previous,
            notes,
        })
    }
}

/// Refuses a non-empty target that is not a previous export of `project` holding only
/// what its manifest lists.
fn check_previous(target: &Path, project: &ProjectId) -> Result<Previous, ExportError> {
    let mut entries =
        fs::read_dir(target).map_err(ExportError::io(target, "cannot read the folder"))?;
    if entries.next().is_none() {
        return Ok(Previous::Empty);
    }
    let refuse = |why: String| ExportError::NotEmpty {
        path: target.to_path_buf(),
        why,
    };
    let manifest_path = target.join(MANIFEST_FILE);
    let bytes = match fs::read(&manifest_path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let mut some = list_some(target);
            some.truncate(3);
            return Err(refuse(format!(
                "it has no {MANIFEST_FILE}; it holds {}",
                some.join(", ")
            )));
        }
        Err(e) => return Err(ExportError::io(&manifest_path, "cannot read")(e)),
    };
    let manifest = Manifest::parse(&bytes)
        .map_err(|why| refuse(format!("its {MANIFEST_FILE} cannot be used: {why}")))?;
    if manifest.project != *project {
        return Err(refuse(format!(
            "it is an export of project {:?} (created {}), not of {:?} (created {})",
            manifest.project.name, manifest.project.created, project.name, project.created
        )));
    }
    let foreign = foreign_entries(target, &manifest);
    if !foreign.is_empty() {
        let n = foreign.len();
        let shown: Vec<&str> = foreign.iter().take(5).map(String::as_str).collect();
        return Err(refuse(format!(
            "it is an export of this project, but {n} file(s) in it are not part of that export: {}{}",
            shown.join(", "),
            if n > 5 { ", …" } else { "" }
        )));
    }
    Ok(Previous::Export(Box::new(manifest)))
}

fn list_some(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// Every entry under `root` that is neither the manifest, a file it lists, nor a folder on
/// the way to one (relative, `/`-separated, sorted).
fn foreign_entries(root: &Path, manifest: &Manifest) -> Vec<String> {
    let files: HashSet<&str> = manifest.files.iter().map(|f| f.path.as_str()).collect();
    let mut dirs: HashSet<String> = HashSet::new();
    for f in &manifest.files {
        let mut p = f.path.as_str();
        while let Some(i) = p.rfind('/') {
            p = &p[..i];
            dirs.insert(p.to_string());
        }
    }
    let mut foreign = Vec::new();
    let mut stack = vec![(root.to_path_buf(), String::new())];
    while let Some((dir, rel)) = stack.pop() {
        let Ok(rd) = fs::read_dir(&dir) else {
            foreign.push(if rel.is_empty() { ".".into() } else { rel });
            continue;
        };
        for e in rd.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
            if is_dir && dirs.contains(&r) {
                stack.push((e.path(), r));
            } else if is_dir || !(files.contains(r.as_str()) || r == MANIFEST_FILE) {
                foreign.push(r);
            }
        }
    }
    foreign.sort();
    foreign
}

/// Removes what the previous export's manifest lists from `old` (where it now lies), then
/// its emptied folders. Returns a note when something else was left there.
fn remove_previous(old: &Path, manifest: Option<&Manifest>) -> Option<String> {
    if let Some(m) = manifest {
        let mut dirs: Vec<PathBuf> = Vec::new();
        for f in &m.files {
            // Parsing checked every path; a link on the way out is not followed either.
            let Ok(p) = regseg_core::confine::join_confined(old, &f.path) else {
                continue;
            };
            let _ = fs::remove_file(&p);
            if let Some(parent) = p.parent()
                && parent != old
            {
                dirs.push(parent.to_path_buf());
            }
        }
        let _ = fs::remove_file(old.join(MANIFEST_FILE));
        // Deepest first, each once; only empty folders go.
        dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        dirs.dedup();
        for d in dirs {
            let mut d = d.as_path();
            while d != old {
                if fs::remove_dir(d).is_err() {
                    break;
                }
                match d.parent() {
                    Some(p) => d = p,
                    None => break,
                }
            }
        }
    }
    match fs::remove_dir(old) {
        Ok(()) => None,
        Err(_) if !old.exists() => None,
        Err(_) => Some(format!(
            "the previous export held files it did not list (added after the check); they were \
             kept in {}",
            old.display()
        )),
    }
}

#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let ca = CString::new(a.as_os_str().as_bytes())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "path holds a NUL byte"))?;
    let cb = CString::new(b.as_os_str().as_bytes())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "path holds a NUL byte"))?;
    // SAFETY: both are valid NUL-terminated strings that outlive the call.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> io::Result<()> {
    Err(io::Error::from(io::ErrorKind::Unsupported))
}

/// Errors after which two plain renames are tried instead of the exchange.
fn exchange_unsupported(e: &io::Error) -> bool {
    #[cfg(target_os = "linux")]
    if matches!(
        e.raw_os_error(),
        Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP)
    ) {
        return true;
    }
    e.kind() == io::ErrorKind::Unsupported
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::manifest::FileEntry;

    fn id() -> ProjectId {
        ProjectId {
            name: "p".into(),
            created: "2026-12-13T00:00:00Z".into(),
        }
    }

    fn manifest(files: &[&str]) -> Manifest {
        let bytes = br#"{"format":"regseg-export","manifest_version":1,"tool":{"name":"regseg","version":"0"},
            "project":{"name":"p","created":"2026-12-13T00:00:00Z"},"state_digest":"",
            "options":{"formats":[],"splits":[],"include":"accepted","images":"none",
            "on_missing_image":"fail","indices":"dense"},
            "counts":{"samples":0,"per_split":{},"per_category":{},"per_split_category":{}},
            "skipped":[],"files":[]}"#;
        let mut m = Manifest::parse(bytes).unwrap();
        m.files = files
            .iter()
            .map(|p| FileEntry {
                path: p.to_string(),
                size: 0,
                sha256: String::new(),
                link: None,
            })
            .collect();
        m
    }

    #[test]
    fn swaps_in_and_removes_only_listed_files() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("out");
        fs::create_dir_all(target.join("a/b")).unwrap();
        fs::write(target.join("a/b/x.png"), "x").unwrap();
        fs::write(target.join("top.json"), "t").unwrap();
        let m = manifest(&["a/b/x.png", "top.json"]);
        fs::write(target.join(MANIFEST_FILE), m.to_bytes()).unwrap();
        let s = Staging::prepare(&target, &id()).unwrap();
        fs::write(s.dir().join("new.json"), "n").unwrap();
        let c = s.commit().unwrap();
        assert!(c.replaced_previous, "{c:?}");
        assert_eq!(list_some(&target), ["new.json"]);
        assert_eq!(
            list_some(tmp.path()),
            ["out"],
            "no staging or old folder left"
        );
    }

    #[test]
    fn refuses_foreign_files_other_projects_and_files() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("out");
        fs::create_dir_all(&target).unwrap();
        fs::write(target.join("notes.txt"), "mine").unwrap();
        let e = Staging::prepare(&target, &id()).unwrap_err().to_string();
        assert!(
            e.contains("no manifest.json") && e.contains("notes.txt"),
            "{e}"
        );

        let m = manifest(&[]);
        fs::write(target.join(MANIFEST_FILE), m.to_bytes()).unwrap();
        let e = Staging::prepare(&target, &id()).unwrap_err().to_string();
        assert!(e.contains("not part of that export: notes.txt"), "{e}");

        let other = ProjectId {
            name: "q".into(),
            created: "x".into(),
        };
        fs::remove_file(target.join("notes.txt")).unwrap();
        let e = Staging::prepare(&target, &other).unwrap_err().to_string();
        assert!(e.contains("an export of project \"p\""), "{e}");

        let file = tmp.path().join("file");
        fs::write(&file, "f").unwrap();
        let e = Staging::prepare(&file, &id()).unwrap_err().to_string();
        assert!(e.contains("is not a folder"), "{e}");
        assert_eq!(list_some(tmp.path()), ["file", "out"], "nothing created");
    }

    #[test]
    fn an_empty_target_is_replaced_and_abort_leaves_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("out");
        fs::create_dir(&target).unwrap();
        let s = Staging::prepare(&target, &id()).unwrap();
        s.abort();
        assert_eq!(list_some(tmp.path()), ["out"]);
        let s = Staging::prepare(&target, &id()).unwrap();
        fs::write(s.dir().join("f"), "f").unwrap();
        let c = s.commit().unwrap();
        assert!(!c.replaced_previous);
        assert_eq!(list_some(&target), ["f"]);
        assert_eq!(list_some(tmp.path()), ["out"]);
    }
}
