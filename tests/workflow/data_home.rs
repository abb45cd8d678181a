//! The data home holds secret keys: with an empty or relative `REGSEG_HOME` or
//! `XDG_DATA_HOME`, or no `HOME`, every command that would use it refuses, says what to
//! set, and writes nothing into the folder it runs from.

use std::path::Path;
use std::process::{Command, Output};

use regseg::core::mask::Mask;
use regseg::core::mask_png;
use regseg::core::project::{Project, Role};
use regseg::core::sample::Split;

use crate::common::{project_file, sample};

/// `regseg args` from `cwd` with only `env` of the data-home variables set.
fn run_in(cwd: &Path, env: &[(&str, &str)], args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_regseg"));
    cmd.args(args)
        .current_dir(cwd)
        .env("REGSEG_DEVICE", "cpu")
        .env_remove("REGSEG_HOME")
        .env_remove("XDG_DATA_HOME")
        .env_remove("HOME");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

#[test]
fn no_usable_data_home_is_an_error_and_nothing_lands_in_the_current_folder() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("p");
    let file = project_file("home", &[("ann", &[Role::Annotator, Role::Maintainer])]);
    Project::create(&root, file, &[sample("s0".into(), Split::Val, 0, [8, 6])]).unwrap();
    let mask = dir.path().join("m.png");
    mask_png::write_png_file(&mask, &Mask::new(8, 6)).unwrap();
    let cwd = dir.path().join("cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    let p = root.to_str().unwrap();
    let submit = [
        "submit",
        p,
        "--user",
        "ann",
        "--sample",
        "s0",
        "--mask",
        mask.to_str().unwrap(),
    ];
    for env in [
        &[("REGSEG_HOME", ""), ("HOME", "/nonexistent-home")][..],
        &[("REGSEG_HOME", "rel")],
        &[("XDG_DATA_HOME", ""), ("HOME", "/nonexistent-home")],
        &[("XDG_DATA_HOME", "share")],
        &[],
    ] {
        for args in [&["status", p][..], &submit[..]] {
            let out = run_in(&cwd, env, args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{env:?} {args:?}: {err}");
            assert!(
                err.contains("set REGSEG_HOME") && err.contains("absolute"),
                "{env:?} {args:?}: {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
            let left: Vec<_> = std::fs::read_dir(&cwd).unwrap().collect();
            assert!(left.is_empty(), "{env:?} {args:?} wrote {left:?} into the current folder");
        }
    }
    assert!(
        !root.join("events/ann.jsonl").exists()
            || std::fs::read(root.join("events/ann.jsonl")).unwrap().is_empty(),
        "nothing was submitted"
    );
}
