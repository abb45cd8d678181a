//! Fixtures for the app tests: a sample with a box, and waiting for text to show.
//! Every app test runs with `REGSEG_HOME` in a temporary folder of its own binary (keys,
//! proposals, prefs, the sample project's copy): nothing is written to the user's data
//! home.

use std::sync::OnceLock;
use std::time::Duration;

use egui_kittest::Harness;
use egui_kittest::kittest::{By, Queryable};
use regseg_app::RegsegApp;
use regseg_core::sample::{Box2d, Sample, Split};

/// Points `REGSEG_HOME` at a temporary folder, once per test binary, before the first
/// project or window of a test is made (every fixture below calls it).
pub fn isolated_home() {
    static HOME: OnceLock<tempfile::TempDir> = OnceLock::new();
    HOME.get_or_init(|| {
        let home = tempfile::tempdir().expect("a temporary data home");
        // SAFETY: set once, under the OnceLock, before any test of this binary builds a
        // project or a window (the only readers of the variable).
        unsafe { std::env::set_var("REGSEG_HOME", home.path()) };
        home
    });
}

/// A harness builder for the app (the data home isolated first).
pub fn builder() -> egui_kittest::HarnessBuilder<RegsegApp> {
    isolated_home();
    Harness::builder()
}

/// A validation sample with a box around a car.
pub fn sample(token: &str, image: &str, command: &str) -> Sample {
    Sample {
        box2d: Some(Box2d {
            x: 10.0,
            y: 10.0,
            w: 30.0,
            h: 20.0,
        }),
        object_class: Some("vehicle.car".into()),
        ..Sample::new(token, Split::Val, image, command)
    }
}

/// Whether any node's label or value (the text of a plain label) contains `text`.
pub fn shows(harness: &Harness<'_, RegsegApp>, text: &str) -> bool {
    harness
        .query_all(By::new().predicate(move |n| {
            n.label().is_some_and(|l| l.contains(text))
                || n.value().is_some_and(|v| v.contains(text))
        }))
        .next()
        .is_some()
}

/// Steps the UI until `text` shows, waiting for worker threads: up to 30 s, since a
/// loaded CI machine runs the workers of several tests at once on two cores.
pub fn step_until(harness: &mut Harness<'_, RegsegApp>, text: &str) {
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while std::time::Instant::now() < deadline {
        harness.step();
        if shows(harness, text) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("{text:?} never appeared in 30 s");
}

/// A project in `dir/p` whose images (under `dir/images`) are given with the samples.
pub fn make_project(
    dir: &std::path::Path,
    roster: &[(&str, &[regseg_core::project::Role])],
    samples: Vec<(Sample, image::RgbImage)>,
) -> regseg_core::project::Project {
    use regseg_core::project::{Project, ProjectFile};
    isolated_home();
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    for (s, img) in &samples {
        img.save(images.join(&s.image)).unwrap();
    }
    let file = ProjectFile {
        image_roots: std::collections::BTreeMap::from([(
            "main".into(),
            images.display().to_string(),
        )]),
        ..super::project_file("app-test", roster)
    };
    let samples: Vec<Sample> = samples.into_iter().map(|(s, _)| s).collect();
    Project::create(&dir.join("p"), file, &samples).unwrap()
}

/// The app on `project` as `user`, in a window of 1200 x 800 points.
pub fn open_app(project: regseg_core::project::Project, user: &str) -> Harness<'static, RegsegApp> {
    let user = user.to_string();
    builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(move |cc| RegsegApp::new(&cc.egui_ctx, project, user))
}

/// Two samples on plain grey 160 x 90 images (`s0` "park behind the grey van", `s1`
/// "follow the white car"), with `roster`.
pub fn two_grey_samples(
    dir: &std::path::Path,
    roster: &[(&str, &[regseg_core::project::Role])],
) -> regseg_core::project::Project {
    let grey = || image::RgbImage::from_pixel(160, 90, image::Rgb([90, 90, 90]));
    make_project(
        dir,
        roster,
        vec![
            (
                sample("s0", "img_val_0.jpg", "park behind the grey van"),
                grey(),
            ),
            (
                sample("s1", "img_val_1.jpg", "follow the white car"),
                grey(),
            ),
        ],
    )
}

/// Steps until the shown sample's superpixels are computed and the click tool's context
/// built from them (worker threads), so what is drawn (the superpixel and click tools
/// enabled) does not depend on how fast they were.
pub fn wait_for_superpixels(harness: &mut Harness<'_, RegsegApp>) {
    for _ in 0..1000 {
        harness.step();
        if harness.state().superpixels().is_some() && harness.state().click_idle() {
            harness.step();
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the superpixels never came");
}

/// A working copy of the repository's sample project in `dir`.
pub fn sample_copy(dir: &std::path::Path) -> regseg_core::project::Project {
    isolated_home();
    let root = regseg_workflow::sample_project::ensure_working_copy(
        &regseg_workflow::sample_project::bundled_dir(),
        &dir.join("sample-project"),
    )
    .unwrap();
    regseg_core::project::Project::open(&root).unwrap()
}
