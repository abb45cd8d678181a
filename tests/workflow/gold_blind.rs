//! Blindness (docs/security.md, "Gold samples and traps"): nothing an annotator or a
//! reviewer is shown marks a gold sample or a trap: not their queues and views (the
//! state the workflow gives them), not `status`, not `history`, not exports (in
//! `gold.rs`). What the logs reveal to a reader of the files is said in the threat model.

use regseg_core::queue::{self, QueueFilter, SampleFacts, StateFilter};
use regseg_core::sample_state::SampleState;
use regseg_workflow::review_queue;
use regseg_workflow::team_queue;
use regseg_workflow::{SampleFlow, Workflow};

use super::gold::{
    Team, annotators_attempt, gold_and_traps, gold_mask, painted_and_accepted,
    reviewers_vote_on_traps, submit, vote,
};
use crate::common;

/// What a view shows of a flow: everything but event ids and times.
fn shape(flow: Option<&SampleFlow>) -> String {
    let Some(f) = flow else {
        return "none".into();
    };
    let revs: Vec<String> = f
        .revisions
        .iter()
        .map(|r| {
            format!(
                "r{} votes {} late {} other {} decision {:?} pre {} reply {:?}",
                r.number,
                r.votes.len(),
                r.late_votes.len(),
                r.other_mask_votes.len(),
                r.decision,
                r.pre_accepted,
                r.reply
            )
        })
        .collect();
    format!(
        "{:?} [{}] conflicts {} comments {} reopenings {} history {} gold {}",
        f.state,
        revs.join("; "),
        f.conflicts.len(),
        f.comments.len(),
        f.reopenings.len(),
        f.history.len(),
        f.gold.is_some()
    )
}

#[test]
fn an_annotator_is_served_gold_samples_as_any_to_do_sample_at_the_rate() {
    let t = Team::new();
    gold_and_traps(&t);
    let a2 = t.as_user("a2");
    let project = t.project();
    // A served gold sample reads exactly as a sample nobody touched.
    let untouched = SampleFlow::new();
    for i in 0..10 {
        let g = a2.state().sample(&format!("g{i}"));
        assert_eq!(shape(g), shape(Some(&untouched)), "g{i}");
        assert!(g.is_none_or(|f| f.gold.is_none()));
    }
    // The queue: the real to-do samples with a gold one after every real one (50 %),
    // in an order that depends on the user and the tokens only.
    let build = |wf: &Workflow| {
        let q = queue::build(
            project.samples(),
            |s| SampleFacts {
                state: wf.state().state_of(&s.token),
                category: s.suggested_category,
                own_rework: false,
            },
            &QueueFilter {
                state: StateFilter::ToDo,
                ..Default::default()
            },
        );
        let q = team_queue::annotate(project.samples(), wf, wf.user().unwrap(), q);
        q.iter()
            .map(|&i| project.samples()[i].token.clone())
            .collect::<Vec<_>>()
    };
    let q2 = build(&a2);
    assert_eq!(q2.len(), 20);
    for (n, tok) in q2.iter().enumerate() {
        assert_eq!(tok.starts_with('g'), n % 2 == 1, "{q2:?}");
    }
    assert_eq!(q2, build(&t.as_user("a2")), "the same order on every open");
    drop(a2);
    let q3 = build(&t.as_user("a3"));
    assert_ne!(q2, q3, "each annotator's own order");
    // a1 painted them: never served to a1.
    assert_eq!(build(&t.as_user("a1")).len(), 10);
    // At the default 5 %, ten samples to do are served with one gold sample.
    let mut boss = t.as_user("boss");
    boss.set_settings(Default::default()).unwrap();
    drop(boss);
    let q = build(&t.as_user("a2"));
    assert_eq!(q.iter().filter(|t| t.starts_with('g')).count(), 1);
    assert!(q[..10].iter().all(|t| t.starts_with('u')), "{q:?}");
    // Once submitted, it is in review like any submit, and never served again.
    let mut a2 = t.as_user("a2");
    let g = a2.served_gold()[0].clone();
    submit(&mut a2, &g, &gold_mask()).unwrap();
    let mut u = t.as_user("a3");
    submit(&mut u, "u0", &gold_mask()).unwrap();
    let a2 = t.as_user("a2");
    let mine = a2.state().sample(&g).unwrap();
    let real = a2.state().sample("u0").unwrap();
    assert_eq!(shape(Some(mine)), shape(Some(real)));
    assert!(!a2.served_gold().contains(&g));
}

#[test]
fn a_reviewer_sees_a_trap_as_any_revision_in_review() {
    let t = Team::new();
    gold_and_traps(&t);
    submit(&mut t.as_user("a2"), "u0", &gold_mask()).unwrap();
    let r1 = t.as_user("r1");
    let project = t.project();
    let queue = review_queue::awaiting_vote(project.samples(), r1.state(), "r1");
    assert_eq!(queue.len(), 11, "ten traps and one real revision");
    let trap = r1.state().sample("g0");
    let real = r1.state().sample("u0");
    assert_eq!(shape(trap), shape(real));
    let (t0, u0) = (
        trap.unwrap().latest().unwrap(),
        real.unwrap().latest().unwrap(),
    );
    assert_eq!((t0.number, t0.pre_accepted), (u0.number, u0.pre_accepted));
    assert_eq!(t0.source, u0.source);
    drop(r1);
    // After voting: shown with their vote, as a round still open.
    let mut r1 = t.as_user("r1");
    vote(&mut r1, "g0", 1, true).unwrap();
    vote(&mut r1, "u0", 1, true).unwrap();
    let r1 = t.as_user("r1");
    assert_eq!(
        shape(r1.state().sample("g0")),
        shape(r1.state().sample("u0"))
    );
    // A maintainer sees the truth: accepted, gold, with the trap and its vote.
    let boss = t.as_user("boss");
    let flow = boss.state().sample("g0").unwrap();
    assert_eq!(flow.state, SampleState::Accepted);
    assert_eq!(flow.gold.as_ref().unwrap().traps[0].votes.len(), 1);
}

#[test]
fn status_and_history_say_nothing_of_gold_or_traps() {
    let t = Team::new();
    let root = t.root.to_str().unwrap().to_string();
    let run = |args: &[&str]| {
        let mut all = vec![args[0], root.as_str()];
        all.extend(&args[1..]);
        common::ok(&common::regseg_in(&t.home, &all))
    };
    // Only the work before any gold: the same people's ordinary rounds.
    painted_and_accepted(&t);
    let status = run(&["status"]);
    let history: Vec<String> = ["", "--json"]
        .iter()
        .map(|flag| {
            let mut a = vec!["history", "g0"];
            if !flag.is_empty() {
                a.push(flag);
            }
            run(&a)
        })
        .collect();
    let by_state = |json: &str| {
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        (
            v["by_state"].clone(),
            v["by_category"].clone(),
            v["refused_events"].clone(),
        )
    };
    let status_json = by_state(&run(&["status", "--json"]));
    // Now the gold marks, traps, attempts and trap votes (a fresh team does the same
    // rounds again, so the helper is reused on a copy of this project).
    let mut boss = t.as_user("boss");
    for i in 0..10 {
        let g = format!("g{i}");
        boss.mark_gold(&g).unwrap();
        boss.make_trap(&g, None, &[regseg_core::degrade::Degrade::WrongLane])
            .unwrap();
    }
    drop(boss);
    reviewers_vote_on_traps(&t);
    let mut a2 = t.as_user("a2");
    for g in a2.served_gold().to_vec() {
        submit(&mut a2, &g, &gold_mask()).unwrap();
    }
    drop(a2);
    assert_eq!(run(&["status"]), status, "status");
    assert_eq!(by_state(&run(&["status", "--json"])), status_json);
    assert_eq!(run(&["history", "g0"]), history[0], "history");
    assert_eq!(run(&["history", "g0", "--json"]), history[1]);
    for who in ["a2", "r1"] {
        assert_eq!(run(&["history", "g0", "--user", who]), history[0], "{who}");
    }
    for out in [run(&["status"]), run(&["history", "g0"]), run(&["verify"])] {
        let lower = out.to_lowercase();
        assert!(!lower.contains("gold") && !lower.contains("trap"), "{out}");
    }
    // A maintainer's history shows them.
    let boss = run(&["history", "g0", "--user", "boss"]);
    assert!(
        boss.contains("marked gold") && boss.contains("made trap"),
        "{boss}"
    );
    let _ = annotators_attempt;
}
