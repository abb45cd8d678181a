//! Signed events (issue 17): every line carries an ed25519 signature by its user's key as
//! the roster held it at that point. Each test is one tampering with a project folder — a
//! line forged in another user's name, an edited last line, a replayed line, a removed
//! middle line — or one key's life (rotation, revocation, another machine's key, a project
//! from before signatures): what is reported, where (file and line), and that the state
//! does not move.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use ed25519_dalek::SigningKey;
use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, Role, Settings};
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;
use regseg_workflow::sign::{self, sign_line};
use regseg_workflow::state::{KeyState, SampleFlow};
use regseg_workflow::verify::verify;
use regseg_workflow::{
    Event, EventKind, KeyStore, Refusal, Source, Verdict, Workflow, WorkflowError,
};

use crate::common;

/// A project (samples s1..s8, 40 x 24) with its own data home for the team's keys, so the
/// CLI (through `REGSEG_HOME`) and the library use the same keys.
pub struct Team {
    pub dir: tempfile::TempDir,
    pub root: PathBuf,
}

impl Team {
    pub fn new() -> Team {
        let dir = tempfile::tempdir().expect("temp dir");
        let root = dir.path().join("p");
        let file = common::project_file(
            "signed",
            &[
                ("boss", &[Role::Maintainer]),
                ("ann", &[Role::Annotator]),
                ("eve", &[Role::Annotator]),
                ("rev1", &[Role::Reviewer]),
                ("rev2", &[Role::Reviewer]),
                ("rev3", &[Role::Reviewer]),
            ],
        );
        let samples: Vec<Sample> = (1..=8)
            .map(|i| common::sample(format!("s{i}"), Split::Val, i, [40, 24]))
            .collect();
        drop(Project::create(&root, file, &samples).expect("create project"));
        Team { dir, root }
    }

    pub fn home(&self) -> PathBuf {
        self.dir.path().join("home")
    }

    pub fn keys(&self) -> KeyStore {
        KeyStore::at(self.home().join("keys"))
    }

    pub fn project(&self) -> Project {
        Project::open(&self.root).expect("open project")
    }

    /// The workflow open for writing as `user` (of the project at `root`).
    pub fn open_at(&self, root: &Path, user: &str) -> Workflow {
        let project = Project::open(root).expect("open project");
        let wf = Workflow::open_with_keys(&project, Some(user), self.keys()).expect("open");
        assert!(wf.read_only().is_none(), "{user} can write");
        wf
    }

    pub fn open(&self, user: &str) -> Workflow {
        self.open_at(&self.root, user)
    }

    pub fn reader(&self) -> Workflow {
        Workflow::open(&self.project(), None).expect("open read-only")
    }

    pub fn log(&self, user: &str) -> PathBuf {
        self.root.join("events").join(format!("{user}.jsonl"))
    }

    pub fn lines(&self, user: &str) -> Vec<Vec<u8>> {
        let bytes = fs::read(self.log(user)).unwrap_or_default();
        bytes
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty())
            .map(<[u8]>::to_vec)
            .collect()
    }

    pub fn write_lines(&self, user: &str, lines: &[Vec<u8>]) {
        let mut bytes = Vec::new();
        for l in lines {
            bytes.extend_from_slice(l);
            bytes.push(b'\n');
        }
        fs::write(self.log(user), bytes).expect("write log");
    }

    /// `regseg` with this team's data home.
    pub fn cli(&self, args: &[&str]) -> Output {
        std::process::Command::new(env!("CARGO_BIN_EXE_regseg"))
            .args(args)
            .env("REGSEG_HOME", self.home())
            .env("REGSEG_DEVICE", "cpu")
            .output()
            .expect("run regseg")
    }

    /// The secret key the store holds for `user`'s registered key.
    pub fn secret(&self, user: &str) -> SigningKey {
        let reader = self.reader();
        let public = reader.state().signing.keys[user]
            .active()
            .copied()
            .expect("an active key");
        self.keys()
            .find(user, &public)
            .expect("key store")
            .expect("the secret")
    }

    /// A line `claimed` could have written next in `log_user`'s log (seq, prev and clock
    /// follow on), signed by `key` (unsigned without).
    pub fn forge(
        &self,
        log_user: &str,
        claimed: &str,
        kind: EventKind,
        key: Option<&SigningKey>,
    ) -> Vec<u8> {
        let lines = self.lines(log_user);
        let e = Event {
            v: 1,
            user: claimed.into(),
            seq: lines.len() as u64 + 1,
            clock: self.reader().state().max_clock + 1,
            time: "2026-12-18T00:00:00.000Z".into(),
            prev: lines
                .last()
                .map(|l| sha256_hex(l))
                .unwrap_or_else(|| regseg_workflow::event::GENESIS.into()),
            kind,
        };
        let unsigned = serde_json::to_vec(&e).expect("json");
        let project = self.project();
        match key {
            Some(k) => {
                sign_line(
                    k,
                    &sign::project_id(&project.file.name, &project.file.created),
                    &unsigned,
                )
                .0
            }
            None => unsigned,
        }
    }

    pub fn append(&self, user: &str, line: Vec<u8>) {
        let mut lines = self.lines(user);
        lines.push(line);
        self.write_lines(user, &lines);
    }
}

pub fn mask(seed: u32) -> Mask {
    let mut m = Mask::new(40, 24);
    for y in 8..24 {
        m.fill_span(y, seed % 10, 20 + (seed * 7 + y) % 20, true);
    }
    m
}

/// What people see of a project: samples, roster, settings, keys.
#[derive(Debug, PartialEq)]
pub struct Seen {
    pub samples: BTreeMap<String, SampleFlow>,
    pub roster: BTreeMap<String, BTreeSet<Role>>,
    pub settings: Settings,
    pub keys: BTreeMap<String, KeyState>,
}

pub fn seen(wf: &Workflow) -> Seen {
    let s = wf.state();
    Seen {
        samples: s
            .samples
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect(),
        roster: s.roster.clone(),
        settings: s.settings.clone(),
        keys: s.signing.keys.clone(),
    }
}

/// The team's everyday work: s1 accepted, s2 in review with one accept, s3 by eve in
/// review, a comment on s1 in the middle of ann's log.
pub fn work(team: &Team) {
    let mut ann = team.open("ann");
    ann.submit("s1", &mask(1), Category::Turn, Source::Manual, 5.0)
        .expect("s1");
    ann.comment("s1", Some(1), "the kerb is ambiguous", vec![])
        .expect("comment");
    ann.submit("s2", &mask(2), Category::Turn, Source::Manual, 5.0)
        .expect("s2");
    let mut eve = team.open("eve");
    eve.submit("s3", &mask(3), Category::Follow, Source::Manual, 5.0)
        .expect("s3");
    let mut rev1 = team.open("rev1");
    let mut rev2 = team.open("rev2");
    rev1.vote("s1", 1, Verdict::Accept, "", vec![])
        .expect("vote");
    rev2.vote("s1", 1, Verdict::Accept, "", vec![])
        .expect("vote");
    rev1.vote("s2", 1, Verdict::Accept, "", vec![])
        .expect("vote");
}

/// The breaks `regseg verify` reports, as "file-name: line N: message".
fn breaks(team: &Team) -> Vec<String> {
    verify(&team.project())
        .breaks
        .iter()
        .map(|b| {
            let name = Path::new(&b.file)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            match b.line {
                Some(l) => format!("{name}: line {l}: {}", b.message),
                None => format!("{name}: {}", b.message),
            }
        })
        .collect()
}

fn assert_reported(team: &Team, at: &str, words: &str) {
    let found = breaks(team);
    assert!(
        found.iter().any(|b| b.starts_with(at) && b.contains(words)),
        "no break {at:?} with {words:?} in {found:#?}"
    );
    let out = team.cli(&["verify", team.root.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "verify exits 1");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(at), "{text}");
}

fn status_text(team: &Team) -> String {
    common::ok(&team.cli(&["status", team.root.to_str().unwrap()]))
}

#[test]
fn a_clean_signed_project_verifies_every_line() {
    let team = Team::new();
    work(&team);
    let wf = team.reader();
    let s = &wf.state().signing;
    assert_eq!(s.unsigned, 0);
    assert_eq!(s.verified, wf.events().len());
    assert_eq!(s.since.as_deref(), Some("ann#1"));
    assert!(wf.state().ignored.is_empty(), "{:?}", wf.state().ignored);
    let report = verify(&team.project());
    assert!(
        report.is_clean() && report.warnings.is_empty(),
        "{}",
        report.to_text()
    );
    // Every line ends in its signature; the first of each log registers the key.
    for user in ["ann", "eve", "rev1", "rev2"] {
        let lines = team.lines(user);
        assert!(
            lines
                .iter()
                .all(|l| l.ends_with(b"\"}") && l.windows(7).any(|w| w == b"\"sig\":\""))
        );
        let first: serde_json::Value = serde_json::from_slice(&lines[0]).unwrap();
        assert_eq!(first["kind"], "key", "{user}");
    }
    // The secret stays in the data home, private.
    let key_files: Vec<_> = fs::read_dir(team.home().join("keys/ann"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(key_files.len(), 1, "{key_files:?}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = fs::metadata(&key_files[0]).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
    }
    assert!(
        !String::from_utf8_lossy(&fs::read(team.log("ann")).unwrap())
            .contains(&hex::encode(team.secret("ann").to_bytes())),
        "the secret key is never written into the project"
    );
    assert!(!status_text(&team).contains("warning"));
}

#[test]
fn a_line_forged_in_another_users_name_does_not_count() {
    let team = Team::new();
    work(&team);
    let before = seen(&team.reader());
    let eve = team.secret("eve");
    let accept_s2 = |by: &str| EventKind::Vote {
        sample: "s2".into(),
        revision: 1,
        of: Some("ann#4".into()),
        mask: team.reader().state().sample("s2").unwrap().revisions[0]
            .mask
            .clone()
            .into(),
        verdict: Verdict::Accept,
        comment: format!("forged for {by}"),
        pins: vec![],
        scribbles: vec![],
    };
    // eve writes a vote into rev2's log in rev2's name, signed with her own key, and one
    // into rev3's (new) log with no signature at all: either would accept s2.
    let n2 = team.lines("rev2").len() + 1;
    team.append(
        "rev2",
        team.forge("rev2", "rev2", accept_s2("rev2"), Some(&eve)),
    );
    team.append("rev3", team.forge("rev3", "rev3", accept_s2("rev3"), None));

    let wf = team.reader();
    assert_eq!(seen(&wf), before, "the forged lines changed nothing");
    assert_eq!(wf.state().state_of("s2"), SampleState::InReview);
    let refused: Vec<_> = wf
        .state()
        .ignored
        .iter()
        .map(|i| (i.event.as_str(), i.refusal))
        .collect();
    assert_eq!(
        refused,
        [
            (format!("rev2#{n2}").as_str(), Refusal::Signature),
            ("rev3#1", Refusal::Signature)
        ]
    );
    assert_eq!(
        wf.line_of("rev2", n2 as u64)
            .map(|(f, l)| (f.to_path_buf(), l)),
        Some((team.log("rev2"), n2))
    );
    assert_reported(
        &team,
        &format!("rev2.jsonl: line {n2}"),
        "signed with eve's key",
    );
    assert_reported(&team, "rev3.jsonl: line 1", "not signed");
    let status = status_text(&team);
    assert!(
        status.contains(&format!(
            "rev2.jsonl: line {n2}: rev2#{n2}: signed with eve's key"
        )),
        "{status}"
    );
    assert!(status.contains("signature missing, wrong or made with another user's key"));
    assert!(wf.untrusted_hint().is_some());
}

#[test]
fn an_edited_last_line_does_not_count() {
    let team = Team::new();
    work(&team);
    // What the project is without rev1's last line (its accept of s2).
    let cut = team.dir.path().join("cut");
    copy_tree(&team.root, &cut);
    let mut lines = team.lines("rev1");
    let last = lines.len();
    fs::write(
        cut.join("events/rev1.jsonl"),
        lines[..last - 1].iter().fold(Vec::new(), |mut b, l| {
            b.extend_from_slice(l);
            b.push(b'\n');
            b
        }),
    )
    .unwrap();
    let without = seen(&Workflow::open(&Project::open(&cut).unwrap(), None).unwrap());

    // The edit: the accept becomes a send-back; the signature stays as it was. A hash
    // chain alone cannot see this (nothing follows the last line).
    let text = String::from_utf8(lines[last - 1].clone()).unwrap();
    let edited = text.replace(
        r#""verdict":"accept""#,
        r#""verdict":"send_back","comment":"the lane is wrong""#,
    );
    assert_ne!(edited, text);
    lines[last - 1] = edited.into_bytes();
    team.write_lines("rev1", &lines);

    let wf = team.reader();
    assert_eq!(seen(&wf), without, "the edited line counts neither way");
    let flow = wf.state().sample("s2").unwrap();
    assert!(
        flow.revisions[0].votes.is_empty(),
        "{:?}",
        flow.revisions[0].votes
    );
    assert_reported(
        &team,
        &format!("rev1.jsonl: line {last}"),
        "the signature does not match the line",
    );
    assert!(status_text(&team).contains(&format!("rev1.jsonl: line {last}")));
}

#[test]
fn a_replayed_line_does_not_count() {
    let team = Team::new();
    work(&team);
    {
        // boss adds zed, then removes him again.
        let mut boss = team.open("boss");
        boss.set_roster("zed", vec![Role::Annotator]).unwrap();
        boss.set_roster("zed", vec![]).unwrap();
    }
    let before = seen(&team.reader());
    assert!(!before.roster.contains_key("zed"));
    // The attack: the (validly signed) "add zed" line appended again at the end.
    let lines = team.lines("boss");
    let add = lines
        .iter()
        .find(|l| String::from_utf8_lossy(l).contains(r#""member":"zed","roles":["annotator"]"#))
        .unwrap()
        .clone();
    team.append("boss", add);
    // And rev1's accept of s1 replayed.
    let vote = team.lines("rev1")[1].clone();
    team.append("rev1", vote);

    let wf = team.reader();
    assert_eq!(seen(&wf), before, "zed stays removed, s1's votes stay two");
    let n = lines.len() + 1;
    let problems: Vec<String> = wf.problems().iter().map(|p| p.to_string()).collect();
    assert!(
        problems
            .iter()
            .any(|p| p.contains(&format!("boss.jsonl: line {n}")) && p.contains("replayed")),
        "{problems:#?}"
    );
    assert_reported(&team, &format!("boss.jsonl: line {n}"), "seq 2 where");
    assert!(status_text(&team).contains("replayed"));
}

#[test]
fn a_removed_middle_line_is_reported_where_the_log_breaks() {
    let team = Team::new();
    work(&team);
    let mut lines = team.lines("ann");
    // Line 3 is ann's comment on s1 (1: key, 2: submit s1, 3: comment, 4: submit s2).
    assert!(String::from_utf8_lossy(&lines[2]).contains(r#""kind":"comment""#));
    // What the project is with ann's log cut where the line is removed.
    let cut = team.dir.path().join("cut");
    copy_tree(&team.root, &cut);
    let prefix = lines[..2].iter().fold(Vec::new(), |mut b, l| {
        b.extend_from_slice(l);
        b.push(b'\n');
        b
    });
    fs::write(cut.join("events/ann.jsonl"), prefix).unwrap();
    let without = seen(&Workflow::open(&Project::open(&cut).unwrap(), None).unwrap());
    lines.remove(2);
    team.write_lines("ann", &lines);

    // A line's seq never passes its line number: from the gap on, ann's log does not
    // count, so the state is one that existed (her log up to the gap), never a mix.
    let wf = team.reader();
    assert_eq!(seen(&wf), without);
    assert_eq!(wf.state().state_of("s2"), SampleState::Unannotated);
    let problems: Vec<String> = wf.problems().iter().map(|p| p.to_string()).collect();
    assert!(
        problems
            .iter()
            .any(|p| p.contains("ann.jsonl: line 3: seq 4")),
        "{problems:#?}"
    );
    assert_reported(&team, "ann.jsonl: line 3", "seq 4 cannot be on line 3");
    assert_reported(&team, "ann.jsonl: line 3", "hash chain broken");
    assert!(status_text(&team).contains("ann.jsonl: line 3"));
}

#[test]
fn rotation_keeps_old_events_valid() {
    let team = Team::new();
    work(&team);
    let old = team.secret("ann");
    let mut ann = team.open("ann");
    let rotation = ann.rotate_key().expect("rotate");
    assert_eq!(rotation.kind.name(), "key");
    ann.submit("s4", &mask(4), Category::Turn, Source::Manual, 1.0)
        .expect("submit with the new key");
    drop(ann);
    let new = team.secret("ann");
    assert_ne!(new.to_bytes(), old.to_bytes());

    let wf = team.reader();
    assert!(wf.state().ignored.is_empty(), "{:?}", wf.state().ignored);
    assert_eq!(wf.state().signing.verified, wf.events().len());
    assert_eq!(wf.state().state_of("s1"), SampleState::Accepted);
    assert_eq!(wf.state().state_of("s4"), SampleState::InReview);
    let report = verify(&team.project());
    assert!(
        report.is_clean() && report.warnings.is_empty(),
        "{}",
        report.to_text()
    );
    // The old key is kept, retired: a project whose roster still holds it can use it.
    let names: BTreeSet<String> = fs::read_dir(team.home().join("keys/ann"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let fp = |k: &SigningKey| sign::fingerprint(k.verifying_key().as_bytes());
    assert_eq!(
        names,
        BTreeSet::from([format!("{}.retired", fp(&old)), format!("{}.key", fp(&new))])
    );

    // Whoever stole the old key cannot write as ann any more.
    let before = seen(&team.reader());
    let n = team.lines("ann").len() + 1;
    team.append(
        "ann",
        team.forge(
            "ann",
            "ann",
            EventKind::Submit {
                sample: "s5".into(),
                revision: 1,
                mask: team.reader().state().sample("s4").unwrap().revisions[0]
                    .mask
                    .clone(),
                category: Category::Turn,
                source: Source::Manual,
                time_spent: 0.0,
                pre_accepted: false,
                reply: String::new(),
            },
            Some(&old),
        ),
    );
    assert_eq!(seen(&team.reader()), before);
    assert_reported(&team, &format!("ann.jsonl: line {n}"), "ann's key");
    // The CLI rotates too.
    let out = team.cli(&[
        "key",
        team.root.to_str().unwrap(),
        "--user",
        "rev1",
        "--rotate",
    ]);
    common::ok(&out);
    let out = common::ok(&team.cli(&["key", team.root.to_str().unwrap(), "--user", "rev1"]));
    assert!(
        out.contains(&sign::fingerprint(
            team.secret("rev1").verifying_key().as_bytes()
        )),
        "{out}"
    );
}

#[test]
fn a_revoked_key_signs_nothing_more_until_a_maintainer_registers_one() {
    let team = Team::new();
    work(&team);
    let old = team.secret("ann");
    let mut boss = team.open("boss");
    boss.set_key("ann", None).expect("revoke");
    let mut ann = team.open("ann");
    let err = ann
        .submit("s4", &mask(4), Category::Turn, Source::Manual, 1.0)
        .unwrap_err();
    assert!(matches!(err, WorkflowError::KeyRevoked { .. }), "{err}");
    let before = seen(&team.reader());
    team.append(
        "ann",
        team.forge(
            "ann",
            "ann",
            EventKind::Comment {
                sample: "s1".into(),
                revision: None,
                text: "still here".into(),
                pins: vec![],
            },
            Some(&old),
        ),
    );
    let wf = team.reader();
    assert_eq!(seen(&wf), before);
    assert!(
        wf.state()
            .ignored
            .iter()
            .any(|i| i.reason.contains("revoked"))
    );
    // ann's own re-registration is refused; a maintainer's is not.
    let fresh = sign::generate().unwrap();
    team.keys().store("ann", &fresh).unwrap();
    let lines = team.lines("ann");
    team.write_lines("ann", &lines[..lines.len() - 1]);
    drop(ann);
    let mut ann = team.open("ann");
    let hex_key = sign::key_hex(&fresh.verifying_key());
    assert!(matches!(
        ann.set_key("ann", Some(&hex_key)),
        Err(WorkflowError::KeyRevoked { .. })
    ));
    boss.refresh().unwrap();
    boss.set_key("ann", Some(&hex_key))
        .expect("a maintainer registers it");
    ann.refresh().unwrap();
    ann.submit("s4", &mask(4), Category::Turn, Source::Manual, 1.0)
        .expect("ann signs with the new key");
    let wf = team.reader();
    assert_eq!(wf.state().state_of("s4"), SampleState::InReview);
    assert!(wf.state().ignored.is_empty(), "{:?}", wf.state().ignored);
}

#[test]
fn another_machines_key_is_refused_before_anything_is_written() {
    let team = Team::new();
    work(&team);
    let project = team.project();
    let elsewhere = KeyStore::at(team.dir.path().join("laptop/keys"));
    let mut ann = Workflow::open_with_keys(&project, Some("ann"), elsewhere).unwrap();
    let before = fs::read(team.log("ann")).unwrap();
    let err = ann
        .submit("s4", &mask(4), Category::Turn, Source::Manual, 1.0)
        .unwrap_err();
    assert!(matches!(err, WorkflowError::ForeignKey { .. }), "{err}");
    assert!(err.to_string().contains("copy ann's key folder"), "{err}");
    assert_eq!(fs::read(team.log("ann")).unwrap(), before);
}

#[test]
fn the_sample_project_opens_unsigned_then_signs_new_events() {
    let team = Team::new();
    let root = team.dir.path().join("sample");
    regseg_workflow::sample_project::ensure_working_copy(
        &regseg_workflow::sample_project::bundled_dir(),
        &root,
    )
    .unwrap();
    let project = Project::open(&root).unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    let events = wf.events().len();
    assert!(events > 100);
    assert_eq!(wf.state().signing.unsigned, events);
    assert_eq!(wf.state().signing.since, None);
    assert!(wf.state().ignored.is_empty());
    let note = wf.signing_note().expect("it says it is unsigned");
    assert!(note.starts_with("unsigned project"), "{note}");
    let report = verify(&project);
    assert!(report.is_clean(), "{}", report.to_text());
    assert!(
        report.to_text().contains("unsigned project"),
        "{}",
        report.to_text()
    );
    let status = common::ok(&team.cli(&["status", root.to_str().unwrap()]));
    assert!(status.contains("unsigned project"), "{status}");

    // ana's next event registers her key first, and both are signed.
    let token = project.samples()[0].token.clone();
    let mut ana = Workflow::open_with_keys(&project, Some("ana"), team.keys()).unwrap();
    ana.comment(&token, None, "signed from now on", vec![])
        .expect("comment");
    drop(ana);
    let log = fs::read_to_string(root.join("events/ana.jsonl")).unwrap();
    let tail: Vec<&str> = log.lines().rev().take(2).collect();
    assert!(tail[1].contains(r#""kind":"key""#) && tail[0].contains(r#""kind":"comment""#));
    assert!(tail.iter().all(|l| l.contains(r#""sig":""#)));
    let wf = Workflow::open(&project, None).unwrap();
    assert_eq!(
        (wf.state().signing.unsigned, wf.state().signing.verified),
        (events, 2)
    );
    assert!(
        wf.state()
            .signing
            .since
            .as_deref()
            .unwrap()
            .starts_with("ana#")
    );
    assert!(wf.state().ignored.is_empty(), "{:?}", wf.state().ignored);
    let report = verify(&project);
    assert!(report.is_clean(), "{}", report.to_text());
    assert!(
        report
            .to_text()
            .contains("unsigned event(s) from before signing started")
    );

    // From then on an unsigned line (an older regseg, or a hand) does not count.
    let ben = root.join("events/ben.jsonl");
    let ben_lines = fs::read_to_string(&ben).unwrap();
    let last: Event = serde_json::from_str(ben_lines.lines().last().unwrap()).unwrap();
    let late = Event {
        seq: last.seq + 1,
        clock: wf.state().max_clock + 1,
        prev: sha256_hex(ben_lines.lines().last().unwrap().as_bytes()),
        kind: EventKind::Comment {
            sample: token,
            revision: None,
            text: "unsigned".into(),
            pins: vec![],
        },
        ..last
    };
    fs::write(
        &ben,
        format!("{ben_lines}{}\n", serde_json::to_string(&late).unwrap()),
    )
    .unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    let refused: Vec<_> = wf
        .state()
        .ignored
        .iter()
        .map(|i| (i.event.clone(), i.refusal))
        .collect();
    assert_eq!(refused, [(late.id(), Refusal::Signature)]);
    assert!(wf.state().ignored[0].reason.contains("not signed"));
}

pub fn copy_tree(from: &Path, to: &Path) {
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

/// The cost of signatures on a 10,000-event project (run with `--ignored --nocapture`;
/// the figures are in docs/security.md, "What signing costs"): signing every line, and a
/// fresh open (read, verify, fold) signed and unsigned.
#[test]
#[ignore]
fn signing_cost_on_a_10000_event_log() {
    use std::time::Instant;
    const EVENTS: usize = 10_000;
    let users = ["ann", "eve", "rev1", "rev2", "rev3", "boss"];
    let build = |signed: bool| -> (Team, f64) {
        let team = Team::new();
        let project = team.project();
        let id = sign::project_id(&project.file.name, &project.file.created);
        let keys: Vec<SigningKey> = (0..users.len())
            .map(|i| SigningKey::from_bytes(&[i as u8 + 1; 32]))
            .collect();
        let mut logs: Vec<Vec<u8>> = vec![Vec::new(); users.len()];
        let mut prev: Vec<String> = vec![regseg_workflow::event::GENESIS.into(); users.len()];
        let mut seqs = vec![0u64; users.len()];
        let mut signing = 0.0;
        for clock in 1..=EVENTS as u64 {
            let u = (clock as usize - 1) % users.len();
            seqs[u] += 1;
            let kind = if seqs[u] == 1 && signed {
                EventKind::Key {
                    member: users[u].into(),
                    public: Some(sign::key_hex(&keys[u].verifying_key())),
                }
            } else {
                EventKind::Comment {
                    sample: format!("s{}", clock % 8 + 1),
                    revision: None,
                    text: "is the bus stop navigable here?".into(),
                    pins: vec![],
                }
            };
            let e = Event {
                v: 1,
                user: users[u].into(),
                seq: seqs[u],
                clock,
                time: "2026-12-18T00:00:00.000Z".into(),
                prev: prev[u].clone(),
                kind,
            };
            let mut line = serde_json::to_vec(&e).unwrap();
            if signed {
                let t = Instant::now();
                line = sign_line(&keys[u], &id, &line).0;
                signing += t.elapsed().as_secs_f64();
            }
            prev[u] = sha256_hex(&line);
            logs[u].extend_from_slice(&line);
            logs[u].push(b'\n');
        }
        for (u, bytes) in logs.iter().enumerate() {
            fs::write(team.log(users[u]), bytes).unwrap();
        }
        (team, signing)
    };
    let (signed, signing) = build(true);
    let (unsigned, _) = build(false);
    let open = |team: &Team| {
        let t = Instant::now();
        let wf = team.reader();
        let secs = t.elapsed().as_secs_f64();
        assert_eq!(wf.events().len(), EVENTS);
        assert!(
            wf.state().ignored.is_empty(),
            "{:?}",
            &wf.state().ignored[..1]
        );
        (secs, wf.state().signing.verified)
    };
    let best = |team: &Team| {
        (0..3)
            .map(|_| open(team))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap()
    };
    let (s, verified) = best(&signed);
    let (u, _) = best(&unsigned);
    assert_eq!(verified, EVENTS);
    eprintln!(
        "{EVENTS} events: signing {:.1} us/event; open signed {:.0} ms, unsigned {:.0} ms: verification {:.1} us/event",
        signing / EVENTS as f64 * 1e6,
        s * 1e3,
        u * 1e3,
        (s - u) / EVENTS as f64 * 1e6
    );
}
