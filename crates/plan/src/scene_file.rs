//! Reading what a synthetic split writes for the planner: `{split}_scenes.json`, every
//! object's 3-D box and the road mask per scene, keyed by `sample_token`. Splits written
//! before it existed have no such file: the planner then has only the commands' boxes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Deserialize;

use regseg_core::sample::Box3d;

/// Talk2Car writes numbers as strings in `rotation`; accept both.
#[derive(Deserialize)]
#[serde(untagged)]
enum Num {
    F(f64),
    S(String),
}

impl Num {
    fn value(&self) -> Option<f64> {
        match self {
            Num::F(v) => Some(*v),
            Num::S(s) => s.trim().parse().ok(),
        }
    }
}

#[derive(Deserialize)]
struct ObjectRecord {
    #[serde(default)]
    kind: Option<String>,
    translation: [Num; 3],
    size: [Num; 3],
    rotation: [Num; 4],
}

#[derive(Deserialize)]
struct SceneRecord {
    sample_token: String,
    road_mask: Option<String>,
    objects: Vec<ObjectRecord>,
}

#[derive(Deserialize)]
struct ScenesFile {
    scenes: Vec<SceneRecord>,
}

/// One scene's planning data.
#[derive(Clone, Debug, Default)]
pub struct SceneData {
    pub boxes: Vec<Box3d>,
    /// The road mask, resolved against the split's folder.
    pub road_mask: Option<PathBuf>,
    /// Objects whose numbers could not be read (named by index and kind).
    pub unreadable: Vec<String>,
}

fn nums<const N: usize>(v: &[Num; N]) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for (o, n) in out.iter_mut().zip(v) {
        *o = n.value().filter(|x| x.is_finite())?;
    }
    Some(out)
}

/// The scenes of `dir/{split}_scenes.json` by sample token; `Ok(None)` when the split has
/// no such file.
pub fn read_scenes(dir: &Path, split: &str) -> anyhow::Result<Option<HashMap<String, SceneData>>> {
    let path = dir.join(format!("{split}_scenes.json"));
    if !path.is_file() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let file: ScenesFile = serde_json::from_slice(&bytes)
        .with_context(|| format!("{} is not a scenes file", path.display()))?;
    let mut out = HashMap::new();
    for s in file.scenes {
        let mut data = SceneData {
            road_mask: s
                .road_mask
                .filter(|r| regseg_core::confine::check_relative(r).is_ok())
                .map(|r| dir.join(r)),
            ..SceneData::default()
        };
        for (i, o) in s.objects.iter().enumerate() {
            match (nums(&o.translation), nums(&o.size), nums(&o.rotation)) {
                (Some(translation), Some(size), Some(rotation)) => data.boxes.push(Box3d {
                    translation,
                    size,
                    rotation,
                }),
                _ => data.unreadable.push(format!(
                    "{}: object {i} ({}) has unreadable numbers",
                    path.display(),
                    o.kind.as_deref().unwrap_or("?")
                )),
            }
        }
        out.insert(s.sample_token, data);
    }
    Ok(Some(out))
}
