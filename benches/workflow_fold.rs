//! Opening a project of 10,000 samples and 60,000 events, state folded (budget: 300 ms):
//! `Project::open` + `Workflow::open(&project, None)` together, and the parts alone
//! (reading and parsing the logs; sorting and folding parsed events). Then the same
//! project signed (every line an ed25519 signature, each user's first line its `key`
//! event): a cold open (an empty verified-signature cache in the data home: every
//! signature checked) and a warm one (the cache from an earlier open). And the fold of
//! 100,000 signed events from 16 users (budget: 0.5 s), cold and warm, and bare (sort and
//! fold of parsed events, no signatures).
//!
//! The project is realistic: two annotators and five reviewers (eight logs with the
//! maintainer); every sample submitted and reviewed by a panel of three, 30% sent back
//! once with two rejections, 20% sent back after a split vote, every fifth sample
//! discussed in comments; all 10,000 accepted in the end. The log lines are written
//! directly (the same bytes the writer produces, chained), which is much faster than
//! 60,000 fsync'd writes.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs;
use std::path::Path;
use std::time::Duration;

use criterion::{BatchSize, Criterion, criterion_group};
use ed25519_dalek::SigningKey;

mod common;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, Role};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::event::{EVENT_VERSION, GENESIS};
use regseg_workflow::fold::{fold, sort_events};
use regseg_workflow::log::{LogCursor, read_from};
use regseg_workflow::sign;
use regseg_workflow::verify::verify;
use regseg_workflow::{Event, EventKind, KeyStore, Pin, Source, Verdict, Workflow, WorkflowState};

const SAMPLES: usize = 10_000;
const EVENTS: usize = 60_000;
const ANNOTATORS: [&str; 2] = ["ann1", "ann2"];
const REVIEWERS: [&str; 5] = ["rev1", "rev2", "rev3", "rev4", "rev5"];
/// The 16-user project: 4 annotators, 11 reviewers and the maintainer; 16,667 samples
/// make 100,002 events.
const ANNOTATORS_16: [&str; 4] = ["ann1", "ann2", "ann3", "ann4"];
const REVIEWERS_16: [&str; 11] = [
    "rev1", "rev2", "rev3", "rev4", "rev5", "rev6", "rev7", "rev8", "rev9", "rev10", "rev11",
];
const SAMPLES_16: usize = 16_667;

/// Who works on the project.
struct Team {
    annotators: &'static [&'static str],
    reviewers: &'static [&'static str],
    samples: usize,
}

const TEAM_7: Team = Team {
    annotators: &ANNOTATORS,
    reviewers: &REVIEWERS,
    samples: SAMPLES,
};
const TEAM_16: Team = Team {
    annotators: &ANNOTATORS_16,
    reviewers: &REVIEWERS_16,
    samples: SAMPLES_16,
};

fn samples(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|i| {
            let split = [Split::Train, Split::Val, Split::Test][i % 3];
            common::sample(
                i,
                split,
                format!("img_train_{i}.jpg"),
                &common::COMMANDS[..4],
            )
        })
        .collect()
}

/// One step of a sample's history: who does what.
enum Step {
    Submit(&'static str, u32),
    Vote(&'static str, u32, Verdict),
    Comment(&'static str, u32),
}

/// Sample `i`'s history, in its own order.
fn script(team: &Team, i: usize) -> Vec<Step> {
    use Step::*;
    use Verdict::{Accept as A, SendBack as S};
    let ann = team.annotators[i % team.annotators.len()];
    let r = |k: usize| team.reviewers[(i + k) % team.reviewers.len()];
    let mut steps = match i % 10 {
        // A split vote, accepted in the first round.
        0..=4 => vec![
            Submit(ann, 1),
            Vote(r(0), 1, A),
            Vote(r(1), 1, S),
            Vote(r(2), 1, A),
        ],
        // Two rejections, then accepted.
        5..=7 => vec![
            Submit(ann, 1),
            Vote(r(0), 1, S),
            Vote(r(1), 1, S),
            Submit(ann, 2),
            Vote(r(3), 2, A),
            Vote(r(4), 2, A),
        ],
        // Sent back after a split vote, accepted after another.
        _ => vec![
            Submit(ann, 1),
            Vote(r(0), 1, S),
            Vote(r(1), 1, A),
            Vote(r(2), 1, S),
            Submit(ann, 2),
            Vote(r(3), 2, A),
            Vote(r(4), 2, S),
            Vote(r(0), 2, A),
        ],
    };
    if i.is_multiple_of(5) {
        steps.insert(2, Comment("boss", 1));
        steps.insert(3, Comment(ann, 1));
        steps.insert(4, Comment(r(0), 1));
    }
    steps
}

/// One user's log being written.
#[derive(Default)]
struct Log {
    bytes: Vec<u8>,
    seq: u64,
    last_hash: String,
}

/// The secret key of the `i`-th user (deterministic: every run benches the same bytes).
fn key_of(i: usize) -> SigningKey {
    SigningKey::from_bytes(&[i as u8 + 1; 32])
}

/// Writes the project at `root`; with `signed`, each user's first line registers their
/// key and every line is signed. Returns the number of events.
fn build(root: &Path, team: &Team, signed: bool) -> usize {
    let roster: Vec<(&'static str, &'static [Role])> = team
        .annotators
        .iter()
        .map(|n| (*n, &[Role::Annotator][..]))
        .chain(team.reviewers.iter().map(|n| (*n, &[Role::Reviewer][..])))
        .chain([("boss", &[Role::Maintainer][..])])
        .collect();
    let file = common::project_file("bench-workflow", &roster, "images");
    let project_id = sign::project_id(&file.name, &file.created);
    let samples = samples(team.samples);
    let project = Project::create(root, file, &samples).expect("create");
    let masks: Vec<String> = (0..4u32)
        .map(|k| {
            let mut m = Mask::new(160, 90);
            for y in 40..90 {
                m.fill_span(y, 60 - (y - 40) + k * 5, 100 + (y - 40) + k * 5, true);
            }
            project.masks().put(&m).expect("store mask")
        })
        .collect();

    // Samples are worked on a hundred at a time, a step of each in turn, so the logs
    // interleave as they would; the Lamport clock rises with every event.
    let mut logs: HashMap<&str, Log> = HashMap::new();
    let mut clock = 0u64;
    let base_time = chrono::DateTime::parse_from_rfc3339("2026-12-13T08:00:00Z").expect("time");
    let keys: HashMap<&str, SigningKey> = roster
        .iter()
        .enumerate()
        .map(|(i, (u, _))| (*u, key_of(i)))
        .collect();
    let append = |logs: &mut HashMap<&str, Log>, user: &'static str, clock: u64, kind| {
        let log = logs.entry(user).or_default();
        log.seq += 1;
        let event = Event {
            v: EVENT_VERSION,
            user: user.into(),
            seq: log.seq,
            clock,
            time: (base_time + chrono::Duration::seconds(clock as i64 * 7))
                .to_utc()
                .to_rfc3339_opts(chrono::SecondsFormat::Millis, true),
            prev: if log.last_hash.is_empty() {
                GENESIS.into()
            } else {
                log.last_hash.clone()
            },
            kind,
        };
        let mut line = serde_json::to_vec(&event).expect("serialise");
        if signed {
            line = sign::sign_line(&keys[user], &project_id, &line).0;
        }
        log.last_hash = sha256_hex(&line);
        log.bytes.extend_from_slice(&line);
        log.bytes.push(b'\n');
    };
    if signed {
        for &(user, _) in &roster {
            clock += 1;
            let public = Some(sign::key_hex(&keys[user].verifying_key()));
            append(
                &mut logs,
                user,
                clock,
                EventKind::Key {
                    member: user.into(),
                    public,
                },
            );
        }
    }
    let first_clock = clock;
    for chunk in (0..team.samples).collect::<Vec<_>>().chunks(100) {
        let scripts: Vec<(usize, Vec<Step>)> =
            chunk.iter().map(|&i| (i, script(team, i))).collect();
        let longest = scripts.iter().map(|(_, s)| s.len()).max().unwrap_or(0);
        for k in 0..longest {
            for (i, steps) in &scripts {
                let Some(step) = steps.get(k) else { continue };
                let sample = samples[*i].token.clone();
                let (user, kind) = match *step {
                    Step::Submit(user, revision) => (
                        user,
                        EventKind::Submit {
                            sample,
                            revision,
                            mask: masks[(*i + revision as usize) % masks.len()].clone(),
                            category: samples[*i].suggested_category,
                            source: if i.is_multiple_of(3) {
                                Source::Model {
                                    id: "rnr-v1".into(),
                                    edited: 0.12,
                                    threshold: Some(0.5),
                                }
                            } else {
                                Source::Manual
                            },
                            time_spent: 41.5,
                            pre_accepted: false,
                            reply: String::new(),
                        },
                    ),
                    Step::Vote(user, revision, verdict) => (
                        user,
                        EventKind::Vote {
                            sample,
                            revision,
                            of: None,
                            mask: None,
                            verdict,
                            comment: if verdict == Verdict::SendBack {
                                "the region crosses into the oncoming lane".into()
                            } else {
                                String::new()
                            },
                            pins: if verdict == Verdict::SendBack {
                                vec![Pin { x: 812.0, y: 640.5 }]
                            } else {
                                vec![]
                            },
                            scribbles: vec![],
                        },
                    ),
                    Step::Comment(user, revision) => (
                        user,
                        EventKind::Comment {
                            sample,
                            revision: Some(revision),
                            text: "is the bus stop navigable here?".into(),
                            pins: vec![],
                        },
                    ),
                };
                clock += 1;
                append(&mut logs, user, clock, kind);
            }
        }
    }
    if team.samples == SAMPLES {
        assert_eq!((clock - first_clock) as usize, EVENTS);
    }
    assert_eq!(logs.len(), roster.len());
    for (user, log) in logs {
        fs::write(
            project.events_dir().join(format!("{user}.jsonl")),
            log.bytes,
        )
        .expect("write log");
    }

    // The data is what it claims to be: the chains verify, every event counts, and every
    // sample ends accepted.
    let events = clock as usize;
    let report = verify(&project);
    // Unsigned, written as an older regseg would: verify notes only that.
    assert!(
        report.breaks.is_empty()
            && report
                .warnings
                .iter()
                .all(|w| w.message.starts_with("unsigned project")),
        "{}",
        report.to_text()
    );
    assert_eq!(report.events, events);
    let home = tempfile::tempdir().expect("temp dir");
    let wf = open_cold(&project, home.path());
    let state = wf.state();
    assert_eq!(state.events, events);
    let checked = if signed { events } else { 0 };
    assert_eq!(state.signing.verified, checked);
    assert!(
        state.ignored.is_empty(),
        "{:?}",
        &state.ignored[..3.min(state.ignored.len())]
    );
    assert_eq!(state.samples.len(), team.samples);
    assert!(
        state
            .samples
            .values()
            .all(|f| f.state == SampleState::Accepted)
    );
    events
}

/// `Workflow::open` read-only with the data home `home` (its key store and cache).
fn open_with_home(project: &Project, home: &Path) -> Workflow {
    Workflow::open_with_keys(project, None, KeyStore::at(home.join("keys"))).expect("open")
}

/// An open with an empty cache: every signature checked.
fn open_cold(project: &Project, home: &Path) -> Workflow {
    let _ = fs::remove_dir_all(home.join("verified"));
    open_with_home(project, home)
}

fn accepted(wf: &Workflow) -> usize {
    wf.state()
        .samples
        .values()
        .filter(|f| f.state == SampleState::Accepted)
        .count()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    build(&root, &TEAM_7, false);

    let mut group = c.benchmark_group("workflow");
    group.sample_size(30);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("open_10k_samples_60k_events", |b| {
        b.iter(|| {
            let project = Project::open(&root).expect("open project");
            let wf = Workflow::open(&project, None).expect("open workflow");
            std::hint::black_box(accepted(&wf))
        })
    });

    let project = Project::open(&root).expect("open project");
    let logs: Vec<_> = fs::read_dir(project.events_dir())
        .expect("events")
        .map(|e| e.expect("entry").path())
        .collect();
    group.bench_function("read_and_parse_60k_events", |b| {
        b.iter(|| {
            let n: usize = logs
                .iter()
                .map(|p| {
                    read_from(p, &LogCursor::default())
                        .expect("read")
                        .events
                        .len()
                })
                .sum();
            std::hint::black_box(n)
        })
    });

    let events = Workflow::open(&project, None)
        .expect("open")
        .events()
        .to_vec();
    let roster: BTreeMap<String, BTreeSet<Role>> = project
        .file
        .roster
        .iter()
        .map(|m| (m.name.clone(), m.roles.iter().copied().collect()))
        .collect();
    let tokens: HashMap<String, Category> = project
        .samples()
        .iter()
        .map(|s| (s.token.clone(), s.suggested_category))
        .collect();
    let known = |t: &str| tokens.contains_key(t);
    group.bench_function("sort_and_fold_60k_events", |b| {
        b.iter_batched(
            || {
                let mut shuffled = events.clone();
                shuffled.reverse();
                shuffled
            },
            |mut events| {
                sort_events(&mut events);
                let mut state = WorkflowState::new(roster.clone(), project.file.settings.clone());
                fold(&mut state, &known, &events);
                std::hint::black_box(state.samples.len())
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// Signed projects: open cold (every signature checked) and warm (the cache from the
/// last open), the 60,000-event project and the 100,000-event one of 16 users.
fn bench_signed(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let home = dir.path().join("home");
    let mut group = c.benchmark_group("workflow_signed");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    for (name, team) in [
        ("60k_events_7_users", &TEAM_7),
        ("100k_events_16_users", &TEAM_16),
    ] {
        let root = dir.path().join(name);
        let events = build(&root, team, true);
        eprintln!("{name}: {events} signed events");
        group.bench_function(format!("open_cold_{name}"), |b| {
            b.iter_batched(
                || {
                    let _ = fs::remove_dir_all(home.join("verified"));
                },
                |()| {
                    let project = Project::open(&root).expect("open project");
                    let wf = open_with_home(&project, &home);
                    assert_eq!(wf.signature_cache().added(), events);
                    std::hint::black_box(accepted(&wf))
                },
                BatchSize::PerIteration,
            )
        });
        drop(open_cold(&Project::open(&root).expect("open"), &home));
        group.bench_function(format!("open_warm_{name}"), |b| {
            b.iter(|| {
                let project = Project::open(&root).expect("open project");
                let wf = open_with_home(&project, &home);
                assert_eq!(wf.signature_cache().added(), 0);
                std::hint::black_box(accepted(&wf))
            })
        });
        if team.samples == SAMPLES_16 {
            // The fold alone: sort and fold the parsed events (signatures taken as checked).
            let project = Project::open(&root).expect("open project");
            let wf = open_with_home(&project, &home);
            let events = wf.events().to_vec();
            let roster: BTreeMap<String, BTreeSet<Role>> = project
                .file
                .roster
                .iter()
                .map(|m| (m.name.clone(), m.roles.iter().copied().collect()))
                .collect();
            let tokens: HashMap<String, Category> = project
                .samples()
                .iter()
                .map(|s| (s.token.clone(), s.suggested_category))
                .collect();
            let known = |t: &str| tokens.contains_key(t);
            group.bench_function(format!("sort_and_fold_{name}"), |b| {
                b.iter_batched(
                    || {
                        let mut shuffled = events.clone();
                        shuffled.reverse();
                        shuffled
                    },
                    |mut events| {
                        sort_events(&mut events);
                        let mut state =
                            WorkflowState::new(roster.clone(), project.file.settings.clone());
                        fold(&mut state, &known, &events);
                        std::hint::black_box(state.samples.len())
                    },
                    BatchSize::LargeInput,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench, bench_signed);

/// For a profiler: `REGSEG_FOLD_PROJECT=DIR` writes the 10,000-sample, 60,000-event
/// project (unsigned; with `REGSEG_FOLD_SIGNED_16=1` the signed 16-user, 100,000-event
/// one) to DIR and exits; `REGSEG_FOLD_OPEN=DIR` opens it 20 times, timing
/// each, and exits.
fn main() {
    if let Some(dir) = std::env::var_os("REGSEG_FOLD_PROJECT") {
        let signed = std::env::var_os("REGSEG_FOLD_SIGNED_16").is_some();
        let team = if signed { &TEAM_16 } else { &TEAM_7 };
        let n = build(Path::new(&dir), team, signed);
        eprintln!("{n} events written to {}", Path::new(&dir).display());
        return;
    }
    if let Some(dir) = std::env::var_os("REGSEG_FOLD_OPEN") {
        let mut times = Vec::new();
        for _ in 0..20 {
            let t = std::time::Instant::now();
            let project = Project::open(Path::new(&dir)).expect("open project");
            let wf = Workflow::open(&project, None).expect("open workflow");
            std::hint::black_box(accepted(&wf));
            drop(wf);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        eprintln!("open: median {:.1} ms, min {:.1} ms", times[10], times[0]);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
