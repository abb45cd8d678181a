//! Gold samples, review traps and the quality report (docs/workflow.md, "Gold samples,
//! traps and assignments"): a scripted team of three annotators and three reviewers,
//! ten gold samples and ten traps, through the real write path; the report's numbers
//! against hand-computed ones; the events through merge, sync and verify; exports and
//! statistics without traps.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use regseg_core::category::Category;
use regseg_core::degrade::Degrade;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::export::{self, ExportOptions, Format, ImageMode, Progress};
use regseg_workflow::quality::{self, QualityReport, wilson};
use regseg_workflow::review_queue;
use regseg_workflow::verify::verify;
use regseg_workflow::{KeyStore, Source, Verdict, Workflow, WorkflowError, stats};

use crate::common;

pub const W: u32 = 16;
pub const H: u32 = 9;

/// g0..g9 become gold (g0..g4 stop_park, g5..g9 follow); u0..u9 stay to do.
fn samples() -> Vec<Sample> {
    let mut v = Vec::new();
    for i in 0..10 {
        let (cat, cmd) = if i < 5 {
            (Category::StopPark, "park behind the van")
        } else {
            (Category::Follow, "follow the white car")
        };
        v.push(Sample {
            image_size: Some([W, H]),
            suggested_category: cat,
            ..Sample::new(format!("g{i}"), Split::Train, format!("g{i}.jpg"), cmd)
        });
    }
    for i in 0..10 {
        v.push(Sample {
            image_size: Some([W, H]),
            suggested_category: Category::Turn,
            ..Sample::new(
                format!("u{i}"),
                Split::Train,
                format!("u{i}.jpg"),
                "turn left",
            )
        });
    }
    v
}

pub struct Team {
    pub dir: tempfile::TempDir,
    pub root: PathBuf,
    /// The data home (keys, caches): a copy of the project shares it with the original.
    pub home: PathBuf,
}

impl Team {
    pub fn new() -> Team {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("p");
        let file = common::project_file(
            "team",
            &[
                ("a1", &[Role::Annotator]),
                ("a2", &[Role::Annotator]),
                ("a3", &[Role::Annotator]),
                ("r1", &[Role::Reviewer]),
                ("r2", &[Role::Reviewer]),
                ("r3", &[Role::Reviewer]),
                ("boss", &[Role::Maintainer]),
            ],
        );
        Project::create(&root, file, &samples()).unwrap();
        let home = dir.path().join("home");
        Team { dir, root, home }
    }

    /// A copy of the project folder in a folder of its own, with the same data home.
    pub fn copy(&self) -> Team {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("p");
        copy_tree(&self.root, &root);
        Team {
            dir,
            root,
            home: self.home.clone(),
        }
    }

    pub fn project(&self) -> Project {
        Project::open(&self.root).unwrap()
    }

    pub fn keys(&self) -> KeyStore {
        KeyStore::at(self.home.join("keys"))
    }

    pub fn as_user(&self, user: &str) -> Workflow {
        Workflow::open_with_keys(&self.project(), Some(user), self.keys()).unwrap()
    }

    pub fn reader(&self) -> Workflow {
        Workflow::open_with_keys(&self.project(), None, self.keys()).unwrap()
    }
}

/// The gold mask: rows 2..=6, columns 2..=9 (40 pixels).
pub fn gold_mask() -> Mask {
    rect(2, 6, 2, 9)
}

pub fn rect(y0: u32, y1: u32, x0: u32, x1: u32) -> Mask {
    let mut m = Mask::new(W, H);
    for y in y0..=y1 {
        m.fill_span(y, x0, x1 + 1, true);
    }
    m
}

pub fn submit(wf: &mut Workflow, token: &str, m: &Mask) -> Result<(), WorkflowError> {
    wf.submit(token, m, Category::Other, Source::Manual, 5.0)
        .map(|_| ())
}

pub fn vote(wf: &mut Workflow, token: &str, rev: u32, accept: bool) -> Result<(), WorkflowError> {
    let (v, c) = if accept {
        (Verdict::Accept, "")
    } else {
        (Verdict::SendBack, "the region is off")
    };
    wf.vote(token, rev, v, c, vec![]).map(|_| ())
}

/// a1 paints the ten gold samples; r1 and r2 accept each; r3 sends back g0 and g1 first
/// (false alarms to be). The maintainer then marks them gold and makes one trap each:
/// shift:4 on g0..g4, erode:1 on g5..g9. The gold rate is 50 %, so with ten samples to
/// do an annotator is served all ten.
pub fn gold_and_traps(t: &Team) {
    painted_and_accepted(t);
    mark_gold_and_traps(t);
}

/// The rounds before any gold: a1 paints g0..g9; r1 and r2 accept each, r3 sends back
/// g0 and g1 first.
pub fn painted_and_accepted(t: &Team) {
    let mut a1 = t.as_user("a1");
    for i in 0..10 {
        submit(&mut a1, &format!("g{i}"), &gold_mask()).unwrap();
    }
    drop(a1);
    let (mut r1, mut r2, mut r3) = (t.as_user("r1"), t.as_user("r2"), t.as_user("r3"));
    for i in 0..10 {
        let g = format!("g{i}");
        for wf in [&mut r1, &mut r2, &mut r3] {
            wf.refresh().unwrap();
        }
        vote(&mut r1, &g, 1, true).unwrap();
        if i < 2 {
            vote(&mut r3, &g, 1, false).unwrap();
        }
        vote(&mut r2, &g, 1, true).unwrap();
    }
}

/// The maintainer marks g0..g9 gold (rate 50 %) and makes one trap each.
fn mark_gold_and_traps(t: &Team) {
    let mut boss = t.as_user("boss");
    boss.set_settings(Settings {
        team: regseg_core::team_settings::TeamSettings {
            gold_rate_percent: 50,
            ..Default::default()
        },
        ..Settings::default()
    })
    .unwrap();
    for i in 0..10 {
        let g = format!("g{i}");
        boss.mark_gold(&g).unwrap();
        let kind = if i < 5 {
            Degrade::Shift { dx: 4, dy: 0 }
        } else {
            Degrade::Erode(1)
        };
        boss.make_trap(&g, None, &[kind]).unwrap();
    }
}

/// Reviewers vote on what their queue shows: r1 sends back every trap, r2 the first
/// seven (g0..g6), r3 the first three (g0..g2); the rest are accepted.
pub fn reviewers_vote_on_traps(t: &Team) {
    for (who, caught) in [("r1", 10), ("r2", 7), ("r3", 3)] {
        let mut wf = t.as_user(who);
        let project = t.project();
        let queue = review_queue::awaiting_vote(project.samples(), wf.state(), who);
        let tokens: Vec<String> = queue
            .iter()
            .map(|it| project.samples()[it.index].token.clone())
            .collect();
        let mut expected: Vec<String> = (0..10).map(|i| format!("g{i}")).collect();
        expected.sort();
        let mut got = tokens.clone();
        got.sort();
        assert_eq!(got, expected, "{who}'s queue holds the ten traps");
        for it in &queue {
            assert_eq!((it.revision, it.author.as_str()), (1, "a1"));
        }
        for i in 0..10 {
            vote(&mut wf, &format!("g{i}"), 1, i >= caught).unwrap();
        }
        assert!(
            review_queue::awaiting_vote(project.samples(), wf.state(), who).is_empty(),
            "{who} voted on every trap"
        );
    }
}

/// a2 submits the gold mask on g0..g4 and it shifted right by 4 on g5..g9; a3 submits
/// it grown by one pixel on g0..g3 only.
pub fn annotators_attempt(t: &Team, who: &[&str]) {
    for &w in who {
        let mut wf = t.as_user(w);
        let mut served: Vec<String> = wf.served_gold().to_vec();
        served.sort();
        let all: Vec<String> = (0..10).map(|i| format!("g{i}")).collect();
        assert_eq!(served, all, "{w} is served the ten gold samples");
        for i in 0..10 {
            let g = format!("g{i}");
            let flow = wf.state().sample(&g).cloned().unwrap_or_default();
            assert_eq!(flow.state, SampleState::Unannotated, "{w} sees {g} to do");
            assert!(flow.revisions.is_empty() && flow.comments.is_empty());
            let m = match (w, i) {
                ("a2", i) if i < 5 => gold_mask(),
                ("a2", _) => rect(2, 6, 6, 13),
                (_, i) if i < 4 => rect(1, 7, 1, 10),
                _ => continue,
            };
            submit(&mut wf, &g, &m).unwrap();
            assert_eq!(wf.state().state_of(&g), SampleState::InReview);
        }
    }
}

fn report(wf: &Workflow) -> QualityReport {
    quality::compute(wf.true_state(), wf.masks(), &|t| {
        wf.category_of(t).unwrap_or(Category::Other)
    })
}

fn close(a: Option<f64>, b: f64) {
    let a = a.expect("a value");
    assert!((a - b).abs() < 1e-12, "{a} != {b}");
}

/// The numbers, computed by hand:
/// - a2: g0..g4 IoU 1 and hits; g5..g9 shifted by 4: 20 shared of 60 pixels (1/3), the
///   centroid (9.5, 4) rounds to column 10, outside: a miss. Mean (5 + 5/3) / 10 = 2/3.
/// - a3: g0..g3 grown to rows 1..=7, columns 1..=10 (70 pixels, the 40 gold ones in it):
///   IoU 4/7, the centroid (5.5, 4) -> (6, 4) inside: four hits.
/// - r1 catches 10 of 10, r2 7 (g0..g4 stop_park, g5, g6 follow), r3 3 (stop_park).
/// - false alarms: r3 sent back g0 and g1 (2 of 2), r1 and r2 none of 10.
fn check_numbers(r: &QualityReport) {
    assert_eq!(
        (
            r.gold_samples,
            r.traps,
            r.attempts,
            r.trap_votes,
            r.gold_votes
        ),
        (10, 10, 14, 30, 22)
    );
    assert!(
        !r.annotators.contains_key("a1"),
        "a1 painted the gold samples"
    );
    let a2 = &r.annotators["a2"];
    assert_eq!(a2.all.attempts, 10);
    close(a2.all.mean_iou, (5.0 + 5.0 / 3.0) / 10.0);
    assert_eq!((a2.all.hits.count, a2.all.hits.of), (5, 10));
    close(a2.all.hits.rate, 0.5);
    let sp = &a2.by_category["stop_park"];
    assert_eq!((sp.attempts, sp.hits.count), (5, 5));
    close(sp.mean_iou, 1.0);
    let fo = &a2.by_category["follow"];
    assert_eq!((fo.attempts, fo.hits.count), (5, 0));
    close(fo.mean_iou, 1.0 / 3.0);
    let a3 = &r.annotators["a3"];
    assert_eq!(
        (a3.all.attempts, a3.all.hits.count, a3.all.hits.of),
        (4, 4, 4)
    );
    close(a3.all.mean_iou, 4.0 / 7.0);
    assert_eq!(
        a3.by_category.keys().copied().collect::<Vec<_>>(),
        ["stop_park"]
    );
    for (who, caught, alarms, voted) in [("r1", 10, 0, 10), ("r2", 7, 0, 10), ("r3", 3, 2, 2)] {
        let q = &r.reviewers[who];
        assert_eq!(
            (q.all.catches.count, q.all.catches.of),
            (caught, 10),
            "{who}"
        );
        assert_eq!(
            (q.all.false_alarms.count, q.all.false_alarms.of),
            (alarms, voted),
            "{who}"
        );
        assert_eq!(q.all.catches.wilson, wilson(caught, 10));
    }
    let r2 = &r.reviewers["r2"];
    assert_eq!(r2.by_category["stop_park"].catches.count, 5);
    assert_eq!(r2.by_category["follow"].catches.count, 2);
    // 7 of 10: the textbook Wilson interval 0.3968 .. 0.8922.
    let [lo, hi] = r2.all.catches.wilson.unwrap();
    assert!(
        (lo - 0.3968).abs() < 1e-4 && (hi - 0.8922).abs() < 1e-4,
        "{lo} {hi}"
    );
    // Flags at the default thresholds (IoU 0.80, hits 90 %, catches 70 %, alarms 20 %).
    assert_eq!(a2.flags.len(), 2, "{:?}", a2.flags);
    assert_eq!(a3.flags.len(), 1, "{:?}", a3.flags);
    assert!(r.reviewers["r1"].flags.is_empty() && r2.flags.is_empty());
    assert_eq!(
        r.reviewers["r3"].flags.len(),
        2,
        "{:?}",
        r.reviewers["r3"].flags
    );
}

#[test]
fn a_scripted_team_gets_the_hand_computed_quality_report() {
    let t = Team::new();
    gold_and_traps(&t);
    reviewers_vote_on_traps(&t);
    annotators_attempt(&t, &["a2", "a3"]);
    let wf = t.reader();
    check_numbers(&report(&wf));
    // Nothing changed a gold sample's state or rounds.
    for i in 0..10 {
        let flow = wf.true_state().sample(&format!("g{i}")).unwrap();
        assert_eq!(flow.state, SampleState::Accepted);
        assert_eq!(flow.revisions.len(), 1);
        assert!(flow.conflicts.is_empty());
        let votes = flow.revisions[0].votes.len() + flow.revisions[0].late_votes.len();
        assert_eq!(votes, if i < 2 { 3 } else { 2 });
    }
    for i in 0..10 {
        assert_eq!(
            wf.state().state_of(&format!("u{i}")),
            SampleState::Unannotated
        );
    }
    // The CLI prints the same numbers.
    let home = t.home.clone();
    let root = t.root.to_str().unwrap();
    let out = common::regseg_in(
        &home,
        &["status", root, "--quality", "--user", "boss", "--json"],
    );
    let json: serde_json::Value = serde_json::from_str(&common::ok(&out)).unwrap();
    let q = &json["quality"];
    assert_eq!(q["attempts"], 14);
    assert_eq!(q["annotators"]["a2"]["hits"]["count"], 5);
    assert_eq!(q["reviewers"]["r2"]["catches"]["count"], 7);
    let text = common::ok(&common::regseg_in(
        &home,
        &["status", root, "--quality", "--user", "boss"],
    ));
    assert!(text.contains("flagged: r3"), "{text}");
    // Only a maintainer asks for it.
    let out = common::regseg_in(&home, &["status", root, "--quality", "--user", "a2"]);
    assert_eq!(out.status.code(), Some(2), "an error exits 2");
}

#[test]
fn only_a_maintainer_marks_gold_and_makes_traps_and_served_work_never_counts_twice() {
    let t = Team::new();
    let mut a1 = t.as_user("a1");
    submit(&mut a1, "g0", &gold_mask()).unwrap();
    drop(a1);
    let mut boss = t.as_user("boss");
    // Not accepted yet.
    assert!(matches!(
        boss.mark_gold("g0"),
        Err(WorkflowError::WrongState { .. })
    ));
    drop(boss);
    vote(&mut t.as_user("r1"), "g0", 1, true).unwrap();
    vote(&mut t.as_user("r2"), "g0", 1, true).unwrap();
    for who in ["a2", "r1"] {
        let err = t.as_user(who).mark_gold("g0").unwrap_err();
        assert!(matches!(err, WorkflowError::NotAMaintainer { .. }), "{err}");
        let err = t
            .as_user(who)
            .make_trap("g0", None, &[Degrade::WrongLane])
            .unwrap_err();
        assert!(
            matches!(
                err,
                WorkflowError::NotAMaintainer { .. } | WorkflowError::BadValue { .. }
            ),
            "{err}"
        );
    }
    let mut boss = t.as_user("boss");
    boss.mark_gold("g0").unwrap();
    assert!(boss.mark_gold("g0").is_err(), "already gold");
    boss.make_trap("g0", Some("lane"), &[Degrade::WrongLane])
        .unwrap();
    assert!(
        boss.make_trap("g0", Some("lane"), &[Degrade::Dilate(2)])
            .is_err(),
        "a second trap with that name"
    );
    // A reopen of a gold sample is refused: unmark it first.
    assert!(boss.reopen("g0", "wrong").is_err());
    drop(boss);
    // a2 attempts once; a second submit is refused as any in-review sample's would be.
    let mut a2 = t.as_user("a2");
    submit(&mut a2, "g0", &gold_mask()).unwrap();
    let err = submit(&mut a2, "g0", &gold_mask()).unwrap_err();
    assert!(matches!(err, WorkflowError::WrongState { .. }), "{err}");
    drop(a2);
    // r1 votes on the trap once.
    let mut r1 = t.as_user("r1");
    vote(&mut r1, "g0", 1, false).unwrap();
    assert!(vote(&mut r1, "g0", 1, true).is_err());
    drop(r1);
    let wf = t.reader();
    let r = report(&wf);
    assert_eq!((r.attempts, r.trap_votes), (1, 1));
    // Unmarked: its attempts and traps no longer count, and it reopens.
    let mut boss = t.as_user("boss");
    boss.unmark_gold("g0").unwrap();
    let r = report(&boss);
    assert_eq!((r.gold_samples, r.attempts, r.trap_votes), (0, 0, 0));
    boss.reopen("g0", "redo").unwrap();
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for entry in fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let dest = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &dest);
        } else {
            fs::copy(entry.path(), dest).unwrap();
        }
    }
}

#[test]
fn gold_and_trap_events_survive_merge_sync_and_verify() {
    let t = Team::new();
    gold_and_traps(&t);
    // Copy B is made; reviewers work in A, the annotators in B; then B's logs and masks
    // are copied into A, as git or a shared drive would.
    let b = t.copy();
    reviewers_vote_on_traps(&t);
    annotators_attempt(&b, &["a2", "a3"]);
    // Each log has one writer: B's new logs (the annotators') and its masks.
    for log in ["events/a2.jsonl", "events/a3.jsonl"] {
        fs::copy(b.root.join(log), t.root.join(log)).unwrap();
    }
    copy_tree(&b.root.join("masks"), &t.root.join("masks"));
    let wf = t.reader();
    check_numbers(&report(&wf));
    let v = verify(&t.project());
    assert!(v.is_clean(), "{}", v.to_text());
    // Every gold, trap, attempt and trap-vote line is signed and counted.
    assert!(
        wf.true_state().ignored.is_empty(),
        "{:?}",
        wf.true_state().ignored
    );
    assert_eq!(wf.true_state().signing.unsigned, 0);
    // A synced copy folds to the same report.
    let c = t.copy();
    assert_eq!(report(&c.reader()), report(&wf));
    // A changed trap line breaks its log's chain and signature.
    let log = t.root.join("events/boss.jsonl");
    let text = fs::read_to_string(&log).unwrap();
    fs::write(&log, text.replacen("\"shift:4\"", "\"shift:5\"", 1)).unwrap();
    let v = verify(&t.project());
    assert!(!v.is_clean(), "a forged trap line is a break");
}

#[test]
fn exports_and_statistics_leave_traps_and_attempts_out() {
    let t = Team::new();
    gold_and_traps(&t);
    let out_before = t.dir.path().join("before");
    let opts = ExportOptions {
        images: ImageMode::None,
        ..ExportOptions::new([Format::Png])
    };
    let run = |wf: &Workflow, out: &Path| {
        export::export(
            &t.project(),
            wf,
            out,
            &opts,
            &Progress::new(),
            &AtomicBool::new(false),
        )
        .unwrap()
    };
    run(&t.reader(), &out_before);
    reviewers_vote_on_traps(&t);
    annotators_attempt(&t, &["a2", "a3"]);
    let out_after = t.dir.path().join("after");
    run(&t.reader(), &out_after);
    let out_annotator = t.dir.path().join("as-a2");
    run(&t.as_user("a2"), &out_annotator);
    let files = |d: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = Vec::new();
        for e in walk(d) {
            let rel = e.strip_prefix(d).unwrap().display().to_string();
            if !rel.contains("manifest") {
                v.push((rel, fs::read(&e).unwrap()));
            }
        }
        v.sort();
        v
    };
    assert_eq!(
        files(&out_before),
        files(&out_after),
        "traps and attempts change nothing"
    );
    assert_eq!(
        files(&out_before),
        files(&out_annotator),
        "the same whoever exports"
    );
    // Ten accepted samples, each with its gold mask, nothing else.
    let pngs = files(&out_after)
        .into_iter()
        .filter(|(n, _)| n.ends_with(".png"))
        .count();
    assert_eq!(pngs, 10);
    let wf = t.reader();
    let s = stats::compute(wf.true_state(), Some(wf.masks()));
    assert_eq!(
        (
            s.gold_samples_left_out,
            s.gold_votes_left_out,
            s.trap_votes_left_out
        ),
        (10, 22, 30)
    );
    assert_eq!(
        s.kappa_revisions, 0,
        "the gold rounds are left out of the agreement"
    );
    assert!(s.votes_per_reviewer.is_empty());
}

pub fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn the_gold_command_marks_makes_traps_lists_and_sets_the_rate() {
    let t = Team::new();
    let mut a1 = t.as_user("a1");
    for g in ["g0", "g1"] {
        submit(&mut a1, g, &gold_mask()).unwrap();
    }
    drop(a1);
    for r in ["r1", "r2"] {
        let mut wf = t.as_user(r);
        vote(&mut wf, "g0", 1, true).unwrap();
        vote(&mut wf, "g1", 1, true).unwrap();
    }
    let root = t.root.to_str().unwrap().to_string();
    let run = |args: &[&str]| {
        let mut all = vec!["gold", root.as_str(), "--user"];
        all.extend(args);
        common::regseg_in(&t.home, &all)
    };
    common::ok(&run(&["boss", "--add", "g0", "g1"]));
    common::ok(&run(&[
        "boss", "--trap", "g0", "--kind", "shift:4", "--kind", "erode:1", "--name", "off",
    ]));
    let bad = run(&["boss", "--trap", "g1", "--kind", "blur:3"]);
    assert_eq!(bad.status.code(), Some(2), "an error exits 2");
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown trap kind"));
    common::ok(&run(&["boss", "--remove", "g1"]));
    common::ok(&run(&["boss", "--rate", "10", "--min-iou", "75"]));
    let listed: serde_json::Value =
        serde_json::from_str(&common::ok(&run(&["boss", "--list", "--json"]))).unwrap();
    assert_eq!(listed.as_array().unwrap().len(), 1);
    assert_eq!(listed[0]["sample"], "g0");
    assert_eq!(listed[0]["traps"][0]["name"], "off");
    assert_eq!(
        listed[0]["traps"][0]["kinds"],
        serde_json::json!(["shift:4", "erode:1"])
    );
    let team = t.reader().true_state().settings.team.clone();
    assert_eq!(
        (team.gold_rate_percent, team.min_gold_iou_percent),
        (10, 75)
    );
    // Not a maintainer: refused, and the list is the maintainers'.
    for args in [&["a1", "--add", "g1"][..], &["r1", "--list"]] {
        assert_eq!(run(args).status.code(), Some(2), "{args:?}");
    }
    // The trap's mask is the gold mask shifted by 4, then eroded by 1.
    let wf = t.reader();
    let trap = &regseg_workflow::gold::active(wf.true_state().sample("g0").unwrap())
        .unwrap()
        .traps[0];
    let expected = regseg_core::degrade::apply_all(
        &gold_mask(),
        &[Degrade::Shift { dx: 4, dy: 0 }, Degrade::Erode(1)],
    );
    assert!(wf.masks().get(&trap.mask).unwrap().as_bytes() == expected.as_bytes());
}
