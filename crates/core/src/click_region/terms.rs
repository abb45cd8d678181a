//! The energy's terms, written once for both stages (superpixels, then pixels in the band
//! along the cut): each says, per pixel, how much it favours "region" (a log-odds, > 0
//! for region); the pairwise term is per pair of neighbouring pixels, so a superpixel
//! edge weighs its boundary length times the same value.
//!
//! - clicks: each click's pull decays with the geodesic distance from it,
//!   `exp(-d / reach)`, its reach twice its geodesic distance to the nearest part of the
//!   start mask that already says what the click says (so a click on an empty mask reaches
//!   over the whole surface it lies on, a correction near the start's edge stays local);
//!   where clicks of both kinds are present, the log of the ratio of the distances to the
//!   nearest of each kind decides, so the region ends where the two are equally far
//!   (their bisector on a flat road, the edge between where the image has one);
//! - the start mask, where no click is near (it fades as the clicks' pull grows);
//! - colour: GMMs in CIELAB of what is region and what is not, re-estimated each round
//!   as GrabCut does; it mostly says where the region cannot be (a colour unlike the
//!   region's), and only weakly where it should grow (and not at all once a negative click
//!   exists: the clicks' distances then place the cut across the surface);
//! - the model's probability map as a prior, only when one is given;
//! - the box: outside it nothing, inside a mild pull;
//! - pairwise: GrabCut's contrast term `exp(-beta |dLab|^2)` plus a small constant that
//!   keeps cuts across a flat surface short and straight.

use super::context::ClickContext;
use super::geodesic;
use super::gmm::Gmm;
use super::{Click, Prior, Prompt, Start};
use crate::mask::{Mask, PixelRect};

/// The terms' weights (per pixel; see the module comment).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Weights {
    /// A click's reach (the decay length): `reach_factor` times its distance to the
    /// start's part of its own kind, within [`reach_min`, `reach_max`] (on the ground
    /// plane, in camera heights: about 1.6 m).
    pub reach_factor: f32,
    pub reach_min: f32,
    pub reach_max: f32,
    /// The reach of a click where the start holds nothing of its kind (a click "region"
    /// on an empty start): a stretch of its lane a few metres long, not the whole road.
    pub reach_empty: f32,
    /// Pull of the nearest click at distance 0.
    pub click: f32,
    /// Weight of log(d_not / d_region) where both kinds of click are near, when the clicks
    /// may reshape the start (it is empty or the model's proposal as taken) ...
    pub ratio: f32,
    /// ... and on a mask someone painted: lower, so the clicks mend it where they are and
    /// its outline holds elsewhere.
    pub ratio_painted: f32,
    /// The start mask, where no click is near.
    pub start: f32,
    /// Colour log-likelihood ratio where it says "not region" ...
    pub colour_against: f32,
    /// ... and where it says "region".
    pub colour_for: f32,
    /// The box's pull inside it.
    pub bbox: f32,
    /// Contrast-sensitive smoothness per neighbouring pixel pair.
    pub pairwise: f32,
    /// Constant smoothness per neighbouring pixel pair.
    pub length: f32,
    /// What nothing claims is not region, by this little.
    pub bias: f32,
    /// GrabCut rounds on the superpixels.
    pub rounds: u32,
    /// Half-width of the pixel band along the superpixel cut, pixels.
    pub band: u32,
    /// How much a lateral step on the ground weighs against a forward one in the clicks'
    /// distances: a region runs along the road more than across it (lanes are ~3.5 m
    /// wide, regions 5 to 15 m long), so one click reaches along its lane.
    pub lateral: f32,
    /// Where the region ends on an image edge of at least `edge_step` CIELAB units, it
    /// keeps this many metres inside it (`inset`; 0: none).
    pub margin: f32,
    pub edge_step: f32,
    /// The least IoU between the cut and the ground boxes fitted to it for the boxes to be
    /// the answer (`ground_box`; 0: never).
    pub shape: f32,
    /// Where a box's end meets an object's edge, the region stops this many metres short.
    pub end_gap: f32,
    /// A box adds no pixel the cut left out whose colour is this much (log-likelihood
    /// ratio) more like the rest than like the region (0: adds every pixel).
    pub foreign: f32,
    /// A click's gap (`gap`): the boxes hold (a click "region") or leave out ("not
    /// region") the points this share of it past the click, away from the answer it
    /// corrected (`ground_box`; 0: clicks are points).
    pub gap_share: f32,
    /// Depth (metres) of a turn's stretch along a side road built from its clicks
    /// (`ground_box::side_road_stretch`; 0: none).
    pub stretch_depth: f32,
    /// A negative click on a piece of the taken proposal that no positive click is in
    /// drops the piece from the start (`rejected`).
    pub reject_pieces: bool,
    /// A lone first click's box mirrors the end it stops short of an object at about the
    /// click's row (`ground_box::mirror_end`).
    pub mirror: bool,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            reach_factor: 2.0,
            reach_min: 0.5,
            reach_max: 3.0,
            reach_empty: 1.5,
            click: 3.0,
            ratio: 3.0,
            ratio_painted: 1.5,
            start: 1.0,
            colour_against: 0.25,
            colour_for: 0.1,
            bbox: 1.5,
            pairwise: 1.5,
            length: 0.1,
            bias: 0.02,
            rounds: 2,
            band: 5,
            lateral: 6.0,
            margin: 0.15,
            edge_step: 10.0,
            shape: 0.5,
            end_gap: 1.5,
            foreign: 2.0,
            gap_share: 0.6,
            stretch_depth: 3.5,
            reject_pieces: true,
            mirror: true,
        }
    }
}

/// Within this many pixels of a click on a superpixel clicked both ways, the click's answer.
const CLICK_RADIUS: f32 = 2.5;

/// Clamp for the log-likelihood ratios and log-odds.
const LLR_CLAMP: f32 = 8.0;
const RATIO_CLAMP: f32 = 3.0;
/// Distances below this (camera heights) count as this, so the ratio stays finite at a click.
const NEAR: f32 = 0.02;

/// Everything the terms need for one prompt, built once per `segment` call.
pub(super) struct Terms<'a> {
    pub ctx: &'a ClickContext,
    pub w: Weights,
    /// Per node: forced to region (Some(true)) or not (Some(false)).
    pub hard: Vec<Option<bool>>,
    /// Per node: clicked both ways, so cut at pixel level around the clicks.
    pub split: Vec<bool>,
    /// Per click that counts (its superpixel forced its way): its kind, its reach and its
    /// geodesic distance to every node.
    pub seeds: Vec<Seed>,
    pub has_pos: bool,
    pub has_neg: bool,
    /// Per node: share of its pixels in the start mask; the prior's mean (NaN: none).
    pub start_share: Vec<f32>,
    pub prior_mean: Vec<f32>,
    pub prior_weight: f32,
    pub start: &'a Mask,
    /// The start's weight: none for a start without region (an empty mask says nothing).
    pub start_weight: f32,
    /// The clicks may reshape the start (`Start::reshapes`; or it is empty).
    pub reshapes_start: bool,
    pub prior: Option<Prior<'a>>,
    /// The prior counts only inside the start: a click rejected a piece of the start,
    /// and the pieces that stand are all the map is still evidence for (`rejected`).
    pub prior_in_start: bool,
    pub bbox: Option<PixelRect>,
    pub fg: Gmm,
    pub bg: Gmm,
}

/// One click as the terms see it.
pub(super) struct Seed {
    pub click: Click,
    pub reach: f32,
    /// Geodesic distance from the click to each node's centroid, and the stretch of the
    /// path there (`geodesic::from_click`).
    pub dist: Vec<f32>,
    pub stretch: Vec<f32>,
}

impl<'a> Terms<'a> {
    pub fn new(
        ctx: &'a ClickContext,
        prompt: &Prompt,
        start: Start<'a>,
        prior_in_start: bool,
        prior: Option<Prior<'a>>,
        w: Weights,
    ) -> Terms<'a> {
        let sp = &ctx.sp;
        let n = sp.count();
        let bbox = prompt.bbox.map(|b| PixelRect {
            x0: b.x0.min(ctx.width),
            y0: b.y0.min(ctx.height),
            x1: b.x1.min(ctx.width),
            y1: b.y1.min(ctx.height),
        });
        let mut hard: Vec<Option<bool>> = (0..n as u32)
            .map(|i| {
                let b = sp.bounds(i);
                let above = b[3] <= ctx.horizon;
                let outside = bbox.is_some_and(|r| {
                    r.is_empty() || b[2] <= r.x0 || b[0] >= r.x1 || b[3] <= r.y0 || b[1] >= r.y1
                });
                (above || outside).then_some(false)
            })
            .collect();
        let clicks: Vec<(Click, u32)> = prompt
            .clicks
            .iter()
            .filter(|c| c.x.is_finite() && c.y.is_finite() && c.x >= 0.0 && c.y >= 0.0)
            .filter_map(|c| sp.label_at(c.x as u32, c.y as u32).map(|l| (*c, l)))
            .collect();
        // A clicked superpixel takes the click's answer; one clicked both ways is split at
        // pixel level (`split`: the band cuts it with the clicks' pixels fixed), so a
        // region narrower than a superpixel can still be had. The horizon and the box win
        // over all.
        let forced_off: Vec<bool> = hard.iter().map(|h| *h == Some(false)).collect();
        let mut split = vec![false; n];
        for (c, l) in &clicks {
            let l = *l as usize;
            if forced_off[l] {
                continue;
            }
            match hard[l] {
                Some(kind) if kind != c.positive => {
                    split[l] = true;
                    hard[l] = None;
                }
                None if split[l] => {}
                _ => hard[l] = Some(c.positive),
            }
        }
        let lengths = geodesic::edge_lengths(ctx, w.lateral);
        let (start_share, prior_mean) =
            node_shares(ctx, start.mask, prior.as_ref(), prior_in_start);
        let start_weight = if start_share.iter().any(|&v| v > 0.0) {
            w.start
        } else {
            0.0
        };
        let seeds: Vec<Seed> = clicks
            .iter()
            .filter(|(c, l)| hard[*l as usize] == Some(c.positive) || split[*l as usize])
            .map(|&(c, l)| {
                let (dist, stretch) = geodesic::from_click(ctx, &lengths, l, (c.x, c.y), w.lateral);
                // The nearest node the start already gives the click's answer.
                let own = (0..n)
                    .filter(|&i| (start_share[i] >= 0.5) == c.positive)
                    .map(|i| dist[i])
                    .fold(f32::INFINITY, f32::min);
                let reach = if own.is_finite() {
                    (w.reach_factor * own).clamp(w.reach_min, w.reach_max.max(w.reach_min))
                } else {
                    w.reach_empty
                };
                Seed {
                    click: c,
                    reach: reach.max(1e-3),
                    dist,
                    stretch,
                }
            })
            .collect();
        Terms {
            ctx,
            w,
            hard,
            split,
            has_pos: seeds.iter().any(|s| s.click.positive),
            has_neg: seeds.iter().any(|s| !s.click.positive),
            seeds,
            start_share,
            prior_mean,
            prior_weight: prior.as_ref().map_or(0.0, |p| p.weight.max(0.0)),
            reshapes_start: start_weight == 0.0 || start.reshapes,
            start_weight,
            start: start.mask,
            prior,
            prior_in_start,
            bbox,
            fg: Gmm::default(),
            bg: Gmm::default(),
        }
    }

    /// The clicks' and the start's log-odds where the clicks are `dist[k]` away (geodesic,
    /// `seeds` order) and the start share is `s` (1: in the start mask); and the positive
    /// clicks' pull there (0..1).
    pub fn click_and_start(&self, dist: &[f32], s: f32) -> (f32, f32) {
        let w = &self.w;
        let (mut d_pos, mut d_neg) = (f32::INFINITY, f32::INFINITY);
        let (mut e_pos, mut e_neg) = (0f32, 0f32);
        for (seed, &d) in self.seeds.iter().zip(dist) {
            let e = (-d / seed.reach).exp();
            if seed.click.positive {
                d_pos = d_pos.min(d);
                e_pos = e_pos.max(e);
            } else {
                d_neg = d_neg.min(d);
                e_neg = e_neg.max(e);
            }
        }
        let near = e_pos.max(e_neg);
        let clicks = if self.has_pos && self.has_neg {
            let r = (d_neg.max(NEAR) / d_pos.max(NEAR)).ln();
            let ratio = if self.reshapes_start {
                w.ratio
            } else {
                w.ratio_painted
            };
            ratio * r.clamp(-RATIO_CLAMP, RATIO_CLAMP) * near
        } else {
            w.click * (e_pos - e_neg)
        };
        (
            clicks + self.start_weight * (2.0 * s - 1.0) * (1.0 - near) - w.bias,
            e_pos,
        )
    }

    /// Colour's log-odds for a CIELAB colour (0 before the models exist), where the
    /// positive clicks pull by `pull`: colour only helps the region grow where they reach.
    pub fn colour(&self, lab: [f32; 3], pull: f32) -> f32 {
        if self.fg.is_empty() || self.bg.is_empty() {
            return 0.0;
        }
        let llr = (self.fg.log_likelihood(lab) - self.bg.log_likelihood(lab))
            .clamp(-LLR_CLAMP, LLR_CLAMP);
        if llr < 0.0 || self.bbox.is_some() {
            // (GrabCut's box: the background model knows the outside, so both ways count.)
            self.w.colour_against * llr
        } else if self.has_neg {
            // Where clicks of both kinds are, their distances place the cut on the surface.
            0.0
        } else {
            self.w.colour_for * llr * pull
        }
    }

    /// The answer a click on a split superpixel fixes at pixel `p` (the nearest such
    /// click within `CLICK_RADIUS`).
    pub fn click_at(&self, p: usize) -> Option<bool> {
        let ctx = self.ctx;
        if !self.split[ctx.sp.labels()[p] as usize] {
            return None;
        }
        let w = ctx.width as usize;
        let (x, y) = ((p % w) as f32 + 0.5, (p / w) as f32 + 0.5);
        self.seeds
            .iter()
            .map(|s| {
                (
                    (s.click.x - x).powi(2) + (s.click.y - y).powi(2),
                    s.click.positive,
                )
            })
            .filter(|(d2, _)| *d2 <= CLICK_RADIUS * CLICK_RADIUS)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, kind)| kind)
    }

    /// The prior's log-odds for probability `p`.
    pub fn prior_term(&self, p: f32) -> f32 {
        if self.prior.is_none() || !p.is_finite() {
            return 0.0;
        }
        let p = p.clamp(0.02, 0.98);
        self.prior_weight * (p / (1.0 - p)).ln()
    }

    /// The box's pull: inside it, towards region.
    pub fn box_term(&self, x: f32, y: f32) -> f32 {
        match self.bbox {
            Some(r)
                if x >= r.x0 as f32 && x < r.x1 as f32 && y >= r.y0 as f32 && y < r.y1 as f32 =>
            {
                self.w.bbox
            }
            _ => 0.0,
        }
    }

    /// A whole superpixel's log-odds per pixel (from its mean colour and centroid).
    pub fn node(&self, i: usize, buf: &mut Vec<f32>) -> f32 {
        let c = self.ctx.centroid[i];
        buf.clear();
        buf.extend(self.seeds.iter().map(|s| s.dist[i]));
        let (u, pull) = self.click_and_start(buf, self.start_share[i]);
        u + self.colour(self.ctx.sp.mean_lab(i as u32), pull)
            + self.prior_term(self.prior_mean[i])
            + self.box_term(c[0], c[1])
    }

    /// Contrast-sensitive smoothness for a colour step with squared size `d2`.
    pub fn pair(&self, d2: f32) -> f32 {
        self.w.pairwise * (-self.ctx.beta * d2).exp() + self.w.length
    }

    /// Fits the colour models to a labelling of the nodes (by pixel count).
    pub fn fit_colours(&mut self, region: &[bool]) {
        let sp = &self.ctx.sp;
        let horizon = self.ctx.horizon;
        let samples = |want: bool| -> Vec<([f32; 3], f32)> {
            (0..region.len())
                .filter(|&i| region[i] == want && sp.bounds(i as u32)[3] > horizon)
                .map(|i| (sp.mean_lab(i as u32), sp.size(i as u32) as f32))
                .collect()
        };
        self.fg = Gmm::fit(&samples(true));
        self.bg = Gmm::fit(&samples(false));
    }
}

/// Per node, the share of its pixels in `start` and the prior's mean over it.
fn node_shares(
    ctx: &ClickContext,
    start: &Mask,
    prior: Option<&Prior<'_>>,
    in_start: bool,
) -> (Vec<f32>, Vec<f32>) {
    let sp = &ctx.sp;
    let n = sp.count();
    let (w, h) = (ctx.width as usize, ctx.height as usize);
    let mut inside = vec![0u32; n];
    let mut psum = vec![0f32; n];
    let mut pcount = vec![0u32; n];
    let labels = sp.labels();
    let same_size = start.width() == ctx.width && start.height() == ctx.height;
    let bytes = start.as_bytes();
    // A map of the wrong length is no prior (never a panic).
    let valid =
        prior.is_some_and(|p| p.map.size > 0 && p.map.values.len() == p.map.size * p.map.size);
    let cols: Vec<usize> = prior.filter(|_| valid).map_or(Vec::new(), |p| {
        (0..w)
            .map(|x| ((x * p.map.size) / w.max(1)).min(p.map.size.saturating_sub(1)))
            .collect()
    });
    for y in 0..h {
        let row = &labels[y * w..(y + 1) * w];
        if same_size {
            let srow = &bytes[y * w..(y + 1) * w];
            for (l, s) in row.iter().zip(srow) {
                inside[*l as usize] += u32::from(*s != 0);
            }
        }
        if let Some(p) = prior.filter(|_| valid) {
            let my = ((y * p.map.size) / h.max(1)).min(p.map.size - 1);
            let prow = &p.map.values[my * p.map.size..(my + 1) * p.map.size];
            for (x, l) in row.iter().enumerate() {
                if !in_start || (same_size && bytes[y * w + x] != 0) {
                    psum[*l as usize] += prow[cols[x]];
                    pcount[*l as usize] += 1;
                }
            }
        }
    }
    let share = (0..n)
        .map(|i| inside[i] as f32 / sp.size(i as u32).max(1) as f32)
        .collect();
    let mean = (0..n)
        .map(|i| {
            if valid && pcount[i] > 0 {
                psum[i] / pcount[i] as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    (share, mean)
}
