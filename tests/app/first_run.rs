//! The first run paints: with no `$USER` (a container, CI) or as root, the sample project
//! opens as one of its annotators, who can paint and submit; and a user who is not on a
//! project's roster is offered the roster's names in the read-only notice, one click from
//! working as one of them.

use egui::pos2;
use egui_kittest::kittest::{NodeT, Queryable};
use regseg_core::project::{Project, Role};
use regseg_core::sample_state::SampleState;
use regseg_workflow::Workflow;
use regseg_workflow::sample_project::{NEWCOMER, user_to_open_as};

use crate::common::app::{open_app, sample_copy, shows, step_until, two_grey_samples};

#[test]
fn without_a_user_or_as_root_the_sample_project_opens_as_an_annotator_who_can_submit() {
    let dir = tempfile::tempdir().unwrap();
    let project = sample_copy(dir.path());
    assert_eq!(user_to_open_as(&project, None, None, None), NEWCOMER);
    assert_eq!(
        user_to_open_as(&project, None, None, Some("root")),
        NEWCOMER
    );
    assert_eq!(user_to_open_as(&project, None, None, Some("")), NEWCOMER);
    // A login name on the roster, what was remembered, and --user all come first.
    assert_eq!(user_to_open_as(&project, None, None, Some("ben")), "ben");
    assert_eq!(
        user_to_open_as(&project, None, Some("rev-kim"), Some("root")),
        "rev-kim"
    );
    assert_eq!(
        user_to_open_as(&project, Some("max"), Some("ben"), None),
        "max"
    );

    let user = user_to_open_as(&project, None, None, Some("root"));
    let token = {
        let wf = Workflow::open(&project, None).unwrap();
        project
            .samples()
            .iter()
            .find(|s| wf.state().state_of(&s.token) == SampleState::Unannotated)
            .map(|s| s.token.clone())
            .expect("the sample project has unannotated samples")
    };
    let root = project.root().to_path_buf();
    let mut harness = open_app(project, &user);
    harness.state_mut().open_sample(&token);
    step_until(&mut harness, "image 1600 x 900");
    harness.step();
    assert!(shows(&harness, "user ana"));
    assert!(!shows(&harness, "read-only"), "ana can write");
    assert!(
        !harness
            .get_by_label("Submit")
            .accesskit_node()
            .is_disabled(),
        "Submit is not greyed out"
    );
    // Paint a stroke and submit it.
    let t = harness.state().canvas_transform().unwrap();
    let (a, b) = (
        t.to_screen(pos2(600.0, 700.0)),
        t.to_screen(pos2(1000.0, 700.0)),
    );
    harness.hover_at(a);
    harness.drag_at(a);
    harness.hover_at(b);
    harness.drop_at(b);
    harness.step();
    assert!(harness.state().current_mask().unwrap().count_foreground() > 0);
    harness.get_by_label("Submit").click();
    step_until(&mut harness, &format!("submitted revision 1 of {token}"));
    let wf = Workflow::open(&Project::open(&root).unwrap(), None).unwrap();
    assert_eq!(wf.state().state_of(&token), SampleState::InReview);
}

#[test]
fn a_user_not_on_the_roster_is_offered_its_names_and_one_click_switches() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(
        dir.path(),
        &[("ann", &[Role::Annotator]), ("rev", &[Role::Reviewer])],
    );
    // Not the sample project: root stays root, and is told who could work here.
    assert_eq!(user_to_open_as(&project, None, None, Some("root")), "root");
    let mut harness = open_app(project, "root");
    step_until(&mut harness, "image 160 x 90");
    assert!(shows(
        &harness,
        "read-only: root is not on the project's roster"
    ));
    assert!(shows(&harness, "Work as:"));
    assert!(harness.query_by_label("rev").is_some());
    harness.get_by_label("ann").click();
    step_until(&mut harness, "user ann");
    step_until(&mut harness, "image 160 x 90");
    assert!(!shows(&harness, "read-only"), "ann is on the roster");
    assert!(!shows(&harness, "Work as:"));
    assert!(
        !harness
            .get_by_label("Submit")
            .accesskit_node()
            .is_disabled()
    );
}
