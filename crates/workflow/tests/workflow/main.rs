//! The workflow engine through its library alone (no egui, no tch): every rule and
//! refusal, the fold against a model, killed and concurrent writers, and the load run.
//! What goes through the `regseg` binary is the main package's (`tests/workflow/`).

mod common;

mod child_writer;
mod concurrency;
mod crash;
mod load;
mod load_run;
mod property;
mod rules;
