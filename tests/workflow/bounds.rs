//! What a project folder or a data home holds cannot make regseg hold it (issue 22, item 5):
//! a log line longer than the cap is streamed past and reported (and a torn one cut
//! without a copy), a vote's pins and scribble points are capped on write and on read, and
//! a verified-signature cache file larger than the cap is not read.
//!
//! The big files are sparse (`File::set_len`), so they cost no disk; the `regseg` child
//! runs with its data segment limited (`RLIMIT_DATA`, 256 MiB: a run on these small
//! projects needs about 150 MB), so reading such a file into memory would fail the run.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output};

use regseg_workflow::capped_lines::MAX_LINE;
use regseg_workflow::event::{MAX_PINS, MAX_SCRIBBLE_POINTS};
use regseg_workflow::log::quarantine_path;
use regseg_workflow::sign;
use regseg_workflow::{EventKind, Pin, Verdict, WorkflowError};

use crate::common::ok;
use crate::signatures::{Team, work};

const DATA_LIMIT: u64 = 256 << 20;

/// `regseg args` with the team's data home and at most [`DATA_LIMIT`] of data memory.
fn regseg_bounded(team: &Team, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_regseg"));
    cmd.args(args)
        .env("REGSEG_HOME", team.home())
        .env("REGSEG_DEVICE", "cpu");
    // SAFETY: only setrlimit (async-signal-safe) between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: DATA_LIMIT,
                rlim_max: DATA_LIMIT,
            };
            if libc::setrlimit(libc::RLIMIT_DATA, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.output().expect("run regseg")
}

/// Appends `head`, then `zeros` bytes of a hole, then `tail` to `path`.
fn append_sparse(path: &Path, head: &[u8], zeros: u64, tail: &[u8]) {
    let mut f = OpenOptions::new().append(true).open(path).expect("open");
    f.write_all(head).expect("head");
    let len = f.metadata().expect("len").len();
    f.set_len(len + zeros).expect("hole");
    f.write_all(tail).expect("tail");
}

fn len(p: &Path) -> u64 {
    fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn submit(team: &Team, token: &str) -> Output {
    let mask = team.dir.path().join("m.png");
    regseg_core::mask_png::write_png_file(&mask, &crate::signatures::mask(7)).expect("mask");
    regseg_bounded(
        team,
        &[
            "submit",
            team.root.to_str().unwrap(),
            "--user",
            "ann",
            "--sample",
            token,
            "--mask",
            mask.to_str().unwrap(),
        ],
    )
}

fn in_review(team: &Team) -> u64 {
    let st = ok(&regseg_bounded(
        team,
        &["status", team.root.to_str().unwrap(), "--json"],
    ));
    let v: serde_json::Value = serde_json::from_str(&st).expect("json");
    v["by_state"]["in_review"].as_u64().expect("count")
}

#[test]
fn a_gigabyte_log_line_is_streamed_past_and_reported() {
    let team = Team::new();
    work(&team);
    let log = team.log("ann");
    let lines = team.lines("ann").len();
    let before = in_review(&team);
    append_sparse(&log, b"{\"v\":1,", 1 << 30, b"\"}\n");
    let out = regseg_bounded(&team, &["status", team.root.to_str().unwrap()]);
    let text = ok(&out);
    let at = format!("ann.jsonl: line {}", lines + 1);
    assert!(
        text.contains(&at) && text.contains("longer than the 1048576"),
        "{text}"
    );
    // ann writes on: the line counts, and no gigabyte quarantine copy is made.
    ok(&submit(&team, "s5"));
    assert!(len(&quarantine_path(&log)) < MAX_LINE as u64);
    assert_eq!(in_review(&team), before + 1);
    let v = regseg_bounded(&team, &["verify", team.root.to_str().unwrap()]);
    let report = String::from_utf8_lossy(&v.stdout);
    assert!(report.contains(&at), "{report}");
    assert!(
        !report.contains(&format!("ann.jsonl: line {}", lines + 2)),
        "ann's line after it is fine: {report}"
    );
}

#[test]
fn a_torn_gigabyte_tail_is_cut_without_a_copy() {
    let team = Team::new();
    work(&team);
    let log = team.log("ann");
    let size = len(&log);
    append_sparse(&log, b"{\"v\":1,", 1 << 30, b"");
    ok(&submit(&team, "s5"));
    assert!(len(&log) < size + MAX_LINE as u64, "the tail was cut");
    assert!(!quarantine_path(&log).exists(), "and not copied");
    let reader = team.reader();
    assert!(reader.problems().is_empty(), "{:?}", reader.problems());
    assert!(reader.state().sample("s5").is_some());
}

#[test]
fn a_terabyte_signature_cache_is_not_read_and_is_rebuilt() {
    let team = Team::new();
    work(&team);
    let p = team.project();
    let id = sign::project_id(&p.file.name, &p.file.created);
    let cache = team
        .home()
        .join("verified")
        .join(format!("{}.bin", hex::encode(id)));
    assert!(cache.exists());
    fs::File::options()
        .write(true)
        .open(&cache)
        .expect("cache")
        .set_len(1 << 40)
        .expect("a terabyte hole");
    let text = ok(&regseg_bounded(
        &team,
        &["status", team.root.to_str().unwrap()],
    ));
    assert!(
        text.contains("verified-signature cache was not used") && text.contains("larger than"),
        "{text}"
    );
    assert!(len(&cache) < 1 << 20, "rewritten: {} bytes", len(&cache));
}

#[test]
fn pins_and_scribble_points_are_capped_on_write_and_on_read() {
    let team = Team::new();
    work(&team);
    let mut rev3 = team.open("rev3");
    let log = team.log("rev3");
    let pin = Pin { x: 1.0, y: 1.0 };
    let err = rev3
        .vote("s2", 1, Verdict::SendBack, "fix", vec![pin; MAX_PINS + 1])
        .expect_err("too many pins");
    assert!(
        matches!(&err, WorkflowError::BadValue { why, .. } if why.contains("257 pins, at most 256")),
        "{err}"
    );
    let err = rev3
        .vote_marked(
            "s2",
            1,
            Verdict::SendBack,
            "fix",
            vec![],
            vec![vec![pin; MAX_SCRIBBLE_POINTS + 1]],
        )
        .expect_err("too many points");
    assert!(err.to_string().contains("scribble points"), "{err}");
    let err = rev3
        .comment("s2", Some(1), &"x".repeat(MAX_LINE), vec![])
        .expect_err("too long a line");
    assert!(err.to_string().contains("nothing was written"), "{err}");
    assert_eq!(len(&log), 0, "nothing written, not even rev3's key");
    // Within the caps, the same vote is made.
    rev3.vote("s2", 1, Verdict::SendBack, "fix", vec![pin; MAX_PINS])
        .expect("at the cap");
    // A hand-made line past the cap, signed with rev3's own key, does not count.
    let key = team.secret("rev3");
    let line = team.forge(
        "rev3",
        "rev3",
        EventKind::Comment {
            sample: "s2".into(),
            revision: Some(1),
            text: "a million pins".into(),
            pins: vec![pin; 5000],
        },
        Some(&key),
    );
    team.append("rev3", line);
    let reader = team.reader();
    let problems: Vec<String> = reader.problems().iter().map(|p| p.to_string()).collect();
    assert!(
        problems
            .iter()
            .any(|p| p.contains("rev3.jsonl: line 3") && p.contains("5000 pins, at most 256")),
        "{problems:#?}"
    );
    assert_eq!(reader.state().sample("s2").expect("s2").comments.len(), 0);
}

#[test]
fn a_terabyte_quarantine_file_is_neither_read_nor_grown() {
    let team = Team::new();
    work(&team);
    let log = team.log("ann");
    let q = quarantine_path(&log);
    fs::File::create(&q)
        .expect("quarantine")
        .set_len(1 << 40)
        .expect("a terabyte hole");
    let mut f = OpenOptions::new().append(true).open(&log).expect("log");
    f.write_all(b"{not an event}\n").expect("bad line");
    drop(f);
    ok(&submit(&team, "s5"));
    assert_eq!(len(&q), 1 << 40, "nothing added");
    let v = regseg_bounded(&team, &["verify", team.root.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&v.stdout);
    assert!(
        text.contains("not read, and nothing more is copied"),
        "{text}"
    );
}
