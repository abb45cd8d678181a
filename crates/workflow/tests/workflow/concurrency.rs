//! Concurrency test: two processes of different users write to one project for a few
//! seconds at once (the annotator submitting, the reviewer voting), while this process
//! writes as a third user and keeps refreshing a reader. Afterwards every acknowledged
//! event is there, `verify` is clean, and the Lamport clocks respect what each writer saw.
//! A second `Workflow` of a user whose log another process holds is read-only and says so.
//!
//! The writers are this test binary run again (`child_writer` acts only when
//! `REGSEG_CONC_CHILD` names a project).

use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_png::encode_png;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, ProjectFile, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::verify::verify;
use regseg_workflow::{Decision, Event, EventKind, Pin, Source, Verdict, Workflow, WorkflowError};

use crate::child_writer;
use crate::common;
use regseg_core::rng::Rng;

const SAMPLES: usize = 300;
/// How long each writer writes.
const WRITE_FOR: Duration = Duration::from_secs(3);

fn token(i: usize) -> String {
    format!("s{i:04}")
}

fn sample(i: usize) -> Sample {
    common::sample(token(i), Split::Val, i, [48, 27])
}

/// A panel of one (quorum one), so one reviewer decides every round and the two writers
/// keep handing samples to each other: submit, vote, resubmit, …
fn create_project(root: &Path) -> Project {
    let file = ProjectFile {
        settings: Settings {
            panel_size: 1,
            quorum: 1,
            ..Settings::default()
        },
        ..common::project_file(
            "workflow-concurrency",
            &[
                ("ann", &[Role::Annotator]),
                ("rev1", &[Role::Reviewer]),
                ("boss", &[Role::Maintainer]),
            ],
        )
    };
    let samples: Vec<Sample> = (0..SAMPLES).map(sample).collect();
    Project::create(root, file, &samples).expect("create project")
}

fn mask_for(sample: usize, revision: u32) -> Mask {
    let mut m = Mask::new(48, 27);
    for y in 10..27 {
        let w = (sample as u32 * 7 + revision * 13 + y) % 40;
        m.fill_span(y, 24u32.saturating_sub(w / 2), 24 + w / 2 + 1, true);
    }
    m.fill_span(0, 0, 1 + sample as u32 % 48, true);
    m.fill_span(1, 0, 1 + revision % 48, true);
    m
}

/// `user seq` and `kind sample` of an event, as the writers acknowledge them.
fn describe(e: &Event) -> (String, String) {
    (
        format!("{} {}", e.user, e.seq),
        format!("{} {}", e.kind.name(), e.kind.sample().unwrap_or("-")),
    )
}

// ---------------------------------------------------------------------------------------
// The writers (child processes).

fn write_one(wf: &mut Workflow, user: &str, rng: &mut Rng) -> Result<Event, WorkflowError> {
    wf.refresh()?;
    let start = rng.below(SAMPLES);
    let mut order = (0..SAMPLES).map(|i| (start + i) % SAMPLES);
    let state = wf.state();
    if user == "ann" {
        let todo = order.find(|&i| {
            matches!(
                state.state_of(&token(i)),
                SampleState::Unannotated | SampleState::NeedsRework
            )
        });
        match todo {
            Some(i) => {
                let s = token(i);
                let revision = state
                    .sample(&s)
                    .and_then(|f| f.latest())
                    .map_or(1, |r| r.number + 1);
                wf.submit(
                    &s,
                    &mask_for(i, revision),
                    Category::Turn,
                    Source::Manual,
                    8.0,
                )
            }
            None => wf.comment(&token(start), None, "all done, waiting", vec![]),
        }
    } else {
        let todo = order.find_map(|i| {
            let s = token(i);
            (state.state_of(&s) == SampleState::InReview).then(|| {
                let number = state
                    .sample(&s)
                    .and_then(|f| f.latest())
                    .map_or(0, |r| r.number);
                (s, number)
            })
        });
        match todo {
            Some((s, revision)) if rng.below(4) == 0 => {
                wf.vote(&s, revision, Verdict::Accept, "", vec![])
            }
            Some((s, revision)) => wf.vote(
                &s,
                revision,
                Verdict::SendBack,
                "the bus lane is not navigable",
                vec![Pin { x: 12.0, y: 20.0 }],
            ),
            None => wf.comment(&token(start), None, "queue empty", vec![]),
        }
    }
}

/// A writer: opens the project as its user, says `READY`, and on `GO` writes
/// for [`WRITE_FOR`], printing `ACK <user> <seq> <kind> <sample>` after each write.
#[test]
fn child_writer() {
    let Some((root, user, seed)) = child_writer::args() else {
        return;
    };
    let mut rng = Rng::new(seed);
    let project = Project::open(&root).expect("open project");
    let mut wf = Workflow::open(&project, Some(&user)).expect("open workflow");
    let mut out = std::io::stdout().lock();
    if let Some(why) = wf.read_only() {
        writeln!(out, "\nREADONLY {why}")
            .and_then(|_| out.flush())
            .expect("stdout");
        return;
    }
    writeln!(out, "\nREADY")
        .and_then(|_| out.flush())
        .expect("stdout");
    let mut go = String::new();
    if std::io::stdin().read_line(&mut go).expect("stdin") == 0 || go.trim() != "GO" {
        return;
    }
    let deadline = Instant::now() + WRITE_FOR;
    while Instant::now() < deadline {
        match write_one(&mut wf, &user, &mut rng) {
            Ok(e) => {
                let (id, what) = describe(&e);
                writeln!(out, "ACK {id} {what}")
            }
            Err(e) => writeln!(out, "REFUSED {e}"),
        }
        .and_then(|_| out.flush())
        .expect("stdout");
    }
    writeln!(out, "DONE")
        .and_then(|_| out.flush())
        .expect("stdout");
}

// ---------------------------------------------------------------------------------------
// The parent.

#[derive(Default, Debug)]
struct Heard {
    acks: Vec<(String, String)>,
    refused: Vec<String>,
    done: bool,
}

struct Writer {
    user: &'static str,
    child: Child,
    stdin: ChildStdin,
    ready: mpsc::Receiver<String>,
    lines: thread::JoinHandle<Heard>,
}

impl Writer {
    fn spawn(root: &Path, user: &'static str, seed: u64) -> Writer {
        let mut child = child_writer::spawn(
            "concurrency::child_writer",
            root,
            user,
            seed,
            Stdio::inherit(),
        );
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (ready_tx, ready) = mpsc::channel();
        let lines = thread::spawn(move || {
            let mut heard = Heard::default();
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(i) = line.find("ACK ") {
                    let f: Vec<&str> = line[i + 4..].split(' ').collect();
                    assert_eq!(f.len(), 4, "{line}");
                    heard
                        .acks
                        .push((format!("{} {}", f[0], f[1]), format!("{} {}", f[2], f[3])));
                } else if let Some(i) = line.find("REFUSED ") {
                    heard.refused.push(line[i..].to_string());
                } else if line.contains("READY") || line.contains("READONLY") {
                    let _ = ready_tx.send(line);
                } else if line.contains("DONE") {
                    heard.done = true;
                }
            }
            heard
        });
        Writer {
            user,
            child,
            stdin,
            ready,
            lines,
        }
    }

    fn wait_ready(&self) {
        let line = self
            .ready
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("{}'s writer never started", self.user));
        assert!(line.contains("READY"), "{}'s writer: {line}", self.user);
    }

    fn go(&mut self) {
        writeln!(self.stdin, "GO")
            .and_then(|_| self.stdin.flush())
            .expect("start the writer");
    }

    /// Waits for the writer to finish on its own (killing it after a generous limit).
    fn finish(mut self) -> Heard {
        let limit = Instant::now() + WRITE_FOR + Duration::from_secs(60);
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                assert!(status.success(), "{}'s writer failed: {status}", self.user);
                break;
            }
            if Instant::now() > limit {
                let _ = self.child.kill();
                panic!("{}'s writer did not finish", self.user);
            }
            thread::sleep(Duration::from_millis(20));
        }
        self.lines.join().expect("reader thread")
    }
}

/// A second window of a user whose log another process holds: read-only, says why, and
/// every write is refused with that reason before anything is stored.
fn assert_read_only(project: &Project, user: &str) {
    let mut wf = Workflow::open(project, Some(user)).expect("open a second time");
    let why = wf
        .read_only()
        .expect("read-only while another process holds the log");
    assert!(
        matches!(&why, WorkflowError::ReadOnly { user: u, .. } if u == user),
        "{why:?}"
    );
    assert!(why.to_string().contains("read-only"), "{why}");
    let mask = mask_for(9999, 77);
    let hash = sha256_hex(&encode_png(&mask));
    let refused = [
        wf.submit(&token(0), &mask, Category::Turn, Source::Manual, 1.0),
        wf.vote(&token(0), 1, Verdict::Accept, "", vec![]),
        wf.comment(&token(0), None, "from the second window", vec![]),
    ];
    for r in refused {
        assert_eq!(r.expect_err("refused"), why);
    }
    assert!(
        !wf.masks().contains(&hash),
        "a refused submit stored its mask"
    );
}

#[test]
fn two_processes_write_at_once_and_nothing_is_lost() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    let project = create_project(&root);
    let mut ann = Writer::spawn(&root, "ann", 1);
    let mut rev = Writer::spawn(&root, "rev1", 2);
    ann.wait_ready();
    rev.wait_ready();
    // Both logs are held by the writers now.
    assert_read_only(&project, "ann");
    assert_read_only(&project, "rev1");

    // While they write, this process writes as a third user and keeps a reader refreshed.
    let mut boss = Workflow::open(&project, Some("boss")).expect("open boss");
    assert!(boss.read_only().is_none());
    let mut reader = Workflow::open(&project, None).expect("open reader");
    let mut boss_acks = Vec::new();
    ann.go();
    rev.go();
    let until = Instant::now() + WRITE_FOR;
    let mut refreshes = 0;
    while Instant::now() < until {
        let s = token(boss_acks.len() % SAMPLES);
        let e = boss
            .comment(&s, None, "keep going", vec![])
            .expect("boss comments");
        boss_acks.push(describe(&e));
        for _ in 0..5 {
            reader.refresh().expect("refresh while others write");
            refreshes += 1;
        }
        thread::sleep(Duration::from_millis(5));
    }
    let heard_ann = ann.finish();
    let heard_rev = rev.finish();
    drop(boss);

    for (user, h) in [("ann", &heard_ann), ("rev1", &heard_rev)] {
        assert!(h.done, "{user}'s writer did not finish its loop");
        assert!(
            h.refused.is_empty(),
            "{user}: valid writes were refused: {:?}",
            &h.refused[..h.refused.len().min(5)]
        );
    }

    // Every acknowledged event is there, as acknowledged, and nothing else.
    let project = Project::open(&root).expect("reopen project");
    let wf =
        Workflow::open(&project, Some("ann")).expect("ann writes again once the writer is gone");
    assert!(wf.read_only().is_none());
    // Each writer's key registration is written with its first event, unacknowledged.
    let present: HashMap<String, String> = wf
        .events()
        .iter()
        .filter(|e| e.kind.name() != "key")
        .map(describe)
        .collect();
    let acked: Vec<&(String, String)> = heard_ann
        .acks
        .iter()
        .chain(&heard_rev.acks)
        .chain(&boss_acks)
        .collect();
    for (id, what) in &acked {
        assert_eq!(
            present.get(id),
            Some(what),
            "acknowledged event {id} ({what}) is missing"
        );
    }
    assert_eq!(present.len(), acked.len(), "events nobody acknowledged");

    // The reader that refreshed during the writes, caught up, agrees with a fresh open.
    reader.refresh().expect("refresh");
    assert_eq!(reader.state(), wf.state());
    assert_eq!(reader.events(), wf.events());
    assert!(reader.problems().is_empty(), "{:?}", reader.problems());

    let report = verify(&project);
    assert!(
        report.breaks.is_empty() && report.warnings.is_empty(),
        "{}",
        report.to_text()
    );
    assert_eq!(
        report.events,
        wf.events().len(),
        "acknowledged events and keys"
    );

    // Lamport order: each log's clocks rise with its seqs, and every event comes after
    // what its writer had seen: a vote after the submit it judges, a resubmit after the
    // vote that sent the sample back.
    let mut by_user: BTreeMap<&str, Vec<&Event>> = BTreeMap::new();
    for e in wf.events() {
        by_user.entry(e.user.as_str()).or_default().push(e);
    }
    for (user, events) in &mut by_user {
        events.sort_by_key(|e| e.seq);
        for pair in events.windows(2) {
            assert!(
                pair[0].clock < pair[1].clock,
                "{user}: seq {} has clock {} but seq {} has {}",
                pair[0].seq,
                pair[0].clock,
                pair[1].seq,
                pair[1].clock
            );
        }
    }
    let mut submits: HashMap<(&str, u32), &Event> = HashMap::new();
    let mut votes: HashMap<(&str, u32), &Event> = HashMap::new();
    for e in wf.events() {
        match &e.kind {
            EventKind::Submit {
                sample, revision, ..
            } => assert!(submits.insert((sample.as_str(), *revision), e).is_none()),
            EventKind::Vote {
                sample, revision, ..
            } => assert!(votes.insert((sample.as_str(), *revision), e).is_none()),
            _ => {}
        }
    }
    for (&(sample, revision), vote) in &votes {
        let submit = submits[&(sample, revision)];
        assert!(
            vote.clock > submit.clock,
            "{} votes on {sample} r{revision} before {} submitted it",
            vote.id(),
            submit.id()
        );
    }
    for (&(sample, revision), submit) in &submits {
        if revision > 1 {
            let vote = votes[&(sample, revision - 1)];
            assert!(
                submit.clock > vote.clock,
                "{} resubmits {sample} before {} sent it back",
                submit.id(),
                vote.id()
            );
        }
    }

    // The two really wrote at the same time: their events interleave in the total order,
    // and the rounds went back and forth.
    let switches = wf
        .events()
        .windows(2)
        .filter(|w| w[0].user != w[1].user && w[0].user != "boss" && w[1].user != "boss")
        .count();
    let state = wf.state();
    assert!(
        state.ignored.is_empty(),
        "{:?}",
        &state.ignored[..state.ignored.len().min(5)]
    );
    let revisions: Vec<_> = state.samples.values().flat_map(|f| &f.revisions).collect();
    assert!(state.samples.values().all(|f| f.conflicts.is_empty()));
    assert!(revisions.iter().all(|r| r.late_votes.is_empty()));
    let sent_back = revisions
        .iter()
        .filter(|r| r.decision == Some(Decision::SentBack))
        .count();
    let accepted = revisions
        .iter()
        .filter(|r| r.decision == Some(Decision::Accepted))
        .count();
    eprintln!(
        "{} events ({} ann, {} rev1, {} boss), {switches} switches between the writers, {sent_back} sent back, {accepted} accepted, {refreshes} refreshes",
        acked.len(),
        heard_ann.acks.len(),
        heard_rev.acks.len(),
        boss_acks.len()
    );
    assert!(
        heard_ann.acks.len() > 50 && heard_rev.acks.len() > 50,
        "the writers hardly wrote"
    );
    assert!(
        switches > 20 && sent_back > 10 && accepted > 5,
        "the writers did not take turns"
    );
}
