//! The start screen driven through egui_kittest: switching to another project as one of
//! its roster members, and creating a project from a real Talk2Car command file.

use egui::accesskit::Role as A11y;
use egui_kittest::kittest::{NodeT, Queryable};
use regseg_core::project::Role;

use crate::common::app::{make_project, open_app, sample, shows, step_until};

fn one_sample_project(dir: &std::path::Path, name: &str, member: &str) -> std::path::PathBuf {
    let img = image::RgbImage::from_pixel(32, 18, image::Rgb([80, 80, 80]));
    let p = make_project(
        &dir.join(name),
        &[(member, &[Role::Annotator])],
        vec![(
            sample(&format!("{name}-0"), "img_val_0.jpg", "turn left here"),
            img,
        )],
    );
    p.root().to_path_buf()
}

fn type_into(
    harness: &mut egui_kittest::Harness<'_, regseg_app::RegsegApp>,
    label: &str,
    text: &str,
) {
    harness
        .get_by_role_and_label(A11y::TextInput, label)
        .click();
    harness.run_steps(2);
    // Select what is there, so typing replaces it.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.run_steps(1);
    harness
        .get_by_role_and_label(A11y::TextInput, label)
        .type_text(text);
    harness.run_steps(2);
}

/// The roster is `project.json`'s as changed by `roster` events since: a member a
/// maintainer added later is offered, and one whose roles were all taken away is not.
#[test]
fn the_start_screen_offers_the_roster_as_the_logs_leave_it() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::RgbImage::from_pixel(32, 18, image::Rgb([80, 80, 80]));
    let root = make_project(
        &dir.path().join("team"),
        &[("max", &[Role::Maintainer])],
        vec![(sample("team-0", "img_val_0.jpg", "turn left here"), img)],
    )
    .root()
    .to_path_buf();
    {
        let project = regseg_core::project::Project::open(&root).unwrap();
        let mut wf = regseg_workflow::Workflow::open(&project, Some("max")).unwrap();
        wf.set_roster("max", vec![Role::Annotator, Role::Maintainer])
            .unwrap();
        wf.set_roster("bo", vec![Role::Annotator]).unwrap();
        wf.set_roster("cy", vec![Role::Reviewer]).unwrap();
        wf.set_roster("cy", vec![]).unwrap();
    }
    let mut harness = open_app(regseg_core::project::Project::open(&root).unwrap(), "max");
    step_until(&mut harness, "sample team-0");
    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "Roster member");
    harness
        .get_by_role_and_label(A11y::ComboBox, "Roster member")
        .click();
    harness.run_steps(2);
    assert!(
        harness.query_by_label("bo").is_some(),
        "added by a roster event"
    );
    assert!(
        harness.query_by_label("cy").is_none(),
        "all roles taken away"
    );
    harness.get_by_label("bo").click();
    harness.run_steps(2);
    harness.get_by_label("Open").click();
    step_until(&mut harness, "user bo");
}

#[test]
fn the_start_screen_opens_another_project_as_a_roster_member() {
    let dir = tempfile::tempdir().unwrap();
    let first = one_sample_project(dir.path(), "first", "ann");
    let second = one_sample_project(dir.path(), "second", "bo");
    let mut harness = open_app(regseg_core::project::Project::open(&first).unwrap(), "ann");
    let prefs_path = dir.path().join("prefs.json");
    harness.state_mut().remember_in(prefs_path.clone());
    step_until(&mut harness, "sample first-0");

    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "Open a project");
    assert!(
        shows(&harness, "Recent: p"),
        "the first project is listed as recent"
    );
    type_into(
        &mut harness,
        "Project folder",
        &second.display().to_string(),
    );
    // Open waits for a roster member of that project (read on a worker thread).
    step_until(&mut harness, "Roster member");
    harness
        .get_by_role_and_label(A11y::ComboBox, "Roster member")
        .click();
    harness.run_steps(2);
    harness.get_by_label("bo").click();
    harness.run_steps(2);
    harness.get_by_label("Open").click();
    step_until(&mut harness, "sample second-0");
    assert!(shows(&harness, "user bo"));
    // Remembered: the second project is now the last one, with its user.
    let (prefs, warning) = regseg_app::prefs::Prefs::load(&prefs_path);
    assert!(warning.is_none());
    let second = second.canonicalize().unwrap();
    assert_eq!(prefs.last_project.as_deref(), Some(second.as_path()));
    assert_eq!(prefs.user_for(&second), Some("bo"));
    assert_eq!(prefs.recent.len(), 2);
}

#[test]
fn the_start_screen_imports_talk2car_commands_into_a_new_project() {
    let dir = tempfile::tempdir().unwrap();
    let first = one_sample_project(dir.path(), "first", "ann");
    let mut harness = open_app(regseg_core::project::Project::open(&first).unwrap(), "ann");
    step_until(&mut harness, "sample first-0");
    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "New project from a Talk2Car import");

    let commands = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/talk2car/test_commands.json");
    let out = dir.path().join("imported");
    type_into(
        &mut harness,
        "Commands JSON",
        &commands.display().to_string(),
    );
    type_into(
        &mut harness,
        "Images folder",
        &dir.path().join("imgs").display().to_string(),
    );
    type_into(
        &mut harness,
        "New project folder",
        &out.display().to_string(),
    );
    harness.get_by_label("Import").click();
    step_until(&mut harness, "imported into");
    let project = regseg_core::project::Project::open(&out).unwrap();
    assert_eq!(project.samples().len(), 2447);
    // The importer is the new project's first roster member; open it as them.
    step_until(&mut harness, "Roster member");
    harness
        .get_by_role_and_label(A11y::ComboBox, "Roster member")
        .click();
    harness.run_steps(2);
    harness.get_by_label("ann").click();
    harness.run_steps(2);
    harness.get_by_label("Open").click();
    step_until(&mut harness, "2447 samples");
}

/// A worker that panics ends as an error on screen, not as a spinner that never stops;
/// the screen stays usable (Import can be pressed again).
#[test]
fn an_import_worker_that_panics_shows_an_error_instead_of_spinning() {
    let dir = tempfile::tempdir().unwrap();
    let first = one_sample_project(dir.path(), "first", "ann");
    let mut harness = open_app(regseg_core::project::Project::open(&first).unwrap(), "ann");
    step_until(&mut harness, "sample first-0");
    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "New project from a Talk2Car import");
    harness
        .state_mut()
        .start_screen_mut()
        .expect("the start screen is open")
        .set_import_runner(|_| panic!("the importer fell over"));
    for (label, text) in [
        ("Commands JSON", "commands.json"),
        ("Images folder", "imgs"),
        ("New project folder", "out"),
    ] {
        type_into(&mut harness, label, text);
    }
    harness.get_by_label("Import").click();
    step_until(
        &mut harness,
        "import failed: the import worker failed: the importer fell over",
    );
    assert!(
        !shows(&harness, "importing…"),
        "the spinner stops with the error"
    );
    assert!(
        !harness
            .get_by_label("Import")
            .accesskit_node()
            .is_disabled(),
        "Import can be tried again"
    );
}

/// The brush size is remembered with the other preferences: left at 15 in one run, it is
/// 15 in the next.
#[test]
fn the_brush_size_is_remembered_between_runs() {
    let dir = tempfile::tempdir().unwrap();
    let root = one_sample_project(dir.path(), "first", "ann");
    let prefs_path = dir.path().join("prefs.json");
    let mut harness = open_app(regseg_core::project::Project::open(&root).unwrap(), "ann");
    harness.state_mut().remember_in(prefs_path.clone());
    step_until(&mut harness, "sample first-0");
    for _ in 0..3 {
        harness.key_press(egui::Key::CloseBracket);
    }
    harness.step();
    let radius = harness.state().tools().radius;
    assert_eq!(radius, 16.0, "8 -> 10 -> 13 -> 16");
    eframe::App::on_exit(harness.state_mut());
    drop(harness);
    let (prefs, _) = regseg_app::prefs::Prefs::load(&prefs_path);
    assert_eq!(prefs.brush_radius, Some(radius));

    let mut harness = open_app(regseg_core::project::Project::open(&root).unwrap(), "ann");
    assert_eq!(harness.state().tools().radius, 8.0, "no prefs: the default");
    harness.state_mut().remember_in(prefs_path);
    assert_eq!(harness.state().tools().radius, radius);
}
