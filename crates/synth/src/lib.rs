//! Synthetic front-camera driving scenes with exactly known navigable regions.
//!
//! A scene is laid out on the ground plane (`layout`), painted in perspective from a known
//! pinhole camera (`camera`, `draw`, `props`), and given 2 to 5 commands over the six action
//! categories, each with the referred object's boxes and a region computed on the ground
//! plane and projected into the image (`commands`). `writer` writes a split in the official
//! Talk2Car and RNR layouts. Everything derives from (seed, scene index) through a PRNG of
//! our own (`rng`), so a seed always gives byte-identical files.

pub mod camera;
mod commands;
pub mod demo_project;
pub mod demo_team;
mod draw;
mod geom;
mod layout;
mod overlay;
mod painter;
mod props;
mod road;
pub mod texture;
pub mod tool_study;
mod writer;
pub use writer::{MAX_SCENES, check_size};

use std::fmt;
use std::path::Path;
use std::str::FromStr;

pub use commands::{CATEGORIES, Category};
pub use overlay::overlay;

use camera::SceneCamera;
use layout::World;
use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::rng::Rng;

/// Which split a synthetic set plays, deciding file names and the RNR index file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Split, String> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(format!("unknown split {s:?} (expected train, val or test)")),
        }
    }
}

#[derive(Clone, Debug)]
pub struct SynthConfig {
    pub scenes: usize,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    pub split: Split,
    /// Also write `overlays/overlay_{split}_{idx}.jpg`: the region and referred box drawn
    /// over the image, for looking at what was generated.
    pub overlays: bool,
    /// Roughen the images (blotches and grain, `texture`) so the road is not one flat
    /// colour, as on real frames; the regions are unchanged.
    pub roughness: Option<texture::Roughness>,
}

impl Default for SynthConfig {
    fn default() -> SynthConfig {
        SynthConfig {
            scenes: 100,
            seed: 0,
            width: 1600,
            height: 900,
            split: Split::Train,
            overlays: false,
            roughness: None,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SynthSummary {
    pub scenes: usize,
    pub night_scenes: usize,
    pub commands: usize,
    /// Commands per category, in `commands::CATEGORIES` order.
    pub per_category: Vec<(Category, usize)>,
}

/// How the images of a split are laid out in `imgs/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageLayout {
    /// One file per command, as Talk2Car has it: commands on one scene get identical copies.
    PerCommand,
    /// One `img_{split}_{scene}.jpg` per scene, named by all its commands' records: about a
    /// third of the bytes, for the embedded sample project.
    PerScene,
}

/// Renders `config.scenes` scenes and writes them under `out` (see `writer` for the layout).
pub fn generate(config: &SynthConfig, out: &Path) -> anyhow::Result<SynthSummary> {
    generate_with_layout(config, ImageLayout::PerCommand, out)
}

/// [`generate`] with the images laid out as `layout` says.
pub fn generate_with_layout(
    config: &SynthConfig,
    layout: ImageLayout,
    out: &Path,
) -> anyhow::Result<SynthSummary> {
    writer::write_dataset(config, layout, out)
}

/// One of the fixed standard splits the model work trains and reports on.
#[derive(Clone, Copy, Debug)]
pub struct StandardSplit {
    pub dir: &'static str,
    pub split: Split,
    pub seed: u64,
    pub scenes: usize,
}

/// The standard splits at 1600 x 900: disjoint seeds, so no scene is shared. Train's 1,000
/// scenes give well over the 3,000 commands it must have (checked when generated).
pub const STANDARD: [StandardSplit; 3] = [
    StandardSplit {
        dir: "synth-train",
        split: Split::Train,
        seed: 20_210_001,
        scenes: 1000,
    },
    StandardSplit {
        dir: "synth-val",
        split: Split::Val,
        seed: 20_210_002,
        scenes: 300,
    },
    StandardSplit {
        dir: "synth-test",
        split: Split::Test,
        seed: 20_210_003,
        scenes: 150,
    },
];
pub const STANDARD_MIN_TRAIN_COMMANDS: usize = 3000;

/// Writes the standard splits into `root/synth-train` etc.
pub fn generate_standard(root: &Path) -> anyhow::Result<Vec<(StandardSplit, SynthSummary)>> {
    let mut out = Vec::new();
    for s in STANDARD {
        let config = SynthConfig {
            scenes: s.scenes,
            seed: s.seed,
            split: s.split,
            ..SynthConfig::default()
        };
        let summary = generate(&config, &root.join(s.dir))?;
        if s.split == Split::Train && summary.commands < STANDARD_MIN_TRAIN_COMMANDS {
            anyhow::bail!(
                "standard train split has {} commands, fewer than {STANDARD_MIN_TRAIN_COMMANDS}",
                summary.commands
            );
        }
        out.push((s, summary));
    }
    Ok(out)
}

/// One rendered scene, in memory.
#[derive(Clone, Debug)]
pub struct Scene {
    pub camera: Camera,
    /// RGB bytes, row-major, `width * height * 3` (empty from [`scene_geometry`]).
    pub rgb: Vec<u8>,
    /// The drivable road surface (carriageway and side roads), for checking regions.
    pub road: Mask,
    pub night: bool,
    pub scene_token: String,
    pub sample_token: String,
    pub commands: Vec<SceneCommand>,
    /// Every object's 3-D box (scenery too), for planning around them.
    pub objects: Vec<SceneObject>,
}

/// One object's 3-D box in the camera frame, as a Talk2Car record gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneObject {
    /// The nuScenes class, `None` for scenery nuScenes does not annotate.
    pub obj_name: Option<&'static str>,
    /// What it is (`car`, `tree`, ...).
    pub kind: &'static str,
    pub box_token: String,
    pub translation: [f64; 3],
    /// `[w, l, h]` metres.
    pub size: [f64; 3],
    /// Quaternion (w, x, y, z).
    pub rotation: [f64; 4],
}

#[derive(Clone, Debug)]
pub struct SceneCommand {
    pub command: String,
    pub category: Category,
    pub command_token: String,
    pub object: ReferredObject,
    /// Where the car should go: projected from the ground plane, occluders not removed.
    pub region: Mask,
}

/// The referred object's boxes, as the Talk2Car record carries them.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferredObject {
    pub obj_name: &'static str,
    pub box_token: String,
    /// `[x, y, w, h]`, clipped to the image.
    pub box_2d: [u32; 4],
    /// Box centre in the camera frame (metres).
    pub translation: [f64; 3],
    /// `[w, l, h]` metres.
    pub size: [f64; 3],
    /// Quaternion (w, x, y, z).
    pub rotation: [f64; 4],
}

/// Layouts tried before settling for a scene with fewer than two commands (only happens
/// for tiny images, where most regions cover too few pixel centres).
const MAX_LAYOUTS: usize = 40;

/// Renders scene `index` of the set `seed` at `size` (width, height).
pub fn render_scene(seed: u64, index: u64, size: (u32, u32)) -> Scene {
    compose_scene(seed, index, size, true)
}

/// Scene `index` without painting the picture (`rgb` is empty): its regions, road and
/// objects, for checking the planner on many scenes quickly.
pub fn scene_geometry(seed: u64, index: u64, size: (u32, u32)) -> Scene {
    compose_scene(seed, index, size, false)
}

fn compose_scene(seed: u64, index: u64, size: (u32, u32), paint: bool) -> Scene {
    let (width, height) = size;
    let cam = camera::for_image(width, height);
    let mut rng = Rng::for_stream(seed, index, 0);
    let attempt = |rng: &mut Rng| {
        let world = layout::build(rng);
        let coverage = draw::Coverage::new(&world, &cam);
        let refs = referable(&world, &cam, &coverage);
        let usable: Vec<bool> = refs.iter().map(Option::is_some).collect();
        let chosen = commands::choose(&world, &cam, &usable, &coverage, rng);
        (world, refs, chosen)
    };
    let mut best = attempt(&mut rng);
    for _ in 1..MAX_LAYOUTS {
        if best.2.len() >= 2 {
            break;
        }
        let next = attempt(&mut rng);
        if next.2.len() > best.2.len() {
            best = next;
        }
    }
    let (world, refs, chosen) = best;
    let rgb = if paint {
        draw::paint(&world, &cam).unwrap_or_else(|| vec![0; width as usize * height as usize * 3])
    } else {
        Vec::new()
    };
    let mut road = Mask::new(width, height);
    cam.fill_ground_rects(&mut road, &world.road.surface());
    // Tokens come from their own stream so they never disturb the layout's draws.
    let mut tokens = Rng::for_stream(seed, index, 1);
    let scene_token = tokens.token();
    let sample_token = tokens.token();
    let box_tokens: Vec<String> = world.objects.iter().map(|_| tokens.token()).collect();
    let object_box = |o: &layout::Object| {
        (
            [
                round4(o.foot.x),
                round4(cam.height_m - o.height / 2.0),
                round4(o.foot.z),
            ],
            [
                round4(o.foot.width),
                round4(o.foot.length),
                round4(o.height),
            ],
            o.foot.heading.quaternion(),
        )
    };
    let objects = world
        .objects
        .iter()
        .zip(&box_tokens)
        .map(|(o, token)| {
            let (translation, size, rotation) = object_box(o);
            SceneObject {
                obj_name: o.kind.obj_name(),
                kind: o.kind.name(),
                box_token: token.clone(),
                translation,
                size,
                rotation,
            }
        })
        .collect();
    let commands = chosen
        .into_iter()
        .filter_map(|c| {
            let (obj_name, box_2d) = refs[c.object]?;
            let (translation, size, rotation) = object_box(&world.objects[c.object]);
            Some(SceneCommand {
                command: c.text,
                category: c.category,
                command_token: tokens.token(),
                object: ReferredObject {
                    obj_name,
                    box_token: box_tokens[c.object].clone(),
                    box_2d,
                    translation,
                    size,
                    rotation,
                },
                region: c.region,
            })
        })
        .collect();
    Scene {
        camera: cam,
        rgb,
        road,
        night: world.night,
        scene_token,
        sample_token,
        commands,
        objects,
    }
}

/// For each object that can be referred to, its nuScenes class and 2-D box: it must have
/// a class, a 2-D box of some size, and be mostly unoccluded.
fn referable(
    world: &World,
    cam: &Camera,
    coverage: &draw::Coverage,
) -> Vec<Option<(&'static str, [u32; 4])>> {
    let min_area = (cam.width as u64 * cam.height as u64 / 3000).max(12);
    let visible = coverage.visible_fractions();
    world
        .objects
        .iter()
        .zip(visible)
        .map(|(o, v)| {
            let name = o.kind.obj_name()?;
            let b = cam.box_2d(&o.block().corners(cam.height_m))?;
            (b[2] as u64 * b[3] as u64 >= min_area && v >= 0.4).then_some((name, b))
        })
        .collect()
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}
