//! Every transition and every refusal of docs/workflow.md, through the real write path.

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::{Decision, Pin, Source, Verdict, Workflow, WorkflowError};

use crate::common;

fn sample(token: &str) -> Sample {
    Sample {
        image_size: Some([16, 9]),
        suggested_category: Category::StopPark,
        ..Sample::new(
            token,
            Split::Train,
            format!("{token}.jpg"),
            "park behind the van",
        )
    }
}

struct Team {
    _dir: tempfile::TempDir,
    project: Project,
}

impl Team {
    fn new() -> Team {
        let dir = tempfile::tempdir().unwrap();
        let file = common::project_file(
            "rules",
            &[
                ("ann", &[Role::Annotator]),
                ("bea", &[Role::Annotator, Role::Reviewer]),
                ("r1", &[Role::Reviewer]),
                ("r2", &[Role::Reviewer]),
                ("r3", &[Role::Reviewer]),
                ("max", &[Role::Maintainer]),
            ],
        );
        let project =
            Project::create(&dir.path().join("p"), file, &[sample("s1"), sample("s2")]).unwrap();
        Team { _dir: dir, project }
    }

    fn as_user(&self, user: &str) -> Workflow {
        Workflow::open(&self.project, Some(user)).unwrap()
    }
}

fn mask(fill: u32) -> Mask {
    let mut m = Mask::new(16, 9);
    m.fill_span(4, 0, fill, true);
    m
}

fn submit(wf: &mut Workflow, sample: &str, fill: u32) -> Result<u32, WorkflowError> {
    let e = wf.submit(
        sample,
        &mask(fill),
        Category::StopPark,
        Source::Manual,
        12.0,
    )?;
    match e.kind {
        regseg_workflow::EventKind::Submit { revision, .. } => Ok(revision),
        _ => unreachable!(),
    }
}

fn accept(wf: &mut Workflow, sample: &str, rev: u32) -> Result<(), WorkflowError> {
    wf.vote(sample, rev, Verdict::Accept, "", vec![])
        .map(|_| ())
}

fn send_back(wf: &mut Workflow, sample: &str, rev: u32) -> Result<(), WorkflowError> {
    wf.vote(
        sample,
        rev,
        Verdict::SendBack,
        "misses the left lane",
        vec![Pin { x: 3.0, y: 4.0 }],
    )
    .map(|_| ())
}

fn state(team: &Team, sample: &str) -> SampleState {
    Workflow::open(&team.project, None)
        .unwrap()
        .state()
        .state_of(sample)
}

#[test]
fn two_accepts_accept_a_revision() {
    let t = Team::new();
    assert_eq!(state(&t, "s1"), SampleState::Unannotated);
    let rev = submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    assert_eq!(rev, 1);
    assert_eq!(state(&t, "s1"), SampleState::InReview);
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    assert_eq!(
        state(&t, "s1"),
        SampleState::InReview,
        "one accept of three is not enough"
    );
    accept(&mut t.as_user("r2"), "s1", 1).unwrap();
    let wf = Workflow::open(&t.project, None).unwrap();
    let flow = wf.state().sample("s1").unwrap();
    assert_eq!(flow.state, SampleState::Accepted);
    assert_eq!(flow.latest().unwrap().decision, Some(Decision::Accepted));
}

#[test]
fn two_rejections_send_back_with_comments_and_a_new_round_follows() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    send_back(&mut t.as_user("r2"), "s1", 1).unwrap();
    assert_eq!(
        state(&t, "s1"),
        SampleState::InReview,
        "1 accept, 1 reject: still open"
    );
    send_back(&mut t.as_user("r3"), "s1", 1).unwrap();
    let wf = Workflow::open(&t.project, None).unwrap();
    let flow = wf.state().sample("s1").unwrap();
    assert_eq!(flow.state, SampleState::NeedsRework);
    let (round, notes) = regseg_workflow::notes::last_round_notes(flow).unwrap();
    assert_eq!(round, 1);
    // The accept carried no comment; the two send-backs did.
    assert_eq!(notes.len(), 2);
    assert_eq!(notes[0].verdict, Some(Verdict::SendBack));
    assert_eq!(notes[0].text, "misses the left lane");
    assert_eq!(notes[0].pins, vec![Pin { x: 3.0, y: 4.0 }]);
    // Round two.
    assert_eq!(submit(&mut t.as_user("ann"), "s1", 9).unwrap(), 2);
    assert_eq!(state(&t, "s1"), SampleState::InReview);
    accept(&mut t.as_user("r2"), "s1", 2).unwrap();
    accept(&mut t.as_user("r3"), "s1", 2).unwrap();
    assert_eq!(state(&t, "s1"), SampleState::Accepted);
}

#[test]
fn a_reviewer_votes_once_per_revision() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    let mut r1 = t.as_user("r1");
    accept(&mut r1, "s1", 1).unwrap();
    assert!(matches!(
        accept(&mut r1, "s1", 1),
        Err(WorkflowError::AlreadyVoted { .. })
    ));
    assert!(matches!(
        send_back(&mut r1, "s1", 1),
        Err(WorkflowError::AlreadyVoted { .. })
    ));
}

/// JSON has no NaN: an event that would not read back is refused, and the log is as it was.
#[test]
fn an_event_that_would_not_read_back_is_not_written() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    let log = t.project.events_dir().join("r1.jsonl");
    let before = std::fs::read(&log).unwrap_or_default();
    let mut r1 = t.as_user("r1");
    let err = r1
        .vote_marked(
            "s1",
            1,
            Verdict::SendBack,
            "here",
            vec![Pin {
                x: f32::NAN,
                y: 3.0,
            }],
            vec![],
        )
        .unwrap_err();
    // Refused by the rules before the line is made (the writer would refuse it too: it
    // would not read back).
    assert!(
        matches!(err, WorkflowError::BadValue { field: "pin", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("NaN"), "{err}");
    assert_eq!(std::fs::read(&log).unwrap_or_default(), before);
    // The next event still chains onto the last written one.
    send_back(&mut r1, "s1", 1).unwrap();
    let report = regseg_workflow::verify::verify(&t.project);
    assert!(report.is_clean(), "{report:?}");
}

#[test]
fn nobody_reviews_their_own_revision() {
    let t = Team::new();
    submit(&mut t.as_user("bea"), "s1", 5).unwrap();
    let err = accept(&mut t.as_user("bea"), "s1", 1).unwrap_err();
    assert!(matches!(err, WorkflowError::OwnRevision { .. }), "{err}");
}

#[test]
fn votes_on_a_superseded_revision_are_refused() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    send_back(&mut t.as_user("r1"), "s1", 1).unwrap();
    send_back(&mut t.as_user("r2"), "s1", 1).unwrap();
    submit(&mut t.as_user("ann"), "s1", 7).unwrap();
    let err = accept(&mut t.as_user("r3"), "s1", 1).unwrap_err();
    assert!(
        matches!(err, WorkflowError::Superseded { latest: 2, .. }),
        "{err}"
    );
}

#[test]
fn votes_after_the_decision_are_refused_at_write_time() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    accept(&mut t.as_user("r2"), "s1", 1).unwrap();
    let err = accept(&mut t.as_user("r3"), "s1", 1).unwrap_err();
    assert!(matches!(err, WorkflowError::RoundDecided { .. }), "{err}");
}

#[test]
fn an_annotator_cannot_vote_and_a_reviewer_cannot_submit() {
    let t = Team::new();
    submit(&mut t.as_user("bea"), "s1", 5).unwrap();
    let err = accept(&mut t.as_user("ann"), "s1", 1).unwrap_err();
    assert!(matches!(err, WorkflowError::NotAReviewer { .. }), "{err}");
    let err = submit(&mut t.as_user("r1"), "s2", 5).unwrap_err();
    assert!(matches!(err, WorkflowError::NotAnAnnotator { .. }), "{err}");
}

#[test]
fn a_non_member_cannot_write_and_nothing_is_written() {
    let t = Team::new();
    let mut eve = t.as_user("eve");
    let err = submit(&mut eve, "s1", 5).unwrap_err();
    assert!(matches!(err, WorkflowError::NotAMember { .. }), "{err}");
    assert_eq!(
        err.to_string(),
        "eve is not on the project's roster; only roster members can write"
    );
    assert!(
        !t.project.events_dir().join("eve.jsonl").exists(),
        "a non-member gets no log"
    );
}

#[test]
fn send_back_needs_a_comment() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    let err = t
        .as_user("r1")
        .vote("s1", 1, Verdict::SendBack, "   ", vec![])
        .unwrap_err();
    assert_eq!(err, WorkflowError::SendBackNeedsComment);
    assert_eq!(state(&t, "s1"), SampleState::InReview);
}

#[test]
fn only_maintainers_reopen_and_only_accepted_samples() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    let err = t.as_user("max").reopen("s1", "wrong lane").unwrap_err();
    assert!(
        matches!(
            err,
            WorkflowError::WrongState {
                state: SampleState::InReview,
                ..
            }
        ),
        "{err}"
    );
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    accept(&mut t.as_user("r2"), "s1", 1).unwrap();
    let err = t.as_user("r3").reopen("s1", "wrong lane").unwrap_err();
    assert!(matches!(err, WorkflowError::NotAMaintainer { .. }), "{err}");
    let err = t.as_user("max").reopen("s1", " ").unwrap_err();
    assert!(matches!(err, WorkflowError::Empty { .. }), "{err}");
    t.as_user("max")
        .reopen("s1", "the region should include the bus lane")
        .unwrap();
    let wf = Workflow::open(&t.project, None).unwrap();
    let flow = wf.state().sample("s1").unwrap();
    assert_eq!(flow.state, SampleState::NeedsRework);
    assert_eq!(
        flow.reopenings[0].reason,
        "the region should include the bus lane"
    );
    assert_eq!(submit(&mut t.as_user("ann"), "s1", 3).unwrap(), 2);
}

#[test]
fn no_submit_while_in_review_or_accepted() {
    let t = Team::new();
    let mut ann = t.as_user("ann");
    submit(&mut ann, "s1", 5).unwrap();
    let err = submit(&mut ann, "s1", 6).unwrap_err();
    assert!(
        matches!(
            err,
            WorkflowError::WrongState {
                state: SampleState::InReview,
                ..
            }
        ),
        "{err}"
    );
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    accept(&mut t.as_user("r2"), "s1", 1).unwrap();
    let err = submit(&mut ann, "s1", 6).unwrap_err();
    assert!(
        matches!(
            err,
            WorkflowError::WrongState {
                state: SampleState::Accepted,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn unknown_samples_are_refused() {
    let t = Team::new();
    let err = submit(&mut t.as_user("ann"), "nope", 5).unwrap_err();
    assert!(matches!(err, WorkflowError::UnknownSample { .. }), "{err}");
}

#[test]
fn roster_and_settings_belong_to_maintainers() {
    let t = Team::new();
    let err = t
        .as_user("ann")
        .set_roster("zoe", vec![Role::Reviewer])
        .unwrap_err();
    assert!(matches!(err, WorkflowError::NotAMaintainer { .. }), "{err}");
    let mut max = t.as_user("max");
    max.set_roster("zoe", vec![Role::Reviewer]).unwrap();
    assert!(max.state().has_role("zoe", Role::Reviewer));
    let err = max.set_roster("max", vec![Role::Reviewer]).unwrap_err();
    assert_eq!(err, WorkflowError::LastMaintainer);
    let err = max
        .set_settings(Settings {
            panel_size: 3,
            quorum: 4,
            ..Settings::default()
        })
        .unwrap_err();
    assert!(matches!(err, WorkflowError::BadSettings { .. }), "{err}");
    max.set_settings(Settings {
        panel_size: 1,
        quorum: 1,
        ..Settings::default()
    })
    .unwrap();
    submit(&mut t.as_user("ann"), "s2", 5).unwrap();
    accept(&mut t.as_user("zoe"), "s2", 1).unwrap();
    assert_eq!(
        state(&t, "s2"),
        SampleState::Accepted,
        "panel of one, quorum one"
    );
}

#[test]
fn category_overrides_are_recorded_with_the_previous_value() {
    let t = Team::new();
    let mut ann = t.as_user("ann");
    ann.set_category("s1", Category::Follow).unwrap();
    ann.set_category("s1", Category::Turn).unwrap();
    let flow = ann.state().sample("s1").unwrap().clone();
    assert_eq!(flow.category_changes[0].from, Category::StopPark);
    assert_eq!(flow.category_changes[1].from, Category::Follow);
    assert_eq!(ann.category_of("s1"), Some(Category::Turn));
    let err = t
        .as_user("r1")
        .set_category("s1", Category::Other)
        .unwrap_err();
    assert!(matches!(err, WorkflowError::NotAnAnnotator { .. }), "{err}");
}

#[test]
fn votes_are_blind_until_cast() {
    let t = Team::new();
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    let wf = Workflow::open(&t.project, None).unwrap();
    assert!(
        wf.state().visible_votes("s1", "r2").is_empty(),
        "r2 has not voted yet"
    );
    assert_eq!(wf.state().visible_votes("s1", "r1").len(), 1);
}

#[test]
fn a_second_instance_of_the_same_user_is_read_only() {
    let t = Team::new();
    let _first = t.as_user("ann");
    let mut second = t.as_user("ann");
    assert!(matches!(
        second.read_only(),
        Some(WorkflowError::ReadOnly { .. })
    ));
    let err = submit(&mut second, "s1", 5).unwrap_err();
    assert!(err.to_string().contains("read-only"), "{err}");
}

#[test]
fn comments_with_pins_are_kept() {
    let t = Team::new();
    let mut r1 = t.as_user("r1");
    r1.comment(
        "s2",
        None,
        "is the bus lane navigable here?",
        vec![Pin { x: 1.0, y: 2.0 }],
    )
    .unwrap();
    assert!(matches!(
        r1.comment("s2", None, "", vec![]),
        Err(WorkflowError::Empty { .. })
    ));
    let flow = r1.state().sample("s2").unwrap();
    assert_eq!(flow.comments[0].pins.len(), 1);
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn a_conflicting_revision_is_kept_and_can_be_adopted() {
    let t = Team::new();
    let other = t._dir.path().join("copy");
    copy_dir(t.project.root(), &other);
    // Two machines, one sample: ann here, bea on the copy, both as revision 1.
    submit(&mut t.as_user("ann"), "s1", 5).unwrap();
    let copy = Project::open(&other).unwrap();
    Workflow::open(&copy, Some("bea"))
        .unwrap()
        .submit("s1", &mask(11), Category::StopPark, Source::Manual, 3.0)
        .unwrap();
    // Merge by copying files, as a shared drive would.
    copy_dir(&other.join("events"), &t.project.events_dir());
    copy_dir(&other.join("masks"), &t.project.root().join("masks"));

    let wf = Workflow::open(&t.project, None).unwrap();
    let flow = wf.state().sample("s1").unwrap();
    assert_eq!(flow.revisions.len(), 1);
    assert_eq!(flow.conflicts.len(), 1, "the loser is kept");
    let (winner, loser) = (flow.revisions[0].author.clone(), flow.conflicts[0].clone());
    assert_ne!(winner, loser.author);
    assert!(wf.state().ignored.is_empty());

    send_back(&mut t.as_user("r1"), "s1", 1).unwrap();
    send_back(&mut t.as_user("r2"), "s1", 1).unwrap();
    let mut ann = t.as_user("ann");
    ann.adopt_conflict("s1", &loser.event).unwrap();
    let rev2 = ann.state().sample("s1").unwrap().latest().unwrap().clone();
    assert_eq!((rev2.number, rev2.mask.as_str()), (2, loser.mask.as_str()));
    assert!(matches!(
        ann.adopt_conflict("s1", "nobody#9"),
        Err(WorkflowError::NoSuchConflict { .. })
    ));
}

/// `may_submit` (what the app greys Submit out with) says no exactly where a submit is
/// refused, with the same message, and yes where it goes through.
#[test]
fn may_submit_answers_as_the_submit_would() {
    use regseg_workflow::rules::may_submit;
    let t = Team::new();
    let agree = |user: &str, sample: &str| {
        // One window at a time: a second open of the user's log would be read-only.
        let asked = {
            let wf = t.as_user(user);
            may_submit(wf.state(), user, sample).map_err(|e| e.to_string())
        };
        let mut wf = t.as_user(user);
        let done = submit(&mut wf, sample, 5).map_err(|e| e.to_string());
        assert_eq!(
            asked.is_ok(),
            done.is_ok(),
            "{user} on {sample}: {asked:?} vs {done:?}"
        );
        if let (Err(a), Err(d)) = (&asked, &done) {
            assert_eq!(a, d);
        }
        asked
    };
    assert!(agree("r1", "s1").unwrap_err().contains("not an annotator"));
    let anyone = Workflow::open(&t.project, None).unwrap();
    let stranger = may_submit(anyone.state(), "zed", "s1")
        .unwrap_err()
        .to_string();
    assert!(
        stranger.contains("not on the project's roster"),
        "{stranger}"
    );
    assert!(agree("ann", "s1").is_ok());
    let refused = agree("ann", "s1").unwrap_err();
    assert!(refused.contains("in_review"), "{refused}");
    assert!(!refused.contains("InReview"), "one spelling: {refused}");
    accept(&mut t.as_user("r1"), "s1", 1).unwrap();
    accept(&mut t.as_user("r2"), "s1", 1).unwrap();
    assert!(agree("bea", "s1").unwrap_err().contains("reopen"));
}
