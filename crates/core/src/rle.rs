//! COCO RLE, exactly as pycocotools reads and writes it.
//!
//! Runs are taken in column-major (Fortran) order over the whole mask, starting with a run
//! of zeros (possibly empty) and alternating; runs continue across column boundaries. Our
//! masks are row-major bytes, so encoding first packs the mask into one bit per pixel,
//! column by column (a transposition of 8-row groups that needs only shifts and ORs), then
//! finds run boundaries 64 rows at a time with XOR and `trailing_zeros`: past the packing,
//! the cost follows the number of runs, not of pixels, with no unpredictable branch per
//! pixel. Decoding marks the run ends in a bit string, fills the runs in with a prefix
//! XOR, and transposes back. pycocotools walks pixels one by one; see
//! `benches/codecs.rs` and `benches/rle_pycocotools_bench.py` for the comparison.

use serde_json::{Value, json};

use super::mask::Mask;

/// A COCO run-length encoding: `counts` alternate zeros, ones, zeros, ... in column-major
/// order, and sum to `height * width`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rle {
    pub height: u32,
    pub width: u32,
    pub counts: Vec<u32>,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RleError {
    #[error(
        "RLE counts sum to {sum}, but a {height} x {width} (h x w) mask has {} pixels",
        *height as u64 * *width as u64
    )]
    CountsSum { sum: u64, height: u32, width: u32 },
    #[error("RLE counts string: invalid character {found:?} at byte {at} (expected '0' to 'o')")]
    BadChar { found: char, at: usize },
    #[error("RLE counts string ends in the middle of a count")]
    Truncated,
    #[error("RLE counts string: the count starting at byte {at} is out of range")]
    CountOutOfRange { at: usize },
    #[error("RLE JSON: {0}")]
    Json(String),
    #[error(
        "RLE of a {height} x {width} (h x w) mask is too large to decode (at most {MAX_PIXELS} pixels)"
    )]
    TooLarge { height: u32, width: u32 },
}

/// Refuse to decode masks above this many pixels (16384 x 16384): a few bytes of RLE can
/// claim billions of pixels, which must not make us allocate gigabytes.
const MAX_PIXELS: u64 = 1 << 28;

/// Encodes a mask as pycocotools' `mask.encode` would (before its string compression).
///
/// # Panics
/// If the mask has more than `u32::MAX` pixels: COCO counts are 32-bit.
pub fn encode(mask: &Mask) -> Rle {
    let (h, w) = (mask.height(), mask.width());
    let total = h as u64 * w as u64;
    assert!(
        total <= u32::MAX as u64,
        "a {w} x {h} mask is too large for COCO RLE"
    );
    let bits = ColumnBits::from_mask(mask);
    // One pass, letting the Vec grow: measured faster than counting the runs first, even
    // for noise (~700k runs), as large reallocations move pages rather than copy.
    let mut counts = Vec::new();
    let mut last = 0u32;
    bits.for_each_transition_word(|base, mut t| {
        while t != 0 {
            let pos = base + t.trailing_zeros();
            counts.push(pos - last);
            last = pos;
            t &= t - 1;
        }
    });
    counts.push(total as u32 - last);
    Rle {
        height: h,
        width: w,
        counts,
    }
}

/// Decodes an RLE; fails when the counts do not add up to the mask's size, or the size
/// is absurd (over 2^28 pixels).
pub fn decode(rle: &Rle) -> Result<Mask, RleError> {
    rle.check_sum()?;
    if rle.height as u64 * rle.width as u64 > MAX_PIXELS {
        return Err(RleError::TooLarge {
            height: rle.height,
            width: rle.width,
        });
    }
    let (h, w) = (rle.height as usize, rle.width as usize);
    // Mark the end of every run (where the value flips) in one flat column-major bit
    // string; a running XOR then turns the marks into pixels. This has no branch per run,
    // and an empty run marks the same bit twice, which cancels out as it should. Two
    // spare words hold the mark at the very end and let `from_flat` read one word ahead.
    let mut flat = vec![0u64; h * w / 64 + 2];
    let mut pos = 0usize;
    for &c in &rle.counts {
        pos += c as usize;
        flat[pos / 64] ^= 1 << (pos % 64);
    }
    prefix_xor(&mut flat);
    Ok(ColumnBits::from_flat(&flat, h, w).to_mask())
}

/// Replaces every bit with the XOR of itself and all bits before it (in word order, low
/// bit first).
fn prefix_xor(words: &mut [u64]) {
    // All ones when the last bit so far was set.
    let mut carry = 0u64;
    for word in words {
        let mut x = *word;
        x ^= x << 1;
        x ^= x << 2;
        x ^= x << 4;
        x ^= x << 8;
        x ^= x << 16;
        x ^= x << 32;
        x ^= carry;
        carry = ((x as i64) >> 63) as u64;
        *word = x;
    }
}

impl Rle {
    /// The compressed COCO string (pycocotools' `rleToString`): each count, from the
    /// fourth on as a difference to the count two before, in 5-bit groups with a
    /// continuation bit, offset into ASCII `'0'..='o'`.
    pub fn to_string_counts(&self) -> String {
        let c = &self.counts;
        let mut s = Vec::with_capacity(c.len() * 2);
        for &v in c.iter().take(3) {
            push_count(&mut s, v as i64);
        }
        for (&v, &before) in c.iter().skip(3).zip(c.iter().skip(1)) {
            push_count(&mut s, v as i64 - before as i64);
        }
        String::from_utf8(s).expect("characters are '0'..='o'")
    }

    /// Parses the compressed COCO string (pycocotools' `rleFrString`), refusing characters
    /// outside `'0'..='o'`, cut-off counts, out-of-range counts and counts that do not add
    /// up to `height * width`.
    pub fn from_string_counts(height: u32, width: u32, s: &str) -> Result<Rle, RleError> {
        let bytes = s.as_bytes();
        let mut counts: Vec<u32> = Vec::with_capacity(bytes.len());
        let mut p = 0;
        while p < bytes.len() {
            let at = p;
            // Most counts are one character without the continuation bit ('0' to 'O'):
            // sign-extend its five bits directly.
            let first = bytes[p].wrapping_sub(48);
            let mut x = if first < 0x20 {
                p += 1;
                ((first << 3) as i8 >> 3) as i64
            } else {
                let (x, next) = read_long_count(s, p)?;
                p = next;
                x
            };
            let m = counts.len();
            if m > 2 {
                x += counts[m - 2] as i64;
            }
            counts.push(u32::try_from(x).map_err(|_| RleError::CountOutOfRange { at })?);
        }
        let rle = Rle {
            height,
            width,
            counts,
        };
        rle.check_sum()?;
        Ok(rle)
    }

    /// The COCO JSON object: `{"size": [h, w], "counts": "<string>"}`, or with the counts
    /// as a list of integers when `compressed` is false.
    pub fn to_json(&self, compressed: bool) -> Value {
        let counts = if compressed {
            Value::from(self.to_string_counts())
        } else {
            Value::from(self.counts.clone())
        };
        json!({ "size": [self.height, self.width], "counts": counts })
    }

    /// Reads either JSON form written by [`Rle::to_json`] (or by pycocotools).
    pub fn from_json(v: &Value) -> Result<Rle, RleError> {
        let bad = |what: &str| RleError::Json(what.to_string());
        let size = v
            .get("size")
            .and_then(Value::as_array)
            .filter(|s| s.len() == 2)
            .ok_or_else(|| bad("\"size\" must be [height, width]"))?;
        let dim = |d: &Value| {
            d.as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .ok_or_else(|| bad("\"size\" entries must be non-negative 32-bit integers"))
        };
        let (height, width) = (dim(&size[0])?, dim(&size[1])?);
        match v.get("counts") {
            Some(Value::String(s)) => Rle::from_string_counts(height, width, s),
            Some(Value::Array(list)) => {
                let counts = list
                    .iter()
                    .map(|c| c.as_u64().and_then(|n| u32::try_from(n).ok()))
                    .collect::<Option<Vec<u32>>>()
                    .ok_or_else(|| {
                        bad("\"counts\" entries must be non-negative 32-bit integers")
                    })?;
                let rle = Rle {
                    height,
                    width,
                    counts,
                };
                rle.check_sum()?;
                Ok(rle)
            }
            _ => Err(bad("\"counts\" must be a string or a list of integers")),
        }
    }

    /// Foreground pixels: the sum of the odd-indexed runs (pycocotools' `area`).
    pub fn area(&self) -> u64 {
        self.counts
            .iter()
            .skip(1)
            .step_by(2)
            .map(|&c| c as u64)
            .sum()
    }

    /// The foreground's bounding box `[x, y, w, h]`, computed as pycocotools' `toBbox`
    /// does (including its quirks on non-canonical counts); all zeros when empty.
    pub fn bbox(&self) -> [f64; 4] {
        let (h, w) = (self.height, self.width);
        // Only whole (zeros, ones) pairs count, as in pycocotools.
        let m = self.counts.len() / 2 * 2;
        if m == 0 || h == 0 {
            return [0.0; 4];
        }
        let (mut xs, mut ys, mut xe, mut ye) = (w, h, 0u32, 0u32);
        let (mut cc, mut xp) = (0u32, 0u32);
        for (j, &c) in self.counts[..m].iter().enumerate() {
            // pycocotools does this in unsigned 32-bit arithmetic; keep its wrap-around.
            cc = cc.wrapping_add(c);
            let t = cc.wrapping_sub((j % 2) as u32);
            let (x, y) = (t / h, t % h);
            if j % 2 == 0 {
                xp = x;
            } else if xp < x {
                // The run of ones wraps into a later column: it covers every row.
                ys = 0;
                ye = h - 1;
            }
            xs = xs.min(x);
            xe = xe.max(x);
            ys = ys.min(y);
            ye = ye.max(y);
        }
        [
            xs as f64,
            ys as f64,
            xe.wrapping_sub(xs).wrapping_add(1) as f64,
            ye.wrapping_sub(ys).wrapping_add(1) as f64,
        ]
    }

    fn check_sum(&self) -> Result<(), RleError> {
        let sum: u64 = self.counts.iter().map(|&c| c as u64).sum();
        if sum != self.height as u64 * self.width as u64 {
            return Err(RleError::CountsSum {
                sum,
                height: self.height,
                width: self.width,
            });
        }
        Ok(())
    }
}

/// Appends one (possibly negative) count in 5-bit groups, low group first, with 0x20
/// on every group but the last, which carries the sign in bit 0x10.
#[inline]
fn push_count(s: &mut Vec<u8>, mut x: i64) {
    // Most differences fit one character (-16..16); skip the loop for them.
    if (-16..16).contains(&x) {
        s.push((x & 0x1f) as u8 + 48);
        return;
    }
    loop {
        let mut ch = (x & 0x1f) as u8;
        x >>= 5;
        let more = if ch & 0x10 != 0 { x != -1 } else { x != 0 };
        if more {
            ch |= 0x20;
        }
        s.push(ch + 48);
        if !more {
            return;
        }
    }
}

/// Reads one count of several 5-bit groups from `s` at byte `at` (a character with the
/// continuation bit 0x20 set, then more), returning it sign-extended and the next byte.
fn read_long_count(s: &str, at: usize) -> Result<(i64, usize), RleError> {
    let bytes = s.as_bytes();
    let mut x = 0i64;
    let mut p = at;
    for k in 0.. {
        let b = *bytes.get(p).ok_or(RleError::Truncated)?;
        if !(48..=111).contains(&b) {
            // Every byte before `p` was ASCII, so `p` starts a character.
            let found = s[p..].chars().next().unwrap_or('\u{fffd}');
            return Err(RleError::BadChar { found, at: p });
        }
        // Seven groups (35 bits) hold any difference of two u32 counts.
        if k == 7 {
            return Err(RleError::CountOutOfRange { at });
        }
        let c = (b - 48) as i64;
        x |= (c & 0x1f) << (5 * k);
        p += 1;
        if c & 0x20 == 0 {
            // Sign-extend from bit 4 of the last group.
            x |= -((c >> 4) & 1) << (5 * (k + 1));
            break;
        }
    }
    Ok((x, p))
}

/// A mask as one bit per pixel, column by column. Column `x` is `col_bytes` bytes from
/// `x * col_bytes`, read as little-endian `u64` words: row `y` is bit `y % 64` of word
/// `y / 64`. Bits past the last row are always zero.
struct ColumnBits {
    height: usize,
    width: usize,
    col_bytes: usize,
    bits: Vec<u8>,
}

impl ColumnBits {
    fn zeroed(height: usize, width: usize) -> ColumnBits {
        let col_bytes = height.div_ceil(64) * 8;
        ColumnBits {
            height,
            width,
            col_bytes,
            bits: vec![0; col_bytes * width],
        }
    }

    /// Transposes 8-row groups: OR-ing row `i` of a group (0/1 bytes) shifted left by `i`
    /// leaves, for every column, a byte holding its eight rows as bits, which is exactly
    /// one byte of that column's bit string. Working on a strip of 64 columns at a time
    /// lets the compiler vectorise the OR and keeps the 64 columns written in cache.
    fn from_mask(mask: &Mask) -> ColumnBits {
        let (h, w) = (mask.height() as usize, mask.width() as usize);
        let mut cb = ColumnBits::zeroed(h, w);
        let data = mask.as_bytes();
        for strip in (0..w).step_by(STRIP) {
            let cols = (w - strip).min(STRIP);
            for g in 0..h.div_ceil(8) {
                // Byte `c % 8` of `acc[c / 8]` is column `strip + c`; u64 shifts cannot carry
                // between the 0/1 bytes, so no masking is needed.
                let mut acc = [0u64; STRIP / 8];
                for i in 0..(h - 8 * g).min(8) {
                    let row = &data[(8 * g + i) * w + strip..][..cols];
                    if cols == STRIP {
                        for (a, c) in acc.iter_mut().zip(row.chunks_exact(8)) {
                            *a |= u64::from_le_bytes(c.try_into().expect("chunk of 8")) << i;
                        }
                    } else {
                        for (a, c) in acc.iter_mut().zip(row.chunks(8)) {
                            *a |= load8(c) << i;
                        }
                    }
                }
                // The buffer starts zeroed: background, most of a mask, costs no stores.
                if acc.iter().fold(0, |o, &a| o | a) == 0 {
                    continue;
                }
                for (k, &a) in acc.iter().enumerate().take(cols.div_ceil(8)) {
                    let first = (strip + 8 * k) * cb.col_bytes + g;
                    for j in 0..(cols - 8 * k).min(8) {
                        cb.bits[first + j * cb.col_bytes] = (a >> (8 * j)) as u8;
                    }
                }
            }
        }
        cb
    }

    /// Splits a flat column-major bit string (pixel `p` at bit `p % 64` of word `p / 64`,
    /// at least one word past the last pixel) into columns.
    fn from_flat(flat: &[u64], h: usize, w: usize) -> ColumnBits {
        let mut cb = ColumnBits::zeroed(h, w);
        if h == 0 {
            return cb;
        }
        for (x, col) in cb.bits.chunks_exact_mut(cb.col_bytes).enumerate() {
            for (k, out) in col.chunks_exact_mut(8).enumerate() {
                let at = x * h + 64 * k;
                let (i, s) = (at / 64, at % 64);
                let mut word = flat[i] >> s;
                if s != 0 {
                    word |= flat[i + 1] << (64 - s);
                }
                let valid = (h - 64 * k).min(64);
                if valid < 64 {
                    word &= (1u64 << valid) - 1;
                }
                out.copy_from_slice(&word.to_le_bytes());
            }
        }
        cb
    }

    /// The inverse of [`ColumnBits::from_mask`]: gather byte `g` of 64 columns, and row
    /// `i` of the group is bit `i` of each.
    fn to_mask(&self) -> Mask {
        let (h, w) = (self.height, self.width);
        let mut data = vec![0u8; h * w];
        for strip in (0..w).step_by(STRIP) {
            let cols = (w - strip).min(STRIP);
            for g in 0..h.div_ceil(8) {
                // Assemble each word in a register: OR-ing bytes into `acc` in memory would
                // chain every byte through a store and a reload.
                let mut acc = [0u64; STRIP / 8];
                for (k, a) in acc.iter_mut().enumerate().take(cols.div_ceil(8)) {
                    let first = (strip + 8 * k) * self.col_bytes + g;
                    let mut word = 0u64;
                    for j in 0..(cols - 8 * k).min(8) {
                        word |= (self.bits[first + j * self.col_bytes] as u64) << (8 * j);
                    }
                    *a = word;
                }
                if acc.iter().fold(0, |o, &a| o | a) == 0 {
                    continue;
                }
                for i in 0..(h - 8 * g).min(8) {
                    let row = &mut data[(8 * g + i) * w + strip..][..cols];
                    for (p, &a) in row.chunks_mut(8).zip(&acc) {
                        let bytes = ((a >> i) & LOW_BITS).to_le_bytes();
                        // A fixed-size copy is one store; a variable one calls memmove.
                        match <&mut [u8; 8]>::try_from(&mut *p) {
                            Ok(p) => *p = bytes,
                            Err(_) => p.copy_from_slice(&bytes[..p.len()]),
                        }
                    }
                }
            }
        }
        Mask::from_vec(w as u32, h as u32, data).expect("buffer sized width * height")
    }

    /// Calls `f(base, t)` for every 64-row word of every column in column-major order,
    /// where bit `k` of `t` is set when the pixel at flat column-major position
    /// `base + k` differs from the one before it (the first pixel is compared to 0).
    fn for_each_transition_word(&self, mut f: impl FnMut(u32, u64)) {
        if self.height == 0 {
            return;
        }
        // Only a column's last word can be partial: mask off the step into its zero padding.
        let words = self.col_bytes / 8;
        let last_rows = self.height - 64 * (words - 1);
        let last_mask = u64::MAX >> (64 - last_rows);
        let mut prev = 0u64;
        let mut base = 0u32;
        for col in self.bits.chunks_exact(self.col_bytes) {
            for (k, word) in col.chunks_exact(8).enumerate() {
                let word = u64::from_le_bytes(word.try_into().expect("chunk of 8"));
                let (rows, mask) = if k + 1 == words {
                    (last_rows, last_mask)
                } else {
                    (64, u64::MAX)
                };
                let t = (word ^ ((word << 1) | prev)) & mask;
                prev = (word >> (rows - 1)) & 1;
                if t != 0 {
                    f(base, t);
                }
                base += rows as u32;
            }
        }
    }
}

/// Columns transposed together: 64 bytes of a row is one cache line.
const STRIP: usize = 64;

const LOW_BITS: u64 = 0x0101_0101_0101_0101;

/// Up to eight 0/1 bytes as a little-endian `u64`, zero-padded.
#[inline]
fn load8(bytes: &[u8]) -> u64 {
    let mut b = [0u8; 8];
    b[..bytes.len()].copy_from_slice(bytes);
    u64::from_le_bytes(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pycocotools' `rleEncode`, pixel by pixel, as the reference.
    fn naive_counts(m: &Mask) -> Vec<u32> {
        let (h, w) = (m.height(), m.width());
        let (mut counts, mut p, mut c) = (Vec::new(), false, 0u32);
        for x in 0..w {
            for y in 0..h {
                let v = m.get(x, y);
                if v != p {
                    counts.push(c);
                    c = 0;
                    p = v;
                }
                c += 1;
            }
        }
        counts.push(c);
        counts
    }

    fn mask(w: u32, h: u32, f: impl Fn(u32, u32) -> bool) -> Mask {
        let mut bytes = Vec::new();
        for y in 0..h {
            for x in 0..w {
                bytes.push(f(x, y) as u8);
            }
        }
        Mask::from_vec(w, h, bytes).unwrap()
    }

    fn round_trip(m: &Mask) -> Rle {
        let rle = encode(m);
        assert_eq!(rle.counts, naive_counts(m), "{m:?}");
        assert_eq!(&decode(&rle).unwrap(), m);
        let s = rle.to_string_counts();
        assert_eq!(
            Rle::from_string_counts(rle.height, rle.width, &s).unwrap(),
            rle
        );
        for compressed in [true, false] {
            assert_eq!(Rle::from_json(&rle.to_json(compressed)).unwrap(), rle);
        }
        assert_eq!(rle.area(), m.count_foreground());
        rle
    }

    #[test]
    fn edge_cases_match_the_reference_encoder() {
        assert_eq!(round_trip(&Mask::new(1, 1)).counts, [1]);
        assert_eq!(round_trip(&mask(1, 1, |_, _| true)).counts, [0, 1]);
        assert_eq!(round_trip(&Mask::new(7, 5)).counts, [35]);
        assert_eq!(round_trip(&mask(7, 5, |_, _| true)).counts, [0, 35]);
        // One pixel at column 3, row 2 of a 5-row mask: position 3 * 5 + 2.
        assert_eq!(
            round_trip(&mask(7, 5, |x, y| (x, y) == (3, 2))).counts,
            [17, 1, 17]
        );
        assert_eq!(round_trip(&mask(7, 5, |x, _| x == 6)).counts, [30, 5]);
        assert_eq!(
            round_trip(&mask(7, 5, |_, y| y == 0)).counts,
            [0, 1, 4, 1, 4, 1, 4, 1, 4, 1, 4, 1, 4, 1, 4]
        );
        round_trip(&mask(1, 130, |_, y| y % 3 == 0));
        round_trip(&mask(130, 1, |x, _| x % 3 == 0));
        // Sizes around the 8-pixel blocks and 64-row words, runs across columns.
        for (w, h) in [
            (8, 8),
            (9, 7),
            (15, 63),
            (17, 64),
            (3, 65),
            (64, 129),
            (33, 200),
        ] {
            round_trip(&mask(w, h, |x, y| (x * 31 + y * 17) % 7 < 3));
            round_trip(&mask(w, h, |x, y| y + x > h / 2 && y < h - 1));
            round_trip(&mask(w, h, |x, y| (x ^ y) & 1 == 0));
        }
    }

    #[test]
    fn zero_sized_masks_encode_like_pycocotools() {
        let rle = encode(&Mask::new(0, 4));
        assert_eq!(rle.counts, [0]);
        assert_eq!(decode(&rle).unwrap(), Mask::new(0, 4));
        assert_eq!(rle.bbox(), [0.0; 4]);
    }

    #[test]
    fn string_form_matches_known_pycocotools_output() {
        // Strings printed by pycocotools 2.0.11 for the same masks. A 4 x 5 (h x w) mask
        // with column 1 and pixel (x 3, y 2) set: counts [4, 4, 6, 1, 5], where counts from
        // the fourth on are differences: 1 - 4 = -3 ('M') and 5 - 6 = -1 ('O').
        let m = mask(5, 4, |x, y| x == 1 || (x, y) == (3, 2));
        let rle = round_trip(&m);
        assert_eq!(rle.counts, [4, 4, 6, 1, 5]);
        assert_eq!(rle.to_string_counts(), "446MO");
        // Large counts take several 5-bit groups (`frPyObjects` of the list form).
        let big = Rle {
            height: 900,
            width: 1600,
            counts: vec![1_000_000, 300_000, 40_000, 100_000],
        };
        assert_eq!(big.to_string_counts(), "Pb`n0PoT9PRW1PflI");
        assert_eq!(
            Rle::from_string_counts(900, 1600, "Pb`n0PoT9PRW1PflI").unwrap(),
            big
        );
    }

    #[test]
    fn bad_strings_are_errors() {
        assert_eq!(
            Rle::from_string_counts(2, 2, "4 "),
            Err(RleError::BadChar { found: ' ', at: 1 })
        );
        assert_eq!(
            Rle::from_string_counts(2, 2, "é"),
            Err(RleError::BadChar { found: 'é', at: 0 })
        );
        // 'o' has the continuation bit set: the count never ends.
        assert_eq!(Rle::from_string_counts(2, 2, "o"), Err(RleError::Truncated));
        assert_eq!(
            Rle::from_string_counts(2, 2, "oooooooo0"),
            Err(RleError::CountOutOfRange { at: 0 })
        );
        // 'O' is 31: the sign bit is set, so the count is -1.
        assert_eq!(
            Rle::from_string_counts(2, 2, "O"),
            Err(RleError::CountOutOfRange { at: 0 })
        );
        let err = Rle::from_string_counts(2, 2, "3").unwrap_err();
        assert_eq!(
            err.to_string(),
            "RLE counts sum to 3, but a 2 x 2 (h x w) mask has 4 pixels"
        );
        assert_eq!(
            Rle::from_string_counts(2, 2, ""),
            Err(RleError::CountsSum {
                sum: 0,
                height: 2,
                width: 2
            })
        );
    }

    #[test]
    fn decode_refuses_counts_that_do_not_fill_the_mask() {
        for counts in [vec![], vec![3], vec![2, 3], vec![u32::MAX, u32::MAX, 2]] {
            let rle = Rle {
                height: 2,
                width: 2,
                counts,
            };
            assert!(matches!(decode(&rle), Err(RleError::CountsSum { .. })));
        }
        let huge = Rle::from_string_counts(
            65535,
            65535,
            &Rle {
                height: 65535,
                width: 65535,
                counts: vec![65535 * 65535],
            }
            .to_string_counts(),
        )
        .unwrap();
        assert_eq!(
            decode(&huge),
            Err(RleError::TooLarge {
                height: 65535,
                width: 65535
            })
        );
        // Empty runs in the middle are legal, as in pycocotools.
        let rle = Rle {
            height: 2,
            width: 2,
            counts: vec![1, 0, 1, 2],
        };
        assert_eq!(decode(&rle).unwrap().as_bytes(), &[0, 1, 0, 1]);
    }

    #[test]
    fn json_accepts_both_forms_and_explains_bad_ones() {
        let v = serde_json::json!({"size": [2, 3], "counts": [1, 2, 3]});
        let rle = Rle::from_json(&v).unwrap();
        assert_eq!(rle.counts, [1, 2, 3]);
        assert_eq!(rle.to_json(false), v);
        assert_eq!(
            rle.to_json(true),
            serde_json::json!({"size": [2, 3], "counts": "123"})
        );
        for bad in [
            serde_json::json!({"counts": "0"}),
            serde_json::json!({"size": [2], "counts": "0"}),
            serde_json::json!({"size": [-2, 3], "counts": "0"}),
            serde_json::json!({"size": [2, 3]}),
            serde_json::json!({"size": [2, 3], "counts": [1, -2]}),
            serde_json::json!({"size": [2, 3], "counts": [1.5]}),
            serde_json::json!([1, 2]),
        ] {
            let err = Rle::from_json(&bad).unwrap_err();
            assert!(matches!(err, RleError::Json(_)), "{bad}: {err}");
        }
    }

    #[test]
    fn bbox_and_area_follow_pycocotools() {
        let m = mask(5, 4, |x, y| x == 1 || (x, y) == (3, 2));
        let rle = encode(&m);
        assert_eq!(rle.bbox(), [1.0, 0.0, 3.0, 4.0]);
        assert_eq!(rle.area(), 5);
        let one = encode(&mask(7, 5, |x, y| (x, y) == (3, 2)));
        assert_eq!(one.bbox(), [3.0, 2.0, 1.0, 1.0]);
        // A run from the bottom of column 1 into the top of column 2 spans all rows.
        let wrap = encode(&mask(4, 5, |x, y| (x == 1 && y == 4) || (x == 2 && y == 0)));
        assert_eq!(wrap.bbox(), [1.0, 0.0, 2.0, 5.0]);
        assert_eq!(encode(&Mask::new(4, 4)).bbox(), [0.0; 4]);
        assert_eq!(
            encode(&mask(4, 3, |_, _| true)).bbox(),
            [0.0, 0.0, 4.0, 3.0]
        );
    }
}
