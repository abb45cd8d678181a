//! The frozen backbone's features during training and validation, kept in memory per
//! (image content, grayscale): the backbone never changes during a run, so each distinct
//! image (and its grayscale variant) goes through it once, and every later epoch, and
//! every other command on the same image, costs only the trainable part.
//!
//! Features are always computed one image at a time, cached or not, so a run gives the
//! same weights, bit for bit, whatever the cache's size (oneDNN may pick other kernels
//! for other batch sizes). The store never evicts: once it holds `max_bytes` it stops
//! adding, which keeps the loader's "already cached, skip decoding" answer true.

use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::{Arc, RwLock};

use anyhow::Context;
use sha2::{Digest, Sha256};
use tch::Kind;

use crate::backbone::Features;
use crate::data::{Batch, DataSample, PlanItem, SkipImage};
use crate::net::Net;

/// A content id for each sample's image: samples whose image files hold the same bytes
/// share one (Talk2Car and the synthetic sets store one file per command).
pub fn content_ids(samples: &[DataSample]) -> anyhow::Result<Vec<u32>> {
    let mut by_hash: HashMap<[u8; 32], u32> = HashMap::new();
    let mut by_path: HashMap<&Path, u32> = HashMap::new();
    let mut ids = Vec::with_capacity(samples.len());
    for s in samples {
        if let Some(&id) = by_path.get(s.image.as_path()) {
            ids.push(id);
            continue;
        }
        let bytes = regseg_core::confine::read_regular(&s.image)
            .with_context(|| format!("reading image {}", s.image.display()))?;
        let hash: [u8; 32] = Sha256::digest(&bytes).into();
        let next = by_hash.len() as u32;
        let id = *by_hash.entry(hash).or_insert(next);
        by_path.insert(s.image.as_path(), id);
        ids.push(id);
    }
    Ok(ids)
}

/// Which (content id, grayscale) pairs are cached; shared with the loader thread.
pub type CachedSet = Arc<RwLock<HashSet<(u32, bool)>>>;

/// Backbone features by (content id, grayscale), up to `max_bytes`.
pub struct FeatureStore {
    ids: Vec<u32>,
    map: HashMap<(u32, bool), Features>,
    cached: CachedSet,
    max_bytes: usize,
    bytes: usize,
    hits: u64,
    misses: u64,
}

impl FeatureStore {
    /// A store for `samples` (indexed as the batch plans index them); `max_bytes` 0
    /// computes every image's features afresh.
    pub fn new(samples: &[DataSample], max_bytes: usize) -> anyhow::Result<FeatureStore> {
        let ids = if max_bytes == 0 {
            Vec::new()
        } else {
            content_ids(samples)?
        };
        Ok(FeatureStore {
            ids,
            map: HashMap::new(),
            cached: Arc::default(),
            max_bytes,
            bytes: 0,
            hits: 0,
            misses: 0,
        })
    }

    /// What the loader asks before decoding an item's image: "is it cached?".
    pub fn skip_decoding(&self) -> Option<SkipImage> {
        if self.max_bytes == 0 {
            return None;
        }
        let ids = Arc::new(self.ids.clone());
        let cached = self.cached.clone();
        Some(Arc::new(move |it: &PlanItem| {
            let key = (ids[it.index], it.grayscale);
            cached.read().is_ok_and(|set| set.contains(&key))
        }))
    }

    /// The batch's features [B,...] on `net`'s device: cached ones taken, the others
    /// computed one image at a time (and kept while there is room).
    pub fn batch_features(&mut self, net: &Net, batch: &Batch) -> anyhow::Result<Features> {
        let device = net.device();
        let mut per: Vec<Features> = Vec::with_capacity(batch.items.len());
        for (j, it) in batch.items.iter().enumerate() {
            let key = self.ids.get(it.index).map(|&id| (id, it.grayscale));
            if let Some(f) = key.and_then(|k| self.map.get(&k)) {
                self.hits += 1;
                per.push(f.shallow());
                continue;
            }
            self.misses += 1;
            let image = batch.images[j].as_ref().with_context(|| {
                format!(
                    "batch {}: item {} was neither decoded nor cached",
                    batch.position, it.index
                )
            })?;
            let image = image.to_kind(Kind::Float).to_device(device).unsqueeze(0);
            let f = net.backbone_features(&image);
            if let Some(k) = key {
                let bytes = f.bytes();
                if self.bytes + bytes <= self.max_bytes {
                    self.bytes += bytes;
                    self.map.insert(k, f.shallow());
                    if let Ok(mut set) = self.cached.write() {
                        set.insert(k);
                    }
                }
            }
            per.push(f);
        }
        Ok(Features::cat(&per, device))
    }

    /// Bytes of features held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// (hits, misses) so far.
    pub fn stats(&self) -> (u64, u64) {
        (self.hits, self.misses)
    }
}
