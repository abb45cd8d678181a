//! The data a project holds and hands out: mask codecs and their interop with
//! pycocotools, the Talk2Car import, the synthetic scenes, the embedded sample project and
//! the export formats.

#[path = "../common/mod.rs"]
mod common;

mod codec_props;
mod export;
mod fuzz_inputs;
mod import_talk2car;
mod plan;
mod rle_interop;
mod sample_project;
mod synth;
mod tokenizer_spacy;
mod unchecked_numbers;

// The fuzz targets (`fuzz/src/targets.rs`, included by `fuzz_inputs`) name the core and
// the model's header as `crate::core` and `crate::model`, as the fuzz crate has them.
mod core {
    pub use regseg::core::*;
}
mod model {
    pub use regseg::model::*;
}
