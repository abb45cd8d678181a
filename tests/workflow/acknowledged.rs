//! An "ok" always counts (issue 22, item 1): whatever bad lines a log holds (a clock of
//! u64::MAX, a high clock with a junk signature, lines that no longer verify after a
//! one-space change to the project's name, …), a write either counts at once, in the
//! writer's session, in a fresh open (status, history) and in `regseg verify`, or it is
//! refused with a reason and nothing is written.

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use ed25519_dalek::SigningKey;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use regseg_core::category::Category;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Project, Role};
use regseg_workflow::event::GENESIS;
use regseg_workflow::sign::{self, sign_line};
use regseg_workflow::verify::verify;
use regseg_workflow::{Event, EventKind, Pin, Source, Verdict, Workflow, WorkflowError};

use crate::signatures::{Team, mask, seen, work};

/// How a hand-made line is signed.
pub enum Sig<'a> {
    Unsigned,
    /// 128 hex digits that are no signature.
    Junk,
    /// This `sig` field's value.
    Hex(&'a str),
    By(&'a SigningKey),
}

/// A line in `log_user`'s log after its last line (`prev` follows on), claiming `claimed`,
/// with the given seq and clock.
pub fn hand_made(
    team: &Team,
    log_user: &str,
    claimed: &str,
    seq: u64,
    clock: u64,
    kind: EventKind,
    sig: Sig,
) -> Vec<u8> {
    let prev = team
        .lines(log_user)
        .last()
        .map(|l| sha256_hex(l))
        .unwrap_or_else(|| GENESIS.into());
    let e = Event {
        v: 1,
        user: claimed.into(),
        seq,
        clock,
        time: "2026-12-22T00:00:00.000Z".into(),
        prev,
        kind,
    };
    let unsigned = serde_json::to_vec(&e).expect("json");
    match sig {
        Sig::Unsigned => unsigned,
        Sig::Junk => {
            let mut l = unsigned[..unsigned.len() - 1].to_vec();
            l.extend_from_slice(format!(",\"sig\":\"{}\"}}", "ab".repeat(64)).as_bytes());
            l
        }
        Sig::Hex(h) => {
            let mut l = unsigned[..unsigned.len() - 1].to_vec();
            l.extend_from_slice(format!(",\"sig\":\"{h}\"}}").as_bytes());
            l
        }
        Sig::By(k) => {
            let p = team.project();
            sign_line(
                k,
                &sign::project_id(&p.file.name, &p.file.created),
                &unsigned,
            )
            .0
        }
    }
}

fn comment(text: &str) -> EventKind {
    EventKind::Comment {
        sample: "s1".into(),
        revision: None,
        text: text.into(),
        pins: vec![],
    }
}

/// The next seq of `user`'s log, counting every line in it.
fn next_seq(team: &Team, user: &str) -> u64 {
    team.lines(user).len() as u64 + 1
}

/// Every log's bytes.
fn logs(team: &Team) -> BTreeMap<PathBuf, Vec<u8>> {
    fs::read_dir(team.root.join("events"))
        .map(|rd| {
            rd.map(|e| e.expect("entry").path())
                .map(|p| {
                    let b = fs::read(&p).expect("read");
                    (p, b)
                })
                .collect()
        })
        .unwrap_or_default()
}

/// `event` counts: in the writer's session, in a fresh open, and for `regseg verify`
/// (no finding on its line), and the two views agree.
fn assert_counted(team: &Team, wf: &mut Workflow, event: &Event) {
    let id = event.id();
    let counted = |wf: &Workflow| -> Result<(), String> {
        let s = wf.state();
        if let Some(ig) = s.ignored.iter().find(|i| i.event == id) {
            return Err(format!("{id} ignored: {}", ig.reason));
        }
        if !wf
            .events()
            .iter()
            .any(|e| e.user == event.user && e.seq == event.seq)
        {
            return Err(format!("{id} is not among the events read"));
        }
        if let Some(sample) = event.kind.sample() {
            let in_history = s.sample(sample).is_some_and(|f| f.history.contains(&id));
            if !in_history {
                return Err(format!("{id} is not in {sample}'s history"));
            }
        }
        if let EventKind::Key {
            member,
            public: Some(p),
        } = &event.kind
        {
            let active = s.signing.keys.get(member).and_then(|k| k.active().copied());
            if active != sign::parse_key(p).ok() {
                return Err(format!("{id}: {member}'s active key is not the one it set"));
            }
        }
        Ok(())
    };
    counted(wf).unwrap_or_else(|e| panic!("in the writer's session: {e}"));
    let fresh = team.reader();
    counted(&fresh).unwrap_or_else(|e| {
        panic!(
            "in a fresh open: {e}; problems: {:#?}",
            fresh
                .problems()
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
        )
    });
    let (file, line) = fresh.line_of(&event.user, event.seq).expect("its line");
    let file = file.display().to_string();
    let report = verify(&team.project());
    let on_it: Vec<_> = report
        .breaks
        .iter()
        .chain(&report.warnings)
        .filter(|f| f.file == file && f.line == Some(line))
        .map(|f| f.to_string())
        .collect();
    assert!(on_it.is_empty(), "verify on {id}'s line: {on_it:#?}");
    wf.refresh().expect("refresh");
    assert_eq!(seen(wf), seen(&fresh), "the session and a fresh open agree");
}

/// Appends to ann's log a hand-made comment with a junk signature at `clock` (the line
/// the reader refuses), then opens the project as ann.
fn forged_comment_then_open(team: &Team, clock: u64) -> Workflow {
    let line = hand_made(
        team,
        "ann",
        "ann",
        next_seq(team, "ann"),
        clock,
        comment("forged"),
        Sig::Junk,
    );
    team.append("ann", line);
    team.open("ann")
}

#[test]
fn a_write_after_a_clock_of_u64_max_in_ones_own_log_counts() {
    let team = Team::new();
    work(&team);
    let mut ann = forged_comment_then_open(&team, u64::MAX);
    let e = ann
        .comment("s1", None, "after the forged line", vec![])
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
    let e = ann
        .submit("s4", &mask(4), Category::Turn, Source::Manual, 3.0)
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
}

#[test]
fn a_write_after_a_junk_signed_line_with_a_high_clock_counts() {
    let team = Team::new();
    work(&team);
    let mut ann = forged_comment_then_open(&team, 5000);
    let e = ann
        .submit("s4", &mask(4), Category::Turn, Source::Manual, 3.0)
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
    // Others' writes follow it too.
    let mut rev3 = team.open("rev3");
    let e = rev3.vote("s2", 1, Verdict::Accept, "", vec![]).expect("ok");
    assert_counted(&team, &mut rev3, &e);
}

#[test]
fn writes_after_a_one_space_change_to_the_projects_name_count() {
    let team = Team::new();
    work(&team);
    let path = team.root.join("project.json");
    let text = fs::read_to_string(&path).expect("project.json");
    let renamed = text.replacen("\"signed\"", "\"signed \"", 1);
    assert_ne!(text, renamed);
    fs::write(&path, renamed).expect("write project.json");
    let mut ann = team.open("ann");
    let e = ann
        .comment("s1", None, "after the rename", vec![])
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
    let e = ann.rotate_key().expect("rotated");
    assert_counted(&team, &mut ann, &e);
    let e = ann
        .comment("s1", None, "with the new key", vec![])
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
}

#[test]
fn a_key_rotation_after_a_poisoned_line_counts() {
    let team = Team::new();
    work(&team);
    let mut ann = forged_comment_then_open(&team, u64::MAX);
    let e = ann.rotate_key().expect("rotated");
    assert_counted(&team, &mut ann, &e);
    let e = ann
        .comment("s1", None, "signed by the new key", vec![])
        .expect("ok");
    assert_counted(&team, &mut ann, &e);
}

/// A clock no log can reach yet, but below the reader's hard cap: no line after it can
/// pass it and count, so the write is refused, naming the line, and nothing is written.
#[test]
fn a_clock_beyond_reach_in_ones_own_log_refuses_the_write_and_writes_nothing() {
    let team = Team::new();
    work(&team);
    let n = next_seq(&team, "ann");
    let mut ann = forged_comment_then_open(&team, 1 << 40);
    let before = logs(&team);
    let err = ann
        .comment("s1", None, "after the forged line", vec![])
        .expect_err("refused");
    let msg = err.to_string();
    assert!(
        msg.contains(&format!("ann.jsonl: line {n}")) && msg.contains("nothing was written"),
        "{msg}"
    );
    assert_eq!(logs(&team), before, "nothing written");
}

/// One kind of bad line.
#[derive(Clone, Copy, Debug)]
enum Bad {
    ClockMax,
    HighClockJunkSig(u16),
    ClockBeyondReach,
    SeqMax,
    SeqReplayed,
    OtherUsersName,
    UnsignedAfterSigned,
    BackDatedJunkSig,
    NotJson,
    TornTail,
    NoNewline,
    EditedFirstLine,
    RenamedProject,
    OverlongLine,
    TooManyPins,
    OwnerSignedJump(u16),
    OwnerSignedClockMax,
}

fn bad() -> impl Strategy<Value = Bad> {
    prop_oneof![
        Just(Bad::ClockMax),
        any::<u16>().prop_map(Bad::HighClockJunkSig),
        Just(Bad::ClockBeyondReach),
        Just(Bad::SeqMax),
        Just(Bad::SeqReplayed),
        Just(Bad::OtherUsersName),
        Just(Bad::UnsignedAfterSigned),
        Just(Bad::BackDatedJunkSig),
        Just(Bad::NotJson),
        Just(Bad::TornTail),
        Just(Bad::NoNewline),
        Just(Bad::EditedFirstLine),
        Just(Bad::RenamedProject),
        Just(Bad::OverlongLine),
        Just(Bad::TooManyPins),
        any::<u16>().prop_map(Bad::OwnerSignedJump),
        Just(Bad::OwnerSignedClockMax),
    ]
}

/// Who writes, and what.
const WRITERS: &[&str] = &["ann", "rev3", "boss"];

fn put_bad(team: &Team, log_user: &str, bad: Bad) {
    let seq = next_seq(team, log_user);
    let max = team.reader().state().max_clock;
    let raw = |line: Vec<u8>| {
        let mut bytes = fs::read(team.log(log_user)).unwrap_or_default();
        if !bytes.is_empty() && !bytes.ends_with(b"\n") {
            bytes.push(b'\n');
        }
        bytes.extend_from_slice(&line);
        fs::write(team.log(log_user), bytes).expect("write");
    };
    let line = |seq, clock, kind, sig| hand_made(team, log_user, log_user, seq, clock, kind, sig);
    let with_nl = |mut l: Vec<u8>| {
        l.push(b'\n');
        l
    };
    match bad {
        Bad::ClockMax => raw(with_nl(line(seq, u64::MAX, comment("x"), Sig::Junk))),
        Bad::HighClockJunkSig(d) => raw(with_nl(line(
            seq,
            max + 1 + u64::from(d) % 6000,
            comment("x"),
            Sig::Junk,
        ))),
        Bad::ClockBeyondReach => raw(with_nl(line(seq, 1 << 40, comment("x"), Sig::Junk))),
        Bad::SeqMax => raw(with_nl(line(u64::MAX, max + 1, comment("x"), Sig::Junk))),
        Bad::SeqReplayed => raw(with_nl(line(1, max + 1, comment("x"), Sig::Junk))),
        Bad::OtherUsersName => raw(with_nl(hand_made(
            team,
            log_user,
            "eve",
            seq,
            max + 7,
            comment("x"),
            Sig::Junk,
        ))),
        Bad::UnsignedAfterSigned => raw(with_nl(line(seq, max + 50, comment("x"), Sig::Unsigned))),
        Bad::BackDatedJunkSig => raw(with_nl(line(seq, 1, comment("x"), Sig::Junk))),
        Bad::NotJson => raw(b"{\"v\":1,\"user\": not json\n".to_vec()),
        Bad::TornTail => raw(b"{\"v\":1,\"user\":\"ann\",\"seq\":".to_vec()),
        Bad::NoNewline => {
            let k = team.keys().current_or_new(log_user).expect("key");
            raw(line(seq, max + 1, comment("x"), Sig::By(&k)))
        }
        Bad::EditedFirstLine => {
            let mut lines = team.lines(log_user);
            if let Some(first) = lines.first_mut() {
                let at = first.len() / 3;
                first[at] = if first[at] == b'1' { b'2' } else { b'1' };
            }
            team.write_lines(log_user, &lines);
        }
        Bad::RenamedProject => {
            let path = team.root.join("project.json");
            let text = fs::read_to_string(&path).expect("project.json");
            fs::write(&path, text.replacen("\"signed", "\" signed", 1)).expect("write");
        }
        Bad::OverlongLine => raw(with_nl(line(
            seq,
            max + 1,
            comment(&"long ".repeat(600_000)),
            Sig::Junk,
        ))),
        Bad::TooManyPins => raw(with_nl(line(
            seq,
            max + 1,
            EventKind::Comment {
                sample: "s1".into(),
                revision: None,
                text: "pins".into(),
                pins: vec![Pin { x: 1.0, y: 1.0 }; 5000],
            },
            Sig::Junk,
        ))),
        Bad::OwnerSignedJump(d) => {
            let k = team.keys().current_or_new(log_user).expect("key");
            raw(with_nl(line(
                seq,
                max + 1 + u64::from(d) % 5000,
                comment("a jump"),
                Sig::By(&k),
            )))
        }
        Bad::OwnerSignedClockMax => {
            let k = team.keys().current_or_new(log_user).expect("key");
            raw(with_nl(line(seq, u64::MAX, comment("x"), Sig::By(&k))))
        }
    }
}

/// The writer's action: `pick` chooses among what its roles allow.
fn act(wf: &mut Workflow, user: &str, pick: u8) -> Result<Event, WorkflowError> {
    match (user, pick % 3) {
        ("ann", 0) => wf.comment("s1", None, "a note", vec![]),
        ("ann", 1) => wf.submit("s5", &mask(5), Category::Turn, Source::Manual, 2.0),
        ("ann", _) => wf.rotate_key(),
        ("rev3", 0) => wf.vote("s2", 1, Verdict::Accept, "", vec![]),
        ("rev3", 1) => wf.comment("s2", Some(1), "a reviewer's note", vec![]),
        ("rev3", _) => wf.rotate_key(),
        (_, 0) => wf.set_roster("eve", vec![Role::Annotator, Role::Reviewer]),
        (_, 1) => wf.reopen("s1", "the kerb again"),
        (_, _) => wf.rotate_key(),
    }
}

#[test]
fn a_write_after_bad_lines_of_every_kind_counts_or_is_refused_with_nothing_written() {
    let cases = (
        proptest::collection::vec((bad(), 0..3usize), 1..4),
        0..WRITERS.len(),
        any::<u8>(),
    );
    let mut runner = TestRunner::new(Config {
        cases: 24,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&cases, |(bads, writer, pick)| {
            let team = Team::new();
            work(&team);
            let user = WRITERS[writer];
            for (b, whose) in &bads {
                // Mostly the writer's own log: that is where a poisoned line bites.
                let log_user = [user, user, "eve"][*whose];
                put_bad(&team, log_user, *b);
            }
            let mut wf = team.open(user);
            let before = logs(&team);
            match act(&mut wf, user, pick) {
                Ok(e) => assert_counted(&team, &mut wf, &e),
                Err(why) => {
                    assert!(!why.to_string().is_empty());
                    // A refusal writes nothing (a key registered first may have been
                    // written by an earlier step; the refused write adds no line).
                    assert_eq!(logs(&team), before, "refused ({why}) yet written");
                }
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn a_refused_write_leaves_the_project_as_it_was() {
    // The refusal path of the property, reached on purpose: a clock beyond reach in the
    // writer's log and a rotation (two events: neither may be written).
    let team = Team::new();
    work(&team);
    let n = next_seq(&team, "ann");
    let line = hand_made(&team, "ann", "ann", n, 1 << 40, comment("x"), Sig::Junk);
    team.append("ann", line);
    let project = Project::open(&team.root).expect("open");
    let mut ann = Workflow::open_with_keys(&project, Some("ann"), team.keys()).expect("open");
    let before = logs(&team);
    assert!(ann.rotate_key().is_err());
    assert_eq!(logs(&team), before);
}
