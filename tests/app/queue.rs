//! The queue list follows the selection: a sample chosen by N or by a link from the
//! dashboard is scrolled into view (the list draws only the rows in view).

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_core::project::Role;

use crate::common::app::{make_project, open_app, sample, step_until};

/// Sixty samples on small grey images, sample `k` saying "go to marker k".
fn sixty(dir: &std::path::Path) -> regseg_core::project::Project {
    let grey = || image::RgbImage::from_pixel(32, 18, image::Rgb([90, 90, 90]));
    let samples = (0..60)
        .map(|k| {
            let s = sample(
                &format!("m{k:02}"),
                &format!("img_val_{k}.jpg"),
                &format!("go to marker {k}"),
            );
            (s, grey())
        })
        .collect();
    make_project(dir, &[("ann", &[Role::Annotator])], samples)
}

/// Whether the queue list drew the row of marker `k` (the header shows the command alone;
/// a row has it after the category).
fn row_drawn(harness: &Harness<'_, RegsegApp>, k: usize) -> bool {
    let text = format!(" · go to marker {k}");
    harness
        .query_all(
            egui_kittest::kittest::By::new()
                .predicate(move |n| n.label().is_some_and(|l| l.ends_with(&text))),
        )
        .next()
        .is_some()
}

#[test]
fn the_queue_scrolls_to_a_sample_selected_elsewhere() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = open_app(sixty(dir.path()), "ann");
    step_until(&mut harness, "image 32 x 18");
    assert!(row_drawn(&harness, 0));
    assert!(!row_drawn(&harness, 50), "row 50 is out of view at first");
    // A worst-sample link (or `--sample`) opens sample 50.
    harness.state_mut().open_sample("m50");
    step_until(&mut harness, "sample m50");
    harness.step();
    assert!(
        row_drawn(&harness, 50),
        "the list scrolled to the selected row"
    );
    // N steps on; the row stays in view with it, and back at the top after P's.
    for _ in 0..5 {
        harness.key_press(egui::Key::N);
        harness.step();
    }
    step_until(&mut harness, "sample m55");
    harness.step();
    assert!(row_drawn(&harness, 55));
    harness.state_mut().open_sample("m01");
    step_until(&mut harness, "sample m01");
    harness.step();
    assert!(row_drawn(&harness, 1), "and back up");
}
