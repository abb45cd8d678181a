//! A new project from an import: the command files read by
//! [`talk2car_import`](super::talk2car_import), the project folder created, the images
//! copied if asked, the release's masks imported if asked, and the import report written
//! beside the samples. `regseg import talk2car`, the app's start screen and
//! `regseg synth --demo-project` all create projects through here; nothing is printed, the
//! caller shows the report its own way.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::import_report::ImportReport;
use super::rnr_masks::{IMPORT_USER, import_masks};
use super::talk2car_import::{ImageFolders, ImportOutcome, import_files};
use regseg_core::atomic_file::write_atomic;
use regseg_core::project::{Member, Project, ProjectFile, Role, SCHEMA_VERSION, Settings};

/// Where the release's masks land when they are imported as revisions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskLanding {
    Accepted,
    InReview,
}

/// What to import and the project to make of it.
#[derive(Clone, Debug)]
pub struct ImportRequest {
    /// Command files; the kind of each is recognised from its content.
    pub commands: Vec<PathBuf>,
    pub folders: ImageFolders,
    /// The new project folder (must not exist or be empty).
    pub out: PathBuf,
    /// Project name; `None`: the folder's name.
    pub name: Option<String>,
    /// The roster `project.json` starts with (the `import` user is added when masks are
    /// imported).
    pub roster: Vec<Member>,
    /// Copy the images into the project (`images/`, `images-regseg-test/`).
    pub copy_images: bool,
    pub masks: Option<MaskLanding>,
}

impl ImportRequest {
    /// A request whose roster is `user` alone, with every role (what `regseg import` and
    /// the start screen make: the importer can annotate, review and run the project).
    pub fn new(commands: Vec<PathBuf>, folders: ImageFolders, out: PathBuf, user: &str) -> Self {
        ImportRequest {
            commands,
            folders,
            out,
            name: None,
            roster: vec![Member {
                name: user.to_string(),
                roles: vec![Role::Annotator, Role::Reviewer, Role::Maintainer],
            }],
            copy_images: false,
            masks: None,
        }
    }
}

/// The project made, what the import did, and where its report was written.
pub struct Imported {
    pub project: Project,
    pub report: ImportReport,
    pub report_path: PathBuf,
}

/// Why no project (or no complete one) was made; `report` is the import's report when the
/// command files were read but gave nothing to import.
#[derive(Debug)]
pub struct ImportFailed {
    pub error: anyhow::Error,
    pub report: Option<Box<ImportReport>>,
}

impl fmt::Display for ImportFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for ImportFailed {}

impl From<anyhow::Error> for ImportFailed {
    fn from(error: anyhow::Error) -> Self {
        ImportFailed {
            error,
            report: None,
        }
    }
}

/// Reads the command files and creates the project from them.
pub fn import_project(req: &ImportRequest) -> Result<Imported, ImportFailed> {
    let outcome = import_files(&req.commands, &req.folders);
    create_from(req, outcome)
}

/// Creates the project from command files already read (`outcome`, from
/// [`import_files`] with `req`'s files and folders): refuses an import with no usable
/// record, then writes the project, copies the images, imports the masks and writes the
/// report to `samples/import-report.json`.
pub fn create_from(
    req: &ImportRequest,
    mut outcome: ImportOutcome,
) -> Result<Imported, ImportFailed> {
    if outcome.samples.is_empty() {
        return Err(ImportFailed {
            error: anyhow::anyhow!(
                "nothing to import: no file gave a usable record; no project was created"
            ),
            report: Some(Box::new(outcome.report)),
        });
    }
    let mut roster = req.roster.clone();
    if req.masks.is_some() && !roster.iter().any(|m| m.name == IMPORT_USER) {
        roster.push(Member {
            name: IMPORT_USER.into(),
            roles: vec![Role::Annotator, Role::Maintainer],
        });
    }
    let file = ProjectFile {
        // What the images are, from the folders of the files imported (the generator's marks).
        imagery: regseg_core::imagery::Imagery::combine(
            req.commands
                .iter()
                .map(|c| regseg_core::imagery::Imagery::of_file(c)),
        ),
        schema_version: SCHEMA_VERSION,
        name: req.name.clone().unwrap_or_else(|| {
            req.out
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "project".into())
        }),
        created: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        settings: Settings::default(),
        roster,
        image_roots: image_roots(req),
    };
    let project = Project::create(&req.out, file, &outcome.samples)
        .with_context(|| format!("creating the project in {}", req.out.display()))?;
    if req.copy_images {
        req.folders.copy_into(&project)?;
    }
    if let Some(landing) = req.masks {
        let dirs: Vec<PathBuf> = outcome
            .report
            .files
            .iter()
            .filter(|f| f.kind.starts_with("rnr"))
            .filter_map(|f| Path::new(&f.file).parent().map(Path::to_path_buf))
            .collect();
        outcome.report.masks = Some(import_masks(
            &project,
            &dirs,
            landing == MaskLanding::Accepted,
        )?);
    }
    let report_path = project.root().join("samples/import-report.json");
    let json = serde_json::to_vec_pretty(&outcome.report).context("encoding the report")?;
    write_atomic(&report_path, &json)
        .with_context(|| format!("writing {}", report_path.display()))?;
    Ok(Imported {
        project,
        report: outcome.report,
        report_path,
    })
}

/// `project.json`'s image folders: the copies inside the project, or the folders given
/// (relative to the project when they lie inside it, so the project can move).
fn image_roots(req: &ImportRequest) -> BTreeMap<String, String> {
    let mut roots = BTreeMap::new();
    if req.copy_images {
        roots.insert("main".to_string(), "images".to_string());
        if req.folders.regseg_test.is_some() {
            roots.insert("regseg_test".into(), "images-regseg-test".into());
        }
    } else {
        roots.insert(
            "main".to_string(),
            image_root_for(&req.out, &req.folders.main),
        );
        if let Some(dir) = &req.folders.regseg_test {
            roots.insert("regseg_test".into(), image_root_for(&req.out, dir));
        }
    }
    roots
}

/// Stores `dir` relative to the project when it lies inside it, so the project can move.
fn image_root_for(project: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (project, dir) = (abs(project), abs(dir));
    match dir.strip_prefix(&project) {
        Ok(rel) if rel.as_os_str().is_empty() => ".".into(),
        Ok(rel) => rel.display().to_string(),
        Err(_) => dir.display().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_import_with_no_usable_record_makes_no_project_and_keeps_the_report() {
        let dir = tempfile::tempdir().unwrap();
        let commands = dir.path().join("val_commands.json");
        std::fs::write(&commands, br#"{"commands": []}"#).unwrap();
        let out = dir.path().join("p");
        let req = ImportRequest::new(
            vec![commands],
            ImageFolders {
                main: dir.path().join("imgs"),
                regseg_test: None,
            },
            out.clone(),
            "ann",
        );
        let failed = import_project(&req).err().expect("nothing to import");
        assert!(failed.to_string().contains("nothing to import"), "{failed}");
        assert_eq!(failed.report.map(|r| r.files.len()), Some(1));
        assert!(!out.exists(), "no project folder");
    }

    #[test]
    fn image_folders_inside_the_project_are_stored_relative() {
        let p = Path::new("/data/proj");
        assert_eq!(image_root_for(p, Path::new("/data/proj")), ".");
        assert_eq!(image_root_for(p, Path::new("/data/proj/imgs")), "imgs");
        assert_eq!(
            image_root_for(p, Path::new("/elsewhere/imgs")),
            "/elsewhere/imgs"
        );
    }
}
