//! Property test of the workflow fold: the same events, spread over several users' logs,
//! read in any file order and any event order, fold to the same state; the fold does not
//! depend on the wall-clock times the machines wrote.
//!
//! Each case runs a random script through the real `Workflow` API: several annotators,
//! reviewers and a maintainer, each with one `Workflow` open (holding their own log's lock)
//! on one of two copies of the project ("sites"), which are merged now and then by copying
//! files, as git or a shared drive would. Merges make clocks tie and revisions conflict,
//! and make every `Workflow` fold events that belong before ones it has already folded.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, ProjectFile, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::event::GENESIS;
use regseg_workflow::fold::{fold_signed, sort_events};
use regseg_workflow::sign::{self, Signatures};
use regseg_workflow::verify::verify;
use regseg_workflow::{Event, KeyStore, Pin, Source, Verdict, Workflow, WorkflowState};

use crate::common;
use regseg_core::rng::Rng;

const SAMPLES: usize = 4;

/// Name and roles of everyone in the script (`cat` both annotates and reviews).
const USERS: &[(&str, &[Role])] = &[
    ("ann", &[Role::Annotator]),
    ("bob", &[Role::Annotator]),
    ("cat", &[Role::Annotator, Role::Reviewer]),
    ("rev1", &[Role::Reviewer]),
    ("rev2", &[Role::Reviewer]),
    ("rev3", &[Role::Reviewer]),
    ("boss", &[Role::Maintainer]),
];

fn token(i: usize) -> String {
    format!("s{i}")
}

fn sample(i: usize) -> Sample {
    common::sample(token(i), Split::Val, i, [32, 18])
}

fn project_file() -> ProjectFile {
    common::project_file("workflow-property", USERS)
}

/// One step of the script.
#[derive(Clone, Debug)]
enum Action {
    /// `USERS[user]` does something to sample `sample`; `pick` chooses what.
    Act {
        user: usize,
        sample: usize,
        pick: u8,
    },
    /// The two sites exchange their files.
    Sync,
}

#[derive(Clone, Debug)]
struct Script {
    /// Which copy of the project each user works in.
    homes: Vec<usize>,
    actions: Vec<Action>,
    /// Seeds the file and event shuffles and the clock skews.
    seed: u64,
}

fn scripts() -> impl Strategy<Value = Script> {
    let action = prop_oneof![
        12 => (0..USERS.len(), 0..SAMPLES, any::<u8>()).prop_map(|(user, sample, pick)| Action::Act {
            user,
            sample,
            pick
        }),
        1 => Just(Action::Sync),
    ];
    (
        proptest::collection::vec(0..2usize, USERS.len()),
        proptest::collection::vec(action, 10..70),
        any::<u64>(),
    )
        .prop_map(|(homes, actions, seed)| Script {
            homes,
            actions,
            seed,
        })
}

fn mask_for(pick: u8) -> Mask {
    let mut m = Mask::new(32, 18);
    m.fill_span(
        u32::from(pick) % 18,
        u32::from(pick) % 7,
        8 + u32::from(pick) % 24,
        true,
    );
    m.fill_span(
        (u32::from(pick) + 5) % 18,
        0,
        3 + u32::from(pick >> 3),
        true,
    );
    m
}

/// What `pick` makes `user` try. Refusals are expected (the script does not know the
/// state) and change nothing; accepted writes are the events under test.
fn act(wf: &mut Workflow, user: usize, sample: usize, pick: u8) {
    let (name, roles) = USERS[user];
    let s = token(sample);
    wf.refresh().expect("refresh");
    let state = wf.state().clone();
    let latest = state.sample(&s).and_then(|f| f.latest()).map(|r| r.number);
    let reviewing =
        roles.contains(&Role::Reviewer) && (!roles.contains(&Role::Annotator) || pick & 0x80 != 0);
    let pins = if pick & 0x20 != 0 {
        vec![Pin {
            x: f32::from(pick % 32),
            y: f32::from(pick % 18),
        }]
    } else {
        vec![]
    };
    let _ = if roles.contains(&Role::Maintainer) {
        match pick % 6 {
            0 => {
                let roles = if state.roster.contains_key("rev3") {
                    vec![]
                } else {
                    vec![Role::Reviewer]
                };
                wf.set_roster("rev3", roles)
            }
            1 => {
                let roles = if state.has_role("cat", Role::Reviewer) {
                    vec![Role::Annotator]
                } else {
                    vec![Role::Annotator, Role::Reviewer]
                };
                wf.set_roster("cat", roles)
            }
            2 => wf.set_settings(Settings {
                panel_size: 3,
                quorum: if state.settings.quorum == 2 { 1 } else { 2 },
                ..Settings::default()
            }),
            3 => wf.comment(&s, latest, "looks odd near the kerb", pins),
            _ => wf.reopen(&s, "the left lane is missing"),
        }
    } else if reviewing {
        let revision = match (latest, pick % 8) {
            (Some(r), 7) => r.saturating_sub(1).max(1),
            (Some(r), _) => r,
            (None, _) => 1,
        };
        match pick % 8 {
            0 => wf.comment(&s, latest, &format!("{name} wonders about the verge"), pins),
            p if p % 2 == 1 => wf.vote(&s, revision, Verdict::Accept, "", vec![]),
            _ => wf.vote(
                &s,
                revision,
                Verdict::SendBack,
                "misses the right lane",
                pins,
            ),
        }
    } else {
        match pick % 8 {
            0 => wf.set_category(
                &s,
                Category::ALL[usize::from(pick >> 3) % Category::ALL.len()],
            ),
            1 => wf.comment(&s, latest, "redrew the lane markings", pins),
            _ => wf.submit(
                &s,
                &mask_for(pick),
                Category::Follow,
                Source::Manual,
                f64::from(pick),
            ),
        }
    };
    // A refused write leaves the user's view as it was (the refresh above already ran).
    if wf.events().len() == state.events {
        assert_eq!(
            wf.state(),
            &state,
            "{name}: a refused write changed the state"
        );
    }
}

fn copy_missing(from: &Path, to: &Path) {
    for entry in fs::read_dir(from).expect("read dir") {
        let path = entry.expect("dir entry").path();
        let name = path
            .file_name()
            .expect("file name")
            .to_string_lossy()
            .to_string();
        if name.starts_with('.') {
            continue;
        }
        let dest = to.join(&name);
        if !dest.exists() {
            fs::copy(&path, &dest).expect("copy mask");
        }
    }
}

/// What git or a shared drive would do: every user's log goes from the copy where that
/// user works to the other one; masks go both ways.
fn sync(roots: &[&Path; 2], homes: &[usize]) {
    for (u, (name, _)) in USERS.iter().enumerate() {
        let from = roots[homes[u]].join("events").join(format!("{name}.jsonl"));
        if from.exists() {
            fs::copy(
                &from,
                roots[1 - homes[u]]
                    .join("events")
                    .join(format!("{name}.jsonl")),
            )
            .expect("copy log");
        }
    }
    copy_missing(&roots[0].join("masks"), &roots[1].join("masks"));
    copy_missing(&roots[1].join("masks"), &roots[0].join("masks"));
}

/// Every user's events as their log holds them (one vector per file, parsed), and what
/// each line's signature is; `project` is what the lines were signed for.
fn read_logs(root: &Path, project: [u8; 32]) -> (Vec<(String, Vec<Event>)>, LineSigs) {
    let mut out = Vec::new();
    let mut sigs = HashMap::new();
    for entry in fs::read_dir(root.join("events")).expect("events dir") {
        let path = entry.expect("dir entry").path();
        let name = path
            .file_name()
            .expect("file name")
            .to_string_lossy()
            .to_string();
        let Some(user) = name.strip_suffix(".jsonl") else {
            continue;
        };
        let bytes = fs::read(&path).expect("read log");
        assert!(
            bytes.is_empty() || bytes.ends_with(b"\n"),
            "{name}: no torn lines here"
        );
        let events: Vec<Event> = bytes
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty())
            .map(|l| {
                let e = serde_json::from_slice::<Event>(l).expect("every line is an event");
                sigs.insert((e.user.clone(), e.seq), sign::split_line(l));
                e
            })
            .collect();
        out.push((user.to_string(), events));
    }
    (out, LineSigs { sigs, project })
}

/// The signatures of the lines the events were read from, so that an in-memory fold
/// checks them as the store does (a bare fold cannot tell a signed line from an unsigned
/// one, and refuses neither).
struct LineSigs {
    sigs: HashMap<(String, u64), sign::LineSig>,
    /// What the lines were signed for (`sign::project_id`).
    project: [u8; 32],
}

impl LineSigs {
    fn get(&self, user: &str, seq: u64) -> Option<&sign::LineSig> {
        self.sigs.get(&(user.to_string(), seq))
    }
}

impl Signatures for &LineSigs {
    fn field(&self, user: &str, seq: u64) -> Option<&sign::SigField> {
        self.get(user, seq).map(|l| &l.sig)
    }
    fn verify(&mut self, user: &str, seq: u64, key: &[u8; 32]) -> Result<(), String> {
        let line = self.get(user, seq).ok_or("no such line")?;
        sign::verify(&self.project, line, key)
    }
}

fn fold_fresh(project: &Project, lines: &LineSigs, mut events: Vec<Event>) -> WorkflowState {
    let roster: BTreeMap<String, BTreeSet<Role>> = project
        .file
        .roster
        .iter()
        .map(|m| (m.name.clone(), m.roles.iter().copied().collect()))
        .collect();
    let tokens: BTreeSet<String> = project.samples().iter().map(|s| s.token.clone()).collect();
    let known = |t: &str| tokens.contains(t);
    sort_events(&mut events);
    let mut state = WorkflowState::new(roster, project.file.settings.clone());
    let mut sigs = lines;
    fold_signed(&mut state, &known, &events, &mut sigs);
    state
}

/// The state with every wall-clock time blanked: what must not depend on the clocks.
fn without_times(state: &WorkflowState) -> WorkflowState {
    let mut s = state.clone();
    for flow in s.samples.values_mut() {
        for rev in flow.revisions.iter_mut().chain(flow.conflicts.iter_mut()) {
            rev.time.clear();
            for v in rev.votes.iter_mut().chain(rev.late_votes.iter_mut()) {
                v.time.clear();
            }
        }
        flow.comments.iter_mut().for_each(|c| c.time.clear());
        flow.category_changes
            .iter_mut()
            .for_each(|c| c.time.clear());
        flow.reopenings.iter_mut().for_each(|r| r.time.clear());
    }
    s
}

/// Rewrites every event's `time` as if each user's machine had its own badly wrong clock:
/// years apart from the others, and running backwards.
fn skew(logs: &mut [(String, Vec<Event>)], rng: &mut Rng) {
    const YEAR: i64 = 365 * 86_400;
    for (_, events) in logs.iter_mut() {
        let mut t =
            2_000_000_000 + (rng.below(61) as i64 - 30) * YEAR + rng.below(YEAR as usize) as i64;
        for e in events.iter_mut() {
            t -= 1 + rng.below(40 * 86_400) as i64;
            e.time = chrono::DateTime::from_timestamp(t, rng.below(1000) as u32 * 1_000_000)
                .expect("in range")
                .to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        }
    }
}

/// Writes logs as their users' machines would have: each line chained to the previous,
/// and signed for `project` when its original (in `lines`) was, with the same one of its
/// user's keys.
fn write_logs(project: &Project, logs: &[(String, Vec<Event>)], lines: &LineSigs) {
    let root = project.root();
    let id = sign::project_id(&project.file.name, &project.file.created);
    for (user, events) in logs {
        let secrets: Vec<_> = KeyStore::default_location()
            .expect("a data home")
            .keys(user)
            .expect("key store")
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let mut prev = GENESIS.to_string();
        let mut bytes = Vec::new();
        for e in events {
            let signer = lines.get(&e.user, e.seq).and_then(|l| {
                let signed = l.is_signed().then_some(l)?;
                secrets.iter().find(|k| {
                    sign::verify(&lines.project, signed, k.verifying_key().as_bytes()).is_ok()
                })
            });
            let mut e = e.clone();
            e.prev = prev;
            let mut line = serde_json::to_vec(&e).expect("serialise");
            if let Some(k) = signer {
                line = sign::sign_line(k, &id, &line).0;
            }
            prev = sha256_hex(&line);
            bytes.extend_from_slice(&line);
            bytes.push(b'\n');
        }
        fs::write(root.join("events").join(format!("{user}.jsonl")), bytes).expect("write log");
    }
}

static CASES: AtomicUsize = AtomicUsize::new(0);
static WITH_CONFLICTS: AtomicUsize = AtomicUsize::new(0);
static WITH_IGNORED: AtomicUsize = AtomicUsize::new(0);
static WITH_DECISIONS: AtomicUsize = AtomicUsize::new(0);

fn run_case(script: &Script) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().expect("temp dir");
    let samples: Vec<Sample> = (0..SAMPLES).map(sample).collect();
    let root_a = dir.path().join("a");
    let root_b = dir.path().join("b");
    let projects = [
        Project::create(&root_a, project_file(), &samples).expect("create a"),
        Project::create(&root_b, project_file(), &samples).expect("create b"),
    ];
    let roots = [root_a.as_path(), root_b.as_path()];
    let mut wfs: Vec<Workflow> = USERS
        .iter()
        .enumerate()
        .map(|(u, (name, _))| {
            let wf = Workflow::open(&projects[script.homes[u]], Some(name)).expect("open");
            assert!(wf.read_only().is_none(), "{name} holds their own log");
            wf
        })
        .collect();

    for a in &script.actions {
        match *a {
            Action::Act { user, sample, pick } => act(&mut wfs[user], user, sample, pick),
            Action::Sync => sync(&roots, &script.homes),
        }
    }
    sync(&roots, &script.homes);

    // Every user's incrementally refreshed view equals a fresh open of either copy.
    let reference = Workflow::open(&projects[0], None).expect("open a");
    let state = reference.state().clone();
    let other = Workflow::open(&projects[1], None).expect("open b");
    prop_assert_eq!(other.state(), &state);
    for (u, wf) in wfs.iter_mut().enumerate() {
        wf.refresh().expect("refresh");
        prop_assert_eq!(wf.state(), &state, "{}'s view after the merge", USERS[u].0);
        prop_assert_eq!(wf.events(), reference.events());
    }
    let id_a = sign::project_id(&projects[0].file.name, &projects[0].file.created);
    let (logs, lines) = read_logs(&root_a, id_a);
    let total: usize = logs.iter().map(|(_, e)| e.len()).sum();
    prop_assert_eq!(total, state.events);

    // (a) Any file order, any event order: the same state.
    let mut rng = Rng::new(script.seed);
    for _ in 0..3 {
        let mut files = logs.clone();
        rng.shuffle(&mut files);
        let mut events: Vec<Event> = files.into_iter().flat_map(|(_, e)| e).collect();
        rng.shuffle(&mut events);
        prop_assert_eq!(&fold_fresh(&projects[0], &lines, events), &state);
    }

    // (b) Wall clocks skewed by years, running backwards: the same state but for the
    // times shown, both folded in memory and read back from logs written that way.
    let mut skewed = logs.clone();
    skew(&mut skewed, &mut rng);
    let events: Vec<Event> = skewed.iter().flat_map(|(_, e)| e.clone()).collect();
    if total > 0 {
        prop_assert_ne!(
            &events,
            &logs.iter().flat_map(|(_, e)| e.clone()).collect::<Vec<_>>()
        );
    }
    let folded = fold_fresh(&projects[0], &lines, events);
    prop_assert_eq!(without_times(&folded), without_times(&state));

    let root_c = dir.path().join("c");
    let project_c = Project::create(&root_c, project_file(), &samples).expect("create c");
    copy_missing(&root_a.join("masks"), &root_c.join("masks"));
    write_logs(&project_c, &skewed, &lines);
    let reopened = Workflow::open(&project_c, None).expect("open c");
    prop_assert_eq!(without_times(reopened.state()), without_times(&state));
    prop_assert_eq!(reopened.state(), &folded);
    // The rewritten logs break nothing the originals did not: the same lines are
    // reported (a refused signature is a break in both), with the same reasons.
    let report = verify(&project_c);
    let breaks = |r: &regseg_workflow::verify::VerifyReport, root: &Path| {
        r.breaks
            .iter()
            .map(|f| {
                (
                    f.file.replace(&*root.to_string_lossy(), ""),
                    f.line,
                    f.message.clone(),
                )
            })
            .collect::<Vec<_>>()
    };
    prop_assert_eq!(
        breaks(&report, &root_c),
        breaks(&verify(&projects[0]), &root_a),
        "{}",
        report.to_text()
    );
    prop_assert_eq!(report.events, total);

    CASES.fetch_add(1, Ordering::Relaxed);
    if state.samples.values().any(|f| !f.conflicts.is_empty()) {
        WITH_CONFLICTS.fetch_add(1, Ordering::Relaxed);
    }
    if !state.ignored.is_empty() {
        WITH_IGNORED.fetch_add(1, Ordering::Relaxed);
    }
    if state
        .samples
        .values()
        .any(|f| matches!(f.state, SampleState::Accepted | SampleState::NeedsRework))
    {
        WITH_DECISIONS.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}

#[test]
fn same_events_in_any_order_and_with_any_clock_skew_fold_to_the_same_state() {
    let mut runner = TestRunner::new(Config {
        cases: 64,
        // Failures are reported with their script; no regression files in the tree.
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&scripts(), |script| run_case(&script))
        .unwrap_or_else(|e| panic!("{e}"));
    let cases = CASES.load(Ordering::Relaxed);
    let (conflicts, ignored, decided) = (
        WITH_CONFLICTS.load(Ordering::Relaxed),
        WITH_IGNORED.load(Ordering::Relaxed),
        WITH_DECISIONS.load(Ordering::Relaxed),
    );
    eprintln!(
        "{cases} cases: {conflicts} with conflicts, {ignored} with ignored events, {decided} with decisions"
    );
    // The scripts must reach the interesting parts of the fold, or the property says little.
    assert!(
        conflicts > 0 && ignored > 0 && decided > cases / 4,
        "scripts too tame"
    );
}

/// CI found this script: rev3's key event lands while rev3 is off the roster, so rev3's
/// next (signed) line has no key to check against. The store refuses that line; an
/// in-memory refold must refuse it too, in any order, which it can only do knowing the
/// line was signed.
#[test]
fn a_signed_line_whose_key_never_landed_is_refused_in_any_order() {
    let act = |user, sample, pick| Action::Act { user, sample, pick };
    let script = Script {
        homes: vec![1, 1, 0, 0, 0, 1, 0],
        actions: vec![
            act(0, 0, 0),
            act(3, 0, 1),
            act(0, 2, 10),
            act(6, 0, 30),
            act(2, 0, 0),
            act(5, 2, 0),
            act(6, 0, 6),
            act(0, 0, 0),
            act(0, 0, 0),
            act(0, 0, 0),
        ],
        seed: 0,
    };
    run_case(&script).unwrap_or_else(|e| panic!("{e}"));
}
