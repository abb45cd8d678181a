//! Votes bind to the mask they judged (issue 17). Found by merging two copies of a
//! project: ann submitted mask X for a sample on copy A and mask Y on copy B, both as
//! `ann#8`; rev1 and rev2 accepted Y on B. Copying B's `rev1.jsonl` and `rev2.jsonl` into A
//! must not make the sample accepted on A with mask X, which no reviewer saw.

use std::fs;

use regseg_core::category::Category;
use regseg_core::sample_state::SampleState;
use regseg_workflow::verify::verify;
use regseg_workflow::{Refusal, Source, Verdict};

use crate::common;
use crate::signatures::{Team, copy_tree, mask, seen};

#[test]
fn votes_copied_from_another_copy_do_not_accept_a_mask_they_never_judged() {
    let team = Team::new();
    {
        // Shared history: ann's key and six submits, so her next event is ann#8.
        let mut ann = team.open("ann");
        for i in 1..=6 {
            ann.submit(
                &format!("s{i}"),
                &mask(i),
                Category::Turn,
                Source::Manual,
                1.0,
            )
            .expect("submit");
        }
    }
    let (a, b) = (team.dir.path().join("a"), team.dir.path().join("b"));
    copy_tree(&team.root, &a);
    copy_tree(&team.root, &b);
    let (x, y) = (mask(70), mask(71));
    let on_a = team
        .open_at(&a, "ann")
        .submit("s7", &x, Category::Turn, Source::Manual, 1.0)
        .expect("X on A");
    let on_b = team
        .open_at(&b, "ann")
        .submit("s7", &y, Category::Turn, Source::Manual, 1.0)
        .expect("Y on B");
    assert_eq!((on_a.id(), on_b.id()), ("ann#8".into(), "ann#8".into()));
    for r in ["rev1", "rev2"] {
        team.open_at(&b, r)
            .vote("s7", 1, Verdict::Accept, "", vec![])
            .expect("accept Y on B");
    }
    let project_a = regseg_core::project::Project::open(&a).unwrap();
    let wf = regseg_workflow::Workflow::open(&project_a, None).unwrap();
    let before = seen(&wf);
    let x_hash = wf.state().sample("s7").unwrap().revisions[0].mask.clone();

    // The merge of the two reviewers' logs (and nothing else) into A.
    for r in ["rev1", "rev2"] {
        fs::copy(
            b.join(format!("events/{r}.jsonl")),
            a.join(format!("events/{r}.jsonl")),
        )
        .unwrap();
    }
    let wf = regseg_workflow::Workflow::open(&project_a, None).unwrap();
    let flow = wf.state().sample("s7").unwrap();
    assert_eq!(
        wf.state().state_of("s7"),
        SampleState::InReview,
        "not accepted with X"
    );
    let rev = &flow.revisions[0];
    assert_eq!(rev.mask, x_hash);
    assert!(rev.votes.is_empty(), "{:?}", rev.votes);
    // The votes are kept, shown as a conflict, with the mask they judged.
    assert_eq!(rev.other_mask_votes.len(), 2);
    let y_hash = rev.other_mask_votes[0].mask.clone();
    assert_ne!(y_hash, x_hash);
    let refused: Vec<_> = wf
        .state()
        .ignored
        .iter()
        .map(|i| (i.event.as_str(), i.refusal))
        .collect();
    assert_eq!(
        refused,
        [
            ("rev1#2", Refusal::OtherMask),
            ("rev2#2", Refusal::OtherMask)
        ]
    );
    assert!(wf.state().ignored[0].reason.contains(&y_hash));
    assert!(wf.state().ignored[0].reason.contains(&x_hash));
    // Everything else is as it was (the reviewers' keys are new in A: they registered them).
    let mut after = seen(&wf);
    after.samples.get_mut("s7").unwrap().revisions[0]
        .other_mask_votes
        .clear();
    after
        .samples
        .get_mut("s7")
        .unwrap()
        .history
        .retain(|h| !h.starts_with("rev"));
    assert!(after.keys.contains_key("rev1") && after.keys.contains_key("rev2"));
    let mut expected = before;
    expected.keys = after.keys.clone();
    assert_eq!(after, expected);

    // verify: a break at each vote's file and line, exit 1.
    let report = verify(&project_a);
    for r in ["rev1", "rev2"] {
        assert!(
            report
                .breaks
                .iter()
                .any(|f| f.file.ends_with(&format!("{r}.jsonl"))
                    && f.line == Some(2)
                    && f.message.contains("judged mask")),
            "{}",
            report.to_text()
        );
    }
    let root = a.to_str().unwrap();
    let out = team.cli(&["verify", root]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("rev1.jsonl: line 2"));
    // status and history say so too.
    let status = common::ok(&team.cli(&["status", root]));
    assert!(
        status.contains("rev2.jsonl: line 2") && status.contains("judged mask"),
        "{status}"
    );
    let history = common::ok(&team.cli(&["history", root, "s7"]));
    assert!(
        history.contains(&format!("rev1 voted on revision 1 with mask {y_hash}")),
        "{history}"
    );
}

#[test]
fn conflicting_revisions_are_named_by_their_mask_and_adopted_by_it() {
    let team = Team::new();
    let (a, b) = (team.dir.path().join("a"), team.dir.path().join("b"));
    copy_tree(&team.root, &a);
    copy_tree(&team.root, &b);
    // eve submits s1 on B first, then ann on A: ann's revision 1 loses the race.
    team.open_at(&b, "eve")
        .submit("s1", &mask(10), Category::Turn, Source::Manual, 1.0)
        .unwrap();
    let mut ann = team.open_at(&a, "ann");
    for i in 3..=5 {
        ann.submit(
            &format!("s{i}"),
            &mask(i),
            Category::Turn,
            Source::Manual,
            1.0,
        )
        .unwrap();
    }
    let lost = ann
        .submit("s1", &mask(11), Category::Turn, Source::Manual, 1.0)
        .unwrap();
    drop(ann);
    // The merge: B's log of eve and its masks.
    fs::copy(b.join("events/eve.jsonl"), a.join("events/eve.jsonl")).unwrap();
    for m in fs::read_dir(b.join("masks")).unwrap() {
        let m = m.unwrap();
        let _ = fs::copy(m.path(), a.join("masks").join(m.file_name()));
    }
    let root = a.to_str().unwrap();
    let project = regseg_core::project::Project::open(&a).unwrap();
    let wf = regseg_workflow::Workflow::open(&project, None).unwrap();
    let s1 = wf.state().sample("s1").unwrap();
    assert_eq!(s1.revisions[0].author, "eve");
    let conflict = &s1.conflicts[0];
    assert_eq!(conflict.event, lost.id());
    let history = common::ok(&team.cli(&["history", root, "s1"]));
    assert!(
        history.contains(&format!("--adopt {}", conflict.mask)),
        "{history}"
    );
    assert!(!history.contains("--adopt ann#"), "{history}");
    // Send eve's revision back, then adopt ann's by a prefix of its mask's hash.
    for r in ["rev1", "rev2"] {
        team.open_at(&a, r)
            .vote("s1", 1, Verdict::SendBack, "compare with ann's", vec![])
            .unwrap();
    }
    let prefix = &conflict.mask[..12];
    let out = team.cli(&[
        "submit", root, "--user", "ann", "--sample", "s1", "--adopt", prefix,
    ]);
    common::ok(&out);
    let wf = regseg_workflow::Workflow::open(&project, None).unwrap();
    let s1 = wf.state().sample("s1").unwrap();
    assert_eq!(s1.revisions[1].mask, conflict.mask);
    assert_eq!(wf.state().state_of("s1"), SampleState::InReview);
    let unknown = team.cli(&[
        "submit",
        root,
        "--user",
        "ann",
        "--sample",
        "s1",
        "--adopt",
        "deadbeefdead",
    ]);
    assert_eq!(unknown.status.code(), Some(2));
}
