//! The annotate view driven through egui_kittest on the real app: strokes paint the
//! expected pixels, undo/redo restore them exactly, the eraser clears, Submit goes through
//! the workflow, and a second instance of the user is read-only.

use std::path::Path;

use egui::{Key, Modifiers, Pos2, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use regseg_app::RegsegApp;
use regseg_core::mask::Mask;
use regseg_core::paint::brush;
use regseg_core::paint::undo::StrokeRecorder;
use regseg_core::project::{Project, Role};
use regseg_workflow::Workflow;

use crate::common::app::{open_app, shows, step_until, two_grey_samples};

const W: u32 = 160;
const H: u32 = 90;

/// A project of two samples (both images present) with one annotator, `ann`.
fn project(dir: &Path) -> Project {
    two_grey_samples(dir, &[("ann", &[Role::Annotator])])
}

fn app(project: Project) -> Harness<'static, RegsegApp> {
    open_app(project, "ann")
}

/// Steps until the canvas is up for the current sample (image decoded, mask ready).
fn wait_for_canvas(harness: &mut Harness<'_, RegsegApp>) {
    step_until(harness, "image 160 x 90");
    harness.step();
    assert!(harness.state().canvas_transform().is_some());
}

/// Whether the widget labelled `label` is greyed out.
fn disabled(harness: &Harness<'_, RegsegApp>, label: &str) -> bool {
    harness.get_by_label(label).accesskit_node().is_disabled()
}

/// Drags the primary button through image points `path`, one frame per pointer sample,
/// and returns the image points the app saw (mapped to the screen and back, as it does).
fn drag(harness: &mut Harness<'_, RegsegApp>, path: &[(f32, f32)]) -> Vec<(f32, f32)> {
    let t = harness.state().canvas_transform().unwrap();
    let screen: Vec<Pos2> = path.iter().map(|&(x, y)| t.to_screen(pos2(x, y))).collect();
    harness.hover_at(screen[0]);
    harness.drag_at(screen[0]);
    for &p in &screen[1..] {
        harness.hover_at(p);
    }
    harness.drop_at(*screen.last().unwrap());
    harness.step();
    screen
        .iter()
        .map(|&p| {
            let q = t.to_image(p);
            (q.x, q.y)
        })
        .collect()
}

/// What a stroke through `points` does to `mask`, computed with the core brush.
fn stroke(mask: &mut Mask, points: &[(f32, f32)], radius: f32, value: bool) {
    let mut rec = StrokeRecorder::default();
    brush::dab(mask, &mut rec, points[0].0, points[0].1, radius, value);
    for w in points.windows(2) {
        brush::segment(mask, &mut rec, w[0], w[1], radius, value);
    }
}

fn mask(harness: &Harness<'_, RegsegApp>) -> Mask {
    harness
        .state()
        .current_mask()
        .expect("a mask is being edited")
        .clone()
}

fn submit_lines(project_root: &Path) -> Vec<serde_json::Value> {
    let Ok(text) = std::fs::read_to_string(project_root.join("events/ann.jsonl")) else {
        return vec![];
    };
    text.lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "submit")
        .collect()
}

#[test]
fn drag_paints_undo_restores_redo_repaints_and_eraser_clears() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = app(project(dir.path()));
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).count_foreground(), 0);
    let radius = harness.state().tools().radius;

    // One fast move across most of the image, then a turn: the stroke must not have gaps.
    let seen = drag(&mut harness, &[(20.3, 45.6), (140.7, 45.2), (140.4, 70.1)]);
    let mut expected = Mask::new(W, H);
    stroke(&mut expected, &seen, radius, true);
    let painted = mask(&harness);
    assert_eq!(painted.as_bytes(), expected.as_bytes());
    assert!(painted.get(80, 45) && painted.get(140, 60) && !painted.get(80, 10));

    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    assert_eq!(mask(&harness).as_bytes(), Mask::new(W, H).as_bytes());

    harness.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    harness.step();
    assert_eq!(mask(&harness).as_bytes(), expected.as_bytes());

    harness.key_press(Key::E);
    harness.step();
    let seen = drag(&mut harness, &[(80.2, 40.3), (80.6, 50.4)]);
    stroke(&mut expected, &seen, radius, false);
    let erased = mask(&harness);
    assert_eq!(erased.as_bytes(), expected.as_bytes());
    assert!(!erased.get(80, 45) && erased.get(30, 45));

    // Undo takes back the eraser stroke only.
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.step();
    assert_eq!(mask(&harness).as_bytes(), painted.as_bytes());
}

#[test]
fn size_keys_change_the_brush_radius() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = app(project(dir.path()));
    wait_for_canvas(&mut harness);
    let r0 = harness.state().tools().radius;
    harness.key_press(Key::CloseBracket);
    harness.step();
    let r1 = harness.state().tools().radius;
    assert!(r1 > r0);
    harness.key_press(Key::OpenBracket);
    harness.step();
    assert_eq!(harness.state().tools().radius, r0);

    // A bigger brush paints a wider band.
    harness.key_press(Key::CloseBracket);
    harness.key_press(Key::CloseBracket);
    harness.step();
    let radius = harness.state().tools().radius;
    let seen = drag(&mut harness, &[(50.5, 45.5), (60.5, 45.5)]);
    let mut expected = Mask::new(W, H);
    stroke(&mut expected, &seen, radius, true);
    assert_eq!(mask(&harness).as_bytes(), expected.as_bytes());
}

#[test]
fn submit_appends_the_event_and_the_sample_goes_to_review() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let mut harness = app(project);
    wait_for_canvas(&mut harness);
    assert!(shows(&harness, "state unannotated"));

    drag(&mut harness, &[(30.5, 60.5), (120.5, 60.5)]);
    let painted = mask(&harness);
    assert!(painted.count_foreground() > 0);

    harness.get_by_label("Submit").click();
    step_until(&mut harness, "submitted revision 1 of s0");
    let submits = submit_lines(&root);
    assert_eq!(submits.len(), 1);
    assert_eq!(submits[0]["sample"], "s0");
    assert_eq!(submits[0]["revision"], 1);
    assert!(shows(&harness, "state in_review"));
    assert!(shows(
        &harness,
        "in_review · val · Stop/Park · park behind the grey van"
    ));
    assert!(shows(&harness, "revision 1"));

    // Submit follows the state: greyed out, its tooltip says why, before any press.
    assert!(disabled(&harness, "Submit"));
    harness.get_by_label("Submit").hover();
    harness.run_steps(60);
    assert!(shows(
        &harness,
        "is in_review; its revision is being reviewed"
    ));
    // The shortcut is refused the same way, and nothing is written.
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Enter);
    step_until(&mut harness, "not submitted:");
    assert_eq!(submit_lines(&root).len(), 1);

    // Reopened, the app starts the sample from its latest revision's mask.
    drop(harness);
    let mut harness = app(Project::open(&root).unwrap());
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).as_bytes(), painted.as_bytes());
    assert!(shows(&harness, "revision 1"));

    // N moves on to the next sample, which starts empty.
    harness.key_press(Key::N);
    step_until(&mut harness, "sample s1 (2/2)");
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).count_foreground(), 0);
    assert!(shows(&harness, "no revision yet"));
}

#[test]
fn a_second_instance_of_the_user_is_read_only_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    // The "other instance": holds ann's log lock for the whole test.
    let _other = Workflow::open(&project, Some("ann")).unwrap();
    assert!(_other.read_only().is_none());
    let mut harness = app(Project::open(&root).unwrap());
    wait_for_canvas(&mut harness);
    assert!(shows(&harness, "read-only:"));

    // A read-only window paints nothing (the strokes could never be saved).
    drag(&mut harness, &[(30.5, 60.5), (120.5, 60.5)]);
    assert_eq!(
        mask(&harness).count_foreground(),
        0,
        "a read-only window painted"
    );
    // The button is greyed out; the shortcut says why nothing is written.
    assert!(disabled(&harness, "Submit"));
    harness.get_by_label("Submit").click();
    harness.run_steps(2);
    assert!(!shows(&harness, "submitted revision"));
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Enter);
    step_until(&mut harness, "not submitted:");
    assert!(shows(&harness, "this window is read-only"));
    assert!(submit_lines(&root).is_empty());
    assert!(shows(&harness, "state unannotated"));
}

#[test]
fn queue_filters_narrow_the_queue_and_a_submitted_sample_leaves_the_to_do_queue() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let mut harness = app(project);
    wait_for_canvas(&mut harness);
    assert!(shows(&harness, "showing 2 of 2 samples"));

    harness
        .get_by_role_and_label(egui::accesskit::Role::TextInput, "Search")
        .click();
    harness.run_steps(2);
    harness
        .get_by_role_and_label(egui::accesskit::Role::TextInput, "Search")
        .type_text("WHITE");
    harness.run_steps(2);
    assert_eq!(
        harness.state().tools().tool,
        regseg_app::annotate::tools::Tool::Brush,
        "typing E is text, not the eraser"
    );
    step_until(&mut harness, "showing 1 of 2 samples");
    assert!(shows(&harness, "follow the white car"));
    assert!(!shows(
        &harness,
        "unannotated · val · Stop/Park · park behind the grey van"
    ));
    drop(harness);

    let mut harness = app(Project::open(&root).unwrap());
    wait_for_canvas(&mut harness);
    harness.get_by_label("State").click();
    harness.run_steps(2);
    harness.get_by_label("to do").click();
    harness.run_steps(2);
    assert!(shows(&harness, "showing 2 of 2 samples"));
    drag(&mut harness, &[(30.5, 60.5), (120.5, 60.5)]);
    harness.get_by_label("Submit").click();
    step_until(&mut harness, "showing 1 of 2 samples");
    assert!(
        !shows(&harness, "park behind the grey van ·"),
        "the row is gone"
    );
    assert!(shows(
        &harness,
        "unannotated · val · Follow · follow the white car"
    ));
    // N goes to what is left to do; the position counts the filtered queue.
    harness.key_press(Key::N);
    step_until(&mut harness, "sample s1 (1/1)");
}

/// A reviewer who is not an annotator sees the annotate view greyed out with the reason:
/// no tool paints, and Submit says "not an annotator" before it is pressed.
#[test]
fn a_reviewer_who_is_not_an_annotator_cannot_paint_and_is_told_why() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(
        dir.path(),
        &[("ann", &[Role::Annotator]), ("rev", &[Role::Reviewer])],
    );
    let root = project.root().to_path_buf();
    let mut harness = open_app(project, "rev");
    // A reviewer lands in Review; this is about the Annotate view.
    harness.state_mut().set_view(regseg_app::View::Annotate);
    wait_for_canvas(&mut harness);
    drag(&mut harness, &[(30.5, 60.5), (120.5, 60.5)]);
    assert_eq!(mask(&harness).count_foreground(), 0, "the reviewer painted");
    assert!(disabled(&harness, "Submit"));
    assert!(disabled(&harness, "Brush"), "the tools are greyed out too");
    harness.get_by_label("Submit").hover();
    harness.run_steps(60);
    assert!(shows(&harness, "rev is not an annotator"));
    assert!(submit_lines(&root).is_empty());
}
