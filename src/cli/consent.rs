//! `--allow-torchscript`: the one place the CLI turns the flag into a consent to load a
//! TorchScript module, and says what loading one means.

use std::path::Path;

use crate::model::torchscript::{CodeConsent, RUNS_CODE, is_torchscript};

/// The help text of the flag, the same on every command that loads a model.
pub const FLAG_HELP: &str = "Load a TorchScript module from outside the project's models/: \
loading one runs the code it contains, so only for a file you trust";

/// The consent for loading `model`, saying on stderr when it is a TorchScript module.
pub fn for_model(model: &Path, allow: bool, project: Option<&Path>) -> CodeConsent {
    if is_torchscript(model) {
        eprintln!("note: {} {RUNS_CODE}", model.display());
    }
    CodeConsent::from_flag(allow, project)
}
