//! Which samples, with which revision; their order, RNR indices and image names; the
//! digest of the state exported. Everything here is a pure function of the project's
//! samples and folded workflow state, so the same state always selects the same way.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::path::{Component, Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::{Revision, SampleFlow, Workflow, WorkflowState};
use regseg_core::category::Category;
use regseg_core::project::Project;
use regseg_core::sample::{Sample, Split};
use regseg_core::sample_state::SampleState;

use super::{
    Counts, ExportError, ExportOptions, Format, ImageMode, Include, IndexMode, OnMissingImage,
    Skipped, rnr_names,
};

/// One sample in the export.
#[derive(Clone, Debug)]
pub struct Selected<'a> {
    pub sample: &'a Sample,
    pub state: SampleState,
    pub revision: u32,
    /// SHA-256 of the revision's mask in the project's store.
    pub mask: String,
    /// The category the sample has now (the last override, else the suggestion).
    pub category: Category,
    /// The RNR index, for samples of a split the RNR layout holds (when `rnr` is exported).
    pub rnr_index: Option<u32>,
    /// The image's name under `imgs/` (and in every format's files).
    pub image_name: String,
}

impl Selected<'_> {
    /// `val_masks_new/gt_img_ann_{split}_{idx}.png`, when the sample is in the RNR layout.
    pub fn rnr_mask_path(&self) -> Option<String> {
        let key = rnr_names::split_key(self.sample.split)?;
        let idx = self.rnr_index?;
        Some(rnr_names::mask_path(key, idx))
    }
}

/// The samples to export, in export order: by split (train, val, test, regseg_test), then
/// release index, then command token.
#[derive(Clone, Debug)]
pub struct Selection<'a> {
    pub items: Vec<Selected<'a>>,
    /// Distinct images: name under `imgs/`, the file it comes from; sorted by name.
    pub images: Vec<(String, PathBuf)>,
    pub skipped: Vec<Skipped>,
    pub counts: Counts,
    /// SHA-256 over every item (token, split, revision, mask hash, category, the sample's
    /// record): names the state that was exported.
    pub digest: String,
    pub notes: Vec<String>,
}

/// The flow and revision an export of `splits` with `include` takes of `sample`, if any
/// (before its image is checked).
fn wanted<'s>(
    sample: &Sample,
    state: &'s WorkflowState,
    splits: &BTreeSet<Split>,
    include: Include,
) -> Option<(&'s SampleFlow, &'s Revision)> {
    if !splits.contains(&sample.split) {
        return None;
    }
    let flow = state.sample(&sample.token)?;
    let latest = flow.latest()?;
    let taken = match include {
        Include::Accepted => flow.state == SampleState::Accepted,
        Include::AllLatest => true,
    };
    taken.then_some((flow, latest))
}

/// How many samples an export with `opts` would take, before their images are checked:
/// what the app says before Start (cheap: no file is touched).
pub fn count_wanted(samples: &[Sample], state: &WorkflowState, opts: &ExportOptions) -> usize {
    let splits = opts.effective_splits();
    samples
        .iter()
        .filter(|s| wanted(s, state, &splits, opts.include).is_some())
        .count()
}

/// Chooses the samples and revisions `opts` asks for, and checks their images.
pub fn select<'a>(
    project: &'a Project,
    wf: &Workflow,
    opts: &ExportOptions,
) -> Result<Selection<'a>, ExportError> {
    let splits = opts.effective_splits();
    if opts.splits.is_some() {
        // An explicit split that no chosen format can hold is a mistake worth stopping on.
        for s in &splits {
            if let Some(f) = opts.formats.iter().find(|f| !f.holds(*s))
                && opts.formats.iter().all(|g| !g.holds(*s))
            {
                return Err(ExportError::SplitNotHeld {
                    format: f.id(),
                    split: *s,
                });
            }
        }
    }
    // The folded state: an export is the same whoever makes it (gold attempts and traps
    // are never revisions, so they are never in it).
    let state = wf.true_state();
    let mut notes: Vec<String> = wf
        .problems()
        .iter()
        .map(|p| format!("workflow log: {p}"))
        .collect();
    let mut items: Vec<Selected<'a>> = Vec::new();
    for sample in project.samples() {
        let Some((flow, latest)) = wanted(sample, state, &splits, opts.include) else {
            continue;
        };
        items.push(Selected {
            sample,
            state: flow.state,
            revision: latest.number,
            mask: latest.mask.clone(),
            category: wf
                .category_of(&sample.token)
                .unwrap_or(sample.suggested_category),
            rnr_index: None,
            image_name: String::new(),
        });
    }
    items.sort_by(|a, b| order_key(a.sample).cmp(&order_key(b.sample)));

    let mut skipped = Vec::new();
    if opts.images != ImageMode::None {
        let missing: Vec<Option<String>> = items
            .par_iter()
            .map(|i| {
                let path = project.image_path(i.sample);
                match image_name(&i.sample.image) {
                    None => Some(format!(
                        "image name {:?} is not a relative file path",
                        i.sample.image
                    )),
                    Some(_) if !path.exists() => Some(format!("image missing: {}", path.display())),
                    // Only regular files inside the image folder are copied or linked out.
                    Some(_) => project.image_file(i.sample).err().map(|e| e.to_string()),
                }
            })
            .collect();
        let n_missing = missing.iter().flatten().count();
        if n_missing > 0 {
            match opts.on_missing_image {
                OnMissingImage::Fail => {
                    return Err(ExportError::MissingImages {
                        count: n_missing,
                        examples: missing.iter().flatten().take(5).cloned().collect(),
                    });
                }
                OnMissingImage::Skip => {
                    let mut kept = Vec::with_capacity(items.len() - n_missing);
                    for (item, why) in items.into_iter().zip(missing) {
                        match why {
                            Some(reason) => skipped.push(Skipped {
                                token: item.sample.token.clone(),
                                split: item.sample.split,
                                reason,
                            }),
                            None => kept.push(item),
                        }
                    }
                    items = kept;
                }
            }
        }
    }

    if opts.formats.contains(&Format::Rnr) {
        notes.extend(assign_rnr_indices(&mut items, opts.indices));
    }
    let images = assign_image_names(project, &mut items, opts.formats.contains(&Format::Rnr))?;
    let counts = count(&items);
    let digest = digest(&items);
    Ok(Selection {
        items,
        images,
        skipped,
        counts,
        digest,
        notes,
    })
}

fn split_rank(s: Split) -> usize {
    Split::ALL
        .iter()
        .position(|x| *x == s)
        .unwrap_or(usize::MAX)
}

fn order_key(s: &Sample) -> (usize, u64, &str) {
    (
        split_rank(s.split),
        s.rnr_index.map(u64::from).unwrap_or(u64::MAX),
        s.token.as_str(),
    )
}

/// Per RNR split: dense `0..n` in export order, or the release indices kept. Returns notes.
fn assign_rnr_indices(items: &mut [Selected<'_>], mode: IndexMode) -> Vec<String> {
    let mut notes = Vec::new();
    let mut by_split: BTreeMap<&'static str, Vec<usize>> = BTreeMap::new();
    for (i, item) in items.iter().enumerate() {
        if let Some(key) = rnr_names::split_key(item.sample.split) {
            by_split.entry(key).or_default().push(i);
        }
    }
    for (key, members) in by_split {
        match mode {
            IndexMode::Dense => {
                for (n, &i) in members.iter().enumerate() {
                    items[i].rnr_index = Some(n as u32);
                }
            }
            IndexMode::Keep => {
                let mut used = HashSet::new();
                let mut fresh = Vec::new();
                for &i in &members {
                    match items[i].sample.rnr_index {
                        Some(idx) if used.insert(idx) => items[i].rnr_index = Some(idx),
                        _ => fresh.push(i),
                    }
                }
                // Items are in export order, so samples without an index come by token.
                let mut next = used.iter().max().map(|m| m + 1).unwrap_or(0);
                for i in fresh {
                    items[i].rnr_index = Some(next);
                    used.insert(next);
                    next += 1;
                }
                let n = members.len() as u32;
                if used.iter().any(|&idx| idx >= n) {
                    notes.push(format!(
                        "rnr: split {key}: indices kept from the release leave gaps (largest {}, \
                         {n} samples); the reference data loader reads indices 0..n-1, so use \
                         --indices dense to train with it",
                        next - 1
                    ));
                }
            }
        }
    }
    notes
}

/// The image's path with only its plain components (no root, `.` or `..`): a name that
/// stays inside `imgs/`.
fn image_name(image: &str) -> Option<String> {
    let parts: Vec<&str> = Path::new(image)
        .components()
        .filter_map(|c| match c {
            Component::Normal(p) => p.to_str(),
            _ => None,
        })
        .collect();
    (!parts.is_empty()).then(|| parts.join("/"))
}

/// Gives every item its name under `imgs/`: the image's own name, unless another file
/// already took it, then `{image_root}/{name}`. With `flat` (the RNR layout, one flat
/// folder), the samples of RNR splits are named first and a clash among them is refused.
/// Returns the distinct images, sorted by name.
fn assign_image_names(
    project: &Project,
    items: &mut [Selected<'_>],
    flat: bool,
) -> Result<Vec<(String, PathBuf)>, ExportError> {
    let mut by_name: HashMap<String, PathBuf> = HashMap::new();
    let mut by_source: HashMap<PathBuf, String> = HashMap::new();
    let in_rnr = |i: &Selected<'_>| flat && rnr_names::split_key(i.sample.split).is_some();
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| !in_rnr(&items[i]));
    for i in order {
        let item = &mut items[i];
        let source = project.image_path(item.sample);
        if let Some(name) = by_source.get(&source) {
            item.image_name = name.clone();
            continue;
        }
        let base = image_name(&item.sample.image).unwrap_or_else(|| item.sample.token.clone());
        let mut name = base.clone();
        let mut n = 1;
        while let Some(other) = by_name.get(&name) {
            if flat && rnr_names::split_key(item.sample.split).is_some() {
                return Err(ExportError::ImageNameClash {
                    name: base,
                    first: other.clone(),
                    second: source,
                });
            }
            name = match n {
                1 => format!("{}/{base}", item.sample.image_root()),
                _ => format!("{}-{n}/{base}", item.sample.image_root()),
            };
            n += 1;
        }
        by_name.insert(name.clone(), source.clone());
        by_source.insert(source, name.clone());
        item.image_name = name;
    }
    let mut images: Vec<(String, PathBuf)> = by_name.into_iter().collect();
    images.sort();
    Ok(images)
}

fn count(items: &[Selected<'_>]) -> Counts {
    let mut c = Counts {
        samples: items.len(),
        per_split: Split::ALL.iter().map(|s| (s.to_string(), 0)).collect(),
        per_category: Category::ALL
            .iter()
            .map(|k| (k.id().to_string(), 0))
            .collect(),
        per_split_category: BTreeMap::new(),
    };
    for s in Split::ALL {
        c.per_split_category.insert(
            s.to_string(),
            Category::ALL
                .iter()
                .map(|k| (k.id().to_string(), 0))
                .collect(),
        );
    }
    for i in items {
        let (split, cat) = (i.sample.split.to_string(), i.category.id().to_string());
        *c.per_split.entry(split.clone()).or_default() += 1;
        *c.per_category.entry(cat.clone()).or_default() += 1;
        *c.per_split_category
            .entry(split)
            .or_default()
            .entry(cat)
            .or_default() += 1;
    }
    c
}

#[derive(Serialize)]
struct DigestLine<'a> {
    token: &'a str,
    split: Split,
    revision: u32,
    mask: &'a str,
    category: Category,
    sample: &'a Sample,
}

fn digest(items: &[Selected<'_>]) -> String {
    let mut h = Sha256::new();
    for i in items {
        let line = DigestLine {
            token: &i.sample.token,
            split: i.sample.split,
            revision: i.revision,
            mask: &i.mask,
            category: i.category,
            sample: i.sample,
        };
        h.update(serde_json::to_vec(&line).expect("samples serialise"));
        h.update(b"\n");
    }
    hex::encode(h.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_names_stay_inside_the_folder() {
        assert_eq!(
            image_name("img_val_3.jpg").as_deref(),
            Some("img_val_3.jpg")
        );
        assert_eq!(image_name("sub/a.jpg").as_deref(), Some("sub/a.jpg"));
        assert_eq!(image_name("../../etc/x.jpg").as_deref(), Some("etc/x.jpg"));
        assert_eq!(image_name("/abs/./b.jpg").as_deref(), Some("abs/b.jpg"));
        assert_eq!(image_name(".."), None);
        assert_eq!(image_name(""), None);
    }
}
