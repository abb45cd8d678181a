//! `regseg plan`: from a sample's region to a drivable path. The region (a mask PNG, a
//! probability map, a model run on the image, or by default the sample's latest revision
//! or the folder's ground-truth mask) goes onto the ground through the camera, its centre
//! becomes the goal, and RRT* plans the car's path around the frame's boxes. Writes
//! `plan.json`, the path over the image and a bird's-eye view.

use std::path::PathBuf;

use anyhow::bail;

use regseg_model::plan_command::{PlanCommand, RegionChoice, SampleRef, SteeringKind};
use regseg_plan as plan;
use regseg_plan::calibration::CalibrationChoice;
use regseg_plan::goal::GoalMode;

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
    pub steering: SteeringKind,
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

/// The flags as the library's command.
fn command_of(a: &Args) -> anyhow::Result<PlanCommand> {
    let sample = match (&a.sample, a.index) {
        (Some(t), None) => SampleRef::Project {
            root: a.source.clone(),
            token: t.clone(),
        },
        (None, Some(i)) => SampleRef::Folder {
            dir: a.source.clone(),
            split: a.split.clone(),
            index: i,
        },
        _ => bail!(
            "name exactly one of --sample (a project) or --index (an RNR or synthetic folder)"
        ),
    };
    // clap lets at most one of them through.
    let region = match (&a.mask, &a.model, &a.map) {
        (Some(p), _, _) => RegionChoice::Mask(p.clone()),
        (None, Some(m), _) => RegionChoice::Model(m.clone()),
        (None, None, Some(p)) => RegionChoice::Map(p.clone()),
        (None, None, None) => RegionChoice::Default,
    };
    Ok(PlanCommand {
        sample,
        region,
        goal: a.goal,
        calibration: a.calibration,
        steering: a.steering,
        radius: a.radius,
        iterations: a.iterations,
        seed: a.seed,
        margin: a.margin,
        threshold: a.threshold,
        no_road: a.no_road,
        out: a.out.clone(),
    })
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let cmd = command_of(a)?;
    let planned = regseg_model::plan_command::run_command(&cmd, &mut |model| {
        super::consent::for_model(model, a.allow_torchscript)
    })?;
    if a.json {
        outln!("{}", planned.json)?;
        return Ok(());
    }
    let r = &planned.outcome.report;
    outln!("{}: {}", planned.label, planned.command)?;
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
