//! The Dashboard's Model tab on the real app: an evaluation on a worker equals
//! `regseg eval --json` for the same model and split; a worst sample opens in the
//! annotate view; "Use for pre-annotation" copies the model into the project and records
//! the choice as a settings event, which the annotate view's pre-annotation follows.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::{RegsegApp, View};
use regseg_core::project::Project;
use regseg_synth as synth;
use regseg_synth::SynthConfig;
use regseg_workflow::Workflow;
use regseg_workflow::trusted_code::TrustedCode;

use crate::common::app::open_app;
use crate::common::{ok, regseg, write_tiny_model};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A project of two synthetic scenes' commands (val split), every sample accepted, with a
/// small random model as its `models/preannotate.model`.
pub(crate) fn project(root: &Path) -> (PathBuf, PathBuf) {
    let va = root.join("synth-val");
    synth::generate(
        &SynthConfig {
            scenes: 2,
            seed: 12,
            width: 160,
            height: 90,
            split: synth::Split::Val,
            overlays: false,
            roughness: None,
        },
        &va,
    )
    .unwrap();
    let project = root.join("project");
    ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        s(&va.join("talk2car_w_rpn_no_duplicates.json")),
        "--images",
        s(&va.join("imgs")),
        "--out",
        s(&project),
        "--masks",
        "accepted",
        "--user",
        "max",
    ]));
    let model = project.join("models/preannotate.model");
    write_tiny_model(&model, &["park", "the", "car", "behind", "left"], 21);
    (project, model)
}

/// `regseg model compare --json` on the val split of `root`, its runs in `runs`.
fn model_compare(root: &Path, runs: &Path) -> std::process::Output {
    regseg(&[
        "model",
        "compare",
        "--project",
        s(root),
        "--split",
        "val",
        "--runs",
        s(runs),
        "--json",
    ])
}

fn step_while(harness: &mut Harness<'_, RegsegApp>, busy: impl Fn(&RegsegApp) -> bool) {
    for _ in 0..3000 {
        harness.step();
        if !busy(harness.state()) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the worker never answered");
}

#[test]
fn the_model_tab_equals_regseg_eval_and_sets_the_preannotation_model() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let (root, model) = project(dir.path());
    // Tall enough that the whole tab, the worst samples included, is on screen.
    let project = Project::open(&root).unwrap();
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1400.0, 2400.0))
        .build_eframe(move |cc| RegsegApp::new(&cc.egui_ctx, project, "max".into()));
    harness.state_mut().set_view(View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    // Model A defaults to the project's pre-annotation model, on the val split.
    harness.get_all_by_label("Evaluate").next().unwrap().click();
    step_while(&mut harness, |app| {
        app.dashboard().model_tab().evaluated(0).is_none()
    });
    harness.run_steps(2);
    let tab = harness.state().dashboard().model_tab();
    let ours = tab.evaluated(0).unwrap().clone();
    assert_eq!(ours.model, model);

    let json = ok(&regseg(&[
        "eval",
        "--model",
        s(&model),
        "--project",
        s(&root),
        "--split",
        "val",
        "--json",
        "--threads",
        "1",
    ]));
    let cli: serde_json::Value = serde_json::from_str(&json).unwrap();
    // The CLI's JSON holds the report's fields at its top level, with more beside them.
    // Through text both ways: serde_json's parser may round the last digit of a float.
    let report: serde_json::Value =
        serde_json::from_str(&serde_json::to_string(&ours.report).unwrap()).unwrap();
    for (key, value) in report.as_object().unwrap() {
        assert_eq!(&cli[key], value, "{key}");
    }
    let worst: Vec<String> = cli["worst_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["token"].as_str().unwrap().to_string())
        .collect();
    let ours_worst: Vec<String> = ours.worst.iter().map(|w| w.token.clone()).collect();
    assert_eq!(ours_worst, worst);
    let pgm = format!("{:.2}", ours.report.overall.pgm.unwrap());
    assert!(
        harness.query_all_by_label(&pgm).next().is_some(),
        "the table shows PGM {pgm}"
    );

    // The worst sample opens in the annotate view.
    if let Some(first) = worst.first() {
        harness.get_by_label(first).click();
        harness.run_steps(2);
        assert_eq!(harness.state().view(), View::Annotate);
        // Its image decodes on a worker: wait for the canvas.
        for _ in 0..500 {
            if harness.state().editing_token().is_some() {
                break;
            }
            harness.step();
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert_eq!(harness.state().editing_token(), Some(first.as_str()));
        harness.state_mut().set_view(View::Dashboard);
        harness.run_steps(2);
    }

    // Use it for pre-annotation: the model is copied under its content name and the
    // choice is an event in max's log.
    harness.get_by_label("Use for pre-annotation").click();
    harness.run_steps(2);
    let project = Project::open(&root).unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    let setting = wf
        .state()
        .settings
        .preannotation_model
        .clone()
        .expect("the setting was recorded");
    assert!(
        setting.path.starts_with("models/preannotate-"),
        "{setting:?}"
    );
    assert_eq!(
        std::fs::read(root.join(&setting.path)).unwrap(),
        std::fs::read(&model).unwrap()
    );
    let log = std::fs::read_to_string(root.join("events/max.jsonl")).unwrap();
    assert!(log.contains("preannotation_model"), "{log}");
    assert!(
        crate::common::app::shows(&harness, &format!("Pre-annotation uses {}", setting.path)),
        "the tab names the new model"
    );
}

/// A missing model file: the tab says which file and why; nothing is recorded.
#[test]
fn a_missing_model_is_named_in_the_tab() {
    let dir = tempfile::tempdir().unwrap();
    let (root, _) = project(dir.path());
    let mut harness = open_app(Project::open(&root).unwrap(), "max");
    harness.state_mut().set_view(View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    let missing = dir.path().join("nowhere.model");
    harness.get_by_label("Model B").click();
    harness.run_steps(1);
    harness
        .get_by_label("Model B")
        .type_text(missing.to_str().unwrap());
    harness.run_steps(2);
    harness.get_all_by_label("Evaluate").nth(1).unwrap().click();
    for _ in 0..3000 {
        harness.step();
        if crate::common::app::shows(&harness, "Model B: ") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(
        crate::common::app::shows(&harness, "nowhere.model: "),
        "the error names the file"
    );
    assert!(
        harness
            .state()
            .dashboard()
            .model_tab()
            .evaluated(1)
            .is_none()
    );
    let log = std::fs::read_to_string(root.join("events/max.jsonl")).unwrap_or_default();
    assert!(!log.contains("preannotation_model"));
}

/// TorchScript is code: a module is loaded only after the user says yes (asked once per
/// content, the yes remembered); Cancel loads nothing.
#[test]
fn a_torchscript_module_asks_once_before_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (root, _) = project(dir.path());
    // A zip archive is what TorchScript modules are; this one is never a real module.
    let module = dir.path().join("downloaded.pt");
    std::fs::write(&module, b"PK\x03\x04 not a real module").unwrap();
    let trusted = dir.path().join("trusted-code");
    let project = Project::open(&root).unwrap();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_eframe({
            let trusted = trusted.clone();
            move |cc| {
                let mut app = RegsegApp::new(&cc.egui_ctx, project, "max".into());
                app.set_trusted_code(TrustedCode::at(trusted));
                app
            }
        });
    harness.state_mut().set_view(View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    harness.get_by_label("Model B").click();
    harness.run_steps(1);
    harness
        .get_by_label("Model B")
        .type_text(module.to_str().unwrap());
    harness.run_steps(2);
    harness.get_all_by_label("Evaluate").nth(1).unwrap().click();
    crate::common::app::step_until(&mut harness, "loading it runs the code it contains");
    assert!(harness.query_by_label("Load and run it").is_some());
    assert!(
        !harness.state().dashboard().model_tab().busy(),
        "nothing started"
    );
    harness.get_by_label("Cancel").click();
    harness.run_steps(2);
    assert!(harness.query_by_label("Load and run it").is_none());
    assert!(!harness.state().dashboard().model_tab().busy());
    assert!(!trusted.exists(), "Cancel remembers nothing");
    // Yes loads it (this file is not a module: the tab says so, naming it).
    harness.get_all_by_label("Evaluate").nth(1).unwrap().click();
    crate::common::app::step_until(&mut harness, "Load and run it");
    harness.get_by_label("Load and run it").click();
    for _ in 0..3000 {
        harness.step();
        if trusted.exists() && !harness.state().dashboard().model_tab().busy() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run_steps(2);
    // Past the consent: the load itself fails (no sidecar), naming the file.
    assert!(
        crate::common::app::shows(&harness, "Model B: reading")
            && crate::common::app::shows(&harness, "downloaded.json"),
        "the load was tried, and its error names the file"
    );
    assert_eq!(std::fs::read_dir(&trusted).unwrap().count(), 1);
    // The yes is remembered for these bytes: the next Evaluate does not ask.
    harness.get_all_by_label("Evaluate").nth(1).unwrap().click();
    for _ in 0..200 {
        harness.step();
        assert!(harness.query_by_label("Load and run it").is_none());
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Training from the tab on the project's accepted samples: progress comes while it runs,
/// Cancel stops it with a checkpoint, Resume finishes it, and its best model can become
/// the pre-annotation model.
#[test]
fn train_from_the_tab_cancel_resume_and_use_it() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let tr = dir.path().join("synth-train");
    synth::generate(
        &SynthConfig {
            scenes: 2,
            seed: 14,
            width: 160,
            height: 90,
            split: synth::Split::Train,
            overlays: false,
            roughness: None,
        },
        &tr,
    )
    .unwrap();
    let root = dir.path().join("project");
    ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        s(&tr.join("talk2car_w_rpn_no_duplicates.json")),
        "--images",
        s(&tr.join("imgs")),
        "--out",
        s(&root),
        "--masks",
        "accepted",
        "--user",
        "max",
    ]));
    write_tiny_model(
        &root.join("models/preannotate.model"),
        &["park", "the", "car"],
        22,
    );
    let runs = dir.path().join("runs");
    let project = Project::open(&root).unwrap();
    let runs_root = runs.clone();
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1400.0, 2400.0))
        .build_eframe(move |cc| {
            let mut app = RegsegApp::new(&cc.egui_ctx, project, "max".into());
            app.dashboard_mut().model_tab_mut().set_runs_root(runs_root);
            app
        });
    harness.state_mut().set_view(View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    harness.get_by_label("Start training").click();
    let mut frames = 0;
    while !crate::common::app::shows(&harness, "batch loss") {
        harness.step();
        frames += 1;
        assert!(frames < 5000, "no batch came");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    harness.get_by_label("Cancel").click();
    step_while(&mut harness, |app| {
        app.dashboard().model_tab().training_busy()
    });
    harness.run_steps(2);
    assert!(
        crate::common::app::shows(&harness, "stopped (Resume goes on)"),
        "Cancel wrote a checkpoint"
    );
    harness.get_by_label("Resume").click();
    harness.run_steps(1);
    step_while(&mut harness, |app| {
        app.dashboard().model_tab().training_busy()
    });
    harness.run_steps(2);
    // Resume went on to the end (or to early stopping: the tiny model soon stops
    // improving).
    let outcome = harness
        .state()
        .dashboard()
        .model_tab()
        .training_outcome()
        .cloned()
        .expect("the run ended")
        .expect("the run succeeded");
    assert!(!outcome.interrupted, "{outcome:?}");
    assert!(outcome.epochs == 10 || outcome.early_stopped, "{outcome:?}");
    assert!(
        crate::common::app::shows(&harness, &format!("after {} epoch(s)", outcome.epochs)),
        "the tab says how the run ended"
    );
    harness.get_by_label("Use it for pre-annotation").click();
    harness.run_steps(2);
    let wf = Workflow::open(&Project::open(&root).unwrap(), None).unwrap();
    let setting = wf.state().settings.preannotation_model.clone().unwrap();
    let run_dirs: Vec<_> = std::fs::read_dir(runs.join("project"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(run_dirs.len(), 1, "one run, resumed in place");
    assert_eq!(
        std::fs::read(root.join(&setting.path)).unwrap(),
        std::fs::read(run_dirs[0].join("best.model")).unwrap()
    );
}

/// The comparison lists the shipped model, the project's models/ and its training runs'
/// best models, each row's numbers those of `regseg model compare --json` (which are
/// `regseg eval`'s); the leader is named against the shipped model, and a row's "Use for
/// pre-annotation" installs that model.
#[test]
fn the_comparison_shows_every_available_model_as_regseg_model_compare_does() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let (root, own) = project(dir.path());
    let runs = dir.path().join("runs");
    let project_runs = regseg_model::compare::project_runs(&runs, "project");
    let best = project_runs.join("20261224-120000/best.model");
    write_tiny_model(&best, &["park", "the", "car", "behind", "left"], 22);
    let project = Project::open(&root).unwrap();
    let mut harness = crate::common::app::builder()
        .with_size(egui::vec2(1400.0, 2400.0))
        .build_eframe(move |cc| RegsegApp::new(&cc.egui_ctx, project, "max".into()));
    harness
        .state_mut()
        .dashboard_mut()
        .model_tab_mut()
        .set_runs_root(runs);
    harness.state_mut().set_view(View::Dashboard);
    harness.run_steps(2);
    harness.get_by_label("Model").click();
    harness.run_steps(2);
    harness
        .get_by_label("Compare them on the accepted val samples")
        .click();
    harness.run_steps(1);
    step_while(&mut harness, |app| {
        app.dashboard().model_tab().comparison().busy()
    });
    harness.run_steps(2);
    let rows = harness
        .state()
        .dashboard()
        .model_tab()
        .comparison()
        .rows()
        .expect("the comparison finished")
        .to_vec();
    let paths: Vec<PathBuf> = rows.iter().map(|r| r.candidate.path.clone()).collect();
    assert_eq!(
        paths,
        [
            regseg_model::preannotate::shipped_demo_model(),
            own.clone(),
            best.clone()
        ]
    );
    assert_eq!(rows[2].candidate.found, "training run 20261224-120000");
    assert!(rows.iter().all(|r| r.error.is_none()), "{rows:?}");
    assert_eq!(rows[0].synthetic_only, Some(true));

    let json = ok(&model_compare(&root, &project_runs));
    let cli: serde_json::Value = serde_json::from_str(&json).unwrap();
    let models = cli["models"].as_array().unwrap();
    assert_eq!(models.len(), 3);
    for (r, m) in rows.iter().zip(models) {
        assert_eq!(m["candidate"]["path"], s(&r.candidate.path));
        // Through text both ways: serde_json's parser may round the last digit of a float.
        let ours: serde_json::Value =
            serde_json::from_str(&serde_json::to_string(&r.report).unwrap()).unwrap();
        assert_eq!(m["report"], ours, "{}", r.candidate.path.display());
    }
    let best_row = cli["best"].as_u64().unwrap() as usize;
    assert_eq!(
        regseg_model::compare::best(&rows),
        Some(best_row),
        "the same leader"
    );
    for r in &rows {
        let pgm = format!("{:.2}", r.report.as_ref().unwrap().overall.pgm.unwrap());
        assert!(
            harness.query_all_by_label(&pgm).next().is_some(),
            "the table shows PGM {pgm}"
        );
    }
    assert!(crate::common::app::shows(&harness, "pre-annotates now"));
    let lead = if best_row == 0 {
        "The shipped demo model leads".to_string()
    } else {
        format!(
            "leads: PGM {:.2} % against the shipped model's",
            rows[best_row].report.as_ref().unwrap().overall.pgm.unwrap()
        )
    };
    assert!(crate::common::app::shows(&harness, &lead), "{lead}");

    // The run's row (the second button: the project's own model pre-annotates now).
    harness
        .get_all_by_label("Use for pre-annotation")
        .nth(1)
        .unwrap()
        .click();
    harness.run_steps(2);
    let project = Project::open(&root).unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    let setting = wf.state().settings.preannotation_model.clone().unwrap();
    assert_eq!(
        std::fs::read(root.join(&setting.path)).unwrap(),
        std::fs::read(&best).unwrap()
    );
}

/// A shared models/ folder may hold anything: a file that is no model gets its error on
/// its row, naming it, the other models are still compared, and the command exits 1.
#[test]
fn a_broken_model_in_the_project_fails_its_row_only() {
    let dir = tempfile::tempdir().unwrap();
    let (root, _) = project(dir.path());
    std::fs::write(root.join("models/broken.model"), b"not a model").unwrap();
    let out = model_compare(&root, &dir.path().join("no-runs"));
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let models = cli["models"].as_array().unwrap();
    assert_eq!(models.len(), 3);
    let broken = models
        .iter()
        .find(|m| {
            m["candidate"]["path"]
                .as_str()
                .unwrap()
                .ends_with("broken.model")
        })
        .unwrap();
    assert!(broken["report"].is_null());
    assert!(
        broken["error"].as_str().unwrap().contains("broken.model"),
        "{broken}"
    );
    assert_eq!(models.iter().filter(|m| m["report"].is_object()).count(), 2);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("1 model(s) could not be evaluated"),
        "{stderr}"
    );
}
