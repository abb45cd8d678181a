//! Where `regseg plan` gets a sample from: a project (by token) or an RNR / synthetic
//! split folder (by index), and everything the planner needs about it: the image, the
//! referred box, the other boxes of the same frame, the camera, the road, and a default
//! region (the latest revision, or the folder's ground-truth mask).

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use serde_json::Value;

use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::project::Project;
use regseg_core::sample::{Box2d, Box3d};
use regseg_plan::{for_sample, scene_file};
use regseg_workflow::Workflow;

/// One sample, gathered.
#[derive(Debug, Default)]
pub struct Source {
    /// For messages: `project P, sample T` or `folder F, val 12`.
    pub label: String,
    pub image: Option<PathBuf>,
    pub command: String,
    pub box3d: Option<Box3d>,
    pub box2d: Option<Box2d>,
    /// Every box of the frame (the referred one included), camera frame.
    pub boxes: Vec<Box3d>,
    /// A camera the folder declares (synthetic splits' `camera.json`).
    pub camera: Option<Camera>,
    pub road: Option<PathBuf>,
    /// The region used when none is given.
    pub default_region: Option<DefaultRegion>,
    pub notes: Vec<String>,
}

#[derive(Debug)]
pub enum DefaultRegion {
    File(PathBuf),
    /// A project revision's mask (already read).
    Mask(Box<Mask>, String),
}

/// A project sample by token.
pub fn from_project(root: &Path, token: &str) -> anyhow::Result<Source> {
    let project = Project::open(root)?;
    let sample = project
        .sample(token)
        .ok_or_else(|| anyhow!("no sample {token:?} in {}", root.display()))?;
    let mut src = Source {
        label: format!("{} sample {token}", root.display()),
        image: project.image_file(sample).ok(),
        command: sample.command.clone(),
        box3d: sample.box3d.clone(),
        box2d: sample.box2d,
        ..Source::default()
    };
    if src.image.is_none() {
        src.notes.push(format!(
            "the image {} is not in the project's image folder: no image drawing",
            sample.image
        ));
    }
    // The other commands on the same frame carry its other boxes.
    src.boxes = for_sample::frame_of(project.samples(), sample).boxes;
    let wf = Workflow::open(&project, None)?;
    if let Some(rev) = wf.state().samples.get(token).and_then(|f| f.latest()) {
        let mask = wf
            .masks()
            .get(&rev.mask)
            .with_context(|| format!("reading revision {} of {token}", rev.number))?;
        src.default_region = Some(DefaultRegion::Mask(
            Box::new(mask),
            format!("revision {} by {}", rev.number, rev.author),
        ));
    }
    Ok(src)
}

fn read_json(path: &Path) -> anyhow::Result<Value> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("{} is not JSON", path.display()))
}

/// A number, or a number written as a string (Talk2Car's rotations).
fn num(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.trim().parse().ok()))
        .filter(|x| x.is_finite())
}

fn nums<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array().filter(|a| a.len() == N)?;
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = num(x)?;
    }
    Some(out)
}

fn record_box(r: &Value) -> Option<Box3d> {
    Some(Box3d {
        translation: nums(&r["translation"])?,
        size: nums(&r["size"])?,
        rotation: nums(&r["rotation"])?,
    })
}

/// The split a folder holds, from its `{split}_commands.json`.
fn infer_split(dir: &Path) -> anyhow::Result<String> {
    let found: Vec<String> = ["train", "val", "test"]
        .into_iter()
        .filter(|s| dir.join(format!("{s}_commands.json")).is_file())
        .map(String::from)
        .collect();
    match found.as_slice() {
        [one] => Ok(one.clone()),
        [] => bail!(
            "{} has no train/val/test_commands.json: name the split with --split",
            dir.display()
        ),
        _ => bail!(
            "{} holds several splits ({}): name one with --split",
            dir.display(),
            found.join(", ")
        ),
    }
}

/// A synthetic split's `camera.json`, if it has one.
fn folder_camera(dir: &Path) -> anyhow::Result<Option<Camera>> {
    let path = dir.join("camera.json");
    if !path.is_file() {
        return Ok(None);
    }
    let v = read_json(&path)?;
    let f = |k: &str| {
        num(&v[k]).ok_or_else(|| anyhow!("{}: {k} is missing or not a number", path.display()))
    };
    let u = |k: &str| {
        v[k].as_u64()
            .and_then(|x| u32::try_from(x).ok())
            .filter(|&x| x > 0)
            .ok_or_else(|| {
                anyhow!(
                    "{}: {k} is missing or not a positive integer",
                    path.display()
                )
            })
    };
    let camera = Camera {
        name: "synth".to_string(),
        width: u("width")?,
        height: u("height")?,
        fx: f("fx")?,
        fy: f("fy")?,
        cx: f("cx")?,
        cy: f("cy")?,
        height_m: f("camera_height_m")?,
        pitch_deg: 0.0,
        roll_deg: 0.0,
    };
    camera
        .check()
        .map_err(|why| anyhow!("{}: {why}", path.display()))?;
    Ok(Some(camera))
}

/// Record `index` of an RNR or synthetic split folder.
pub fn from_folder(dir: &Path, split: Option<&str>, index: usize) -> anyhow::Result<Source> {
    let split = match split {
        Some(s) => s.to_string(),
        None => infer_split(dir)?,
    };
    let cmd_path = dir.join(format!("{split}_commands.json"));
    let commands = read_json(&cmd_path)?;
    let records = commands["commands"]
        .as_array()
        .ok_or_else(|| anyhow!("{} has no \"commands\" list", cmd_path.display()))?;
    let r = records.get(index).ok_or_else(|| {
        anyhow!(
            "{} has {} records: no index {index}",
            cmd_path.display(),
            records.len()
        )
    })?;
    let img = r["t2c_img"].as_str().unwrap_or_default();
    let image = regseg_core::confine::regular_file_in(&dir.join("imgs"), img).ok();
    let box2d = nums::<4>(&r["2d_box"]).map(|b| Box2d {
        x: b[0],
        y: b[1],
        w: b[2],
        h: b[3],
    });
    let mut src = Source {
        label: format!("{} {split} {index}", dir.display()),
        image,
        command: r["command"].as_str().unwrap_or_default().to_string(),
        box3d: record_box(r),
        box2d,
        camera: folder_camera(dir)?,
        ..Source::default()
    };
    if src.image.is_none() {
        src.notes
            .push(format!("image imgs/{img} not found: no image drawing"));
    }
    let frame = r["sample_token"].as_str();
    let scenes = scene_file::read_scenes(dir, &split)?;
    match (frame, scenes) {
        (Some(t), Some(scenes)) if scenes.contains_key(t) => {
            let s = &scenes[t];
            src.boxes = s.boxes.clone();
            src.road = s.road_mask.clone();
            src.notes.extend(s.unreadable.iter().cloned());
        }
        _ => {
            // Older splits (or Talk2Car itself): the boxes of the commands on this frame.
            let mut seen = std::collections::HashSet::new();
            for other in records {
                let same = std::ptr::eq(other, r)
                    || (frame.is_some() && other["sample_token"].as_str() == frame);
                if let (true, Some(b)) = (same, record_box(other)) {
                    let key = other["box_token"]
                        .as_str()
                        .map(String::from)
                        .unwrap_or_else(|| format!("{:?}", b.translation));
                    if seen.insert(key) {
                        src.boxes.push(b);
                    }
                }
            }
        }
    }
    let gt = dir
        .join("masks")
        .join(format!("gt_img_ann_{split}_{index}.png"));
    if gt.is_file() {
        src.default_region = Some(DefaultRegion::File(gt));
    }
    Ok(src)
}
