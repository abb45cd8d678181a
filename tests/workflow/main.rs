//! The workflow through the `regseg` binary: the CLI as a scripted team uses it, signed
//! logs and hostile files, the data home, full disks and closed pipes, and diverged copies
//! merged. The library-only tests (every rule and refusal, the fold against a model,
//! killed and concurrent writers) are regseg-workflow's (`crates/workflow/tests/`).

#[path = "../common/mod.rs"]
mod common;

mod acknowledged;
mod assign;
mod bounds;
mod cli;
mod closed_pipe;
mod data_home;
mod disk_full;
mod full_stdout;
mod gold;
mod gold_blind;
mod hostile;
mod mask_votes;
mod sigcache;
mod signatures;
mod sync;
mod weak_keys;
