//! The scripted clicker, by the protocol interactive-segmentation papers use (RITM,
//! SimpleClick, SAM): the next click goes at the interior point farthest from the edge of
//! the largest region where the mask and the ground truth disagree (a distance transform;
//! the image's edge counts as an edge), positive on a miss, negative on a false region;
//! after each click the click tool (`core::click_region`) recomputes the region from all
//! clicks so far; at most 20 clicks. NoC@85 / NoC@90 are the clicks to reach that IoU
//! (a sample that never does counts the limit).

use std::time::Instant;

use super::click_region::{Click, ClickContext, Prior, Prompt, Start, gap, segment};
use super::mask::Mask;
use super::scripted_annotator::{bounds, innermost, iou_in, largest_error};

/// The papers' click limit.
pub const MAX_CLICKS: u32 = 20;

/// One sample's clicks: the IoU before any click and after each, and the time each took.
#[derive(Clone, Debug, PartialEq)]
pub struct ClickTrace {
    pub clicks: Vec<Click>,
    /// `ious[k]`: IoU after `k` clicks (`ious[0]`: the start's).
    pub ious: Vec<f64>,
    /// Seconds of `segment` per click.
    pub seconds: Vec<f64>,
}

impl ClickTrace {
    /// Clicks to reach `target` (the limit when never reached within the trace).
    pub fn noc(&self, target: f64, limit: u32) -> u32 {
        self.ious
            .iter()
            .position(|&v| v >= target)
            .map_or(limit, |k| (k as u32).min(limit))
    }

    pub fn reached(&self, target: f64) -> bool {
        self.ious.iter().any(|&v| v >= target)
    }

    /// IoU after `k` clicks (the last one when the trace stopped earlier, at its target).
    pub fn iou_after(&self, k: usize) -> f64 {
        self.ious[k.min(self.ious.len() - 1)]
    }
}

/// Where the next click goes for `mask` against `gt`: None when they agree.
pub fn next_click(mask: &Mask, gt: &Mask) -> Option<Click> {
    let rect = bounds(mask).union(&bounds(gt));
    let region = largest_error(mask, gt, rect)?;
    let (x, y) = innermost(&region);
    let (x, y) = (x as f32 + 0.5, y as f32 + 0.5);
    Some(Click {
        x,
        y,
        positive: region.paint,
        gap: gap(mask, x, y, region.paint),
    })
}

/// Clicks from `start` towards `gt` until the IoU reaches `stop_at` or `max_clicks`
/// clicks were placed; each click starts from the answer before it as the app's do
/// (`Start::next`).
pub fn run(
    ctx: &ClickContext,
    start: Start<'_>,
    gt: &Mask,
    prior: Option<Prior<'_>>,
    stop_at: f64,
    max_clicks: u32,
) -> ClickTrace {
    let full = gt.full_rect();
    let mut mask = start.mask.clone();
    let mut prompt = Prompt::default();
    let mut trace = ClickTrace {
        clicks: Vec::new(),
        ious: vec![iou_in(&mask, gt, full)],
        seconds: Vec::new(),
    };
    while trace.ious.last().is_some_and(|&v| v < stop_at)
        && (trace.clicks.len() as u32) < max_clicks
    {
        let Some(c) = next_click(&mask, gt) else {
            break;
        };
        prompt.clicks.push(c);
        let t0 = Instant::now();
        mask = segment(ctx, &prompt, start.next(&mask), prior);
        trace.seconds.push(t0.elapsed().as_secs_f64());
        trace.clicks.push(c);
        trace.ious.push(iou_in(&mask, gt, full));
    }
    trace
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::horizon::horizon_row;
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;

    /// The first click lands at the middle of a missed square, positive; the next, for a
    /// mask too large, inside the false part, negative.
    #[test]
    fn clicks_go_to_the_middle_of_the_largest_error() {
        let mut gt = Mask::new(100, 60);
        for y in 20..40 {
            gt.fill_span(y, 30, 70, true);
        }
        let c = next_click(&Mask::new(100, 60), &gt).unwrap();
        assert!(c.positive);
        // On the square's middle row (the ridge of the distance transform), inside it.
        assert!(
            c.x > 38.0 && c.x < 62.0 && (c.y - 30.0).abs() <= 1.0,
            "{c:?}"
        );
        let mut too_big = gt.clone();
        for y in 20..40 {
            too_big.fill_span(y, 70, 100, true);
        }
        let c = next_click(&too_big, &gt).unwrap();
        assert!(!c.positive);
        assert!(c.x > 75.0 && c.x < 95.0, "{c:?}");
        assert_eq!(next_click(&gt, &gt), None);
    }

    /// A flat road and a region that is its lower part, across its whole width: ten clicks
    /// reach IoU 0.9, and the trace counts them.
    #[test]
    fn the_clicker_reaches_a_cut_across_a_flat_road() {
        let (w, h) = (320, 180);
        let horizon = horizon_row(h);
        let mut rgb = Vec::new();
        let mut rng = crate::rng::Rng::new(5);
        for y in 0..h {
            for _ in 0..w {
                let g = (rng.below(11) as i32 - 5) as u8;
                let v: [u8; 3] = if y < horizon {
                    [140, 170, 220]
                } else {
                    [100, 100, 104]
                };
                rgb.extend(v.map(|c| c.wrapping_add(g)));
            }
        }
        let sp =
            crate::superpixels::compute(&rgb, w, h, Default::default(), &AtomicBool::new(false))
                .unwrap();
        let ctx = ClickContext::new(&rgb, Arc::new(sp));
        let mut gt = Mask::new(w, h);
        for y in 140..h {
            gt.fill_span(y, 0, w, true);
        }
        let t = run(
            &ctx,
            Start::first(&Mask::new(w, h), false),
            &gt,
            None,
            0.9,
            MAX_CLICKS,
        );
        assert_eq!(t.ious[0], 0.0);
        assert_eq!(t.ious.len(), t.clicks.len() + 1);
        assert!(t.reached(0.9), "{:?}", t.ious);
        // The whole road's width: a click reaches along the road more than across it
        // (`Weights::lateral`), so the sides take clicks of their own.
        assert!(t.noc(0.9, MAX_CLICKS) <= 10, "{:?}", t.ious);
        assert_eq!(t.noc(2.0, MAX_CLICKS), MAX_CLICKS);
    }
}
