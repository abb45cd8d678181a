//! Text and the model file's formats, with no tch: the tokeniser (`text`), GloVe word
//! vectors (`glove`), the model's config (`config`), its vocabulary (`vocab`), the model
//! file's header (`model_header`), PyTorch's own files (`torch_file`) and the training
//! schedule (`train_schedule`). The fuzzers build this crate; `regseg-model` re-exports `config`, `vocab` and `model_header`.

pub mod config;
pub mod glove;
pub mod model_header;
pub mod text;
pub mod torch_file;
pub mod train_schedule;
pub mod vocab;
