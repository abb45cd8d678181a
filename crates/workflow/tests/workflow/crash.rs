//! Crash test of the write path: writers killed with SIGKILL at random moments lose
//! nothing they acknowledged, and the project opens and verifies after every kill.
//!
//! The test re-runs its own binary as the writer (`child_writer` acts only when
//! `REGSEG_CRASH_CHILD` names a project). Each round starts two writers at once, the
//! annotator submitting and one of the reviewers voting, and kills each after a random
//! 0–40 ms; 100 rounds make 200 kills. A writer prints `ACK <user> <seq> <kind> <sample>`
//! after each write has returned (the event is fsync'd), so everything the parent read
//! must be in the logs afterwards.
//!
//! A kill between `write` and `fsync` still leaves the bytes in the page cache, so torn
//! lines hardly ever happen this way; `a_torn_last_line_is_quarantined_and_the_log_goes_on`
//! makes one by hand.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, Role};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::log::quarantine_path;
use regseg_workflow::verify::{VerifyReport, verify};
use regseg_workflow::{EventKind, Pin, Source, Verdict, Workflow};

use crate::child_writer;
use crate::common;
use regseg_core::rng::Rng;

const SAMPLES: usize = 400;
const REVIEWERS: [&str; 3] = ["rev1", "rev2", "rev3"];
const ROUNDS: usize = 100;
/// Rounds whose writers are started ahead of time.
const AHEAD: usize = 2;

fn token(i: usize) -> String {
    format!("s{i:04}")
}

fn sample(i: usize) -> Sample {
    common::sample(token(i), Split::Train, i, [48, 27])
}

fn create_project(root: &Path, samples: usize) -> Project {
    let mut roster: Vec<(&str, &[Role])> =
        vec![("ann", &[Role::Annotator]), ("boss", &[Role::Maintainer])];
    roster.extend(REVIEWERS.iter().map(|r| (*r, &[Role::Reviewer][..])));
    let file = common::project_file("workflow-crash", &roster);
    let samples: Vec<Sample> = (0..samples).map(sample).collect();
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

// ---------------------------------------------------------------------------------------
// The writer (runs in the child process).

/// One write the writer's user can make now: the annotator submits the first sample that
/// needs work, a reviewer votes on the first revision awaiting their vote; with nothing
/// to do, either comments.
fn write_one(wf: &mut Workflow, user: &str, rng: &mut Rng) -> Result<(String, String), String> {
    wf.refresh().map_err(|e| e.to_string())?;
    let start = rng.below(SAMPLES);
    let order = (0..SAMPLES).map(|i| (start + i) % SAMPLES);
    let state = wf.state();
    let event = if user == "ann" {
        let todo = order.clone().find(|&i| {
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
                    Category::Follow,
                    Source::Manual,
                    12.5,
                )
            }
            None => return idle(wf, &token(start), "waiting for reviews", rng),
        }
    } else {
        let todo = order.clone().find_map(|i| {
            let s = token(i);
            let rev = state.sample(&s)?.latest()?;
            let open = state.state_of(&s) == SampleState::InReview
                && rev.author != user
                && !rev.votes.iter().any(|v| v.user == user);
            open.then_some((s, rev.number))
        });
        match todo {
            Some((s, revision)) if rng.below(10) < 6 => {
                wf.vote(&s, revision, Verdict::Accept, "", vec![])
            }
            Some((s, revision)) => wf.vote(
                &s,
                revision,
                Verdict::SendBack,
                "the right lane is missing",
                vec![Pin { x: 30.0, y: 20.0 }],
            ),
            None => return idle(wf, &token(start), "nothing to review", rng),
        }
    };
    let event = event.map_err(|e| e.to_string())?;
    Ok((
        format!("{} {}", event.user, event.seq),
        format!(
            "{} {}",
            event.kind.name(),
            event.kind.sample().unwrap_or("-")
        ),
    ))
}

/// With nothing to do: now and then a comment, else a short wait (so the logs grow less
/// with chatter than with submits and votes). `Err("")` means nothing was written.
fn idle(
    wf: &mut Workflow,
    sample: &str,
    text: &str,
    rng: &mut Rng,
) -> Result<(String, String), String> {
    if rng.below(4) != 0 {
        thread::sleep(Duration::from_millis(1));
        return Err(String::new());
    }
    let event = wf
        .comment(sample, None, text, vec![])
        .map_err(|e| e.to_string())?;
    Ok((
        format!("{} {}", event.user, event.seq),
        format!(
            "{} {}",
            event.kind.name(),
            event.kind.sample().unwrap_or("-")
        ),
    ))
}

/// The writer. It starts (the slow part: loading the test binary) before its round, then
/// waits: on `OPEN` it opens the project as its user and says `READY`; on `GO`
/// it writes until killed (or, should the parent fail to kill it, for at most 20 s).
/// End of input (the parent is gone) ends it.
#[test]
fn child_writer() {
    let Some((root, user, seed)) = child_writer::args() else {
        return;
    };
    let mut rng = Rng::new(seed);
    let mut input = std::io::stdin().lock();
    let mut next = |expected: &str| {
        let mut command = String::new();
        input.read_line(&mut command).expect("stdin") > 0 && command.trim() == expected
    };
    if !next("OPEN") {
        return;
    }
    let project = Project::open(Path::new(&root)).expect("open project");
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
    if !next("GO") {
        return;
    }
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        match write_one(&mut wf, &user, &mut rng) {
            Ok((id, what)) => writeln!(out, "ACK {id} {what}"),
            Err(e) if e.is_empty() => continue,
            Err(e) => writeln!(out, "REFUSED {e}"),
        }
        .and_then(|_| out.flush())
        .expect("stdout");
    }
}

// ---------------------------------------------------------------------------------------
// The parent.

/// What the parent heard from one writer.
#[derive(Default)]
struct Heard {
    /// (`user seq`, `kind sample`) of every acknowledged write.
    acks: Vec<(String, String)>,
    refused: Vec<String>,
    other: Vec<String>,
}

struct Writer {
    user: String,
    child: Child,
    stdin: ChildStdin,
    ready: mpsc::Receiver<String>,
    lines: thread::JoinHandle<Heard>,
}

impl Writer {
    /// Starts a writer process; it waits for [`Writer::open`].
    fn spawn(root: &Path, user: &str, seed: u64) -> Writer {
        let mut child = child_writer::spawn("crash::child_writer", root, user, seed, Stdio::null());
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (ready_tx, ready) = mpsc::channel();
        let lines = thread::spawn(move || {
            let mut heard = Heard::default();
            for line in BufReader::new(stdout).lines() {
                // A line cut by the kill has no newline; it was never acknowledged.
                let Ok(line) = line else { break };
                if let Some(i) = line.find("ACK ") {
                    let f: Vec<&str> = line[i + 4..].split(' ').collect();
                    if f.len() == 4 {
                        heard
                            .acks
                            .push((format!("{} {}", f[0], f[1]), format!("{} {}", f[2], f[3])));
                        continue;
                    }
                }
                if let Some(i) = line.find("REFUSED ") {
                    heard.refused.push(line[i..].to_string());
                } else if line.contains("READY") || line.contains("READONLY") {
                    let _ = ready_tx.send(line);
                } else if !line.trim().is_empty() {
                    heard.other.push(line);
                }
            }
            heard
        });
        Writer {
            user: user.into(),
            child,
            stdin,
            ready,
            lines,
        }
    }

    fn tell(&mut self, what: &str) {
        writeln!(self.stdin, "{what}")
            .and_then(|_| self.stdin.flush())
            .expect("tell the writer");
    }

    /// Has the writer open the project, and waits until it holds its log.
    fn open(&mut self) {
        self.tell("OPEN");
        let line = self
            .ready
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("{}'s writer never opened the project", self.user));
        assert!(line.contains("READY"), "{}'s writer: {line}", self.user);
    }

    /// Kills the writer (`Child::kill` is SIGKILL on unix) and returns what it said.
    fn kill(mut self) -> Heard {
        let _ = self.child.kill();
        self.child.wait().expect("wait for writer");
        self.lines.join().expect("reader thread")
    }
}

fn torn_warnings(report: &VerifyReport) -> Vec<String> {
    report
        .warnings
        .iter()
        .filter(|w| w.message.contains("torn"))
        .map(|w| w.to_string())
        .collect()
}

/// Breaks: none. Warnings: at most one torn last line per log, saying it is (or will be)
/// quarantined, and notes about quarantine files; no event was refused by the fold.
fn check_report(report: &VerifyReport, context: &str) {
    assert!(report.breaks.is_empty(), "{context}: {}", report.to_text());
    let mut torn_per_log: HashMap<&str, usize> = HashMap::new();
    for w in &report.warnings {
        if w.message.contains("torn") {
            assert!(w.message.contains("quarantined"), "{context}: {w}");
            *torn_per_log.entry(w.file.as_str()).or_default() += 1;
        } else {
            assert!(
                w.message.contains("quarantined line(s) kept"),
                "{context}: unexpected warning {w}"
            );
        }
    }
    assert!(
        torn_per_log.values().all(|&n| n <= 1),
        "{context}: {}",
        report.to_text()
    );
}

#[test]
fn writers_killed_at_random_lose_nothing_they_acknowledged() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    drop(create_project(&root, SAMPLES));
    let mut rng = Rng::new(0x5eed_c0de);
    // Every acknowledged event of every round so far: `user seq` -> `kind sample`.
    let mut acked: BTreeMap<String, String> = BTreeMap::new();
    let (mut kills, mut submits, mut votes, mut torn_tails) = (0usize, 0usize, 0usize, 0usize);
    let started = Instant::now();
    // Writers for the next rounds start while this one runs and is checked: starting (the
    // test binary loads libtorch) is the slow part. They wait, idle, until their round.
    let spawn_pair = |round: usize, rng: &mut Rng| {
        let reviewer = REVIEWERS[round % REVIEWERS.len()];
        [
            Writer::spawn(&root, "ann", rng.next_u64()),
            Writer::spawn(&root, reviewer, rng.next_u64()),
        ]
    };
    let mut waiting: VecDeque<[Writer; 2]> = (0..AHEAD.min(ROUNDS))
        .map(|r| spawn_pair(r, &mut rng))
        .collect();
    for round in 0..ROUNDS {
        let reviewer = REVIEWERS[round % REVIEWERS.len()];
        let [mut ann, mut rev] = waiting.pop_front().expect("writers for this round");
        ann.open();
        rev.open();
        let (d_ann, d_rev) = (rng.below(41) as u64, rng.below(41) as u64);
        ann.tell("GO");
        rev.tell("GO");
        let (first, second, d1, d2) = if d_ann <= d_rev {
            (ann, rev, d_ann, d_rev)
        } else {
            (rev, ann, d_rev, d_ann)
        };
        thread::sleep(Duration::from_millis(d1));
        let mut heard = vec![first.kill()];
        thread::sleep(Duration::from_millis(d2 - d1));
        heard.push(second.kill());
        kills += 2;
        if round + AHEAD < ROUNDS {
            waiting.push_back(spawn_pair(round + AHEAD, &mut rng));
        }
        let context =
            format!("round {round} (ann and {reviewer}, killed after {d_ann} and {d_rev} ms)");
        for h in &heard {
            assert!(
                h.refused.is_empty(),
                "{context}: a valid write was refused: {:?}",
                h.refused
            );
            assert!(
                h.other
                    .iter()
                    .all(|l| !l.contains("panicked") && !l.contains("FAILED")),
                "{context}: {:?}",
                h.other
            );
            for (id, what) in &h.acks {
                submits += what.starts_with("submit") as usize;
                votes += what.starts_with("vote") as usize;
                assert!(
                    acked.insert(id.clone(), what.clone()).is_none(),
                    "{context}: {id} acknowledged twice"
                );
            }
        }

        // Before anyone reopens: at most a torn tail per log, nothing broken.
        let project = Project::open(&root).expect("open project");
        let report = verify(&project);
        check_report(&report, &context);
        let (torn_before, counted) = (torn_warnings(&report).len(), report.events);

        // The kill released the locks: both users open writable, which quarantines any
        // torn tail; every acknowledged event is there, as acknowledged.
        let wf_ann = Workflow::open(&project, Some("ann")).expect("open ann");
        let wf_rev = Workflow::open(&project, Some(reviewer)).expect("open reviewer");
        assert!(
            wf_ann.read_only().is_none() && wf_rev.read_only().is_none(),
            "{context}: lock not released"
        );
        let present: HashMap<String, String> = wf_ann
            .events()
            .iter()
            .map(|e| {
                (
                    format!("{} {}", e.user, e.seq),
                    format!("{} {}", e.kind.name(), e.kind.sample().unwrap_or("-")),
                )
            })
            .collect();
        for (id, what) in &acked {
            assert_eq!(
                present.get(id),
                Some(what),
                "{context}: acknowledged event {id} ({what}) is missing"
            );
        }
        assert!(
            wf_ann.state().ignored.is_empty(),
            "{context}: {:?}",
            wf_ann.state().ignored
        );
        assert_eq!(wf_ann.state(), wf_rev.state());
        drop((wf_ann, wf_rev));

        assert_eq!(
            counted,
            present.len(),
            "{context}: verify and the fold count different events"
        );
        // Reopening changed the logs only if there was a torn tail to cut off.
        if torn_before > 0 {
            torn_tails += torn_before;
            let report = verify(&project);
            check_report(&report, &context);
            assert!(
                torn_warnings(&report).is_empty(),
                "{context}: torn tails left after reopening"
            );
            assert_eq!(report.events, present.len());
        }
    }
    eprintln!(
        "{kills} kills in {:.1} s: {} events acknowledged ({submits} submits, {votes} votes), {torn_tails} torn tails",
        started.elapsed().as_secs_f64(),
        acked.len()
    );
    assert_eq!(kills, 2 * ROUNDS);
    assert!(
        submits > ROUNDS && votes > ROUNDS,
        "the writers hardly wrote: {submits} submits, {votes} votes"
    );
}

// ---------------------------------------------------------------------------------------
// A torn line, made by hand.

fn log_of(root: &Path, user: &str) -> PathBuf {
    root.join("events").join(format!("{user}.jsonl"))
}

#[test]
fn a_torn_last_line_is_quarantined_and_the_log_goes_on() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    let project = create_project(&root, 4);
    {
        let mut ann = Workflow::open(&project, Some("ann")).expect("open ann");
        for i in 0..3 {
            ann.submit(
                &token(i),
                &mask_for(i, 1),
                Category::Turn,
                Source::Manual,
                3.0,
            )
            .expect("submit");
        }
        let mut rev = Workflow::open(&project, Some("rev1")).expect("open rev1");
        rev.vote(&token(0), 1, Verdict::Accept, "", vec![])
            .expect("vote");
        let mut rev2 = Workflow::open(&project, Some("rev2")).expect("open rev2");
        rev2.vote(&token(0), 1, Verdict::Accept, "", vec![])
            .expect("vote");
    }
    let log = log_of(&root, "ann");
    let whole = fs::read(&log).expect("read log");
    assert_eq!(
        whole.iter().filter(|&&b| b == b'\n').count(),
        4,
        "key + 3 submits"
    );
    let last_line = whole[..whole.len() - 1]
        .rsplit(|&b| b == b'\n')
        .next()
        .expect("a line")
        .to_vec();
    let tail =
        br#"{"v":1,"user":"ann","seq":5,"clock":8,"time":"2026-12-13T10:00:00.000Z","prev":"#;
    fs::OpenOptions::new()
        .append(true)
        .open(&log)
        .and_then(|mut f| f.write_all(tail))
        .expect("append a torn line");

    // verify sees it, names the line, breaks nothing.
    let report = verify(&project);
    assert!(report.breaks.is_empty(), "{}", report.to_text());
    let torn = torn_warnings(&report);
    assert_eq!(torn.len(), 1, "{}", report.to_text());
    assert!(
        torn[0].contains("ann.jsonl") && torn[0].contains("line 5"),
        "{}",
        torn[0]
    );
    assert!(torn[0].contains("quarantined"), "{}", torn[0]);
    assert_eq!(report.events, 8, "5 events and 3 keys");

    // Someone else reading (or another user writing) counts every complete line and
    // leaves the tail alone: it may be a write in progress.
    let reader = Workflow::open(&project, None).expect("open read-only");
    assert_eq!(reader.events().len(), 8);
    assert_eq!(reader.state().state_of(&token(0)), SampleState::Accepted);
    assert_eq!(reader.state().state_of(&token(2)), SampleState::InReview);
    assert_eq!(reader.problems().len(), 1);
    assert!(reader.problems()[0].torn);
    drop(reader);
    let other = Workflow::open(&project, Some("rev3")).expect("open rev3");
    assert_eq!(other.events().len(), 8);
    drop(other);
    assert!(fs::read(&log).expect("read log").ends_with(tail));
    assert!(!quarantine_path(&log).exists());

    // Its own user opening it: the tail goes to quarantine and is cut off at the last
    // newline; the four complete events (her key and three submits) still count.
    let mut ann = Workflow::open(&project, Some("ann")).expect("reopen ann");
    assert!(ann.read_only().is_none());
    assert_eq!(fs::read(&log).expect("read log"), whole);
    let mut quarantined = tail.to_vec();
    quarantined.push(b'\n');
    assert_eq!(
        fs::read(quarantine_path(&log)).expect("quarantine file"),
        quarantined
    );
    assert_eq!(ann.events().iter().filter(|e| e.user == "ann").count(), 4);
    assert!(ann.problems().is_empty(), "{:?}", ann.problems());

    // The next write gets the next seq and chains to the last complete line.
    let e = ann
        .submit(
            &token(3),
            &mask_for(3, 1),
            Category::Turn,
            Source::Manual,
            3.0,
        )
        .expect("submit after the crash");
    assert_eq!(e.seq, 5);
    assert_eq!(e.prev, sha256_hex(&last_line));
    assert!(matches!(e.kind, EventKind::Submit { revision: 1, .. }));
    drop(ann);

    let report = verify(&project);
    assert!(report.breaks.is_empty(), "{}", report.to_text());
    assert!(torn_warnings(&report).is_empty(), "{}", report.to_text());
    assert_eq!(report.events, 9);
    assert_eq!(report.warnings.len(), 1, "{}", report.to_text());
    assert!(
        report.warnings[0]
            .message
            .contains("1 quarantined line(s) kept")
    );

    // Reopening again quarantines nothing twice and changes nothing.
    let ann = Workflow::open(&project, Some("ann")).expect("open ann again");
    assert_eq!(ann.events().len(), 9);
    assert_eq!(ann.state().state_of(&token(3)), SampleState::InReview);
    assert_eq!(
        fs::read(quarantine_path(&log)).expect("quarantine file"),
        quarantined
    );
}
