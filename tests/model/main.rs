//! The RNR model: model files, reference import (safetensors and torch.save files), prediction and TorchScript; training and
//! evaluation; the GloVe subset cache.

#[path = "../common/mod.rs"]
mod common;

mod glove_cache;
mod hostile_models;
mod model_files;
mod preannotate;
mod reference_torch;
mod torch_files;
mod train;
