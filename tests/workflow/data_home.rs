//! The data home holds secret keys: with an empty or relative `REGSEG_HOME` or
//! `XDG_DATA_HOME`, or no `HOME`, every command that would use it refuses, says what to
//! set, and writes nothing into the folder it runs from. A broken file beside a user's key
//! does not hide the key; a user without the secret of their registered key is refused
//! before anything is stored.

use std::path::Path;
use std::process::{Command, Output};

use regseg_core::mask::Mask;
use regseg_core::mask_png;
use regseg_core::project::{Project, Role};
use regseg_core::sample::Split;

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
            assert!(
                left.is_empty(),
                "{env:?} {args:?} wrote {left:?} into the current folder"
            );
        }
    }
    assert!(
        !root.join("events/ann.jsonl").exists()
            || std::fs::read(root.join("events/ann.jsonl"))
                .unwrap()
                .is_empty(),
        "nothing was submitted"
    );
}

fn submit_in(home: &Path, root: &Path, mask: &Path) -> Output {
    crate::common::regseg_in(
        home,
        &[
            "submit",
            root.to_str().unwrap(),
            "--user",
            "ann",
            "--sample",
            "s0",
            "--mask",
            mask.to_str().unwrap(),
        ],
    )
}

fn masks_in(root: &Path) -> usize {
    std::fs::read_dir(root.join("masks"))
        .map(|rd| rd.count())
        .unwrap_or(0)
}

#[test]
fn a_bad_key_file_does_not_hide_a_key_and_a_foreign_one_stores_no_mask() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("p");
    let file = project_file("keys", &[("ann", &[Role::Annotator])]);
    let samples = [
        sample("s0".into(), Split::Val, 0, [8, 6]),
        sample("s1".into(), Split::Val, 1, [8, 6]),
    ];
    Project::create(&root, file, &samples).unwrap();
    let mask = |name: &str, n: u32| {
        let mut m = Mask::new(8, 6);
        for x in 0..n {
            m.set(x, 0, true);
        }
        let path = dir.path().join(name);
        mask_png::write_png_file(&path, &m).unwrap();
        path
    };
    let home = dir.path().join("home");
    crate::common::ok(&submit_in(&home, &root, &mask("m1.png", 1)));
    // A stray file sorted before the real key, in ann's key folder.
    let junk = home.join("keys/ann/0000.key");
    std::fs::write(&junk, "not a key").unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&junk, std::fs::Permissions::from_mode(0o600)).unwrap();
    }
    // It does not hide ann's key: the next submit is signed with it.
    crate::common::ok(&crate::common::regseg_in(
        &home,
        &[
            "submit",
            root.to_str().unwrap(),
            "--user",
            "ann",
            "--sample",
            "s1",
            "--mask",
            mask("m2.png", 2).to_str().unwrap(),
        ],
    ));
    // Another machine (data home) without ann's secret: refused, and no mask is stored.
    let before = masks_in(&root);
    let other = dir.path().join("other-home");
    let out = submit_in(&other, &root, &mask("m3.png", 3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("does not have its secret"), "{err}");
    assert_eq!(masks_in(&root), before, "an unused mask was stored: {err}");
}
