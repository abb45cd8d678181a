//! Roughens a rendered scene so the road is not one flat colour, as on real frames:
//! low-frequency blotches (value noise on a 24-pixel grid, bilinear, up to ±`blotch`)
//! and per-pixel grain (up to ±`grain`), the same offset on every channel (the tint
//! stays, the brightness wanders). Deterministic per seed. The region tools are measured
//! on such scenes (`regseg synth --tool-study`), since on the flat renders any colour
//! fill would look perfect.

use regseg_core::rng::Rng;

/// Cell size of the blotches, pixels.
const CELL: u32 = 24;

/// How rough: the blotches' and the grain's largest offsets, in 0–255 levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roughness {
    pub blotch: f32,
    pub grain: f32,
}

impl Default for Roughness {
    /// About what a grey Talk2Car road shows within a lane.
    fn default() -> Self {
        Roughness {
            blotch: 14.0,
            grain: 9.0,
        }
    }
}

/// Adds the blotches and the grain to `rgb` (`width * height * 3`).
pub fn roughen(rgb: &mut [u8], width: u32, height: u32, seed: u64, r: Roughness) {
    let (gw, gh) = (width / CELL + 2, height / CELL + 2);
    let mut rng = Rng::for_stream(seed, 0, 7);
    let grid: Vec<f32> = (0..gw * gh)
        .map(|_| rng.range(-1.0, 1.0) as f32 * r.blotch)
        .collect();
    let mut grain = Rng::for_stream(seed, 1, 7);
    for y in 0..height {
        let (gy, fy) = (y / CELL, (y % CELL) as f32 / CELL as f32);
        for x in 0..width {
            let (gx, fx) = (x / CELL, (x % CELL) as f32 / CELL as f32);
            let at = |i: u32, j: u32| grid[(j * gw + i) as usize];
            let top = at(gx, gy) * (1.0 - fx) + at(gx + 1, gy) * fx;
            let bottom = at(gx, gy + 1) * (1.0 - fx) + at(gx + 1, gy + 1) * fx;
            let offset = top * (1.0 - fy) + bottom * fy + grain.range(-1.0, 1.0) as f32 * r.grain;
            let i = ((y * width + x) * 3) as usize;
            for c in &mut rgb[i..i + 3] {
                *c = (*c as f32 + offset).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_grey_gets_blotches_and_grain_within_bounds_and_the_same_seed_repeats() {
        let (w, h) = (100, 60);
        let mut a = vec![128u8; (w * h * 3) as usize];
        let mut b = a.clone();
        roughen(&mut a, w, h, 5, Roughness::default());
        roughen(&mut b, w, h, 5, Roughness::default());
        assert_eq!(a, b);
        let lo = *a.iter().min().unwrap();
        let hi = *a.iter().max().unwrap();
        assert!(lo < 120 && hi > 136, "{lo}..{hi}");
        assert!(lo >= 128 - 24 && hi <= 128 + 24, "{lo}..{hi}");
        // Channels move together: still grey.
        assert!(a.chunks(3).all(|p| p[0] == p[1] && p[1] == p[2]));
    }
}
