//! What the model subcommands (`train`, `eval`, `clicks`) share: loading their samples.

use regseg_model::train::data::{DataSource, Dataset};

/// Loads the data source and reports what was left out.
pub fn load_data(source: &DataSource, quiet: bool) -> anyhow::Result<Dataset> {
    let data = Dataset::load(source)?;
    report_left_out(source, &data, quiet);
    Ok(data)
}

/// Says on stderr which samples of the source were left out (nothing when `quiet`).
pub fn report_left_out(source: &DataSource, data: &Dataset, quiet: bool) {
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
}
