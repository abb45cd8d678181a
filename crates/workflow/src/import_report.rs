//! What an import did: counts, and every problem with the file and record it came from.

use std::collections::BTreeMap;
use std::fmt;

use serde::Serialize;

/// One problem, located as precisely as the input allows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Problem {
    pub file: String,
    /// The record: `"record 17 (command_token 1e02…)"`, `"val/12"`, ….
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<String>,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.record {
            Some(r) => write!(f, "{}: {}: {}", self.file, r, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

/// What importing the RNR masks (`rnr_masks::import_masks`) did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MaskImportReport {
    pub imported: usize,
    /// Samples from the RNR files for which no mask file was found.
    pub missing: usize,
    pub problems: Vec<Problem>,
}

/// One input file and what came of it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FileSummary {
    pub file: String,
    /// `talk2car_commands`, `rnr_trainval`, `rnr_test`, or `unreadable`.
    pub kind: String,
    pub records: usize,
    pub imported: usize,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ImportReport {
    pub files: Vec<FileSummary>,
    pub samples_total: usize,
    pub samples_per_split: BTreeMap<String, usize>,
    /// Records lacking a field (absent, null, or of the wrong type), by field name.
    pub fields_missing: BTreeMap<String, usize>,
    pub images_missing: usize,
    pub images_unreadable: usize,
    pub boxes_outside_image: usize,
    pub records_skipped: usize,
    /// Records skipped, with why.
    pub skipped: Vec<Problem>,
    /// Files that could not be used at all.
    pub file_errors: Vec<Problem>,
    /// Everything else worth knowing: fields of the wrong type, boxes clipped, images
    /// missing or unreadable, invalid UTF-8 replaced, records merged.
    pub warnings: Vec<Problem>,
    /// Suggested categories per split.
    pub categories: BTreeMap<String, BTreeMap<String, usize>>,
    /// How many samples each suggestion rule placed.
    pub rules: BTreeMap<String, usize>,
    /// The release's masks, when asked to import them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub masks: Option<MaskImportReport>,
}

impl ImportReport {
    pub fn skip(&mut self, file: &str, record: impl Into<String>, message: impl Into<String>) {
        self.records_skipped += 1;
        self.skipped
            .push(problem(file, Some(record.into()), message.into()));
    }
    pub fn warn(&mut self, file: &str, record: Option<String>, message: impl Into<String>) {
        self.warnings.push(problem(file, record, message.into()));
    }
    pub fn file_error(&mut self, file: &str, message: impl Into<String>) {
        self.file_errors.push(problem(file, None, message.into()));
    }
    pub fn missing(&mut self, field: &str) {
        *self.fields_missing.entry(field.to_string()).or_default() += 1;
    }

    /// The human-readable summary printed at the end of `regseg import`.
    pub fn to_text(&self, max_listed: usize) -> String {
        let mut s = String::new();
        let mut line = |t: String| {
            s.push_str(&t);
            s.push('\n');
        };
        line(format!("Imported {} samples.", self.samples_total));
        for f in &self.files {
            line(format!(
                "  {} ({}): {} records, {} imported",
                f.file, f.kind, f.records, f.imported
            ));
        }
        line("Samples per split:".into());
        for (split, n) in &self.samples_per_split {
            line(format!("  {split:<12} {n:>6}"));
        }
        line("Suggested categories per split:".into());
        for (split, cats) in &self.categories {
            let parts: Vec<String> = cats.iter().map(|(c, n)| format!("{c} {n}")).collect();
            line(format!("  {split:<12} {}", parts.join(", ")));
        }
        if self.fields_missing.is_empty() {
            line("Fields missing: none".into());
        } else {
            line("Fields missing (records lacking the field):".into());
            for (field, n) in &self.fields_missing {
                line(format!("  {field:<14} {n:>6}"));
            }
        }
        line(format!(
            "Images missing: {}; unreadable: {}; boxes outside the image: {}",
            self.images_missing, self.images_unreadable, self.boxes_outside_image
        ));
        line(format!("Records skipped: {}", self.records_skipped));
        if let Some(m) = &self.masks {
            s.push_str(&format!(
                "Masks imported: {}; not found: {}\n",
                m.imported, m.missing
            ));
            for p in m.problems.iter().take(max_listed) {
                s.push_str(&format!("  {p}\n"));
            }
        }
        let mut list = |title: &str, items: &[Problem]| {
            if items.is_empty() {
                return;
            }
            s.push_str(&format!("{title} ({}):\n", items.len()));
            for p in items.iter().take(max_listed) {
                s.push_str(&format!("  {p}\n"));
            }
            if items.len() > max_listed {
                s.push_str(&format!(
                    "  … and {} more (see --json)\n",
                    items.len() - max_listed
                ));
            }
        };
        list("Files not imported", &self.file_errors);
        list("Skipped records", &self.skipped);
        list("Warnings", &self.warnings);
        s
    }
}

fn problem(file: &str, record: Option<String>, message: String) -> Problem {
    Problem {
        file: file.to_string(),
        record,
        message,
    }
}
