//! Model proposals on disk, shared by the app (which pre-annotates the queue ahead of the
//! annotator) and `regseg preannotate` (which fills it for a whole queue overnight).
//!
//! One file per (model, image, command): `<data home>/proposals/<model sha256>/<key>.png`,
//! `key` the SHA-256 of the image's content hash and the command. The S x S probability
//! map is stored as an 8-bit grayscale PNG (p * 255, rounded): a heatmap and a threshold
//! slider need no finer steps, and a file is ~20-150 kB instead of 800 kB of floats. In
//! the user's data home, not the project: proposals are a cache, not data to share.

use std::io::{self, Cursor};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::atomic_file::write_atomic;
use super::confine;
use super::mask::Mask;

/// A probability map: `size` x `size` values in [0, 1], row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbabilityMap {
    pub size: usize,
    pub values: Vec<f32>,
}

/// The proposal as a mask at the image's size: `p > threshold` (nearest neighbour from
/// the square map, as `regseg predict` writes it).
pub fn mask_from(map: &ProbabilityMap, threshold: f32, width: u32, height: u32) -> Mask {
    let mut m = Mask::new(width, height);
    for y in 0..height {
        let row = m.row_mut(y);
        for (x, px) in row.iter_mut().enumerate() {
            *px = (map.at_image(x as u32, y, width, height) > threshold) as u8;
        }
    }
    m.mark_dirty(m.full_rect());
    m
}

impl ProbabilityMap {
    /// The map stretched over a `width` x `height` image (nearest neighbour), row-major.
    pub fn at_size(&self, width: u32, height: u32) -> Vec<f32> {
        let w = width as usize;
        (0..w * height as usize)
            .map(|i| self.at_image((i % w) as u32, (i / w) as u32, width, height))
            .collect()
    }

    /// The value at the pixel of a `width` x `height` image that (x, y) falls on
    /// (nearest neighbour from the square map).
    pub fn at_image(&self, x: u32, y: u32, width: u32, height: u32) -> f32 {
        let mx = ((x as usize * self.size) / width.max(1) as usize).min(self.size - 1);
        let my = ((y as usize * self.size) / height.max(1) as usize).min(self.size - 1);
        self.values[my * self.size + mx]
    }
}

/// The proposals folder of one model.
#[derive(Clone, Debug)]
pub struct ProposalCache {
    dir: PathBuf,
}

impl ProposalCache {
    /// `root` is `<data home>/proposals`; `model` the model file's SHA-256.
    pub fn new(root: &Path, model: &str) -> ProposalCache {
        let name: String = model
            .chars()
            .filter(|c| c.is_ascii_hexdigit())
            .take(64)
            .collect();
        ProposalCache {
            dir: root.join(if name.is_empty() { "unnamed" } else { &name }),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of one (image, command).
    pub fn path(&self, image_hash: &str, command: &str) -> PathBuf {
        let mut h = Sha256::new();
        h.update(image_hash.as_bytes());
        h.update(b"\n");
        h.update(command.as_bytes());
        self.dir.join(format!("{}.png", hex::encode(h.finalize())))
    }

    /// The cached map, if there is a readable one.
    pub fn get(&self, image_hash: &str, command: &str) -> Option<ProbabilityMap> {
        let bytes = confine::read_regular(&self.path(image_hash, command)).ok()?;
        decode(&bytes)
    }

    /// Whether a readable map is cached (a corrupt file is not: it is computed again).
    pub fn contains(&self, image_hash: &str, command: &str) -> bool {
        self.get(image_hash, command).is_some()
    }

    /// Stores a map (atomically: a reader never sees half a file).
    pub fn put(&self, image_hash: &str, command: &str, map: &ProbabilityMap) -> io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        write_atomic(&self.path(image_hash, command), &encode(map))
    }
}

fn encode(map: &ProbabilityMap) -> Vec<u8> {
    let bytes: Vec<u8> = map
        .values
        .iter()
        .map(|&p| (p.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, map.size as u32, map.size as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    // Writing into memory with a header that matches the data cannot fail.
    let mut w = enc.write_header().expect("valid 8-bit gray header");
    w.write_image_data(&bytes).expect("data matches the header");
    w.finish().expect("finishing a PNG in memory");
    out
}

fn decode(bytes: &[u8]) -> Option<ProbabilityMap> {
    let mut r = png::Decoder::new(Cursor::new(bytes)).read_info().ok()?;
    let info = r.info();
    let (w, h) = (info.width as usize, info.height as usize);
    if w != h
        || w == 0
        || w > 4096
        || info.color_type != png::ColorType::Grayscale
        || info.bit_depth != png::BitDepth::Eight
    {
        return None;
    }
    let mut buf = vec![0u8; r.output_buffer_size()?];
    let frame = r.next_frame(&mut buf).ok()?;
    let values = buf[..frame.buffer_size()]
        .iter()
        .map(|&b| b as f32 / 255.0)
        .collect();
    Some(ProbabilityMap { size: w, values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_within_a_255th_and_keys_by_image_and_command() {
        let dir = tempfile::tempdir().unwrap();
        let c = ProposalCache::new(dir.path(), "ab12");
        let map = ProbabilityMap {
            size: 4,
            values: (0..16).map(|i| i as f32 / 15.0).collect(),
        };
        assert!(c.get("img", "park here").is_none());
        c.put("img", "park here", &map).unwrap();
        let back = c.get("img", "park here").unwrap();
        assert_eq!(back.size, 4);
        for (a, b) in map.values.iter().zip(&back.values) {
            assert!((a - b).abs() <= 0.5 / 255.0 + 1e-6, "{a} {b}");
        }
        assert!(c.get("img", "park there").is_none());
        assert!(c.get("other", "park here").is_none());
        assert_eq!(back.at_image(1599, 899, 1600, 900), back.values[15]);
        // A damaged file is a miss, not an error.
        std::fs::write(c.path("img", "park here"), b"not a png").unwrap();
        assert!(c.get("img", "park here").is_none());
    }
}
