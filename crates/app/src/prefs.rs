//! What the app remembers between runs: the last and recent projects, who worked in each,
//! the overlay colour. One small JSON file in regseg's data folder.
//!
//! Preferences are a convenience: a missing file is the defaults, and a damaged one is the
//! defaults plus a warning, never a reason not to start.

use std::collections::BTreeMap;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use regseg_core::atomic_file::write_atomic;

/// How many recent projects are kept.
pub const MAX_RECENT: usize = 10;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
// Fields missing from an older file take their defaults; unknown ones are ignored.
#[serde(default)]
pub struct Prefs {
    pub last_project: Option<PathBuf>,
    /// Most recent first, at most [`MAX_RECENT`], no duplicates.
    pub recent: Vec<PathBuf>,
    /// The user last chosen for each project, keyed by the project's (canonical) path.
    pub users: BTreeMap<String, String>,
    pub overlay_rgba: Option<[u8; 4]>,
    /// The brush and eraser radius in image pixels, as last left.
    pub brush_radius: Option<f32>,
}

impl Prefs {
    /// `<data home>/app-prefs.json`.
    pub fn path() -> Result<PathBuf, regseg_core::data_home::DataHomeError> {
        Ok(regseg_core::data_home::data_home()?.join("app-prefs.json"))
    }

    /// Reads `path`. A missing file gives the defaults and no warning; an unreadable or
    /// corrupt one gives the defaults and a warning naming the file and the problem.
    pub fn load(path: &Path) -> (Prefs, Option<String>) {
        let bytes = match fs::read(path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return (Prefs::default(), None),
            Err(e) => {
                let warning = format!(
                    "{}: cannot read the app preferences ({e}); using defaults",
                    path.display()
                );
                return (Prefs::default(), Some(warning));
            }
        };
        match serde_json::from_slice::<Prefs>(&bytes) {
            Ok(mut prefs) => {
                // A hand-edited file may break the list's rules; keep them true.
                prefs.recent = dedupe(std::mem::take(&mut prefs.recent));
                (prefs, None)
            }
            Err(e) => {
                let warning = format!(
                    "{}: the app preferences are not valid ({e}); using defaults (the file is replaced on the next save)",
                    path.display()
                );
                (Prefs::default(), Some(warning))
            }
        }
    }

    /// Writes atomically to `path`, creating its folder.
    pub fn save(&self, path: &Path) -> Result<(), String> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir)
                .map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
        }
        let json = serde_json::to_vec_pretty(self)
            .map_err(|e| format!("{}: cannot write the app preferences: {e}", path.display()))?;
        write_atomic(path, &json)
            .map_err(|e| format!("{}: cannot write the app preferences: {e}", path.display()))
    }

    /// Records that `project` was opened as `user`: it becomes the last project, moves to
    /// the front of the recent list, and `user` is remembered for it.
    pub fn opened(&mut self, project: &Path, user: &str) {
        let project = canonical(project);
        self.recent.retain(|p| canonical(p) != project);
        self.recent.insert(0, project.clone());
        self.recent.truncate(MAX_RECENT);
        self.users.insert(key(&project), user.to_string());
        self.last_project = Some(project);
    }

    /// The user last chosen for `project`.
    pub fn user_for(&self, project: &Path) -> Option<&str> {
        self.users
            .get(&key(&canonical(project)))
            .or_else(|| self.users.get(&key(project)))
            .map(String::as_str)
    }
}

/// The folder's canonical path when it exists (so `./p`, `p/` and a symlink to it are one
/// project), else at least an absolute one.
fn canonical(path: &Path) -> PathBuf {
    fs::canonicalize(path)
        .or_else(|_| std::path::absolute(path))
        .unwrap_or_else(|_| path.to_path_buf())
}

fn key(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

/// Keeps the first of each project (compared canonically) and at most [`MAX_RECENT`].
fn dedupe(paths: Vec<PathBuf>) -> Vec<PathBuf> {
    let mut seen = Vec::new();
    let mut out = Vec::new();
    for p in paths {
        let c = canonical(&p);
        if !seen.contains(&c) {
            seen.push(c);
            out.push(p);
        }
        if out.len() == MAX_RECENT {
            break;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/dir/app-prefs.json");
        let project = dir.path().join("proj");
        fs::create_dir(&project).unwrap();
        let mut prefs = Prefs {
            overlay_rgba: Some([255, 40, 0, 120]),
            brush_radius: Some(20.0),
            ..Prefs::default()
        };
        prefs.opened(&project, "ann");
        prefs.save(&path).unwrap();
        let (loaded, warning) = Prefs::load(&path);
        assert_eq!(warning, None);
        assert_eq!(loaded, prefs);
        assert_eq!(loaded.user_for(&project), Some("ann"));
        assert_eq!(
            loaded.last_project,
            Some(fs::canonicalize(&project).unwrap())
        );
        // Saving again replaces the file and leaves no temporary behind.
        loaded.save(&path).unwrap();
        assert_eq!(fs::read_dir(path.parent().unwrap()).unwrap().count(), 1);
    }

    #[test]
    fn missing_file_is_defaults_without_warning() {
        let dir = tempfile::tempdir().unwrap();
        let (prefs, warning) = Prefs::load(&dir.path().join("none.json"));
        assert_eq!((prefs, warning), (Prefs::default(), None));
    }

    #[test]
    fn corrupt_file_is_defaults_with_a_warning_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("app-prefs.json");
        for bad in [&b"{\"recent\": [\"/a\""[..], b"\xff\xfe", b"[1, 2]", b""] {
            fs::write(&path, bad).unwrap();
            let (prefs, warning) = Prefs::load(&path);
            assert_eq!(prefs, Prefs::default());
            let warning = warning.expect("a warning");
            assert!(warning.contains(&path.display().to_string()), "{warning}");
        }
        // A folder where the file should be: unreadable, still no panic.
        let (prefs, warning) = Prefs::load(dir.path());
        assert_eq!(prefs, Prefs::default());
        assert!(warning.is_some());
    }

    #[test]
    fn older_files_with_missing_fields_load() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("app-prefs.json");
        fs::write(&path, br#"{"last_project": "/x", "future_field": 1}"#).unwrap();
        let (prefs, warning) = Prefs::load(&path);
        assert_eq!(warning, None);
        assert_eq!(prefs.last_project, Some(PathBuf::from("/x")));
        assert!(prefs.recent.is_empty());
    }

    #[test]
    fn recent_is_most_recent_first_without_duplicates_and_capped() {
        let dir = tempfile::tempdir().unwrap();
        let projects: Vec<PathBuf> = (0..12)
            .map(|i| {
                let p = dir.path().join(format!("p{i}"));
                fs::create_dir(&p).unwrap();
                fs::canonicalize(p).unwrap()
            })
            .collect();
        let mut prefs = Prefs::default();
        for p in &projects[..3] {
            prefs.opened(p, "u");
        }
        assert_eq!(
            prefs.recent,
            [
                projects[2].clone(),
                projects[1].clone(),
                projects[0].clone()
            ]
        );

        // The same folder spelled differently moves to the front, not in twice.
        let spelled = dir.path().join("p2/../p0/.");
        prefs.opened(&spelled, "v");
        assert_eq!(
            prefs.recent,
            [
                projects[0].clone(),
                projects[2].clone(),
                projects[1].clone()
            ]
        );
        assert_eq!(prefs.user_for(&projects[0]), Some("v"));
        assert_eq!(prefs.user_for(&spelled), Some("v"));
        assert_eq!(prefs.user_for(&projects[1]), Some("u"));
        assert_eq!(prefs.last_project.as_ref(), Some(&projects[0]));

        for p in &projects {
            prefs.opened(p, "u");
        }
        assert_eq!(prefs.recent.len(), MAX_RECENT);
        let expected: Vec<&PathBuf> = projects.iter().rev().take(MAX_RECENT).collect();
        assert_eq!(prefs.recent.iter().collect::<Vec<_>>(), expected);
        assert_eq!(prefs.user_for(&dir.path().join("elsewhere")), None);
    }

    #[test]
    fn a_missing_project_is_kept_as_an_absolute_path() {
        let mut prefs = Prefs::default();
        prefs.opened(Path::new("no/such/project"), "u");
        let p = prefs.last_project.clone().unwrap();
        assert!(p.is_absolute(), "{}", p.display());
        assert_eq!(prefs.user_for(Path::new("no/such/project")), Some("u"));
    }

    #[test]
    fn loading_dedupes_and_caps_a_hand_edited_list() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("app-prefs.json");
        let mut recent: Vec<String> = (0..15).map(|i| format!("/p{i}")).collect();
        recent.insert(1, "/p0".into());
        let json = serde_json::json!({ "recent": recent });
        fs::write(&path, json.to_string()).unwrap();
        let (prefs, _) = Prefs::load(&path);
        assert_eq!(prefs.recent.len(), MAX_RECENT);
        assert_eq!(prefs.recent[0], PathBuf::from("/p0"));
        assert_eq!(prefs.recent[1], PathBuf::from("/p1"));
    }
}
