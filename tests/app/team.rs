//! The team features in the real app: a reviewer lands in Review; the top bar's user menu
//! switches member in one click; a reviewer's queue holds a trap that reads as any other
//! revision; the maintainer's Quality tab shows the report.

use egui_kittest::kittest::Queryable;
use regseg_app::View;
use regseg_core::category::Category;
use regseg_core::degrade::Degrade;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_workflow::{Source, Verdict, Workflow};

use crate::common::app::{make_project, open_app, sample, shows, step_until, two_grey_samples};

const ROSTER: &[(&str, &[Role])] = &[
    ("ann", &[Role::Annotator]),
    ("rev", &[Role::Reviewer]),
    ("rex", &[Role::Reviewer]),
    ("roy", &[Role::Reviewer]),
    ("max", &[Role::Maintainer]),
];

fn mask() -> Mask {
    let mut m = Mask::new(160, 90);
    for y in 50..90 {
        m.fill_span(y, 40, 120, true);
    }
    m
}

/// ann submits s0 and s1; rex and roy accept s0; max marks s0 gold and makes a trap of
/// it. rev then has two revisions to review: the trap and s1's.
fn with_a_trap(dir: &std::path::Path) -> Project {
    let project = two_grey_samples(dir, ROSTER);
    let mut ann = Workflow::open(&project, Some("ann")).unwrap();
    for s in ["s0", "s1"] {
        ann.submit(s, &mask(), Category::StopPark, Source::Manual, 3.0)
            .unwrap();
    }
    drop(ann);
    for r in ["rex", "roy"] {
        Workflow::open(&project, Some(r))
            .unwrap()
            .vote("s0", 1, Verdict::Accept, "", vec![])
            .unwrap();
    }
    let mut max = Workflow::open(&project, Some("max")).unwrap();
    max.mark_gold("s0").unwrap();
    max.make_trap("s0", None, &[Degrade::Shift { dx: 30, dy: 0 }])
        .unwrap();
    drop(max);
    Project::open(project.root()).unwrap()
}

#[test]
fn a_reviewer_lands_in_review_and_the_user_menu_switches_member() {
    let dir = tempfile::tempdir().unwrap();
    let project = two_grey_samples(dir.path(), ROSTER);
    let mut h = open_app(project, "rev");
    h.run_steps(4);
    assert_eq!(h.state().view(), View::Review);
    h.get_by_label("user rev").click();
    h.run_steps(3);
    h.get_by_label("ann (annotator)").click();
    h.run_steps(6);
    assert!(shows(&h, "user ann"));
    assert_eq!(h.state().view(), View::Annotate);
}

#[test]
fn a_reviewer_s_queue_holds_a_trap_like_any_other_revision() {
    let dir = tempfile::tempdir().unwrap();
    let project = with_a_trap(dir.path());
    let mut h = open_app(project, "rev");
    step_until(&mut h, "2 revisions");
    assert!(shows(&h, "rev 1 by ann · val\npark behind the grey van"));
    assert!(shows(&h, "rev 1 by ann · val\nfollow the white car"));
    for word in ["gold", "trap", "Gold", "Trap"] {
        assert!(!shows(&h, word), "{word}");
    }
}

#[test]
fn the_quality_tab_shows_the_report_to_a_maintainer() {
    let dir = tempfile::tempdir().unwrap();
    let project = with_a_trap(dir.path());
    Workflow::open(&project, Some("rev"))
        .unwrap()
        .vote("s0", 1, Verdict::SendBack, "shifted off the road", vec![])
        .unwrap();
    let mut h = open_app(project, "max");
    h.state_mut().set_view(View::Dashboard);
    h.state_mut().dashboard_mut().open_quality_tab();
    step_until(&mut h, "1 gold sample(s), 1 trap(s)");
    assert!(shows(&h, "100.0 % (1 of 1"), "rev caught the trap");
    let r = h.state().dashboard().quality_tab().report().unwrap();
    assert_eq!(r.reviewers["rev"].all.catches.count, 1);
}

#[test]
fn an_annotator_s_queue_serves_a_gold_sample_as_any_unannotated_one() {
    let dir = tempfile::tempdir().unwrap();
    let grey = || image::RgbImage::from_pixel(160, 90, image::Rgb([90, 90, 90]));
    let project = make_project(
        dir.path(),
        &[
            ("ann", &[Role::Annotator]),
            ("bea", &[Role::Annotator]),
            ("rex", &[Role::Reviewer]),
            ("roy", &[Role::Reviewer]),
            ("max", &[Role::Maintainer]),
        ],
        vec![
            (sample("s0", "a.jpg", "park behind the grey van"), grey()),
            (sample("s1", "b.jpg", "follow the white car"), grey()),
            (sample("s2", "c.jpg", "turn left at the bus"), grey()),
        ],
    );
    let mut ann = Workflow::open(&project, Some("ann")).unwrap();
    ann.submit("s0", &mask(), Category::StopPark, Source::Manual, 3.0)
        .unwrap();
    drop(ann);
    for r in ["rex", "roy"] {
        Workflow::open(&project, Some(r))
            .unwrap()
            .vote("s0", 1, Verdict::Accept, "", vec![])
            .unwrap();
    }
    let mut max = Workflow::open(&project, Some("max")).unwrap();
    max.mark_gold("s0").unwrap();
    max.set_team_settings(|t| t.gold_rate_percent = 50).unwrap();
    drop(max);
    // bea did not paint it: served between the two real ones, unannotated as they are.
    let mut h = open_app(Project::open(project.root()).unwrap(), "bea");
    step_until(&mut h, "showing 3 of 3 samples");
    assert_eq!(
        h.query_all_by_label_contains("unannotated · val · ")
            .count(),
        3,
        "three rows alike"
    );
    for cmd in [
        "park behind the grey van",
        "follow the white car",
        "turn left at the bus",
    ] {
        assert!(shows(&h, cmd), "{cmd}");
    }
    for word in ["gold", "Gold", "accepted"] {
        assert!(!shows(&h, word), "{word}");
    }
}
