//! The click tool and the lasso's editable polygon, driven through egui_kittest on the
//! real app and the real engine: a click gives a region, Ctrl+Z takes one click back,
//! clicking a point removes it, a dragged box keeps the region inside it; a closed
//! polygon's vertex is dragged, inserted and deleted, each edit filling it again.

use egui::{Event, Key, Modifiers, PointerButton, Pos2, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use regseg_app::RegsegApp;
use regseg_app::annotate::tools::Tool;
use regseg_core::click_region::{Click, Prompt};
use regseg_core::horizon::horizon_row;
use regseg_core::mask::Mask;
use regseg_core::paint::lasso;
use regseg_core::paint::undo::StrokeRecorder;
use regseg_core::project::{Project, Role};

use crate::common::app::{make_project, open_app, sample, shows, step_until};
use crate::common::write_tiny_model;

const W: u32 = 160;
const H: u32 = 90;
/// The dark road: a band across the lower image, between light pavements.
const ROAD: (u32, u32) = (40, 120);

fn road_scene() -> image::RgbImage {
    image::RgbImage::from_fn(W, H, |x, y| {
        if y >= 50 && (ROAD.0..ROAD.1).contains(&x) {
            image::Rgb([55, 58, 60])
        } else if y >= 50 {
            image::Rgb([205, 195, 180])
        } else {
            image::Rgb([140, 170, 210])
        }
    })
}

fn project(dir: &std::path::Path) -> Project {
    make_project(
        dir,
        &[("ann", &[Role::Annotator])],
        vec![(
            sample("s0", "img_val_0.png", "park on the road ahead"),
            road_scene(),
        )],
    )
}

/// The app with the canvas up and the tool in hand.
fn app_with(dir: &std::path::Path, key: Key, tool: Tool) -> Harness<'static, RegsegApp> {
    let mut harness = open_app(project(dir), "ann");
    step_until(&mut harness, "image 160 x 90");
    harness.step();
    harness.key_press(key);
    harness.step();
    assert_eq!(harness.state().tools().tool, tool);
    harness
}

/// Steps until the click tool has answered everything asked of it.
fn settle(harness: &mut Harness<'_, RegsegApp>) {
    for _ in 0..1000 {
        harness.step();
        if harness.state().click_idle() {
            harness.step();
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the click tool never became idle");
}

fn screen(harness: &Harness<'_, RegsegApp>, x: f32, y: f32) -> Pos2 {
    harness
        .state()
        .canvas_transform()
        .unwrap()
        .to_screen(pos2(x, y))
}

/// A click with `button` on image point (x, y), past the double-click window after it.
fn click(harness: &mut Harness<'_, RegsegApp>, x: f32, y: f32, button: PointerButton) {
    click_with(harness, x, y, button, Modifiers::NONE);
}

/// A click with `modifiers` held over the frames around it.
fn click_with(
    harness: &mut Harness<'_, RegsegApp>,
    x: f32,
    y: f32,
    button: PointerButton,
    modifiers: Modifiers,
) {
    let at = screen(harness, x, y);
    harness.event(Event::ModifiersChanged(modifiers));
    harness.hover_at(at);
    harness.step();
    for pressed in [true, false] {
        harness.event(Event::PointerButton {
            pos: at,
            button,
            pressed,
            modifiers,
        });
        harness.step();
    }
    harness.event(Event::ModifiersChanged(Modifiers::NONE));
    std::thread::sleep(std::time::Duration::from_millis(320));
    harness.step();
}

/// A primary drag from image point `from` to `to`, in a few pointer steps.
fn drag(harness: &mut Harness<'_, RegsegApp>, from: (f32, f32), to: (f32, f32)) {
    let (a, b) = (screen(harness, from.0, from.1), screen(harness, to.0, to.1));
    harness.hover_at(a);
    harness.step();
    harness.drag_at(a);
    harness.step();
    for i in 1..=4 {
        harness.hover_at(a + (b - a) * (i as f32 / 4.0));
        harness.step();
    }
    harness.drop_at(b);
    harness.step();
    harness.step();
}

fn mask(harness: &Harness<'_, RegsegApp>) -> Mask {
    harness.state().current_mask().unwrap().clone()
}

fn points(harness: &Harness<'_, RegsegApp>) -> usize {
    harness.state().click_prompt().map_or(0, |p| p.clicks.len())
}

fn undo(harness: &mut Harness<'_, RegsegApp>) {
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    harness.step();
}

#[test]
fn a_click_gives_a_region_ctrl_z_takes_one_click_back_and_clicking_a_point_removes_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = app_with(dir.path(), Key::C, Tool::Click);
    settle(&mut harness);
    // No model proposal for this sample: its weight cannot be set, and says why.
    assert!(
        harness
            .get_by_role_and_label(egui::accesskit::Role::Slider, "Model prior weight")
            .accesskit_node()
            .is_disabled()
    );

    click(&mut harness, 80.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    let one = mask(&harness);
    assert!(one.get(80, 70), "the clicked pixel is region");
    assert!(one.count_foreground() > 100, "a region, not a dot");
    let horizon = horizon_row(H);
    assert!(
        (0..horizon).all(|y| (0..W).all(|x| !one.get(x, y))),
        "nothing above the horizon"
    );
    assert_eq!(points(&harness), 1);

    // A "not region" click (right button) on the pavement: a second point, a second step.
    click(&mut harness, 140.0, 70.0, PointerButton::Secondary);
    settle(&mut harness);
    assert_eq!(points(&harness), 2);
    assert!(!harness.state().click_prompt().unwrap().clicks[1].positive);
    assert!(!mask(&harness).get(140, 70));
    let two = mask(&harness);

    // Ctrl+Z takes back that click alone: its point goes, the mask is the first click's.
    undo(&mut harness);
    assert_eq!(points(&harness), 1);
    assert_eq!(mask(&harness).as_bytes(), one.as_bytes());
    harness.key_press_modifiers(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);
    harness.step();
    assert_eq!(points(&harness), 2);
    assert_eq!(mask(&harness).as_bytes(), two.as_bytes());

    // Clicking the red point removes it: the region is the first click's again, and that
    // removal is one more undo step.
    click(&mut harness, 140.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    assert_eq!(points(&harness), 1);
    assert!(harness.state().click_prompt().unwrap().clicks[0].positive);
    assert_eq!(mask(&harness).as_bytes(), one.as_bytes());
    undo(&mut harness);
    assert_eq!(points(&harness), 2);

    // Removing the last point gives back the mask from before the first click.
    undo(&mut harness);
    click(&mut harness, 80.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    assert_eq!(points(&harness), 0);
    assert_eq!(mask(&harness).count_foreground(), 0);
}

#[test]
fn a_dragged_box_gives_a_region_inside_the_box_only() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = app_with(dir.path(), Key::C, Tool::Click);
    settle(&mut harness);
    // Around the road, as one draws a box around what one wants.
    let (x0, y0, x1, y1) = (36.0, 46.0, 124.0, 89.0);
    drag(&mut harness, (x0, y0), (x1, y1));
    settle(&mut harness);
    let prompt = harness
        .state()
        .click_prompt()
        .expect("a box prompt")
        .clone();
    let bbox = prompt.bbox.expect("the drag is a box");
    assert!(prompt.clicks.is_empty(), "a drag adds no point");
    assert!((bbox.x0 as f32 - x0).abs() <= 1.0 && (bbox.y1 as f32 - y1).abs() <= 1.0);
    let m = mask(&harness);
    assert!(m.count_foreground() > 0, "the box gives a region");
    for y in 0..H {
        for x in 0..W {
            if m.get(x, y) {
                assert!(
                    (bbox.x0..bbox.x1).contains(&x) && (bbox.y0..bbox.y1).contains(&y),
                    "({x}, {y}) is outside the box {bbox:?}"
                );
            }
        }
    }
    // Shift+click says "not region" inside the box: that pixel leaves the region.
    let (nx, ny) = (80.0, 80.0);
    click_with(
        &mut harness,
        nx,
        ny,
        PointerButton::Primary,
        Modifiers::SHIFT,
    );
    settle(&mut harness);
    let prompt = harness.state().click_prompt().unwrap().clone();
    assert_eq!(prompt.clicks.len(), 1);
    assert!(!prompt.clicks[0].positive, "Shift+click is not region");
    assert_eq!(prompt.bbox, Some(bbox), "the box stays");
    assert!(!mask(&harness).get(nx as u32, ny as u32));

    // One undo step each takes the point, then the box, back.
    undo(&mut harness);
    assert_eq!(mask(&harness).as_bytes(), m.as_bytes());
    undo(&mut harness);
    assert!(harness.state().click_prompt().is_none());
    assert_eq!(mask(&harness).count_foreground(), 0);
}

#[test]
fn with_a_model_proposal_the_click_weighs_in_its_map_at_the_weight_shown() {
    use regseg_core::click_region::{self, ClickContext, DEFAULT_PRIOR_WEIGHT, Prior, Start};
    use regseg_core::proposal_cache::{ProbabilityMap, ProposalCache};
    use regseg_core::superpixels::{self, SlicParams};

    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let words = ["park", "on", "the", "road", "ahead"];
    let digest = write_tiny_model(&root.join("models/preannotate.model"), &words, 5);
    // The proposal is in the cache already: the model says "the right pavement".
    let cache_dir = dir.path().join("proposals");
    let bytes = std::fs::read(dir.path().join("images/img_val_0.png")).unwrap();
    let size = 64;
    let map = ProbabilityMap {
        size,
        values: (0..size * size)
            .map(|i| if i % size >= size * 3 / 4 { 0.95 } else { 0.05 })
            .collect(),
    };
    let cache = ProposalCache::new(&cache_dir, &digest);
    let hash = regseg_model::preannotate::image_hash(&bytes);
    cache.put(&hash, "park on the road ahead", &map).unwrap();
    let stored = cache.get(&hash, "park on the road ahead").unwrap();

    let mut harness = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "ann".into());
            app.set_proposal_cache(cache_dir);
            app
        });
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "proposal ready");
    harness.key_press(Key::C);
    harness.step();
    settle(&mut harness);
    assert!(
        !harness
            .get_by_role_and_label(egui::accesskit::Role::Slider, "Model prior weight")
            .accesskit_node()
            .is_disabled(),
        "the weight can be set once there is a proposal"
    );
    assert_eq!(harness.state().tools().prior_weight, DEFAULT_PRIOR_WEIGHT);
    assert!(shows(&harness, "Model prior weight"));

    click(&mut harness, 80.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    // The same cut, computed here with the map as the prior at the weight shown.
    let rgb = road_scene().into_raw();
    let sp = superpixels::compute(&rgb, W, H, SlicParams::default(), &Default::default()).unwrap();
    let ctx = ClickContext::new(&rgb, std::sync::Arc::new(sp));
    let prompt = first_click_positive(&harness);
    let want = click_region::segment(
        &ctx,
        &prompt,
        Start::first(&Mask::new(W, H), false),
        Some(Prior {
            map: &stored,
            weight: DEFAULT_PRIOR_WEIGHT,
        }),
    );
    assert_eq!(mask(&harness).as_bytes(), want.as_bytes());
    // And the map does change the region here (it says "not region" over the road
    // away from the pavement): the equality above is the prior at work, not a cut that
    // ignores it.
    let without = click_region::segment(&ctx, &prompt, Start::first(&Mask::new(W, H), false), None);
    assert_ne!(want.as_bytes(), without.as_bytes());

    // The proposal taken as the mask (U), then a click: the click session starts from
    // the proposal as taken, which the clicks may reshape (`Start::reshapes`).
    undo(&mut harness);
    harness.key_press(Key::U);
    settle(&mut harness);
    let taken = regseg_core::proposal_cache::mask_from(&stored, 0.5, W, H);
    assert_eq!(mask(&harness).as_bytes(), taken.as_bytes());
    click(&mut harness, 60.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    let prompt = first_click_positive(&harness);
    let want = click_region::segment(
        &ctx,
        &prompt,
        Start::first(&taken, true),
        Some(Prior {
            map: &stored,
            weight: DEFAULT_PRIOR_WEIGHT,
        }),
    );
    assert!(mask(&harness).as_bytes() == want.as_bytes());
    assert_eq!(harness.state().click_starts_from_proposal(), Some(true));

    // Painted over, the proposal is someone's work: a new click session keeps its shape.
    undo(&mut harness);
    harness.key_press(Key::B);
    harness.step();
    drag(&mut harness, (20.0, 80.0), (40.0, 80.0));
    settle(&mut harness);
    harness.key_press(Key::C);
    harness.step();
    click(&mut harness, 60.0, 70.0, PointerButton::Primary);
    settle(&mut harness);
    assert_eq!(harness.state().click_starts_from_proposal(), Some(false));
}

/// The shown click session's first click, as "region".
fn first_click_positive(harness: &Harness<'_, RegsegApp>) -> Prompt {
    let at = harness.state().click_prompt().unwrap().clicks[0];
    Prompt {
        clicks: vec![Click {
            positive: true,
            gap: None,
            ..at
        }],
        bbox: None,
    }
}

/// What the core lasso fills for `points`.
fn polygon(points: &[(f32, f32)]) -> Mask {
    let mut m = Mask::new(W, H);
    lasso::fill_polygon(&mut m, &mut StrokeRecorder::default(), points, true).unwrap();
    m
}

/// The editable polygon the app holds, checked near `want`, and the mask it fills.
#[track_caller]
fn shape(harness: &Harness<'_, RegsegApp>, want: &[(f32, f32)]) {
    let got = harness
        .state()
        .editable_polygon()
        .expect("the polygon is editable")
        .to_vec();
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g.0 - w.0).abs() < 1.0 && (g.1 - w.1).abs() < 1.0,
            "{got:?}"
        );
    }
    assert_eq!(mask(harness).as_bytes(), polygon(&got).as_bytes());
}

#[test]
fn a_closed_polygons_vertex_is_dragged_inserted_and_deleted_each_filling_it_again() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = app_with(dir.path(), Key::L, Tool::Lasso);
    let square = [(20.0, 20.0), (100.0, 20.0), (100.0, 70.0), (20.0, 70.0)];
    for &(x, y) in &square {
        click(&mut harness, x, y, PointerButton::Primary);
    }
    harness.key_press(Key::Enter);
    harness.step();
    shape(&harness, &square);

    // Drag the third vertex out: the fill follows.
    drag(&mut harness, (100.0, 70.0), (130.0, 80.0));
    let moved = [(20.0, 20.0), (100.0, 20.0), (130.0, 80.0), (20.0, 70.0)];
    shape(&harness, &moved);
    assert!(mask(&harness).get(115, 70));

    // A click on the top edge inserts a vertex there; dragged up, the top bulges.
    click(&mut harness, 60.0, 20.0, PointerButton::Primary);
    let inserted = [
        (20.0, 20.0),
        (60.0, 20.0),
        (100.0, 20.0),
        (130.0, 80.0),
        (20.0, 70.0),
    ];
    shape(&harness, &inserted);
    drag(&mut harness, (60.0, 20.0), (60.0, 5.0));
    let bulged = [
        (20.0, 20.0),
        (60.0, 5.0),
        (100.0, 20.0),
        (130.0, 80.0),
        (20.0, 70.0),
    ];
    shape(&harness, &bulged);
    assert!(mask(&harness).get(60, 10));

    // A right-click deletes that vertex again.
    click(&mut harness, 60.0, 5.0, PointerButton::Secondary);
    shape(&harness, &moved);
    assert!(!mask(&harness).get(60, 10));

    // Each edit was one undo step: the deleted vertex comes back with its fill.
    undo(&mut harness);
    shape(&harness, &bulged);

    // Choosing another tool ends the editing: the polygon stays as pixels.
    harness.key_press(Key::B);
    harness.step();
    assert!(harness.state().editable_polygon().is_none());
    assert!(mask(&harness).get(60, 10));
}
