//! Writer processes for the crash and concurrency tests: this test binary run again with
//! `--exact <test>`, its project, user and seed passed through the environment, talking to
//! the parent over stdin and stdout.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const ROOT_ENV: &str = "REGSEG_WRITER_ROOT";
const USER_ENV: &str = "REGSEG_WRITER_USER";
const SEED_ENV: &str = "REGSEG_WRITER_SEED";

/// Starts test `test` (its full name) as a writer for `user` on the project at `root`.
pub fn spawn(test: &str, root: &Path, user: &str, seed: u64, stderr: Stdio) -> Child {
    command(test, root, user, seed, stderr)
        .spawn()
        .expect("spawn writer")
}

/// The command [`spawn`] runs, to add to before spawning.
pub fn command(test: &str, root: &Path, user: &str, seed: u64, stderr: Stdio) -> Command {
    let mut cmd = Command::new(std::env::current_exe().expect("current exe"));
    cmd.args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(ROOT_ENV, root)
        .env(USER_ENV, user)
        .env(SEED_ENV, seed.to_string())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(stderr);
    cmd
}

/// In a writer: (project, user, seed); `None` when the test runs as an ordinary test.
pub fn args() -> Option<(PathBuf, String, u64)> {
    let root = std::env::var_os(ROOT_ENV)?;
    let user = std::env::var(USER_ENV).expect("user");
    let seed = std::env::var(SEED_ENV)
        .expect("seed")
        .parse()
        .expect("seed");
    Some((PathBuf::from(root), user, seed))
}
