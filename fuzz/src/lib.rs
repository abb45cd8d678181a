//! The fuzz targets of regseg's parsers, one function each (`fuzz_targets/<name>.rs`
//! calls it). The pure core is compiled here from `../src/core/` (its own `crate::core`
//! paths resolve to this crate's `core`), and the model file's header from the tch-free
//! `../src/model/{config,vocab,model_header}.rs`: no egui, wgpu or libtorch is built with
//! coverage instrumentation.
//!
//! Each target feeds its input to the parser the way the program reads that data (a
//! file in a project folder where the parser takes a path), then checks what holds for
//! every input the parser accepts (a decoded mask encodes and decodes back to itself).
//! A panic, an abort, a hang or running out of memory is a finding.

// The core compiled here is used only in part.
#![allow(dead_code, unused_imports, clippy::all)]

#[path = "../../src/core/mod.rs"]
pub mod core;

/// The model's tch-free parts: the config, the vocabulary and the model file's header.
pub mod model;

/// The targets. The main crate's tests (`tests/dataset/fuzz_inputs.rs`) include this
/// file too, over `regseg::core`, and replay every seed and every kept finding
/// (`fuzz/regressions/<target>/`) through it under a plain `cargo test`.
mod targets;
pub use targets::*;
