//! `--allow-torchscript`: the one place the CLI turns the flag into a consent to load a
//! TorchScript module, and says what loading one means.

use std::path::Path;

use regseg_model::torchscript::{CodeConsent, RUNS_CODE, is_torchscript};

/// The help text of the flag, the same on every command that loads a model.
pub const FLAG_HELP: &str = "Load a TorchScript module you have not said yes to on this \
machine (a project's models/ included): loading one runs the code it contains, so only for \
a file you trust; the yes is remembered for that file's content";

/// The consent for loading `model` (the flag, and the yeses remembered in the data home),
/// saying on stderr when it is a TorchScript module; a native model file needs none.
pub fn for_model(model: &Path, allow: bool) -> anyhow::Result<CodeConsent> {
    if !is_torchscript(model) {
        return Ok(CodeConsent::REFUSED);
    }
    eprintln!("note: {} {RUNS_CODE}", model.display());
    Ok(CodeConsent::in_data_home(allow)?)
}
