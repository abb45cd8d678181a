//! The fuzz targets of regseg's parsers, one function each (`fuzz_targets/<name>.rs`
//! calls it), over the crates that hold them (regseg-core, regseg-workflow, regseg-text):
//! no egui, wgpu or libtorch is built with coverage instrumentation.
//!
//! Each target feeds its input to the parser the way the program reads that data (a
//! file in a project folder where the parser takes a path), then checks what holds for
//! every input the parser accepts (a decoded mask encodes and decodes back to itself).
//! A panic, an abort, a hang or running out of memory is a finding.

/// The targets. The main package's tests (`tests/dataset/fuzz_inputs.rs`) include this
/// file too, and replay every seed and every kept finding
/// (`fuzz/regressions/<target>/`) through it under a plain `cargo test`.
mod targets;
pub use targets::*;
