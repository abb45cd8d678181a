//! Builders for tests: a sample and a project file in one line each, on top of
//! [`Sample::new`] and [`ProjectFile::new`]. The crates' unit tests use the functions here;
//! the integration tests (with the `testing` feature) use [`integration`].

use super::project::{Member, ProjectFile, Role};
use super::sample::{Sample, Split};

/// A validation sample `token` on `img_val_0.jpg` (1600 x 900), "park behind the van".
pub fn sample(token: &str) -> Sample {
    Sample {
        image_size: Some([1600, 900]),
        ..Sample::new(token, Split::Val, "img_val_0.jpg", "park behind the van")
    }
}

/// A project file `t` with annotator `ann` and images in `images/`, created at a fixed
/// time (so two runs write the same bytes).
pub fn project_file() -> ProjectFile {
    ProjectFile {
        created: "2026-12-13T00:00:00Z".into(),
        ..ProjectFile::new("t", vec![Member::new("ann", &[Role::Annotator])])
    }
}

/// The integration tests' builders (`tests/common`, `crates/*/tests/`).
pub mod integration {
    use crate::project::{Member, ProjectFile, Role};
    use crate::sample::{Box2d, Sample, Split};

    /// The creation time of every test project, so two runs write the same bytes.
    pub const CREATED: &str = "2026-12-13T00:00:00Z";

    /// A `project.json` named `name` with `roster` (name, roles), the default settings and
    /// images in the project's `images/` folder. Change the rest with struct update syntax:
    /// `ProjectFile { settings, ..project_file("p", &[]) }`.
    pub fn project_file(name: &str, roster: &[(&str, &[Role])]) -> ProjectFile {
        ProjectFile {
            created: CREATED.into(),
            ..ProjectFile::new(
                name,
                roster
                    .iter()
                    .map(|(name, roles)| Member::new(*name, roles))
                    .collect(),
            )
        }
    }

    /// A sample with only the required fields (category suggested from `command`); add the
    /// rest with struct update syntax: `Sample { image_size: …, ..sample_of(…) }`.
    pub fn sample_of(token: &str, split: Split, image: &str, command: &str) -> Sample {
        Sample::new(token, split, image, command)
    }

    /// Sample number `i` of a test project: one of three commands, a small image size, a box.
    pub fn sample(token: String, split: Split, i: usize, size: [u32; 2]) -> Sample {
        let command = [
            "park behind the red van",
            "follow the white car",
            "turn left after the bus",
        ][i % 3];
        Sample {
            image_size: Some(size),
            box2d: Some(Box2d {
                x: 4.0,
                y: 4.0,
                w: 8.0,
                h: 6.0,
            }),
            object_class: Some("vehicle.car".into()),
            ..Sample::new(token, split, format!("img_{split}_{i}.jpg"), command)
        }
    }
}
