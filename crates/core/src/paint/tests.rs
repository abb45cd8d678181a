use super::brush::{dab, segment};
use super::fill::{FillError, fill_hole, fill_similar_colour};
use super::lasso::fill_polygon;
use super::undo::{History, StrokeRecorder};
use crate::mask::Mask;

#[test]
fn a_dab_covers_the_disc_and_marks_its_rect_dirty() {
    let mut m = Mask::new(100, 100);
    let mut rec = StrokeRecorder::default();
    dab(&mut m, &mut rec, 50.0, 50.0, 20.0, true);
    let n = m.count_foreground() as f64;
    let area = std::f64::consts::PI * 400.0;
    assert!((n - area).abs() / area < 0.03, "{n} vs {area}");
    assert!(m.get(50, 50) && m.get(69, 50) && !m.get(71, 50) && !m.get(50, 71));
    let d = m.take_dirty().unwrap();
    assert!(
        d.x0 >= 29 && d.x1 <= 71 && d.y0 >= 29 && d.y1 <= 71,
        "{d:?}"
    );
}

#[test]
fn dabs_off_the_edge_do_not_panic() {
    let mut m = Mask::new(10, 10);
    let mut rec = StrokeRecorder::default();
    dab(&mut m, &mut rec, -5.0, 3.0, 6.0, true);
    dab(&mut m, &mut rec, 1e9, -1e9, 4.0, true);
    dab(&mut m, &mut rec, 9.9, 9.9, 3.0, true);
    assert!(m.get(0, 3) && m.get(9, 9));
}

#[test]
fn a_fast_stroke_leaves_no_gap() {
    let mut m = Mask::new(200, 50);
    let mut rec = StrokeRecorder::default();
    segment(&mut m, &mut rec, (5.0, 25.0), (195.0, 25.0), 3.0, true);
    assert!(
        (5..=195).all(|x| m.get(x, 25)),
        "every pixel along the line is painted"
    );
}

#[test]
fn undo_and_redo_restore_a_stroke_exactly() {
    let mut m = Mask::new(300, 200);
    m.fill_span(10, 0, 300, true);
    let original = m.clone();
    let mut history = History::new(64 << 20);
    let mut rec = StrokeRecorder::default();
    segment(&mut m, &mut rec, (20.0, 20.0), (250.0, 150.0), 15.0, true);
    segment(&mut m, &mut rec, (250.0, 150.0), (40.0, 180.0), 8.0, false);
    let painted = m.clone();
    let patch = rec.finish(&m);
    assert!(
        patch.bytes() < 300 * 200 * 2,
        "a patch holds touched tiles only"
    );
    history.push(patch);
    assert!(history.undo(&mut m));
    assert_eq!(m.as_bytes(), original.as_bytes());
    assert!(history.redo(&mut m));
    assert_eq!(m.as_bytes(), painted.as_bytes());
    assert!(!history.redo(&mut m));
}

#[test]
fn history_drops_the_oldest_strokes_past_its_memory_budget() {
    let mut m = Mask::new(256, 256);
    let mut history = History::new(40_000);
    for i in 0..10 {
        let mut rec = StrokeRecorder::default();
        dab(
            &mut m,
            &mut rec,
            20.0 + i as f32 * 20.0,
            128.0,
            30.0,
            i % 2 == 0,
        );
        history.push(rec.finish(&m));
    }
    assert!(history.bytes() <= 40_000 || history.len() == 1);
    assert!(history.len() < 10);
}

#[test]
fn fill_hole_fills_an_enclosed_hole_and_refuses_the_outside() {
    let mut m = Mask::new(50, 50);
    let mut rec = StrokeRecorder::default();
    // A ring: a filled square with a hole.
    for y in 10..40 {
        m.fill_span(y, 10, 40, true);
    }
    for y in 20..30 {
        m.fill_span(y, 20, 30, false);
    }
    let before = m.count_foreground();
    assert_eq!(
        fill_hole(&mut m, &mut rec, 2, 2),
        Err(FillError::NotEnclosed { x: 2, y: 2 })
    );
    assert_eq!(
        m.count_foreground(),
        before,
        "a refused fill changes nothing"
    );
    assert!(matches!(
        fill_hole(&mut m, &mut rec, 15, 15),
        Err(FillError::AlreadyFilled { .. })
    ));
    fill_hole(&mut m, &mut rec, 25, 25).unwrap();
    assert_eq!(m.count_foreground(), 30 * 30);
    assert!(matches!(
        fill_hole(&mut m, &mut rec, 60, 1),
        Err(FillError::Outside { .. })
    ));
}

#[test]
fn colour_fill_takes_the_similar_region_only() {
    let (w, h) = (40u32, 20u32);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 3) as usize;
            // Grey road on the left (with a little noise), green verge on the right.
            let v = if x < 25 {
                [100 + (x % 3) as u8, 100, 100]
            } else {
                [30, 160, 40]
            };
            rgb[i..i + 3].copy_from_slice(&v);
        }
    }
    let mut m = Mask::new(w, h);
    let mut rec = StrokeRecorder::default();
    fill_similar_colour(&mut m, &mut rec, &rgb, 3, 3, 5, 0, true).unwrap();
    assert_eq!(m.count_foreground(), 25 * 20);
    // With a horizon at row 10 nothing above it is taken, and a click up there is refused.
    let mut low = Mask::new(w, h);
    fill_similar_colour(
        &mut low,
        &mut StrokeRecorder::default(),
        &rgb,
        3,
        12,
        5,
        10,
        true,
    )
    .unwrap();
    assert!(low.count_foreground() > 0);
    assert!((0..10).all(|y| (0..w).all(|x| !low.get(x, y))));
    assert!(matches!(
        fill_similar_colour(
            &mut low,
            &mut StrokeRecorder::default(),
            &rgb,
            3,
            3,
            5,
            10,
            true
        ),
        Err(FillError::AboveHorizon { .. })
    ));
    let mut strict = Mask::new(w, h);
    fill_similar_colour(
        &mut strict,
        &mut StrokeRecorder::default(),
        &rgb,
        3,
        3,
        0,
        0,
        true,
    )
    .unwrap();
    assert!(
        strict.count_foreground() < 25 * 20,
        "tolerance 0 keeps only the exact colour"
    );
}

#[test]
fn polygon_fill_matches_pixel_centres() {
    let mut m = Mask::new(20, 20);
    let mut rec = StrokeRecorder::default();
    fill_polygon(
        &mut m,
        &mut rec,
        &[(2.0, 3.0), (12.0, 3.0), (12.0, 8.0), (2.0, 8.0)],
        true,
    )
    .unwrap();
    assert_eq!(m.count_foreground(), 10 * 5);
    assert!(m.get(2, 3) && m.get(11, 7) && !m.get(12, 7) && !m.get(2, 8));
    // A triangle: half the square, within rounding of the diagonal.
    let mut t = Mask::new(20, 20);
    fill_polygon(
        &mut t,
        &mut rec,
        &[(0.0, 0.0), (20.0, 0.0), (0.0, 20.0)],
        true,
    )
    .unwrap();
    let n = t.count_foreground();
    assert!((190..=210).contains(&n), "{n}");
    assert!(fill_polygon(&mut t, &mut rec, &[(1.0, 1.0), (5.0, 5.0)], true).is_none());
    // Vertices far outside the image are clipped, not a panic.
    let mut c = Mask::new(10, 10);
    fill_polygon(
        &mut c,
        &mut rec,
        &[
            (-100.0, -100.0),
            (100.0, -100.0),
            (100.0, 100.0),
            (-100.0, 100.0),
        ],
        true,
    );
    assert_eq!(c.count_foreground(), 100);
}

#[test]
fn a_hole_fill_undoes_exactly_and_a_refused_one_leaves_no_marks() {
    let mut m = Mask::new(70, 40);
    for y in 5..35 {
        m.fill_span(y, 5, 60, true);
    }
    for y in 10..30 {
        m.fill_span(y, 10, 50, false);
    }
    let before = m.clone();
    let mut rec = StrokeRecorder::default();
    assert!(fill_hole(&mut m, &mut rec, 1, 1).is_err());
    assert_eq!(
        m.as_bytes(),
        before.as_bytes(),
        "no pending marks left behind"
    );
    fill_hole(&mut m, &mut rec, 20, 20).unwrap();
    assert!(m.as_bytes().iter().all(|&b| b <= 1));
    let mut history = History::new(1 << 20);
    history.push(rec.finish(&m));
    history.undo(&mut m);
    assert_eq!(m.as_bytes(), before.as_bytes());
}
