//! The embedded sample project (`dataset/sample/`) and the working copy the app opens,
//! so the repository's copy stays pristine.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::project::{Project, Role};
use super::workflow::Workflow;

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
    Path::new(env!("CARGO_MANIFEST_DIR")).join("dataset/sample")
}

/// Why there is no data home: the variable that named it (or none) and its value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "no data home for regseg's secret keys and caches: {why}; set REGSEG_HOME (or \
     XDG_DATA_HOME, or HOME) to an absolute folder (nothing was written)"
)]
pub struct DataHomeError {
    pub why: String,
}

/// regseg's per-user data folder: `$REGSEG_HOME`, `$XDG_DATA_HOME/regseg`, or
/// `~/.local/share/regseg`. It holds secret keys, so an empty or relative value (which
/// would put them in whatever folder regseg runs from) is an error, never `.`.
pub fn data_home() -> Result<PathBuf, DataHomeError> {
    data_home_from(|name| std::env::var_os(name))
}

/// [`data_home`] over the variables `var` gives.
fn data_home_from(
    var: impl Fn(&str) -> Option<std::ffi::OsString>,
) -> Result<PathBuf, DataHomeError> {
    let absolute = |name: &str, value: std::ffi::OsString| {
        let dir = PathBuf::from(&value);
        if value.is_empty() {
            Err(DataHomeError {
                why: format!("{name} is set but empty"),
            })
        } else if !dir.is_absolute() {
            Err(DataHomeError {
                why: format!(
                    "{name} is the relative path {:?}",
                    dir.display().to_string()
                ),
            })
        } else {
            Ok(dir)
        }
    };
    if let Some(dir) = var("REGSEG_HOME") {
        return absolute("REGSEG_HOME", dir);
    }
    if let Some(dir) = var("XDG_DATA_HOME") {
        return Ok(absolute("XDG_DATA_HOME", dir)?.join("regseg"));
    }
    match var("HOME") {
        Some(home) => Ok(absolute("HOME", home)?.join(".local/share/regseg")),
        None => Err(DataHomeError {
            why: "none of REGSEG_HOME, XDG_DATA_HOME and HOME is set".into(),
        }),
    }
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
    fn an_empty_or_relative_data_home_is_an_error_naming_what_to_set() {
        let with = |vars: &[(&str, &str)]| {
            let vars: Vec<(String, String)> = vars
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            data_home_from(move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.into()))
        };
        for vars in [
            &[("REGSEG_HOME", ""), ("HOME", "/home/u")][..],
            &[("REGSEG_HOME", "rel/dir")],
            &[("XDG_DATA_HOME", ""), ("HOME", "/home/u")],
            &[("XDG_DATA_HOME", "share")],
            &[("HOME", "")],
            &[("HOME", ".")],
            &[],
        ] {
            let err = with(vars).unwrap_err().to_string();
            assert!(
                err.contains("set REGSEG_HOME") && err.contains("absolute"),
                "{vars:?}: {err}"
            );
        }
        assert_eq!(
            with(&[("REGSEG_HOME", "/d"), ("HOME", "")]).unwrap(),
            PathBuf::from("/d")
        );
        assert_eq!(
            with(&[("XDG_DATA_HOME", "/x")]).unwrap(),
            PathBuf::from("/x/regseg")
        );
        assert_eq!(
            with(&[("HOME", "/home/u")]).unwrap(),
            PathBuf::from("/home/u/.local/share/regseg")
        );
    }

    #[test]
    fn missing_bundle_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = ensure_working_copy(&dir.path().join("nope"), &dir.path().join("d")).unwrap_err();
        assert!(err.to_string().contains("sample project is not there"));
    }
}
