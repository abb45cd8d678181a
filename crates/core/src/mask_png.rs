//! PNG read and write of masks.
//!
//! Masks are written as 1-bit grayscale (1 = white = foreground): the smallest standard
//! form, readable by every tool, and byte-for-byte deterministic so the project can name
//! each file by its SHA-256. Reading is lenient about format (any bit depth, colour type or
//! interlacing; any non-zero colour value is foreground unless the pixel is fully
//! transparent) because ground
//! truth comes from other tools, but strict about integrity: a truncated or corrupt file
//! is an error, never a half-read mask.

use std::fmt;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use png::{BitDepth, ColorType, Compression, Decoder, Encoder, Filter};

use super::mask::Mask;

/// Refuse images above this many pixels (8192 x 8192; Talk2Car's are 1600 x 900): a
/// corrupt or hostile header must not make us reserve gigabytes before the data runs out.
const MAX_PIXELS: u64 = 1 << 26;
/// And above this many bytes of decoded rows: an image of `MAX_PIXELS` in the widest
/// format (RGBA at 16 bits, 8 bytes a pixel), so every image within the pixel bound reads.
const MAX_RAW_BYTES: usize = 8 << 26;

/// A mask PNG could not be read or written. Displays as `<file>: <problem>`, or
/// `PNG data: <problem>` for bytes that did not come from a file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", Origin(path.as_deref()))]
pub struct MaskPngError {
    /// The file involved, when there is one.
    pub path: Option<PathBuf>,
    pub kind: MaskPngErrorKind,
}

/// What went wrong, without the file name (that lives in [`MaskPngError::path`]).
#[derive(Debug, thiserror::Error)]
pub enum MaskPngErrorKind {
    #[error("not a PNG file (truncated or corrupt: {0})")]
    Corrupt(png::DecodingError),
    #[error("PNG palette image has no palette")]
    MissingPalette,
    #[error("image is {width} x {height}, too large for a mask (at most {MAX_PIXELS} pixels)")]
    TooLarge { width: u32, height: u32 },
    #[error(
        "mask is {width} x {height}, expected {expected_width} x {expected_height} (the image's size)"
    )]
    WrongSize {
        width: u32,
        height: u32,
        expected_width: u32,
        expected_height: u32,
    },
    #[error("cannot read the file: {0}")]
    Read(std::io::Error),
    #[error("cannot write the file: {0}")]
    Write(std::io::Error),
}

impl MaskPngError {
    fn new(path: Option<&Path>, kind: MaskPngErrorKind) -> Self {
        MaskPngError {
            path: path.map(Path::to_path_buf),
            kind,
        }
    }
}

struct Origin<'a>(Option<&'a Path>);

impl fmt::Display for Origin<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(p) => write!(f, "{}", p.display()),
            None => f.write_str("PNG data"),
        }
    }
}

/// Encodes `mask` as a 1-bit grayscale PNG. The same mask always gives the same bytes
/// (no timestamps or other metadata; fixed compression settings) for a given version of
/// the `png` and `fdeflate` crates; an upgrade may change them, and the masks' names.
///
/// # Panics
/// If the mask has zero width or height, which PNG cannot represent (masks are at an
/// image's size, and images are never empty).
pub fn encode_png(mask: &Mask) -> Vec<u8> {
    let (w, h) = (mask.width(), mask.height());
    assert!(w > 0 && h > 0, "a PNG cannot be {w} x {h}");
    let packed = pack_rows(mask);
    // Region masks compress to a few kB; noise stays near 1 bit per pixel.
    let mut out = Vec::with_capacity(packed.len() / 8 + 1024);
    let mut enc = Encoder::new(&mut out, w, h);
    enc.set_color(ColorType::Grayscale);
    enc.set_depth(BitDepth::One);
    // fdeflate's ultra-fast mode with the Up filter, which turns every row that repeats
    // the one above into zeros. Measured on the bench's 1600 x 900 road mask: 7.7 kB in
    // ~0.1 ms; no filter gives 25 kB, Adaptive 7.6 kB at twice the time, zlib level 1
    // 8 kB at six times the time.
    enc.set_compression(Compression::Fastest);
    enc.set_filter(Filter::Up);
    // Writing into a Vec cannot fail on I/O and the header is valid by construction
    // (non-zero size, 1-bit grayscale), so these only fail on a bug in this function.
    let mut writer = enc.write_header().expect("valid 1-bit grayscale header");
    writer
        .write_image_data(&packed)
        .expect("packed data matches the header's size");
    writer.finish().expect("finishing a PNG into memory");
    out
}

/// Packs 0/1 bytes into PNG rows, 8 pixels a byte, leftmost pixel in the high bit.
fn pack_rows(mask: &Mask) -> Vec<u8> {
    let w = mask.width() as usize;
    let row_bytes = w.div_ceil(8);
    let mut packed = vec![0u8; row_bytes * mask.height() as usize];
    for (y, out) in packed.chunks_exact_mut(row_bytes).enumerate() {
        let row = mask.row(y as u32);
        let mut chunks = row.chunks_exact(8);
        for (o, c) in out.iter_mut().zip(&mut chunks) {
            *o = pack8(u64::from_le_bytes(c.try_into().expect("chunk of 8")));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut last = [0u8; 8];
            last[..rest.len()].copy_from_slice(rest);
            out[row_bytes - 1] = pack8(u64::from_le_bytes(last));
        }
    }
    packed
}

/// Eight 0/1 bytes (little-endian in `x`) to one byte, byte 0 in bit 7: the multiply
/// shifts byte `i` into bit `63 - i` with no carries into the top byte.
#[inline]
fn pack8(x: u64) -> u8 {
    (x.wrapping_mul(0x8040_2010_0804_0201) >> 56) as u8
}

/// Decodes a mask PNG of any standard format; any non-zero sample is foreground (for
/// colour, any non-zero channel; a fully transparent pixel is background). Never panics
/// on bad input.
pub fn decode_png(bytes: &[u8]) -> Result<Mask, MaskPngError> {
    decode(bytes).map_err(|kind| MaskPngError::new(None, kind))
}

/// Reads and decodes a mask PNG file.
pub fn read_png_file(path: &Path) -> Result<Mask, MaskPngError> {
    let bytes = std::fs::read(path)
        .map_err(|e| MaskPngError::new(Some(path), MaskPngErrorKind::Read(e)))?;
    decode(&bytes).map_err(|kind| MaskPngError::new(Some(path), kind))
}

/// Reads a mask PNG file that must be `width x height` (its image's size). The size in
/// the header is checked before any pixel is decoded, so a small file claiming a huge
/// image costs nothing.
pub fn read_png_file_expecting(path: &Path, width: u32, height: u32) -> Result<Mask, MaskPngError> {
    let bytes = std::fs::read(path)
        .map_err(|e| MaskPngError::new(Some(path), MaskPngErrorKind::Read(e)))?;
    decode_sized(&bytes, Some((width, height))).map_err(|kind| MaskPngError::new(Some(path), kind))
}

/// Decodes mask PNG bytes that must be `width x height`, checking the header first.
pub fn decode_png_expecting(bytes: &[u8], width: u32, height: u32) -> Result<Mask, MaskPngError> {
    decode_sized(bytes, Some((width, height))).map_err(|kind| MaskPngError::new(None, kind))
}

/// Writes `mask` as a PNG file (a plain write; callers wanting atomicity write to a
/// temporary name and rename).
///
/// # Panics
/// As [`encode_png`], on a mask of zero width or height.
pub fn write_png_file(path: &Path, mask: &Mask) -> Result<(), MaskPngError> {
    std::fs::write(path, encode_png(mask))
        .map_err(|e| MaskPngError::new(Some(path), MaskPngErrorKind::Write(e)))
}

/// How the samples of one decoded row map to foreground.
enum RowFormat {
    /// 1-bit grayscale, the format we write: a byte-to-8-pixels table.
    Gray1,
    /// Samples of `bits` < 8 bits packed in bytes, or 8-bit palette indices; `fg[v]` says
    /// whether sample value `v` is foreground.
    Packed { bits: u8, fg: Box<[bool; 256]> },
    /// Whole-byte samples: `pixel_bytes` per pixel, of which the first `color_bytes`
    /// are colour (the rest alpha: a fully transparent pixel is background, whatever its
    /// colour).
    Bytes {
        pixel_bytes: usize,
        color_bytes: usize,
    },
}

fn decode(bytes: &[u8]) -> Result<Mask, MaskPngErrorKind> {
    decode_sized(bytes, None)
}

fn decode_sized(bytes: &[u8], expected: Option<(u32, u32)>) -> Result<Mask, MaskPngErrorKind> {
    // Identity transformations: we classify raw samples ourselves, which is cheaper than
    // expanding 1-bit rows to 8-bit gray first and handles palettes without expansion.
    let mut reader = Decoder::new(Cursor::new(bytes))
        .read_info()
        .map_err(MaskPngErrorKind::Corrupt)?;
    let info = reader.info();
    let (width, height) = (info.width, info.height);
    if let Some((ew, eh)) = expected
        && (width, height) != (ew, eh)
    {
        return Err(MaskPngErrorKind::WrongSize {
            width,
            height,
            expected_width: ew,
            expected_height: eh,
        });
    }
    if width as u64 * height as u64 > MAX_PIXELS {
        return Err(MaskPngErrorKind::TooLarge { width, height });
    }
    let format = row_format(info)?;
    let size = reader
        .output_buffer_size()
        .filter(|&n| n <= MAX_RAW_BYTES)
        .ok_or(MaskPngErrorKind::TooLarge { width, height })?;
    let mut raw = vec![0u8; size];
    // `next_frame` de-interlaces Adam7 for us; `finish` then checks the rest of the file
    // (CRCs, IEND), so a file cut short after its pixel data is still refused.
    let frame = reader
        .next_frame(&mut raw)
        .map_err(MaskPngErrorKind::Corrupt)?;
    reader.finish().map_err(MaskPngErrorKind::Corrupt)?;

    let w = width as usize;
    let mut data = vec![0u8; w * height as usize];
    for (src, out) in raw
        .chunks_exact(frame.line_size)
        .zip(data.chunks_exact_mut(w))
    {
        classify_row(&format, src, out);
    }
    Ok(Mask::from_vec(width, height, data).expect("buffer sized width * height"))
}

fn row_format(info: &png::Info) -> Result<RowFormat, MaskPngErrorKind> {
    let bits = info.bit_depth as u8;
    let sample_bytes = (bits as usize).div_ceil(8);
    Ok(match info.color_type {
        ColorType::Grayscale if bits == 1 => RowFormat::Gray1,
        ColorType::Grayscale if bits < 8 => RowFormat::Packed {
            bits,
            fg: Box::new(std::array::from_fn(|v| v != 0)),
        },
        ColorType::Indexed => {
            let palette = info
                .palette
                .as_deref()
                .ok_or(MaskPngErrorKind::MissingPalette)?;
            // An index past the palette's end reads as black, like most decoders.
            let fg = std::array::from_fn(|v| {
                palette
                    .get(3 * v..3 * v + 3)
                    .is_some_and(|rgb| rgb.iter().any(|&c| c > 0))
            });
            RowFormat::Packed {
                bits,
                fg: Box::new(fg),
            }
        }
        ColorType::Grayscale | ColorType::GrayscaleAlpha | ColorType::Rgb | ColorType::Rgba => {
            let color = match info.color_type {
                ColorType::Rgb | ColorType::Rgba => 3,
                _ => 1,
            };
            RowFormat::Bytes {
                pixel_bytes: info.color_type.samples() * sample_bytes,
                color_bytes: color * sample_bytes,
            }
        }
    })
}

/// Byte `b` of a 1-bit row as eight 0/1 pixels, first pixel in the low byte.
static GRAY1_EXPAND: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut i = 0;
        while i < 8 {
            t[b] |= (((b >> (7 - i)) & 1) as u64) << (8 * i);
            i += 1;
        }
        b += 1;
    }
    t
};

fn classify_row(format: &RowFormat, src: &[u8], out: &mut [u8]) {
    match format {
        RowFormat::Gray1 => {
            let full = out.len() / 8;
            let mut chunks = out.chunks_exact_mut(8);
            for (o, &b) in (&mut chunks).zip(src) {
                o.copy_from_slice(&GRAY1_EXPAND[b as usize].to_le_bytes());
            }
            let rest = chunks.into_remainder();
            if let Some(&b) = src.get(full) {
                let n = rest.len();
                rest.copy_from_slice(&GRAY1_EXPAND[b as usize].to_le_bytes()[..n]);
            }
        }
        RowFormat::Packed { bits, fg } => {
            let bits = *bits as usize;
            let per_byte = 8 / bits;
            let max = (1u16 << bits) - 1;
            for (x, o) in out.iter_mut().enumerate() {
                let byte = src[x / per_byte] as u16;
                let shift = 8 - bits * (x % per_byte + 1);
                *o = fg[((byte >> shift) & max) as usize] as u8;
            }
        }
        RowFormat::Bytes {
            pixel_bytes,
            color_bytes,
        } => {
            for (o, px) in out.iter_mut().zip(src.chunks_exact(*pixel_bytes)) {
                let (color, alpha) = px.split_at(*color_bytes);
                let opaque = alpha.is_empty() || alpha.iter().any(|&a| a > 0);
                *o = (opaque && color.iter().any(|&c| c > 0)) as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern(w: u32, h: u32) -> Mask {
        let mut m = Mask::new(w, h);
        for y in 0..h {
            for x in 0..w {
                m.set(x, y, (x * 7 + y * 3) % 5 < 2);
            }
        }
        m.take_dirty();
        m
    }

    /// Writes a PNG with the `png` crate in any format, for the decoder to read.
    fn png_of(w: u32, h: u32, color: ColorType, depth: BitDepth, data: &[u8]) -> Vec<u8> {
        png_with(w, h, color, depth, data, |_| {})
    }

    fn png_with(
        w: u32,
        h: u32,
        color: ColorType,
        depth: BitDepth,
        data: &[u8],
        setup: impl FnOnce(&mut Encoder<'_, &mut Vec<u8>>),
    ) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = Encoder::new(&mut out, w, h);
        enc.set_color(color);
        enc.set_depth(depth);
        setup(&mut enc);
        let mut wr = enc.write_header().unwrap();
        wr.write_image_data(data).unwrap();
        wr.finish().unwrap();
        out
    }

    #[test]
    fn pack8_matches_a_bit_by_bit_packing_for_every_byte() {
        for v in 0..=255u8 {
            let x = (0..8).fold(0u64, |acc, i| {
                acc | (((v >> (7 - i)) & 1) as u64) << (8 * i)
            });
            assert_eq!(pack8(x), v);
            assert_eq!(GRAY1_EXPAND[v as usize], x);
        }
    }

    #[test]
    fn round_trips_edge_sizes_and_contents() {
        let mut one_px = Mask::new(5, 4);
        one_px.set(4, 3, true);
        let mut full = Mask::new(13, 3);
        full.fill(true);
        let cases = [
            Mask::new(1, 1),
            Mask::new(13, 5),
            Mask::from_bytes(1, 1, &[1]).unwrap(),
            one_px,
            full,
            pattern(1, 17),
            pattern(17, 1),
            pattern(8, 8),
            pattern(9, 7),
            pattern(63, 31),
            pattern(64, 2),
        ];
        for mut m in cases {
            m.take_dirty();
            let bytes = encode_png(&m);
            assert_eq!(decode_png(&bytes).unwrap(), m, "{m:?}");
        }
    }

    #[test]
    fn writes_deterministic_1_bit_grayscale() {
        let m = pattern(33, 9);
        let a = encode_png(&m);
        assert_eq!(a, encode_png(&m.clone()));
        assert_eq!(&a[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&a[12..16], b"IHDR");
        assert_eq!((a[24], a[25]), (1, 0), "bit depth 1, grayscale");
    }

    #[test]
    #[should_panic(expected = "a PNG cannot be 0 x 3")]
    fn refuses_to_encode_a_zero_width_mask() {
        encode_png(&Mask::new(0, 3));
    }

    #[test]
    fn reads_8_and_16_bit_gray_with_any_positive_value_as_foreground() {
        let m = decode_png(&png_of(
            4,
            1,
            ColorType::Grayscale,
            BitDepth::Eight,
            &[0, 255, 1, 0],
        ))
        .unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 1, 0]);
        // 16-bit: a value of 1 lives in the low byte only.
        let data = [0, 0, 0, 1, 1, 0, 255, 255];
        let m = decode_png(&png_of(
            4,
            1,
            ColorType::Grayscale,
            BitDepth::Sixteen,
            &data,
        ))
        .unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 1, 1]);
    }

    #[test]
    fn reads_2_and_4_bit_gray() {
        // 2-bit: pixels 0,1,2,3 | 0,0,0,2 -> 5 pixels wide uses two bytes.
        let m = decode_png(&png_of(
            5,
            1,
            ColorType::Grayscale,
            BitDepth::Two,
            &[0b00011011, 0b10000000],
        ))
        .unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 1, 1, 1]);
        let m = decode_png(&png_of(
            3,
            1,
            ColorType::Grayscale,
            BitDepth::Four,
            &[0x0f, 0x00],
        ))
        .unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 0]);
    }

    #[test]
    fn colour_counts_any_channel_and_a_transparent_pixel_is_background() {
        let ga = [0, 255, 7, 255, 255, 0];
        let m = decode_png(&png_of(
            3,
            1,
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            &ga,
        ))
        .unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 0]);
        let rgb = [0, 0, 0, 0, 0, 9, 200, 0, 0];
        let m = decode_png(&png_of(3, 1, ColorType::Rgb, BitDepth::Eight, &rgb)).unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 1]);
        // Opaque black, faint green, transparent white (a cut-out left by an editor).
        let rgba = [0, 0, 0, 255, 0, 1, 0, 1, 255, 255, 255, 0];
        let m = decode_png(&png_of(3, 1, ColorType::Rgba, BitDepth::Eight, &rgba)).unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 0]);
        // 16-bit RGB: only the blue channel's low byte is set in the second pixel.
        let rgb16 = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1];
        let m = decode_png(&png_of(2, 1, ColorType::Rgb, BitDepth::Sixteen, &rgb16)).unwrap();
        assert_eq!(m.as_bytes(), &[0, 1]);
    }

    #[test]
    fn palette_entries_are_judged_by_their_colour() {
        let palette = [0, 0, 0, 255, 0, 0, 0, 0, 0, 0, 0, 3];
        for (depth, data) in [
            (BitDepth::Eight, vec![0u8, 1, 2, 3, 9]),
            (BitDepth::Four, vec![0x01, 0x23, 0x90]),
        ] {
            let bytes = png_with(5, 1, ColorType::Indexed, depth, &data, |e| {
                e.set_palette(palette.to_vec())
            });
            // Index 9 is past the palette's end: black.
            assert_eq!(decode_png(&bytes).unwrap().as_bytes(), &[0, 1, 0, 1, 0]);
        }
    }

    #[test]
    fn reads_adam7_interlaced() {
        // `pattern(11, 7)` written by ImageMagick (`convert -interlace PNG`, 1-bit gray);
        // the png crate cannot write interlaced files.
        const INTERLACED: &[u8] = &[
            137, 80, 78, 71, 13, 10, 26, 10, 0, 0, 0, 13, 73, 72, 68, 82, 0, 0, 0, 11, 0, 0, 0, 7,
            1, 0, 0, 0, 1, 129, 18, 186, 102, 0, 0, 0, 38, 73, 68, 65, 84, 8, 215, 99, 56, 192,
            192, 192, 224, 192, 160, 192, 208, 192, 112, 132, 193, 128, 33, 1, 136, 37, 24, 58, 24,
            188, 28, 24, 130, 26, 24, 166, 44, 0, 0, 86, 81, 6, 85, 49, 78, 207, 167, 0, 0, 0, 0,
            73, 69, 78, 68, 174, 66, 96, 130,
        ];
        assert_eq!(INTERLACED[28], 1, "interlace method: Adam7");
        assert_eq!(decode_png(INTERLACED).unwrap(), pattern(11, 7));
    }

    #[test]
    fn garbage_and_every_truncation_are_errors_not_panics() {
        assert!(decode_png(&[]).is_err());
        assert!(decode_png(b"definitely not a png").is_err());
        let bytes = encode_png(&pattern(40, 30));
        for len in 0..bytes.len() {
            let err = decode_png(&bytes[..len]).unwrap_err();
            assert!(
                matches!(err.kind, MaskPngErrorKind::Corrupt(_)),
                "{len}: {err}"
            );
        }
        // Flipping any byte breaks a CRC, the zlib checksum or the structure.
        for i in 8..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x55;
            assert!(decode_png(&bad).is_err(), "flip at {i}");
        }
    }

    #[test]
    fn huge_declared_sizes_are_refused_before_allocating() {
        let bytes = encode_png(&pattern(4, 4));
        // Patch IHDR to 65535 x 65535 and fix its CRC so only the size is wrong.
        let mut bad = bytes.clone();
        bad[16..24].copy_from_slice(&[0, 0, 255, 255, 0, 0, 255, 255]);
        let crc = crc32(&bad[12..29]);
        bad[29..33].copy_from_slice(&crc.to_be_bytes());
        let err = decode_png(&bad).unwrap_err();
        assert!(
            matches!(err.kind, MaskPngErrorKind::TooLarge { .. }),
            "{err}"
        );
    }

    /// The bound is inclusive, in every format: an 8192 x 8192 RGB image at 16 bits (6
    /// bytes a pixel) has exactly `MAX_PIXELS` pixels and reads.
    #[test]
    fn an_image_of_exactly_the_most_pixels_reads_in_a_wide_format() {
        let side = 8192u32;
        assert_eq!(side as u64 * side as u64, MAX_PIXELS);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("wide.png");
        let mut enc = Encoder::new(std::fs::File::create(&path).unwrap(), side, side);
        enc.set_color(ColorType::Rgb);
        enc.set_depth(BitDepth::Sixteen);
        enc.set_compression(Compression::Fast);
        let mut w = enc.write_header().unwrap().into_stream_writer().unwrap();
        let mut row = vec![0u8; side as usize * 6];
        row[..6].copy_from_slice(&[0, 0, 0, 0, 1, 0]);
        for _ in 0..side {
            std::io::Write::write_all(&mut w, &row).unwrap();
        }
        w.finish().unwrap();
        let m = read_png_file(&path).unwrap();
        assert_eq!((m.width(), m.height()), (side, side));
        assert_eq!(m.count_foreground(), side as u64);
    }

    fn crc32(data: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn file_errors_name_the_file_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("gt.png");
        write_png_file(&good, &pattern(8, 4)).unwrap();
        assert_eq!(read_png_file_expecting(&good, 8, 4).unwrap(), pattern(8, 4));

        let err = read_png_file_expecting(&good, 16, 9).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "{}: mask is 8 x 4, expected 16 x 9 (the image's size)",
                good.display()
            )
        );

        let bad = dir.path().join("a.png");
        std::fs::write(&bad, b"\x89PNG\r\n\x1a\nshort").unwrap();
        let msg = read_png_file(&bad).unwrap_err().to_string();
        assert!(
            msg.starts_with(&format!(
                "{}: not a PNG file (truncated or corrupt: ",
                bad.display()
            )),
            "{msg}"
        );

        let missing = dir.path().join("missing.png");
        let msg = read_png_file(&missing).unwrap_err().to_string();
        assert!(
            msg.starts_with(&format!("{}: cannot read the file: ", missing.display())),
            "{msg}"
        );

        let msg = decode_png(b"nope").unwrap_err().to_string();
        assert!(msg.starts_with("PNG data: not a PNG file"), "{msg}");
    }
}
