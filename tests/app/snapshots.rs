//! Snapshot tests of the annotate view, the reviewer view and the dashboard on the
//! embedded sample project, rendered with wgpu
//! (Mesa's CPU Vulkan driver, lavapipe, where there is no GPU). `UPDATE_SNAPSHOTS=1`
//! rewrites the reference images under `tests/snapshots/`.

use egui_kittest::Harness;
use egui_kittest::kittest::{By, Queryable};
use regseg_app::RegsegApp;
use regseg_core::project::Project;
use regseg_core::sample_state::SampleState;
use regseg_workflow::Workflow;
use regseg_workflow::sample_project;

use crate::common::app::{shows, step_until, wait_for_superpixels};

/// A working copy of the sample project, opened by `user`, on the first sample in
/// `state`, in a window the size the app opens at.
fn sample_app(
    dir: &std::path::Path,
    user: &str,
    state: SampleState,
) -> Harness<'static, RegsegApp> {
    let root = sample_project::ensure_working_copy(&sample_project::bundled_dir(), dir).unwrap();
    let project = Project::open(&root).unwrap();
    let token = {
        let wf = Workflow::open(&project, None).unwrap();
        project
            .samples()
            .iter()
            .find(|s| wf.state().state_of(&s.token) == state)
            .map(|s| s.token.clone())
            .expect("the sample project has every state")
    };
    let user = user.to_string();
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1440.0, 900.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, user);
            app.open_sample(&token);
            app
        });
    step_until(&mut harness, "image 1600 x 900");
    wait_for_superpixels(&mut harness);
    harness.run_steps(3);
    harness
}

fn open(dir: &std::path::Path, user: &str, view: regseg_app::View) -> Harness<'static, RegsegApp> {
    let root = sample_project::ensure_working_copy(&sample_project::bundled_dir(), dir).unwrap();
    let project = Project::open(&root).unwrap();
    let user = user.to_string();
    crate::common::app::builder()
        .with_size(egui::vec2(1440.0, 900.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, user);
            app.set_view(view);
            app
        })
}

#[test]
fn reviewer_view_with_the_diff_against_the_previous_revision() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open(&dir.path().join("p"), "rev-kim", regseg_app::View::Review);
    for _ in 0..300 {
        harness.step();
        if harness.state().review_shown().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run_steps(3);
    harness.snapshot("review_view");
    // A second revision, so there is a previous one to compare with.
    harness
        .query_all(By::new().predicate(|n| n.label().is_some_and(|l| l.starts_with("rev 2 by"))))
        .next()
        .expect("a revision 2 in rev-kim's queue")
        .click();
    for _ in 0..300 {
        harness.step();
        if harness.state().review_shown().is_some_and(|(_, r)| r == 2) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run_steps(3);
    harness.key_press(egui::Key::Num3);
    harness.run_steps(3);
    assert!(shows(&harness, "Diff with previous"));
    harness.snapshot("review_view_diff");
}

#[test]
fn dashboard_progress_and_review_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open(&dir.path().join("p"), "max", regseg_app::View::Dashboard);
    for _ in 0..500 {
        harness.step();
        if harness.state().dashboard_stats().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run_steps(3);
    harness.snapshot("dashboard_progress");
    egui_kittest::kittest::Queryable::get_by_label(&harness, "Review statistics").click();
    harness.run_steps(3);
    harness.snapshot("dashboard_review_statistics");
}

#[test]
fn annotate_view_on_a_sample_sent_back_with_notes_and_pins() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = sample_app(&dir.path().join("p"), "ana", SampleState::NeedsRework);
    harness.snapshot("annotate_needs_rework");
}

#[test]
fn annotate_view_on_an_unannotated_sample_with_the_shortcuts_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = sample_app(&dir.path().join("p"), "ana", SampleState::Unannotated);
    harness.snapshot("annotate_unannotated");
    harness.key_press(egui::Key::Questionmark);
    harness.run_steps(3);
    harness.snapshot("annotate_shortcuts_overlay");
}

/// A proposal's heatmap over the image (a small random model on a synthetic scene), then
/// the Model tab after evaluating it.
#[test]
fn preannotation_heatmap_and_the_model_tab() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let (root, _) = crate::model_tab::project(dir.path());
    let project = Project::open(&root).unwrap();
    let cache = dir.path().join("proposals");
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1440.0, 900.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "max".into());
            app.set_proposal_cache(cache);
            app
        });
    step_until(&mut harness, "image 160 x 90");
    wait_for_superpixels(&mut harness);
    harness.key_press(egui::Key::M);
    for _ in 0..3000 {
        harness.step();
        if shows(&harness, "proposal ready") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    harness.run_steps(3);
    // The status shows the proposal's time ("proposal ready (0.46 s)"): its digits may
    // differ from run to run.
    harness.snapshot_options(
        "annotate_preannotation_heatmap",
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(800),
    );
    harness.state_mut().set_view(regseg_app::View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    harness.get_all_by_label("Evaluate").next().unwrap().click();
    for _ in 0..3000 {
        harness.step();
        if harness
            .state()
            .dashboard()
            .model_tab()
            .evaluated(0)
            .is_some()
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run_steps(3);
    // "9 val samples in 2.2 s": the time's digits may differ.
    harness.snapshot_options(
        "dashboard_model_tab",
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(800),
    );
}

/// The model bar's notice: a model that learned only from synthetic scenes, proposing on a
/// project of photos.
#[test]
fn the_notice_of_a_synthetic_only_model_on_photos() {
    use regseg_core::imagery::Imagery;
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let project = crate::preannotate::honest_setup(dir.path(), Imagery::Synthetic, Imagery::Photos);
    let cache = dir.path().join("proposals");
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1440.0, 900.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "ann".into());
            app.set_proposal_cache(cache);
            app
        });
    step_until(&mut harness, "image 160 x 90");
    wait_for_superpixels(&mut harness);
    harness.key_press(egui::Key::M);
    step_until(&mut harness, "proposal ready");
    harness.run_steps(3);
    // "proposal ready (0.46 s)": the time's digits may differ.
    harness.snapshot_options(
        "annotate_synthetic_model_on_photos",
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(800),
    );
}
