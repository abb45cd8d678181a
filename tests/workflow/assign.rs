//! Assignments (docs/workflow.md, "Gold samples, traps and assignments"): `regseg assign`
//! by filter and round-robin, queues with a person's own assignments first, work given
//! to others left out, unassigned work hidden where the project says so, open counts.

use regseg_core::queue::{self, QueueFilter, SampleFacts, StateFilter};
use regseg_workflow::Workflow;
use regseg_workflow::assign::{Task, open_counts};
use regseg_workflow::review_queue;
use regseg_workflow::team_queue;

use super::gold::{Team, gold_mask, submit};
use crate::common;

fn todo_queue(t: &Team, wf: &Workflow) -> Vec<String> {
    let project = t.project();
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
    team_queue::annotate(project.samples(), wf, wf.user().unwrap(), q)
        .into_iter()
        .map(|i| project.samples()[i].token.clone())
        .collect()
}

#[test]
fn assignments_by_filter_and_round_robin_order_each_queue() {
    let t = Team::new();
    let root = t.root.to_str().unwrap().to_string();
    let assign = |args: &[&str]| {
        let mut all = vec!["assign", root.as_str(), "--user", "boss", "--json"];
        all.extend(args);
        let out = common::regseg_in(&t.home, &all);
        serde_json::from_str::<serde_json::Value>(&common::ok(&out)).unwrap()
    };
    // Three follow samples (g5, g6, g7) to a2 by filter and count.
    let out = assign(&["--to", "a2", "--category", "follow", "--count", "3"]);
    assert_eq!(out["members"]["a2"], serde_json::json!(["g5", "g6", "g7"]));
    // The rest of the unannotated ones, round-robin over a1..a3 (a2 already holds 3).
    let out = assign(&["--state", "unannotated", "--count", "8"]);
    let n = |who: &str| out["members"][who].as_array().map_or(0, |a| a.len());
    assert_eq!((n("a1"), n("a2"), n("a3")), (4, 1, 3), "{out}");
    assert_eq!(out["members"]["a1"][0], "g0");
    // Not a maintainer: refused, nothing written.
    let refused = common::regseg_in(&t.home, &["assign", &root, "--user", "a1", "--to", "a1"]);
    assert_eq!(refused.status.code(), Some(2), "an error exits 2");
    let wf = t.reader();
    let open = open_counts(wf.true_state());
    assert_eq!(open["a2"][&Task::Annotate], 4);
    // a2's queue: their four first (g5, g6, g7 and the round-robin one), then the work
    // nobody holds; nothing given to a1 or a3.
    let a2 = t.as_user("a2");
    let q = todo_queue(&t, &a2);
    let mine = &wf.true_state().assignments;
    assert_eq!(&q[..3], ["g5", "g6", "g7"]);
    assert!(q[..4].iter().all(|s| mine.annotate[s] == "a2"), "{q:?}");
    assert!(
        q[4..].iter().all(|s| !mine.annotate.contains_key(s)),
        "{q:?}"
    );
    assert_eq!(q.len(), 4 + (20 - 11));
    drop(a2);
    // Hidden: only their own.
    let mut boss = t.as_user("boss");
    let mut settings = boss.state().settings.clone();
    settings.team.hide_unassigned = true;
    settings.team.gold_rate_percent = 0;
    boss.set_settings(settings).unwrap();
    drop(boss);
    assert_eq!(todo_queue(&t, &t.as_user("a2")).len(), 4);
    // Review assignments: r1 holds u0; a revision of u0 and one of u1 are in review.
    assign(&["--to", "r1", "--task", "review", "--sample", "u0"]);
    let mut a1 = t.as_user("a1");
    submit(&mut a1, "u1", &gold_mask()).unwrap();
    submit(&mut a1, "u0", &gold_mask()).unwrap();
    drop(a1);
    let project = t.project();
    let review = |who: &str| {
        let wf = t.as_user(who);
        let items = review_queue::awaiting_vote(project.samples(), wf.state(), who);
        team_queue::review(project.samples(), &wf, who, items)
            .into_iter()
            .map(|it| project.samples()[it.index].token.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(review("r1"), ["u0"], "hidden: only their own");
    assert!(review("r2").is_empty(), "u0 is r1's, u1 nobody's (hidden)");
    let mut boss = t.as_user("boss");
    let mut settings = boss.state().settings.clone();
    settings.team.hide_unassigned = false;
    boss.set_settings(settings).unwrap();
    drop(boss);
    assert_eq!(
        review("r1"),
        ["u0", "u1"],
        "own first, then the oldest unassigned"
    );
    assert_eq!(review("r2"), ["u1"]);
    // Taken back.
    assign(&[
        "--to", "r1", "--task", "review", "--sample", "u0", "--remove",
    ]);
    assert_eq!(review("r2"), ["u1", "u0"]);
    assert_eq!(open_counts(t.reader().true_state()).get("r1"), None);
}
