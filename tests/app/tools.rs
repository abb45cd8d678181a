//! The annotate view's other tools and displays, driven through egui_kittest on the real
//! app: lasso (clicks and Alt to erase), hole fill, colour fill, clear, wheel zoom about
//! the cursor and panning, hiding the mask, the category selector, the last round's notes
//! and the shortcuts overlay.

use egui::{Event, Key, Modifiers, PointerButton, Pos2, pos2, vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_app::annotate::tools::Tool;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::paint::lasso;
use regseg_core::paint::undo::StrokeRecorder;
use regseg_core::project::{Project, Role};
use regseg_workflow::{Pin, Source, Verdict, Workflow};

use crate::common::app::{make_project, open_app, sample, shows, step_until, wait_for_superpixels};

const W: u32 = 160;
const H: u32 = 90;

/// Left half dark (road), right half light (pavement).
fn two_tone() -> image::RgbImage {
    image::RgbImage::from_fn(W, H, |x, _| {
        if x < W / 2 {
            image::Rgb([60, 62, 64])
        } else {
            image::Rgb([200, 190, 180])
        }
    })
}

fn project(dir: &std::path::Path) -> Project {
    make_project(
        dir,
        &[
            ("ann", &[Role::Annotator]),
            ("r1", &[Role::Reviewer]),
            ("r2", &[Role::Reviewer]),
        ],
        vec![
            (
                sample("s0", "img_val_0.png", "park behind the grey van"),
                two_tone(),
            ),
            (
                sample("s1", "img_val_1.png", "follow the white car"),
                two_tone(),
            ),
        ],
    )
}

fn wait_for_canvas(harness: &mut Harness<'_, RegsegApp>) {
    step_until(harness, "image 160 x 90");
    harness.step();
    assert!(harness.state().canvas_transform().is_some());
}

fn screen(harness: &Harness<'_, RegsegApp>, x: f32, y: f32) -> Pos2 {
    harness
        .state()
        .canvas_transform()
        .unwrap()
        .to_screen(pos2(x, y))
}

fn press(harness: &mut Harness<'_, RegsegApp>, at: Pos2, pressed: bool, modifiers: Modifiers) {
    harness.event(Event::PointerButton {
        pos: at,
        button: PointerButton::Primary,
        pressed,
        modifiers,
    });
    harness.step();
}

/// A click on image point (x, y), with the modifiers held over the frames around it.
fn click_image(harness: &mut Harness<'_, RegsegApp>, x: f32, y: f32, modifiers: Modifiers) {
    let at = screen(harness, x, y);
    harness.event(Event::ModifiersChanged(modifiers));
    harness.hover_at(at);
    harness.step();
    press(harness, at, true, modifiers);
    press(harness, at, false, modifiers);
    harness.event(Event::ModifiersChanged(Modifiers::NONE));
    // Past the double-click window, so the next click is a click of its own.
    std::thread::sleep(std::time::Duration::from_millis(320));
    harness.step();
}

fn mask(harness: &Harness<'_, RegsegApp>) -> Mask {
    harness.state().current_mask().unwrap().clone()
}

/// Equal masks; on failure says how they differ rather than printing every pixel.
#[track_caller]
fn same(got: &Mask, want: &Mask) {
    if got.as_bytes() != want.as_bytes() {
        let first = (0..want.height())
            .flat_map(|y| (0..want.width()).map(move |x| (x, y)))
            .find(|&(x, y)| got.get(x, y) != want.get(x, y));
        panic!(
            "masks differ: {} vs {} pixels set, first difference at {first:?}",
            got.count_foreground(),
            want.count_foreground()
        );
    }
}

fn tool(harness: &mut Harness<'_, RegsegApp>, key: Key, expected: Tool) {
    harness.key_press(key);
    harness.step();
    assert_eq!(harness.state().tools().tool, expected);
}

/// What the core lasso fills for `points`, the same points the app was given.
fn polygon(points: &[(f32, f32)], value: bool, onto: &mut Mask) {
    lasso::fill_polygon(onto, &mut StrokeRecorder::default(), points, value).unwrap();
}

#[test]
fn lasso_by_clicks_fills_alt_lasso_erases_hole_fill_closes_the_gap_and_clear_empties() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    tool(&mut harness, Key::L, Tool::Lasso);

    let outer = [(20.0, 20.0), (120.0, 20.0), (120.0, 70.0), (20.0, 70.0)];
    for &(x, y) in &outer {
        click_image(&mut harness, x, y, Modifiers::NONE);
    }
    harness.key_press(Key::Enter);
    harness.step();
    let mut expected = Mask::new(W, H);
    polygon(&outer, true, &mut expected);
    same(&mask(&harness), &expected);

    // With Alt the lasso erases: a hole in the middle, closed by clicking the first vertex.
    let inner = [(50.0, 35.0), (80.0, 35.0), (80.0, 55.0), (50.0, 55.0)];
    for &(x, y) in inner.iter().chain(&inner[..1]) {
        click_image(&mut harness, x, y, Modifiers::ALT);
    }
    polygon(&inner, false, &mut expected);
    same(&mask(&harness), &expected);
    assert!(!mask(&harness).get(65, 45));

    // Outside the mask is not a hole: nothing changes and the status bar says why.
    tool(&mut harness, Key::F, Tool::FillHole);
    click_image(&mut harness, 5.5, 5.5, Modifiers::NONE);
    assert!(shows(&harness, "nothing filled"));
    same(&mask(&harness), &expected);
    click_image(&mut harness, 65.5, 45.5, Modifiers::NONE);
    let mut filled = Mask::new(W, H);
    polygon(&outer, true, &mut filled);
    same(&mask(&harness), &filled);

    // Undo takes back the fill alone; Clear empties the mask, and undo brings it back.
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    same(&mask(&harness), &expected);
    harness.get_by_label("Clear").click();
    harness.run_steps(2);
    assert_eq!(mask(&harness).count_foreground(), 0);
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    same(&mask(&harness), &expected);
}

#[test]
fn colour_fill_takes_the_region_of_similar_colour_and_alt_takes_it_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    tool(&mut harness, Key::G, Tool::ColourFill);
    click_image(&mut harness, 10.5, 60.5, Modifiers::NONE);
    let m = mask(&harness);
    // The dark half at and below the horizon: nothing above it, where no road can be.
    let horizon = regseg_core::horizon::horizon_row(H);
    assert_eq!(
        m.count_foreground(),
        (W / 2 * (H - horizon)) as u64,
        "exactly the dark half below the horizon"
    );
    assert!(m.get(0, horizon) && m.get(W / 2 - 1, H - 1) && !m.get(W / 2, H - 1));
    assert!(!m.get(0, horizon - 1), "above the horizon");
    click_image(&mut harness, 30.5, 70.5, Modifiers::ALT);
    assert_eq!(mask(&harness).count_foreground(), 0);
}

#[test]
fn the_wheel_zooms_about_the_cursor_past_eight_times_and_middle_drag_pans() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    let fitted = harness.state().canvas_transform().unwrap();
    let cursor = screen(&harness, 40.0, 30.0);
    harness.hover_at(cursor);
    for _ in 0..40 {
        harness.event(Event::MouseWheel {
            unit: egui::MouseWheelUnit::Point,
            delta: vec2(0.0, 120.0),
            phase: egui::TouchPhase::Move,
            source: egui::MouseWheelSource::Unknown,
            modifiers: Modifiers::NONE,
        });
        harness.step();
    }
    harness.run_steps(30);
    let zoomed = harness.state().canvas_transform().unwrap();
    // 8 screen points per image pixel at least (the panel shows ~1000 of 160 pixels).
    assert!(zoomed.scale >= 8.0, "scale {}", zoomed.scale);
    assert!(zoomed.scale > fitted.scale);
    let under = zoomed.to_image(cursor);
    assert!((under - pos2(40.0, 30.0)).length() < 0.5, "{under:?}");
    assert!(shows(&harness, "zoom"));

    // Middle-drag moves the image with the pointer.
    let start = cursor;
    harness.event(Event::PointerButton {
        pos: start,
        button: PointerButton::Middle,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    harness.step();
    for dx in [10.0, 30.0, 60.0] {
        harness.hover_at(start + vec2(dx, 0.0));
        harness.step();
    }
    harness.event(Event::PointerButton {
        pos: start + vec2(60.0, 0.0),
        button: PointerButton::Middle,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    harness.step();
    let panned = harness.state().canvas_transform().unwrap();
    assert!((panned.origin.x - zoomed.origin.x - 60.0).abs() < 0.5);
    assert_eq!(panned.scale, zoomed.scale);
    assert_eq!(
        mask(&harness).count_foreground(),
        0,
        "panning paints nothing"
    );

    // 0 fits the image again.
    harness.key_press(Key::Num0);
    harness.run_steps(2);
    assert_eq!(harness.state().canvas_transform().unwrap(), fitted);
}

#[test]
fn h_hides_the_mask_and_the_shortcuts_overlay_opens_with_question_mark() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    assert!(harness.state().overlay_style().visible);
    harness.key_press(Key::H);
    harness.step();
    assert!(!harness.state().overlay_style().visible);
    harness.key_press(Key::H);
    harness.step();
    assert!(harness.state().overlay_style().visible);

    assert!(!shows(&harness, "Keyboard shortcuts"));
    harness.key_press(Key::Questionmark);
    harness.run_steps(3);
    assert!(shows(&harness, "Keyboard shortcuts"));
    assert!(shows(&harness, "undo one stroke"));
}

#[test]
fn the_category_selector_writes_a_category_event() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let mut harness = open_app(project, "ann");
    wait_for_canvas(&mut harness);
    harness
        .get_by_role_and_label(egui::accesskit::Role::ComboBox, "Action category")
        .click();
    harness.run_steps(2);
    harness.get_by_label("Follow").click();
    step_until(&mut harness, "category of s0 set to Follow");
    let wf = Workflow::open(&Project::open(&root).unwrap(), None).unwrap();
    assert_eq!(wf.category_of("s0"), Some(Category::Follow));
}

#[test]
fn a_sent_back_sample_shows_the_reviewers_notes_pins_and_the_previous_outline() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let mut first = Mask::new(W, H);
    first.fill_span(40, 10, 100, true);
    Workflow::open(&project, Some("ann"))
        .unwrap()
        .submit("s0", &first, Category::StopPark, Source::Manual, 30.0)
        .unwrap();
    for (who, text) in [
        ("r1", "misses the left lane"),
        ("r2", "stops short of the van"),
    ] {
        Workflow::open(&project, Some(who))
            .unwrap()
            .vote(
                "s0",
                1,
                Verdict::SendBack,
                text,
                vec![Pin { x: 50.0, y: 40.0 }],
            )
            .unwrap();
    }
    let mut harness = open_app(project, "ann");
    wait_for_canvas(&mut harness);
    assert!(shows(&harness, "state needs_rework"));
    assert!(shows(&harness, "Reviewers on revision 1"));
    assert!(shows(&harness, "misses the left lane"));
    assert!(shows(&harness, "stops short of the van"));
    assert!(shows(&harness, "pins #2"));
    same(&mask(&harness), &first);
    assert!(harness.state().overlay_style().previous_outline);
    harness.key_press(Key::O);
    harness.step();
    assert!(!harness.state().overlay_style().previous_outline);
}

/// The overlay lists the one command table the key handling reads: every command's keys
/// and label are on screen (F2-F4, Esc and the review keys included). That the app reacts
/// to no key outside the table is `commands::tests::no_key_is_handled_outside_the_table`.
#[test]
fn the_shortcuts_overlay_lists_every_command_of_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    harness.key_press(Key::F1);
    harness.run_steps(3);
    assert!(shows(&harness, "Keyboard shortcuts"));
    let rows = regseg_app::commands::overlay_rows(false);
    assert_eq!(rows.len(), regseg_app::commands::Command::ALL.len());
    for (scope, keys, label) in rows {
        assert!(shows(&harness, scope.title()), "{:?} has no heading", scope);
        assert!(shows(&harness, &keys), "{keys:?} ({label}) is not listed");
        assert!(shows(&harness, label), "{label:?} is not listed");
    }
    for keys in ["F2", "F3", "F4", "Escape", "Ctrl+Enter", "Ctrl+Shift+Z"] {
        assert!(shows(&harness, keys), "{keys} is not listed");
    }
    // F1 again closes it (the key works while the overlay is open).
    harness.key_press(Key::F1);
    harness.run_steps(3);
    assert!(!shows(&harness, "Keyboard shortcuts"));
    // Escape closes it too, and so does going to another view.
    harness.key_press(Key::F1);
    harness.run_steps(3);
    harness.key_press(Key::Escape);
    harness.run_steps(3);
    assert!(
        !shows(&harness, "Keyboard shortcuts"),
        "Escape closes the list"
    );
    harness.key_press(Key::F1);
    harness.run_steps(3);
    harness.key_press(Key::F3);
    harness.run_steps(3);
    assert!(
        !shows(&harness, "Keyboard shortcuts"),
        "another view closes it"
    );
}

/// A slow frame can hold several presses: each one counts (six `]` are six steps, not
/// one).
#[test]
fn six_presses_of_a_bracket_in_one_frame_are_six_steps() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    let mut want = *harness.state().tools();
    for _ in 0..6 {
        harness.key_press(Key::CloseBracket);
        want.grow();
    }
    harness.step();
    assert_eq!(harness.state().tools().radius, want.radius);
    assert!(
        want.radius >= 30.0,
        "six steps from 8 reach {}",
        want.radius
    );
    for _ in 0..2 {
        harness.key_press(Key::OpenBracket);
        want.shrink();
    }
    harness.step();
    assert_eq!(harness.state().tools().radius, want.radius);
}

/// Space down, button down, Space up while dragging: the whole drag pans and paints
/// nothing (it used to turn into a brush stroke as soon as Space came up).
#[test]
fn a_quick_space_drag_pans_to_its_end_and_paints_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    let before = harness.state().canvas_transform().unwrap();
    let start = screen(&harness, 40.0, 45.0);
    harness.hover_at(start);
    harness.step();
    let space = |pressed| Event::Key {
        key: Key::Space,
        physical_key: None,
        pressed,
        repeat: false,
        modifiers: Modifiers::NONE,
    };
    // Space taps down and up inside the frame of the button press.
    harness.event(space(true));
    harness.event(Event::PointerButton {
        pos: start,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    harness.event(space(false));
    harness.step();
    for dx in [10.0, 25.0, 40.0] {
        harness.hover_at(start + vec2(dx, 0.0));
        harness.step();
    }
    press(
        &mut harness,
        start + vec2(40.0, 0.0),
        false,
        Modifiers::NONE,
    );
    let after = harness.state().canvas_transform().unwrap();
    assert!(
        (after.origin.x - before.origin.x - 40.0).abs() < 0.5,
        "panned by {}",
        after.origin.x - before.origin.x
    );
    assert_eq!(mask(&harness).count_foreground(), 0, "the pan painted");
}

/// W and a click on the road: the road half below the horizon, nothing above it and
/// nothing of the pavement; one undo step takes it back.
#[test]
fn the_superpixel_fill_takes_the_road_below_the_horizon_in_one_click() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    wait_for_superpixels(&mut harness);
    tool(&mut harness, Key::W, Tool::SuperpixelFill);
    click_image(&mut harness, 40.5, 70.5, Modifiers::NONE);
    let horizon = regseg_core::horizon::horizon_row(H);
    let mut want = Mask::new(W, H);
    for y in horizon..H {
        want.fill_span(y, 0, W / 2, true);
    }
    same(&mask(&harness), &want);
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    assert_eq!(mask(&harness).count_foreground(), 0);
    // Above the horizon a click fills nothing and says why.
    click_image(&mut harness, 40.5, 10.5, Modifiers::NONE);
    assert_eq!(mask(&harness).count_foreground(), 0);
    assert!(shows(&harness, "above the horizon"));
}

/// S and a drag: every superpixel the stroke touches is painted whole, below the horizon.
#[test]
fn the_superpixel_brush_paints_whole_superpixels() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    wait_for_superpixels(&mut harness);
    tool(&mut harness, Key::S, Tool::SuperpixelBrush);
    let (a, b) = (screen(&harness, 10.5, 70.5), screen(&harness, 30.5, 70.5));
    harness.hover_at(a);
    harness.step();
    press(&mut harness, a, true, Modifiers::NONE);
    for k in 1..=4 {
        harness.hover_at(a + (b - a) * (k as f32 / 4.0));
        harness.step();
    }
    press(&mut harness, b, false, Modifiers::NONE);
    let sp = harness.state().superpixels().unwrap().clone();
    let horizon = regseg_core::horizon::horizon_row(H);
    let painted = mask(&harness);
    // Whole superpixels: each one below the horizon is all painted or not at all.
    let mut seen: std::collections::BTreeMap<u32, bool> = Default::default();
    for y in horizon..H {
        for x in 0..W {
            let l = sp.label_at(x, y).unwrap();
            let on = painted.get(x, y);
            assert_eq!(
                *seen.entry(l).or_insert(on),
                on,
                "superpixel {l} is cut at ({x}, {y})"
            );
        }
    }
    // The ones under the stroke are in, the pavement and the sky are not.
    for x in 10..=30 {
        assert!(painted.get(x, 70), "({x}, 70) is under the stroke");
    }
    assert!(
        (0..H).all(|y| (W / 2..W).all(|x| !painted.get(x, y))),
        "the pavement"
    );
    assert!(
        (0..horizon).all(|y| (0..W).all(|x| !painted.get(x, y))),
        "above the horizon"
    );
    // One undo step.
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    assert_eq!(mask(&harness).count_foreground(), 0);
}
