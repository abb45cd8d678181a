//! The last stage: a navigable region is a stretch of road. On the ground plane it is a
//! box whose sides run along the road and whose ends cut across it (a turn: two such
//! boxes, an L). In the image of a front camera the sides are lines through the
//! vanishing point and the ends are rows. Where such boxes explain the pixel cut's mask
//! well enough (`Weights::shape`), they are the answer: straight sides where the cut's
//! are ragged, and a region that runs on under a car standing in it. Each box holds every
//! positive click it must and no negative one, and is fitted to the cut's mask by the
//! pixels it gets right less those it gets wrong (so the fit's error is counted in the
//! same pixels as the IoU).

use super::Click;
use super::terms::Terms;

/// Side positions tried across the span, and again around each of the two best.
const COARSE: usize = 120;
/// Rounds of fitting the sides with the ends held, then the ends with the sides held.
const ROUNDS: usize = 4;
/// Rows a side's score or a line's support is read on, at most (evenly spread).
const ROW_SAMPLES: usize = 96;
/// The cut's extent is read from at most about this many of its pixels.
const QUANTILE_SAMPLES: usize = 20_000;
/// One box whose IoU with the cut is below this is weighed against two.
const TWO_BELOW: f32 = 0.5;
/// At most this many ways of splitting the clicks between two boxes, per order.
const MAX_SPLITS: usize = 6;

/// The camera's frame: lateral ground coordinate of pixel (x, y) is
/// `(x + 0.5 - cx) / (y + 0.5 - cy)` (metres per camera height), constant along a line
/// through the vanishing point (cx, cy).
#[derive(Clone, Copy)]
struct Frame {
    cx: f32,
    cy: f32,
    w: usize,
    h: usize,
    /// First row that may hold region.
    top: usize,
}

impl Frame {
    fn below(&self, y: usize) -> f32 {
        y as f32 + 0.5 - self.cy
    }

    fn lateral(&self, x: f32, y: usize) -> f32 {
        (x - self.cx) / self.below(y)
    }

    /// First pixel column whose centre is at lateral `l` or beyond, on row `y`.
    fn col(&self, l: f32, y: usize) -> usize {
        let u = (self.cx + l * self.below(y) - 0.5).ceil();
        u.clamp(0.0, self.w as f32) as usize
    }
}

/// Rows `y0..y1` and, on each, the pixels from lateral `l0` up to (not including) `l1`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct GroundBox {
    l0: f32,
    l1: f32,
    y0: usize,
    y1: usize,
}

impl GroundBox {
    fn cols(&self, f: &Frame, y: usize) -> (usize, usize) {
        (f.col(self.l0, y), f.col(self.l1, y))
    }

    /// Its sides lie either side of the camera's own line (lateral 0): the box is on
    /// our own lane.
    fn holds_our_path(&self) -> bool {
        self.l0 < 0.0 && self.l1 > 0.0
    }

    fn holds(&self, f: &Frame, x: usize, y: usize) -> bool {
        if y < self.y0 || y >= self.y1 {
            return false;
        }
        let (u0, u1) = self.cols(f, y);
        x >= u0 && x < u1
    }
}

/// Per row, prefix sums of the pixel scores (+1 where the cut says region, -1 where not;
/// 0 where another box already covers the pixel).
struct Scores {
    w: usize,
    top: usize,
    prefix: Vec<i32>,
}

impl Scores {
    fn new(f: &Frame, cut: &[u8]) -> Scores {
        let rows = f.h - f.top;
        let mut prefix = vec![0i32; rows * (f.w + 1)];
        for y in f.top..f.h {
            let row = &cut[y * f.w..(y + 1) * f.w];
            let base = (y - f.top) * (f.w + 1);
            let mut acc = 0i32;
            for (x, &v) in row.iter().enumerate() {
                acc += if v != 0 { 1 } else { -1 };
                prefix[base + x + 1] = acc;
            }
        }
        Scores {
            w: f.w,
            top: f.top,
            prefix,
        }
    }

    /// These scores with box `b`'s pixels at 0 (another box covers them): only its rows
    /// change.
    fn without(&self, f: &Frame, b: &GroundBox) -> Scores {
        let mut prefix = self.prefix.clone();
        for y in b.y0.max(f.top)..b.y1.min(f.h) {
            let (u0, u1) = b.cols(f, y);
            if u1 <= u0 {
                continue;
            }
            let base = (y - f.top) * (f.w + 1);
            let row = &mut prefix[base..base + f.w + 1];
            let (at0, removed) = (row[u0], row[u1] - row[u0]);
            row[u0 + 1..=u1].fill(at0);
            for v in &mut row[u1 + 1..] {
                *v -= removed;
            }
        }
        Scores { prefix, ..*self }
    }

    /// Sum of the scores of row `y`'s pixels `u0..u1`.
    fn run(&self, y: usize, u0: usize, u1: usize) -> i32 {
        let base = (y - self.top) * (self.w + 1);
        if u1 <= u0 {
            return 0;
        }
        self.prefix[base + u1] - self.prefix[base + u0]
    }

    fn total(&self, f: &Frame, b: &GroundBox) -> i64 {
        (b.y0..b.y1)
            .map(|y| {
                let (u0, u1) = b.cols(f, y);
                self.run(y, u0, u1) as i64
            })
            .sum()
    }
}

/// A click in the frame: its row and lateral position.
#[derive(Clone, Copy)]
struct Point {
    y: usize,
    x: usize,
    l: f32,
}

/// Replaces `out` (the pixel cut, one byte per pixel) by the boxes that explain it when
/// they do with an IoU of at least `Weights::shape` (0: never); whether it did. Clicked
/// superpixels keep their answers (the caller re-applies them), so only the rest moves.
pub(super) fn snap(t: &Terms<'_>, out: &mut [u8]) -> bool {
    let ctx = t.ctx;
    // Only from an empty start or the model's proposal as taken: a painted mask keeps
    // its shape where no click is near, so the clicks never reshape someone's work.
    if t.w.shape <= 0.0 || !t.has_pos || !t.reshapes_start {
        return false;
    }
    let f = Frame {
        cx: super::context::principal_col(ctx.width),
        cy: super::context::principal_row(ctx.height),
        w: ctx.width as usize,
        h: ctx.height as usize,
        top: (ctx.horizon as usize)
            .max(super::context::principal_row(ctx.height).ceil() as usize + 1),
    };
    if f.top >= f.h || out.len() != f.w * f.h {
        return false;
    }
    let clicks: Vec<Click> = t.seeds.iter().map(|s| s.click).collect();
    // A point in the frame; one above its first row (a gap's end) on that row.
    let point = |x: f32, y: f32| -> Option<Point> {
        if x < 0.0 || y < 0.0 {
            return None;
        }
        let (x, y) = (x as usize, (y as usize).max(f.top));
        (y < f.h && x < f.w).then(|| Point {
            y,
            x,
            l: f.lateral(x as f32 + 0.5, y),
        })
    };
    let points = |positive: bool| -> Vec<Point> {
        clicks
            .iter()
            .filter(|c| c.positive == positive && c.y >= f.top as f32)
            .filter_map(|c| point(c.x, c.y))
            .collect()
    };
    // A click sits in the middle of the part it said was wrong, so about as far past it,
    // away from the answer it corrected, is that part's other edge (`gap`). The boxes
    // hold (or leave out) three points `gap_share` of the way there: on the line from
    // the click and as far to either side along that edge, so that a side cannot dodge
    // them by passing right by one. None that a click of the other kind lies within half
    // the gap of (it says otherwise).
    let gap_ends = |positive: bool| -> Vec<Point> {
        let mut ends = Vec::new();
        for (i, c) in clicks.iter().enumerate() {
            let Some([dx, dy]) = c.gap.filter(|_| c.positive == positive) else {
                continue;
            };
            let (s, gap) = (t.w.gap_share, dx.hypot(dy));
            if s * gap < 1.0 {
                continue;
            }
            for along in [-1.0, 0.0, 1.0] {
                let (ex, ey) = (c.x - s * (dx + along * dy), c.y - s * (dy - along * dx));
                let contradicted = clicks.iter().enumerate().any(|(j, o)| {
                    j != i && o.positive != positive && (o.x - ex).hypot(o.y - ey) <= 0.5 * gap
                });
                if !contradicted {
                    ends.extend(point(ex, ey));
                }
            }
        }
        ends
    };
    let (mut pos, mut neg) = (points(true), points(false));
    if pos.is_empty() {
        return false;
    }
    if out[f.top * f.w..].iter().all(|&v| v == 0) {
        return false;
    }
    let (gap_pos, gap_neg) = (gap_ends(true), gap_ends(false));
    let scores = Scores::new(&f, out);
    let with_gaps = if gap_pos.is_empty() && gap_neg.is_empty() {
        None
    } else {
        let p: Vec<Point> = pos.iter().chain(&gap_pos).copied().collect();
        let n: Vec<Point> = neg.iter().chain(&gap_neg).copied().collect();
        fit_union(&f, out, &scores, &p, &n).map(|b| (b, p, n))
    };
    // Where the gaps cannot all be had, the clicks alone.
    let mut boxes = match with_gaps {
        Some((b, p, n)) => {
            (pos, neg) = (p, n);
            b
        }
        None => match fit_union(&f, out, &scores, &pos, &neg) {
            Some(b) => b,
            None => return false,
        },
    };
    // A turn's second box on a side road becomes its stretch there (`side_road_stretch`).
    let clicked = points(true);
    let turn = side_road_stretch(t, &f, &boxes, &pos, &clicked, &neg)
        .or_else(|| turn_from_clicks(t, &f, (&scores, out), &pos, &clicked, &neg))
        .or_else(|| turn_from_proposal(t, &f, &pos, &clicked, &neg));
    if let Some(turn) = &turn {
        boxes = vec![turn.lead_in, turn.stretch];
        pos.retain(|p| !turn.dropped.contains(&(p.x, p.y)));
    }
    let stretch = turn.as_ref().map(|turn| turn.stretch);
    // The gate reads the boxes as fitted to the cut: the lines they then move to are the
    // image's evidence where the cut's is weakest (a strip the cut made too tall).
    let (inter, union) = overlap(&f, out, &boxes, turn.as_ref().map(|turn| &turn.beside));
    if union == 0 || (inter as f32) < t.w.shape * union as f32 {
        return false;
    }
    // The stretch stays where its clicks put it: far up the road a line's support a
    // metre past its rows is the buildings behind the corner.
    let lone = match clicked.as_slice() {
        [c] if t.start_weight == 0.0 && t.w.mirror => Some(*c),
        _ => None,
    };
    for b in boxes.iter_mut().filter(|b| Some(**b) != stretch) {
        if runs_across(t, &f, b) {
            rows_to_lines(t, &f, b, &pos, &neg);
        } else {
            to_lines(t, &f, b, &pos, &neg);
            let ends = short_of_objects(t, &f, b, &pos);
            if let Some(c) = &lone {
                mirror_end(&f, b, c, &neg, ends);
            }
        }
    }
    if pos
        .iter()
        .any(|p| !boxes.iter().any(|b| b.holds(&f, p.x, p.y)))
    {
        return false;
    }
    // What the boxes add to the cut, only where it looks like the region's surface: a
    // box does not run over a parked car the cut left out. Judged per superpixel (its
    // mean colour), once: per pixel it would cost more than the whole fit.
    let sp = &ctx.sp;
    let colours_known = t.w.foreign > 0.0 && !t.fg.is_empty() && !t.bg.is_empty();
    let foreign_node: Vec<bool> = if colours_known {
        (0..sp.count() as u32)
            .map(|i| {
                let lab = sp.mean_lab(i);
                t.fg.log_likelihood(lab) - t.bg.log_likelihood(lab) < -t.w.foreign
            })
            .collect()
    } else {
        Vec::new()
    };
    let labels = sp.labels();
    let foreign = |p: usize| colours_known && foreign_node[labels[p] as usize];
    // A side road's stretch runs on behind the corner's buildings and whatever stands
    // there: its clicks, not its colour, say where it is.
    let mut row = vec![0u8; f.w];
    out[..f.top * f.w].fill(0);
    for y in f.top..f.h {
        paint_row(&f, &boxes, y, &mut row);
        for (x, &inside) in row.iter().enumerate() {
            let p = y * f.w + x;
            let runs_behind = stretch.is_some_and(|b| b.holds(&f, x, y));
            out[p] = u8::from(inside != 0 && (out[p] != 0 || runs_behind || !foreign(p)));
        }
    }
    drop_stray_pieces(&f, out, &pos);
    true
}

/// A piece of the boxes that an object cut off from the rest and that holds no positive
/// click is dropped when it is under this share of the region (a tyre's grey rim inside
/// a box's far corner, behind the parked car the box stops at).
const STRAY: f32 = 0.05;

/// Drops the small 4-connected pieces of `out` (below the horizon) that hold no positive
/// click (`STRAY`): a region is one stretch of road, not flecks around it.
fn drop_stray_pieces(f: &Frame, out: &mut [u8], pos: &[Point]) {
    use crate::pieces::{NO_PIECE, labels};
    let below = f.top * f.w;
    let (label, sizes) = labels(&out[below..], f.w);
    let total: usize = sizes.iter().sum();
    let mut keep: Vec<bool> = sizes
        .iter()
        .map(|&s| s as f32 >= STRAY * total as f32)
        .collect();
    for c in pos {
        if let Some(&l) = label.get(c.y * f.w + c.x - below)
            && l != NO_PIECE
        {
            keep[l as usize] = true;
        }
    }
    for (v, &l) in out[below..].iter_mut().zip(&label) {
        if l != NO_PIECE && !keep[l as usize] {
            *v = 0;
        }
    }
}

/// The boxes that explain the cut: one holding every positive click if one can (without
/// a negative one), else two (a turn's L), the clicks split between them the way that
/// explains the cut best (split by lateral position, or by row).
fn fit_union(
    f: &Frame,
    cut: &[u8],
    scores: &Scores,
    pos: &[Point],
    neg: &[Point],
) -> Option<Vec<GroundBox>> {
    let one = fit(f, scores, cut, pos, neg, Start::Cut);
    // One box that explains the cut well is the answer; one that does not (a turn's L
    // whose clicks one wide box can hold) is weighed against two.
    let mut best: Option<(i64, Vec<GroundBox>)> = None;
    if let Some(b) = one {
        let (inter, union) = overlap(f, cut, &[b], None);
        if union == 0 || inter as f32 >= TWO_BELOW * union as f32 {
            return Some(vec![b]);
        }
        best = Some((scores.total(f, &b), vec![b]));
    }
    if pos.len() < 2 {
        return best.map(|(_, boxes)| boxes);
    }
    for by_row in [false, true] {
        let mut sorted = pos.to_vec();
        if by_row {
            sorted.sort_by_key(|p| p.y);
        } else {
            sorted.sort_by(|a, b| a.l.total_cmp(&b.l));
        }
        let n = sorted.len();
        let step = (n - 1).div_ceil(MAX_SPLITS).max(1);
        for k in (1..n).step_by(step) {
            let (a, b) = sorted.split_at(k);
            let Some(one) = fit(f, scores, cut, a, neg, Start::Clicks) else {
                continue;
            };
            let rest = scores.without(f, &one);
            let Some(two) = fit(f, &rest, cut, b, neg, Start::Clicks) else {
                continue;
            };
            let total = scores.total(f, &one) + rest.total(f, &two);
            if best.as_ref().is_none_or(|(s, _)| total > *s) {
                best = Some((total, vec![one, two]));
            }
        }
    }
    best.map(|(_, boxes)| boxes)
}

/// Where a fit starts: from the cut's extent, or (when the cut holds more than one box)
/// from the clicks' own.
#[derive(Clone, Copy, PartialEq)]
enum Start {
    Cut,
    Clicks,
}

/// The box best fitted to `scores` holding every point of `pos` and none of `neg`,
/// starting from the cut's pixels (not in `skip`); None when no box can.
fn fit(
    f: &Frame,
    scores: &Scores,
    cut: &[u8],
    pos: &[Point],
    neg: &[Point],
    from: Start,
) -> Option<GroundBox> {
    let first = match from {
        Start::Cut => start(f, cut, pos)?,
        Start::Clicks => around_points(f, pos)?,
    };
    // Sides first, and ends first: a negative point inside the first box is left out by
    // whichever moves first, and the other order may leave it out at less cost (an end
    // moved past it rather than two sides squeezed around a positive one beside it).
    [false, true]
        .into_iter()
        .filter_map(|ends_first| {
            let b = settle(f, scores, first, pos, neg, ends_first);
            let ok = pos.iter().all(|p| b.holds(f, p.x, p.y))
                && neg.iter().all(|p| !b.holds(f, p.x, p.y))
                && b.y1 > b.y0
                && b.l1 > b.l0;
            ok.then_some(b)
        })
        .max_by_key(|b| scores.total(f, b))
}

/// Rounds of fitting the sides with the ends held and the ends with the sides held (or
/// the other way round), from `b`, until it no longer moves.
fn settle(
    f: &Frame,
    scores: &Scores,
    mut b: GroundBox,
    pos: &[Point],
    neg: &[Point],
    ends_first: bool,
) -> GroundBox {
    let sides = |b: &mut GroundBox| {
        if let Some((l0, l1)) = fit_sides(f, scores, b, pos, neg) {
            (b.l0, b.l1) = (l0, l1);
        }
    };
    let ends = |b: &mut GroundBox| {
        if let Some((y0, y1)) = fit_ends(f, scores, b, pos, neg) {
            (b.y0, b.y1) = (y0, y1);
        }
    };
    for _ in 0..ROUNDS {
        let before = b;
        if ends_first {
            ends(&mut b);
            sides(&mut b);
        } else {
            sides(&mut b);
            ends(&mut b);
        }
        if b == before {
            break;
        }
    }
    b
}

/// The cut's extent (its 2nd to 98th percentiles of rows and lateral positions), widened
/// to hold the positive points.
fn start(f: &Frame, cut: &[u8], pos: &[Point]) -> Option<GroundBox> {
    // Every pixel's row, but only a sample of lateral positions (sorting them all would
    // cost more than the rest of the fit).
    let count = cut[f.top * f.w..].iter().filter(|&&v| v != 0).count();
    let stride = (count / QUANTILE_SAMPLES).max(1);
    let mut rows = Vec::new();
    let mut lats = Vec::new();
    let mut k = 0usize;
    for y in f.top..f.h {
        let row = &cut[y * f.w..(y + 1) * f.w];
        for (x, &v) in row.iter().enumerate() {
            if v != 0 {
                if k.is_multiple_of(stride) {
                    rows.push(y);
                    lats.push(f.lateral(x as f32 + 0.5, y));
                }
                k += 1;
            }
        }
    }
    for p in pos {
        rows.push(p.y);
        lats.push(p.l);
    }
    if rows.is_empty() {
        return None;
    }
    rows.sort_unstable();
    lats.sort_unstable_by(f32::total_cmp);
    let q = |n: usize, share: f32| ((n - 1) as f32 * share).round() as usize;
    let n = rows.len();
    let mut b = GroundBox {
        y0: rows[q(n, 0.02)],
        y1: rows[q(n, 0.98)] + 1,
        l0: lats[q(n, 0.02)],
        l1: lats[q(n, 0.98)],
    };
    for p in pos {
        b.y0 = b.y0.min(p.y);
        b.y1 = b.y1.max(p.y + 1);
        b.l0 = b.l0.min(p.l);
        b.l1 = b.l1.max(p.l + 1e-4);
    }
    Some(b)
}

/// The clicks' extent, a metre wider and a few rows taller: the fit grows it from there.
fn around_points(f: &Frame, pos: &[Point]) -> Option<GroundBox> {
    let first = pos.first()?;
    let pad = 0.5 / super::context::MOUNT_HEIGHT;
    let mut b = GroundBox {
        l0: first.l - pad,
        l1: first.l + pad,
        y0: first.y.saturating_sub(2).max(f.top),
        y1: (first.y + 3).min(f.h),
    };
    for p in pos {
        b.l0 = b.l0.min(p.l - pad);
        b.l1 = b.l1.max(p.l + pad);
        b.y0 = b.y0.min(p.y.saturating_sub(2).max(f.top));
        b.y1 = b.y1.max((p.y + 3).min(f.h));
    }
    Some(b)
}

/// Best sides with the ends held: lateral positions `l0 < l1` maximising the box's score.
/// Coarse candidates over the whole span first, then a fine step (half a pixel on the
/// box's nearest row) around the two best.
fn fit_sides(
    f: &Frame,
    scores: &Scores,
    b: &GroundBox,
    pos: &[Point],
    neg: &[Point],
) -> Option<(f32, f32)> {
    let rows = b.y0..b.y1;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for y in rows.clone() {
        lo = lo.min(f.lateral(0.0, y));
        hi = hi.max(f.lateral(f.w as f32, y));
    }
    // A side moves by at most twice the box's width (or a metre) at a time.
    let reach = (2.0 * (b.l1 - b.l0)).max(1.0 / super::context::MOUNT_HEIGHT);
    lo = lo.max(b.l0 - reach);
    hi = hi.min(b.l1 + reach);
    if hi <= lo {
        return None;
    }
    let must: Vec<f32> = pos
        .iter()
        .filter(|p| rows.contains(&p.y))
        .map(|p| p.l)
        .collect();
    let never: Vec<f32> = neg
        .iter()
        .filter(|p| rows.contains(&p.y))
        .map(|p| p.l)
        .collect();
    // The score of the rows' pixels left of lateral position l (on a tall box, of every
    // few rows: the sides' best places barely move, and the fit costs a fraction).
    let stride = (rows.len() / ROW_SAMPLES).max(1);
    let g_at = |l: f32| -> i64 {
        rows.clone()
            .step_by(stride)
            .map(|y| scores.run(y, 0, f.col(l, y)) as i64)
            .sum()
    };
    let fine = 0.5 / f.below(b.y1.saturating_sub(1)).max(0.5);
    let coarse = ((hi - lo) / COARSE as f32).max(fine);
    // The clicks' own positions (and just past them) are candidates too, so a side can
    // pass right by a click.
    let by_clicks: Vec<f32> = must
        .iter()
        .chain(&never)
        .flat_map(|&v| [v, v + 0.25 * fine])
        .collect();
    let settle = |mut c: Vec<f32>| -> Vec<f32> {
        c.extend(&by_clicks);
        c.sort_unstable_by(f32::total_cmp);
        c.dedup();
        c
    };
    let mut cand = settle(
        (0..=((hi - lo) / coarse).ceil() as usize)
            .map(|k| lo + k as f32 * coarse)
            .collect(),
    );
    let g: Vec<i64> = cand.iter().map(|&l| g_at(l)).collect();
    let (i, j) = best_interval(&cand, &g, &must, &never)?;
    if coarse <= fine {
        return Some((cand[i], cand[j]));
    }
    let around = |c: f32| -> Vec<f32> {
        let n = ((2.0 * coarse / fine).ceil() as usize).min(COARSE);
        let step = 2.0 * coarse / n as f32;
        (0..=n).map(|k| c - coarse + k as f32 * step).collect()
    };
    let (ci, cj) = (cand[i], cand[j]);
    let mut near = around(ci);
    near.extend(around(cj));
    cand = settle(near);
    let g: Vec<i64> = cand.iter().map(|&l| g_at(l)).collect();
    best_interval(&cand, &g, &must, &never).map(|(i, j)| (cand[i], cand[j]))
}

/// Best ends with the sides held: rows `y0 < y1` maximising the box's score.
fn fit_ends(
    f: &Frame,
    scores: &Scores,
    b: &GroundBox,
    pos: &[Point],
    neg: &[Point],
) -> Option<(usize, usize)> {
    // Candidate k is row top + k as an end: g[k] is the score of the rows above it.
    let mut g = vec![0i64; f.h - f.top + 1];
    for y in f.top..f.h {
        let (u0, u1) = b.cols(f, y);
        g[y - f.top + 1] = g[y - f.top] + scores.run(y, u0, u1) as i64;
    }
    let cand: Vec<f32> = (0..g.len()).map(|k| (f.top + k) as f32).collect();
    let inside = |p: &&Point| {
        let (u0, u1) = b.cols(f, p.y);
        p.x >= u0 && p.x < u1
    };
    // A row r is held by the ends (y0, y1) when y0 <= r < y1: as a point, r + 0.5.
    let must: Vec<f32> = pos
        .iter()
        .filter(inside)
        .map(|p| p.y as f32 + 0.5)
        .collect();
    let never: Vec<f32> = neg
        .iter()
        .filter(inside)
        .map(|p| p.y as f32 + 0.5)
        .collect();
    if must.len() < pos.len() {
        // A positive point beside the sides: the ends cannot help it.
        return None;
    }
    best_interval(&cand, &g, &must, &never).map(|(i, j)| (f.top + i, f.top + j))
}

/// Indices `i < j` maximising `g[j] - g[i]` such that `cand[i] <= m < cand[j]` for every
/// `m` in `must` and no `n` in `never` has `cand[i] <= n < cand[j]`.
fn best_interval(cand: &[f32], g: &[i64], must: &[f32], never: &[f32]) -> Option<(usize, usize)> {
    let n = cand.len();
    if n < 2 {
        return None;
    }
    let (lo_must, hi_must) = must
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &m| {
            (a.min(m), b.max(m))
        });
    if must.is_empty() {
        // The best interval in any stretch free of `never` points (Kadane's, restarting
        // after each such point), and only if it gains.
        let mut best: Option<(i64, usize, usize)> = None;
        let mut min_i = 0usize;
        for j in 1..n {
            if never.iter().any(|&v| cand[j - 1] <= v && v < cand[j]) {
                min_i = j;
                continue;
            }
            if best.is_none_or(|b| g[j] - g[min_i] > b.0) {
                best = Some((g[j] - g[min_i], min_i, j));
            }
            if g[j] < g[min_i] {
                min_i = j;
            }
        }
        return best.filter(|b| b.0 > 0).map(|b| (b.1, b.2));
    }
    // The start at or before every must point, the end beyond them, neither across a
    // never point: starts after the last never point below lo_must, ends up to the first
    // never point at or above it.
    if never.iter().any(|&v| v >= lo_must && v <= hi_must) {
        return None;
    }
    let floor = never
        .iter()
        .copied()
        .filter(|&v| v < lo_must)
        .fold(f32::NEG_INFINITY, f32::max);
    let ceil = never
        .iter()
        .copied()
        .filter(|&v| v > hi_must)
        .fold(f32::INFINITY, f32::min);
    let i = (0..n)
        .filter(|&i| cand[i] > floor && cand[i] <= lo_must)
        .min_by_key(|&i| g[i])?;
    let j = (0..n)
        .filter(|&j| cand[j] > hi_must && cand[j] <= ceil)
        .max_by_key(|&j| g[j])?;
    (i < j).then_some((i, j))
}

/// Pixels in the cut and in a box; pixels in either (none that `skip` holds).
fn overlap(f: &Frame, cut: &[u8], boxes: &[GroundBox], skip: Option<&GroundBox>) -> (usize, usize) {
    let (mut inter, mut union) = (0, 0);
    let mut row_boxes = vec![0u8; f.w];
    for y in f.top..f.h {
        paint_row(f, boxes, y, &mut row_boxes);
        if let Some(s) = skip.filter(|s| y >= s.y0 && y < s.y1) {
            let (u0, u1) = s.cols(f, y);
            row_boxes[u0..u1.max(u0)].fill(2);
        }
        for (c, b) in cut[y * f.w..(y + 1) * f.w].iter().zip(&row_boxes) {
            if *b == 2 {
                continue;
            }
            let (c, b) = (*c != 0, *b != 0);
            inter += usize::from(c && b);
            union += usize::from(c || b);
        }
    }
    (inter, union)
}

/// Row `y` of the boxes' mask into `row` (1 inside a box).
fn paint_row(f: &Frame, boxes: &[GroundBox], y: usize, row: &mut [u8]) {
    row.fill(0);
    for b in boxes {
        if y >= b.y0 && y < b.y1 {
            let (u0, u1) = b.cols(f, y);
            row[u0..u1.max(u0)].fill(1);
        }
    }
}

/// How far out (metres) a side looks for the road's line it should follow, and how far in:
/// out about a lane's width less the first click's cut, as that click often lies near
/// one of the lane's lines (it goes anywhere along the region's middle row); in as far
/// as a cut that ran over a dashed lane line into the next lane spills (1.5 against 0.6
/// and 0.9 / 1.2 / 2.0: NoC@90 5.29 against 5.46 and 5.36 / 5.29 / 5.32 on synth-test).
const LINE_OUT: f32 = 2.0;
const LINE_IN: f32 = 1.5;
/// The least share of a box's rows with a colour step at a position for it to be the
/// line a side follows: a dashed lane line paints a third of its length, and near us,
/// where its dashes and gaps are long, a box's rows often hold only one dash (a fifth of
/// them). 0.25 let the cut run over it into the next lane (0.15 against 0.25 / 0.2 /
/// 0.12 / 0.1: NoC@90 5.46 against 5.68 / 5.60 / 5.48 / 5.47).
const SIDE_SUPPORT: f32 = 0.15;
/// The same for a stretch's rows (a side road's kerb and centre line, solid).
const LINE_SUPPORT: f32 = 0.25;

/// Moves each side of `b` to the road's line nearest it, if there is one within reach:
/// lane lines, kerbs and strip edges are lines through the vanishing point, and a region
/// keeps `Weights::margin` inside the one that bounds it. A side stays where it is when
/// the move would take in a negative click or leave out a positive one (a click just
/// past a line says the region runs on over it).
fn to_lines(t: &Terms<'_>, f: &Frame, b: &mut GroundBox, pos: &[Point], neg: &[Point]) {
    if t.w.margin <= 0.0 && t.w.edge_step <= 0.0 {
        return;
    }
    let metre = 1.0 / super::context::MOUNT_HEIGHT;
    let margin = t.w.margin * metre;
    let fine = 0.5 / f.below(b.y1.saturating_sub(1)).max(0.5);
    let step2 = t.w.edge_step * t.w.edge_step;
    let lab = &t.ctx.lab;
    let (y0, y1) = (b.y0, b.y1);
    let stride = ((y1 - y0) / ROW_SAMPLES).max(1);
    // Per sampled row, the last column read and whether it held a step: the positions
    // tried are half a pixel apart on the box's lowest row, so most rows' column repeats.
    let mut seen: Vec<(usize, bool)> = vec![(usize::MAX, false); (y1 - y0).div_ceil(stride)];
    // Share of the box's rows (every few on a tall box) where the pixels either side of lateral l differ by a step.
    let mut support = |l: f32| -> f32 {
        let (mut hit, mut rows) = (0usize, 0usize);
        for (y, last) in (y0..y1).step_by(stride).zip(seen.iter_mut()) {
            let u = f.col(l, y);
            if u < 2 || u + 1 >= f.w {
                continue;
            }
            rows += 1;
            if last.0 != u {
                // Across three pixels: a painted line's or a kerb's edge is a ramp of a
                // few pixels in a photo (and in a JPEG of our scenes).
                let p = y * f.w + u;
                *last = (u, super::context::lab_d2(&lab[p - 2], &lab[p + 1]) >= step2);
            }
            hit += usize::from(last.1);
        }
        if rows == 0 {
            0.0
        } else {
            hit as f32 / rows as f32
        }
    };
    // dir: -1 for the left side (the region to its right), +1 for the right side. From a
    // little inside the side (never past the box's middle), outward: the first step is
    // the face of the line that bounds the region.
    let middle = 0.5 * (b.l0 + b.l1);
    let mut find = |side: f32, dir: f32| -> Option<f32> {
        let from = if dir < 0.0 {
            (side + LINE_IN * metre).min(middle)
        } else {
            (side - LINE_IN * metre).max(middle)
        };
        let to = side + dir * LINE_OUT * metre;
        let n = ((to - from).abs() / fine).ceil() as usize;
        (0..=n)
            .map(|k| from + dir * k as f32 * fine)
            .find(|&l| support(l) >= SIDE_SUPPORT)
            .map(|face| face - dir * margin)
    };
    let before = *b;
    let blocked = |c: &GroundBox| !keeps_clicks(f, &before, c, pos, neg);
    if let Some(l0) = find(b.l0, -1.0) {
        let c = GroundBox { l0, ..*b };
        if c.l1 > c.l0 && !blocked(&c) {
            *b = c;
        }
    }
    if let Some(l1) = find(b.l1, 1.0) {
        let c = GroundBox { l1, ..*b };
        if c.l1 > c.l0 && !blocked(&c) {
            *b = c;
        }
    }
}

/// Whether `after`, a move of `before`'s side, takes in no negative click and leaves out no
/// positive one that `before` held (a positive click the other box of two holds is not
/// this one's to keep).
fn keeps_clicks(
    f: &Frame,
    before: &GroundBox,
    after: &GroundBox,
    pos: &[Point],
    neg: &[Point],
) -> bool {
    !neg.iter().any(|p| after.holds(f, p.x, p.y))
        && pos
            .iter()
            .all(|p| !before.holds(f, p.x, p.y) || after.holds(f, p.x, p.y))
}

/// A turn read as its lead-in and its stretch along a side road (`side_road_stretch`).
struct Turn {
    lead_in: GroundBox,
    stretch: GroundBox,
    /// The lead-in's side past its far side, which the gate leaves out: there the cut is
    /// blots around clicks on a strip it cannot see.
    beside: GroundBox,
    /// Gap points of the stretch's clicks that a negative click took out of it.
    dropped: Vec<(usize, usize)>,
}

/// Where two boxes are a turn's L whose second box holds only clicks beside the first
/// box's far end (within `Weights::stretch_depth` of it) and out to one side of it (all
/// past its middle, one past its side), that box becomes the side road's stretch: that
/// depth deep around its clicks' rows (an annotator clicks a strip in its middle),
/// touching the lead-in's far end, and across the lead-in's width on out to the
/// farthest of its clicks and their gap points (or the fitted box's side, or the image's
/// edge when that click is within the stretch's height of it); the lead-in ends where the
/// turn leaves it. Far up the road a side road is a few rows tall and runs behind the
/// corner's buildings: the cut cannot say where it is, the clicks can. A negative point
/// in it moves the end or side it lies past the clicks; None when one lies between them.
/// `pos`: the positive points (clicks and gap points), `clicks` the clicks alone.
fn side_road_stretch(
    t: &Terms<'_>,
    f: &Frame,
    boxes: &[GroundBox],
    pos: &[Point],
    clicks: &[Point],
    neg: &[Point],
) -> Option<Turn> {
    let d = t.w.stretch_depth;
    if boxes.len() != 2 || d <= 0.0 {
        return None;
    }
    // The lead-in holds the lowest click.
    let lowest = |b: &GroundBox| {
        clicks
            .iter()
            .filter(|p| b.holds(f, p.x, p.y))
            .map(|p| p.y)
            .max()
    };
    let (near, other) = if lowest(&boxes[0]) >= lowest(&boxes[1]) {
        (boxes[0], boxes[1])
    } else {
        (boxes[1], boxes[0])
    };
    let its = |points: &[Point]| -> Vec<Point> {
        points
            .iter()
            .filter(|p| other.holds(f, p.x, p.y) && !near.holds(f, p.x, p.y))
            .copied()
            .collect()
    };
    let (own, extent) = (its(clicks), its(pos));
    stretch_beside(t, f, near, Some(&other), &own, &extent, neg)
}

/// Positive clicks along one row across our view (within `Weights::stretch_depth` of
/// the farthest one, spread sideways by more than that depth) are a side road's when two
/// boxes did not say so (one box held the whole corner): the rest are the lead-in's,
/// fitted as a box, and these its stretch (`stretch_beside`).
fn turn_from_clicks(
    t: &Terms<'_>,
    f: &Frame,
    (scores, cut): (&Scores, &[u8]),
    pos: &[Point],
    clicks: &[Point],
    neg: &[Point],
) -> Option<Turn> {
    let d = t.w.stretch_depth;
    let farthest = clicks.iter().map(|p| depth(t, f, p.y)).fold(0.0, f32::max);
    let along = |p: &Point| depth(t, f, p.y) >= farthest - d;
    let own: Vec<Point> = clicks.iter().filter(|p| along(p)).copied().collect();
    let (low, high) = own
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.l), b.max(p.l)));
    if d <= 0.0 || own.len() < 2 || (high - low) * super::context::MOUNT_HEIGHT <= d {
        return None;
    }
    let (extent, rest): (Vec<Point>, Vec<Point>) = pos.iter().partition(|p| along(p));
    let lead_in = fit(f, scores, cut, &rest, neg, Start::Clicks)?;
    stretch_beside(t, f, lead_in, None, &own, &extent, neg)
}

/// Positive clicks outside a start the clicks reshape (the model's proposal as taken, or
/// the tool's answer to the earlier clicks), beside its far end and out to one side, are a
/// side road's when the start holds our lane and not the turn: the box fitted to the start
/// is the lead-in, and these clicks its stretch (`stretch_beside`). Without this each
/// click on the strip added a few pixels.
fn turn_from_proposal(
    t: &Terms<'_>,
    f: &Frame,
    pos: &[Point],
    clicks: &[Point],
    neg: &[Point],
) -> Option<Turn> {
    let start = t.start.as_bytes();
    let taken = t.reshapes_start && t.start_weight > 0.0;
    if !taken || start.len() != f.w * f.h {
        return None;
    }
    let proposal = Scores::new(f, start);
    // Every click inside the start: the answer before may hold the turn already (its L),
    // and a click on its lead-in must not drop the stretch. Its lead-in is then the box
    // fitted to it alone, when that is our own lane (`holds_our_path`), and the clicks
    // outside that box are the stretch's.
    let in_start = |p: &Point| start[p.y * f.w + p.x] != 0;
    let alone = if clicks.iter().all(in_start) {
        let b = fit(f, &proposal, start, &[], neg, Start::Cut)?;
        if !b.holds_our_path() {
            return None;
        }
        Some(b)
    } else {
        None
    };
    let outside = |p: &&Point| match &alone {
        Some(b) => !b.holds(f, p.x, p.y),
        None => !in_start(p),
    };
    let own: Vec<Point> = clicks.iter().filter(outside).copied().collect();
    let (extent, rest): (Vec<Point>, Vec<Point>) = pos.iter().partition(outside);
    let lead_in = fit(f, &proposal, start, &rest, neg, Start::Cut)?;
    // Beside its far end, not beside our lane short of it (the near road's other lane).
    let far_end = depth(t, f, lead_in.y0);
    if own
        .iter()
        .any(|p| depth(t, f, p.y) < far_end - t.w.stretch_depth)
    {
        return None;
    }
    stretch_beside(t, f, lead_in, None, &own, &extent, neg)
}

/// The stretch along a side road that the clicks `own` (with their gap points, `extent`)
/// make beside the lead-in `near`, or None where they are not beside its far end and out
/// to one side (`side_road_stretch`). `fitted`: the box the fit gave them, whose far
/// side the stretch reaches at least.
fn stretch_beside(
    t: &Terms<'_>,
    f: &Frame,
    mut near: GroundBox,
    fitted: Option<&GroundBox>,
    own: &[Point],
    extent: &[Point],
    neg: &[Point],
) -> Option<Turn> {
    let d = t.w.stretch_depth;
    if own.is_empty() {
        return None;
    }
    let middle_l = 0.5 * (near.l0 + near.l1);
    let right = own.iter().all(|p| p.l >= middle_l) && own.iter().any(|p| p.l >= near.l1);
    let left = own.iter().all(|p| p.l < middle_l) && own.iter().any(|p| p.l < near.l0);
    // Within `d` of the lead-in's far end; clicks along a row (no fitted box) may lie
    // beside a lead-in that runs on past them: it ends at the stretch.
    let far_end = depth(t, f, near.y0);
    let beside_end = |p: &Point| {
        let past = depth(t, f, p.y) - far_end;
        past <= d && (fitted.is_none() || past >= -d)
    };
    if !(right || left) || !own.iter().all(beside_end) {
        return None;
    }
    let middle = own.iter().map(|p| depth(t, f, p.y)).sum::<f32>() / own.len() as f32;
    let row = |z: f32| row_at(t, f, z).round().max(f.top as f32) as usize;
    let rows = |points: &[Point]| -> Option<(usize, usize)> {
        Some((
            points.iter().map(|p| p.y).min()?,
            points.iter().map(|p| p.y).max()?,
        ))
    };
    let (first, last) = rows(extent)?;
    let y0 = row(middle + 0.5 * d).min(first);
    let y1 = row(middle - 0.5 * d).max(last + 1).max(near.y0).min(f.h);
    let height = (y1 - y0) as f32;
    // A turn from our own lane runs into the side road for a few car lengths (10 to 16
    // m past its kerb in our scenes): far up the road, where a side road is a strip a
    // few rows tall, that is out of view, so the stretch runs to the image's edge and a
    // negative click brings its end back. Clicks beside another lane's far end (a far
    // slot of a lane change or a parking strip) keep it at the farthest click.
    let to_edge = near.holds_our_path();
    let mut s = GroundBox { y0, y1, ..near };
    if right {
        let far = extent.iter().max_by(|p, q| p.l.total_cmp(&q.l))?;
        s.l1 = if to_edge || far.x as f32 + height >= f.w as f32 {
            f.lateral(f.w as f32, y0)
        } else {
            far.l + 1e-4
        }
        .max(fitted.map_or(f32::MIN, |b| b.l1));
    } else {
        let far = extent.iter().min_by(|p, q| p.l.total_cmp(&q.l))?;
        s.l0 = if to_edge || (far.x as f32) < height {
            f.lateral(0.0, y0)
        } else {
            far.l
        }
        .min(fitted.map_or(f32::MAX, |b| b.l0));
    }
    let (click_first, click_last) = rows(own)?;
    for p in neg {
        if !s.holds(f, p.x, p.y) {
            continue;
        }
        if p.y < click_first {
            s.y0 = p.y + 1;
        } else if p.y > click_last {
            s.y1 = p.y;
        } else if right && own.iter().all(|c| c.l < p.l) {
            s.l1 = p.l;
        } else if left && own.iter().all(|c| c.l > p.l) {
            s.l0 = p.l + 1e-4;
        } else {
            return None;
        }
    }
    let (l0, l1) = if right {
        (near.l1, f32::MAX)
    } else {
        (f32::MIN, near.l0)
    };
    let beside = GroundBox {
        l0,
        l1,
        y0: f.top,
        y1: f.h,
    };
    near.y0 = near.y0.max(s.y0).min(near.y1 - 1);
    let dropped = extent
        .iter()
        .filter(|p| !s.holds(f, p.x, p.y) && !near.holds(f, p.x, p.y))
        .map(|p| (p.x, p.y))
        .collect();
    Some(Turn {
        lead_in: near,
        stretch: s,
        beside,
        dropped,
    })
}

/// A box this many times wider on the ground than it is deep runs across our view: a
/// turn's stretch along a side road, whose sides are rows (the side road's kerb and
/// centre line) and whose ends are lines through the vanishing point.
const ACROSS: f32 = 1.5;

/// Depth (metres) of row `y`'s centre on the ground plane.
fn depth(t: &Terms<'_>, f: &Frame, y: usize) -> f32 {
    super::context::focal_px(t.ctx.width) * super::context::MOUNT_HEIGHT / f.below(y).max(0.5)
}

/// The row (unrounded) whose centre lies `z` metres ahead: `depth`'s inverse.
fn row_at(t: &Terms<'_>, f: &Frame, z: f32) -> f32 {
    f.cy + super::context::focal_px(t.ctx.width) * super::context::MOUNT_HEIGHT / z.max(0.1) - 0.5
}

/// Whether `b` runs across our view (`ACROSS`).
fn runs_across(t: &Terms<'_>, f: &Frame, b: &GroundBox) -> bool {
    if b.y1 <= b.y0 + 1 {
        return false;
    }
    let width = (b.l1 - b.l0) * super::context::MOUNT_HEIGHT;
    let deep = depth(t, f, b.y0) - depth(t, f, b.y1 - 1);
    width > ACROSS * deep
}

/// How many columns of a row a line's support is read on, at most (evenly spread).
const COL_SAMPLES: usize = 256;

/// For a box that runs across our view: moves its top and bottom rows to the road's lines
/// nearest the clicks it holds (the side road's kerb below, its centre line above),
/// `Weights::margin` inside each, as `to_lines` does for the sides of a box along the
/// road. From the clicks' rows outwards (the cut's strip can be several times too tall
/// there: far up the road a metre is a few rows), up to `LINE_OUT` metres past the end.
/// An end stays where it is when the move would take in a negative click or leave out
/// a positive one.
fn rows_to_lines(t: &Terms<'_>, f: &Frame, b: &mut GroundBox, pos: &[Point], neg: &[Point]) {
    if t.w.margin <= 0.0 && t.w.edge_step <= 0.0 {
        return;
    }
    let step2 = t.w.edge_step * t.w.edge_step;
    let lab = &t.ctx.lab;
    let cols = *b;
    // Share of the box's columns on row y whose colour two rows above differs from one
    // row below (a line's face is a ramp of a few pixels, as in `to_lines`).
    let support = |y: usize| -> f32 {
        if y < f.top + 2 || y + 1 >= f.h {
            return 0.0;
        }
        let (u0, u1) = cols.cols(f, y);
        if u1 <= u0 {
            return 0.0;
        }
        let stride = ((u1 - u0) / COL_SAMPLES).max(1);
        let (mut hit, mut n) = (0usize, 0usize);
        for x in (u0..u1).step_by(stride) {
            n += 1;
            hit += usize::from(
                super::context::lab_d2(&lab[(y - 2) * f.w + x], &lab[(y + 1) * f.w + x]) >= step2,
            );
        }
        hit as f32 / n as f32
    };
    let held: Vec<usize> = pos
        .iter()
        .filter(|p| b.holds(f, p.x, p.y))
        .map(|p| p.y)
        .collect();
    let middle = (b.y0 + b.y1) / 2;
    let (first, last) = (
        held.iter().copied().min().unwrap_or(middle),
        held.iter().copied().max().unwrap_or(middle),
    );
    // Rows per metre of depth at row y, and `margin` in rows there.
    let focal = super::context::focal_px(t.ctx.width) * super::context::MOUNT_HEIGHT;
    let rows_of = |y: usize, metres: f32| -> usize {
        let below = f.below(y).max(0.5);
        (metres * below * below / focal).round() as usize
    };
    let before = *b;
    let blocked = |c: &GroundBox| !keeps_clicks(f, &before, c, pos, neg);
    let top_limit =
        b.y0.saturating_sub(rows_of(b.y0, LINE_OUT).max(1))
            .max(f.top + 2);
    if let Some(hit) = (top_limit..first)
        .rev()
        .find(|&y| support(y) >= LINE_SUPPORT)
    {
        let y0 = (hit - 1 + rows_of(hit, t.w.margin)).min(first);
        let c = GroundBox { y0, ..*b };
        if c.y1 > c.y0 && !blocked(&c) {
            *b = c;
        }
    }
    let bottom_limit = (b.y1 + rows_of(b.y1, LINE_OUT).max(1)).min(f.h - 1);
    if let Some(hit) = (last + 1..bottom_limit).find(|&y| support(y) >= LINE_SUPPORT) {
        let y1 = (hit + 1)
            .saturating_sub(rows_of(hit, t.w.margin))
            .max(last + 1);
        let c = GroundBox { y1, ..*b };
        if c.y1 > c.y0 && !blocked(&c) {
            *b = c;
        }
    }
}

/// The least share of a box's columns with a colour step across its end for the end to
/// be an object's edge (a car's bottom, a kerb across the road).
const OBJECT_SUPPORT: f32 = 0.5;

/// Where an end of `b` lies on an object's edge across the box, the region stops
/// `Weights::end_gap` metres short of it: a car does not drive up to the bumper it parks
/// behind. An end the clicks put across plain tarmac stays. Never drops a positive click.
/// Which ends (far, near) lay on an object's edge.
fn short_of_objects(t: &Terms<'_>, f: &Frame, b: &mut GroundBox, pos: &[Point]) -> [bool; 2] {
    if t.w.end_gap <= 0.0 || b.y1 <= b.y0 + 1 {
        return [false; 2];
    }
    let step2 = t.w.edge_step * t.w.edge_step;
    let lab = &t.ctx.lab;
    // Share of the box's columns (on row `inside`) whose colour differs from row `outside`.
    let across = |inside: usize, outside: usize| -> f32 {
        let (u0, u1) = b.cols(f, inside);
        if u1 <= u0 {
            return 0.0;
        }
        let hit = (u0..u1)
            .filter(|&x| {
                super::context::lab_d2(&lab[inside * f.w + x], &lab[outside * f.w + x]) >= step2
            })
            .count();
        hit as f32 / (u1 - u0) as f32
    };
    let depth = |y: usize| depth(t, f, y);
    let row_at = |z: f32| row_at(t, f, z);
    let mut c = *b;
    let far = b.y0 >= f.top + 3 && across(b.y0 + 1, b.y0 - 2) >= OBJECT_SUPPORT;
    if far {
        let z = depth(b.y0) - t.w.end_gap;
        if z > 0.0 {
            c.y0 = (row_at(z).ceil() as usize).max(b.y0);
        }
    }
    let near = b.y1 + 2 < f.h && across(b.y1 - 2, b.y1 + 1) >= OBJECT_SUPPORT;
    if near {
        let z = depth(b.y1 - 1) + t.w.end_gap;
        c.y1 = (row_at(z).floor() as usize + 1).min(b.y1);
    }
    if c.y1 > c.y0
        && pos
            .iter()
            .all(|p| !b.holds(f, p.x, p.y) || c.holds(f, p.x, p.y))
    {
        *b = c;
        return [far, near];
    }
    [false; 2]
}

/// A lone positive click sits in the middle of the region the annotator means (the
/// scripted clicker's: the interior point farthest from its edge), so where one end of
/// its box stops short of an object and the other is only where the cut ran out (no
/// negative point past the click on that side), that other end mirrors the first about
/// the click's row; not where the image's bottom is nearer than the mirror's span (the
/// click then sits between the far end and the bottom). Without it a click behind a
/// parked car took the lane 10 m and more towards us.
fn mirror_end(f: &Frame, b: &mut GroundBox, click: &Point, neg: &[Point], [far, near]: [bool; 2]) {
    let free = |below: bool| {
        !neg.iter()
            .any(|p| (p.y > click.y) == below && p.y != click.y)
    };
    if far && !near && free(true) && f.h.saturating_sub(click.y) > 2 * click.y.saturating_sub(b.y0)
    {
        let last = (2 * click.y).saturating_sub(b.y0).max(click.y);
        b.y1 = b.y1.min(last + 1).min(f.h);
    } else if near && !far && free(false) {
        let first = (2 * click.y + 1).saturating_sub(b.y1).min(click.y);
        b.y0 = b.y0.max(first).max(f.top);
    }
}

#[cfg(test)]
mod tests {
    use super::{Frame, GroundBox, Point, best_interval, drop_stray_pieces, keeps_clicks};

    /// A fleck cut off from the clicked region (under 5 % of it) is dropped; a piece as
    /// large as a fifth of the region is kept without a click, and so is the clicked one.
    #[test]
    fn small_pieces_without_a_click_are_dropped() {
        let f = Frame {
            cx: 50.0,
            cy: 0.0,
            w: 100,
            h: 100,
            top: 10,
        };
        let mut out = vec![0u8; 100 * 100];
        let mut paint = |x0: usize, x1: usize, y0: usize, y1: usize| {
            for y in y0..y1 {
                out[y * 100 + x0..y * 100 + x1].fill(1);
            }
        };
        paint(10, 50, 40, 80); // the clicked piece: 1,600 px
        paint(70, 90, 40, 60); // an unclicked piece of 400 px: a fifth, kept
        paint(95, 98, 90, 93); // a fleck of 9 px, dropped
        paint(0, 3, 0, 3); // above the first row that may hold region: not read
        let click = Point {
            x: 20,
            y: 50,
            l: f.lateral(20.5, 50),
        };
        drop_stray_pieces(&f, &mut out, &[click]);
        let count = |x0: usize, x1: usize, y0: usize, y1: usize| -> usize {
            (y0..y1)
                .map(|y| {
                    out[y * 100 + x0..y * 100 + x1]
                        .iter()
                        .filter(|&&v| v == 1)
                        .count()
                })
                .sum()
        };
        assert_eq!(count(10, 50, 40, 80), 1600);
        assert_eq!(count(70, 90, 40, 60), 400);
        assert_eq!(count(95, 98, 90, 93), 0);
        assert_eq!(count(0, 3, 0, 3), 9);
        assert!(out.iter().all(|&v| v <= 1), "no mark left behind");
    }

    /// A side's move keeps the box's own positive clicks and takes in no negative one; a
    /// positive click outside the box (the other box's of a turn's two) does not hold it.
    #[test]
    fn a_side_moves_unless_it_drops_its_own_positive_click() {
        let f = Frame {
            cx: 50.0,
            cy: 0.0,
            w: 100,
            h: 100,
            top: 1,
        };
        let at = |x: usize, y: usize| Point {
            x,
            y,
            l: f.lateral(x as f32 + 0.5, y),
        };
        // Rows 40..80, laterals -0.5..0.5 (columns 30..70 on row 40).
        let before = GroundBox {
            l0: -0.5,
            l1: 0.5,
            y0: 40,
            y1: 80,
        };
        let narrower = GroundBox { l0: -0.2, ..before };
        let wider = GroundBox { l0: -1.0, ..before };
        let own = at(35, 50);
        let elsewhere = at(10, 20);
        // Moving in past its own positive click: refused.
        assert!(!keeps_clicks(&f, &before, &narrower, &[own], &[]));
        // A positive click no box side move concerns (the other box's): allowed.
        assert!(keeps_clicks(&f, &before, &narrower, &[elsewhere], &[]));
        // Moving out over a negative click: refused; without it, allowed.
        let negative = at(25, 50);
        assert!(!keeps_clicks(&f, &before, &wider, &[own], &[negative]));
        assert!(keeps_clicks(&f, &before, &wider, &[own, elsewhere], &[]));
    }

    /// Candidates 0..10 with a gain on 3..7: the best interval is that run; a point that
    /// must be in widens it; one that must not cuts it; both at once may be impossible.
    #[test]
    fn the_best_interval_keeps_the_clicks_on_their_sides() {
        let cand: Vec<f32> = (0..10).map(|k| k as f32).collect();
        let score = [-1i64, -1, -1, 2, 2, 2, 2, -1, -1];
        let mut g = vec![0i64];
        for s in score {
            g.push(g.last().unwrap() + s);
        }
        assert_eq!(best_interval(&cand, &g, &[], &[]), Some((3, 7)));
        // A must point at 1.5: the start at or before it.
        assert_eq!(best_interval(&cand, &g, &[1.5], &[]), Some((1, 7)));
        // A never point at 4.5 splits the run; the larger part wins.
        assert_eq!(best_interval(&cand, &g, &[], &[4.5]), Some((5, 7)));
        // Must 3.5 and never 4.5: the interval ends at 4 or before.
        assert_eq!(best_interval(&cand, &g, &[3.5], &[4.5]), Some((3, 4)));
        // A never point between two must points: no interval.
        assert_eq!(best_interval(&cand, &g, &[3.5, 5.5], &[4.5]), None);
        // Nothing gains: no interval.
        let flat = vec![0i64; 10];
        assert_eq!(best_interval(&cand, &flat, &[], &[]), None);
    }
}
