//! The thin layer over tch (libtorch). Core code never sees tch types.
//!
//! The RNR model (the paper's TBM and its baseline), one concept a file: `config`
//! (presets), `layers` (conv/BN/linear/norm with PyTorch's names), `backbone`,
//! `level_convs`, `text_encoder`, `posenc`, `tbm`, `baseline`, `head`, `net` (the whole
//! forward, the loss, parameter counts); `vocab` (tokeniser, word vectors),
//! `preprocess`, `model_file` (one file: weights + config + vocabulary + provenance),
//! `import_reference` (over `reference_files`: the authors' files, `torch.save`'s
//! included), `predict`, `torchscript`, `trained_on` (what an
//! older file learned from, when known); training and evaluation: `train` (the
//! loop, checkpoints, resume; in it `train::data`: samples with ground truth and the batch
//! loader thread, `train::optim`: AdamW with its state in the open, `train::run`: the run
//! folder, `train::seeds`: the seeded streams), `eval` (the paper's metrics), `compare` (the models a project can use, side by side); and what the
//! commands do: `train::command`, `eval_command`, `plan_command` (over `plan_source`).

// The tch-free parts, from regseg-text (the fuzzers build them without libtorch).
pub use regseg_text::{config, model_header, vocab};

pub mod backbone;
pub mod baseline;
pub mod compare;
pub mod data;
pub mod device;
pub mod eval;
pub mod eval_command;
pub mod eval_language;
pub mod feature_cache;
pub mod features;
pub mod head;
pub mod import_reference;
pub mod layers;
pub mod level_convs;
pub mod model_file;
pub mod net;
pub mod noc_study;
pub mod plan_command;
pub mod plan_source;
pub mod plan_study;
pub mod posenc;
pub mod preannotate;
pub mod predict;
pub mod preprocess;
pub mod reference_files;
pub mod segmenter;
pub mod tbm;
pub mod text_encoder;
pub mod torchscript;
pub mod train;
pub mod trained_on;
