//! Drafts through the real app: edits are autosaved while painting and when moving to
//! another sample; a later window (after a crash or kill) restores them with a notice; a
//! submit discards the draft.

use std::path::Path;
use std::time::Duration;

use egui::{Pos2, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_core::drafts::DraftStore;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};

use crate::common::app::{shows, step_until, two_grey_samples};

fn project(dir: &Path) -> Project {
    two_grey_samples(dir, &[("ann", &[Role::Annotator])])
}

/// The app with a 50 ms autosave interval.
fn app(root: &Path) -> Harness<'static, RegsegApp> {
    let project = Project::open(root).unwrap();
    crate::common::app::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(|cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "ann".into());
            app.set_autosave_interval(Duration::from_millis(50));
            app
        })
}

fn wait_for_canvas(harness: &mut Harness<'_, RegsegApp>) {
    step_until(harness, "image 160 x 90");
    harness.step();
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

fn mask(harness: &Harness<'_, RegsegApp>) -> Mask {
    harness.state().current_mask().unwrap().clone()
}

#[test]
fn an_autosaved_draft_survives_the_window_and_comes_back_with_a_notice() {
    let dir = tempfile::tempdir().unwrap();
    let root = project(dir.path()).root().to_path_buf();
    let store = DraftStore::at(root.join("drafts/ann"));
    let mut harness = app(&root);
    wait_for_canvas(&mut harness);
    harness.key_press(egui::Key::N);
    step_until(&mut harness, "sample s1 (2/2)");
    wait_for_canvas(&mut harness);
    paint(&mut harness, (20.5, 40.5), (120.5, 40.5));
    let painted = mask(&harness);
    assert!(painted.count_foreground() > 0);
    step_until(&mut harness, "draft saved");
    // On disk while the window is still open: what a kill leaves behind.
    let on_disk = store
        .load("s1")
        .unwrap()
        .expect("the autosave wrote a draft");
    assert_eq!(
        on_disk.mask.count_foreground(),
        painted.count_foreground(),
        "now {}",
        mask(&harness).count_foreground()
    );
    assert_eq!(on_disk.mask.as_bytes(), painted.as_bytes());
    drop(harness);

    // The next window opens on the sample with the draft, restored.
    let mut harness = app(&root);
    step_until(&mut harness, "sample s1 (2/2)");
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).as_bytes(), painted.as_bytes());
    assert!(shows(&harness, "restored your unsubmitted draft of s1"));

    // Submitting it discards the draft.
    harness.get_by_label("Submit").click();
    step_until(&mut harness, "submitted revision 1 of s1");
    for _ in 0..100 {
        harness.step();
        if store.load("s1").unwrap().is_none() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        store.load("s1").unwrap().is_none(),
        "the submit discarded the draft"
    );
}

#[test]
fn moving_to_another_sample_keeps_the_edits_as_a_draft() {
    let dir = tempfile::tempdir().unwrap();
    let root = project(dir.path()).root().to_path_buf();
    let mut harness = app(&root);
    // An interval longer than the test: only the move to the next sample saves.
    harness
        .state_mut()
        .set_autosave_interval(Duration::from_secs(3600));
    wait_for_canvas(&mut harness);
    paint(&mut harness, (30.5, 30.5), (90.5, 60.5));
    let painted = mask(&harness);
    assert!(shows(&harness, "draft unsaved"));
    harness.key_press(egui::Key::N);
    step_until(&mut harness, "sample s1 (2/2)");
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).count_foreground(), 0);
    harness.key_press(egui::Key::P);
    step_until(&mut harness, "sample s0 (1/2)");
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).as_bytes(), painted.as_bytes());
    assert!(shows(&harness, "restored your unsubmitted draft of s0"));

    // Discarding it goes back to where the sample stood (no revision: empty), for good.
    harness.get_by_label("Discard draft").click();
    step_until(&mut harness, "discarded your draft of s0");
    wait_for_canvas(&mut harness);
    assert_eq!(mask(&harness).count_foreground(), 0);
    let store = DraftStore::at(root.join("drafts/ann"));
    for _ in 0..100 {
        harness.step();
        if store.load("s0").unwrap().is_none() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(store.load("s0").unwrap().is_none());
}
