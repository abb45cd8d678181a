//! `regseg plan`: from a sample's region to a drivable path. The region (a mask PNG, a
//! probability map, a model run on the image, or by default the sample's latest revision
//! or the folder's ground-truth mask) goes onto the ground through the camera, its centre
//! becomes the goal, and RRT* plans the car's path around the frame's boxes. Writes
//! `plan.json`, the path over the image and a bird's-eye view.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

use super::plan_source::{self, DefaultRegion, Source};
use regseg_core::mask::Mask;
use regseg_plan as plan;
use regseg_plan::calibration::{self, CalibrationChoice, ChosenCamera};
use regseg_plan::goal::GoalMode;
use regseg_plan::rrt_star::PlannerConfig;
use regseg_plan::steer::Steering;
use regseg_plan::{PlanRequest, Region, render};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SteeringArg {
    Dubins,
    ReedsShepp,
    Holonomic,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A project folder (with --sample) or an RNR / synthetic split folder (with --index).
    pub source: PathBuf,
    /// The project sample's token.
    #[arg(long)]
    pub sample: Option<String>,
    /// The record's index in the folder's `{split}_commands.json`.
    #[arg(long)]
    pub index: Option<usize>,
    /// The folder's split (train, val, test); needed only when it holds several.
    #[arg(long)]
    pub split: Option<String>,
    /// Plan to this mask (PNG, any value > 0 is region) instead of the default region.
    #[arg(long, conflicts_with_all = ["map", "model"])]
    pub mask: Option<PathBuf>,
    /// Plan to this probability map: an 8-bit or 16-bit grayscale PNG (white = 1) or a
    /// float32 .npy (as `regseg predict --out-npy` writes), resized to the image.
    #[arg(long, conflicts_with = "model")]
    pub map: Option<PathBuf>,
    /// Run this model on the image and command, and plan to its probability map.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long, help = super::consent::FLAG_HELP)]
    pub allow_torchscript: bool,
    /// The goal: the region's ground centroid (moved to room if needed), or the paper's
    /// literal reading, its centre pixel.
    #[arg(long, default_value = "region-centroid")]
    pub goal: GoalMode,
    /// Camera: a, b or auto (Talk2Car's two calibrations, chosen per record by how well
    /// the 3-D box reprojects); default auto, or the folder's camera.json when it has one.
    #[arg(long)]
    pub calibration: Option<CalibrationChoice>,
    #[arg(long, value_enum, default_value = "dubins")]
    pub steering: SteeringArg,
    /// Turning radius, metres.
    #[arg(long, default_value_t = 5.0)]
    pub radius: f64,
    /// RRT* iterations (1 to 50,000).
    #[arg(long, default_value_t = 2000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new()
        .range(1..=regseg_plan::rrt_star::MAX_ITERATIONS as u64))]
    pub iterations: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Metres every obstacle footprint grows by.
    #[arg(long, default_value_t = plan::DEFAULT_MARGIN)]
    pub margin: f64,
    /// Probability at or above which a map's cell is region.
    #[arg(long, default_value_t = plan::DEFAULT_THRESHOLD)]
    pub threshold: f32,
    /// Do not confine the car to the road mask a synthetic split provides.
    #[arg(long)]
    pub no_road: bool,
    /// Write plan.json, plan_image.png and plan_birdseye.png into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print plan.json.
    #[arg(long)]
    pub json: bool,
}

/// A map file at `width` x `height` (nearest neighbour), values in [0, 1].
fn read_map(path: &Path, width: u32, height: u32) -> anyhow::Result<Vec<f32>> {
    let (w, h, values) = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        read_npy(path)?
    } else {
        let img = image::open(path)
            .with_context(|| format!("reading probability map {}", path.display()))?
            .into_luma16();
        let (w, h) = img.dimensions();
        (
            w as usize,
            h as usize,
            img.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        )
    };
    if w == 0 || h == 0 {
        bail!("probability map {} is empty", path.display());
    }
    if values
        .iter()
        .any(|v: &f32| !v.is_finite() || *v < -1e-6 || *v > 1.0 + 1e-6)
    {
        bail!(
            "probability map {} has values outside [0, 1]",
            path.display()
        );
    }
    let mut out = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height as usize {
        let sy = (y * h / height as usize).min(h - 1);
        for x in 0..width as usize {
            let sx = (x * w / width as usize).min(w - 1);
            out.push(values[sy * w + sx]);
        }
    }
    Ok(out)
}

/// A 2-D little-endian float32 C-order NumPy array.
fn read_npy(path: &Path) -> anyhow::Result<(usize, usize, Vec<f32>)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let bad = || anyhow!("{} is not a 2-D float32 .npy file", path.display());
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad());
    }
    let (hlen, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        let b = bytes.get(8..12).ok_or_else(bad)?;
        (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
    };
    let header =
        std::str::from_utf8(bytes.get(start..start + hlen).ok_or_else(bad)?).map_err(|_| bad())?;
    if !header.contains("'<f4'") || header.contains("'fortran_order': True") {
        return Err(bad());
    }
    let shape = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(bad)?;
    let dims: Vec<usize> = shape
        .trim_start_matches([' ', '('])
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| bad()))
        .collect::<anyhow::Result<_>>()?;
    let [h, w] = dims[..] else {
        return Err(bad());
    };
    let data = &bytes[start + hlen..];
    if data.len() != w * h * 4 {
        return Err(bad());
    }
    let values = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((w, h, values))
}

/// The image's RGB and size, if it can be read.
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

fn read_mask(path: &Path) -> anyhow::Result<Mask> {
    regseg_core::mask_png::read_png_file(path)
        .with_context(|| format!("reading mask {}", path.display()))
}

enum RegionData {
    Mask(Mask),
    Map(Vec<f32>),
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let src = match (&a.sample, a.index) {
        (Some(t), None) => plan_source::from_project(&a.source, t)?,
        (None, Some(i)) => plan_source::from_folder(&a.source, a.split.as_deref(), i)?,
        _ => bail!(
            "name exactly one of --sample (a project) or --index (an RNR or synthetic folder)"
        ),
    };
    anyhow::ensure!(
        a.radius > 0.0 && a.radius.is_finite(),
        "--radius {} is not a positive length",
        a.radius
    );
    anyhow::ensure!(
        a.margin >= 0.0 && a.margin.is_finite(),
        "--margin {} is not a length",
        a.margin
    );
    anyhow::ensure!(
        (0.0..=1.0).contains(&a.threshold),
        "--threshold {} is not in [0, 1]",
        a.threshold
    );
    let image = read_image(&src)?;
    let mut notes = src.notes.clone();
    let region = if let Some(p) = &a.mask {
        RegionData::Mask(read_mask(p)?)
    } else if let Some(model) = &a.model {
        let img = image
            .as_ref()
            .ok_or_else(|| anyhow!("{}: the model needs the image, which is missing", src.label))?;
        let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
        let consent = super::consent::for_model(model, a.allow_torchscript)?;
        let seg = regseg_model::predict::open(model, device, &consent)?;
        let pred = regseg_model::predict::predict(seg.as_ref(), img, &src.command)?;
        RegionData::Map(pred.probabilities_at(img.width(), img.height()))
    } else if let Some(p) = &a.map {
        let (w, h) = image
            .as_ref()
            .map(|i| i.dimensions())
            .or(src.camera.as_ref().map(|c| (c.width, c.height)))
            .unwrap_or(calibration::TALK2CAR_SIZE);
        RegionData::Map(read_map(p, w, h)?)
    } else {
        match &src.default_region {
            Some(DefaultRegion::File(p)) => RegionData::Mask(read_mask(p)?),
            Some(DefaultRegion::Mask(m, what)) => {
                notes.push(format!("region: {what}"));
                RegionData::Mask((**m).clone())
            }
            None => bail!(
                "{} has no mask yet: give --mask, --map or --model",
                src.label
            ),
        }
    };
    let size = match (&region, &image) {
        (RegionData::Mask(m), _) => (m.width(), m.height()),
        (RegionData::Map(_), Some(i)) => i.dimensions(),
        (RegionData::Map(_), None) => src
            .camera
            .as_ref()
            .map(|c| (c.width, c.height))
            .unwrap_or(calibration::TALK2CAR_SIZE),
    };
    if let Some(img) = &image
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
    if src.box3d.is_none() {
        notes.push("the sample has no 3-D box: its referred object is not an obstacle".to_string());
    }
    let camera = match (a.calibration, &src.camera) {
        (None, Some(cam)) => ChosenCamera {
            residual_px: match (&src.box3d, &src.box2d) {
                (Some(b3), Some(b2)) => calibration::box_residual(cam, b3, b2),
                _ => None,
            },
            camera: cam.scaled_to(size.0, size.1),
            note: None,
        },
        (choice, _) => calibration::choose(
            choice.unwrap_or(CalibrationChoice::Auto),
            src.box3d.as_ref(),
            src.box2d.as_ref(),
            size,
        ),
    };
    let road = match (&src.road, a.no_road) {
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
            Some(m)
        }
        _ => None,
    };
    let steering = match a.steering {
        SteeringArg::Dubins => Steering::Dubins { radius: a.radius },
        SteeringArg::ReedsShepp => Steering::ReedsShepp { radius: a.radius },
        SteeringArg::Holonomic => Steering::Holonomic,
    };
    let planner = PlannerConfig {
        iterations: a.iterations,
        ..PlannerConfig::new(steering, a.seed)
    };
    let req = PlanRequest {
        camera,
        region: match &region {
            RegionData::Mask(m) => Region::Mask(m),
            RegionData::Map(p) => Region::Map(p),
        },
        threshold: a.threshold,
        boxes: src.boxes.clone(),
        road: road.as_ref(),
        margin: a.margin,
        goal_mode: a.goal,
        planner,
        notes,
    };
    let outcome = plan::plan(&req);
    let json = outcome.report.to_json();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let write = |name: &str, bytes: &[u8]| {
            let p = dir.join(name);
            regseg_core::atomic_file::write_atomic(&p, bytes)
                .with_context(|| format!("writing {}", p.display()))
        };
        write("plan.json", json.as_bytes())?;
        write("plan_birdseye.png", &render::birds_eye(&outcome)?)?;
        if let Some(img) = &image {
            let tint: Option<Vec<u8>> = match &region {
                RegionData::Mask(m) => Some(m.as_bytes().to_vec()),
                RegionData::Map(p) => Some(p.iter().map(|&v| u8::from(v >= a.threshold)).collect()),
            };
            write(
                "plan_image.png",
                &render::on_image(&outcome, img.as_raw(), tint.as_deref())?,
            )?;
        }
    }
    if a.json {
        outln!("{json}")?;
        return Ok(());
    }
    let r = &outcome.report;
    outln!("{}: {}", src.label, src.command)?;
    outln!(
        "camera {}{}",
        r.camera.camera.name,
        r.camera
            .residual_px
            .map(|v| format!(" (box residual {v:.1} px)"))
            .unwrap_or_default()
    )?;
    match (&r.goal, r.length_m) {
        (Some(g), Some(len)) => outln!(
            "{}: goal ({:.1}, {:.1}) m heading {:.0} deg ({:?}), path {len:.1} m, {} iterations, {} nodes",
            r.status.as_str(),
            g.pose.x,
            g.pose.z,
            g.pose.heading.to_degrees(),
            g.source,
            r.iterations,
            r.nodes
        )?,
        _ => outln!(
            "{}: {}",
            r.status.as_str(),
            r.reason.as_deref().unwrap_or("")
        )?,
    }
    if let Some(reason) = r.reason.as_deref().filter(|_| r.goal.is_some()) {
        outln!("  {reason}")?;
    }
    for w in &r.notes {
        outln!("note: {w}")?;
    }
    if let Some(dir) = &a.out {
        outln!("wrote {}", dir.display())?;
    }
    Ok(())
}
