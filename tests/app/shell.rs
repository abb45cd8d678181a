//! The app driven through egui_kittest: it shows the project's samples, their commands
//! and images, moves with N/P, and says so when an image cannot be shown.

use std::collections::BTreeMap;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_core::project::{Project, ProjectFile, Role};

use crate::common::app::{sample, shows, step_until};
use crate::common::project_file;

fn project(dir: &std::path::Path) -> Project {
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    image::RgbImage::from_pixel(160, 90, image::Rgb([90, 90, 90]))
        .save(images.join("img_val_0.jpg"))
        .unwrap();
    let file = ProjectFile {
        image_roots: BTreeMap::from([("main".into(), images.display().to_string())]),
        ..project_file("gui-test", &[("ann", &[Role::Annotator])])
    };
    let samples = [
        sample("s0", "img_val_0.jpg", "park behind the grey van"),
        sample("s1", "img_val_404.jpg", "follow the white car"),
    ];
    Project::create(&dir.join("p"), file, &samples).unwrap()
}

fn assert_shows(harness: &Harness<'_, RegsegApp>, text: &str) {
    assert!(shows(harness, text), "{text:?} is not shown");
}

#[test]
fn shows_command_and_image_then_a_clear_message_for_a_missing_image() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(|cc| RegsegApp::new(&cc.egui_ctx, project, "ann".into()));

    step_until(&mut harness, "image 160 x 90");
    assert_shows(&harness, "park behind the grey van");
    assert_shows(&harness, "referred object: vehicle.car");

    harness.key_press(egui::Key::N);
    step_until(&mut harness, "Cannot show this sample's image");
    assert_shows(&harness, "follow the white car");
    assert_shows(&harness, "img_val_404.jpg: image not found");
    assert_shows(&harness, "sample s1 (2/2)");

    // The queue still works after the failure: back to the first sample by clicking it.
    harness
        .get_by_label_contains("unannotated · val · Stop/Park · park behind the grey van")
        .click();
    step_until(&mut harness, "image 160 x 90");
    assert_shows(&harness, "sample s0 (1/2)");
}
