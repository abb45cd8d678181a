//! What each region tool saves a person, measured as interactive-segmentation papers do:
//! the scripted annotator (`core::scripted_annotator`) reaches IoU 0.9 with the ground
//! truth from an empty mask using one tool first (the eraser and, where the tool made
//! things worse, the brush doing the rest), on synthetic scenes roughened so the road is
//! not one flat colour (`texture`). Counted per command: actions (strokes, clicks, undos)
//! and whether 0.9 was reached within 20. Two targets: each command's navigable region,
//! and each scene's whole road surface (what a fill is for: the road, then the brush and
//! eraser cut the region out of it).

use rayon::prelude::*;
use serde::Serialize;

use regseg_core::horizon::horizon_row;
use regseg_core::mask::Mask;
use regseg_core::paint::superpixel;
use regseg_core::scripted_annotator::{Primary, Script, correct_with};
use regseg_core::superpixels::{self, SlicParams};

use super::render_scene;
use super::texture::{Roughness, roughen};

/// The tools compared, in the table's order.
pub const TOOLS: [&str; 4] = [
    "brush",
    "colour fill",
    "superpixel brush",
    "superpixel fill",
];

/// One tool's row.
#[derive(Clone, Debug, Serialize)]
pub struct ToolRow {
    pub tool: &'static str,
    pub median_actions: f64,
    pub mean_actions: f64,
    /// Share of commands that reached IoU 0.9 within the 20 actions, percent.
    pub reached_pct: f64,
    /// Share done in at most three actions, percent.
    pub within_three_pct: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ToolStudy {
    pub scenes: usize,
    pub commands: usize,
    pub size: (u32, u32),
    pub blotch: f32,
    pub grain: f32,
    pub colour_tolerance: u8,
    pub superpixel_tolerance: f32,
    /// Reaching each command's navigable region.
    pub rows: Vec<ToolRow>,
    /// Reaching each scene's road surface.
    pub road_rows: Vec<ToolRow>,
}

/// Runs the study on `scenes` scenes of the set `seed` at `size`.
pub fn run(seed: u64, scenes: usize, size: (u32, u32), roughness: Roughness) -> ToolStudy {
    let colour_tolerance = regseg_core::paint::fill::DEFAULT_COLOUR_TOLERANCE;
    let superpixel_tolerance = superpixel::DEFAULT_TOLERANCE;
    let script = Script::default();
    // Actions per tool per command, and for the road, scene by scene (in parallel).
    type Counts = [(u32, bool); 4];
    let per_scene: Vec<(Vec<Counts>, Counts)> = (0..scenes as u64)
        .into_par_iter()
        .map(|index| {
            let mut scene = render_scene(seed, index, size);
            let (w, h) = size;
            roughen(&mut scene.rgb, w, h, seed ^ index, roughness);
            let never = std::sync::atomic::AtomicBool::new(false);
            let sp = superpixels::compute(&scene.rgb, w, h, SlicParams::default(), &never)
                .expect("a rendered scene has the size it was rendered at");
            let horizon = horizon_row(h);
            let empty = Mask::new(w, h);
            let measure = |gt: &Mask| -> Counts {
                let tools = [
                    Primary::Brush,
                    Primary::ColourFill {
                        rgb: &scene.rgb,
                        tolerance: colour_tolerance,
                        horizon,
                    },
                    Primary::SuperpixelBrush { sp: &sp, horizon },
                    Primary::SuperpixelFill {
                        sp: &sp,
                        tolerance: superpixel_tolerance,
                        horizon,
                    },
                ];
                tools.map(|t| {
                    let e = correct_with(&empty, gt, &script, t);
                    (e.strokes, e.reached)
                })
            };
            let commands = scene.commands.iter().map(|c| measure(&c.region)).collect();
            (commands, measure(&scene.road))
        })
        .collect();
    let road: Vec<Counts> = per_scene.iter().map(|s| s.1).collect();
    let all: Vec<Counts> = per_scene.into_iter().flat_map(|s| s.0).collect();
    ToolStudy {
        scenes,
        commands: all.len(),
        size,
        blotch: roughness.blotch,
        grain: roughness.grain,
        colour_tolerance,
        superpixel_tolerance,
        rows: table(&all),
        road_rows: table(&road),
    }
}

/// One row per tool: actions (median, mean), reached and within-three shares.
fn table(all: &[[(u32, bool); 4]]) -> Vec<ToolRow> {
    TOOLS
        .iter()
        .enumerate()
        .map(|(k, &tool)| {
            let mut actions: Vec<u32> = all.iter().map(|r| r[k].0).collect();
            actions.sort_unstable();
            let n = actions.len().max(1) as f64;
            ToolRow {
                tool,
                median_actions: median(&actions),
                mean_actions: actions.iter().map(|&a| a as f64).sum::<f64>() / n,
                reached_pct: 100.0 * all.iter().filter(|r| r[k].1).count() as f64 / n,
                within_three_pct: 100.0
                    * all.iter().filter(|r| r[k].1 && r[k].0 <= 3).count() as f64
                    / n,
            }
        })
        .collect()
}

fn median(sorted: &[u32]) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n if n % 2 == 1 => sorted[n / 2] as f64,
        n => (sorted[n / 2 - 1] + sorted[n / 2]) as f64 / 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two small scenes: every tool gets a row over the same commands, no count passes
    /// the 20-action limit, and the brush alone gets most regions to IoU 0.9.
    #[test]
    fn the_study_compares_the_tools_on_roughened_scenes() {
        let s = run(3, 2, (480, 270), Roughness::default());
        assert_eq!(s.rows.len(), 4);
        assert!(s.commands >= 2);
        for r in &s.rows {
            assert!(r.mean_actions >= 1.0 && r.mean_actions <= 20.0, "{r:?}");
            assert!((0.0..=100.0).contains(&r.reached_pct), "{r:?}");
            assert!(r.within_three_pct <= r.reached_pct, "{r:?}");
        }
        assert!(s.rows[0].reached_pct >= 50.0, "{:?}", s.rows[0]);
    }
}
