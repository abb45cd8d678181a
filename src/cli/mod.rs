//! One file per subcommand; each exposes an `Args` struct (clap) and `run`.

// First: its macros are used by every file after it.
#[macro_use]
pub mod output;
pub mod assign;
pub mod clicks;
mod consent;
pub mod eval;
pub mod export;
pub mod gold;
pub mod gui;
pub mod history;
pub mod import;
pub mod key;
pub mod model;
pub mod plan;
mod plan_source;
pub mod preannotate;
pub mod predict;
pub mod reopen;
pub mod roster;
pub mod status;
pub mod submit;
pub mod synth;
pub mod train;
pub mod verify;
pub mod vote;
mod workflow_common;
