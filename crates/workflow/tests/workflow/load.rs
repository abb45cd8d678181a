//! The load run, small (issue 17): 4 writer processes of distinct users append 500
//! signed events each through the real write path while a reader folds every 100 ms; no
//! acknowledged event is lost and every state the reader folds is the fold of a prefix
//! of each log (`load_run.rs` says exactly what is checked). The full run (16 writers,
//! 100,000 events) is `cargo bench --bench workflow_load`, its figures in docs/performance.md.
//!
//! The writers are this test binary run again (`load_writer` acts only when
//! `child_writer` names a project).

use std::path::Path;
use std::process::{Command, Stdio};

use crate::child_writer;
use crate::load_run;

const WRITERS: usize = 4;
const PER_WRITER: usize = 500;
const HOME_ENV: &str = "REGSEG_LOAD_HOME";

/// A writer: `load_run::writer_main` with the project, user and count (the seed) given.
#[test]
fn load_writer() {
    let Some((root, user, count)) = child_writer::args() else {
        return;
    };
    let home = std::env::var_os(HOME_ENV).expect("home");
    load_run::writer_main(&root, Path::new(&home), &user, count as usize);
}

#[test]
fn writers_and_a_reader_lose_nothing_and_never_see_a_torn_state() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spawn = |root: &Path, home: &Path, user: &str| {
        let mut cmd: Command = child_writer::command(
            "load::load_writer",
            root,
            user,
            PER_WRITER as u64,
            Stdio::inherit(),
        );
        cmd.env(HOME_ENV, home);
        cmd.spawn().expect("spawn writer")
    };
    let report = load_run::run(dir.path(), WRITERS, PER_WRITER, 5, &spawn);
    eprintln!("load (test profile): {report}");
    assert_eq!(report.events, WRITERS * PER_WRITER);
    assert_eq!(report.lost, 0);
    assert!(report.reader_folds >= 2, "{report}");
    assert!(report.states_checked >= 2, "{report}");
}
