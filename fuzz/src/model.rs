//! The model's tch-free parts, from `../src/model/`: the config, the vocabulary and the
//! model file's header (their `super::` paths resolve here).

#[path = "../../src/model/config.rs"]
pub mod config;
#[path = "../../src/model/model_header.rs"]
pub mod model_header;
#[path = "../../src/model/vocab.rs"]
pub mod vocab;
