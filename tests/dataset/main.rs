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
