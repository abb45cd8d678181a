//! The three-reviewer loop through the real app (egui_kittest): two accepts accept and the
//! sample leaves every queue; two send-backs put it in the annotator's rework queue with
//! the comments and pins; a reviewer's vote on their own revision is refused and nothing
//! is written; blind voting hides others' votes until mine is cast; the dashboard's
//! numbers are `regseg status --stats`'s.

use std::path::Path;
use std::time::Duration;

use egui::accesskit::Role as A11y;
use egui::{Event, Key, Modifiers, PointerButton, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::{RegsegApp, View};
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_core::sample_state::SampleState;
use regseg_workflow::{Source, Verdict, Workflow};

use crate::common::app::{open_app, shows, step_until, two_grey_samples};

const W: u32 = 160;
const H: u32 = 90;

fn team_project(dir: &Path) -> Project {
    two_grey_samples(
        dir,
        &[
            ("ann", &[Role::Annotator]),
            ("bea", &[Role::Annotator, Role::Reviewer]),
            ("r1", &[Role::Reviewer]),
            ("r2", &[Role::Reviewer]),
            ("r3", &[Role::Reviewer]),
            ("max", &[Role::Maintainer]),
        ],
    )
}

fn submit_as(project: &Project, user: &str, token: &str) {
    let mut m = Mask::new(W, H);
    m.fill_span(40, 10, 100, true);
    Workflow::open(project, Some(user))
        .unwrap()
        .submit(token, &m, Category::StopPark, Source::Manual, 20.0)
        .unwrap();
}

fn reviewer(project: &Project, user: &str) -> Harness<'static, RegsegApp> {
    let mut h = open_app(Project::open(project.root()).unwrap(), user);
    h.state_mut().set_view(View::Review);
    h
}

/// Waits until the review view shows a revision's image.
fn wait_for_revision(harness: &mut Harness<'_, RegsegApp>) -> (String, u32) {
    for _ in 0..300 {
        harness.step();
        if let Some((t, r)) = harness.state().review_shown() {
            return (t.to_string(), r);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no revision was shown");
}

fn state(project: &Project, token: &str) -> SampleState {
    Workflow::open(project, None)
        .unwrap()
        .state()
        .state_of(token)
}

fn votes_in(project: &Project, user: &str) -> usize {
    std::fs::read_to_string(project.root().join(format!("events/{user}.jsonl")))
        .map(|t| {
            t.lines()
                .filter(|l| l.contains("\"kind\":\"vote\""))
                .count()
        })
        .unwrap_or(0)
}

/// Types a comment, drops a pin at image point (x, y), and sends back with Ctrl+Enter.
fn send_back(harness: &mut Harness<'_, RegsegApp>, comment: &str, pin: (f32, f32)) {
    wait_for_revision(harness);
    harness.step();
    let canvas = harness.get_by_label("Review canvas").rect();
    // The image is fitted in the canvas: map through the canvas transform the view used.
    let t = regseg_app::annotate::viewport::Viewport::Fit.transform(canvas, [W, H]);
    let at = t.to_screen(pos2(pin.0, pin.1));
    harness.hover_at(at);
    harness.step();
    for pressed in [true, false] {
        harness.event(Event::PointerButton {
            pos: at,
            button: PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        harness.step();
    }
    // The count above the canvas shows the pin from the next frame on.
    harness.step();
    assert!(shows(harness, "1 pin"));
    harness
        .get_by_role_and_label(A11y::TextInput, "Comment")
        .click();
    harness.run_steps(2);
    harness
        .get_by_role_and_label(A11y::TextInput, "Comment")
        .type_text(comment);
    harness.run_steps(2);
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Enter);
    step_until(harness, "sent back revision 1 of s0");
}

#[test]
fn two_accepts_accept_the_sample_and_it_leaves_every_queue() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "ann", "s0");

    let mut r1 = reviewer(&project, "r1");
    assert_eq!(wait_for_revision(&mut r1), ("s0".into(), 1));
    assert!(shows(&r1, "rev 1 by ann"));
    r1.key_press(Key::A);
    step_until(&mut r1, "accepted revision 1 of s0");
    assert_eq!(
        state(&project, "s0"),
        SampleState::InReview,
        "one accept of three"
    );
    // The next item opens at once: none left for r1.
    step_until(&mut r1, "nothing awaits your vote");
    drop(r1);

    let mut r2 = reviewer(&project, "r2");
    wait_for_revision(&mut r2);
    r2.get_by_label("Accept").click();
    step_until(&mut r2, "accepted revision 1 of s0");
    assert_eq!(state(&project, "s0"), SampleState::Accepted);
    drop(r2);

    // Out of r3's review queue, and out of the annotator's to-do queue.
    let mut r3 = reviewer(&project, "r3");
    step_until(&mut r3, "nothing awaits your vote");
    drop(r3);
    let mut ann = open_app(Project::open(project.root()).unwrap(), "ann");
    step_until(&mut ann, "showing 2 of 2 samples");
    ann.get_by_role_and_label(A11y::ComboBox, "State").click();
    ann.run_steps(2);
    ann.get_by_label("to do").click();
    step_until(&mut ann, "showing 1 of 2 samples");
}

#[test]
fn two_send_backs_put_it_in_the_annotators_rework_queue_with_comments_and_pins() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "ann", "s0");
    let mut r1 = reviewer(&project, "r1");
    send_back(&mut r1, "misses the left lane", (30.0, 50.0));
    drop(r1);
    let mut r2 = reviewer(&project, "r2");
    send_back(&mut r2, "stops short of the van", (120.0, 40.0));
    drop(r2);
    assert_eq!(state(&project, "s0"), SampleState::NeedsRework);
    let wf = Workflow::open(&project, None).unwrap();
    let rev = wf.state().sample("s0").unwrap().latest().unwrap().clone();
    assert_eq!(rev.votes.len(), 2);
    assert!(
        rev.votes
            .iter()
            .all(|v| v.verdict == Verdict::SendBack && v.pins.len() == 1 && v.scribbles.is_empty()),
        "a click pins, it does not scribble"
    );
    let pin = rev.votes[0].pins[0];
    assert!(
        (pin.x - 30.0).abs() < 1.0 && (pin.y - 50.0).abs() < 1.0,
        "{pin:?}"
    );

    let mut ann = open_app(Project::open(project.root()).unwrap(), "ann");
    step_until(&mut ann, "image 160 x 90");
    assert!(shows(
        &ann,
        "needs_rework · val · Stop/Park · park behind the grey van"
    ));
    assert!(shows(&ann, "Reviewers on revision 1"));
    assert!(shows(&ann, "misses the left lane"));
    assert!(shows(&ann, "stops short of the van"));
    assert!(shows(&ann, "pins #2"));

    // The annotator answers in the reply field and resubmits; the reply travels with
    // the revision.
    ann.get_by_role_and_label(A11y::TextInput, "Reply to the reviewers")
        .click();
    ann.run_steps(2);
    ann.get_by_role_and_label(A11y::TextInput, "Reply to the reviewers")
        .type_text("widened to the left lane; the van is where it stops");
    ann.run_steps(2);
    ann.get_by_label("Submit").click();
    step_until(&mut ann, "submitted revision 2 of s0");
    drop(ann);
    let wf = Workflow::open(&project, None).unwrap();
    let rev2 = wf.state().sample("s0").unwrap().latest().unwrap().clone();
    assert_eq!(rev2.number, 2);
    assert_eq!(
        rev2.reply,
        "widened to the left lane; the van is where it stops"
    );

    // r1 on round 2 sees the reply and their own round-1 comment and pin.
    let mut r1 = reviewer(&project, "r1");
    assert_eq!(wait_for_revision(&mut r1), ("s0".into(), 2));
    r1.step();
    assert!(shows(&r1, "ann replies:"));
    assert!(shows(
        &r1,
        "widened to the left lane; the van is where it stops"
    ));
    assert!(shows(&r1, "revision 1: you sent back"));
    assert!(shows(&r1, "\u{201c}misses the left lane\u{201d}"));
    assert!(
        !shows(&r1, "\u{201c}stops short of the van\u{201d}"),
        "only r1's own notes, not r2's"
    );
}

/// A drag on the image scribbles a line (a click pins); the send-back carries it, and the
/// annotator's rework view lists it with the notes.
#[test]
fn a_drag_scribbles_a_line_that_reaches_the_annotator() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "ann", "s0");
    let mut r1 = reviewer(&project, "r1");
    wait_for_revision(&mut r1);
    r1.step();
    let canvas = r1.get_by_label("Review canvas").rect();
    let t = regseg_app::annotate::viewport::Viewport::Fit.transform(canvas, [W, H]);
    let (from, to) = (pos2(20.0, 70.0), pos2(140.0, 60.0));
    let screen = |p| t.to_screen(p);
    r1.hover_at(screen(from));
    r1.step();
    r1.event(Event::PointerButton {
        pos: screen(from),
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    r1.step();
    for i in 1..=12 {
        let f = i as f32 / 12.0;
        r1.event(Event::PointerMoved(screen(from + (to - from) * f)));
        r1.step();
    }
    r1.event(Event::PointerButton {
        pos: screen(to),
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    r1.run_steps(2);
    assert!(shows(&r1, "1 scribble"));
    assert!(shows(&r1, "0 pins"), "a drag is not a click");
    r1.get_by_role_and_label(A11y::TextInput, "Comment").click();
    r1.run_steps(2);
    r1.get_by_role_and_label(A11y::TextInput, "Comment")
        .type_text("the region stops short of the far lane");
    r1.run_steps(2);
    r1.key_press_modifiers(Modifiers::COMMAND, Key::Enter);
    step_until(&mut r1, "sent back revision 1 of s0");
    drop(r1);

    let wf = Workflow::open(&project, None).unwrap();
    let vote = wf.state().sample("s0").unwrap().latest().unwrap().votes[0].clone();
    assert_eq!(vote.scribbles.len(), 1);
    let line = &vote.scribbles[0];
    assert!(line.len() >= 3, "{line:?}");
    let near = |p: &regseg_workflow::Pin, q: egui::Pos2| {
        (p.x - q.x).abs() < 1.0 && (p.y - q.y).abs() < 1.0
    };
    assert!(
        near(&line[0], from) && near(&line[line.len() - 1], to),
        "{line:?}"
    );

    // The second send-back decides the round; the annotator then sees the scribble.
    let mut r2 = reviewer(&project, "r2");
    send_back(&mut r2, "left lane missing", (30.0, 50.0));
    drop(r2);
    let mut ann = open_app(Project::open(project.root()).unwrap(), "ann");
    step_until(&mut ann, "image 160 x 90");
    assert!(shows(&ann, "the region stops short of the far lane"));
    assert!(shows(&ann, "1 scribble"));
}

/// Keyboard-only review across revisions: R, the comment, Ctrl+Enter sends back and the
/// next revision opens with the keyboard back on the view, so A accepts it (and does not
/// type an "a" into its comment).
#[test]
fn after_a_send_back_by_keyboard_a_accepts_the_next_revision() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "ann", "s0");
    submit_as(&project, "ann", "s1");
    let mut r1 = reviewer(&project, "r1");
    assert_eq!(wait_for_revision(&mut r1), ("s0".into(), 1));
    r1.key_press(Key::R);
    step_until(&mut r1, "a send-back needs a comment");
    r1.run_steps(2);
    // R focused the comment field: typing goes there.
    r1.event(Event::Text("misses the left lane".into()));
    r1.run_steps(2);
    r1.key_press_modifiers(Modifiers::COMMAND, Key::Enter);
    step_until(&mut r1, "sent back revision 1 of s0");
    assert_eq!(wait_for_revision(&mut r1), ("s1".into(), 1));
    r1.run_steps(2);
    r1.key_press(Key::A);
    step_until(&mut r1, "accepted revision 1 of s1");
    let wf = Workflow::open(&project, None).unwrap();
    let votes = |t: &str| {
        wf.state()
            .sample(t)
            .unwrap()
            .latest()
            .unwrap()
            .votes
            .clone()
    };
    assert_eq!(votes("s0")[0].verdict, Verdict::SendBack);
    assert_eq!(votes("s0")[0].comment, "misses the left lane");
    assert_eq!(votes("s1")[0].verdict, Verdict::Accept);
}

/// Someone who is not a reviewer sees why the review queue stays empty, not only that it is.
#[test]
fn the_review_view_tells_a_non_reviewer_why_it_is_empty() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "bea", "s0");
    let mut ann = reviewer(&project, "ann");
    step_until(&mut ann, "ann is not a reviewer on this project's roster");
    // A reviewer with the same empty queue is not told so.
    let mut r1 = reviewer(&project, "r1");
    wait_for_revision(&mut r1);
    r1.key_press(Key::A);
    step_until(&mut r1, "await your vote");
    assert!(!shows(&r1, "is not a reviewer"));
}

#[test]
fn a_vote_on_ones_own_revision_is_refused_with_a_message_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "bea", "s0");
    let mut bea = reviewer(&project, "bea");
    step_until(&mut bea, "nothing awaits your vote");
    bea.get_by_label("All in review").click();
    assert_eq!(wait_for_revision(&mut bea), ("s0".into(), 1));
    bea.key_press(Key::A);
    step_until(&mut bea, "vote not recorded:");
    assert!(shows(&bea, "own"), "the message says why");
    assert_eq!(votes_in(&project, "bea"), 0);
    // A send-back without a comment is stopped before the engine, and says so.
    bea.key_press(Key::R);
    step_until(&mut bea, "a send-back needs a comment");
    assert_eq!(votes_in(&project, "bea"), 0);
}

#[test]
fn blind_voting_hides_the_others_votes_until_mine_is_cast() {
    let dir = tempfile::tempdir().unwrap();
    let project = team_project(dir.path());
    submit_as(&project, "ann", "s0");
    Workflow::open(&project, Some("r1"))
        .unwrap()
        .vote("s0", 1, Verdict::SendBack, "misses the left lane", vec![])
        .unwrap();
    let mut r2 = reviewer(&project, "r2");
    wait_for_revision(&mut r2);
    assert!(shows(&r2, "1 vote(s) cast, hidden until you vote"));
    assert!(!shows(&r2, "misses the left lane"));
    // Nor does the history panel give it away.
    r2.get_by_label("History").click();
    r2.run_steps(3);
    assert!(shows(&r2, "hidden until you vote (blind review)"));
    assert!(!shows(&r2, "misses the left lane"));
    // The author cannot vote on it: for them the votes wait for the decision.
    let mut ann = open_app(Project::open(project.root()).unwrap(), "ann");
    step_until(&mut ann, "image 160 x 90");
    ann.get_by_label("History").click();
    ann.run_steps(3);
    assert!(shows(
        &ann,
        "1 vote(s), hidden until the round is decided (blind review)"
    ));
    assert!(!shows(&ann, "misses the left lane"));
    drop(ann);

    r2.key_press(Key::A);
    step_until(&mut r2, "accepted revision 1 of s0");
    r2.get_by_label("All in review").click();
    wait_for_revision(&mut r2);
    r2.run_steps(3);
    assert!(shows(&r2, "r1 sent back"));
    assert!(shows(&r2, "misses the left lane"));
}

/// Equal JSON, numbers within a few ULPs (the CLI's printed floats parse back that close).
fn assert_same(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(1.0),
                "{at}: {x} vs {y}"
            );
        }
        (V::Object(x), V::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{at}"
            );
            for (k, v) in x {
                assert_same(v, &y[k], &format!("{at}.{k}"));
            }
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                assert_same(p, q, &format!("{at}[{i}]"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn the_dashboard_shows_what_regseg_status_stats_says() {
    let dir = tempfile::tempdir().unwrap();
    let root = regseg_workflow::sample_project::ensure_working_copy(
        &regseg_workflow::sample_project::bundled_dir(),
        &dir.path().join("p"),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(["status", "--stats", "--json"])
        .arg(&root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    let mut app = open_app(Project::open(&root).unwrap(), "max");
    app.state_mut().set_view(View::Dashboard);
    for _ in 0..500 {
        app.step();
        if app.state().dashboard_stats().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let stats =
        serde_json::to_value(app.state().dashboard_stats().expect("stats computed")).unwrap();
    assert_same(&stats, &cli["stats"], "stats");
    app.run_steps(2);
    // And on screen: the progress counts, then the review statistics tab.
    for (state, n) in cli["by_state"].as_object().unwrap() {
        assert!(shows(&app, state), "{state}");
        assert!(shows(&app, &n.to_string()), "{state}: {n}");
    }
    app.get_by_label("Review statistics").click();
    app.run_steps(3);
    let kappa = cli["stats"]["fleiss_kappa"].as_f64().unwrap();
    assert!(shows(
        &app,
        &format!("Fleiss' kappa of the panel: {kappa:.3}")
    ));

    // The report: the same numbers written as Markdown and CSV, into a folder that does
    // not exist yet (it is made).
    let reports = dir.path().join("reports").join("week-51");
    app.get_by_role_and_label(A11y::TextInput, "Report folder")
        .click();
    app.run_steps(2);
    app.get_by_role_and_label(A11y::TextInput, "Report folder")
        .type_text(&reports.display().to_string());
    app.run_steps(2);
    app.get_by_label("Export report").click();
    step_until(&mut app, "report written to");
    let md = std::fs::read_to_string(reports.join("review-report.md")).unwrap();
    assert!(md.contains(&format!("Fleiss' kappa of the panel: {kappa:.3}")));
    let csv = std::fs::read_to_string(reports.join("review-report.csv")).unwrap();
    assert!(csv.contains(&format!("review,\"fleiss_kappa\",{kappa}")));
    assert!(csv.contains(&format!(
        "state,\"accepted\",{}",
        cli["by_state"]["accepted"]
    )));
}

#[test]
fn the_dashboard_export_dialog_exports_on_a_worker_thread_and_the_export_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let root = regseg_workflow::sample_project::ensure_working_copy(
        &regseg_workflow::sample_project::bundled_dir(),
        &dir.path().join("p"),
    )
    .unwrap();
    let out = dir.path().join("export");
    let mut app = open_app(Project::open(&root).unwrap(), "max");
    app.state_mut().set_view(View::Dashboard);
    app.run_steps(2);
    app.get_by_label("Export").click();
    app.run_steps(2);
    app.get_by_role_and_label(A11y::TextInput, "Export folder")
        .click();
    app.run_steps(2);
    app.get_by_role_and_label(A11y::TextInput, "Export folder")
        .type_text(&out.display().to_string());
    app.run_steps(2);
    app.get_by_label("refcoco").click();
    app.run_steps(2);
    let accepted = Workflow::open(&Project::open(&root).unwrap(), None)
        .unwrap()
        .state()
        .samples
        .values()
        .filter(|f| f.state == SampleState::Accepted)
        .count();
    // Before Start, the dialog says how many samples will go out.
    assert!(
        shows(&app, &format!("to export: {accepted} samples")),
        "the count before Start"
    );
    app.get_by_label("Start export").click();
    for _ in 0..1000 {
        app.step();
        if shows(&app, "exported ") || shows(&app, "failed") {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        shows(&app, &format!("exported {accepted} samples")),
        "the dialog reports the accepted samples"
    );
    let report = regseg_workflow::export::verify::verify(&out);
    assert_eq!(
        report.status,
        regseg_workflow::export::verify::VerifyStatus::Complete,
        "{}",
        report.message
    );
    assert!(
        out.join("instances.json").exists()
            && out.join("talk2car_w_rpn_no_duplicates.json").exists()
    );
}
