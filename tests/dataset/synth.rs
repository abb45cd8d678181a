//! The synthetic scene generator: determinism, region validity, and the files it writes
//! (official Talk2Car format, RNR layout). Small images keep debug builds fast.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use regseg_synth as synth;
use regseg_synth::{STANDARD, Split, SynthConfig, render_scene};
use serde_json::Value;

const W: u32 = 480;
const H: u32 = 270;

fn config(split: Split, seed: u64, scenes: usize) -> SynthConfig {
    SynthConfig {
        scenes,
        seed,
        width: W,
        height: H,
        split,
        overlays: false,
        roughness: None,
    }
}

fn files_under(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

fn read_json(p: &Path) -> Value {
    serde_json::from_slice(&fs::read(p).unwrap()).unwrap()
}

fn is_token(v: &Value) -> bool {
    v.as_str()
        .is_some_and(|s| s.len() == 32 && s.bytes().all(|b| b.is_ascii_hexdigit()))
}

#[test]
fn same_seed_writes_byte_identical_files() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let cfg = SynthConfig {
        overlays: true,
        ..config(Split::Val, 11, 4)
    };
    synth::generate(&cfg, a.path()).unwrap();
    synth::generate(&cfg, b.path()).unwrap();
    let (fa, fb) = (files_under(a.path()), files_under(b.path()));
    assert_eq!(fa, fb);
    assert!(fa.len() > 10, "{fa:?}");
    for f in &fa {
        assert!(
            fs::read(a.path().join(f)).unwrap() == fs::read(b.path().join(f)).unwrap(),
            "{} differs between two runs",
            f.display()
        );
    }
    synth::generate(&config(Split::Val, 12, 4), c.path()).unwrap();
    let name = Path::new("val_commands.json");
    assert_ne!(
        fs::read(a.path().join(name)).unwrap(),
        fs::read(c.path().join(name)).unwrap()
    );
}

/// Regions: non-empty, on the road surface, different for different referred objects; boxes
/// inside the image; every category shows up over a few dozen scenes.
fn check_scenes(seed: u64, count: u64, size: (u32, u32), seen: &mut BTreeSet<&'static str>) {
    for i in 0..count {
        let s = render_scene(seed, i, size);
        assert_eq!(s.rgb.len(), (size.0 * size.1 * 3) as usize);
        assert!(
            (2..=5).contains(&s.commands.len()),
            "scene {i}: {} commands",
            s.commands.len()
        );
        for c in &s.commands {
            seen.insert(c.category.id());
            let (r, road) = (&c.region, &s.road);
            assert!(
                r.count_foreground() > 0,
                "scene {i}: empty region for {:?}",
                c.command
            );
            let off_road = r
                .as_bytes()
                .iter()
                .zip(road.as_bytes())
                .filter(|(m, rd)| **m != 0 && **rd == 0)
                .count();
            assert_eq!(
                off_road, 0,
                "scene {i}: {:?} has pixels off the road",
                c.command
            );
            let [x, y, w, h] = c.object.box_2d;
            assert!(
                w > 0 && h > 0 && x + w <= size.0 && y + h <= size.1,
                "{:?}",
                c.object
            );
        }
        for (k, a) in s.commands.iter().enumerate() {
            for b in &s.commands[k + 1..] {
                assert_ne!(a.command, b.command, "scene {i}: repeated command");
                if a.object.box_token != b.object.box_token {
                    assert!(
                        a.region.as_bytes() != b.region.as_bytes(),
                        "scene {i}: {:?} and {:?} share a region",
                        a.command,
                        b.command
                    );
                }
            }
        }
    }
}

#[test]
fn regions_are_valid_and_all_categories_occur() {
    let mut seen = BTreeSet::new();
    check_scenes(5, 48, (W, H), &mut seen);
    let all: BTreeSet<&str> = synth::CATEGORIES.iter().map(|c| c.id()).collect();
    assert_eq!(seen, all);
}

#[test]
fn regions_are_valid_at_full_resolution() {
    check_scenes(9, 3, (1600, 900), &mut BTreeSet::new());
}

/// Rotation matrix of a quaternion (w, x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| {
            x.as_f64()
                .or_else(|| x.as_str().and_then(|s| s.parse().ok()))
                .unwrap()
        })
        .collect()
}

#[test]
fn official_format_and_rnr_layout_are_complete() {
    let dir = tempfile::tempdir().unwrap();
    let summary = synth::generate(&config(Split::Val, 3, 5), dir.path()).unwrap();
    let root = dir.path();
    let cam = read_json(&root.join("camera.json"));
    let f = |k: &str| cam[k].as_f64().unwrap();
    let (fx, fy, cx, cy) = (f("fx"), f("fy"), f("cx"), f("cy"));
    assert_eq!(
        (cam["width"].as_u64(), cam["height"].as_u64()),
        (Some(W as u64), Some(H as u64))
    );
    assert!(f("camera_height_m") > 1.0);

    let t2c = read_json(&root.join("val_commands.json"));
    let scenes = t2c["scene_tokens"].as_array().unwrap();
    assert_eq!(scenes.len(), 5);
    assert!(scenes.iter().all(is_token));
    let records = t2c["commands"].as_array().unwrap();
    assert_eq!(records.len(), summary.commands);
    let classes = [
        "vehicle.car",
        "vehicle.truck",
        "vehicle.bus.rigid",
        "human.pedestrian.adult",
        "movable_object.pushable_pullable",
        "movable_object.trafficcone",
    ];
    let ids: Vec<&str> = synth::CATEGORIES.iter().map(|c| c.id()).collect();
    let mut tokens = BTreeSet::new();
    for (idx, r) in records.iter().enumerate() {
        for key in [
            "scene_token",
            "sample_token",
            "box_token",
            "command_token",
            "command",
            "obj_name",
            "t2c_img",
            "2d_box",
            "translation",
            "size",
            "rotation",
            "synth_category",
        ] {
            assert!(r.get(key).is_some(), "record {idx} lacks {key}");
        }
        for key in ["scene_token", "sample_token", "box_token", "command_token"] {
            assert!(is_token(&r[key]), "record {idx}: {key} = {}", r[key]);
        }
        assert!(tokens.insert(r["command_token"].as_str().unwrap().to_string()));
        assert!(!r["command"].as_str().unwrap().is_empty());
        assert!(classes.contains(&r["obj_name"].as_str().unwrap()));
        assert!(ids.contains(&r["synth_category"].as_str().unwrap()));
        let img = r["t2c_img"].as_str().unwrap();
        assert_eq!(img, format!("img_val_{idx}.jpg"));
        let decoded = image::open(root.join("imgs").join(img)).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (W, H));

        // 2-D box: ints, inside the image, and the projection of the 3-D box.
        let b: Vec<u64> = r["2d_box"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(b.len(), 4);
        assert!(b[2] > 0 && b[3] > 0 && b[0] + b[2] <= W as u64 && b[1] + b[3] <= H as u64);
        assert!(
            r["rotation"]
                .as_array()
                .unwrap()
                .iter()
                .all(Value::is_string)
        );
        let (t, s, q) = (
            nums(&r["translation"]),
            nums(&r["size"]),
            nums(&r["rotation"]),
        );
        assert_eq!((t.len(), s.len(), q.len()), (3, 3, 4));
        assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(s.iter().all(|&v| v > 0.0));
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for corner in 0..8 {
            // Local box: length along x, width along y, height along z.
            let sg = |bit: usize| if corner & bit == 0 { -0.5 } else { 0.5 };
            let local = [sg(1) * s[1], sg(2) * s[0], sg(4) * s[2]];
            let p = rotate([q[0], q[1], q[2], q[3]], local);
            let (px, py, pz) = (t[0] + p[0], t[1] + p[1], t[2] + p[2]);
            let (u, v) = (cx + fx * px / pz, cy + fy * py / pz);
            (x0, y0, x1, y1) = (x0.min(u), y0.min(v), x1.max(u), y1.max(v));
        }
        let (x0, y0) = (x0.max(0.0), y0.max(0.0));
        let (x1, y1) = (x1.min(W as f64), y1.min(H as f64));
        for (got, want) in [
            (b[0] as f64, x0),
            (b[1] as f64, y0),
            ((b[0] + b[2]) as f64, x1),
            ((b[1] + b[3]) as f64, y1),
        ] {
            assert!(
                (got - want).abs() <= 1.5,
                "record {idx}: 2d_box {b:?} vs projected {x0},{y0},{x1},{y1}"
            );
        }
    }

    let rnr = read_json(&root.join("talk2car_w_rpn_no_duplicates.json"));
    let val = rnr["val"].as_object().unwrap();
    assert_eq!(val.len(), records.len());
    for (idx, r) in records.iter().enumerate() {
        let e = &val[&idx.to_string()];
        assert_eq!(e["img"], r["t2c_img"]);
        assert_eq!(e["command"], r["command"]);
        assert_eq!(e["command_token"], r["command_token"]);
        assert_eq!(e["referred_object"], r["2d_box"]);
        assert_eq!(e["centernet"], Value::Array(Vec::new()));
        let mask =
            image::open(root.join("masks").join(format!("gt_img_ann_val_{idx}.png"))).unwrap();
        assert_eq!(mask.color(), image::ColorType::L8);
        let mask = mask.into_luma8();
        assert_eq!(mask.dimensions(), (W, H));
        assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
        assert!(mask.pixels().any(|p| p.0[0] == 255));
    }
    assert!(!root.join("talk2car_test.json").exists());
}

#[test]
fn test_split_writes_the_regseg_test_index_with_tokens() {
    let dir = tempfile::tempdir().unwrap();
    let summary = synth::generate(&config(Split::Test, 4, 2), dir.path()).unwrap();
    let root = dir.path();
    let index = read_json(&root.join("talk2car_test.json"));
    let test = index["test"].as_object().unwrap();
    assert_eq!(test.len(), summary.commands);
    let records = read_json(&root.join("test_commands.json"));
    for (idx, r) in records["commands"].as_array().unwrap().iter().enumerate() {
        let e = &test[&idx.to_string()];
        assert_eq!(e["img"], format!("img_test_{idx}.jpg").as_str());
        assert_eq!(e["command"], r["command"]);
        assert_eq!(e["command_token"], r["command_token"]);
        assert!(
            root.join("masks")
                .join(format!("gt_img_ann_test_{idx}.png"))
                .exists()
        );
    }
    assert!(!root.join("talk2car_w_rpn_no_duplicates.json").exists());
}

#[test]
fn unusable_sizes_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = SynthConfig {
        width: 10,
        height: 5,
        ..config(Split::Train, 0, 1)
    };
    assert!(synth::generate(&tiny, dir.path()).is_err());
}

#[test]
fn standard_splits_use_disjoint_seeds_and_folders() {
    let seeds: BTreeSet<u64> = STANDARD.iter().map(|s| s.seed).collect();
    let dirs: BTreeSet<&str> = STANDARD.iter().map(|s| s.dir).collect();
    assert_eq!((seeds.len(), dirs.len()), (3, 3));
    let splits: Vec<Split> = STANDARD.iter().map(|s| s.split).collect();
    assert_eq!(splits, [Split::Train, Split::Val, Split::Test]);
}
