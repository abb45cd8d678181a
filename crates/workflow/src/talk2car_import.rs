//! Reading Talk2Car command files and the RNR (Talk2Car-RegSeg) release files into samples.
//!
//! Import goes on wherever it can: a bad file is reported and the others still import; a
//! bad record is skipped with its reason; a bad optional field is dropped and counted as
//! missing. Nothing in user data makes this panic.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::{Map, Value};

use super::import_report::{FileSummary, ImportReport};
use regseg_core::category;
use regseg_core::sample::{Box2d, Box3d, NuscenesIds, Proposal, Sample, Split};

/// Where images live: the main folder, and optionally a separate one for Test-RegSeg,
/// whose `img_test_*` names are different pictures from Talk2Car's official test images.
#[derive(Clone, Debug)]
pub struct ImageFolders {
    pub main: PathBuf,
    pub regseg_test: Option<PathBuf>,
}

impl ImageFolders {
    fn folder_of(&self, sample: &Sample) -> &Path {
        match (sample.image_root(), &self.regseg_test) {
            ("regseg_test", Some(dir)) => dir,
            _ => &self.main,
        }
    }

    /// Copies every sample's image that exists into the project's own image folders
    /// (`regseg import --copy-images`); missing ones were reported by the import.
    pub fn copy_into(&self, project: &regseg_core::project::Project) -> anyhow::Result<()> {
        use anyhow::Context;
        for sample in project.samples() {
            // Only regular files inside the image folder (the import reported the rest).
            let Ok(from) =
                regseg_core::confine::regular_file_in(self.folder_of(sample), &sample.image)
            else {
                continue;
            };
            let to = project.image_path(sample);
            if let Some(dir) = to.parent() {
                fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            }
            fs::copy(&from, &to)
                .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
        }
        Ok(())
    }
}

/// The samples read from all files, merged by command token, and the report.
#[derive(Debug)]
pub struct ImportOutcome {
    pub samples: Vec<Sample>,
    pub report: ImportReport,
}

/// Which source a record came from: records of different kinds with one token merge
/// (the RNR files repeat Talk2Car's train and val commands); the same kind twice is a
/// duplicate.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Source {
    Talk2Car,
    Rnr,
}

struct Collector {
    samples: Vec<Sample>,
    index: HashMap<String, (usize, Vec<Source>)>,
    report: ImportReport,
}

impl Collector {
    /// Adds a sample or merges it into an earlier one with the same token.
    /// Returns whether the record was used.
    fn add(&mut self, mut sample: Sample, source: Source, file: &str, record: &str) -> bool {
        // The token becomes file names (drafts, PNG exports): it must be in the grammar.
        if let Err(e) = regseg_core::names::check_token(&sample.token) {
            self.report.skip(file, record, e.to_string());
            return false;
        }
        if let Some(b) = sample.box2d {
            let finite = [b.x, b.y, b.w, b.h].iter().all(|v| v.is_finite());
            if !finite || b.w <= 0.0 || b.h <= 0.0 {
                self.report.warn(
                    file,
                    Some(record.to_string()),
                    format!(
                        "box [{}, {}, {}, {}] has no area (a width and height above 0 are needed); dropped",
                        b.x, b.y, b.w, b.h
                    ),
                );
                sample.box2d = None;
            }
        }
        match self.index.get_mut(&sample.token) {
            None => {
                self.index
                    .insert(sample.token.clone(), (self.samples.len(), vec![source]));
                self.samples.push(sample);
                true
            }
            Some((_, sources)) if sources.contains(&source) => {
                self.report.skip(
                    file,
                    record,
                    format!(
                        "duplicate command token {} (an earlier record has it; kept that one)",
                        sample.token
                    ),
                );
                false
            }
            Some((i, sources)) => {
                sources.push(source);
                merge_into(&mut self.samples[*i], sample);
                true
            }
        }
    }
}

/// Fills what the first record lacked from the second.
fn merge_into(first: &mut Sample, other: Sample) {
    first.box2d = first.box2d.or(other.box2d);
    first.box3d = first.box3d.take().or(other.box3d);
    first.object_class = first.object_class.take().or(other.object_class);
    first.rnr_index = first.rnr_index.or(other.rnr_index);
    if first.proposals.is_empty() {
        first.proposals = other.proposals;
    }
    let ids = &mut first.nuscenes;
    ids.scene_token = ids.scene_token.take().or(other.nuscenes.scene_token);
    ids.sample_token = ids.sample_token.take().or(other.nuscenes.sample_token);
    ids.box_token = ids.box_token.take().or(other.nuscenes.box_token);
}

/// Reads every file, checks images and boxes, and suggests categories.
pub fn import_files(files: &[PathBuf], images: &ImageFolders) -> ImportOutcome {
    let mut c = Collector {
        samples: Vec::new(),
        index: HashMap::new(),
        report: ImportReport::default(),
    };
    for path in files {
        read_file(&mut c, path);
    }
    if !images.main.is_dir() {
        let main = images.main.display().to_string();
        c.report.file_error(
            &main,
            "image folder does not exist; samples are imported without images",
        );
    }
    check_images(&mut c, images);
    let Collector {
        samples,
        mut report,
        ..
    } = c;
    report.samples_total = samples.len();
    for s in &samples {
        *report
            .samples_per_split
            .entry(s.split.to_string())
            .or_default() += 1;
        *report
            .categories
            .entry(s.split.to_string())
            .or_default()
            .entry(s.suggested_category.id().to_string())
            .or_default() += 1;
        *report
            .rules
            .entry(category::suggest(&s.command).rule.to_string())
            .or_default() += 1;
    }
    ImportOutcome { samples, report }
}

fn read_file(c: &mut Collector, path: &Path) {
    let name = path.display().to_string();
    let mut summary = FileSummary {
        file: name.clone(),
        kind: "unreadable".into(),
        ..Default::default()
    };
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            c.report.file_error(&name, format!("cannot read: {e}"));
            c.report.files.push(summary);
            return;
        }
    };
    let text = decode_utf8(&bytes, &name, &mut c.report);
    let root: Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => {
            let hint = if e.is_eof() {
                " (the file looks truncated)"
            } else {
                ""
            };
            c.report
                .file_error(&name, format!("not valid JSON{hint}: {e}"));
            c.report.files.push(summary);
            return;
        }
    };
    let (kind, records, imported) = match &root {
        Value::Object(obj) if obj.get("commands").is_some() => {
            let (r, i) = read_talk2car(c, obj, path, &name);
            ("talk2car_commands", r, i)
        }
        Value::Object(obj) if obj.get("test").is_some_and(Value::is_object) => {
            let (r, i) = read_rnr(c, obj, &name, true);
            ("rnr_test", r, i)
        }
        Value::Object(obj)
            if ["train", "val"]
                .iter()
                .any(|k| obj.get(*k).is_some_and(Value::is_object)) =>
        {
            let (r, i) = read_rnr(c, obj, &name, false);
            ("rnr_trainval", r, i)
        }
        other => {
            let keys = match other {
                Value::Object(o) => format!("keys {:?}", o.keys().take(5).collect::<Vec<_>>()),
                v => format!("a JSON {}", json_type(v)),
            };
            c.report.file_error(
                &name,
                format!(
                    "not a Talk2Car command file (an object with \"commands\") nor an RNR file \
                     (an object with \"train\"/\"val\" or \"test\"): found {keys}"
                ),
            );
            c.report.files.push(summary);
            return;
        }
    };
    summary.kind = kind.into();
    summary.records = records;
    summary.imported = imported;
    c.report.files.push(summary);
}

/// Decodes UTF-8, replacing invalid bytes and saying where they were.
fn decode_utf8(bytes: &[u8], name: &str, report: &mut ImportReport) -> String {
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => {
            let mut offsets = Vec::new();
            let mut rest = bytes;
            let mut base = 0usize;
            while let Err(e) = std::str::from_utf8(rest) {
                let at = base + e.valid_up_to();
                offsets.push(at);
                let skip =
                    e.valid_up_to() + e.error_len().unwrap_or(rest.len() - e.valid_up_to()).max(1);
                base += skip;
                rest = &rest[skip.min(rest.len())..];
                if rest.is_empty() {
                    break;
                }
            }
            let places: Vec<String> = offsets
                .iter()
                .take(5)
                .map(|&at| {
                    let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
                    format!("line {line} (byte {at})")
                })
                .collect();
            report.warn(
                name,
                None,
                format!(
                    "{} invalid UTF-8 sequence(s), replaced with U+FFFD, at {}{}",
                    offsets.len(),
                    places.join(", "),
                    if offsets.len() > 5 { ", …" } else { "" }
                ),
            );
            String::from_utf8_lossy(bytes).into_owned()
        }
    }
}

fn json_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

/// Field access that reports wrong types and counts missing fields.
struct Fields<'a> {
    obj: &'a Map<String, Value>,
    file: &'a str,
    record: &'a str,
}

impl Fields<'_> {
    /// A string field; `None` (counted, and reported when of the wrong type) otherwise.
    fn string(&self, report: &mut ImportReport, key: &str) -> Option<String> {
        match self.obj.get(key) {
            Some(Value::String(s)) => Some(s.clone()),
            None | Some(Value::Null) => {
                report.missing(key);
                None
            }
            Some(v) => {
                report.missing(key);
                report.warn(
                    self.file,
                    Some(self.record.to_string()),
                    format!(
                        "field {key:?} should be a string, found a {}; ignored",
                        json_type(v)
                    ),
                );
                None
            }
        }
    }

    /// The two fields every record needs: a non-empty command and an image name. Skips
    /// the record (with the reason) when either is missing.
    fn command_and_image(
        &self,
        report: &mut ImportReport,
        image_key: &str,
    ) -> Option<(String, String)> {
        let reason = match (
            self.string(report, "command"),
            self.string(report, image_key),
        ) {
            (None, _) => "no command text".to_string(),
            (Some(c), _) if c.trim().is_empty() => "empty command".to_string(),
            (_, None) => format!("no image name ({image_key})"),
            (_, Some(i)) if i.trim().is_empty() => format!("no image name ({image_key})"),
            // The image is looked up under the image folder: it must stay inside it.
            (_, Some(i)) if regseg_core::confine::check_relative(&i).is_err() => format!(
                "image name {i:?} ({image_key}) is not a path inside the image folder: {}",
                regseg_core::confine::check_relative(&i).unwrap_err()
            ),
            (Some(c), Some(i)) => return Some((c, i)),
        };
        report.skip(self.file, self.record, reason);
        None
    }

    /// A fixed-length list of numbers (numbers written as strings are accepted, as in
    /// Talk2Car's quaternions).
    fn numbers<const N: usize>(&self, report: &mut ImportReport, key: &str) -> Option<[f64; N]> {
        let wrong = |report: &mut ImportReport, found: String| {
            report.missing(key);
            report.warn(
                self.file,
                Some(self.record.to_string()),
                format!("field {key:?} should be a list of {N} numbers, found {found}; ignored"),
            );
            None
        };
        match self.obj.get(key) {
            None | Some(Value::Null) => {
                report.missing(key);
                None
            }
            Some(Value::Array(items)) if items.len() == N => {
                let mut out = [0.0; N];
                for (slot, item) in out.iter_mut().zip(items) {
                    let n = match item {
                        Value::Number(n) => n.as_f64(),
                        Value::String(s) => s.trim().parse::<f64>().ok(),
                        _ => None,
                    };
                    match n {
                        Some(n) if n.is_finite() => *slot = n,
                        _ => return wrong(report, format!("the element {item}")),
                    }
                }
                Some(out)
            }
            Some(Value::Array(items)) => wrong(report, format!("{} elements", items.len())),
            Some(v) => wrong(report, format!("a {}", json_type(v))),
        }
    }
}

fn split_from_file_name(path: &Path) -> Option<Split> {
    let stem = path.file_name()?.to_str()?;
    ["train", "val", "test"]
        .into_iter()
        .find(|s| stem.starts_with(&format!("{s}_commands")))
        .and_then(Split::parse)
}

fn split_from_image_name(img: &str) -> Option<Split> {
    let rest = img.strip_prefix("img_")?;
    let split = rest.split('_').next()?;
    Split::parse(split).filter(|s| *s != Split::RegsegTest)
}

fn short(token: &str) -> String {
    token.chars().take(8).collect()
}

/// An official Talk2Car `{split}_commands.json`. Returns (records, imported).
fn read_talk2car(
    c: &mut Collector,
    obj: &Map<String, Value>,
    path: &Path,
    name: &str,
) -> (usize, usize) {
    let Some(Value::Array(commands)) = obj.get("commands") else {
        c.report
            .file_error(name, "\"commands\" should be a list of command records");
        return (0, 0);
    };
    let file_split = split_from_file_name(path);
    let mut imported = 0;
    for (i, record) in commands.iter().enumerate() {
        let Value::Object(rec) = record else {
            c.report.skip(
                name,
                format!("record {i}"),
                format!("is a {}, not an object", json_type(record)),
            );
            continue;
        };
        let token_hint = rec
            .get("command_token")
            .and_then(Value::as_str)
            .map(|t| format!("record {i} (command_token {}…)", short(t)))
            .unwrap_or_else(|| format!("record {i}"));
        let f = Fields {
            obj: rec,
            file: name,
            record: &token_hint,
        };
        let Some(token) = f
            .string(&mut c.report, "command_token")
            .filter(|t| !t.trim().is_empty())
        else {
            c.report
                .skip(name, token_hint, "no command_token (the sample's identity)");
            continue;
        };
        let Some((command, image)) = f.command_and_image(&mut c.report, "t2c_img") else {
            continue;
        };
        let Some(split) = file_split.or_else(|| split_from_image_name(&image)) else {
            c.report.skip(
                name,
                token_hint,
                format!("cannot tell the split: neither the file name ({{split}}_commands.json) nor the image name {image:?} says"),
            );
            continue;
        };
        let box2d = f
            .numbers::<4>(&mut c.report, "2d_box")
            .map(|[x, y, w, h]| Box2d { x, y, w, h });
        let translation = f.numbers::<3>(&mut c.report, "translation");
        let size = f.numbers::<3>(&mut c.report, "size");
        let rotation = f.numbers::<4>(&mut c.report, "rotation");
        let box3d = match (translation, size, rotation) {
            (Some(translation), Some(size), Some(rotation)) => Some(Box3d {
                translation,
                size,
                rotation,
            }),
            _ => None,
        };
        let sample = Sample {
            suggested_category: category::suggest(&command).category,
            token,
            split,
            image,
            image_root: None,
            image_size: None,
            command,
            box2d,
            box3d,
            object_class: f.string(&mut c.report, "obj_name"),
            nuscenes: NuscenesIds {
                scene_token: f.string(&mut c.report, "scene_token"),
                sample_token: f.string(&mut c.report, "sample_token"),
                box_token: f.string(&mut c.report, "box_token"),
            },
            rnr_index: None,
            proposals: Vec::new(),
        };
        if c.add(sample, Source::Talk2Car, name, &token_hint) {
            imported += 1;
        }
    }
    (commands.len(), imported)
}

/// The RNR release's `talk2car_w_rpn_no_duplicates.json` (train, val) or
/// `talk2car_test.json` (Test-RegSeg). Returns (records, imported).
fn read_rnr(
    c: &mut Collector,
    obj: &Map<String, Value>,
    name: &str,
    test_file: bool,
) -> (usize, usize) {
    let mut records = 0;
    let mut imported = 0;
    for (split_key, split_value) in obj {
        let split = match (test_file, split_key.as_str()) {
            (true, "test") => Split::RegsegTest,
            (false, "train") => Split::Train,
            (false, "val") => Split::Val,
            _ => {
                c.report
                    .warn(name, None, format!("unknown split {split_key:?} ignored"));
                continue;
            }
        };
        let Value::Object(entries) = split_value else {
            c.report.file_error(
                name,
                format!("split {split_key:?} should be an object of records"),
            );
            continue;
        };
        // Indices are strings; import in numeric order so re-imports are stable.
        let mut ordered: Vec<(Option<u32>, &String, &Value)> = entries
            .iter()
            .map(|(k, v)| (k.parse::<u32>().ok(), k, v))
            .collect();
        ordered.sort_by_key(|(n, k, _)| (n.is_none(), *n, (*k).clone()));
        for (idx, key, record) in ordered {
            records += 1;
            let label = format!("{split_key}/{key}");
            let Some(idx) = idx else {
                c.report
                    .skip(name, label, "index is not a non-negative integer");
                continue;
            };
            let Value::Object(rec) = record else {
                c.report.skip(
                    name,
                    label,
                    format!("is a {}, not an object", json_type(record)),
                );
                continue;
            };
            let f = Fields {
                obj: rec,
                file: name,
                record: &label,
            };
            let Some((command, image)) = f.command_and_image(&mut c.report, "img") else {
                continue;
            };
            // Test-RegSeg records carry no token: derive a stable one from the index.
            let token = if test_file {
                match rec.get("command_token").and_then(Value::as_str) {
                    Some(t) if !t.trim().is_empty() => t.to_string(),
                    _ => format!("regseg_test_{idx}"),
                }
            } else {
                match f
                    .string(&mut c.report, "command_token")
                    .filter(|t| !t.trim().is_empty())
                {
                    Some(t) => t,
                    None => {
                        c.report
                            .skip(name, label, "no command_token (the sample's identity)");
                        continue;
                    }
                }
            };
            // The release's Test-RegSeg records have no box; an export of ours may add one.
            let box2d = if test_file && !rec.contains_key("referred_object") {
                None
            } else {
                f.numbers::<4>(&mut c.report, "referred_object")
                    .map(|[x, y, w, h]| Box2d { x, y, w, h })
            };
            let proposals = read_proposals(c, rec, name, &label);
            let sample = Sample {
                suggested_category: category::suggest(&command).category,
                token,
                split,
                image,
                image_root: test_file.then(|| "regseg_test".to_string()),
                image_size: None,
                command,
                box2d,
                box3d: None,
                object_class: None,
                nuscenes: NuscenesIds::default(),
                rnr_index: Some(idx),
                proposals,
            };
            if c.add(sample, Source::Rnr, name, &label) {
                imported += 1;
            }
        }
    }
    (records, imported)
}

fn read_proposals(
    c: &mut Collector,
    rec: &Map<String, Value>,
    name: &str,
    label: &str,
) -> Vec<Proposal> {
    let Some(Value::Array(items)) = rec.get("centernet") else {
        return Vec::new();
    };
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let bbox = item
            .get("bbox")
            .and_then(Value::as_array)
            .filter(|a| a.len() == 4)
            .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>());
        let score = item.get("score").and_then(Value::as_f64);
        match (bbox, score) {
            (Some(b), Some(score)) => out.push(Proposal {
                bbox: Box2d {
                    x: b[0],
                    y: b[1],
                    w: b[2],
                    h: b[3],
                },
                score,
            }),
            _ => c.report.warn(
                name,
                Some(label.to_string()),
                format!("centernet proposal {i} is not {{\"bbox\": [x, y, w, h], \"score\": s}}; ignored"),
            ),
        }
    }
    out
}

enum ImageCheck {
    Size(u32, u32),
    Missing,
    Unreadable(String),
}

/// Reads every image's header (in parallel), records sizes, and clips boxes to them.
fn check_images(c: &mut Collector, images: &ImageFolders) {
    let checks: Vec<ImageCheck> = c
        .samples
        .par_iter()
        .map(|s| {
            let path = match regseg_core::confine::regular_file_in(images.folder_of(s), &s.image) {
                Ok(p) => p,
                Err(e) if fs::symlink_metadata(&e.path).is_err() => return ImageCheck::Missing,
                Err(e) => return ImageCheck::Unreadable(e.why),
            };
            match image::image_dimensions(&path) {
                Ok((w, h)) => ImageCheck::Size(w, h),
                Err(image::ImageError::IoError(e)) if e.kind() == std::io::ErrorKind::NotFound => {
                    ImageCheck::Missing
                }
                Err(e) => ImageCheck::Unreadable(e.to_string()),
            }
        })
        .collect();
    for (s, check) in c.samples.iter_mut().zip(checks) {
        let path = images.folder_of(s).join(&s.image).display().to_string();
        let record = Some(format!("sample {}", s.token));
        match check {
            ImageCheck::Size(w, h) => {
                s.image_size = Some([w, h]);
                if let Some(b) = s.box2d.filter(|b| !b.inside(w, h)) {
                    c.report.boxes_outside_image += 1;
                    let what = format!(
                        "box [{}, {}, {}, {}] lies outside the {w} x {h} image",
                        b.x, b.y, b.w, b.h
                    );
                    s.box2d = b.clipped(w, h);
                    let fix = if s.box2d.is_some() {
                        "clipped to the image"
                    } else {
                        "dropped"
                    };
                    c.report.warn(&path, record, format!("{what}; {fix}"));
                }
            }
            ImageCheck::Missing => {
                c.report.images_missing += 1;
                c.report.warn(&path, record, "image missing");
            }
            ImageCheck::Unreadable(why) => {
                c.report.images_unreadable += 1;
                c.report
                    .warn(&path, record, format!("image unreadable: {why}"));
            }
        }
    }
}
