//! `regseg synth`: render a synthetic Talk2Car-RegSeg split, the standard splits, or the
//! demo project (the embedded sample, `dataset/sample/`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::output::OutputError;

use regseg_synth as synth;
use regseg_synth::demo_project::{self, DemoConfig};
use regseg_synth::{ImageLayout, Split, SynthConfig, SynthSummary};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(
        long,
        required_unless_present_any = ["standard", "demo_project", "tool_study"],
        conflicts_with_all = ["standard", "demo_project"]
    )]
    pub out: Option<PathBuf>,
    /// Number of scenes (1 to 100,000); each gets 2 to 5 commands. Default 100, or 40 with
    /// --demo-project.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new()
        .range(1..=regseg_synth::MAX_SCENES as u64))]
    pub scenes: Option<usize>,
    /// Seed: the same seed always writes byte-identical files (and makes the same demo
    /// team choices). Default 0, or 20261213 (the committed sample) with --demo-project.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1600x900", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Split the files are named for (train, val or test).
    #[arg(long, default_value = "train")]
    pub split: Split,
    /// Also write overlays/overlay_{split}_{idx}.jpg (region and referred box drawn over
    /// the image) for checking by eye.
    #[arg(long)]
    pub overlays: bool,
    /// One image file per scene (`img_{split}_{scene}.jpg`), named by all its commands,
    /// instead of Talk2Car's identical copy per command.
    #[arg(long)]
    pub image_per_scene: bool,
    /// Write the fixed standard splits into DIR: synth-train (seed 20210001, 1,000 scenes),
    /// synth-val (20210002, 300) and synth-test (20210003, 150), all 1600x900.
    #[arg(long, value_name = "DIR", conflicts_with = "demo_project")]
    pub standard: Option<PathBuf>,
    /// Build the demo project in DIR (new or empty): render the scenes (one image each),
    /// import them as `regseg import talk2car --copy-images` does, and have a scripted team
    /// (annotators ana and ben, reviewers rev-kim, rev-lee and rev-mo, maintainer max)
    /// annotate and review them through the workflow, leaving every state. This is how
    /// `dataset/sample/` is made.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["overlays", "image_per_scene", "split"])]
    pub demo_project: Option<PathBuf>,
    /// Write nothing: measure the region tools instead (the scripted annotator reaching
    /// IoU 0.9 from an empty mask with each tool first) on --scenes roughened scenes
    /// (default 40) of --seed at --size, and print the table.
    #[arg(long, conflicts_with_all = ["out", "standard", "demo_project"])]
    pub tool_study: bool,
    /// Roughen the images (blotches and grain) so the road is not one flat colour, as on
    /// real frames; the regions are unchanged.
    #[arg(long)]
    pub roughen: bool,
    /// With --tool-study: print JSON.
    #[arg(long, requires = "tool_study")]
    pub json: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s:?}"))?;
    let n = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("{v:?}: {e}"));
    let (w, h) = (n(w)?, n(h)?);
    regseg_synth::check_size(w, h)?;
    Ok((w, h))
}

fn print_summary(name: &str, s: &SynthSummary, secs: f64) -> Result<(), OutputError> {
    outln!(
        "{name}: {} scenes ({} at night), {} commands in {secs:.1} s ({:.1} scenes/s)",
        s.scenes,
        s.night_scenes,
        s.commands,
        s.scenes as f64 / secs.max(1e-9)
    )?;
    for (c, n) in &s.per_category {
        outln!("  {:<16} {n}", c.id())?;
    }
    Ok(())
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let start = Instant::now();
    if args.tool_study {
        let study = synth::tool_study::run(
            args.seed.unwrap_or(0),
            args.scenes.unwrap_or(40),
            args.size,
            synth::texture::Roughness::default(),
        );
        if args.json {
            outln!("{}", serde_json::to_string_pretty(&study)?)?;
            return Ok(());
        }
        outln!(
            "{} commands on {} roughened scenes ({} x {}, blotches ±{}, grain ±{}), {:.1} s",
            study.commands,
            study.scenes,
            study.size.0,
            study.size.1,
            study.blotch,
            study.grain,
            start.elapsed().as_secs_f64()
        )?;
        for (target, rows) in [
            ("each command's navigable region", &study.rows),
            ("each scene's road surface", &study.road_rows),
        ] {
            outln!("actions to IoU 0.9 with {target}:")?;
            outln!(
                "{:<18} {:>8} {:>8} {:>10} {:>10}",
                "tool",
                "median",
                "mean",
                "reached %",
                "<= 3 %"
            )?;
            for r in rows {
                outln!(
                    "{:<18} {:>8.1} {:>8.2} {:>10.1} {:>10.1}",
                    r.tool,
                    r.median_actions,
                    r.mean_actions,
                    r.reached_pct,
                    r.within_three_pct
                )?;
            }
        }
        return Ok(());
    }
    if let Some(root) = &args.standard {
        for (split, summary) in synth::generate_standard(root)? {
            let dir = root.join(split.dir);
            outln!("{} (seed {})", dir.display(), split.seed)?;
            print_summary(
                split.split.as_str(),
                &summary,
                start.elapsed().as_secs_f64(),
            )?;
        }
        return Ok(());
    }
    if let Some(dir) = &args.demo_project {
        return run_demo(args, dir, start);
    }
    let out = args.out.as_ref().context("--out is required")?;
    let config = SynthConfig {
        scenes: args.scenes.unwrap_or(100),
        seed: args.seed.unwrap_or(0),
        width: args.size.0,
        height: args.size.1,
        split: args.split,
        overlays: args.overlays,
        roughness: args.roughen.then(synth::texture::Roughness::default),
    };
    let layout = if args.image_per_scene {
        ImageLayout::PerScene
    } else {
        ImageLayout::PerCommand
    };
    let summary = synth::generate_with_layout(&config, layout, out)?;
    outln!("{}", out.display())?;
    print_summary(args.split.as_str(), &summary, start.elapsed().as_secs_f64())?;
    Ok(())
}

fn run_demo(args: &Args, dir: &std::path::Path, start: Instant) -> anyhow::Result<()> {
    let defaults = DemoConfig::default();
    let config = DemoConfig {
        scenes: args.scenes.unwrap_or(defaults.scenes),
        seed: args.seed.unwrap_or(defaults.seed),
        width: args.size.0,
        height: args.size.1,
    };
    let summary = demo_project::build(&config, dir)?;
    outln!("{} (seed {})", dir.display(), config.seed)?;
    print_summary("val", &summary.synth, start.elapsed().as_secs_f64())?;
    let team = &summary.team;
    outln!(
        "demo team: {} events, {} category overrides, {} reopened",
        team.events,
        team.category_overrides,
        team.reopened
    )?;
    for (state, n) in &team.states {
        outln!("  {:<16} {n}", state.id())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_parses_and_rejects_garbage() {
        assert_eq!(parse_size("1600x900"), Ok((1600, 900)));
        assert_eq!(parse_size("320X180"), Ok((320, 180)));
        assert!(parse_size("1600").is_err());
        assert!(parse_size("ax9").is_err());
    }
}
