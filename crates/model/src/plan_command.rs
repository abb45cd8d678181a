//! What `regseg plan` does: gathers a sample (`plan_source`), takes its region (a mask
//! file, a probability map file, the model's map of the image, or by default the sample's
//! latest revision or the folder's ground truth), picks the camera, plans, and writes
//! `plan.json`, the path over the image and the bird's-eye view into `out`. Printing is
//! the caller's.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

use crate::plan_source::{self, DefaultRegion, Source};
use crate::torchscript::CodeConsent;
use regseg_core::mask::Mask;
use regseg_plan::calibration::{self, CalibrationChoice};
use regseg_plan::goal::GoalMode;
use regseg_plan::rrt_star::PlannerConfig;
use regseg_plan::steer::Steering;
use regseg_plan::{PlanOutcome, PlanRequest, Region, map_file, render};

/// Which sample to plan for.
#[derive(Clone, Debug)]
pub enum SampleRef {
    /// A project sample by token.
    Project { root: PathBuf, token: String },
    /// Record `index` of an RNR or synthetic split folder (the split found when `None`).
    Folder {
        dir: PathBuf,
        split: Option<String>,
        index: usize,
    },
}

/// Where the region comes from.
#[derive(Clone, Debug)]
pub enum RegionChoice {
    /// The sample's latest revision, or the folder's ground-truth mask.
    Default,
    /// A mask PNG (any value > 0 is region).
    Mask(PathBuf),
    /// A probability map file ([`map_file`]).
    Map(PathBuf),
    /// This model run on the image and command.
    Model(PathBuf),
}

/// How the car steers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SteeringKind {
    Dubins,
    ReedsShepp,
    Holonomic,
}

/// One `regseg plan`.
#[derive(Clone, Debug)]
pub struct PlanCommand {
    pub sample: SampleRef,
    pub region: RegionChoice,
    pub goal: GoalMode,
    /// Talk2Car's calibration; `None`: the folder's camera, else `auto`.
    pub calibration: Option<CalibrationChoice>,
    pub steering: SteeringKind,
    /// Turning radius, metres.
    pub radius: f64,
    pub iterations: usize,
    pub seed: u64,
    /// Metres every obstacle footprint grows by.
    pub margin: f64,
    /// Probability at or above which a map's cell is region.
    pub threshold: f32,
    /// Do not confine the car to the folder's road mask.
    pub no_road: bool,
    /// Folder for `plan.json`, `plan_image.png` and `plan_birdseye.png`.
    pub out: Option<PathBuf>,
}

/// A plan, with what a reader is told about it.
pub struct SamplePlan {
    /// The sample, for messages: `project P, sample T` or `folder F, val 12`.
    pub label: String,
    pub command: String,
    pub outcome: PlanOutcome,
    /// `plan.json`.
    pub json: String,
}

enum RegionData {
    Mask(Mask),
    Map(Vec<f32>),
}

fn read_mask(path: &Path) -> anyhow::Result<Mask> {
    regseg_core::mask_png::read_png_file(path)
        .with_context(|| format!("reading mask {}", path.display()))
}

/// The image's RGB, if the sample has one.
fn read_image(src: &Source) -> anyhow::Result<Option<image::RgbImage>> {
    match &src.image {
        Some(p) => Ok(Some(
            image::open(p)
                .with_context(|| format!("reading image {}", p.display()))?
                .to_rgb8(),
        )),
        None => Ok(None),
    }
}

/// Refuses a radius, margin or threshold no plan can use.
fn check_numbers(cmd: &PlanCommand) -> anyhow::Result<()> {
    anyhow::ensure!(
        cmd.radius > 0.0 && cmd.radius.is_finite(),
        "--radius {} is not a positive length",
        cmd.radius
    );
    anyhow::ensure!(
        cmd.margin >= 0.0 && cmd.margin.is_finite(),
        "--margin {} is not a length",
        cmd.margin
    );
    anyhow::ensure!(
        (0.0..=1.0).contains(&cmd.threshold),
        "--threshold {} is not in [0, 1]",
        cmd.threshold
    );
    Ok(())
}

/// The region as the command asks for it; a default revision is named in `notes`.
fn read_region(
    cmd: &PlanCommand,
    src: &Source,
    image: Option<&image::RgbImage>,
    consent: &mut dyn FnMut(&Path) -> anyhow::Result<CodeConsent>,
    notes: &mut Vec<String>,
) -> anyhow::Result<RegionData> {
    Ok(match &cmd.region {
        RegionChoice::Mask(p) => RegionData::Mask(read_mask(p)?),
        RegionChoice::Model(model) => {
            let img = image.ok_or_else(|| {
                anyhow!("{}: the model needs the image, which is missing", src.label)
            })?;
            let device = crate::device::choose().map_err(anyhow::Error::msg)?;
            let consent = consent(model)?;
            let seg = crate::predict::open(model, device, &consent)?;
            let pred = crate::predict::predict(seg.as_ref(), img, &src.command)?;
            RegionData::Map(pred.probabilities_at(img.width(), img.height()))
        }
        RegionChoice::Map(p) => {
            let (w, h) = image
                .map(|i| i.dimensions())
                .or(src.camera.as_ref().map(|c| (c.width, c.height)))
                .unwrap_or(calibration::TALK2CAR_SIZE);
            RegionData::Map(map_file::read_map(p, w, h)?)
        }
        RegionChoice::Default => match &src.default_region {
            Some(DefaultRegion::File(p)) => RegionData::Mask(read_mask(p)?),
            Some(DefaultRegion::Mask(m, what)) => {
                notes.push(format!("region: {what}"));
                RegionData::Mask((**m).clone())
            }
            None => bail!(
                "{} has no mask yet: give --mask, --map or --model",
                src.label
            ),
        },
    })
}

/// The region's size (the image's, which it must match).
fn region_size(
    region: &RegionData,
    image: Option<&image::RgbImage>,
    src: &Source,
) -> anyhow::Result<(u32, u32)> {
    let size = match (region, image) {
        (RegionData::Mask(m), _) => (m.width(), m.height()),
        (RegionData::Map(_), Some(i)) => i.dimensions(),
        (RegionData::Map(_), None) => src
            .camera
            .as_ref()
            .map(|c| (c.width, c.height))
            .unwrap_or(calibration::TALK2CAR_SIZE),
    };
    if let Some(img) = image
        && img.dimensions() != size
    {
        bail!(
            "the region is {}x{} but the image {}x{}",
            size.0,
            size.1,
            img.width(),
            img.height()
        );
    }
    Ok(size)
}

/// The folder's road mask, unless the command leaves it out; it must be the image's size.
fn read_road(cmd: &PlanCommand, src: &Source, size: (u32, u32)) -> anyhow::Result<Option<Mask>> {
    match (&src.road, cmd.no_road) {
        (Some(p), false) => {
            let m = read_mask(p)?;
            anyhow::ensure!(
                (m.width(), m.height()) == size,
                "road mask {} is {}x{}, not the image's {}x{}",
                p.display(),
                m.width(),
                m.height(),
                size.0,
                size.1
            );
            Ok(Some(m))
        }
        _ => Ok(None),
    }
}

fn planner(cmd: &PlanCommand) -> PlannerConfig {
    let steering = match cmd.steering {
        SteeringKind::Dubins => Steering::Dubins { radius: cmd.radius },
        SteeringKind::ReedsShepp => Steering::ReedsShepp { radius: cmd.radius },
        SteeringKind::Holonomic => Steering::Holonomic,
    };
    PlannerConfig {
        iterations: cmd.iterations,
        ..PlannerConfig::new(steering, cmd.seed)
    }
}

/// Writes `plan.json`, `plan_birdseye.png` and, when there is an image, `plan_image.png`
/// (the region tinted) into `dir`.
fn write_files(
    dir: &Path,
    plan: &SamplePlan,
    image: Option<&image::RgbImage>,
    region: &RegionData,
    threshold: f32,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        regseg_core::atomic_file::write_atomic(&p, bytes)
            .with_context(|| format!("writing {}", p.display()))
    };
    write("plan.json", plan.json.as_bytes())?;
    write("plan_birdseye.png", &render::birds_eye(&plan.outcome)?)?;
    if let Some(img) = image {
        let tint: Option<Vec<u8>> = match region {
            RegionData::Mask(m) => Some(m.as_bytes().to_vec()),
            RegionData::Map(p) => Some(p.iter().map(|&v| u8::from(v >= threshold)).collect()),
        };
        write(
            "plan_image.png",
            &render::on_image(&plan.outcome, img.as_raw(), tint.as_deref())?,
        )?;
    }
    Ok(())
}

/// Runs `regseg plan`. `consent` is asked for the model's consent when the region is a
/// model's map, once the image is read.
pub fn run_command(
    cmd: &PlanCommand,
    consent: &mut dyn FnMut(&Path) -> anyhow::Result<CodeConsent>,
) -> anyhow::Result<SamplePlan> {
    let src = match &cmd.sample {
        SampleRef::Project { root, token } => plan_source::from_project(root, token)?,
        SampleRef::Folder { dir, split, index } => {
            plan_source::from_folder(dir, split.as_deref(), *index)?
        }
    };
    check_numbers(cmd)?;
    let image = read_image(&src)?;
    let mut notes = src.notes.clone();
    let region = read_region(cmd, &src, image.as_ref(), consent, &mut notes)?;
    let size = region_size(&region, image.as_ref(), &src)?;
    if src.box3d.is_none() {
        notes.push("the sample has no 3-D box: its referred object is not an obstacle".to_string());
    }
    let camera = calibration::for_record(
        cmd.calibration,
        src.camera.as_ref(),
        src.box3d.as_ref(),
        src.box2d.as_ref(),
        size,
    );
    let road = read_road(cmd, &src, size)?;
    let req = PlanRequest {
        camera,
        region: match &region {
            RegionData::Mask(m) => Region::Mask(m),
            RegionData::Map(p) => Region::Map(p),
        },
        threshold: cmd.threshold,
        boxes: src.boxes.clone(),
        road: road.as_ref(),
        margin: cmd.margin,
        goal_mode: cmd.goal,
        planner: planner(cmd),
        notes,
    };
    let outcome = regseg_plan::plan(&req);
    let plan = SamplePlan {
        json: outcome.report.to_json(),
        label: src.label,
        command: src.command,
        outcome,
    };
    if let Some(dir) = &cmd.out {
        write_files(dir, &plan, image.as_ref(), &region, cmd.threshold)?;
    }
    Ok(plan)
}
