//! regseg: build, review and evaluate Referring Navigable Region datasets.
//!
//! `core` is pure (no egui, no tch); `model` wraps tch; `app` is the egui views over core
//! state; `cli` holds one file per subcommand; `synth` renders synthetic driving scenes.

pub mod app;
pub mod cli;
pub mod core;
pub mod model;
pub mod synth;

/// mimalloc for every Rust allocation: opening a project allocates and frees a few
/// hundred thousand small strings, which glibc's allocator spent a quarter of the time on.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
