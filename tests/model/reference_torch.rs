//! Finding a Python that runs the plain-PyTorch reference (`benches/rnr_reference_forward.py`)
//! for the cross-check in `model_files.rs`.
//!
//! By default: the project's `.venv` (numpy and torch's pure-Python dependencies, from
//! `./dev setup`) with the torch package of the wheel `./dev` installed for libtorch on
//! `PYTHONPATH` (the folder above `$LIBTORCH`). The CPU set-up has that wheel without its
//! NVIDIA libraries, so when `import torch` fails the stand-ins of
//! `benches/torch_stub_libs.py` are built (gcc) and put on `LD_LIBRARY_PATH`; no CUDA call
//! is ever made. `REGSEG_REFERENCE_PYTHON` names another Python, used as it is (with the
//! caller's environment).
//!
//! A cross-check that cannot run says so on the test's stderr (not captured, so it shows
//! beside `ok`), and fails instead when `CI` is set: CI must run it.

use std::ffi::OsString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A Python and the environment it needs to import torch.
pub struct Reference {
    pub python: PathBuf,
    env: Vec<(&'static str, OsString)>,
}

impl Reference {
    pub fn command(&self) -> Command {
        let mut c = Command::new(&self.python);
        c.envs(self.env.iter().map(|(k, v)| (*k, v)));
        c
    }

    /// `import numpy, torch` and a tensor op: the error's last lines if it fails.
    fn probe(&self) -> Result<(), String> {
        let out = self
            .command()
            .args(["-c", "import numpy, torch; torch.ones(2).sum()"])
            .output()
            .map_err(|e| format!("cannot run {}: {e}", self.python.display()))?;
        if out.status.success() {
            return Ok(());
        }
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(2).collect();
        Err(format!(
            "`{} -c 'import numpy, torch'` failed: {}",
            self.python.display(),
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        ))
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The libtorch folder (`.../torch`) the build linked: `$LIBTORCH` (set by
/// `.cargo/config.toml` or `./dev`), else the CPU set-up's place.
fn libtorch_dir() -> PathBuf {
    let dir = std::env::var_os("LIBTORCH")
        .map(PathBuf::from)
        .or_else(|| option_env!("LIBTORCH").map(PathBuf::from))
        .unwrap_or_else(|| root().join("third_party/libtorch-cpu/torch"));
    if dir.is_absolute() {
        dir
    } else {
        root().join(dir)
    }
}

fn join_paths(first: &[PathBuf], var: &str) -> OsString {
    let mut all: Vec<PathBuf> = first.to_vec();
    if let Some(old) = std::env::var_os(var) {
        all.extend(std::env::split_paths(&old));
    }
    std::env::join_paths(all).unwrap_or_default()
}

/// A Python that imports torch, or why there is none. `scratch` holds the stand-in
/// libraries when they are needed.
pub fn find(scratch: &Path) -> Result<Reference, String> {
    if let Some(python) = std::env::var_os("REGSEG_REFERENCE_PYTHON") {
        let r = Reference {
            python: python.into(),
            env: vec![],
        };
        return r.probe().map(|()| r);
    }
    let python = root().join(".venv/bin/python");
    if !python.exists() {
        return Err(format!(
            "{} does not exist (`./dev setup` makes it), and REGSEG_REFERENCE_PYTHON is not set",
            python.display()
        ));
    }
    let torch = libtorch_dir();
    let site = torch.parent().unwrap_or(&torch).to_path_buf();
    if !torch.join("__init__.py").is_file() {
        return Err(format!(
            "no torch Python package at {} (the wheel `./dev setup` installs)",
            torch.display()
        ));
    }
    let pythonpath = join_paths(std::slice::from_ref(&site), "PYTHONPATH");
    let plain = Reference {
        python: python.clone(),
        env: vec![("PYTHONPATH", pythonpath.clone())],
    };
    let first = match plain.probe() {
        Ok(()) => return Ok(plain),
        Err(e) => e,
    };
    // The CPU set-up: the wheel without its NVIDIA libraries. Build the stand-ins.
    let stubs = scratch.join("torch-stub-libs");
    let out = Command::new(&python)
        .arg(root().join("benches/torch_stub_libs.py"))
        .arg(&stubs)
        .arg(&site)
        .output()
        .map_err(|e| format!("{first}; and running benches/torch_stub_libs.py: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{first}; and benches/torch_stub_libs.py failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let mut libs = vec![stubs];
    libs.extend(
        std::fs::read_dir(site.join("nvidia"))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path().join("lib"))
            .filter(|p| p.is_dir()),
    );
    let with_stubs = Reference {
        python,
        env: vec![
            ("PYTHONPATH", pythonpath),
            ("LD_LIBRARY_PATH", join_paths(&libs, "LD_LIBRARY_PATH")),
        ],
    };
    with_stubs
        .probe()
        .map(|()| with_stubs)
        .map_err(|e| format!("{first}; with the stand-in NVIDIA libraries: {e}"))
}

/// Whether this run is CI's (`CI` set to anything but empty, `0` or `false`).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v != "false")
}

/// Says that `test` did not run its cross-check and why, where a person sees it even when
/// the test passes; in CI, fails the test instead.
pub fn skipped(test: &str, why: &str) {
    let msg = format!("{test}: SKIPPED the PyTorch cross-check: {why}");
    assert!(!in_ci(), "{msg} (CI is set: the cross-check must run)");
    // Straight to the process's stderr: the harness captures `eprintln!` of passing tests.
    let _ = writeln!(std::io::stderr(), "\n{msg}");
}
