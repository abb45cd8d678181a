//! What a project's or a data set's images are: scenes rendered by regseg's synthetic
//! generator, or photos. A model trained only on synthetic scenes proposes nothing
//! useful on photos, so the app says so (docs/model.md, "Honest proposals").
//!
//! A folder the generator wrote is known by its `camera.json` beside a
//! `{split}_scenes.json` (`regseg-synth`'s writer; the Talk2Car and RNR releases have
//! neither): that is where its command files are, so an import and a training run tell
//! from the files they are given.

use std::path::Path;

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Imagery {
    /// Every image rendered by `regseg synth`.
    Synthetic,
    /// Every image a photo (Talk2Car's frames).
    Photos,
    /// Some of each.
    Mixed,
}

impl Imagery {
    pub fn describe(self) -> &'static str {
        match self {
            Imagery::Synthetic => "synthetic scenes",
            Imagery::Photos => "photos",
            Imagery::Mixed => "photos and synthetic scenes",
        }
    }

    /// The imagery of several parts together; `None` for no part.
    pub fn combine(parts: impl IntoIterator<Item = Imagery>) -> Option<Imagery> {
        parts
            .into_iter()
            .reduce(|a, b| if a == b { a } else { Imagery::Mixed })
    }

    /// The folder holding `file` (a command or RNR index file), by the generator's marks.
    pub fn of_file(file: &Path) -> Imagery {
        let dir = file.parent().unwrap_or(Path::new("."));
        Imagery::of_folder(dir)
    }

    /// A data folder, by the generator's marks.
    pub fn of_folder(dir: &Path) -> Imagery {
        let scenes = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .any(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| n.ends_with("_scenes.json"))
            });
        if scenes && dir.join("camera.json").is_file() {
            Imagery::Synthetic
        } else {
            Imagery::Photos
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_synthetic_only_with_both_of_the_generators_marks() {
        let d = tempfile::tempdir().unwrap();
        let commands = d.path().join("val_commands.json");
        std::fs::write(&commands, "{}").unwrap();
        assert_eq!(Imagery::of_file(&commands), Imagery::Photos);
        std::fs::write(d.path().join("val_scenes.json"), "{}").unwrap();
        assert_eq!(Imagery::of_file(&commands), Imagery::Photos);
        std::fs::write(d.path().join("camera.json"), "{}").unwrap();
        assert_eq!(Imagery::of_file(&commands), Imagery::Synthetic);
    }

    #[test]
    fn parts_of_one_kind_keep_it_and_of_two_are_mixed() {
        use Imagery::*;
        assert_eq!(Imagery::combine([Synthetic, Synthetic]), Some(Synthetic));
        assert_eq!(Imagery::combine([Photos, Synthetic]), Some(Mixed));
        assert_eq!(Imagery::combine([]), None);
    }
}
