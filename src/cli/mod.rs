//! One file per subcommand; each exposes an `Args` struct (clap) and `run`.

pub mod gui;
pub mod import;
pub mod status;
pub mod synth;
