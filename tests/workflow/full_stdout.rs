//! Output into a full disk (`> /dev/full`): no panic; exit code 2 and a message that says
//! whether the command's own write (the event of a submit) happened.

use std::path::Path;
use std::process::{Command, Output, Stdio};

use regseg_core::mask::Mask;
use regseg_core::mask_png;
use regseg_core::project::{Project, Role};
use regseg_core::sample::Split;

use crate::common::{ok, project_file, sample};

fn into_full_disk(home: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(args)
        .env("REGSEG_DEVICE", "cpu")
        .env("REGSEG_HOME", home)
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn a_full_stdout_is_exit_2_and_says_whether_the_event_was_written() {
    if !Path::new("/dev/full").exists() {
        eprintln!("no /dev/full here: skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let root = dir.path().join("p");
    let file = project_file("full", &[("ann", &[Role::Annotator])]);
    Project::create(&root, file, &[sample("s0".into(), Split::Val, 0, [8, 6])]).unwrap();
    let mask = dir.path().join("m.png");
    mask_png::write_png_file(&mask, &Mask::new(8, 6)).unwrap();
    let p = root.to_str().unwrap();
    for args in [
        &["status", p][..],
        &["status", p, "--json"],
        &["history", p, "s0"],
        &["verify", p],
    ] {
        let out = into_full_disk(&home, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            err.contains("could not be written to stdout"),
            "{args:?}: {err}"
        );
    }
    let out = into_full_disk(
        &home,
        &[
            "submit",
            p,
            "--user",
            "ann",
            "--sample",
            "s0",
            "--mask",
            mask.to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("ann#") && err.contains("submit was written and counts"),
        "{err}"
    );
    let status = Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(["status", p, "--json"])
        .env("REGSEG_HOME", &home)
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_str(&ok(&status)).unwrap();
    assert_eq!(j["by_state"]["in_review"], 1, "the submit counts: {j}");
}
