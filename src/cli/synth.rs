//! `regseg synth`: render a synthetic Talk2Car-RegSeg split, or the standard splits.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use crate::synth::{self, Split, SynthConfig, SynthSummary};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(
        long,
        required_unless_present = "standard",
        conflicts_with = "standard"
    )]
    pub out: Option<PathBuf>,
    /// Number of scenes; each gets 2 to 5 commands.
    #[arg(long, default_value_t = 100)]
    pub scenes: usize,
    /// Seed: the same seed always writes byte-identical files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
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
    /// Write the fixed standard splits into DIR: synth-train (seed 20210001, 1,000 scenes),
    /// synth-val (20210002, 300) and synth-test (20210003, 150), all 1600x900.
    #[arg(long, value_name = "DIR")]
    pub standard: Option<PathBuf>,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s:?}"))?;
    let n = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("{v:?}: {e}"));
    Ok((n(w)?, n(h)?))
}

fn print_summary(name: &str, s: &SynthSummary, secs: f64) {
    println!(
        "{name}: {} scenes ({} at night), {} commands in {secs:.1} s ({:.1} scenes/s)",
        s.scenes,
        s.night_scenes,
        s.commands,
        s.scenes as f64 / secs.max(1e-9)
    );
    for (c, n) in &s.per_category {
        println!("  {:<16} {n}", c.id());
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let start = Instant::now();
    if let Some(root) = &args.standard {
        for (split, summary) in synth::generate_standard(root)? {
            let dir = root.join(split.dir);
            println!("{} (seed {})", dir.display(), split.seed);
            print_summary(
                split.split.as_str(),
                &summary,
                start.elapsed().as_secs_f64(),
            );
        }
        return Ok(());
    }
    let out = args.out.as_ref().context("--out is required")?;
    let config = SynthConfig {
        scenes: args.scenes,
        seed: args.seed,
        width: args.size.0,
        height: args.size.1,
        split: args.split,
        overlays: args.overlays,
    };
    let summary = synth::generate(&config, out)?;
    println!("{}", out.display());
    print_summary(args.split.as_str(), &summary, start.elapsed().as_secs_f64());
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
