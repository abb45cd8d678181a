//! Sync test: two copies of a project diverge (different people work in each), then their
//! files are merged by copying, as git or a shared drive would. The merge never conflicts
//! (each log has one writer, masks are content-addressed), the fold shows both sides'
//! work, and two revisions submitted for the same sample are both kept: the first in the
//! total order wins, the other is flagged as a conflict and can be adopted.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::verify::verify;
use regseg_workflow::{Event, EventKind, Source, Verdict, Workflow};

use crate::common;

/// Samples s1..s6; annotators ann (who works in copy A) and bob (copy B); reviewers
/// rev1, rev2 (A) and rev3, rev4 (B); the maintainer boss (B).
fn sample(i: usize) -> Sample {
    common::sample(format!("s{i}"), Split::Val, i, [40, 24])
}

fn create_project(root: &Path) -> Project {
    let file = common::project_file(
        "workflow-sync",
        &[
            ("ann", &[Role::Annotator]),
            ("bob", &[Role::Annotator]),
            ("rev1", &[Role::Reviewer]),
            ("rev2", &[Role::Reviewer]),
            ("rev3", &[Role::Reviewer]),
            ("rev4", &[Role::Reviewer]),
            ("boss", &[Role::Maintainer]),
        ],
    );
    let samples: Vec<Sample> = (1..=6).map(sample).collect();
    Project::create(root, file, &samples).expect("create project")
}

fn mask(seed: u32) -> Mask {
    let mut m = Mask::new(40, 24);
    for y in 8..24 {
        m.fill_span(y, seed % 10, 20 + (seed * 7 + y) % 20, true);
    }
    m
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).expect("mkdir");
    for entry in fs::read_dir(from).expect("read dir") {
        let entry = entry.expect("entry");
        let dest = to.join(entry.file_name());
        if entry.file_type().expect("file type").is_dir() {
            copy_tree(&entry.path(), &dest);
        } else {
            fs::copy(entry.path(), dest).expect("copy");
        }
    }
}

/// Brings `from`'s logs and masks into `to`, as a merge of the two folders would: a log
/// that only one side has is copied; a log both sides have must be one a prefix of the
/// other (one writer per log), and the longer wins; a mask both sides have must be the
/// same bytes. Returns how many files were copied.
fn merge_into(from: &Path, to: &Path) -> usize {
    let mut copied = 0;
    for (sub, ext) in [("events", "jsonl"), ("masks", "png")] {
        for entry in fs::read_dir(from.join(sub)).expect("read dir") {
            let path = entry.expect("entry").path();
            if path.extension().and_then(|e| e.to_str()) != Some(ext) {
                continue;
            }
            let dest = to.join(sub).join(path.file_name().expect("name"));
            let theirs = fs::read(&path).expect("read");
            match fs::read(&dest) {
                Err(_) => {}
                Ok(ours) if sub == "masks" => {
                    assert_eq!(
                        ours,
                        theirs,
                        "{}: same name, different mask",
                        dest.display()
                    );
                    continue;
                }
                Ok(ours) if ours.starts_with(&theirs) => continue,
                Ok(ours) => assert!(
                    theirs.starts_with(&ours),
                    "{}: both copies wrote this log; a merge would conflict",
                    dest.display()
                ),
            }
            fs::write(&dest, theirs).expect("write");
            copied += 1;
        }
    }
    copied
}

fn ids(events: &[Event]) -> BTreeSet<String> {
    events.iter().map(Event::id).collect()
}

fn open(root: &Path, user: &str) -> (Project, Workflow) {
    let project = Project::open(root).expect("open project");
    let wf = Workflow::open(&project, Some(user)).expect("open workflow");
    assert!(
        wf.read_only().is_none(),
        "{user} can write in {}",
        root.display()
    );
    (project, wf)
}

#[test]
fn diverged_copies_merge_by_copying_files_and_show_both_sides_work() {
    let dir = tempfile::tempdir().expect("temp dir");
    let base = dir.path().join("base");
    drop(create_project(&base));
    // Shared history before the copies part: s6 is accepted.
    {
        let (_p, mut ann) = open(&base, "ann");
        ann.submit("s6", &mask(6), Category::Turn, Source::Manual, 30.0)
            .expect("submit s6");
        for r in ["rev1", "rev3"] {
            let (_p, mut wf) = open(&base, r);
            wf.vote("s6", 1, Verdict::Accept, "", vec![])
                .expect("accept s6");
        }
    }
    let (root_a, root_b) = (dir.path().join("a"), dir.path().join("b"));
    copy_tree(&base, &root_a);
    copy_tree(&base, &root_b);

    // Copy A: ann annotates s1..s3, rev1 and rev2 review s1 and s2 (s2 twice).
    let (project_a, mut ann) = open(&root_a, "ann");
    for (s, m) in [("s1", 1), ("s2", 2)] {
        ann.submit(s, &mask(m), Category::Follow, Source::Manual, 20.0)
            .expect("submit");
    }
    let ann_s3 = ann
        .submit("s3", &mask(30), Category::Follow, Source::Manual, 20.0)
        .expect("submit s3 in A");
    {
        let (_p, mut rev1) = open(&root_a, "rev1");
        let (_p, mut rev2) = open(&root_a, "rev2");
        rev1.vote("s1", 1, Verdict::Accept, "", vec![])
            .expect("vote");
        rev2.vote("s1", 1, Verdict::Accept, "", vec![])
            .expect("vote");
        rev1.vote("s2", 1, Verdict::SendBack, "misses the bus lane", vec![])
            .expect("vote");
        rev2.vote("s2", 1, Verdict::SendBack, "the kerb is painted", vec![])
            .expect("vote");
        ann.submit("s2", &mask(22), Category::Follow, Source::Manual, 9.0)
            .expect("resubmit s2");
        rev1.vote("s2", 2, Verdict::Accept, "", vec![])
            .expect("vote");
        rev2.vote("s2", 2, Verdict::Accept, "", vec![])
            .expect("vote");
    }

    // Copy B: bob annotates s3..s5 (s3 first: both copies now have a revision 1 of s3),
    // rev3 and rev4 review, boss reopens s6.
    let (project_b, mut bob) = open(&root_b, "bob");
    let bob_s3 = bob
        .submit("s3", &mask(31), Category::Turn, Source::Manual, 25.0)
        .expect("submit s3 in B");
    for (s, m) in [("s4", 4), ("s5", 5)] {
        bob.submit(s, &mask(m), Category::Turn, Source::Manual, 25.0)
            .expect("submit");
    }
    {
        let (_p, mut rev3) = open(&root_b, "rev3");
        let (_p, mut rev4) = open(&root_b, "rev4");
        rev3.vote("s3", 1, Verdict::Accept, "", vec![])
            .expect("vote");
        rev4.vote("s3", 1, Verdict::Accept, "", vec![])
            .expect("vote");
        rev3.vote("s4", 1, Verdict::Accept, "", vec![])
            .expect("vote");
        rev4.vote(
            "s4",
            1,
            Verdict::SendBack,
            "the right lane is missing",
            vec![],
        )
        .expect("vote");
        let (_p, mut boss) = open(&root_b, "boss");
        boss.reopen("s6", "the parked cars are painted over")
            .expect("reopen s6");
    }

    let before_a = Workflow::open(&project_a, None)
        .expect("open A")
        .events()
        .to_vec();
    let before_b = Workflow::open(&project_b, None)
        .expect("open B")
        .events()
        .to_vec();
    // Each writer's first event in a copy follows its key registration: ann, rev1 and
    // rev3 in the base, rev2 in A, bob, rev4 and boss in B.
    assert_eq!(before_a.len(), 3 + 10 + 4);
    assert_eq!(before_b.len(), 3 + 8 + 6);

    // The merge: copy what each side lacks.
    assert!(merge_into(&root_b, &root_a) > 0);
    assert!(merge_into(&root_a, &root_b) > 0);
    assert_eq!(
        merge_into(&root_b, &root_a),
        0,
        "the copies are the same now"
    );

    let merged_a = Workflow::open(&project_a, None).expect("open merged A");
    let merged_b = Workflow::open(&project_b, None).expect("open merged B");
    assert_eq!(merged_a.state(), merged_b.state());
    assert_eq!(merged_a.events(), merged_b.events());
    // The windows left open during the merge catch up to the same state.
    ann.refresh().expect("refresh ann");
    bob.refresh().expect("refresh bob");
    assert_eq!(ann.state(), merged_a.state());
    assert_eq!(bob.state(), merged_a.state());

    // Nothing lost: every event of both sides, each once.
    let all: BTreeSet<String> = ids(&before_a).union(&ids(&before_b)).cloned().collect();
    assert_eq!(ids(merged_a.events()), all);
    assert_eq!(merged_a.events().len(), all.len());
    assert_eq!(all.len(), 3 + 10 + 8 + 7);

    // Both sides' work shows.
    let state = merged_a.state();
    assert!(state.ignored.is_empty(), "{:?}", state.ignored);
    let st = |s: &str| state.state_of(s);
    assert_eq!(st("s1"), SampleState::Accepted);
    assert_eq!(st("s2"), SampleState::Accepted);
    assert_eq!(state.sample("s2").expect("s2").revisions.len(), 2);
    assert_eq!(st("s4"), SampleState::InReview);
    assert_eq!(state.sample("s4").expect("s4").revisions[0].votes.len(), 2);
    assert_eq!(st("s5"), SampleState::InReview);
    assert_eq!(st("s6"), SampleState::NeedsRework);
    assert_eq!(state.sample("s6").expect("s6").reopenings.len(), 1);

    // s3: the revision first in the total order (Lamport clock, user, seq) wins; the
    // other is kept, flagged, with its mask.
    let (winner, loser) = if bob_s3.order_key() < ann_s3.order_key() {
        (&bob_s3, &ann_s3)
    } else {
        (&ann_s3, &bob_s3)
    };
    assert_eq!(
        winner.id(),
        bob_s3.id(),
        "bob submitted s3 first after the split"
    );
    let s3 = state.sample("s3").expect("s3");
    assert_eq!(s3.revisions.len(), 1);
    assert_eq!(s3.revisions[0].event, winner.id());
    assert_eq!(s3.revisions[0].author, "bob");
    assert_eq!(s3.conflicts.len(), 1);
    let conflict = &s3.conflicts[0];
    assert_eq!(conflict.event, loser.id());
    assert_eq!((conflict.author.as_str(), conflict.number), ("ann", 1));
    let EventKind::Submit {
        mask: loser_mask, ..
    } = &loser.kind
    else {
        unreachable!()
    };
    assert_eq!(&conflict.mask, loser_mask);
    let kept = merged_a
        .masks()
        .get(loser_mask)
        .expect("the losing mask is kept");
    assert_eq!(kept.as_bytes(), mask(30).as_bytes());
    assert_eq!(st("s3"), SampleState::Accepted);
    assert!(s3.history.contains(&loser.id()));

    for project in [&project_a, &project_b] {
        let report = verify(project);
        assert!(
            report.breaks.is_empty() && report.warnings.is_empty(),
            "{}",
            report.to_text()
        );
        assert_eq!(report.events, all.len());
    }

    // The conflicting revision can be adopted once the sample takes submits again.
    {
        let (_p, mut boss) = open(&root_a, "boss");
        boss.reopen("s3", "compare with ann's version")
            .expect("reopen s3");
    }
    ann.refresh().expect("refresh");
    let adopted = ann.adopt_conflict("s3", &loser.id()).expect("adopt");
    let s3 = ann.state().sample("s3").expect("s3");
    assert_eq!(s3.revisions.len(), 2);
    assert_eq!(
        (s3.revisions[1].number, &s3.revisions[1].mask),
        (2, loser_mask)
    );
    assert_eq!(s3.revisions[1].event, adopted.id());
    assert_eq!(ann.state().state_of("s3"), SampleState::InReview);
}

/// Votes name a revision only by its number, so votes cast in one copy on the revision
/// that later loses the race count, after the merge, for the winning revision, whose mask
/// those reviewers never saw. Here two reviewers accept ann's mask in copy A; bob's
/// revision 1 (submitted earlier in copy B, reviewed by nobody) wins, and comes out
/// accepted with their two votes.
#[test]

fn votes_on_a_revision_that_loses_a_race_do_not_count_for_the_winner() {
    let dir = tempfile::tempdir().expect("temp dir");
    let base = dir.path().join("base");
    drop(create_project(&base));
    let (root_a, root_b) = (dir.path().join("a"), dir.path().join("b"));
    copy_tree(&base, &root_a);
    copy_tree(&base, &root_b);
    {
        let (_p, mut bob) = open(&root_b, "bob");
        bob.submit("s3", &mask(31), Category::Turn, Source::Manual, 1.0)
            .expect("bob s3");
    }
    {
        let (_p, mut ann) = open(&root_a, "ann");
        ann.submit("s1", &mask(1), Category::Turn, Source::Manual, 1.0)
            .expect("ann s1");
        ann.submit("s3", &mask(30), Category::Turn, Source::Manual, 1.0)
            .expect("ann s3");
        for r in ["rev1", "rev2"] {
            let (_p, mut wf) = open(&root_a, r);
            wf.vote("s3", 1, Verdict::Accept, "", vec![])
                .expect("accept ann's s3");
        }
    }
    merge_into(&root_b, &root_a);
    let project = Project::open(&root_a).expect("open");
    let wf = Workflow::open(&project, None).expect("open");
    let s3 = wf.state().sample("s3").expect("s3");
    assert_eq!(s3.revisions[0].author, "bob");
    assert_eq!(s3.conflicts[0].author, "ann");
    // Nobody reviewed bob's mask: it must not be accepted with votes cast on ann's.
    assert!(
        s3.revisions[0].votes.is_empty(),
        "{:?}",
        s3.revisions[0].votes
    );
    assert_eq!(wf.state().state_of("s3"), SampleState::InReview);
    // History says which revision those votes were on: ann's, not the counted bob's.
    let out = common::ok(&common::regseg(&[
        "history",
        root_a.to_str().unwrap(),
        "s3",
    ]));
    for r in ["rev1", "rev2"] {
        let line = out
            .lines()
            .find(|l| l.contains(&format!(" {r} ")))
            .unwrap_or_else(|| panic!("no vote of {r}:\n{out}"));
        assert!(
            line.contains("accepted the other revision 1 (ann's, mask")
                && line.contains("lost the race"),
            "{line}"
        );
    }
}

/// A resubmit made in one copy while the other copy accepted the previous revision: after
/// the merge the acceptance comes first, and the new revision is only an ignored event
/// ("a maintainer must reopen it first"), not a conflict that is shown and can be adopted.
#[test]

fn a_resubmit_racing_an_acceptance_is_kept_as_a_conflict() {
    let dir = tempfile::tempdir().expect("temp dir");
    let base = dir.path().join("base");
    drop(create_project(&base));
    {
        let (_p, mut ann) = open(&base, "ann");
        ann.submit("s1", &mask(1), Category::Turn, Source::Manual, 1.0)
            .expect("submit");
    }
    let (root_a, root_b) = (dir.path().join("a"), dir.path().join("b"));
    copy_tree(&base, &root_a);
    copy_tree(&base, &root_b);
    // B: rev1 and rev2 accept revision 1.
    for r in ["rev1", "rev2"] {
        let (_p, mut wf) = open(&root_b, r);
        wf.vote("s1", 1, Verdict::Accept, "", vec![])
            .expect("accept");
    }
    // A: rev3 and rev4 send it back, and ann submits revision 2.
    for r in ["rev3", "rev4"] {
        let (_p, mut wf) = open(&root_a, r);
        wf.vote("s1", 1, Verdict::SendBack, "the lane is missing", vec![])
            .expect("send back");
    }
    let rev2 = {
        let (_p, mut ann) = open(&root_a, "ann");
        ann.submit("s1", &mask(11), Category::Turn, Source::Manual, 1.0)
            .expect("resubmit")
    };
    merge_into(&root_b, &root_a);
    let project = Project::open(&root_a).expect("open");
    let wf = Workflow::open(&project, None).expect("open");
    let s1 = wf.state().sample("s1").expect("s1");
    assert_eq!(
        s1.revisions[0].decision,
        Some(regseg_workflow::Decision::Accepted)
    );
    // ann's revision 2 must still be visible and adoptable.
    assert!(
        s1.revisions
            .iter()
            .chain(&s1.conflicts)
            .any(|r| r.event == rev2.id()),
        "revision 2 is gone from the state; ignored: {:?}",
        wf.state().ignored
    );
}
