//! The full load run (issue 17): 16 writer processes of distinct users append 100,000
//! signed events in all through the real write path (6,250 each) while a reader folds
//! every 100 ms; no acknowledged event lost, no torn state (`crates/workflow/tests/workflow/load_run.rs`
//! says exactly what is checked), and the figures: events per second written, the
//! reader's folds, the final fold. `cargo bench --bench workflow_load`; smaller runs with
//! `REGSEG_LOAD_WRITERS` and `REGSEG_LOAD_EVENTS` (the test suite's pass, without
//! `--bench`, is a 2-writer, 100-event smoke run). The writers are this binary run again.

use std::path::Path;
use std::process::{Command, Stdio};

#[path = "../crates/workflow/tests/workflow/load_run.rs"]
mod load_run;

const WRITER_ENV: &str = "REGSEG_LOAD_WRITER";

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    if let Ok(spec) = std::env::var(WRITER_ENV) {
        // A writer: root, home, user and count, separated by U+001F.
        let parts: Vec<&str> = spec.split('\u{1f}').collect();
        let [root, home, user, count] = parts[..] else {
            panic!("{WRITER_ENV}: {spec:?}");
        };
        load_run::writer_main(
            Path::new(root),
            Path::new(home),
            user,
            count.parse().expect("count"),
        );
        return;
    }
    // `cargo bench` passes --bench; `cargo test --all-targets` runs this once without it,
    // where a smoke run (2 writers, 100 events) checks it still works in seconds.
    let full = std::env::args().any(|a| a == "--bench");
    let writers = env_or("REGSEG_LOAD_WRITERS", if full { 16 } else { 2 });
    let events = env_or("REGSEG_LOAD_EVENTS", if full { 100_000 } else { 100 });
    let per_writer = events / writers;
    let dir = tempfile::tempdir().expect("temp dir");
    let spawn = |root: &Path, home: &Path, user: &str| {
        let spec = format!(
            "{}\u{1f}{}\u{1f}{user}\u{1f}{per_writer}",
            root.display(),
            home.display()
        );
        Command::new(std::env::current_exe().expect("current exe"))
            .env(WRITER_ENV, spec)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn writer")
    };
    eprintln!("load: {writers} writers x {per_writer} events, a reader folding every 100 ms");
    let report = load_run::run(dir.path(), writers, per_writer, 50, &spawn);
    println!("workflow_load: {report}");
}
