//! Property tests of the mask codecs: PNG and COCO RLE round trips on random masks, the
//! RLE encoder against a pixel-by-pixel reference, and no panics on damaged input.

use proptest::prelude::*;
use regseg_core::mask::Mask;
use regseg_core::mask_png::{decode_png, encode_png};
use regseg_core::rle::{self, Rle};

/// Masks up to 64 x 64 (`min` may be 0 for RLE, which allows empty sizes): uniform noise
/// of any density, or alternating runs laid along rows or along columns, which is what
/// real region masks look like and what exercises run boundaries across columns.
fn masks(min: u32) -> impl Strategy<Value = Mask> {
    (min..=64u32, min..=64u32).prop_flat_map(|(w, h)| {
        let n = (w * h) as usize;
        let noise = (0.0..=1.0f64)
            .prop_flat_map(move |p| proptest::collection::vec(proptest::bool::weighted(p), n))
            .prop_map(move |bits| from_bits(w, h, bits.into_iter()));
        let runs = (
            any::<bool>(),
            any::<bool>(),
            proptest::collection::vec(1usize..=80, 1..=60),
        )
            .prop_map(move |(first, by_column, lens)| {
                let mut bits = Vec::with_capacity(n);
                let mut v = first;
                // Every run is at least 1 long, so this ends.
                for len in lens.iter().cycle() {
                    bits.extend(std::iter::repeat_n(v, *len));
                    v = !v;
                    if bits.len() >= n {
                        break;
                    }
                }
                bits.resize(n, v);
                if by_column {
                    // Lay the sequence down column by column, as RLE reads it.
                    let mut m = Mask::new(w, h);
                    for (i, b) in bits.into_iter().enumerate() {
                        m.set(i as u32 / h, i as u32 % h, b);
                    }
                    m.take_dirty();
                    m
                } else {
                    from_bits(w, h, bits.into_iter())
                }
            });
        prop_oneof![noise, runs]
    })
}

fn from_bits(w: u32, h: u32, bits: impl Iterator<Item = bool>) -> Mask {
    Mask::from_vec(w, h, bits.map(u8::from).collect()).expect("w * h bits")
}

/// pycocotools' `rleEncode`, pixel by pixel in column-major order.
fn reference_counts(m: &Mask) -> Vec<u32> {
    let (mut counts, mut prev, mut run) = (Vec::new(), false, 0u32);
    for x in 0..m.width() {
        for y in 0..m.height() {
            if m.get(x, y) != prev {
                counts.push(run);
                run = 0;
                prev = !prev;
            }
            run += 1;
        }
    }
    counts.push(run);
    counts
}

/// The true bounding box `[x, y, w, h]`, or zeros for an empty mask.
fn reference_bbox(m: &Mask) -> [f64; 4] {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for y in 0..m.height() {
        for x in 0..m.width() {
            if m.get(x, y) {
                let (x0, y0, x1, y1) = b.unwrap_or((x, y, x, y));
                b = Some((x0.min(x), y0.min(y), x1.max(x), y1.max(y)));
            }
        }
    }
    b.map_or([0.0; 4], |(x0, y0, x1, y1)| {
        [
            x0 as f64,
            y0 as f64,
            (x1 - x0 + 1) as f64,
            (y1 - y0 + 1) as f64,
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn png_round_trips(m in masks(1)) {
        let bytes = encode_png(&m);
        prop_assert_eq!(&bytes, &encode_png(&m), "encoding is deterministic");
        prop_assert_eq!(decode_png(&bytes).unwrap(), m);
    }

    #[test]
    fn rle_matches_reference_and_round_trips(m in masks(0)) {
        let r = rle::encode(&m);
        prop_assert_eq!((r.height, r.width), (m.height(), m.width()));
        prop_assert_eq!(&r.counts, &reference_counts(&m));
        prop_assert_eq!(&rle::decode(&r).unwrap(), &m);
        prop_assert_eq!(r.area(), m.count_foreground());
        prop_assert_eq!(r.bbox(), reference_bbox(&m));

        let s = r.to_string_counts();
        prop_assert!(s.bytes().all(|b| (b'0'..=b'o').contains(&b)));
        prop_assert_eq!(&Rle::from_string_counts(r.height, r.width, &s).unwrap(), &r);
        for compressed in [true, false] {
            let json = serde_json::to_string(&r.to_json(compressed)).unwrap();
            let back: serde_json::Value = serde_json::from_str(&json).unwrap();
            prop_assert_eq!(&Rle::from_json(&back).unwrap(), &r);
        }
    }

    /// Arbitrary run lists (not only canonical ones: empty runs, big counts) survive the
    /// string form.
    #[test]
    fn any_counts_round_trip_through_the_string_form(
        counts in proptest::collection::vec(prop_oneof![0u32..4, any::<u32>()], 0..40)
    ) {
        let total: u64 = counts.iter().map(|&c| c as u64).sum();
        // Pick a size whose pixel count is the sum, as the parser checks it.
        let (h, w) = match u32::try_from(total) {
            Ok(t) => (t, 1),
            Err(_) => return Ok(()),
        };
        let r = Rle { height: h, width: w, counts };
        prop_assert_eq!(Rle::from_string_counts(h, w, &r.to_string_counts()).unwrap(), r);
    }

    #[test]
    fn rle_parsers_never_panic(s in "[0-o]{0,30}|\\PC{0,30}", h in 0u32..50, w in 0u32..50) {
        if let Ok(r) = Rle::from_string_counts(h, w, &s) {
            prop_assert_eq!(rle::decode(&r).unwrap().as_bytes().len(), (h * w) as usize);
        }
    }

    #[test]
    fn damaged_pngs_never_panic(
        m in masks(1),
        cut in any::<prop::sample::Index>(),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..4),
    ) {
        let mut bytes = encode_png(&m);
        for (at, x) in flips {
            let i = at.index(bytes.len());
            bytes[i] ^= x;
        }
        let cut = cut.index(bytes.len() + 1);
        // Any outcome but a panic is fine; intact data must still decode to the mask.
        if let Ok(back) = decode_png(&bytes[..cut]) {
            prop_assert_eq!((back.width(), back.height()), (m.width(), m.height()));
        }
    }
}
