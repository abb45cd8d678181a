//! The app driven through egui_kittest: it shows the project's samples, their commands
//! and images, moves with N/P, and says so when an image cannot be shown.

use std::collections::BTreeMap;
use std::time::Duration;

use egui_kittest::Harness;
use egui_kittest::kittest::{By, Queryable};
use regseg::app::RegsegApp;
use regseg::core::category;
use regseg::core::project::{Member, Project, ProjectFile, Role, SCHEMA_VERSION, Settings};
use regseg::core::sample::{Box2d, Sample, Split};

fn sample(token: &str, image: &str, command: &str) -> Sample {
    Sample {
        token: token.into(),
        split: Split::Val,
        image: image.into(),
        image_root: None,
        image_size: None,
        command: command.into(),
        box2d: Some(Box2d {
            x: 10.0,
            y: 10.0,
            w: 30.0,
            h: 20.0,
        }),
        box3d: None,
        object_class: Some("vehicle.car".into()),
        nuscenes: Default::default(),
        rnr_index: None,
        proposals: vec![],
        suggested_category: category::suggest(command).category,
    }
}

fn project(dir: &std::path::Path) -> Project {
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    image::RgbImage::from_pixel(160, 90, image::Rgb([90, 90, 90]))
        .save(images.join("img_val_0.jpg"))
        .unwrap();
    let file = ProjectFile {
        schema_version: SCHEMA_VERSION,
        name: "gui-test".into(),
        created: "2026-12-13T00:00:00Z".into(),
        settings: Settings::default(),
        roster: vec![Member {
            name: "ann".into(),
            roles: vec![Role::Annotator],
        }],
        image_roots: BTreeMap::from([("main".into(), images.display().to_string())]),
    };
    let samples = [
        sample("s0", "img_val_0.jpg", "park behind the grey van"),
        sample("s1", "img_val_404.jpg", "follow the white car"),
    ];
    Project::create(&dir.join("p"), file, &samples).unwrap()
}

/// Whether any node's label or value (the text of a plain label) contains `text`.
fn shows(harness: &Harness<'_, RegsegApp>, text: &str) -> bool {
    harness
        .query_all(By::new().predicate(move |n| {
            n.label().is_some_and(|l| l.contains(text))
                || n.value().is_some_and(|v| v.contains(text))
        }))
        .next()
        .is_some()
}

/// Steps the UI until `text` shows, waiting for worker threads.
fn step_until(harness: &mut Harness<'_, RegsegApp>, text: &str) {
    for _ in 0..300 {
        harness.step();
        if shows(harness, text) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("{text:?} never appeared");
}

fn assert_shows(harness: &Harness<'_, RegsegApp>, text: &str) {
    assert!(shows(harness, text), "{text:?} is not shown");
}

#[test]
fn shows_command_and_image_then_a_clear_message_for_a_missing_image() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(|cc| RegsegApp::new(&cc.egui_ctx, project, "ann".into()));

    step_until(&mut harness, "image 160 x 90");
    assert_shows(&harness, "park behind the grey van");
    assert_shows(&harness, "suggested category: Stop/Park");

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
