//! The one path-confinement rule for everything read or written under a root (a project,
//! an image folder, an export target): a stored path is relative, has no `..`, `.` or
//! empty part, no backslash or NUL, and no symbolic link on the way leads out of the
//! root; a file read is a regular file (not a FIFO, a device or a socket, which could
//! block or never end).

use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

/// A path that breaks the rule: where, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {why}", path.display())]
pub struct PathError {
    pub path: PathBuf,
    pub why: String,
}

impl PathError {
    fn new(path: impl Into<PathBuf>, why: impl Into<String>) -> PathError {
        PathError {
            path: path.into(),
            why: why.into(),
        }
    }
}

/// Checks a `/`-separated relative path as stored in project data (an image name, a
/// manifest entry). Says why when it is not one.
pub fn check_relative(rel: &str) -> Result<(), String> {
    if rel.is_empty() {
        return Err("the path is empty".into());
    }
    if rel.contains('\0') {
        return Err("the path contains a NUL byte".into());
    }
    if rel.contains('\\') {
        return Err("the path contains a backslash (paths are '/'-separated)".into());
    }
    if rel.starts_with('/') || Path::new(rel).is_absolute() {
        return Err("the path is absolute; only paths inside the folder are allowed".into());
    }
    for part in rel.split('/') {
        match part {
            "" => return Err("the path has an empty part ('//' or a trailing '/')".into()),
            "." | ".." => {
                return Err(format!(
                    "the path has a {part:?} part; only paths inside the folder are allowed"
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// `root/rel`, once `rel` passes [`check_relative`] and no symbolic link on the way out
/// of `root` leads outside it (links that stay inside are fine).
pub fn join_confined(root: &Path, rel: &str) -> Result<PathBuf, PathError> {
    check_relative(rel).map_err(|why| PathError::new(root.join(rel), why))?;
    let path = root.join(rel);
    let mut walked = root.to_path_buf();
    for part in Path::new(rel).components() {
        let Component::Normal(name) = part else {
            unreachable!("check_relative allows only normal parts")
        };
        walked.push(name);
        match fs::symlink_metadata(&walked) {
            Ok(m) if m.file_type().is_symlink() => {
                let (Ok(real), Ok(real_root)) = (fs::canonicalize(&walked), fs::canonicalize(root))
                else {
                    return Err(PathError::new(
                        &walked,
                        "a symbolic link that does not resolve; not followed",
                    ));
                };
                if !real.starts_with(&real_root) {
                    return Err(PathError::new(
                        &walked,
                        format!(
                            "a symbolic link to {}, outside {}; not followed",
                            real.display(),
                            root.display()
                        ),
                    ));
                }
            }
            Ok(_) => {}
            // Nothing further exists: no link can be on the rest of the way.
            Err(e) if e.kind() == io::ErrorKind::NotFound => break,
            Err(e) => return Err(PathError::new(&walked, e.to_string())),
        }
    }
    Ok(path)
}

/// [`join_confined`], and the result must be an existing regular file.
pub fn regular_file_in(root: &Path, rel: &str) -> Result<PathBuf, PathError> {
    let path = join_confined(root, rel)?;
    match fs::metadata(&path) {
        Ok(m) if m.is_file() => Ok(path),
        Ok(m) => Err(PathError::new(&path, not_regular(&m))),
        Err(e) => Err(PathError::new(&path, e.to_string())),
    }
}

/// Checks that `path` itself (not what a link points at) is a regular file, or absent.
/// Returns whether it exists.
pub fn regular_or_absent(path: &Path) -> Result<bool, PathError> {
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(PathError::new(
            path,
            "a symbolic link; only regular files are read or written here",
        )),
        Ok(m) if m.is_file() => Ok(true),
        Ok(m) => Err(PathError::new(path, not_regular(&m))),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(PathError::new(path, e.to_string())),
    }
}

/// Reads a file that must be a regular file itself (not a link to one, not a special
/// file: `/dev/zero` would never end).
pub fn read_regular(path: &Path) -> io::Result<Vec<u8>> {
    match regular_or_absent(path) {
        Ok(true) => fs::read(path),
        Ok(false) => Err(io::Error::new(io::ErrorKind::NotFound, "no such file")),
        Err(e) => Err(io::Error::new(io::ErrorKind::InvalidData, e.why)),
    }
}

fn not_regular(m: &fs::Metadata) -> String {
    let what = if m.is_dir() {
        "a folder"
    } else {
        "a special file (FIFO, device or socket)"
    };
    format!("{what}, not a regular file")
}

/// Whether `inner` is `outer` or lies inside it, comparing resolved paths (the deepest
/// existing ancestor of each is resolved, so a target that does not exist yet is handled).
pub fn is_within(inner: &Path, outer: &Path) -> bool {
    let (Some(i), Some(o)) = (
        resolve_existing_prefix(inner),
        resolve_existing_prefix(outer),
    ) else {
        return false;
    };
    i.starts_with(o)
}

/// The path with its deepest existing ancestor canonicalised and the rest appended.
fn resolve_existing_prefix(path: &Path) -> Option<PathBuf> {
    let abs = std::path::absolute(path).ok()?;
    let mut existing = abs.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(real) = fs::canonicalize(existing) {
            let mut out = real;
            for part in rest.iter().rev() {
                out.push(part);
            }
            return Some(out);
        }
        rest.push(existing.file_name()?.to_os_string());
        existing = existing.parent()?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_inside_pass_and_escapes_fail() {
        for ok in ["a.jpg", "imgs/a.jpg", "x/y/z.png", "..a", "a..b"] {
            check_relative(ok).unwrap();
        }
        for bad in [
            "",
            "/etc/hostname",
            "../../../../etc/hostname",
            "a/../b",
            "./a",
            "a//b",
            "a/",
            "a\\b",
            "a\0b",
        ] {
            assert!(check_relative(bad).is_err(), "{bad:?}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_link_leaving_the_root_is_refused_and_one_inside_is_allowed() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("root");
        fs::create_dir_all(root.join("real")).unwrap();
        fs::write(root.join("real/a.jpg"), "a").unwrap();
        fs::write(dir.path().join("secret"), "s").unwrap();
        std::os::unix::fs::symlink(dir.path().join("secret"), root.join("out.jpg")).unwrap();
        std::os::unix::fs::symlink(dir.path(), root.join("up")).unwrap();
        std::os::unix::fs::symlink(root.join("real"), root.join("inside")).unwrap();
        let e = regular_file_in(&root, "out.jpg").unwrap_err();
        assert!(e.why.contains("outside"), "{e}");
        let e = regular_file_in(&root, "up/secret").unwrap_err();
        assert!(e.why.contains("outside"), "{e}");
        assert_eq!(
            regular_file_in(&root, "inside/a.jpg").unwrap(),
            root.join("inside/a.jpg")
        );
        let e = regular_file_in(&root, "real").unwrap_err();
        assert!(e.why.contains("folder"), "{e}");
        assert!(join_confined(&root, "missing/x.png").is_ok());
        assert!(regular_or_absent(&root.join("out.jpg")).is_err());
        assert!(!regular_or_absent(&root.join("nope")).unwrap());
        assert!(regular_or_absent(&root.join("real/a.jpg")).unwrap());
    }

    #[test]
    fn within_compares_resolved_paths_even_for_new_folders() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p");
        fs::create_dir_all(p.join("events")).unwrap();
        assert!(is_within(&p.join("events/zz.jsonl"), &p));
        assert!(is_within(&p.join("new/deeper"), &p));
        assert!(is_within(&p.join("events/../x"), &p));
        assert!(!is_within(&dir.path().join("out"), &p));
        assert!(is_within(&p, dir.path()));
    }
}
