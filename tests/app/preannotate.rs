//! Pre-annotation in the annotate view, on the real app: M asks the model while frames
//! keep coming, the heatmap and threshold show, U takes the proposal as the mask (one
//! undo step), the submit records the model; Cancel keeps no half result; a broken
//! model file says which file and why.

use std::path::Path;

use egui::Key;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_app::proposals::mask_from;
use regseg_core::project::{Project, Role};
use regseg_core::proposal_cache::ProposalCache;
use regseg_model::preannotate::image_hash;
use regseg_workflow::trusted_code::TrustedCode;

use crate::common::app::{shows, step_until, two_grey_samples};
use crate::common::write_tiny_model;

/// A small TBM (random weights, seeded) as the project's pre-annotation model.
fn write_model(project_root: &Path) -> String {
    let words = [
        "park", "behind", "the", "grey", "van", "follow", "white", "car",
    ];
    write_tiny_model(&project_root.join("models/preannotate.model"), &words, 11)
}

fn app(project: Project, cache: &Path) -> Harness<'static, RegsegApp> {
    let cache = cache.to_path_buf();
    crate::common::app::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "ann".into());
            app.set_proposal_cache(cache);
            app
        })
}

fn project(dir: &Path) -> Project {
    two_grey_samples(dir, &[("ann", &[Role::Annotator])])
}

#[test]
fn m_proposes_u_takes_it_and_the_submit_records_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let digest = write_model(&root);
    let cache_dir = dir.path().join("proposals");
    let mut harness = app(project, &cache_dir);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    // The UI keeps drawing while the worker runs: frames are stepped one by one.
    let mut frames = 0;
    while !shows(&harness, "proposal ready") {
        harness.step();
        frames += 1;
        assert!(frames < 3000, "no proposal");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(frames >= 1);
    assert!(shows(&harness, "threshold"));
    // The proposal went to the cache the CLI fills too.
    let p = Project::open(&root).unwrap();
    let s0 = p.sample("s0").unwrap();
    let bytes = std::fs::read(p.image_path(s0)).unwrap();
    let cache = ProposalCache::new(&cache_dir, &digest);
    let map = cache.get(&image_hash(&bytes), &s0.command).expect("cached");
    harness.key_press(Key::U);
    harness.step();
    let taken = harness.state().current_mask().unwrap().clone();
    let expected = mask_from(&map, 0.5, 160, 90);
    let differ = taken
        .as_bytes()
        .iter()
        .zip(expected.as_bytes())
        .filter(|(a, b)| a != b)
        .count();
    // The cache holds the map in 1/255 steps: a pixel right at the threshold may differ.
    assert!(differ <= 160 * 90 / 100, "{differ} pixels differ");
    harness.get_by_label("Submit").click();
    step_until(&mut harness, "submitted revision 1 of s0");
    let log = std::fs::read_to_string(root.join("events/ann.jsonl")).unwrap();
    let submit: serde_json::Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
    assert_eq!(submit["source"]["type"], "model", "{submit}");
    assert_eq!(submit["source"]["id"], digest.as_str());
    assert_eq!(submit["source"]["edited"], 0.0);
    assert_eq!(submit["source"]["threshold"], 0.5);
    // The next sample was asked for ahead: its proposal shows without pressing M.
    harness.key_press(Key::N);
    step_until(&mut harness, "sample s1");
    step_until(&mut harness, "proposal ready");
}

#[test]
fn cancel_keeps_no_half_result_and_a_broken_model_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    write_model(&root);
    let cache_dir = dir.path().join("proposals");
    let mut harness = app(project, &cache_dir);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    harness.step();
    harness.get_by_label("Cancel").click();
    step_until(&mut harness, "pre-annotation cancelled");
    for _ in 0..100 {
        harness.step();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(!shows(&harness, "proposal ready"));
    harness.key_press(Key::U);
    step_until(&mut harness, "no proposal for this sample yet");
    assert_eq!(
        harness.state().current_mask().unwrap().count_foreground(),
        0
    );
    drop(harness);

    // A project whose model file is corrupt: the app says which file and why.
    std::fs::write(root.join("models/preannotate.model"), b"not a model").unwrap();
    let mut harness = app(Project::open(&root).unwrap(), &dir.path().join("p2"));
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "pre-annotation failed");
    assert!(shows(&harness, "preannotate.model"));
}

/// A model file whose vocabulary does not fit its embedding (one word dropped from the
/// header): the app names the file and the vocabulary, and nothing is proposed or saved.
#[test]
fn a_model_of_another_vocabulary_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    write_model(&root);
    let path = root.join("models/preannotate.model");
    let bytes = std::fs::read(&path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let meta = header["__metadata__"]["regseg.vocabulary"]
        .as_str()
        .unwrap();
    let mut vocab: serde_json::Value = serde_json::from_str(meta).unwrap();
    vocab["words"].as_array_mut().unwrap().pop();
    header["__metadata__"]["regseg.vocabulary"] = vocab.to_string().into();
    let new_header = header.to_string().into_bytes();
    let mut out = (new_header.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&new_header);
    out.extend_from_slice(&bytes[8 + n..]);
    std::fs::write(&path, out).unwrap();
    let cache_dir = dir.path().join("proposals");
    let mut harness = app(Project::open(&root).unwrap(), &cache_dir);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "pre-annotation failed");
    assert!(shows(&harness, "preannotate.model"));
    assert!(
        shows(&harness, "vocabulary"),
        "the message says what does not fit"
    );
    assert!(
        !cache_dir.exists() || std::fs::read_dir(&cache_dir).unwrap().next().is_none(),
        "nothing was cached"
    );
    // The CLI says the same and writes nothing.
    let out = crate::common::regseg(&[
        "preannotate",
        root.to_str().unwrap(),
        "--model",
        path.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("preannotate.model") && err.contains("vocabulary"),
        "{err}"
    );
}

/// The project's own `models/` is shared and may be hostile: a TorchScript module there
/// (named by the setting or found as `models/preannotate.model`) runs only after the
/// user's yes, asked once per content; Cancel loads nothing.
#[test]
fn a_torchscript_module_in_the_project_asks_once_before_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    std::fs::create_dir_all(root.join("models")).unwrap();
    // A zip archive, as TorchScript modules are; never a real module.
    std::fs::write(
        root.join("models/preannotate.model"),
        b"PK\x03\x04 not a real module",
    )
    .unwrap();
    let trusted = dir.path().join("trusted-code");
    let open = |project: Project| {
        let (cache, trusted) = (dir.path().join("proposals"), trusted.clone());
        Harness::builder()
            .with_size(egui::vec2(1200.0, 800.0))
            .build_eframe(move |cc| {
                let mut app = RegsegApp::new(&cc.egui_ctx, project, "ann".into());
                app.set_proposal_cache(cache);
                app.set_trusted_code(TrustedCode::at(trusted));
                app
            })
    };
    let mut harness = open(project);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "loading it runs the code it contains");
    assert!(shows(&harness, "preannotate.model"));
    harness.get_by_label("Cancel").click();
    harness.run_steps(2);
    assert!(harness.query_by_label("Load and run it").is_none());
    assert!(!trusted.exists(), "Cancel remembers nothing");
    harness.key_press(Key::M);
    step_until(&mut harness, "Load and run it");
    harness.get_by_label("Load and run it").click();
    step_until(&mut harness, "pre-annotation failed");
    // Past the consent: what fails now is the load itself (this module has no sidecar).
    assert!(
        shows(&harness, "the JSON beside a TorchScript module"),
        "it was loaded"
    );
    assert_eq!(std::fs::read_dir(&trusted).unwrap().count(), 1);
    drop(harness);
    // Remembered: another window loads the same bytes without asking.
    let mut harness = open(Project::open(&root).unwrap());
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "pre-annotation failed");
    assert!(harness.query_by_label("Load and run it").is_none());
}

/// What U would take is outlined whenever the proposal is shown: at a low threshold the
/// heat (its alpha follows the probability) is too faint to see, the outline is not. The
/// window is rendered and the outline's pixels read back.
#[test]
fn the_region_u_takes_is_outlined_over_the_heat() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    let root = project.root().to_path_buf();
    let digest = write_model(&root);
    let cache_dir = dir.path().join("proposals");
    // A proposal already on disk: a square of p = 0.6 (columns and rows 4..12 of 16).
    let s0 = project.sample("s0").unwrap().clone();
    let bytes = std::fs::read(project.image_path(&s0)).unwrap();
    let mut values = vec![0.02f32; 16 * 16];
    for y in 4..12 {
        for x in 4..12 {
            values[y * 16 + x] = 0.6;
        }
    }
    let map = regseg_core::proposal_cache::ProbabilityMap { size: 16, values };
    ProposalCache::new(&cache_dir, &digest)
        .put(&image_hash(&bytes), &s0.command, &map)
        .unwrap();
    let mut harness = app(project, &cache_dir);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "proposal ready (cached)");
    harness.step();
    let t = harness.state().canvas_transform().unwrap();
    let shot = harness.render().expect("the window renders");
    let ppp = harness.ctx.pixels_per_point();
    let pixel = |x: f32, y: f32| {
        let p = t.to_screen(egui::pos2(x, y));
        let px = shot.get_pixel((p.x * ppp) as u32, (p.y * ppp) as u32).0;
        [px[0], px[1], px[2]]
    };
    let white = |c: [u8; 3]| c.iter().all(|&v| v > 225);
    // The square covers image columns 40..120 and rows 23..68: its edge is outlined.
    let edge = pixel(40.5, 45.5);
    assert!(white(edge), "the left edge is outlined: {edge:?}");
    let top = pixel(80.5, 22.5);
    assert!(white(top), "the top edge is outlined: {top:?}");
    let inside = pixel(80.5, 45.5);
    assert!(!white(inside), "inside shows the heat: {inside:?}");
    let outside = pixel(10.5, 10.5);
    assert!(!white(outside), "outside is the image: {outside:?}");
}

/// "took the model's proposal …; Ctrl+Z undoes it" is true until that Ctrl+Z: it goes
/// with it (and with the next stroke when there is none).
#[test]
fn the_proposal_message_goes_with_its_undo() {
    let dir = tempfile::tempdir().unwrap();
    let project = project(dir.path());
    write_model(project.root());
    let cache_dir = dir.path().join("proposals");
    let mut harness = app(project, &cache_dir);
    step_until(&mut harness, "image 160 x 90");
    harness.key_press(Key::M);
    step_until(&mut harness, "proposal ready");
    harness.key_press(Key::U);
    step_until(&mut harness, "took the model's proposal");
    harness.step();
    assert!(shows(&harness, "Ctrl+Z undoes it"), "said while it holds");
    harness.key_press_modifiers(egui::Modifiers::COMMAND, Key::Z);
    harness.step();
    harness.step();
    assert!(
        !shows(&harness, "Ctrl+Z undoes it"),
        "gone once undone: the mask is empty again"
    );
    assert_eq!(
        harness.state().current_mask().unwrap().count_foreground(),
        0
    );
}

/// The project's model, saying it learned from `imagery` alone; the project's record of
/// its own images set to `project_imagery`.
pub(crate) fn honest_setup(
    dir: &Path,
    model_imagery: regseg_core::imagery::Imagery,
    project_imagery: regseg_core::imagery::Imagery,
) -> Project {
    use regseg_model::model_file::Model;
    use regseg_text::model_header::TrainedOn;
    let project = project(dir);
    let root = project.root().to_path_buf();
    write_model(&root);
    let path = root.join("models/preannotate.model");
    let mut model = Model::load(&path, tch::Device::Cpu).unwrap();
    model.provenance.trained_on = Some(vec![TrainedOn {
        data: "RNR folders synth-train".into(),
        imagery: Some(model_imagery),
    }]);
    model.save(&path).unwrap();
    let file = root.join("project.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    json["imagery"] = serde_json::to_value(project_imagery).unwrap();
    std::fs::write(&file, json.to_string()).unwrap();
    Project::open(&root).unwrap()
}

const SYNTHETIC_ONLY: &str = "This model learned only from synthetic scenes";

#[test]
fn a_synthetic_only_model_on_a_photo_project_says_so_with_its_proposals() {
    use regseg_core::imagery::Imagery;
    let dir = tempfile::tempdir().unwrap();
    let project = honest_setup(dir.path(), Imagery::Synthetic, Imagery::Photos);
    let mut harness = app(project, &dir.path().join("proposals"));
    step_until(&mut harness, "image 160 x 90");
    assert!(!shows(&harness, SYNTHETIC_ONLY));
    harness.key_press(Key::M);
    step_until(&mut harness, SYNTHETIC_ONLY);
    assert!(shows(&harness, "this project's images are photos"));
    assert!(shows(
        &harness,
        "synthetic scenes (RNR folders synth-train)"
    ));
    step_until(&mut harness, "proposal ready");
}

#[test]
fn no_notice_where_the_model_has_seen_such_images() {
    use regseg_core::imagery::Imagery;
    for (model, project_imagery) in [
        (Imagery::Synthetic, Imagery::Synthetic),
        (Imagery::Photos, Imagery::Photos),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let project = honest_setup(dir.path(), model, project_imagery);
        let mut harness = app(project, &dir.path().join("proposals"));
        step_until(&mut harness, "image 160 x 90");
        harness.key_press(Key::M);
        step_until(&mut harness, "proposal ready");
        assert!(
            !shows(&harness, SYNTHETIC_ONLY),
            "{model:?} on {project_imagery:?}"
        );
    }
}
