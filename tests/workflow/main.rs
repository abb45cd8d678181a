//! The workflow engine: every rule and refusal, the CLI as a scripted team uses it, the
//! fold against a model, killed and concurrent writers, and diverged copies merged.

#[path = "../common/mod.rs"]
mod common;

mod acknowledged;
mod assign;
mod bounds;
mod child_writer;
mod cli;
mod closed_pipe;
mod concurrency;
mod crash;
mod data_home;
mod disk_full;
mod full_stdout;
mod gold;
mod gold_blind;
mod hostile;
mod load;
mod load_run;
mod mask_votes;
mod property;
mod rules;
mod sigcache;
mod signatures;
mod sync;
mod weak_keys;
