//! One file per subcommand; each exposes an `Args` struct (clap) and `run`.

// First: its macros are used by every file after it.
#[macro_use]
pub mod output;
pub mod assign;
pub mod clicks;
mod consent;
mod data_common;
pub mod eval;
pub mod export;
pub mod gold;
pub mod gui;
pub mod history;
pub mod import;
pub mod key;
pub mod model;
pub mod model_compare;
pub mod plan;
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

/// How a command ends when it does not succeed, besides an error: `main` turns these into
/// exit codes as ripgrep does (0 ok, 1 found, 2 an error), and 130 for an interrupted run.
#[derive(Debug, thiserror::Error)]
pub enum Ending {
    /// The command found what it checks for: breaks (`verify`), an export that does not
    /// match its manifest (`export --verify`). Exit code 1.
    #[error("{0}")]
    Found(String),
    /// Training stopped by SIGINT once its checkpoint was written (the command said so):
    /// exit code 130, the conventional status of a process stopped by SIGINT.
    #[error("interrupted")]
    Interrupted,
}
