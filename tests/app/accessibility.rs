//! Every input widget of every view has an accessible name (what a screen reader says,
//! and what these tests find widgets by).

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{By, Queryable};
use regseg_app::{RegsegApp, View};
use regseg_core::project::Project;
use regseg_workflow::sample_project;

use crate::common;
use crate::common::app::open_app;

const INPUTS: [Role; 8] = [
    Role::Button,
    Role::CheckBox,
    Role::ComboBox,
    Role::TextInput,
    Role::MultilineTextInput,
    Role::Slider,
    Role::SpinButton,
    Role::RadioButton,
];

/// The unnamed inputs on screen, and how many inputs there are in all.
fn unnamed(harness: &Harness<'_, RegsegApp>) -> (Vec<String>, usize) {
    // The predicate sees accesskit's node (role, name); it records the unnamed ones.
    let found = std::cell::RefCell::new(Vec::new());
    let inputs = std::cell::Cell::new(0);
    let _ = harness
        .query_all(By::new().predicate(|n| {
            let named = n.label().is_some_and(|l| !l.trim().is_empty());
            inputs.set(inputs.get() + INPUTS.contains(&n.role()) as usize);
            if INPUTS.contains(&n.role()) && !named {
                found
                    .borrow_mut()
                    .push(format!("{:?} (value {:?})", n.role(), n.value()));
            }
            false
        }))
        .count();
    (found.into_inner(), inputs.get())
}

#[test]
fn every_input_widget_has_a_name_in_every_view() {
    let dir = tempfile::tempdir().unwrap();
    let root =
        sample_project::ensure_working_copy(&sample_project::bundled_dir(), &dir.path().join("p"))
            .unwrap();
    let mut harness = open_app(Project::open(&root).unwrap(), "max");
    common::app::step_until(&mut harness, "image 1600 x 900");
    let mut missing = Vec::new();
    let mut check = |harness: &Harness<'_, RegsegApp>, place: String| {
        let (unnamed, inputs) = unnamed(harness);
        assert!(inputs >= 5, "{place}: only {inputs} inputs found");
        missing.extend(unnamed.into_iter().map(|m| format!("{place}: {m}")));
    };
    for (view, tabs) in [
        (View::Annotate, &[][..]),
        (View::Review, &[][..]),
        (
            View::Dashboard,
            &[
                "Progress",
                "Review statistics",
                "Team and settings",
                "Export",
            ][..],
        ),
    ] {
        harness.state_mut().set_view(view);
        harness.run_steps(5);
        check(&harness, format!("{view:?}"));
        for tab in tabs {
            harness.get_by_label(tab).click();
            harness.run_steps(5);
            check(&harness, format!("{view:?}/{tab}"));
        }
    }
    harness.get_by_label("Projects…").click();
    harness.run_steps(3);
    check(&harness, "start screen".into());
    assert!(
        missing.is_empty(),
        "unnamed inputs:\n{}",
        missing.join("\n")
    );
}
