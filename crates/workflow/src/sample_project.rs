//! The embedded sample project (`dataset/sample/`) and the working copy the app opens,
//! so the repository's copy stays pristine.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::Workflow;
use regseg_core::project::{Project, Role};

/// The sample project's name in its `project.json` (`regseg synth --demo-project` writes
/// it).
pub const PROJECT_NAME: &str = "sample (synthetic scenes)";

/// Who a newcomer is on the sample project when nobody says: one of its annotators, so the
/// first window can paint and submit.
pub const NEWCOMER: &str = "ana";

/// Whether `project` is (a copy of) the sample project.
pub fn is_sample(project: &Project) -> bool {
    project.file.name == PROJECT_NAME
}

/// Who the app opens `project` as: `explicit` (`--user`), else who last worked on it here
/// (`remembered`), else the login name (`login`, `$USER`) if it is on the roster; on the
/// sample project, else [`NEWCOMER`]; else the login name (or `annotator`), who opens
/// read-only and is offered the roster's names.
pub fn user_to_open_as(
    project: &Project,
    explicit: Option<&str>,
    remembered: Option<&str>,
    login: Option<&str>,
) -> String {
    let given = |u: Option<&str>| {
        u.map(str::trim)
            .filter(|u| !u.is_empty())
            .map(str::to_string)
    };
    if let Some(u) = given(explicit).or_else(|| given(remembered)) {
        return u;
    }
    let login = given(login);
    let members = members(project);
    if let Some(u) = login
        .as_ref()
        .filter(|u| members.iter().any(|(m, _)| m == *u))
    {
        return u.clone();
    }
    let annotator = |name: &str| {
        members
            .iter()
            .any(|(m, roles)| m == name && roles.contains(&Role::Annotator))
    };
    if is_sample(project) && annotator(NEWCOMER) {
        return NEWCOMER.to_string();
    }
    login.unwrap_or_else(|| "annotator".into())
}

/// The roster as the project's logs leave it (members with at least one role), or empty
/// when the logs cannot be read.
pub fn members(project: &Project) -> Vec<(String, Vec<Role>)> {
    Workflow::open(project, None)
        .map(|wf| {
            wf.state()
                .roster
                .iter()
                .filter(|(_, roles)| !roles.is_empty())
                .map(|(name, roles)| (name.clone(), roles.iter().copied().collect()))
                .collect()
        })
        .unwrap_or_default()
}

/// Where the repository's sample project is: `$REGSEG_SAMPLE_DIR`, else `dataset/sample`
/// beside the executable's repository (the build's source tree).
pub fn bundled_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("REGSEG_SAMPLE_DIR") {
        return PathBuf::from(dir);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../dataset/sample")
}

/// Copies the bundled sample project to `dest` unless a copy is already there (work done
/// in it is kept). Returns `dest`.
pub fn ensure_working_copy(bundled: &Path, dest: &Path) -> io::Result<PathBuf> {
    if dest.join("project.json").is_file() {
        return Ok(dest.to_path_buf());
    }
    if !bundled.join("project.json").is_file() {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            format!(
                "{}: the sample project is not there (no project.json)",
                bundled.display()
            ),
        ));
    }
    // Copy beside, then rename: an interrupted copy never looks like a project.
    let partial = dest.with_extension("partial");
    if partial.exists() {
        fs::remove_dir_all(&partial)?;
    }
    copy_tree(bundled, &partial)?;
    if let Some(parent) = dest.parent() {
        fs::create_dir_all(parent)?;
    }
    fs::rename(&partial, dest)?;
    Ok(dest.to_path_buf())
}

fn copy_tree(from: &Path, to: &Path) -> io::Result<()> {
    fs::create_dir_all(to)?;
    for entry in fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            fs::copy(entry.path(), &target)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_once_and_keeps_later_work() {
        let dir = tempfile::tempdir().unwrap();
        let bundled = dir.path().join("bundled");
        fs::create_dir_all(bundled.join("samples")).unwrap();
        fs::write(bundled.join("project.json"), "{}").unwrap();
        fs::write(bundled.join("samples/samples.jsonl"), "").unwrap();
        let dest = dir.path().join("home/sample");
        ensure_working_copy(&bundled, &dest).unwrap();
        assert!(dest.join("samples/samples.jsonl").is_file());
        fs::write(dest.join("events.txt"), "work").unwrap();
        ensure_working_copy(&bundled, &dest).unwrap();
        assert!(
            dest.join("events.txt").is_file(),
            "a second call must not replace the copy"
        );
        assert!(!bundled.join("events.txt").exists());
    }

    #[test]
    fn missing_bundle_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = ensure_working_copy(&dir.path().join("nope"), &dir.path().join("d")).unwrap_err();
        assert!(err.to_string().contains("sample project is not there"));
    }
}
