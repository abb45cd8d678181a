//! A probability map file, as `regseg plan --map` reads it: an 8-bit or 16-bit grayscale
//! PNG (white = 1) or a 2-D float32 `.npy` (as `regseg predict --out-npy` writes), values
//! in [0, 1], resized to the image by nearest neighbour.

use std::path::Path;

use anyhow::{Context, anyhow, bail};

/// A map file at `width` x `height` (nearest neighbour), values in [0, 1].
pub fn read_map(path: &Path, width: u32, height: u32) -> anyhow::Result<Vec<f32>> {
    let (w, h, values) = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        read_npy(path)?
    } else {
        let img = image::open(path)
            .with_context(|| format!("reading probability map {}", path.display()))?
            .into_luma16();
        let (w, h) = img.dimensions();
        (
            w as usize,
            h as usize,
            img.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
        )
    };
    if w == 0 || h == 0 {
        bail!("probability map {} is empty", path.display());
    }
    if values
        .iter()
        .any(|v: &f32| !v.is_finite() || *v < -1e-6 || *v > 1.0 + 1e-6)
    {
        bail!(
            "probability map {} has values outside [0, 1]",
            path.display()
        );
    }
    let mut out = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height as usize {
        let sy = (y * h / height as usize).min(h - 1);
        for x in 0..width as usize {
            let sx = (x * w / width as usize).min(w - 1);
            out.push(values[sy * w + sx]);
        }
    }
    Ok(out)
}

/// A 2-D little-endian float32 C-order NumPy array.
fn read_npy(path: &Path) -> anyhow::Result<(usize, usize, Vec<f32>)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let bad = || anyhow!("{} is not a 2-D float32 .npy file", path.display());
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad());
    }
    let (hlen, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        let b = bytes.get(8..12).ok_or_else(bad)?;
        (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
    };
    let header =
        std::str::from_utf8(bytes.get(start..start + hlen).ok_or_else(bad)?).map_err(|_| bad())?;
    if !header.contains("'<f4'") || header.contains("'fortran_order': True") {
        return Err(bad());
    }
    let shape = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(bad)?;
    let dims: Vec<usize> = shape
        .trim_start_matches([' ', '('])
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| bad()))
        .collect::<anyhow::Result<_>>()?;
    let [h, w] = dims[..] else {
        return Err(bad());
    };
    let data = &bytes[start + hlen..];
    if data.len() != w * h * 4 {
        return Err(bad());
    }
    let values = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((w, h, values))
}
