//! The window itself: the status bar keeps one line whatever it says (the canvas never
//! moves under the pointer), and a close request keeps the brush size and the stroke
//! just painted without waiting for `on_exit`.

use std::path::Path;

use egui::{Pos2, pos2};
use egui_kittest::Harness;
use regseg_app::RegsegApp;
use regseg_app::prefs::Prefs;
use regseg_core::drafts::DraftStore;
use regseg_core::project::{Project, Role};

use crate::common::app::{open_app, step_until, two_grey_samples};

fn project(dir: &Path) -> Project {
    two_grey_samples(dir, &[("ann", &[Role::Annotator])])
}

fn wait_for_canvas(harness: &mut Harness<'_, RegsegApp>) {
    step_until(harness, "image 160 x 90");
    harness.step();
}

/// A long message (here an unknown sample's token, as `--sample` would give) and the
/// cursor's coordinates once made the status bar wrap to two lines, and the canvas moved
/// by the second line's height between a stroke's press and its release.
#[test]
fn a_long_message_does_not_move_the_canvas() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    let before = harness.state().canvas_transform().unwrap();
    let token = "a-very-long-token-".repeat(30);
    harness.state_mut().open_sample(&token);
    // The pointer over the image adds the coordinates to the bar.
    harness.hover_at(before.to_screen(pos2(80.0, 45.0)));
    harness.step();
    harness.step();
    assert!(
        crate::common::app::shows(&harness, "a-very-long-token-a-very"),
        "the message is shown (elided)"
    );
    let after = harness.state().canvas_transform().unwrap();
    assert_eq!(
        (after.origin, after.scale),
        (before.origin, before.scale),
        "the canvas stayed where it was"
    );
}

fn paint(harness: &mut Harness<'_, RegsegApp>, from: (f32, f32), to: (f32, f32)) {
    let t = harness.state().canvas_transform().unwrap();
    let [a, b]: [Pos2; 2] = [from, to].map(|(x, y)| t.to_screen(pos2(x, y)));
    harness.hover_at(a);
    harness.drag_at(a);
    harness.hover_at(b);
    harness.drop_at(b);
    harness.step();
}

/// Closing the window (its close button, Alt+F4, Ctrl+Q through the window manager) right
/// after painting and changing the brush: the frame that sees the request saves the prefs
/// and writes the draft, even if `on_exit` never runs.
#[test]
fn a_close_request_keeps_the_brush_size_and_the_stroke() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let prefs_path = dir.path().join("app-prefs.json");
    let mut harness = open_app(project, "ann");
    harness.state_mut().remember_in(prefs_path.clone());
    wait_for_canvas(&mut harness);
    harness.key_press(egui::Key::CloseBracket);
    harness.step();
    let radius = harness.state().tools().radius;
    paint(&mut harness, (30.0, 40.0), (120.0, 40.0));
    let painted = harness.state().current_mask().unwrap().clone();
    assert!(painted.count_foreground() > 0);

    harness
        .input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    harness.step();

    let (prefs, warning) = Prefs::load(&prefs_path);
    assert_eq!(warning, None);
    assert_eq!(prefs.brush_radius, Some(radius), "the brush size was saved");
    let draft = DraftStore::at(root.join("drafts/ann"))
        .load("s0")
        .unwrap()
        .expect("the stroke was written as the draft of s0");
    assert!(draft.mask == painted, "the draft holds the stroke");
}

/// A refusal said in one view is not about the next: it goes when the view changes.
#[test]
fn a_refusal_goes_when_the_view_changes() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    harness.key_press(egui::Key::U);
    step_until(&mut harness, "no proposal for this sample yet");
    harness.key_press(egui::Key::F3);
    harness.step();
    harness.step();
    assert!(!crate::common::app::shows(
        &harness,
        "no proposal for this sample yet"
    ));
    harness.key_press(egui::Key::F2);
    harness.step();
    assert!(!crate::common::app::shows(
        &harness,
        "no proposal for this sample yet"
    ));
}

/// The top bar names the project once ("app-test · 2 samples"), with its folder on hover,
/// not "project app-test" (which read "project project" for a project of that name).
#[test]
fn the_top_bar_names_the_project_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    assert!(crate::common::app::shows(&harness, "app-test · 2 samples"));
    assert!(!crate::common::app::shows(&harness, "project app-test"));
}

/// Space + drag from the image point (80, 45) through `path` (offsets from the press, in
/// points; each a frame of its own when `frames`), released at the last one; asserts that
/// the image moved as far as the pointer, and nothing was painted.
fn space_drag_moves_the_image_with_the_pointer(path: &[egui::Vec2], frames: bool) {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    let before = harness.state().canvas_transform().unwrap();
    let a = before.to_screen(pos2(80.0, 45.0));
    let end = a + *path.last().unwrap();
    harness.key_down(egui::Key::Space);
    harness.step();
    harness.hover_at(a);
    if frames {
        harness.step();
    }
    harness.drag_at(a);
    for &d in path {
        if frames {
            harness.step();
        }
        harness.hover_at(a + d);
    }
    harness.drop_at(end);
    harness.step();
    harness.key_up(egui::Key::Space);
    harness.step();
    let after = harness.state().canvas_transform().unwrap();
    let moved = after.origin - before.origin;
    assert!(
        (moved - (end - a)).length() < 0.5,
        "the image moved {moved:?}, the pointer {:?}",
        end - a
    );
    assert!(
        harness.state().current_mask().unwrap().count_foreground() == 0,
        "a pan paints nothing"
    );
}

/// Space + drag pans one to one: the image point under the pointer when the button went
/// down is under it when the button comes up, however the moves arrive.
#[test]
fn space_drag_pans_one_to_one_with_the_pointer() {
    let path: Vec<_> = (1..=4)
        .map(|k| egui::vec2(200.0, 120.0) * (k as f32 / 4.0))
        .collect();
    space_drag_moves_the_image_with_the_pointer(&path, false);
}

/// The pan follows the pointer from the press, not from where egui first calls it a drag:
/// the first few points of travel (under the drag threshold, or in a slow frame of the
/// software renderer) move the image too. Small steps first, each its own frame.
#[test]
fn space_drag_pans_from_the_press_not_from_the_drag_threshold() {
    let mut path: Vec<_> = (1..=3)
        .map(|k| egui::vec2(k as f32, 0.5 * k as f32))
        .collect();
    path.push(egui::vec2(60.0, 30.0));
    space_drag_moves_the_image_with_the_pointer(&path, true);
}

/// The dashboard's count tables have headings: the Rounds table says which column is the
/// number of rounds and which the samples that took that many.
#[test]
fn the_rounds_table_has_headings() {
    use egui_kittest::kittest::Queryable;
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(crate::common::app::sample_copy(dir.path()), "ana");
    step_until(&mut harness, "image 1600 x 900");
    harness.key_press(egui::Key::F4);
    step_until(&mut harness, "Review statistics");
    harness.get_by_label("Review statistics").click();
    for _ in 0..1000 {
        harness.step();
        if crate::common::app::shows(&harness, "Rounds per sample") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.step();
    assert!(
        harness.query_by_label("rounds").is_some(),
        "the rounds column"
    );
    assert!(
        harness.query_by_label("samples").is_some(),
        "the count column"
    );
}

/// Choosing a tool does not move the canvas: the click tool's bar once wrapped the tool
/// row to a second line, and the image moved under the pointer between choosing the tool
/// and the first click.
#[test]
fn choosing_the_click_tool_does_not_move_the_canvas() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(project(dir.path()), "ann");
    wait_for_canvas(&mut harness);
    crate::common::app::wait_for_superpixels(&mut harness);
    let before = harness.state().canvas_transform().unwrap();
    harness.key_press(egui::Key::C);
    harness.step();
    harness.step();
    let after = harness.state().canvas_transform().unwrap();
    assert_eq!(
        (after.origin, after.scale),
        (before.origin, before.scale),
        "the canvas moved when the click tool was chosen"
    );
}
