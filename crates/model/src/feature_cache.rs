//! The frozen backbone's features per image, kept in memory: its output never changes for
//! an image, so a second command on the same image (or a re-run after editing the
//! command) costs only the fusion and head.
//!
//! Keyed by (backbone digest, image content hash, grayscale flag): two models that share a
//! backbone share entries, and the grayscale variant of an image is its own entry. An LRU
//! bounded by bytes.

use std::collections::HashMap;

use super::backbone::Features;

/// What the features were computed from.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FeatureKey {
    /// SHA-256 of the backbone's weights (`Model::backbone_digest`).
    pub backbone: String,
    /// SHA-256 of the image (its file bytes, or its pixels).
    pub image: String,
    pub grayscale: bool,
}

struct Entry {
    features: Features,
    bytes: usize,
    used: u64,
}

/// An LRU of backbone features, at most `max_bytes` of tensors.
pub struct FeatureCache {
    map: HashMap<FeatureKey, Entry>,
    max_bytes: usize,
    bytes: usize,
    clock: u64,
    hits: u64,
    misses: u64,
}

impl FeatureCache {
    pub fn new(max_bytes: usize) -> FeatureCache {
        FeatureCache {
            map: HashMap::new(),
            max_bytes,
            bytes: 0,
            clock: 0,
            hits: 0,
            misses: 0,
        }
    }

    /// The cached features (shallow copies sharing storage), marking them recently used.
    pub fn get(&mut self, key: &FeatureKey) -> Option<Features> {
        self.clock += 1;
        match self.map.get_mut(key) {
            Some(e) => {
                e.used = self.clock;
                self.hits += 1;
                Some(e.features.shallow())
            }
            None => {
                self.misses += 1;
                None
            }
        }
    }

    /// Keeps `features` (batch of one) under `key`, evicting the least recently used.
    pub fn put(&mut self, key: FeatureKey, features: &Features) {
        let bytes = features.bytes();
        if bytes > self.max_bytes {
            return;
        }
        self.clock += 1;
        if let Some(old) = self.map.insert(
            key,
            Entry {
                features: features.shallow(),
                bytes,
                used: self.clock,
            },
        ) {
            self.bytes -= old.bytes;
        }
        self.bytes += bytes;
        while self.bytes > self.max_bytes {
            let Some(oldest) = self
                .map
                .iter()
                .min_by_key(|(_, e)| e.used)
                .map(|(k, _)| k.clone())
            else {
                break;
            };
            if let Some(e) = self.map.remove(&oldest) {
                self.bytes -= e.bytes;
            }
        }
    }

    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// (hits, misses) since the cache was made.
    pub fn stats(&self) -> (u64, u64) {
        (self.hits, self.misses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind, Tensor};

    fn features(v: f64) -> Features {
        let t = |c| Tensor::full([1, c, 4, 4], v, (Kind::Float, Device::Cpu));
        Features {
            layer2: t(2),
            layer3: t(2),
            layer4: t(4),
            pixels: None,
        }
    }

    fn key(image: &str) -> FeatureKey {
        FeatureKey {
            backbone: "b".into(),
            image: image.into(),
            grayscale: false,
        }
    }

    #[test]
    fn keeps_the_recently_used_within_its_bytes() {
        let one = features(0.0).bytes();
        assert_eq!(one, 8 * 16 * 4);
        let mut c = FeatureCache::new(2 * one);
        c.put(key("a"), &features(1.0));
        c.put(key("b"), &features(2.0));
        assert!(c.get(&key("a")).is_some(), "a is now the most recent");
        c.put(key("c"), &features(3.0));
        assert_eq!(c.len(), 2);
        assert!(c.get(&key("b")).is_none(), "b was the least recently used");
        let a = c.get(&key("a")).unwrap();
        assert_eq!(a.layer4.double_value(&[0, 0, 0, 0]), 1.0);
        let gray = FeatureKey {
            grayscale: true,
            ..key("a")
        };
        assert!(
            c.get(&gray).is_none(),
            "the grayscale variant is its own entry"
        );
        assert_eq!(c.bytes(), 2 * one);
        assert_eq!(c.stats(), (2, 2));
    }
}
