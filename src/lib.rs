//! regseg: build, review and evaluate Referring Navigable Region datasets.
//!
//! `core` is pure (no egui, no tch); `model` wraps tch; `app` is the egui views over core
//! state; `cli` holds one file per subcommand; `synth` renders synthetic driving scenes.

pub mod app;
pub mod cli;
pub mod core;
pub mod model;
pub mod synth;
