//! Click to region: interactive segmentation of a navigable region from the annotator's
//! clicks ("this is region" / "this is not"), an optional box, the mask they started
//! from and, where one exists, the model's probability map.
//!
//! A navigable region is part of a uniform road surface, bounded in places by kerbs, lane
//! lines and cars and elsewhere by a cut across the tarmac that no image edge marks, so the
//! clicks' geodesic distance weighs at least as much as colour (`terms`). Two stages: a
//! min-cut over the SLIC superpixel graph (`superpixel_cut`, GrabCut's rounds), then a
//! pixel-level cut in a band along its outline (`band`). Pure: no egui, no tch.
//! How it works, the weights and the figures: docs/click_region.md.

mod band;
mod context;
mod gap;
mod geodesic;
mod gmm;
mod ground_box;
mod inset;
pub mod maxflow;
mod rejected;
mod superpixel_cut;
mod terms;

pub use context::ClickContext;
pub use gap::{GAP_MAX, gap};
pub use terms::Weights;

use crate::mask::{Mask, PixelRect};
use crate::proposal_cache::ProbabilityMap;

/// One click, in image pixel coordinates: region (`positive`) or not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Click {
    pub x: f32,
    pub y: f32,
    pub positive: bool,
    /// The offset (pixels) from the click to the nearest edge of the answer it corrected,
    /// read when it was made (`gap`): None for a click on an empty answer or far from it.
    pub gap: Option<[f32; 2]>,
}

/// What the annotator said about one image so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prompt {
    pub clicks: Vec<Click>,
    /// A dragged box (image pixels): everything outside is "not region", inside decided by the cut.
    pub bbox: Option<PixelRect>,
}

/// The mask a click starts from.
#[derive(Clone, Copy, Debug)]
pub struct Start<'a> {
    pub mask: &'a Mask,
    /// The clicks may reshape it (the boxes on the ground, `ground_box`; a negative click
    /// rejects a piece of it, `rejected`): it is empty, the model's proposal as taken, or
    /// the tool's answer to the session's earlier clicks from one of those. A mask someone
    /// painted keeps its shape where no click is near.
    pub reshapes: bool,
}

impl<'a> Start<'a> {
    /// A click session's first start: `taken` when it is the model's proposal as taken
    /// (Use as mask) and untouched since.
    pub fn first(mask: &'a Mask, taken: bool) -> Start<'a> {
        Start {
            mask,
            reshapes: taken || mask.count_foreground() == 0,
        }
    }

    /// The start of the session's next click, given the answer on screen: that answer
    /// where the clicks reshape the start, as RITM and SAM feed the previous mask back
    /// (a click then corrects what is shown, and the region no longer jumps when one more
    /// click re-weighs them all: docs/click_region.md); a painted start stays as it was.
    pub fn next<'b>(self, shown: &'b Mask) -> Start<'b>
    where
        'a: 'b,
    {
        if self.reshapes {
            Start {
                mask: shown,
                reshapes: true,
            }
        } else {
            self
        }
    }
}

/// The model's probability map as a prior, only where a proposal exists.
#[derive(Clone, Copy, Debug)]
pub struct Prior<'a> {
    pub map: &'a ProbabilityMap,
    pub weight: f32,
}

/// The prior's weight per unit of the map's log-odds, against a click's 3 at distance 0
/// and the start mask's 1 (see `Weights`). Low: the proposal taken as the start already
/// carries the map, and from it a higher weight costs clicks on synth-test
/// (docs/click_region.md).
pub const DEFAULT_PRIOR_WEIGHT: f32 = 0.1;

/// The region for these clicks. `start`: the mask the click starts from (see `Start`):
/// where no click says otherwise the result stays close to it (a `start` of another size
/// counts as empty). Nothing above the horizon (`core::horizon::horizon_row`); a positive
/// click's superpixel is always in the region and a negative one's never (below the
/// horizon and inside the box; on one superpixel the later click wins). Returns a mask of
/// the image's size with its dirty rectangle marked (all of it).
pub fn segment(
    ctx: &ClickContext,
    prompt: &Prompt,
    start: Start<'_>,
    prior: Option<Prior<'_>>,
) -> Mask {
    segment_with(ctx, prompt, start, prior, &Weights::default())
}

/// [`segment`] with other weights (for studies of the weights).
pub fn segment_with(
    ctx: &ClickContext,
    prompt: &Prompt,
    start: Start<'_>,
    prior: Option<Prior<'_>>,
    weights: &Weights,
) -> Mask {
    let rejected = (start.reshapes && weights.reject_pieces)
        .then(|| rejected::rejected(start.mask, prompt))
        .flatten();
    let (mask, prior_in_start) = match &rejected {
        Some(kept) => (kept, true),
        None => (start.mask, false),
    };
    let start = Start {
        mask,
        reshapes: start.reshapes,
    };
    let mut t = terms::Terms::new(ctx, prompt, start, prior_in_start, prior, *weights);
    let region = superpixel_cut::solve(&mut t);
    band::refine(&t, &region)
}

#[cfg(test)]
mod tests;
