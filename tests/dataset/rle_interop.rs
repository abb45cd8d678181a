//! COCO RLE interoperability with the real pycocotools, both ways: pycocotools decodes
//! our RLE (string and list forms) to the same masks, and its encoding of each mask is
//! the very string we produce and decodes here to the same mask, with the same area and
//! bbox. The Python side is `tests/interop/rle_pycocotools.py`, run with `REGSEG_PYTHON`
//! or the project's `.venv` (made by `./dev setup`).

use std::path::Path;
use std::process::Command;

use regseg_core::mask::Mask;
use regseg_core::rle::{self, Rle};
use regseg_core::rng::Rng;
use serde_json::{Value, json};

use crate::common::python;

fn mask(w: u32, h: u32, mut f: impl FnMut(u32, u32) -> bool) -> Mask {
    let mut bytes = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            bytes.push(f(x, y) as u8);
        }
    }
    Mask::from_vec(w, h, bytes).expect("w * h bytes")
}

fn cases() -> Vec<(String, Mask)> {
    let mut rng = Rng::new(7);
    let (w, h) = (1600, 900);
    let mut cases: Vec<(String, Mask)> = vec![
        ("empty_1x1".into(), Mask::new(1, 1)),
        ("full_1x1".into(), mask(1, 1, |_, _| true)),
        ("zero_height".into(), Mask::new(5, 0)),
        ("zero_width".into(), Mask::new(0, 5)),
        ("empty".into(), Mask::new(w, h)),
        ("full".into(), mask(w, h, |_, _| true)),
        ("first_pixel".into(), mask(w, h, |x, y| (x, y) == (0, 0))),
        (
            "last_pixel".into(),
            mask(w, h, |x, y| (x, y) == (w - 1, h - 1)),
        ),
        (
            "middle_pixel".into(),
            mask(37, 23, |x, y| (x, y) == (18, 11)),
        ),
        ("one_column".into(), mask(w, h, |x, _| x == 813)),
        ("last_column".into(), mask(40, 30, |x, _| x == 39)),
        ("one_row".into(), mask(w, h, |_, y| y == 450)),
        ("noise".into(), mask(w, h, |_, _| rng.chance(0.5))),
        ("sparse_noise".into(), mask(w, h, |_, _| rng.chance(0.01))),
        ("tall_1_wide".into(), mask(1, h, |_, _| rng.chance(0.3))),
        ("wide_1_tall".into(), mask(w, 1, |_, _| rng.chance(0.3))),
        ("checkerboard".into(), mask(63, 47, |x, y| (x + y) % 2 == 0)),
        ("vertical_stripes".into(), mask(64, 48, |x, _| x % 3 == 0)),
        ("horizontal_stripes".into(), mask(65, 49, |_, y| y % 4 < 2)),
        (
            "diagonal_band".into(),
            mask(200, 150, |x, y| x.abs_diff(y) < 10),
        ),
        (
            "road".into(),
            mask(w, h, |x, y| {
                let (x, y) = (x as i64, y as i64);
                y >= 450 && 3 * x > 1950 - 4 * (y - 450) && 3 * x < 2850 + 4 * (y - 450)
            }),
        ),
        (
            "ring".into(),
            mask(301, 211, |x, y| {
                let d = (x as i64 - 150).pow(2) + (y as i64 - 105).pow(2);
                (40 * 40..90 * 90).contains(&d)
            }),
        ),
    ];
    for i in 0..12 {
        let (w, h) = (
            1 + (rng.next_u64() % 70) as u32,
            1 + (rng.next_u64() % 70) as u32,
        );
        let p = (rng.next_u64() % 101) as f64 / 100.0;
        cases.push((
            format!("random_{i}_{w}x{h}"),
            mask(w, h, |_, _| rng.chance(p)),
        ));
    }
    cases
}

#[test]
fn pycocotools_reads_ours_and_we_read_theirs() {
    let python = python();
    let dir = tempfile::tempdir().expect("temp dir");
    let cases = cases();

    let mut manifest = Vec::new();
    let mut ours = Vec::new();
    for (i, (name, m)) in cases.iter().enumerate() {
        let file = format!("{i}.u8");
        std::fs::write(dir.path().join(&file), m.as_bytes()).expect("write mask");
        let r = rle::encode(m);
        manifest.push(json!({
            "name": name,
            "height": m.height(),
            "width": m.width(),
            "mask_file": file,
            "rle": r.to_json(true),
            "rle_list": r.to_json(false),
        }));
        ours.push(r);
    }
    std::fs::write(
        dir.path().join("cases.json"),
        serde_json::to_vec(&manifest).expect("json"),
    )
    .expect("write cases");

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/rle_pycocotools.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(dir.path())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "{} failed ({}); if pycocotools is missing, run `./dev setup`:\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );

    let results: Vec<Value> = serde_json::from_slice(
        &std::fs::read(dir.path().join("results.json")).expect("results.json"),
    )
    .expect("results are JSON");
    assert_eq!(results.len(), cases.len());

    for (((name, m), r), res) in cases.iter().zip(&ours).zip(&results) {
        assert_eq!(res["name"], name.as_str());
        // pycocotools reads ours.
        assert_eq!(
            res["string_decodes_to_mask"], true,
            "{name}: our string, their decode"
        );
        assert_eq!(
            res["list_decodes_to_mask"], true,
            "{name}: our list, their decode"
        );
        let theirs_from_list = res["list_as_string"].as_str().expect("string");
        assert_eq!(
            theirs_from_list,
            r.to_string_counts(),
            "{name}: list to string"
        );

        // We read theirs, and it is exactly ours.
        let theirs = json!({ "size": res["size"], "counts": res["counts"] });
        let parsed = Rle::from_json(&theirs).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&parsed, r, "{name}: their counts vs ours");
        assert_eq!(
            res["counts"].as_str(),
            Some(r.to_string_counts().as_str()),
            "{name}: their string vs ours"
        );
        assert_eq!(
            &rle::decode(&parsed).expect("decode"),
            m,
            "{name}: their RLE, our decode"
        );
        assert_eq!(res["area"].as_u64(), Some(r.area()), "{name}: area");
        let bbox: Vec<f64> = res["bbox"]
            .as_array()
            .expect("bbox")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        assert_eq!(bbox, r.bbox(), "{name}: bbox");
    }
}
