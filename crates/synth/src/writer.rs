//! Writes a synthetic split to disk:
//!
//! - `camera.json`: intrinsics, image size and camera height;
//! - `imgs/img_{split}_{idx}.jpg`: one image per command, as Talk2Car does (commands on the
//!   same scene get identical copies), JPEG quality 92; or, with [`ImageLayout::PerScene`],
//!   one `imgs/img_{split}_{scene}.jpg` per scene that all its commands name;
//! - `{split}_commands.json`: the official Talk2Car format, plus `synth_category`;
//! - `talk2car_w_rpn_no_duplicates.json` (train, val) or `talk2car_test.json` (test, with
//!   `command_token` kept as an extra field): the RNR index;
//! - `masks/gt_img_ann_{split}_{idx}.png`: 8-bit grayscale, 0 or 255, image size;
//! - `overlays/overlay_{split}_{idx}.jpg` when asked for;
//! - `{split}_scenes.json` and `road/road_{split}_{scene}.png`: per scene (keyed by
//!   `sample_token`) every object's 3-D box, scenery included, and the road surface mask,
//!   for the planner (`regseg plan`); readers of the Talk2Car and RNR files ignore them.
//!
//! Scenes render in parallel in chunks; files are written in index order, so the bytes
//! depend only on the config.

use std::fs;
use std::path::Path;

use anyhow::Context;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
use rayon::prelude::*;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use super::{
    CATEGORIES, ImageLayout, Scene, Split, SynthConfig, SynthSummary, overlay, render_scene,
};
use regseg_core::mask::Mask;

const JPEG_QUALITY: u8 = 92;
/// Scenes rendered at once: enough to keep every core busy, few enough to bound memory.
const CHUNK: usize = 32;
pub const MIN_SIZE: (u32, u32) = (64, 36);
pub const MAX_SIZE: (u32, u32) = (8192, 8192);
/// The most scenes one split is rendered with (the standard train split has 1,000): each
/// scene's commands are held until the command file is written.
pub const MAX_SCENES: usize = 100_000;

/// Refuses an image size the renderer does not take (the CLI's `--size`, a config).
pub fn check_size(w: u32, h: u32) -> Result<(), String> {
    if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIZE.0 || h > MAX_SIZE.1 {
        return Err(format!(
            "image size {w}x{h} out of range ({}x{} to {}x{})",
            MIN_SIZE.0, MIN_SIZE.1, MAX_SIZE.0, MAX_SIZE.1
        ));
    }
    Ok(())
}

/// One command record in the official Talk2Car layout (field order as the real files).
#[derive(Serialize)]
struct Record {
    scene_token: String,
    sample_token: String,
    translation: [f64; 3],
    size: [f64; 3],
    rotation: [String; 4],
    command: String,
    obj_name: &'static str,
    box_token: String,
    command_token: String,
    t2c_img: String,
    #[serde(rename = "2d_box")]
    box_2d: [u32; 4],
    synth_category: &'static str,
}

/// One object's box in `{split}_scenes.json` (Talk2Car's field names).
#[derive(Serialize)]
struct ObjectRecord {
    obj_name: Option<&'static str>,
    kind: &'static str,
    box_token: String,
    translation: [f64; 3],
    size: [f64; 3],
    rotation: [String; 4],
}

#[derive(Serialize)]
struct SceneRecord {
    scene_token: String,
    sample_token: String,
    road_mask: String,
    objects: Vec<ObjectRecord>,
}

impl SceneRecord {
    fn of(s: &Scene, split: &str, index: usize) -> SceneRecord {
        SceneRecord {
            scene_token: s.scene_token.clone(),
            sample_token: s.sample_token.clone(),
            road_mask: format!("road/road_{split}_{index}.png"),
            objects: s
                .objects
                .iter()
                .map(|o| ObjectRecord {
                    obj_name: o.obj_name,
                    kind: o.kind,
                    box_token: o.box_token.clone(),
                    translation: o.translation,
                    size: o.size,
                    rotation: o.rotation.map(|q| q.to_string()),
                })
                .collect(),
        }
    }
}

#[derive(Serialize)]
struct Scenes<'a> {
    scenes: &'a [SceneRecord],
}

#[derive(Serialize)]
struct Commands<'a> {
    scene_tokens: &'a [String],
    commands: &'a [Record],
}

#[derive(Serialize)]
struct RnrEntry<'a> {
    img: &'a str,
    command: &'a str,
    command_token: &'a str,
    referred_object: [u32; 4],
    /// Detector proposals in the real release; a synthetic set has none.
    centernet: &'static [serde_json::Value],
}

#[derive(Serialize)]
struct RnrTestEntry<'a> {
    command: &'a str,
    img: &'a str,
    command_token: &'a str,
}

/// A JSON object keyed "0", "1", ... in index order (a BTreeMap would order "10" before "2").
struct Indexed<'a, T>(&'a [T]);

impl<T: Serialize> Serialize for Indexed<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (i, v) in self.0.iter().enumerate() {
            map.serialize_entry(&i.to_string(), v)?;
        }
        map.end()
    }
}

/// What a scene becomes on disk, encoded off the writing thread.
struct Encoded {
    scene: Scene,
    jpeg: Vec<u8>,
    road: Vec<u8>,
    masks: Vec<Vec<u8>>,
    overlays: Vec<Vec<u8>>,
}

pub fn jpeg(rgb: &[u8], width: u32, height: u32) -> anyhow::Result<Vec<u8>> {
    let mut buf = Vec::new();
    JpegEncoder::new_with_quality(&mut buf, JPEG_QUALITY)
        .encode(rgb, width, height, ExtendedColorType::Rgb8)
        .context("encoding JPEG")?;
    Ok(buf)
}

/// The RNR release format: 8-bit grayscale, 0 background, 255 foreground.
pub fn mask_png(mask: &Mask) -> anyhow::Result<Vec<u8>> {
    let bytes: Vec<u8> = mask.as_bytes().iter().map(|&b| b * 255).collect();
    let mut buf = Vec::new();
    PngEncoder::new(&mut buf)
        .write_image(&bytes, mask.width(), mask.height(), ExtendedColorType::L8)
        .context("encoding mask PNG")?;
    Ok(buf)
}

fn encode(config: &SynthConfig, index: usize) -> anyhow::Result<Encoded> {
    let mut scene = render_scene(config.seed, index as u64, (config.width, config.height));
    let (w, h) = (config.width, config.height);
    if let Some(r) = config.roughness {
        super::texture::roughen(&mut scene.rgb, w, h, config.seed ^ index as u64, r);
    }
    let jpeg_bytes = jpeg(&scene.rgb, w, h)?;
    let road = mask_png(&scene.road)?;
    let masks = scene
        .commands
        .iter()
        .map(|c| mask_png(&c.region))
        .collect::<anyhow::Result<_>>()?;
    let overlays = if config.overlays {
        scene
            .commands
            .iter()
            .map(|c| jpeg(&overlay(&scene, c), w, h))
            .collect::<anyhow::Result<_>>()?
    } else {
        Vec::new()
    };
    Ok(Encoded {
        scene,
        jpeg: jpeg_bytes,
        road,
        masks,
        overlays,
    })
}

fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> anyhow::Result<()> {
    let bytes = serde_json::to_vec(value).context("serialising JSON")?;
    write(path, &bytes)
}

pub fn write_dataset(
    config: &SynthConfig,
    layout: ImageLayout,
    out: &Path,
) -> anyhow::Result<SynthSummary> {
    let (w, h) = (config.width, config.height);
    check_size(w, h).map_err(anyhow::Error::msg)?;
    anyhow::ensure!(
        (1..=MAX_SCENES).contains(&config.scenes),
        "{} scenes: a split has 1 to {MAX_SCENES}",
        config.scenes
    );
    let split = config.split.as_str();
    for dir in ["imgs", "masks", "road"]
        .into_iter()
        .chain(config.overlays.then_some("overlays"))
    {
        let d = out.join(dir);
        fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    }
    let camera = super::camera::for_image(w, h);
    let cam_json = serde_json::to_vec_pretty(&serde_json::json!({
        "width": w,
        "height": h,
        "fx": camera.fx,
        "fy": camera.fy,
        "cx": camera.cx,
        "cy": camera.cy,
        "camera_height_m": camera.height_m,
        "frame": "camera: x right, y down, z forward, metres; level camera, ground plane y = camera_height_m",
        "seed": config.seed,
        "split": split,
    }))?;
    write(&out.join("camera.json"), &cam_json)?;

    let mut scene_tokens = Vec::with_capacity(config.scenes);
    let mut records: Vec<Record> = Vec::new();
    let mut scene_records: Vec<SceneRecord> = Vec::new();
    let mut summary = SynthSummary {
        scenes: config.scenes,
        per_category: CATEGORIES.iter().map(|&c| (c, 0)).collect(),
        ..SynthSummary::default()
    };
    let indices: Vec<usize> = (0..config.scenes).collect();
    for chunk in indices.chunks(CHUNK) {
        let encoded: Vec<anyhow::Result<Encoded>> =
            chunk.par_iter().map(|&i| encode(config, i)).collect();
        for (&scene, e) in chunk.iter().zip(encoded) {
            let e = e?;
            summary.night_scenes += e.scene.night as usize;
            let scene_img = format!("img_{split}_{scene}.jpg");
            write(
                &out.join("road").join(format!("road_{split}_{scene}.png")),
                &e.road,
            )?;
            if layout == ImageLayout::PerScene {
                write(&out.join("imgs").join(&scene_img), &e.jpeg)?;
            }
            for (k, c) in e.scene.commands.iter().enumerate() {
                let idx = records.len();
                let img = match layout {
                    ImageLayout::PerCommand => {
                        let img = format!("img_{split}_{idx}.jpg");
                        write(&out.join("imgs").join(&img), &e.jpeg)?;
                        img
                    }
                    ImageLayout::PerScene => scene_img.clone(),
                };
                let mask = out
                    .join("masks")
                    .join(format!("gt_img_ann_{split}_{idx}.png"));
                write(&mask, &e.masks[k])?;
                if let Some(o) = e.overlays.get(k) {
                    write(
                        &out.join("overlays")
                            .join(format!("overlay_{split}_{idx}.jpg")),
                        o,
                    )?;
                }
                if let Some(n) = summary
                    .per_category
                    .iter_mut()
                    .find(|(cat, _)| *cat == c.category)
                {
                    n.1 += 1;
                }
                let ob = &c.object;
                records.push(Record {
                    scene_token: e.scene.scene_token.clone(),
                    sample_token: e.scene.sample_token.clone(),
                    translation: ob.translation,
                    size: ob.size,
                    rotation: ob.rotation.map(|q| q.to_string()),
                    command: c.command.clone(),
                    obj_name: ob.obj_name,
                    box_token: ob.box_token.clone(),
                    command_token: c.command_token.clone(),
                    t2c_img: img,
                    box_2d: ob.box_2d,
                    synth_category: c.category.id(),
                });
            }
            scene_records.push(SceneRecord::of(&e.scene, split, scene));
            scene_tokens.push(e.scene.scene_token);
        }
    }
    write_json(
        &out.join(format!("{split}_scenes.json")),
        &Scenes {
            scenes: &scene_records,
        },
    )?;
    summary.commands = records.len();
    write_json(
        &out.join(format!("{split}_commands.json")),
        &Commands {
            scene_tokens: &scene_tokens,
            commands: &records,
        },
    )?;
    if config.split == Split::Test {
        let entries: Vec<RnrTestEntry> = records
            .iter()
            .map(|r| RnrTestEntry {
                command: &r.command,
                img: &r.t2c_img,
                command_token: &r.command_token,
            })
            .collect();
        write_json(
            &out.join("talk2car_test.json"),
            &SingleKey("test", Indexed(&entries)),
        )?;
    } else {
        let entries: Vec<RnrEntry> = records
            .iter()
            .map(|r| RnrEntry {
                img: &r.t2c_img,
                command: &r.command,
                command_token: &r.command_token,
                referred_object: r.box_2d,
                centernet: &[],
            })
            .collect();
        write_json(
            &out.join("talk2car_w_rpn_no_duplicates.json"),
            &SingleKey(split, Indexed(&entries)),
        )?;
    }
    Ok(summary)
}

/// `{ "<key>": value }`, keeping `value`'s own key order (serde_json's `Value` would sort).
struct SingleKey<'a, T>(&'a str, T);

impl<T: Serialize> Serialize for SingleKey<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(1))?;
        map.serialize_entry(self.0, &self.1)?;
        map.end()
    }
}
