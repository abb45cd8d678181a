//! Training and evaluation data: samples with a ground-truth mask, from a project (its
//! accepted revisions) or from RNR-layout folders (`talk2car_w_rpn_no_duplicates.json`,
//! `talk2car_test.json`, `imgs/`, masks `gt_img_ann_{split}_{idx}.png` beside them or in
//! `masks/` or `val_masks_new/`), and the loader that decodes batches ahead on a worker
//! thread (images in parallel on rayon) so the model never waits for JPEG decoding.
//!
//! What a batch holds: images resized to S x S (triangle filter, as PIL's BILINEAR),
//! optionally grayscale (PIL's `convert("L")` replicated to three channels, what
//! torchvision's `RandomGrayscale` does), normalised with the ImageNet mean and std;
//! masks resized to S x S by nearest neighbour (PIL's NEAREST: source pixel
//! `floor((x + 0.5) * w / S)`), any value > 0 foreground.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use anyhow::Context;
use image::RgbImage;
use image::imageops::FilterType;
use rayon::prelude::*;
use regseg_core::imagery::Imagery;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tch::Tensor;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::MaskStore;
use regseg_core::project::Project;
use regseg_core::sample::Split;
use regseg_core::sample_state::SampleState;
use regseg_plan::for_sample::{FrameIndex, SampleFrame};
use regseg_text::config::Preprocessing;
use regseg_workflow::Workflow;
use regseg_workflow::export::rnr::{TEST_FILE, TRAINVAL_FILE};
use regseg_workflow::rnr_masks::find_mask;
use regseg_workflow::talk2car_import::{ImageFolders, import_files};

/// Where a sample's ground truth lives.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum MaskSource {
    /// A mask PNG file.
    File { path: PathBuf },
    /// A revision's mask in a project's content-addressed store.
    Store { dir: PathBuf, hash: String },
}

impl MaskSource {
    pub fn load(&self) -> anyhow::Result<Mask> {
        match self {
            MaskSource::File { path } => regseg_core::mask_png::read_png_file(path)
                .with_context(|| format!("reading mask {}", path.display())),
            MaskSource::Store { dir, hash } => MaskStore::new(dir)
                .get(hash)
                .with_context(|| format!("reading mask {hash} in {}", dir.display())),
        }
    }

    /// What names the mask's content or file, for the data digest.
    fn id(&self) -> String {
        match self {
            MaskSource::File { path } => path.display().to_string(),
            MaskSource::Store { hash, .. } => hash.clone(),
        }
    }
}

/// One image-command pair with its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct DataSample {
    pub token: String,
    pub split: Split,
    pub image: PathBuf,
    pub mask: MaskSource,
    pub command: String,
    pub category: Category,
    /// Its boxes and its frame's, for `regseg eval --plan`.
    pub frame: SampleFrame,
}

/// Where samples come from (stored in the run so `--resume` can find them again).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum DataSource {
    /// A project's accepted samples (latest accepted revision of each).
    Project { dir: PathBuf },
    /// RNR-layout folders, in order.
    Rnr { dirs: Vec<PathBuf> },
}

impl DataSource {
    pub fn describe(&self) -> String {
        match self {
            DataSource::Project { dir } => format!("project {}", dir.display()),
            DataSource::Rnr { dirs } => {
                let d: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
                format!("RNR {}", d.join(", "))
            }
        }
    }

    /// What the images are: the project's record, or the folders' marks; `None`: not
    /// known (a project made before regseg recorded it).
    pub fn imagery(&self) -> Option<Imagery> {
        match self {
            DataSource::Project { dir } => Project::open(dir).ok()?.file.imagery,
            DataSource::Rnr { dirs } => {
                Imagery::combine(dirs.iter().map(|d| Imagery::of_folder(d)))
            }
        }
    }
}

/// Every sample with a ground truth that a source offers, and what was left out.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    pub samples: Vec<DataSample>,
    /// Samples left out (no accepted revision, no mask file, no image), one line each
    /// (the first few) and how many in all.
    pub skipped: usize,
    pub notes: Vec<String>,
}

impl Dataset {
    pub fn load(source: &DataSource) -> anyhow::Result<Dataset> {
        match source {
            DataSource::Project { dir } => Dataset::from_project(dir),
            DataSource::Rnr { dirs } => Dataset::from_rnr(dirs),
        }
    }

    /// The accepted samples of a project: the latest revision's mask, the category people
    /// gave it (else the suggestion).
    pub fn from_project(dir: &Path) -> anyhow::Result<Dataset> {
        let project =
            Project::open(dir).with_context(|| format!("opening project {}", dir.display()))?;
        let wf = Workflow::open(&project, None)
            .with_context(|| format!("reading the workflow of {}", dir.display()))?;
        let store_dir = project.masks().dir().to_path_buf();
        let mut out = Dataset::default();
        let frames = FrameIndex::new(project.samples());
        for p in wf.problems() {
            out.notes.push(format!("workflow log: {p}"));
        }
        for s in project.samples() {
            let Some(flow) = wf.state().sample(&s.token) else {
                continue;
            };
            if flow.state != SampleState::Accepted {
                continue;
            }
            let Some(rev) = flow.latest() else {
                continue;
            };
            let image = project.image_path(s);
            if !image.is_file() {
                out.skip(format!("{}: image missing: {}", s.token, image.display()));
                continue;
            }
            out.samples.push(DataSample {
                token: s.token.clone(),
                split: s.split,
                image,
                mask: MaskSource::Store {
                    dir: store_dir.clone(),
                    hash: rev.mask.clone(),
                },
                command: s.command.clone(),
                category: wf.category_of(&s.token).unwrap_or(s.suggested_category),
                frame: frames.frame_of(s),
            });
        }
        Ok(out)
    }

    /// The samples of RNR-layout folders that have a mask file and an image.
    pub fn from_rnr(dirs: &[PathBuf]) -> anyhow::Result<Dataset> {
        let mut out = Dataset::default();
        for dir in dirs {
            let files: Vec<PathBuf> = [TRAINVAL_FILE, TEST_FILE]
                .iter()
                .map(|f| dir.join(f))
                .filter(|p| p.is_file())
                .collect();
            anyhow::ensure!(
                !files.is_empty(),
                "{}: neither {TRAINVAL_FILE} nor {TEST_FILE} is there (not an RNR folder)",
                dir.display()
            );
            let images = dir.join("imgs");
            let outcome = import_files(
                &files,
                &ImageFolders {
                    main: images.clone(),
                    regseg_test: None,
                },
            );
            let frames = FrameIndex::new(&outcome.samples);
            // A synthetic split's scenes file has every object's box, not only the
            // referred ones: the planner's obstacles.
            let mut scenes = std::collections::HashMap::new();
            for s in outcome.samples {
                let image = images.join(&s.image);
                let Some(mask) = find_mask(std::slice::from_ref(dir), &s) else {
                    out.skip(format!("{}: no mask file", s.token));
                    continue;
                };
                if !image.is_file() {
                    out.skip(format!("{}: image missing: {}", s.token, image.display()));
                    continue;
                }
                let mut frame = frames.frame_of(&s);
                let scenes = scenes.entry(s.split).or_insert_with(|| {
                    match regseg_plan::scene_file::read_scenes(dir, s.split.as_str()) {
                        Ok(scenes) => scenes,
                        Err(e) => {
                            out.notes.push(format!(
                                "{e:#}: the planner's obstacles are the commands' boxes"
                            ));
                            None
                        }
                    }
                });
                if let Some(scene) = s
                    .nuscenes
                    .sample_token
                    .as_ref()
                    .and_then(|t| scenes.as_ref()?.get(t))
                {
                    frame.boxes = scene.boxes.clone();
                }
                out.samples.push(DataSample {
                    token: s.token,
                    split: s.split,
                    image,
                    mask: MaskSource::File { path: mask },
                    frame,
                    command: s.command,
                    category: s.suggested_category,
                });
            }
        }
        Ok(out)
    }

    fn skip(&mut self, why: String) {
        self.skipped += 1;
        if self.notes.len() < 10 {
            self.notes.push(why);
        }
    }

    /// The samples of one split, in source order, at most `max` of them.
    pub fn split(&self, split: Split, max: Option<usize>) -> Vec<DataSample> {
        self.samples
            .iter()
            .filter(|s| s.split == split)
            .take(max.unwrap_or(usize::MAX))
            .cloned()
            .collect()
    }
}

/// SHA-256 over the samples (token, split, image, mask, command), in order: a resumed run
/// checks that it trains on the same data.
pub fn digest(samples: &[DataSample]) -> String {
    let mut h = Sha256::new();
    for s in samples {
        for part in [
            s.token.as_str(),
            s.split.as_str(),
            &s.image.display().to_string(),
            &s.mask.id(),
            &s.command,
        ] {
            h.update(part.as_bytes());
            h.update([0u8]);
        }
        h.update([1u8]);
    }
    hex::encode(h.finalize())
}

/// PIL's `convert("L")`: L = (19595 R + 38470 G + 7471 B + 0x8000) >> 16, in every channel.
pub fn grayscale_in_place(img: &mut RgbImage) {
    for px in img.pixels_mut() {
        let [r, g, b] = px.0;
        let l = ((19595 * r as u32 + 38470 * g as u32 + 7471 * b as u32 + 0x8000) >> 16) as u8;
        px.0 = [l, l, l];
    }
}

/// The mask resized to `s` x `s` by nearest neighbour (PIL's NEAREST), one byte a pixel,
/// 1 for foreground.
pub fn mask_resized(mask: &Mask, s: usize) -> Vec<u8> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let bytes = mask.as_bytes();
    let cols: Vec<usize> = (0..s)
        .map(|x| (((2 * x + 1) * w) / (2 * s)).min(w - 1))
        .collect();
    let mut out = vec![0u8; s * s];
    for y in 0..s {
        let sy = (((2 * y + 1) * h) / (2 * s)).min(h - 1);
        let row = &bytes[sy * w..(sy + 1) * w];
        for (o, &sx) in out[y * s..(y + 1) * s].iter_mut().zip(&cols) {
            *o = u8::from(row[sx] != 0);
        }
    }
    out
}

/// One decoded sample.
pub struct LoadedSample {
    /// [3,S,S] normalised; `None` when the loader was told the image's features are
    /// already cached (`features::FeatureStore`).
    pub image: Option<Tensor>,
    /// S x S bytes, 1 for foreground.
    pub mask: Vec<u8>,
}

/// Reads, resizes and normalises one sample's image (grayscale if asked) and mask.
pub fn load_sample(
    s: &DataSample,
    p: &Preprocessing,
    grayscale: bool,
) -> anyhow::Result<LoadedSample> {
    load_sample_with(s, p, grayscale, true)
}

/// [`load_sample`], leaving the image out unless `with_image`.
fn load_sample_with(
    s: &DataSample,
    p: &Preprocessing,
    grayscale: bool,
    with_image: bool,
) -> anyhow::Result<LoadedSample> {
    let size = p.image_size as u32;
    let image = if with_image {
        let img = crate::preprocess::load_image(&s.image)?;
        let mut img = if img.dimensions() == (size, size) {
            img
        } else {
            image::imageops::resize(&img, size, size, FilterType::Triangle)
        };
        if grayscale {
            grayscale_in_place(&mut img);
        }
        Some(crate::preprocess::image_tensor(&img, p))
    } else {
        None
    };
    let mask = s.mask.load()?;
    anyhow::ensure!(
        mask.width() > 0 && mask.height() > 0,
        "{}: empty mask image",
        s.token
    );
    Ok(LoadedSample {
        image,
        mask: mask_resized(&mask, size as usize),
    })
}

/// One item of a batch plan: a sample index and whether to make it grayscale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlanItem {
    pub index: usize,
    pub grayscale: bool,
}

/// A decoded batch (on the CPU).
pub struct Batch {
    /// Position of this batch in the plan.
    pub position: usize,
    pub items: Vec<PlanItem>,
    /// B images [3,S,S]; `None` where the loader skipped a cached image.
    pub images: Vec<Option<Tensor>>,
    /// B masks of S x S bytes.
    pub masks: Vec<Vec<u8>>,
}

impl Batch {
    /// The images as one [B,3,S,S] tensor (a loader without a skip decodes them all).
    pub fn image_tensor(&self) -> anyhow::Result<Tensor> {
        let images: Vec<&Tensor> = self
            .images
            .iter()
            .map(|t| {
                t.as_ref()
                    .with_context(|| format!("batch {}: an image was not decoded", self.position))
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Tensor::stack(&images, 0))
    }

    /// The masks as a [B,1,S,S] f32 tensor of 0 and 1.
    pub fn mask_tensor(&self, s: i64) -> Tensor {
        let flat: Vec<f32> = self
            .masks
            .iter()
            .flat_map(|m| m.iter().map(|&v| v as f32))
            .collect();
        Tensor::from_slice(&flat).view([self.masks.len() as i64, 1, s, s])
    }
}

/// The loader's question before decoding an item's image: true leaves it out (its
/// backbone features are cached).
pub type SkipImage = Arc<dyn Fn(&PlanItem) -> bool + Send + Sync>;

/// Decodes the batches of a plan, in order, on a worker thread, up to `ahead` batches
/// before they are asked for. Dropping the loader stops the thread (after the batch it is
/// decoding).
pub struct Loader {
    rx: Option<Receiver<anyhow::Result<Batch>>>,
    handle: Option<JoinHandle<()>>,
}

impl Loader {
    /// `plan[i]` is batch `first + i`.
    pub fn spawn(
        samples: Arc<Vec<DataSample>>,
        plan: Vec<Vec<PlanItem>>,
        first: usize,
        p: Preprocessing,
        ahead: usize,
        skip: Option<SkipImage>,
    ) -> Loader {
        let (tx, rx) = sync_channel(ahead.max(1));
        let handle = std::thread::Builder::new()
            .name("regseg-loader".into())
            .spawn(move || load_all(&samples, plan, first, &p, skip, tx))
            .expect("spawn the loader thread");
        Loader {
            rx: Some(rx),
            handle: Some(handle),
        }
    }

    /// The next batch; `None` when the plan is done.
    pub fn next_batch(&self) -> Option<anyhow::Result<Batch>> {
        self.rx.as_ref()?.recv().ok()
    }
}

impl Drop for Loader {
    fn drop(&mut self) {
        drop(self.rx.take());
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn load_all(
    samples: &[DataSample],
    plan: Vec<Vec<PlanItem>>,
    first: usize,
    p: &Preprocessing,
    skip: Option<SkipImage>,
    tx: SyncSender<anyhow::Result<Batch>>,
) {
    for (i, items) in plan.into_iter().enumerate() {
        let loaded: anyhow::Result<Vec<LoadedSample>> = items
            .par_iter()
            .map(|it| {
                let with_image = !skip.as_ref().is_some_and(|f| f(it));
                load_sample_with(&samples[it.index], p, it.grayscale, with_image)
            })
            .collect();
        let batch = loaded.map(|v| {
            let (images, masks) = v.into_iter().map(|l| (l.image, l.mask)).unzip();
            Batch {
                position: first + i,
                items,
                images,
                masks,
            }
        });
        let failed = batch.is_err();
        if tx.send(batch).is_err() || failed {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_resize_matches_pil() {
        // 4 -> 2: PIL NEAREST picks source pixels 1 and 3.
        let m = Mask::from_vec(4, 1, vec![0, 1, 0, 0]).unwrap();
        let r = mask_resized(&m, 2);
        assert_eq!(&r[..2], &[1, 0]);
        assert_eq!(&r[2..], &[1, 0]);
        // 2 -> 4 repeats each pixel twice.
        let m = Mask::from_vec(2, 2, vec![1, 0, 0, 1]).unwrap();
        let r = mask_resized(&m, 4);
        assert_eq!(r, [1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 1]);
    }

    #[test]
    fn grayscale_is_pil_luma() {
        let mut img = RgbImage::from_pixel(1, 1, image::Rgb([255, 0, 0]));
        grayscale_in_place(&mut img);
        assert_eq!(img.get_pixel(0, 0).0, [76, 76, 76]);
        let mut img = RgbImage::from_pixel(1, 1, image::Rgb([10, 200, 30]));
        grayscale_in_place(&mut img);
        // PIL: (10*299 + 200*587 + 30*114) / 1000 = 123.8 -> 124 with its rounding.
        assert_eq!(img.get_pixel(0, 0).0, [124, 124, 124]);
    }
}
