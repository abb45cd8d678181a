//! A full disk (issue 22, item 6): a write that fails part-way leaves the log
//! byte-identical to before and no quarantine file, and the next write, once there is
//! room, is made and counted.
//!
//! The failure is a real one from the kernel: the child `regseg` runs under a file-size
//! limit (`RLIMIT_FSIZE`, with `SIGXFSZ` ignored), so a write past it is cut short and the
//! next one fails with EFBIG, as a full disk cuts a write short and then fails with ENOSPC.

use std::fs;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output};

use regseg_workflow::log::quarantine_path;

use crate::signatures::{Team, work};

/// `regseg args` with the team's data home, unable to grow any file past `limit` bytes.
fn regseg_limited(team: &Team, args: &[&str], limit: u64) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_regseg"));
    cmd.args(args)
        .env("REGSEG_HOME", team.home())
        .env("REGSEG_DEVICE", "cpu");
    // SAFETY: only async-signal-safe calls (signal, setrlimit) between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: limit,
                rlim_max: limit,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.output().expect("run regseg")
}

fn comment_args<'a>(root: &'a str, text: &'a str) -> Vec<&'a str> {
    vec![
        "vote",
        root,
        "--user",
        "rev1",
        "--sample",
        "s3",
        "--send-back",
        "--comment",
        text,
    ]
}

fn len(p: &Path) -> u64 {
    fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

#[test]
fn a_write_cut_short_by_a_full_disk_leaves_the_log_as_it_was() {
    let team = Team::new();
    work(&team);
    let root = team.root.to_str().unwrap().to_string();
    let log = team.log("rev1");
    let before = fs::read(&log).expect("rev1's log");
    // Room for 40 more bytes: the line (hundreds of bytes) is cut short.
    let out = regseg_limited(
        &team,
        &comment_args(&root, "the lane is too narrow"),
        before.len() as u64 + 40,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the write failed: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("rev1.jsonl"), "names the log: {err}");
    assert_eq!(
        fs::read(&log).expect("rev1's log"),
        before,
        "no torn partial line is left"
    );
    assert!(!quarantine_path(&log).exists(), "no quarantine file");
    // With room again, the same vote is made and counted.
    let out = team.cli(&comment_args(&root, "the lane is too narrow"));
    crate::common::ok(&out);
    let reader = team.reader();
    assert!(reader.problems().is_empty(), "{:?}", reader.problems());
    let votes = &reader.state().sample("s3").expect("s3").revisions[0].votes;
    assert_eq!(votes.len(), 1, "{votes:?}");
}

#[test]
fn a_quarantine_copy_that_cannot_be_written_leaves_no_quarantine_file() {
    let team = Team::new();
    work(&team);
    let root = team.root.to_str().unwrap().to_string();
    let log = team.log("rev1");
    // A crash left a torn tail: opening the log moves it to quarantine first.
    let mut bytes = fs::read(&log).expect("rev1's log");
    bytes.extend_from_slice(b"{\"v\":1,\"user\":\"rev1\",\"se");
    fs::write(&log, &bytes).expect("write");
    let out = regseg_limited(&team, &comment_args(&root, "cut"), 0);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !quarantine_path(&log).exists(),
        "no empty quarantine file (it holds {} bytes)",
        len(&quarantine_path(&log))
    );
    assert_eq!(fs::read(&log).expect("log"), bytes, "the log is untouched");
    // With room, the torn tail goes to quarantine and the vote is made.
    crate::common::ok(&team.cli(&comment_args(&root, "the lane is too narrow")));
    assert!(len(&quarantine_path(&log)) > 0);
    assert_eq!(
        team.reader().state().sample("s3").expect("s3").revisions[0]
            .votes
            .len(),
        1
    );
}
