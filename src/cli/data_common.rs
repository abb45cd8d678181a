//! What the model subcommands (`train`, `eval`, `clicks`) share: loading their samples.

use regseg_model::train::data::{DataSource, Dataset};

/// Loads the data source and reports what was left out.
pub fn load_data(source: &DataSource, quiet: bool) -> anyhow::Result<Dataset> {
    let data = Dataset::load(source)?;
    if !quiet && data.skipped > 0 {
        eprintln!(
            "regseg: {} sample(s) of {} left out:",
            data.skipped,
            source.describe()
        );
    }
    if !quiet {
        for n in &data.notes {
            eprintln!("  {n}");
        }
    }
    Ok(data)
}
