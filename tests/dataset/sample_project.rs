//! The embedded sample project (`dataset/sample/`) and the demo team that makes it
//! (`regseg synth --demo-project`).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use regseg_core::project::Project;
use regseg_core::sample_state::SampleState;
use regseg_synth::demo_project::{self, DemoConfig};
use regseg_synth::demo_team::{ANNOTATORS, MAINTAINER, REVIEWERS};
use regseg_synth::{ImageLayout, Split, SynthConfig, generate, generate_with_layout};
use regseg_workflow::verify::verify;
use regseg_workflow::{Decision, Verdict, Workflow};
use serde_json::Value;

const MAX_BYTES: u64 = 15 * 1024 * 1024;

fn sample_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("dataset/sample")
}

fn bytes_under(dir: &Path) -> u64 {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                bytes_under(&e.path())
            } else {
                e.metadata().unwrap().len()
            }
        })
        .sum()
}

/// Opens the project's workflow read-only and checks what every demo project must have:
/// a clean history and every state. Returns the project and workflow for further checks.
fn open_clean(dir: &Path) -> (Project, Workflow) {
    let project = Project::open(dir).unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    assert!(wf.state().ignored.is_empty(), "{:?}", wf.state().ignored);
    assert!(wf.problems().is_empty(), "{:?}", wf.problems());
    let report = verify(&project);
    assert!(report.is_clean(), "{}", report.to_text());
    // The committed sample was made before events were signed: verify says so, and only
    // that (a demo project built now is signed throughout).
    assert!(
        report
            .warnings
            .iter()
            .all(|w| w.message.starts_with("unsigned project")),
        "{}",
        report.to_text()
    );
    let states: BTreeSet<SampleState> = project
        .samples()
        .iter()
        .map(|s| wf.state().state_of(&s.token))
        .collect();
    assert_eq!(states, SampleState::ALL.into_iter().collect());
    (project, wf)
}

#[test]
fn the_committed_sample_opens_with_every_state_and_a_real_history() {
    let dir = sample_dir();
    let (project, wf) = open_clean(&dir);
    let n = project.samples().len();
    assert!(n >= 100, "{n} samples");
    let state = wf.state();
    let roster: BTreeSet<&str> = state.roster.keys().map(String::as_str).collect();
    let team: BTreeSet<&str> = ANNOTATORS
        .iter()
        .chain(&REVIEWERS)
        .chain([&MAINTAINER])
        .copied()
        .collect();
    assert_eq!(roster, team);

    let flows: Vec<_> = project
        .samples()
        .iter()
        .filter_map(|s| state.sample(&s.token))
        .collect();
    let latest_votes = |st: SampleState| -> Vec<usize> {
        flows
            .iter()
            .filter(|f| f.state == st)
            .filter_map(|f| f.latest().map(|r| r.votes.len()))
            .collect()
    };
    let in_review = latest_votes(SampleState::InReview);
    assert!(
        in_review.contains(&1) && in_review.contains(&2),
        "{in_review:?}"
    );

    let rework: Vec<_> = flows
        .iter()
        .filter(|f| f.state == SampleState::NeedsRework)
        .collect();
    assert!(!rework.is_empty());
    let mut pinned = false;
    for f in &rework {
        let last = f.latest().unwrap();
        assert_eq!(last.decision, Some(Decision::SentBack));
        let send_backs: Vec<_> = last
            .votes
            .iter()
            .filter(|v| v.verdict == Verdict::SendBack)
            .collect();
        assert!(send_backs.len() >= 2);
        assert!(send_backs.iter().all(|v| !v.comment.trim().is_empty()));
        pinned |= send_backs.iter().any(|v| !v.pins.is_empty());
    }
    assert!(pinned, "no send-back in a needs-rework round has pins");

    assert!(
        flows
            .iter()
            .any(|f| f.state == SampleState::Accepted && f.revisions.len() == 2),
        "no sample accepted after two rounds"
    );
    assert!(flows.iter().any(|f| !f.reopenings.is_empty()), "no reopen");
    assert!(
        flows.iter().any(|f| !f.category_changes.is_empty()),
        "no category override"
    );

    let unannotated = n - flows.iter().filter(|f| !f.revisions.is_empty()).count();
    assert!(
        (20..=40).contains(&(unannotated * 100 / n)),
        "{unannotated} of {n} unannotated"
    );
    let bytes = bytes_under(&dir);
    assert!(bytes <= MAX_BYTES, "dataset/sample is {bytes} bytes");
}

#[test]
fn a_tiny_demo_project_has_every_state() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("demo");
    let config = DemoConfig {
        scenes: 4,
        seed: 3,
        width: 320,
        height: 180,
    };
    let summary = demo_project::build(&config, &dir).unwrap();
    assert!(summary.synth.commands >= 8, "{:?}", summary.synth);
    let (project, _) = open_clean(&dir);
    assert_eq!(project.samples().len(), summary.synth.commands);
    // Rendered by the generator: the project records synthetic scenes.
    assert_eq!(
        project.file.imagery,
        Some(regseg_core::imagery::Imagery::Synthetic)
    );
    // Every command names its scene's one image, copied into the project.
    let images: BTreeSet<_> = project.samples().iter().map(|s| &s.image).collect();
    assert_eq!(images.len(), config.scenes);
    for s in project.samples() {
        assert!(project.image_path(s).is_file(), "{}", s.image);
    }
    // A second build into the same folder is refused before anything is rendered.
    let err = demo_project::build(&config, &dir).unwrap_err().to_string();
    assert!(err.contains("not empty"), "{err}");
}

/// The layout that keeps the sample small: one image per scene, named by every command on
/// it; everything else as the default layout writes it.
#[test]
fn one_image_per_scene_changes_only_the_image_files_and_names() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let config = SynthConfig {
        scenes: 3,
        seed: 5,
        width: 320,
        height: 180,
        split: Split::Val,
        overlays: false,
        roughness: None,
    };
    let per_command = generate(&config, a.path()).unwrap();
    let per_scene = generate_with_layout(&config, ImageLayout::PerScene, b.path()).unwrap();
    assert_eq!(per_command, per_scene);
    let read = |dir: &Path, name: &str| -> Value {
        serde_json::from_slice(&fs::read(dir.join(name)).unwrap()).unwrap()
    };
    let (ra, rb) = (
        read(a.path(), "val_commands.json"),
        read(b.path(), "val_commands.json"),
    );
    let (ca, cb) = (
        ra["commands"].as_array().unwrap(),
        rb["commands"].as_array().unwrap(),
    );
    let mut scenes: Vec<&str> = Vec::new();
    for (x, y) in ca.iter().zip(cb) {
        let (ix, iy) = (
            x["t2c_img"].as_str().unwrap(),
            y["t2c_img"].as_str().unwrap(),
        );
        // The same picture under either name.
        assert_eq!(
            fs::read(a.path().join("imgs").join(ix)).unwrap(),
            fs::read(b.path().join("imgs").join(iy)).unwrap()
        );
        let scene = y["scene_token"].as_str().unwrap();
        if scenes.last() != Some(&scene) {
            scenes.push(scene);
            assert_eq!(iy, format!("img_val_{}.jpg", scenes.len() - 1));
        }
        let (mut x, mut y) = (x.clone(), y.clone());
        x["t2c_img"] = Value::Null;
        y["t2c_img"] = Value::Null;
        assert_eq!(x, y);
    }
    assert_eq!(scenes.len(), config.scenes);
    assert_eq!(
        fs::read_dir(b.path().join("imgs")).unwrap().count(),
        config.scenes
    );
    let rnr = read(b.path(), "talk2car_w_rpn_no_duplicates.json");
    for (i, r) in cb.iter().enumerate() {
        assert_eq!(rnr["val"][i.to_string()]["img"], r["t2c_img"]);
        let mask = format!("masks/gt_img_ann_val_{i}.png");
        assert_eq!(
            fs::read(a.path().join(&mask)).unwrap(),
            fs::read(b.path().join(&mask)).unwrap()
        );
    }
}
