//! The load run (issue 17), shared by the test (`crates/workflow/tests/workflow/load.rs`, a small run) and
//! the benchmark (`benches/workflow_load.rs`, 16 writers and 100,000 events): writer
//! processes of distinct users append signed events through the real write path while a
//! reader in this process refreshes (reads and folds) every 100 ms.
//!
//! What is checked:
//! - **No acknowledged event lost.** A writer prints `ACK <user> <seq> <n>` only after
//!   `Workflow::comment` returned (the line is fsync'd); afterwards a fresh open counts
//!   every acknowledged event, as acknowledged (the comment names its writer and `n`), and
//!   nothing else.
//! - **No torn state.** Every state a reader folds is the fold of a prefix of each log:
//!   for each writer, the reader has counted exactly that writer's seqs `1..=k` (no gap,
//!   no line counted twice, nothing refused), each event is the one the writer wrote, and
//!   the state is equal (`WorkflowState`'s `==`) to a fresh open of a copy of the project
//!   whose logs are cut to those `k` lines. A reader can count a line before its writer's
//!   `ACK` arrives (written, not yet acknowledged); it can never count a line that is not
//!   in the final log.
//! - **The final fold within the budget**: the figures say how long it took.

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use regseg_core::project::{Member, Project, ProjectFile, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_workflow::{EventKind, KeyStore, Workflow, WorkflowState};

pub const SAMPLES: usize = 200;
/// How often the reader folds.
pub const READER_EVERY: Duration = Duration::from_millis(100);

pub fn users(writers: usize) -> Vec<String> {
    (0..writers).map(|i| format!("w{i:02}")).collect()
}

fn token(i: usize) -> String {
    format!("s{i:04}")
}

/// A project whose roster is the writers (annotators) and nothing else.
pub fn create_project(root: &Path, users: &[String]) -> Project {
    let file = ProjectFile {
        created: "2026-12-19T00:00:00Z".into(),
        settings: Settings::default(),
        ..ProjectFile::new(
            "load",
            users
                .iter()
                .map(|u| Member::new(u.as_str(), &[Role::Annotator]))
                .collect(),
        )
    };
    let samples: Vec<Sample> = (0..SAMPLES)
        .map(|i| {
            Sample::new(
                token(i),
                Split::Val,
                format!("img_{i}.jpg"),
                "follow the white car",
            )
        })
        .collect();
    Project::create(root, file, &samples).expect("create project")
}

/// The comment a writer writes as its `n`-th event.
fn text(user: &str, n: usize) -> String {
    format!("{user} event {n}")
}

/// A writer process's body: opens the project as `user` with the data home `home`, says
/// `READY`, and on `GO` writes `count` comments, printing `ACK <user> <seq> <n>` after each.
pub fn writer_main(root: &Path, home: &Path, user: &str, count: usize) {
    let project = Project::open(root).expect("open project");
    let mut wf = Workflow::open_with_keys(&project, Some(user), KeyStore::at(home.join("keys")))
        .expect("open workflow");
    let mut out = std::io::stdout().lock();
    if let Some(why) = wf.read_only() {
        writeln!(out, "\nREADONLY {why}").expect("stdout");
        return;
    }
    writeln!(out, "\nREADY")
        .and_then(|_| out.flush())
        .expect("stdout");
    let mut go = String::new();
    if std::io::stdin().read_line(&mut go).expect("stdin") == 0 || go.trim() != "GO" {
        return;
    }
    for n in 1..=count {
        let sample = token((n * 7 + user.len()) % SAMPLES);
        match wf.comment(&sample, None, &text(user, n), vec![]) {
            Ok(e) => writeln!(out, "ACK {} {} {n}", e.user, e.seq),
            Err(e) => writeln!(out, "REFUSED {e}"),
        }
        .and_then(|_| out.flush())
        .expect("stdout");
    }
    writeln!(out, "DONE")
        .and_then(|_| out.flush())
        .expect("stdout");
}

#[derive(Default, Debug)]
struct Heard {
    /// (seq, n) acknowledged, in order.
    acks: Vec<(u64, usize)>,
    refused: Vec<String>,
    done: bool,
}

struct Writer {
    user: String,
    child: Child,
    stdin: ChildStdin,
    ready: mpsc::Receiver<String>,
    lines: thread::JoinHandle<Heard>,
}

impl Writer {
    fn start(user: &str, mut child: Child) -> Writer {
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (ready_tx, ready) = mpsc::channel();
        let who = user.to_string();
        let lines = thread::spawn(move || {
            let mut heard = Heard::default();
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(i) = line.find("ACK ") {
                    let f: Vec<&str> = line[i + 4..].split(' ').collect();
                    assert_eq!(f.len(), 3, "{line}");
                    assert_eq!(f[0], who, "{line}");
                    heard
                        .acks
                        .push((f[1].parse().expect("seq"), f[2].parse().expect("n")));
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
            user: user.to_string(),
            child,
            stdin,
            ready,
            lines,
        }
    }
}

/// One state the reader folded: each writer's counted events, and the state.
struct Seen {
    counts: BTreeMap<String, u64>,
    state: Option<WorkflowState>,
}

/// The figures of a run.
#[derive(Debug)]
pub struct Report {
    pub writers: usize,
    pub events: usize,
    pub write_secs: f64,
    pub reader_folds: usize,
    pub max_fold_ms: f64,
    pub median_fold_ms: f64,
    /// States checked against a fresh open of the logs cut to their prefixes.
    pub states_checked: usize,
    pub lost: usize,
    /// A fresh open of the final project (read, verify, fold): cold (empty cache) and warm.
    pub final_cold_ms: f64,
    pub final_warm_ms: f64,
}

impl Report {
    pub fn events_per_sec(&self) -> f64 {
        self.events as f64 / self.write_secs
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} writers, {} events in {:.1} s ({:.0} events/s written); reader: {} folds, median {:.1} ms, max {:.1} ms, {} states checked against their prefixes; events lost: {}; final open: cold {:.0} ms, warm {:.0} ms",
            self.writers,
            self.events,
            self.write_secs,
            self.events_per_sec(),
            self.reader_folds,
            self.median_fold_ms,
            self.max_fold_ms,
            self.states_checked,
            self.lost,
            self.final_cold_ms,
            self.final_warm_ms
        )
    }
}

/// Runs the load: `spawn(user)` starts a writer process for `user` (which runs
/// [`writer_main`] with `per_writer`). Every reader state is checked for being a prefix
/// fold; every `check_every`-th one (and the last) also against a fresh open of the
/// prefix. Panics on any lost event or torn state.
pub fn run(
    dir: &Path,
    writers: usize,
    per_writer: usize,
    check_every: usize,
    spawn: &dyn Fn(&Path, &Path, &str) -> Child,
) -> Report {
    let root = dir.join("p");
    let home = dir.join("home");
    let users = users(writers);
    let project = create_project(&root, &users);
    let mut procs: Vec<Writer> = users
        .iter()
        .map(|u| Writer::start(u, spawn(&root, &home, u)))
        .collect();
    for w in &procs {
        let line = w
            .ready
            .recv_timeout(Duration::from_secs(120))
            .unwrap_or_else(|_| panic!("{}'s writer never started", w.user));
        assert!(line.contains("READY"), "{}: {line}", w.user);
    }
    let reader_home = dir.join("reader-home");
    let mut reader = Workflow::open_with_keys(&project, None, KeyStore::at(reader_home.join("k")))
        .expect("open reader");
    let start = Instant::now();
    for w in &mut procs {
        writeln!(w.stdin, "GO")
            .and_then(|_| w.stdin.flush())
            .expect("start the writer");
    }
    let mut seen: Vec<Seen> = Vec::new();
    let mut folds_ms: Vec<f64> = Vec::new();
    let mut next = Instant::now() + READER_EVERY;
    let mut write_secs = None;
    loop {
        let all_done = procs
            .iter_mut()
            .all(|w| w.child.try_wait().expect("try_wait").is_some());
        if all_done && write_secs.is_none() {
            write_secs = Some(start.elapsed().as_secs_f64());
        }
        let now = Instant::now();
        if now < next {
            thread::sleep(next - now);
        }
        next += READER_EVERY;
        let t = Instant::now();
        reader.refresh().expect("refresh while others write");
        folds_ms.push(t.elapsed().as_secs_f64() * 1e3);
        seen.push(prefix_seen(
            &reader,
            &users,
            seen.len().is_multiple_of(check_every) || all_done,
        ));
        if all_done {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(3600),
            "the writers did not finish"
        );
    }
    let write_secs = write_secs.expect("finished");
    let mut acks: BTreeMap<String, Vec<(u64, usize)>> = BTreeMap::new();
    for w in procs {
        let status = w.child.wait_with_output().expect("wait").status;
        assert!(status.success(), "{}'s writer failed: {status}", w.user);
        let heard = w.lines.join().expect("reader thread");
        assert!(heard.done, "{}'s writer did not finish", w.user);
        assert!(
            heard.refused.is_empty(),
            "{}: {:?}",
            w.user,
            &heard.refused[..heard.refused.len().min(3)]
        );
        acks.insert(w.user, heard.acks);
    }

    // The final state: every acknowledged event is there, as acknowledged; nothing else.
    let t = Instant::now();
    let fresh = Workflow::open_with_keys(
        &Project::open(&root).expect("open"),
        None,
        KeyStore::at(dir.join("cold-home").join("k")),
    )
    .expect("open");
    let final_cold_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let warm = Workflow::open_with_keys(
        &Project::open(&root).expect("open"),
        None,
        KeyStore::at(dir.join("cold-home").join("k")),
    )
    .expect("open");
    let final_warm_ms = t.elapsed().as_secs_f64() * 1e3;
    assert_eq!(
        warm.signature_cache().added(),
        0,
        "the warm open verified again"
    );
    assert_eq!(warm.state(), fresh.state());
    assert!(fresh.problems().is_empty(), "{:?}", fresh.problems());
    assert!(
        fresh.state().ignored.is_empty(),
        "{:?}",
        &fresh.state().ignored[..1]
    );
    let mut present: BTreeMap<(String, u64), String> = BTreeMap::new();
    for e in fresh.events() {
        let text = match &e.kind {
            EventKind::Comment { text, .. } => text.clone(),
            EventKind::Key { .. } => continue,
            other => panic!("{}: unexpected {}", e.id(), other.name()),
        };
        present.insert((e.user.clone(), e.seq), text);
    }
    let mut lost = 0;
    let mut acked = 0;
    for (user, list) in &acks {
        assert_eq!(list.len(), per_writer, "{user}: acknowledged");
        for &(seq, n) in list {
            acked += 1;
            if present.get(&(user.clone(), seq)) != Some(&text(user, n)) {
                lost += 1;
            }
        }
    }
    assert_eq!(lost, 0, "acknowledged events lost");
    assert_eq!(present.len(), acked, "events nobody acknowledged");
    // The reader caught up agrees with a fresh open.
    assert_eq!(reader.state(), fresh.state());

    // Every reader state was a prefix fold.
    let finals: BTreeMap<String, u64> = users
        .iter()
        .map(|u| {
            let n = fresh.events().iter().filter(|e| e.user == *u).count() as u64;
            (u.clone(), n)
        })
        .collect();
    let mut states_checked = 0;
    for s in &seen {
        for (u, k) in &s.counts {
            assert!(
                *k <= finals[u],
                "{u}: the reader counted {k} > {}",
                finals[u]
            );
        }
        if let Some(state) = &s.state {
            assert_eq!(
                *state,
                prefix_state(dir, &root, &s.counts),
                "a reader state is not the fold of its prefixes {:?}",
                s.counts
            );
            states_checked += 1;
        }
    }
    let mut sorted = folds_ms.clone();
    sorted.sort_by(f64::total_cmp);
    Report {
        writers,
        events: acked,
        write_secs,
        reader_folds: folds_ms.len(),
        max_fold_ms: sorted.last().copied().unwrap_or(0.0),
        median_fold_ms: sorted.get(sorted.len() / 2).copied().unwrap_or(0.0),
        states_checked,
        lost,
        final_cold_ms,
        final_warm_ms,
    }
}

/// The reader's state as prefixes: each writer's counted seqs must be `1..=k`, each
/// counted comment the writer's `text(user, n)` for some n, nothing refused.
fn prefix_seen(reader: &Workflow, users: &[String], keep_state: bool) -> Seen {
    let mut seqs: BTreeMap<String, Vec<u64>> = users.iter().map(|u| (u.clone(), vec![])).collect();
    for e in reader.events() {
        seqs.get_mut(&e.user)
            .unwrap_or_else(|| panic!("an event by {}", e.user))
            .push(e.seq);
        if let EventKind::Comment { text, .. } = &e.kind {
            assert!(
                text.starts_with(&format!("{} event ", e.user)),
                "{}: {text}",
                e.id()
            );
        }
    }
    let mut counts = BTreeMap::new();
    for (u, mut s) in seqs {
        s.sort_unstable();
        let k = s.len() as u64;
        assert!(
            s.iter().copied().eq(1..=k),
            "{u}: the reader counted seqs that are not a prefix: {:?}…",
            &s[..s.len().min(10)]
        );
        counts.insert(u, k);
    }
    let state = reader.state();
    assert!(state.ignored.is_empty(), "{:?}", &state.ignored[..1]);
    assert_eq!(state.events, reader.events().len());
    assert_eq!(state.signing.verified, reader.events().len());
    Seen {
        counts,
        state: keep_state.then(|| state.clone()),
    }
}

/// Copies the project folder `from` to `to`, all but its `events/`.
fn copy_except_events(from: &Path, to: &Path) {
    fs::create_dir_all(to).expect("mkdir");
    for entry in fs::read_dir(from).expect("read dir") {
        let entry = entry.expect("entry");
        let dest = to.join(entry.file_name());
        if entry.file_type().expect("type").is_dir() {
            if entry.file_name() != "events" {
                copy_except_events(&entry.path(), &dest);
            }
        } else {
            fs::copy(entry.path(), dest).expect("copy");
        }
    }
}

/// A fresh open of a copy of the project whose logs are cut to `counts` lines.
fn prefix_state(dir: &Path, root: &Path, counts: &BTreeMap<String, u64>) -> WorkflowState {
    let copy = dir.join("prefix");
    let _ = fs::remove_dir_all(&copy);
    copy_except_events(root, &copy);
    fs::create_dir_all(copy.join("events")).expect("mkdir");
    for (u, k) in counts {
        let name = format!("{u}.jsonl");
        let bytes = fs::read(root.join("events").join(&name)).unwrap_or_default();
        let mut cut = Vec::new();
        for line in bytes.split_inclusive(|&b| b == b'\n').take(*k as usize) {
            cut.extend_from_slice(line);
        }
        fs::write(copy.join("events").join(name), cut).expect("write");
    }
    let project = Project::open(&copy).expect("open the prefix");
    let wf = Workflow::open_with_keys(&project, None, KeyStore::at(dir.join("prefix-home/k")))
        .expect("open the prefix");
    wf.state().clone()
}
