//! Sine positional encodings, added to the transformer's queries and keys.
//!
//! - Image tokens (2-D, over the H x W grid, C channels): the first C/2 channels encode x
//!   (the column), the last C/2 encode y (the row); within each half of width d = C/2,
//!   channel 2k is sin(pos * f_k) and channel 2k+1 is cos(pos * f_k), with
//!   f_k = exp(-(2k) ln(10000) / d).
//! - Word tokens (1-D, positions 0..T-1, width d): channel 2k is sin(pos * g_k), 2k+1 is
//!   cos(pos * g_k), g_k = exp(-(2k) ln(10000) / d).
//!
//! Computed in f32 the way the reference's torch code does (frequencies as
//! exp(arange(0, d, 2) * -(ln 10000 / d)), then pos * f), so the values agree to the last
//! bit or two.

use tch::{Device, Tensor};

/// Frequencies f_k for k = 0..ceil(d/2).
fn frequencies(d: usize) -> Vec<f32> {
    let scale = -(10000f64.ln() / d as f64) as f32;
    (0..d)
        .step_by(2)
        .map(|two_k| (two_k as f32 * scale).exp())
        .collect()
}

/// 1-D encoding, row-major [t][d].
pub fn sine_1d(d: usize, t: usize) -> Vec<f32> {
    let f = frequencies(d);
    let mut out = vec![0f32; t * d];
    for pos in 0..t {
        let row = &mut out[pos * d..(pos + 1) * d];
        for (k, &fk) in f.iter().enumerate() {
            let a = pos as f32 * fk;
            row[2 * k] = a.sin();
            if 2 * k + 1 < d {
                row[2 * k + 1] = a.cos();
            }
        }
    }
    out
}

/// 2-D encoding, row-major [c][h][w]; `c` must be even.
pub fn sine_2d(c: usize, h: usize, w: usize) -> Vec<f32> {
    assert!(
        c.is_multiple_of(2),
        "2-D positional encoding needs an even width"
    );
    let d = c / 2;
    let f = frequencies(d);
    let mut out = vec![0f32; c * h * w];
    let mut set = |ch: usize, y: usize, x: usize, v: f32| out[(ch * h + y) * w + x] = v;
    for y in 0..h {
        for x in 0..w {
            for (k, &fk) in f.iter().enumerate() {
                let ax = x as f32 * fk;
                let ay = y as f32 * fk;
                set(2 * k, y, x, ax.sin());
                set(d + 2 * k, y, x, ay.sin());
                if 2 * k + 1 < d {
                    set(2 * k + 1, y, x, ax.cos());
                    set(d + 2 * k + 1, y, x, ay.cos());
                }
            }
        }
    }
    out
}

/// The encoding of a token sequence: h*w image tokens (row-major over the grid) followed by
/// `t` word tokens -> [h*w + t, c]. (Built from Rust data: inside a TorchScript trace it
/// would not be recorded; the TBM keeps its encodings made in advance.)
pub fn sequence(c: usize, h: usize, w: usize, t: usize, device: Device) -> Tensor {
    let img = Tensor::from_slice(&sine_2d(c, h, w))
        .view([c as i64, (h * w) as i64])
        .transpose(0, 1);
    let words = Tensor::from_slice(&sine_1d(c, t)).view([t as i64, c as i64]);
    Tensor::cat(&[img, words], 0).contiguous().to_device(device)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f64) {
        assert!((a as f64 - b).abs() < 1e-6, "{a} != {b}");
    }

    #[test]
    fn two_d_values_by_hand() {
        // C = 8, H = 2, W = 3: d = 4, f_0 = 1, f_1 = 10000^(-2/4) = 0.01.
        let (c, h, w) = (8, 2, 3);
        let pe = sine_2d(c, h, w);
        let at = |ch: usize, y: usize, x: usize| pe[(ch * h + y) * w + x];
        // x half (channels 0..4) depends on the column only.
        close(at(0, 0, 0), 0.0); // sin(0)
        close(at(1, 0, 0), 1.0); // cos(0)
        close(at(0, 1, 2), 0.909_297_426_825_681_7); // sin(2)
        close(at(1, 0, 1), 0.540_302_305_868_139_8); // cos(1)
        close(at(2, 0, 2), 0.019_998_666_693_333_08); // sin(0.02)
        close(at(3, 1, 1), 0.999_950_000_416_665_3); // cos(0.01)
        // y half (channels 4..8) depends on the row only.
        close(at(4, 1, 0), 0.841_470_984_807_896_5); // sin(1)
        close(at(4, 0, 2), 0.0); // sin(0): row 0
        close(at(5, 1, 2), 0.540_302_305_868_139_8); // cos(1)
        close(at(6, 1, 1), 0.009_999_833_334_166_664); // sin(0.01)
        close(at(7, 0, 0), 1.0); // cos(0)
    }

    #[test]
    fn one_d_values_by_hand() {
        // d = 512: g_1 = 10000^(-2/512) = 0.9646616199111993, g_2 = 10000^(-4/512).
        let d = 512;
        let pe = sine_1d(d, 40);
        let at = |pos: usize, ch: usize| pe[pos * d + ch];
        close(at(0, 0), 0.0);
        close(at(0, 1), 1.0);
        close(at(1, 0), 0.841_470_984_807_896_5); // sin(1)
        close(at(3, 1), -0.989_992_496_600_445_5); // cos(3)
        close(at(2, 2), 0.936_414_738_633_082_8); // sin(2 g_1) = sin(1.9293232398223985)
        close(at(2, 3), -0.350_895_194_140_266_4); // cos(2 g_1)
        close(at(1, 4), 0.801_961_795_214_785_2); // sin(g_2) = sin(0.9305720409296989)
        // The last pair: g_255 = 10000^(-510/512) ~ 1.0366e-4.
        close(at(39, 510), 0.004_042_857_407_613_452); // sin(39 g_255)
        close(at(39, 511), 0.999_991_827_618_597);
    }

    #[test]
    fn sequence_is_image_tokens_then_words() {
        let s = sequence(8, 2, 3, 4, Device::Cpu);
        assert_eq!(s.size(), vec![10, 8]);
        // Token 5 = row 1, column 2: channel 0 is sin(2), channel 4 is sin(1).
        close(s.double_value(&[5, 0]) as f32, 0.909_297_426_825_681_7);
        close(s.double_value(&[5, 4]) as f32, 0.841_470_984_807_896_5);
        // Token 6 + 3 = word 3: channel 0 is sin(3).
        close(s.double_value(&[9, 0]) as f32, 0.141_120_008_059_867_2);
    }
}
