//! Commands whose output goes into a pipe that the reader has closed (`regseg status P |
//! head -1`) end quietly, as `cat` and ripgrep do: no panic message, no error.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// A copy of the repository's sample project (126 samples, a review history).
fn sample_project(dir: &Path) -> PathBuf {
    let to = dir.join("sample");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("dataset/sample"),
        &to,
    );
    to
}

fn regseg(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_regseg"));
    c.args(args).env("REGSEG_DEVICE", "cpu");
    c
}

/// Ended by the default action of SIGPIPE (what `head` expects), or exited 0.
fn ended_quietly(status: ExitStatus) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if status.signal() == Some(libc::SIGPIPE) {
            return true;
        }
    }
    status.success()
}

/// Runs `args` with stdout into a pipe whose read end is already closed, so the very first
/// write fails.
fn into_closed_pipe(args: &[&str]) -> (ExitStatus, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = regseg(args)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_printing_command_ends_quietly_when_its_reader_is_gone() {
    let dir = tempfile::tempdir().unwrap();
    let project = sample_project(dir.path());
    let p = project.to_str().unwrap();
    let token = "aba3dffa03a427439e86dcb7d4246c77";
    let commands: Vec<Vec<&str>> = vec![
        vec!["status", p],
        vec!["status", p, "--json"],
        vec!["status", p, "--stats"],
        vec!["history", p, token],
        vec!["history", p, token, "--json"],
        vec!["roster", p],
        vec!["verify", p],
        vec!["verify", p, "--json"],
        vec!["model", "info", "--preset", "demo"],
        vec!["--help"],
        vec!["--version"],
    ];
    for args in commands {
        let (status, stderr) = into_closed_pipe(&args);
        assert!(
            !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
            "regseg {args:?} into a closed pipe: {status}; stderr:\n{stderr}"
        );
        assert!(
            ended_quietly(status),
            "regseg {args:?} into a closed pipe: {status}; stderr:\n{stderr}"
        );
        assert!(stderr.is_empty(), "regseg {args:?}: stderr:\n{stderr}");
    }
}

/// `regseg status P | head -1`: the reader takes one line and goes away while the command
/// may still be writing.
#[test]
fn status_into_head_gives_its_first_line_and_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let project = sample_project(dir.path());
    for extra in [&[][..], &["--stats"][..], &["--json"][..]] {
        let mut child = regseg(&[&["status", project.to_str().unwrap()][..], extra].concat())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        // The reader is dropped here, as `head -1` exits after its line.
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        if extra == ["--json"] {
            assert_eq!(first.trim(), "{", "status --json: {first:?}");
        } else {
            assert!(
                first.starts_with("Project sample"),
                "status {extra:?}: {first:?}"
            );
        }
        assert!(
            ended_quietly(out.status) && stderr.is_empty(),
            "status {extra:?}: {}; stderr:\n{stderr}",
            out.status
        );
    }
}
