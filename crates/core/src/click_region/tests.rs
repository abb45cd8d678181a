use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use super::*;
use crate::horizon::horizon_row;
use crate::rng::Rng;
use crate::superpixels::{self, SlicParams};

/// A road scene: sky above the horizon, grey tarmac with grain below, a white lane line
/// down the image at `line_x` (None: no line), a green verge on the left.
fn road(w: u32, h: u32, line_x: Option<u32>, seed: u64) -> Vec<u8> {
    let mut rng = Rng::new(seed);
    let horizon = horizon_row(h);
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    for y in 0..h {
        for x in 0..w {
            let grain = (rng.below(13) as i32 - 6) as u8;
            let px = if y < horizon {
                [150, 180, 230]
            } else if x < w / 10 {
                [60, 140, 50]
            } else if line_x.is_some_and(|l| x >= l && x < l + 5) {
                [240, 240, 235]
            } else {
                [110, 110, 112]
            };
            rgb.extend(px.map(|v: u8| v.wrapping_add(grain)));
        }
    }
    rgb
}

/// Paints the pixels below the horizon that `colour` gives a colour (None: as they are).
fn repaint(rgb: &mut [u8], w: u32, h: u32, colour: impl Fn(u32, u32) -> Option<[u8; 3]>) {
    for y in horizon_row(h)..h {
        for x in 0..w {
            if let Some(px) = colour(x, y) {
                let p = ((y * w + x) * 3) as usize;
                rgb[p..p + 3].copy_from_slice(&px);
            }
        }
    }
}

fn context(rgb: &[u8], w: u32, h: u32) -> ClickContext {
    let sp = superpixels::compute(rgb, w, h, SlicParams::default(), &AtomicBool::new(false))
        .expect("the test image has its size");
    ClickContext::new(rgb, Arc::new(sp))
}

fn click(x: f32, y: f32, positive: bool) -> Click {
    Click {
        x,
        y,
        positive,
        gap: None,
    }
}

fn prompt(clicks: &[Click]) -> Prompt {
    Prompt {
        clicks: clicks.to_vec(),
        bbox: None,
    }
}

/// The guarantees for one answer: nothing above the horizon, each superpixel clicked one
/// way wholly that way (below the horizon), and on a superpixel clicked both ways each
/// click's own pixel its click's answer (the superpixel is cut at pixel level).
fn assert_guarantees(ctx: &ClickContext, p: &Prompt, m: &Mask) {
    let sp = ctx.superpixels();
    let horizon = horizon_row(ctx.height());
    for y in 0..horizon {
        assert!(
            m.row(y).iter().all(|&v| v == 0),
            "row {y} above the horizon is painted"
        );
    }
    let mut kinds: std::collections::HashMap<u32, (bool, bool)> = std::collections::HashMap::new();
    let valid = |c: &&Click| c.x >= 0.0 && c.y >= 0.0;
    for c in p.clicks.iter().filter(valid) {
        if let Some(l) = sp.label_at(c.x as u32, c.y as u32) {
            let k = kinds.entry(l).or_default();
            if c.positive {
                k.0 = true;
            } else {
                k.1 = true;
            }
        }
    }
    for (&l, &(pos, neg)) in &kinds {
        let b = sp.bounds(l);
        if b[3] <= horizon {
            continue;
        }
        if pos && neg {
            for c in p.clicks.iter().filter(valid) {
                let (x, y) = (c.x as u32, c.y as u32);
                // The click's own pixel, unless another click of the other kind is as near.
                let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
                let d2 = |k: &Click| (k.x - cx).powi(2) + (k.y - cy).powi(2);
                let rival = p
                    .clicks
                    .iter()
                    .any(|o| o.positive != c.positive && d2(o) <= d2(c));
                if sp.label_at(x, y) == Some(l) && y >= horizon && !rival {
                    assert_eq!(m.get(x, y), c.positive, "split superpixel {l}: click {c:?}");
                }
            }
            continue;
        }
        for y in b[1].max(horizon)..b[3] {
            for x in b[0]..b[2] {
                if sp.label_at(x, y) == Some(l) {
                    assert_eq!(
                        m.get(x, y),
                        pos,
                        "superpixel {l} at ({x}, {y}), clicked {pos}"
                    );
                }
            }
        }
    }
}

fn iou(a: &Mask, b: &Mask) -> f64 {
    crate::scripted_annotator::iou(a, b)
}

/// On a flat road, one click of each kind one above the other: the region holds the
/// positive click's side and ends between them, where the two are equally far on the
/// ground (row 217: the rows 200 and 250 lie 52.5 and 102.5 rows below the principal
/// point at 147.5, and the ground's depth goes as one over that), in a cut straight
/// across the lane (the boundary row barely changes from column to column).
#[test]
fn a_negative_click_cuts_a_flat_road_straight_across_between_the_clicks() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, None, 1);
    let ctx = context(&rgb, w, h);
    let p = prompt(&[click(240.0, 250.0, true), click(240.0, 200.0, false)]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    // The top of the region in each column of the click's lane (one click reaches along
    // the road more than across it: `Weights::lateral`).
    let mut tops = Vec::new();
    for x in (200..290).step_by(10) {
        let top = (0..h).find(|&y| m.get(x, y)).unwrap_or(h);
        tops.push(top);
    }
    let lo = *tops.iter().min().unwrap();
    let hi = *tops.iter().max().unwrap();
    assert!(
        lo >= 211 && hi <= 223,
        "the cut lies between the clicks: rows {lo}..{hi}"
    );
    assert!(
        hi - lo <= 8,
        "the cut is straight across: rows {lo}..{hi} ({tops:?})"
    );
}

/// A lane line bounds the region: a positive click left of it takes tarmac up to the
/// line, not beyond it, and not the green verge.
#[test]
fn a_lane_line_and_a_colour_edge_bound_the_region() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, Some(300), 2);
    let ctx = context(&rgb, w, h);
    let p = prompt(&[click(200.0, 220.0, true)]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let right_of_line = (150..h)
        .map(|y| (310..w).filter(|&x| m.get(x, y)).count())
        .sum::<usize>();
    let verge = (150..h)
        .map(|y| (0..w / 10 - 2).filter(|&x| m.get(x, y)).count())
        .sum::<usize>();
    let taken = (200..260).filter(|&x| m.get(x, 220)).count();
    assert_eq!(taken, 60, "the tarmac around the click is region");
    assert!(
        right_of_line < 200,
        "{right_of_line} pixels beyond the lane line"
    );
    assert!(verge < 100, "{verge} pixels of the verge");
}

/// With no click, the start mask comes back; a click far from it changes only its own
/// neighbourhood.
#[test]
fn the_start_mask_holds_where_no_click_is_near() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, Some(300), 3);
    let ctx = context(&rgb, w, h);
    let mut start = Mask::new(w, h);
    for y in 180..260 {
        start.fill_span(y, 120, 280, true);
    }
    let none = segment(&ctx, &Prompt::default(), Start::first(&start, false), None);
    assert!(iou(&none, &start) > 0.95, "{}", iou(&none, &start));
    let p = prompt(&[click(200.0, 200.0, false)]);
    let m = segment(&ctx, &p, Start::first(&start, false), None);
    assert_guarantees(&ctx, &p, &m);
    assert!(!m.get(200, 200));
    assert!(m.count_foreground() < start.count_foreground());
}

/// The box: nothing outside it, a region inside it even without a click.
#[test]
fn a_box_bounds_the_region() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, None, 4);
    let ctx = context(&rgb, w, h);
    let bbox = PixelRect {
        x0: 100,
        y0: 160,
        x1: 300,
        y1: 260,
    };
    let p = Prompt {
        clicks: vec![],
        bbox: Some(bbox),
    };
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    for y in 0..h {
        for x in 0..w {
            if m.get(x, y) {
                assert!(
                    (100..300).contains(&x) && (160..260).contains(&y),
                    "({x}, {y}) outside the box"
                );
            }
        }
    }
    assert!(m.count_foreground() > 10_000, "{:?}", m);
}

/// Random clicks (some above the horizon, some on one superpixel twice, some outside the
/// image) on random scenes, with and without a start and a prior: the guarantees hold,
/// nothing panics, and the mask has the image's size.
#[test]
fn random_clicks_keep_the_guarantees() {
    let (w, h) = (256, 144);
    let mut rng = Rng::new(7);
    for round in 0..12u64 {
        let rgb = road(
            w,
            h,
            (round % 2 == 0).then_some(60 + 13 * round as u32),
            round,
        );
        let ctx = context(&rgb, w, h);
        let mut start = Mask::new(w, h);
        if round % 3 == 1 {
            for y in 100..140 {
                start.fill_span(y, 50, 200, true);
            }
        }
        let map = ProbabilityMap {
            size: 32,
            values: (0..32 * 32).map(|_| rng.f64() as f32).collect(),
        };
        let prior = (round % 4 == 3).then_some(Prior {
            map: &map,
            weight: DEFAULT_PRIOR_WEIGHT,
        });
        let taken = prior.is_some() && rng.chance(0.5);
        let clicks: Vec<Click> = (0..1 + rng.below(8))
            .map(|_| {
                click(
                    rng.range(-5.0, w as f64 + 5.0) as f32,
                    rng.range(0.0, h as f64 + 5.0) as f32,
                    rng.chance(0.6),
                )
            })
            .collect();
        let p = prompt(&clicks);
        let m = segment(&ctx, &p, Start::first(&start, taken), prior);
        assert_eq!((m.width(), m.height()), (w, h));
        assert!(m.dirty().is_some());
        assert_guarantees(&ctx, &p, &m);
        // A start of the wrong size counts as empty, never a panic.
        let odd = segment(&ctx, &p, Start::first(&Mask::new(3, 3), false), None);
        assert_guarantees(&ctx, &p, &odd);
    }
}

/// Where the pixel cut stops at a lane line it keeps the margin inside it: at row 240 (93
/// rows below the principal point at 147.5) 0.15 m is 9 px, so the 9 columns left of the
/// line at 300 are not region and the tarmac a little further left is. (A line straight
/// down the image is no line on the ground, so the ground boxes are off here.)
#[test]
fn the_region_keeps_a_margin_inside_a_lane_line() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, Some(300), 2);
    let ctx = context(&rgb, w, h);
    let p = prompt(&[click(250.0, 240.0, true)]);
    let cut_only = Weights {
        shape: 0.0,
        ..Weights::default()
    };
    let m = segment_with(
        &ctx,
        &p,
        Start::first(&Mask::new(w, h), false),
        None,
        &cut_only,
    );
    let at = |x| m.get(x, 240);
    assert!(
        (292..300).all(|x| !at(x)),
        "the margin left of the line is region"
    );
    assert!(
        (270..285).all(at),
        "the tarmac left of the margin is not region"
    );
    let flush = segment_with(
        &ctx,
        &p,
        Start::first(&Mask::new(w, h), false),
        None,
        &Weights {
            margin: 0.0,
            ..cut_only
        },
    );
    assert!(
        flush.get(297, 240),
        "without a margin the region reaches the line"
    );
}

/// A road as a front camera sees it: like `road`, with lane lines painted on the ground
/// (in the image they run through the vanishing point, the principal point), each given
/// by the lateral position of its left face (ground metres over camera height), 0.15 m
/// wide, and a dark car standing on the road from row `car.0` to `car.1`.
fn road_in_perspective(w: u32, h: u32, faces: &[f32], car: (u32, u32), seed: u64) -> Vec<u8> {
    let mut rgb = road(w, h, None, seed);
    let (cx, cy) = (
        super::context::principal_col(w),
        super::context::principal_row(h),
    );
    let width = 0.15 / super::context::MOUNT_HEIGHT;
    repaint(&mut rgb, w, h, |x, y| {
        let l = (x as f32 + 0.5 - cx) / (y as f32 + 0.5 - cy);
        let paint = x >= w / 10 && faces.iter().any(|&f| l >= f && l < f + width);
        if y >= car.0 && y < car.1 && (200..290).contains(&x) {
            Some([30, 32, 40])
        } else if paint {
            Some([240, 240, 235])
        } else {
            None
        }
    });
    rgb
}

/// Per row of the region: the row, and its first and last pixel's lateral position (the
/// column's offset from the principal point over the row's depth below it), each row
/// asserted to be one run.
fn row_ends(m: &Mask) -> Vec<(u32, f32, f32)> {
    let (w, h) = (m.width(), m.height());
    let (cx, cy) = (
        super::context::principal_col(w),
        super::context::principal_row(h),
    );
    let mut ends = Vec::new();
    for y in 0..h {
        let row: Vec<u32> = (0..w).filter(|&x| m.get(x, y)).collect();
        let (Some(&a), Some(&b)) = (row.first(), row.last()) else {
            continue;
        };
        assert_eq!(row.len() as u32, b - a + 1, "row {y} is one run");
        let below = y as f32 + 0.5 - cy;
        ends.push((
            y,
            (a as f32 + 0.5 - cx) / below,
            (b as f32 + 0.5 - cx) / below,
        ));
    }
    ends
}

/// The model's proposal taken as the start is reshaped by a click as an empty start is
/// (a box on the ground: each side on one line through the vanishing point); the same
/// mask painted by hand keeps its ragged outline away from the click.
#[test]
fn a_taken_proposal_becomes_a_box_on_the_ground_and_a_painted_mask_does_not() {
    let (w, h) = (480, 270);
    let (left, right) = (-0.7, 0.45);
    let rgb = road_in_perspective(w, h, &[left - 0.1, right], (165, 185), 7);
    let ctx = context(&rgb, w, h);
    // A blob in the lane with a ragged outline, as a model's proposal has.
    let mut start = Mask::new(w, h);
    for y in 205..265u32 {
        let wobble = (y * 7) % 11;
        start.fill_span(y, 200 + wobble, 280 - wobble / 2, true);
    }
    let map = ProbabilityMap {
        size: 8,
        values: vec![0.5; 64],
    };
    let p = prompt(&[click(240.0, 225.0, true), click(330.0, 250.0, false)]);
    // The share of rows whose left end lies within 1.5 px of one line through the
    // vanishing point (the median row's).
    let on_a_line = |m: &Mask| {
        let ends = row_ends(m);
        let cy = super::context::principal_row(h);
        let mut l: Vec<f32> = ends.iter().map(|e| e.1).collect();
        l.sort_by(f32::total_cmp);
        let mid = l[l.len() / 2];
        let near = ends
            .iter()
            .filter(|(y, l0, _)| (l0 - mid).abs() * (*y as f32 + 0.5 - cy) <= 1.5)
            .count();
        near as f32 / ends.len() as f32
    };
    for taken in [true, false] {
        let prior = Prior {
            map: &map,
            weight: DEFAULT_PRIOR_WEIGHT,
        };
        let m = segment(&ctx, &p, Start::first(&start, taken), Some(prior));
        assert_guarantees(&ctx, &p, &m);
        let share = on_a_line(&m);
        if taken {
            assert!(share >= 0.9, "the proposal became a box: {share}");
        } else {
            assert!(share < 0.5, "the painted mask kept its outline: {share}");
        }
    }
}

/// From an empty mask, one click in a lane and one beyond its right line: the region is
/// a box on the ground (one run per row whose ends lie on two lines through the vanishing
/// point), a margin inside both lane lines, stopping short of the car ahead.
#[test]
fn a_click_in_a_lane_gives_a_box_on_the_ground_between_its_lines() {
    let (w, h) = (480, 270);
    let (left, right) = (-0.7, 0.45);
    let car = (165, 185);
    let rgb = road_in_perspective(w, h, &[left - 0.1, right], car, 7);
    let ctx = context(&rgb, w, h);
    let p = prompt(&[click(240.0, 225.0, true), click(330.0, 250.0, false)]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let ends = row_ends(&m);
    let cy = super::context::principal_row(h);
    let (top, bottom) = (ends[0].0, ends[ends.len() - 1].0);
    // Stops short of the car's bottom row (1.5 m there is about 3 rows) ...
    assert!(
        top >= car.1 + 2,
        "the region starts at row {top}, the car ends at {}",
        car.1
    );
    // ... and reaches down to the bottom of the image.
    assert!(bottom >= h - 2, "the region ends at row {bottom}");
    // Each side on one line through the vanishing point: within a pixel on every row.
    for (y, l0, l1) in &ends {
        let below = *y as f32 + 0.5 - cy;
        assert!(
            (l0 - ends[0].1).abs() * below <= 1.5,
            "row {y}: left side off its line"
        );
        assert!(
            (l1 - ends[0].2).abs() * below <= 1.5,
            "row {y}: right side off its line"
        );
    }
    // A margin inside both lines (0.15 m: 0.1 in these units), not much more.
    let margin = 0.15 / super::context::MOUNT_HEIGHT;
    let (l0, l1) = (ends[ends.len() - 1].1, ends[ends.len() - 1].2);
    assert!(
        l1 <= right - 0.5 * margin && l1 >= right - 2.0 * margin,
        "right side at {l1}"
    );
    assert!(
        l0 >= left + 0.5 * margin && l0 <= left + 2.0 * margin,
        "left side at {l0}"
    );
}

/// A lone click behind the car ahead, well up from the image's bottom: the region stops
/// short of the car and its near end mirrors that far end about the click's row (the
/// click sits in the middle of what is meant); without the mirror it runs on towards us.
#[test]
fn a_lone_click_behind_a_car_ends_as_far_below_it_as_the_far_end_is_above() {
    let (w, h) = (480, 270);
    let car = (165, 185);
    let rgb = road_in_perspective(w, h, &[-0.8, 0.45], car, 7);
    let ctx = context(&rgb, w, h);
    let y = 205.0;
    let p = prompt(&[click(240.0, y, true)]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let ends = row_ends(&m);
    let (top, bottom) = (ends[0].0, ends[ends.len() - 1].0);
    assert!(top > car.1, "the region starts at row {top}, below the car");
    let mirrored = 2 * y as u32 - top;
    assert!(
        bottom.abs_diff(mirrored) <= 2,
        "the region ends at row {bottom}, the mirror of row {top} is {mirrored}"
    );
    let off = Weights {
        mirror: false,
        ..Weights::default()
    };
    let m = segment_with(&ctx, &p, Start::first(&Mask::new(w, h), false), None, &off);
    let last = (0..h).rev().find(|&r| m.row(r).contains(&1)).unwrap_or(0);
    assert!(
        last >= mirrored + 10,
        "without the mirror it ends at row {last}"
    );
}

/// A region narrower than a superpixel: clicks of both kinds on one superpixel each keep
/// their own pixel (the superpixel is cut at pixel level), and so do both again when
/// the order is swapped.
#[test]
fn clicks_of_both_kinds_on_one_superpixel_split_it() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, None, 6);
    let ctx = context(&rgb, w, h);
    let sp = ctx.superpixels();
    let (x, y) = (240u32, 200u32);
    let l = sp.label_at(x, y).unwrap();
    // Another pixel of the same superpixel, a few pixels away.
    let (ox, oy) = (0..6u32)
        .flat_map(|dy| (0..6u32).map(move |dx| (x + dx, y + dy)))
        .filter(|&(a, b)| (a, b) != (x, y) && sp.label_at(a, b) == Some(l))
        .max_by_key(|&(a, b)| (a - x) + (b - y))
        .unwrap();
    for swap in [false, true] {
        let mut clicks = vec![
            click(x as f32 + 0.5, y as f32 + 0.5, true),
            click(ox as f32 + 0.5, oy as f32 + 0.5, false),
        ];
        if swap {
            clicks.reverse();
        }
        let p = prompt(&clicks);
        let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
        assert!(m.get(x, y), "the positive click's pixel (swap {swap})");
        assert!(!m.get(ox, oy), "the negative click's pixel (swap {swap})");
        assert_guarantees(&ctx, &p, &m);
    }
}

/// A positive click just beyond a lane line, in the strip beside the lane: the box that
/// holds both clicks keeps its side where the fit put it rather than moving in to the
/// line the click lies past, so the answer is still a box on the ground (a straight
/// side through the vanishing point), not the cut's ragged outline.
#[test]
fn a_side_does_not_move_to_a_line_past_a_positive_click() {
    let (w, h) = (480, 270);
    let (left, right, outer) = (-0.7, 0.45, 0.95);
    let rgb = road_in_perspective(w, h, &[left - 0.1, right, outer], (0, 0), 7);
    let ctx = context(&rgb, w, h);
    let (cx, cy) = (
        super::context::principal_col(w),
        super::context::principal_row(h),
    );
    let y = 225.0;
    let beyond = cx + (right + 0.2) * (y + 0.5 - cy);
    let outside = cx + (outer + 0.4) * (250.5 - cy);
    let p = prompt(&[
        click(240.0, y, true),
        click(outside, 250.0, false),
        click(beyond, y, true),
    ]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    assert!(m.get(beyond as u32, y as u32));
    // (No line bounds the left, so only the right side is read.)
    let ends = row_ends(&m);
    // (Read against the bottom row, where a pixel is the least lateral distance.)
    let line = ends[ends.len() - 1].2;
    for (y, _, l1) in &ends {
        let below = *y as f32 + 0.5 - cy;
        assert!(
            (l1 - line).abs() * below <= 1.5,
            "row {y}: right side off its line"
        );
    }
}

/// A turn's stretch along a side road that crosses our view: tarmac from row `far` to row
/// `near` (the kerb, sidewalk below it), a white centre line two rows tall at `centre`,
/// and the same tarmac beyond it up to `far`. Clicks in the near half, spread along the
/// side road: the region runs between the kerb and the centre line, a margin inside
/// each (the stretch is a box whose sides are rows), not over the line into the far
/// half nor onto the sidewalk.
#[test]
fn a_stretch_along_a_side_road_runs_between_its_kerb_and_its_centre_line() {
    let (w, h) = (480, 270);
    let (far, centre, near) = (190u32, 205u32, 226u32);
    let mut rgb = road(w, h, None, 8);
    repaint(&mut rgb, w, h, |x, y| {
        if y < far {
            Some([60, 140, 50])
        } else if y >= near {
            Some([175, 172, 165])
        } else if (centre..centre + 2).contains(&y) {
            Some([240, 240, 235])
        } else if x < w / 10 {
            Some([110, 110, 112])
        } else {
            None
        }
    });
    let ctx = context(&rgb, w, h);
    let y = 0.5 * (centre + 2 + near) as f32;
    let p = prompt(&[
        click(60.0, y, true),
        click(240.0, y, true),
        click(420.0, y, true),
    ]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let rows: Vec<u32> = (0..h)
        .filter(|&r| m.row(r).iter().any(|&v| v != 0))
        .collect();
    let (top, bottom) = (rows[0], rows[rows.len() - 1]);
    assert!(
        (centre + 2..=centre + 4).contains(&top),
        "the region starts at row {top}; the centre line ends at row {}",
        centre + 1
    );
    assert!(
        (near - 3..near).contains(&bottom),
        "the region ends at row {bottom}; the kerb is at row {near}"
    );
    // Along the side road: most of every row between, not a blob around the clicks.
    for r in top + 1..bottom - 1 {
        let n = m.row(r).iter().filter(|&&v| v != 0).count();
        assert!(n as u32 >= w * 8 / 10, "row {r} holds {n} pixels");
    }
}

/// A click "not region" in the middle of a stretch the answer ran too far: the region
/// ends short of the click by `gap_share` of how far that answer ran past it (the click's
/// gap), not where both clicks are equally far on the ground.
#[test]
fn a_correction_ends_the_region_short_of_it_by_its_gap() {
    let (w, h) = (480, 270);
    let (left, right) = (-0.7, 0.45);
    let rgb = road_in_perspective(w, h, &[left - 0.1, right], (0, 0), 7);
    let ctx = context(&rgb, w, h);
    let top = |gap: Option<[f32; 2]>| {
        let not = Click {
            gap,
            ..click(240.0, 200.5, false)
        };
        let p = prompt(&[click(240.0, 250.0, true), not]);
        let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
        assert_guarantees(&ctx, &p, &m);
        row_ends(&m)[0].0
    };
    // The answer corrected ended 40 rows above the click (row 160): the click says the
    // rows from there to about row 240 are not region, and the region now starts
    // 0.6 x 40 = 24 rows below the click.
    let with_gap = top(Some([0.0, -40.0]));
    assert!(
        (224..=227).contains(&with_gap),
        "the region starts at row {with_gap}"
    );
    // Without the gap it starts where both clicks are equally far on the ground, about
    // row 217.
    let without = top(None);
    assert!(without <= 219, "the region starts at row {without}");
}

/// A right turn whose side road runs behind the corner's building: our lane between its
/// lines, the side road's tarmac out to the building's face and a brown facade from
/// there to the image's edge, its windows in rows. Two clicks in our lane and two on the
/// side road, one on its tarmac and one on the facade near the image's edge: the region
/// is the lead-in and a stretch `stretch_depth` deep around the side road clicks' rows,
/// running on over the facade to the edge (the road goes on behind it); without the
/// stretch the facade gets a blot around the click. With the far click halfway out
/// instead, a turn from our lane still runs to the edge, and a click "not region" past
/// it ends it there. From the model's proposal of our lane, taken, one click at the edge
/// is the stretch (not from the same lane painted), and the next click, on the lead-in,
/// keeps it.
#[test]
fn a_side_road_stretch_runs_on_behind_the_corner_building() {
    let (w, h) = (960, 540);
    let (left, right) = (-1.0, 1.2);
    let mut rgb = road_in_perspective(w, h, &[left - 0.1, right], (0, 0), 11);
    let (cx, cy) = (
        super::context::principal_col(w),
        super::context::principal_row(h),
    );
    let focal = super::context::focal_px(w) * super::context::MOUNT_HEIGHT;
    let row = |z: f32| focal / z + cy;
    // The side road from 14 to 22 m ahead; the corner building's wall 3 camera heights
    // to our right, up to the side road's near edge (in view from there out to the
    // image's edge), the sidewalk in front of it.
    let (near_z, far_z) = (14.0, 22.0);
    let face = (cx + 3.0 * (row(near_z) - cy)) as u32;
    repaint(&mut rgb, w, h, |x, y| {
        let l = (x as f32 + 0.5 - cx) / (y as f32 + 0.5 - cy);
        let on_side_road = (row(far_z)..row(near_z)).contains(&(y as f32));
        let window = (x / 24) % 2 == 0 && (y / 18) % 2 == 0;
        let wall = x >= face && l >= 3.0;
        if wall && window {
            Some([60, 70, 90])
        } else if wall {
            Some([150, 110, 80])
        } else if l > right + 0.1 && !on_side_road {
            Some([175, 172, 165])
        } else {
            None
        }
    });
    let ctx = context(&rgb, w, h);
    let lane = |z: f32| (cx + 0.1 * (row(z) - cy), row(z));
    let (x1, y1) = lane(8.0);
    let (x2, y2) = lane(11.0);
    let side_y = row(16.0);
    let clicks_to = |far_x: f32| {
        vec![
            click(x1, y1, true),
            click(x2, y2, true),
            click(cx + 1.8 * (side_y - cy), side_y, true),
            click(far_x, side_y, true),
        ]
    };
    let depth = Weights::default().stretch_depth;
    let (top, bottom) = (row(16.0 + 0.5 * depth), row(16.0 - 0.5 * depth));
    let p = prompt(&clicks_to(w as f32 - 4.0));
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    // On the side road clicks' row, from our lane out to the edge, over the facade.
    let lane_left = (cx + left * (side_y - cy)) as u32 + 4;
    let y = side_y as u32;
    let held_on = |m: &Mask, xs: std::ops::Range<u32>| xs.filter(|&x| m.get(x, y)).count();
    let across = held_on(&m, lane_left..w);
    assert!(
        across as u32 >= (w - lane_left) * 95 / 100,
        "row {y}: {across} of {} pixels out to the edge",
        w - lane_left
    );
    // Over the facade, away from the clicked superpixels (whole in the region), only the
    // stretch's rows (a row either side for rounding).
    let column = w - 60;
    let rows: Vec<u32> = (0..h).filter(|&y| m.get(column, y)).collect();
    assert!(
        !rows.is_empty()
            && rows[0] as f32 >= top - 1.5
            && rows[rows.len() - 1] as f32 <= bottom + 1.5,
        "column {column} holds rows {rows:?}; the stretch is rows {top:.1} to {bottom:.1}"
    );
    // Without the stretch, a blot around each click on the facade.
    let off = Weights {
        stretch_depth: 0.0,
        ..Weights::default()
    };
    let blots = segment_with(&ctx, &p, Start::first(&Mask::new(w, h), false), None, &off);
    let without = held_on(&blots, lane_left..w);
    assert!(
        without < across * 8 / 10,
        "without the stretch the row holds {without} pixels"
    );
    // The far click halfway out on the facade: a turn from our lane still runs on to the
    // edge (a side road that far up runs out of view)...
    let halfway = (face + w) / 2;
    let p = prompt(&clicks_to(halfway as f32));
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let on = held_on(&m, face..w);
    assert!(
        on as u32 >= (w - face) * 95 / 100,
        "the stretch holds {on} of the {} pixels out to the edge",
        w - face
    );
    // ... until a click "not region" past the far click ends it there.
    let end = halfway + 60;
    let mut clicks = clicks_to(halfway as f32);
    clicks.push(click(end as f32, side_y, false));
    let p = prompt(&clicks);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    assert!(
        held_on(&m, face..halfway) as u32 >= (halfway - face) * 95 / 100,
        "the stretch runs out to its far click"
    );
    let past = held_on(&m, end..w);
    assert!(past == 0, "{past} pixels past the click \"not region\"");
    // The model's proposal, taken, holds our lane up to the side road: one click at the
    // image's edge on the side road's row is the stretch; on a painted lane it is a blot.
    let mut lane_mask = Mask::new(w, h);
    for y in row(15.0).ceil() as u32..h {
        let below = y as f32 + 0.5 - cy;
        let (a, b) = (cx + (left + 0.1) * below, cx + (right - 0.1) * below);
        lane_mask.fill_span(y, a.max(0.0) as u32, (b as u32).min(w), true);
    }
    let map = ProbabilityMap {
        size: 8,
        values: vec![0.5; 64],
    };
    let p = prompt(&[click(w as f32 - 4.0, side_y, true)]);
    for taken in [true, false] {
        let prior = Prior {
            map: &map,
            weight: DEFAULT_PRIOR_WEIGHT,
        };
        let m = segment(&ctx, &p, Start::first(&lane_mask, taken), Some(prior));
        assert_guarantees(&ctx, &p, &m);
        let held = held_on(&m, lane_left..w);
        if taken {
            assert!(
                held as u32 >= (w - lane_left) * 95 / 100,
                "from the proposal the row holds {held} pixels"
            );
            // The next click, on the lead-in the answer holds, keeps the stretch: the
            // answer's own lead-in is the box fitted to it alone. Before, with every click
            // inside the answer, the stretch fell back to a blot.
            let next = prompt(&[p.clicks[0], click(x2, y2, true)]);
            let start = Start::first(&lane_mask, true).next(&m);
            let again = segment(&ctx, &next, start, Some(prior));
            assert_guarantees(&ctx, &next, &again);
            let kept = held_on(&again, lane_left..w);
            assert!(
                kept as u32 >= (w - lane_left) * 95 / 100,
                "after a click on the lead-in the row holds {kept} pixels"
            );
        } else {
            assert!(
                held < across * 8 / 10,
                "the painted lane's row holds {held}"
            );
        }
    }
}

/// A "not region" click on a piece of the taken proposal that no "region" click is in
/// drops that piece whole, and the map that proposed it no longer pulls it back; the
/// proposal's other piece stands. On the same mask painted by hand the click mends part of
/// the piece, and a "region" click in the piece keeps it. Once all the proposal is
/// rejected the map's prior is off: a click then gives what it gives from empty.
#[test]
fn a_negative_click_rejects_the_piece_of_the_proposal_it_lands_on() {
    let (w, h) = (480, 270);
    let rgb = road(w, h, None, 11);
    let ctx = context(&rgb, w, h);
    let (near, far) = ((150..300u32, 215..265u32), (300..380u32, 150..172u32));
    let mut start = Mask::new(w, h);
    for (xs, ys) in [&near, &far] {
        for y in ys.clone() {
            start.fill_span(y, xs.start, xs.end, true);
        }
    }
    let share = |m: &Mask, (xs, ys): &(std::ops::Range<u32>, std::ops::Range<u32>)| {
        let on = ys
            .clone()
            .map(|y| xs.clone().filter(|&x| m.get(x, y)).count())
            .sum::<usize>();
        on as f32 / (xs.len() * ys.len()) as f32
    };
    // A confident map over the whole image: it said region on both pieces.
    let map = ProbabilityMap {
        size: 8,
        values: vec![0.95; 64],
    };
    let no = click(225.0, 240.0, false);
    for taken in [true, false] {
        let prior = Prior {
            map: &map,
            weight: DEFAULT_PRIOR_WEIGHT,
        };
        let p = prompt(&[no]);
        let m = segment(&ctx, &p, Start::first(&start, taken), Some(prior));
        assert_guarantees(&ctx, &p, &m);
        let (left, other) = (share(&m, &near), share(&m, &far));
        if taken {
            assert!(left <= 0.01, "the rejected piece is gone: {left}");
            assert!(other >= 0.9, "the other piece stands: {other}");
        } else {
            assert!(
                left >= 0.15,
                "a painted piece is mended, not dropped: {left}"
            );
        }
        let with_yes = prompt(&[no, click(160.0, 225.0, true)]);
        let m = segment(&ctx, &with_yes, Start::first(&start, taken), Some(prior));
        assert_guarantees(&ctx, &with_yes, &m);
        let kept = share(&m, &near);
        assert!(
            kept >= 0.1,
            "a piece with a region click is not rejected: {kept}"
        );
    }
    // A photo: the map near 0 all over the road and its one proposed piece on the wrong
    // stretch. Once that piece is rejected the map says nothing, and a click elsewhere
    // gives what it gives from an empty mask.
    let mut wrong = Mask::new(w, h);
    for y in near.1.clone() {
        wrong.fill_span(y, near.0.start, near.0.end, true);
    }
    let photo_map = ProbabilityMap {
        size: 8,
        values: vec![0.02; 64],
    };
    let prior = Prior {
        map: &photo_map,
        weight: DEFAULT_PRIOR_WEIGHT,
    };
    let p = prompt(&[no, click(340.0, 180.0, true)]);
    let m = segment(&ctx, &p, Start::first(&wrong, true), Some(prior));
    let from_empty = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert!(m.count_foreground() > 0);
    assert_eq!(
        m.count_foreground(),
        from_empty.count_foreground(),
        "after the rejection the click's region is as from an empty mask"
    );
}

/// Our lane between a solid line on its left and a dashed one on its right, whose dashes
/// cover a fifth of the rows (near us a box's rows often hold one dash), the next lane
/// beyond: one click in our lane gives a region whose right side follows the dashed line
/// in the rows between its dashes too, not the next lane's far line.
#[test]
fn a_side_follows_a_dashed_lane_line() {
    let (w, h) = (960, 540);
    let (left, dashed, next) = (-0.9, 0.5, 1.9);
    let mut rgb = road_in_perspective(w, h, &[left, next], (0, 0), 13);
    let (cx, cy) = (
        super::context::principal_col(w),
        super::context::principal_row(h),
    );
    let width = 0.15 / super::context::MOUNT_HEIGHT;
    let dash = |y: u32| (y / 12).is_multiple_of(5);
    repaint(&mut rgb, w, h, |x, y| {
        let l = (x as f32 + 0.5 - cx) / (y as f32 + 0.5 - cy);
        (dash(y) && l >= dashed && l < dashed + width).then_some([240, 240, 235])
    });
    let ctx = context(&rgb, w, h);
    let y = 0.8 * h as f32;
    let x = cx + 0.5 * (left + dashed) * (y - cy);
    let p = prompt(&[click(x, y, true)]);
    let m = segment(&ctx, &p, Start::first(&Mask::new(w, h), false), None);
    assert_guarantees(&ctx, &p, &m);
    let gaps: Vec<(u32, f32, f32)> = row_ends(&m)
        .into_iter()
        .filter(|&(r, _, _)| !dash(r) && r as f32 > cy + 20.0)
        .collect();
    assert!(gaps.len() >= 20, "{} rows between dashes", gaps.len());
    let over = gaps.iter().filter(|&&(_, _, r)| r > dashed + 0.05).count();
    assert!(
        over * 10 <= gaps.len(),
        "{over} of {} rows between the dashes run past the dashed line: {:?}",
        gaps.len(),
        gaps.iter().map(|g| g.2).collect::<Vec<_>>()
    );
}
