//! The annotate view shows the review rounds as rounds: the latest decided one open (an
//! accept included), the send-backs before it folded, so old notes do not read as current.

use egui_kittest::kittest::Queryable;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_workflow::Workflow;
use regseg_workflow::event::{Source, Verdict};

use crate::common::app::{open_app, shows, step_until, two_grey_samples};

fn submit(project: &Project, rows: u32) {
    let mut m = Mask::new(160, 90);
    for y in 30..30 + rows {
        m.fill_span(y, 10, 100, true);
    }
    Workflow::open(project, Some("ann"))
        .unwrap()
        .submit("s0", &m, Category::StopPark, Source::Manual, 20.0)
        .unwrap();
}

fn vote(project: &Project, who: &str, revision: u32, verdict: Verdict, comment: &str) {
    Workflow::open(project, Some(who))
        .unwrap()
        .vote("s0", revision, verdict, comment, vec![])
        .unwrap();
}

#[test]
fn an_accepted_sample_shows_its_accept_first_and_the_old_send_back_folded() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(
        dir.path(),
        &[
            ("ann", &[Role::Annotator]),
            ("r1", &[Role::Reviewer]),
            ("r2", &[Role::Reviewer]),
        ],
    );
    submit(&project, 10);
    vote(&project, "r1", 1, Verdict::SendBack, "too wide on the left");
    vote(&project, "r2", 1, Verdict::SendBack, "too wide");
    submit(&project, 20);
    vote(&project, "r1", 2, Verdict::Accept, "");
    vote(&project, "r2", 2, Verdict::Accept, "");
    let mut harness = open_app(Project::open(project.root()).unwrap(), "ann");
    step_until(&mut harness, "state accepted");
    step_until(&mut harness, "Reviewers on revision 2: accepted");
    assert!(shows(&harness, "Reviewers on revision 1: sent back"));
    assert!(
        !shows(&harness, "too wide on the left"),
        "round 1's notes are folded, not shown as current"
    );
    harness
        .get_by_label("Reviewers on revision 1: sent back")
        .click();
    harness.run_steps(5);
    assert!(
        shows(&harness, "too wide on the left"),
        "and open on a click"
    );
}
