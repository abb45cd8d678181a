//! Dataset export: what the team accepted, in the RNR release layout (`rnr`), as
//! RefCOCO-style COCO JSON with RLE masks (`refcoco`), or as plain PNGs with a CSV index
//! (`png`); several formats may share one export folder.
//!
//! One concept a file: [`select`] (which samples and revisions, stable indices, image
//! names, the state digest), [`rnr`], [`refcoco`], [`png_index`] (the formats),
//! [`manifest`] (what an export holds, written last), [`verify`] (re-reading an export
//! against its manifest), [`target_dir`] (the safety rules: a staging folder beside the
//! target, swapped in at the end).
//!
//! [`export`] is the entry point. It is pure core (no egui, no tch) and runs on rayon's
//! pool; it reports progress through [`Progress`] (atomics another thread can poll) and
//! stops early when `cancel` becomes true, so the app can run it on a worker thread.
//! The same project state and options always give byte-identical files: ordered output,
//! no timestamps anywhere (the manifest has none either).

pub mod manifest;
pub mod png_index;
pub mod refcoco;
pub mod rnr;
pub mod rnr_names;
pub mod select;
pub mod target_dir;
pub mod verify;

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::Workflow;
use regseg_core::mask_png;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::Project;
use regseg_core::rle;
use regseg_core::sample::Split;

use manifest::{FileEntry, Manifest};
use select::{Selected, Selection};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// The Talk2Car-RegSeg release layout the reference PyTorch data loader reads.
    Rnr,
    /// COCO `instances.json` (RLE masks) plus `refs.json`, as referring-segmentation code reads.
    Refcoco,
    /// One PNG per sample named by its command token, plus `index.csv`.
    Png,
}

impl Format {
    pub const ALL: [Format; 3] = [Format::Rnr, Format::Refcoco, Format::Png];

    pub fn id(&self) -> &'static str {
        match self {
            Format::Rnr => "rnr",
            Format::Refcoco => "refcoco",
            Format::Png => "png",
        }
    }

    pub fn parse(s: &str) -> Option<Format> {
        Format::ALL.into_iter().find(|f| f.id() == s)
    }

    /// Whether the format has a place for a split (the RNR layout has no official `test`).
    pub fn holds(&self, split: Split) -> bool {
        match self {
            Format::Rnr => rnr::split_key(split).is_some(),
            Format::Refcoco | Format::Png => true,
        }
    }
}

/// Which revision of which samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Include {
    /// Samples whose state is `accepted`, with their accepted revision.
    #[default]
    Accepted,
    /// Every sample with a revision, with its latest one, whatever its state.
    AllLatest,
}

/// What happens to images.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageMode {
    /// Copied into `imgs/` (self-contained; checked by `--verify`).
    #[default]
    Copy,
    /// Symbolic links in `imgs/` to the project's images (absolute paths).
    Link,
    /// Not part of the export (nor checked): the files name them, the user brings them.
    None,
}

/// A selected sample whose image file is missing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnMissingImage {
    /// Stop before writing anything, naming the missing images.
    #[default]
    Fail,
    /// Leave the sample out, and say so in the report and the manifest.
    Skip,
}

/// How RNR indices (`gt_img_ann_{split}_{idx}.png`, the JSON keys) are assigned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IndexMode {
    /// `0..n` per split, in the order (release index, then command token): what the
    /// reference data loader needs (it indexes `range(len)`). A sample keeps its release
    /// index whenever every earlier index of its split is exported too.
    #[default]
    Dense,
    /// Samples keep their release index; others get indices after the split's largest,
    /// by command token. Leaves gaps where samples are not exported.
    Keep,
}

/// What to export, and how.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExportOptions {
    pub formats: BTreeSet<Format>,
    /// `None`: every split the formats hold.
    pub splits: Option<BTreeSet<Split>>,
    pub include: Include,
    pub images: ImageMode,
    pub on_missing_image: OnMissingImage,
    pub indices: IndexMode,
}

impl ExportOptions {
    pub fn new(formats: impl IntoIterator<Item = Format>) -> ExportOptions {
        ExportOptions {
            formats: formats.into_iter().collect(),
            splits: None,
            include: Include::default(),
            images: ImageMode::default(),
            on_missing_image: OnMissingImage::default(),
            indices: IndexMode::default(),
        }
    }

    /// The splits this export covers: the ones asked for, or every split some format holds.
    pub fn effective_splits(&self) -> BTreeSet<Split> {
        match &self.splits {
            Some(s) => s.clone(),
            None => Split::ALL
                .into_iter()
                .filter(|s| self.formats.iter().any(|f| f.holds(*s)))
                .collect(),
        }
    }
}

/// What an export is doing now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Selecting,
    Writing,
    Finishing,
    Done,
}

/// Progress that another thread (a progress bar, the app) can poll while [`export`] runs.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    total: AtomicUsize,
    stage: AtomicU8,
}

impl Progress {
    pub fn new() -> Progress {
        Progress::default()
    }
    /// Units done: one per sample written, one per image copied or linked.
    pub fn done(&self) -> usize {
        self.done.load(Ordering::Relaxed)
    }
    pub fn total(&self) -> usize {
        self.total.load(Ordering::Relaxed)
    }
    pub fn stage(&self) -> Stage {
        match self.stage.load(Ordering::Relaxed) {
            0 => Stage::Selecting,
            1 => Stage::Writing,
            2 => Stage::Finishing,
            _ => Stage::Done,
        }
    }
    fn set_stage(&self, s: Stage) {
        self.stage.store(s as u8, Ordering::Relaxed);
    }
    fn start(&self, total: usize) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        self.set_stage(Stage::Writing);
    }
    fn step(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
}

#[derive(Debug, Error)]
pub enum ExportError {
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: io::Error,
    },
    #[error("no export format given (rnr, refcoco, png)")]
    NoFormat,
    #[error("{path} {what}; refusing to export there")]
    NotAFolder { path: PathBuf, what: String },
    #[error(
        "{path}: refusing to export into a folder that is not empty and is not a previous export \
         of this project ({why}); nothing was written"
    )]
    NotEmpty { path: PathBuf, why: String },
    #[error("the {format} format has no place for split {split}; leave it out of --splits")]
    SplitNotHeld { format: &'static str, split: Split },
    #[error(
        "{count} selected sample(s) have no image file, e.g. {}; nothing was written \
         (--on-missing-image skip leaves those samples out)",
        examples.join(", ")
    )]
    MissingImages { count: usize, examples: Vec<String> },
    #[error("sample {token}: {path}: {problem}")]
    Mask {
        token: String,
        path: PathBuf,
        problem: String,
    },
    #[error(
        "the RNR layout keeps all images in one folder, but {name} names two different files: \
         {first} and {second}"
    )]
    ImageNameClash {
        name: String,
        first: PathBuf,
        second: PathBuf,
    },
    /// The project could not be opened (the message names the file).
    #[error("{message}")]
    Open { path: PathBuf, message: String },
    #[error("the export was cancelled; nothing was written")]
    Cancelled,
    #[error(
        "{out} lies inside the project {project}; an export there could overwrite the project's own files. \
         Export to a folder outside the project (nothing was written)"
    )]
    InsideProject { out: PathBuf, project: PathBuf },
    #[error(
        "{path}: another export into this folder is running (it holds {lock}); wait for it to finish (nothing was written)"
    )]
    Busy { path: PathBuf, lock: PathBuf },
}

impl ExportError {
    pub(crate) fn io(path: &Path, action: &'static str) -> impl FnOnce(io::Error) -> ExportError {
        let path = path.to_path_buf();
        move |source| ExportError::Io {
            path,
            action,
            source,
        }
    }
}

/// Samples per split and per category (every key listed, zero or not).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    pub samples: usize,
    pub per_split: BTreeMap<String, usize>,
    pub per_category: BTreeMap<String, usize>,
    pub per_split_category: BTreeMap<String, BTreeMap<String, usize>>,
}

/// A selected sample left out of the export, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    pub token: String,
    pub split: Split,
    pub reason: String,
}

/// What an export did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExportReport {
    pub out: PathBuf,
    pub formats: Vec<Format>,
    pub state_digest: String,
    pub counts: Counts,
    /// Samples per format (a format may hold fewer splits than the export covers).
    pub per_format: BTreeMap<String, usize>,
    pub skipped: Vec<Skipped>,
    pub files: usize,
    /// Bytes written (links count as nothing).
    pub bytes: u64,
    /// Whether a previous export of the project was replaced.
    pub replaced_previous: bool,
    pub notes: Vec<String>,
}

impl ExportReport {
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "Exported {} sample(s) as {} to {}\n",
            self.counts.samples,
            self.formats
                .iter()
                .map(Format::id)
                .collect::<Vec<_>>()
                .join(" + "),
            self.out.display()
        );
        let splits: Vec<String> = self
            .counts
            .per_split
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(s, n)| format!("{s} {n}"))
            .collect();
        t += &format!("  per split: {}\n", none_if_empty(splits));
        let cats: Vec<String> = self
            .counts
            .per_category
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        t += &format!("  per category: {}\n", none_if_empty(cats));
        if self.per_format.len() > 1 || self.per_format.values().any(|n| *n != self.counts.samples)
        {
            let f: Vec<String> = self
                .per_format
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            t += &format!("  per format: {}\n", f.join(", "));
        }
        t += &format!(
            "  {} file(s), {:.1} MB; state digest {}\n",
            self.files,
            self.bytes as f64 / 1e6,
            self.state_digest
        );
        if self.replaced_previous {
            t += "  replaced the previous export of this project\n";
        }
        if !self.skipped.is_empty() {
            t += &format!("  {} sample(s) left out:\n", self.skipped.len());
            for s in self.skipped.iter().take(20) {
                t += &format!("    {} ({}): {}\n", s.token, s.split, s.reason);
            }
            if self.skipped.len() > 20 {
                t += &format!(
                    "    … and {} more (see manifest.json)\n",
                    self.skipped.len() - 20
                );
            }
        }
        for n in &self.notes {
            t += &format!("  note: {n}\n");
        }
        t
    }
}

fn none_if_empty(v: Vec<String>) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Opens the project in `project_dir` read-only (samples and folded workflow) and exports
/// it: what a worker thread calls, owning nothing but its arguments (share `progress` and
/// `cancel` with the thread that shows and may stop it, e.g. through an `Arc`).
pub fn export_project(
    project_dir: &Path,
    out: &Path,
    opts: &ExportOptions,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<ExportReport, ExportError> {
    progress.set_stage(Stage::Selecting);
    let open_err = |message: String| ExportError::Open {
        path: project_dir.to_path_buf(),
        message,
    };
    let project = Project::open(project_dir).map_err(|e| open_err(e.to_string()))?;
    let wf = Workflow::open(&project, None).map_err(|e| {
        open_err(format!(
            "{}: reading the workflow: {e}",
            project_dir.display()
        ))
    })?;
    export(&project, &wf, out, opts, progress, cancel)
}

/// Exports `project` (its workflow state as `wf` folded it) into `out`.
///
/// Refuses a non-empty `out` unless it is a previous export of the same project, which is
/// then replaced as a whole at the end. Everything is written into a staging folder beside
/// `out` and swapped in only when complete, the manifest last; on any error (or `cancel`)
/// the staging folder is removed and `out` is left as it was, and the error names the
/// file that failed.
pub fn export(
    project: &Project,
    wf: &Workflow,
    out: &Path,
    opts: &ExportOptions,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<ExportReport, ExportError> {
    progress.set_stage(Stage::Selecting);
    if opts.formats.is_empty() {
        return Err(ExportError::NoFormat);
    }
    if regseg_core::confine::is_within(out, project.root()) {
        return Err(ExportError::InsideProject {
            out: out.to_path_buf(),
            project: project.root().to_path_buf(),
        });
    }
    let selection = select::select(project, wf, opts)?;
    let identity = manifest::ProjectId::of(project);
    let staging = target_dir::Staging::prepare(out, &identity)?;
    let written = if cancel.load(Ordering::Relaxed) {
        Err(ExportError::Cancelled)
    } else {
        write_export(project, &selection, opts, staging.dir(), progress, cancel)
    };
    let manifest = match written {
        Ok(m) => m,
        Err(e) => {
            staging.abort();
            return Err(e);
        }
    };
    if cancel.load(Ordering::Relaxed) {
        staging.abort();
        return Err(ExportError::Cancelled);
    }
    let committed = staging.commit()?;
    progress.set_stage(Stage::Done);
    let mut notes = selection.notes.clone();
    notes.extend(committed.notes);
    let mut per_format = BTreeMap::new();
    for f in &opts.formats {
        let n = selection
            .items
            .iter()
            .filter(|i| f.holds(i.sample.split))
            .count();
        per_format.insert(f.id().to_string(), n);
    }
    Ok(ExportReport {
        out: out.to_path_buf(),
        formats: opts.formats.iter().copied().collect(),
        state_digest: selection.digest.clone(),
        counts: selection.counts.clone(),
        per_format,
        skipped: selection.skipped.clone(),
        files: manifest.files.len() + 1,
        bytes: manifest
            .files
            .iter()
            .filter(|f| f.link.is_none())
            .map(|f| f.size)
            .sum(),
        replaced_previous: committed.replaced_previous,
        notes,
    })
}

/// What one sample contributes: its mask files, and its RLE for `refcoco`.
struct SampleOut {
    files: Vec<FileEntry>,
    width: u32,
    height: u32,
    rle: Option<refcoco::RleInfo>,
}

fn write_export(
    project: &Project,
    sel: &Selection<'_>,
    opts: &ExportOptions,
    dir: &Path,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<Manifest, ExportError> {
    let with_images = opts.images != ImageMode::None;
    progress.start(sel.items.len() + if with_images { sel.images.len() } else { 0 });
    let rnr_on = opts.formats.contains(&Format::Rnr);
    let png_on = opts.formats.contains(&Format::Png);
    let coco_on = opts.formats.contains(&Format::Refcoco);
    if rnr_on {
        make_dir(&dir.join(rnr::MASK_DIR))?;
    }
    if png_on {
        make_dir(&dir.join(png_index::MASK_DIR))?;
    }
    if with_images && !sel.images.is_empty() {
        make_dir(&dir.join(IMAGE_DIR))?;
    }
    let masks = project.masks();
    let outs: Vec<SampleOut> = sel
        .items
        .par_iter()
        .map(|item| {
            if cancel.load(Ordering::Relaxed) {
                return Err(ExportError::Cancelled);
            }
            let out = export_sample(&masks, item, dir, rnr_on, png_on, coco_on)?;
            progress.step();
            Ok(out)
        })
        .collect::<Result<_, _>>()?;
    let mut files: Vec<FileEntry> = Vec::with_capacity(sel.items.len() * 2 + sel.images.len());
    if with_images {
        let images: Vec<FileEntry> = sel
            .images
            .par_iter()
            .map(|(name, source)| {
                if cancel.load(Ordering::Relaxed) {
                    return Err(ExportError::Cancelled);
                }
                let e = export_image(dir, name, source, opts.images)?;
                progress.step();
                Ok(e)
            })
            .collect::<Result<_, _>>()?;
        files.extend(images);
    }
    progress.set_stage(Stage::Finishing);
    let dims: Vec<(u32, u32)> = outs.iter().map(|o| (o.width, o.height)).collect();
    if rnr_on {
        for (name, bytes) in rnr::json_files(sel, &opts.effective_splits()) {
            files.push(write_new(dir, name, &bytes)?);
        }
    }
    if coco_on {
        let rles: Vec<&refcoco::RleInfo> = outs
            .iter()
            .map(|o| o.rle.as_ref().expect("refcoco computes every RLE"))
            .collect();
        let (instances, refs) = refcoco::json_files(sel, &rles);
        files.push(write_new(dir, refcoco::INSTANCES_FILE, &instances)?);
        files.push(write_new(dir, refcoco::REFS_FILE, &refs)?);
    }
    if png_on {
        let csv = png_index::index_csv(sel, &dims);
        files.push(write_new(dir, png_index::INDEX_FILE, &csv)?);
    }
    for o in outs {
        files.extend(o.files);
    }
    files.sort_by(|a, b| a.path.cmp(&b.path));
    if cancel.load(Ordering::Relaxed) {
        return Err(ExportError::Cancelled);
    }
    // Everything on disk before the manifest says the export is complete.
    sync_all_files(dir)?;
    let manifest = Manifest::new(project, sel, opts, files);
    let bytes = manifest.to_bytes();
    let path = dir.join(manifest::MANIFEST_FILE);
    write_durable(&path, &bytes)?;
    Ok(manifest)
}

/// The folder that holds images in every format.
pub const IMAGE_DIR: &str = "imgs";

fn make_dir(path: &Path) -> Result<(), ExportError> {
    fs::create_dir_all(path).map_err(ExportError::io(path, "cannot create the folder"))
}

/// Writes a new file (never replacing one) under `dir` and records its size and hash.
fn write_new(dir: &Path, rel: &str, bytes: &[u8]) -> Result<FileEntry, ExportError> {
    write_new_hashed(dir, rel, bytes, sha256_hex(bytes))
}

fn write_new_hashed(
    dir: &Path,
    rel: &str,
    bytes: &[u8],
    sha256: String,
) -> Result<FileEntry, ExportError> {
    use std::io::Write;
    let path = dir.join(rel);
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&path)
        .map_err(ExportError::io(&path, "cannot create the file"))?;
    f.write_all(bytes)
        .map_err(ExportError::io(&path, "cannot write the file"))?;
    #[cfg(not(target_os = "linux"))]
    f.sync_all()
        .map_err(ExportError::io(&path, "cannot write the file"))?;
    Ok(FileEntry {
        path: rel.to_string(),
        size: bytes.len() as u64,
        sha256,
        link: None,
    })
}

fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    use std::io::Write;
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(ExportError::io(path, "cannot create the file"))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .map_err(ExportError::io(path, "cannot write the file"))?;
    if let Some(parent) = path.parent() {
        regseg_core::atomic_file::sync_dir(parent)
            .map_err(ExportError::io(parent, "cannot sync the folder"))?;
    }
    Ok(())
}

/// Makes every file written so far durable: one `syncfs` on Linux (each file was synced
/// as it was written elsewhere).
fn sync_all_files(dir: &Path) -> Result<(), ExportError> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let d = fs::File::open(dir).map_err(ExportError::io(dir, "cannot open the folder"))?;
        // SAFETY: `d` is an open file descriptor for the duration of the call.
        if unsafe { libc::syncfs(d.as_raw_fd()) } != 0 {
            return Err(ExportError::io(dir, "cannot flush the export to disk")(
                io::Error::last_os_error(),
            ));
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = dir;
    Ok(())
}

/// What the PNG header says: size, bit depth, colour type.
pub(crate) fn png_header(bytes: &[u8]) -> Option<(u32, u32, u8, u8)> {
    if bytes.len() < 29 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    Some((be(16), be(20), bytes[24], bytes[25]))
}

fn export_sample(
    masks: &regseg_core::mask_store::MaskStore,
    item: &Selected<'_>,
    dir: &Path,
    rnr_on: bool,
    png_on: bool,
    coco_on: bool,
) -> Result<SampleOut, ExportError> {
    let token = &item.sample.token;
    let bad = |path: &Path, problem: String| ExportError::Mask {
        token: token.clone(),
        path: path.to_path_buf(),
        problem,
    };
    let path = masks
        .path_of(&item.mask)
        .map_err(|e| bad(masks.dir(), e.to_string()))?;
    let mut bytes = fs::read(&path).map_err(|e| {
        bad(
            &path,
            format!("cannot read the mask: {e} (run `regseg verify` on the project)"),
        )
    })?;
    let mut hash = sha256_hex(&bytes);
    if hash != item.mask {
        return Err(bad(
            &path,
            "the mask's content does not match its name; the file was changed or damaged \
             (run `regseg verify` on the project)"
                .into(),
        ));
    }
    let header = png_header(&bytes);
    // Masks in the store are 1-bit grayscale PNGs, which every consumer reads as they are
    // (value > 0 is foreground): copy the bytes. Anything else is decoded and re-encoded.
    let decoded = if coco_on || !matches!(header, Some((_, _, 1 | 8, 0))) {
        let m = mask_png::decode_png(&bytes).map_err(|e| bad(&path, e.kind.to_string()))?;
        if !matches!(header, Some((_, _, 1 | 8, 0))) {
            bytes = mask_png::encode_png(&m);
            hash = sha256_hex(&bytes);
        }
        Some(m)
    } else {
        None
    };
    let (width, height) = match (&decoded, header) {
        (Some(m), _) => (m.width(), m.height()),
        (None, Some((w, h, _, _))) => (w, h),
        (None, None) => return Err(bad(&path, "not a PNG file".into())),
    };
    if let Some([iw, ih]) = item.sample.image_size
        && (iw, ih) != (width, height)
    {
        return Err(bad(
            &path,
            format!("the mask is {width} x {height}, but the sample's image is {iw} x {ih}"),
        ));
    }
    let mut files = Vec::with_capacity(2);
    if rnr_on && let Some(rel) = item.rnr_mask_path() {
        files.push(write_new_hashed(dir, &rel, &bytes, hash.clone())?);
    }
    if png_on {
        let rel = png_index::mask_path(token);
        files.push(write_new_hashed(dir, &rel, &bytes, hash.clone())?);
    }
    let rle = decoded.as_ref().filter(|_| coco_on).map(|m| {
        let r = rle::encode(m);
        refcoco::RleInfo {
            counts: r.to_string_counts(),
            area: r.area(),
            bbox: r.bbox(),
            height: m.height(),
            width: m.width(),
        }
    });
    Ok(SampleOut {
        files,
        width,
        height,
        rle,
    })
}

fn export_image(
    dir: &Path,
    name: &str,
    source: &Path,
    mode: ImageMode,
) -> Result<FileEntry, ExportError> {
    let rel = format!("{IMAGE_DIR}/{name}");
    let path = dir.join(&rel);
    if let Some(parent) = path.parent() {
        make_dir(parent)?;
    }
    let bytes = fs::read(source).map_err(ExportError::io(source, "cannot read the image"))?;
    match mode {
        ImageMode::Copy => write_new(dir, &rel, &bytes),
        ImageMode::Link => {
            let target = std::path::absolute(source)
                .map_err(ExportError::io(source, "cannot resolve the image's path"))?;
            make_link(&target, &path)?;
            Ok(FileEntry {
                path: rel,
                size: bytes.len() as u64,
                sha256: sha256_hex(&bytes),
                link: Some(target.display().to_string()),
            })
        }
        ImageMode::None => unreachable!("images are not exported with --images none"),
    }
}

fn make_link(target: &Path, link: &Path) -> Result<(), ExportError> {
    #[cfg(unix)]
    let r = std::os::unix::fs::symlink(target, link);
    #[cfg(windows)]
    let r = std::os::windows::fs::symlink_file(target, link);
    r.map_err(ExportError::io(link, "cannot create the link"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_core::mask::Mask;

    #[test]
    fn png_header_reads_size_depth_and_colour() {
        let mut m = Mask::new(37, 5);
        m.set(3, 2, true);
        let bytes = mask_png::encode_png(&m);
        assert_eq!(png_header(&bytes), Some((37, 5, 1, 0)));
        assert_eq!(png_header(b"not a png at all, not at all"), None);
        assert_eq!(png_header(&bytes[..20]), None);
    }

    #[test]
    fn effective_splits_follow_the_formats() {
        let rnr = ExportOptions::new([Format::Rnr]);
        assert_eq!(
            rnr.effective_splits(),
            BTreeSet::from([Split::Train, Split::Val, Split::RegsegTest])
        );
        let both = ExportOptions::new([Format::Rnr, Format::Refcoco]);
        assert_eq!(both.effective_splits().len(), 4);
    }
}
