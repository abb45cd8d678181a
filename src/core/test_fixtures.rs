//! Builders for the core's unit tests (the integration tests have theirs in
//! `tests/common`): a sample and a project file in one line each, on top of
//! [`Sample::new`] and [`ProjectFile::new`].

use super::project::{Member, ProjectFile, Role};
use super::sample::{Sample, Split};

/// A validation sample `token` on `img_val_0.jpg` (1600 x 900), "park behind the van".
pub(crate) fn sample(token: &str) -> Sample {
    Sample {
        image_size: Some([1600, 900]),
        ..Sample::new(token, Split::Val, "img_val_0.jpg", "park behind the van")
    }
}

/// A project file `t` with annotator `ann` and images in `images/`, created at a fixed
/// time (so two runs write the same bytes).
pub(crate) fn project_file() -> ProjectFile {
    ProjectFile {
        created: "2026-12-13T00:00:00Z".into(),
        ..ProjectFile::new("t", vec![Member::new("ann", &[Role::Annotator])])
    }
}
