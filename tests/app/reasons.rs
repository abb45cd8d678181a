//! A greyed-out control says why on hover: the tools and Undo in a view that cannot be
//! edited, Undo with nothing to undo, the start screen's Import with what is missing.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::RegsegApp;
use regseg_core::project::Role;

use crate::common::app::{open_app, shows, step_until, two_grey_samples};

fn hover(harness: &mut Harness<'_, RegsegApp>, label: &str) {
    harness.get_by_label(label).hover();
    // Tooltips wait a moment before they show.
    harness.run_steps(60);
}

#[test]
fn the_tools_and_undo_say_why_they_are_greyed_out() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(
        dir.path(),
        &[("ann", &[Role::Annotator]), ("rev", &[Role::Reviewer])],
    );
    let root = project.root().to_path_buf();
    let mut harness = open_app(project, "rev");
    // A reviewer lands in Review; this is about the Annotate view.
    harness.state_mut().set_view(regseg_app::View::Annotate);
    step_until(&mut harness, "image 160 x 90");
    hover(&mut harness, "Brush");
    assert!(shows(&harness, "rev is not an annotator"), "Brush says why");
    hover(&mut harness, "Undo");
    assert!(shows(&harness, "rev is not an annotator"), "Undo says why");
    drop(harness);

    let mut harness = open_app(regseg_core::project::Project::open(&root).unwrap(), "ann");
    step_until(&mut harness, "image 160 x 90");
    hover(&mut harness, "Undo");
    assert!(shows(&harness, "nothing to undo"));
}

#[test]
fn import_names_what_is_still_to_choose() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(dir.path(), &[("ann", &[Role::Annotator])]);
    let mut harness = open_app(project, "ann");
    step_until(&mut harness, "image 160 x 90");
    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "New project from a Talk2Car import");
    hover(&mut harness, "Import");
    assert!(shows(
        &harness,
        "choose the commands JSON, the images folder, the new project folder"
    ));
}

/// Browse… on a desktop without a file chooser (no session bus, so no portal: a bare X
/// server, CI) says so in the window and where the path goes instead, not only on stderr.
#[test]
fn browse_without_a_file_chooser_says_so_in_the_window() {
    if std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some() {
        // A desktop session: a real dialog would open and wait for a person.
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(dir.path(), &[("ann", &[Role::Annotator])]);
    let mut harness = open_app(project, "ann");
    step_until(&mut harness, "image 160 x 90");
    harness.get_by_label("Projects…").click();
    step_until(&mut harness, "New project from a Talk2Car import");
    harness
        .get_all_by_label("Browse…")
        .next()
        .expect("a Browse… button")
        .click();
    step_until(&mut harness, "this desktop has no file chooser");
}
