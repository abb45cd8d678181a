//! `regseg export`: the RNR round trip through import, pycocotools on the RefCOCO files,
//! byte-identical re-exports, `--verify`, and the bad cases (foreign files, a target that
//! cannot be created, missing images, a killed export, a write error).
//!
//! The Python side (`tests/interop/export_loaders.py`) runs with `REGSEG_PYTHON` or the
//! project's `.venv` (made by `./dev setup`, with pycocotools and numpy).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Project, ProjectFile, Role};
use regseg_core::sample::{Box2d, Proposal, Sample, Split};
use regseg_workflow::export::manifest::MANIFEST_FILE;
use regseg_workflow::export::verify::{VerifyStatus, verify};
use regseg_workflow::export::{
    self, ExportError, ExportOptions, Format, ImageMode, Include, IndexMode, Progress,
};
use regseg_workflow::{Source, Verdict, Workflow};
use serde_json::Value;

use crate::common::{self, python};

/// Runs `export_loaders.py MODE DIR` and returns its results, by command token.
fn loaders(mode: &str, dir: &Path) -> BTreeMap<String, Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/export_loaders.py");
    let result = dir.with_extension(format!("{mode}.json"));
    let out = Command::new(python())
        .arg(&script)
        .arg(mode)
        .arg(dir)
        .arg(&result)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{} {mode} failed ({}):\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&fs::read(&result).expect("results")).expect("results are JSON")
}

fn regseg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(args)
        .output()
        .expect("run regseg")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// numpy.packbits of a mask, row-major, most significant bit first, then SHA-256.
fn mask_digest(m: &Mask) -> String {
    let mut packed = vec![0u8; m.as_bytes().len().div_ceil(8)];
    for (i, &v) in m.as_bytes().iter().enumerate() {
        if v != 0 {
            packed[i / 8] |= 0x80 >> (i % 8);
        }
    }
    regseg_core::mask_store::sha256_hex(&packed)
}

/// A road-like region that differs per sample, plus one pixel so no two masks are equal.
fn road(w: u32, h: u32, i: u32) -> Mask {
    let mut m = Mask::new(w, h);
    for y in h / 2..h {
        let spread = (y - h / 2) * 2 / 3 + i % 5;
        let mid = w / 2 + (i % 7);
        let (x0, x1) = (mid.saturating_sub(spread), (mid + spread).min(w));
        if x1 > x0 {
            m.fill_span(y, x0, x1, true);
        }
    }
    m.set(i % w, (i * 3) % (h / 2), true);
    m.take_dirty();
    m
}

fn write_jpeg(path: &Path, w: u32, h: u32, seed: u32) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 4 + seed * 40) as u8, (y * 5) as u8, (seed * 70) as u8])
    });
    img.save_with_format(path, image::ImageFormat::Jpeg)
        .expect("write jpeg");
}

const W: u32 = 64;
const H: u32 = 48;

/// A small project with every split, several review histories, two image folders.
struct Fixture {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    root: PathBuf,
    /// Accepted samples: token -> mask.
    accepted: BTreeMap<String, Mask>,
}

fn token(split: Split, i: u32) -> String {
    match split {
        Split::RegsegTest => format!("regseg_test_{i}"),
        _ => format!(
            "{:08x}{:024x}",
            split as u32 + 1,
            i as u64 * 0x9e37_79b9 + 7
        ),
    }
}

fn fixture() -> Fixture {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().to_path_buf();
    let root = dir.join("project");
    let commands = [
        "park behind the red van",
        "follow the white car, then \"stop\" near it",
        "turn left after the bus",
        "switch to the left lane behind the truck",
    ];
    let mut samples = Vec::new();
    let mut n = 0u32;
    for (split, count) in [
        (Split::Train, 5),
        (Split::Val, 4),
        (Split::Test, 2),
        (Split::RegsegTest, 3),
    ] {
        for i in 0..count {
            let command = commands[n as usize % commands.len()].to_string();
            let (image, image_root) = match split {
                Split::RegsegTest => (format!("img_test_{i}.jpg"), Some("regseg_test".into())),
                _ => (format!("img_{split}_{i}.jpg"), None),
            };
            samples.push(Sample {
                image_root,
                image_size: Some([W, H]),
                box2d: (!(split == Split::RegsegTest && i == 0)).then_some(Box2d {
                    x: 4.0 + i as f64,
                    y: 5.5,
                    w: 10.25,
                    h: 7.0,
                }),
                object_class: Some("vehicle.car".into()),
                // Release indices, except one new train sample.
                rnr_index: (split != Split::Test && !(split == Split::Train && i == 4))
                    .then_some(i),
                proposals: if split == Split::Train && i == 0 {
                    vec![Proposal {
                        bbox: Box2d {
                            x: 1.0,
                            y: 2.0,
                            w: 3.0,
                            h: 4.0,
                        },
                        score: 0.875,
                    }]
                } else {
                    vec![]
                },
                ..Sample::new(token(split, i), split, image, command)
            });
            n += 1;
        }
    }
    for (k, smp) in samples.iter().enumerate() {
        let folder = match smp.split {
            Split::RegsegTest => "images-regseg-test",
            _ => "images",
        };
        write_jpeg(&dir.join(folder).join(&smp.image), W, H, k as u32);
    }
    let file = ProjectFile {
        image_roots: BTreeMap::from([
            ("main".to_string(), "../images".to_string()),
            (
                "regseg_test".to_string(),
                "../images-regseg-test".to_string(),
            ),
        ]),
        ..common::project_file(
            "export-test",
            &[
                ("max", &[Role::Annotator, Role::Reviewer, Role::Maintainer]),
                ("ann", &[Role::Annotator]),
                ("r1", &[Role::Reviewer]),
                ("r2", &[Role::Reviewer]),
            ],
        )
    };
    let project = Project::create(&root, file, &samples).expect("create project");
    let mut accepted = BTreeMap::new();
    {
        let mut wf = Workflow::open(&project, Some("max")).unwrap();
        for (k, smp) in samples.iter().enumerate() {
            let t = &smp.token;
            let m = road(W, H, k as u32);
            let cat = smp.suggested_category;
            // Left for the reviewers below: train 1 (stays in review), val 1 (sent back),
            // val 2 (accepted by the panel, second revision), val 3 (accepted by the panel).
            let reviewed = matches!(
                (smp.split, k),
                (Split::Train, 1) | (Split::Val, 6) | (Split::Val, 7) | (Split::Val, 8)
            );
            if reviewed {
                continue;
            }
            let hash = wf.masks().put(&m).unwrap();
            wf.submit_stored(t, &hash, cat, Source::Manual, 0.0, true)
                .unwrap();
            accepted.insert(t.clone(), m);
        }
        wf.set_category(&token(Split::Train, 0), Category::Other)
            .unwrap();
    }
    let in_ann = |f: &mut dyn FnMut(&mut Workflow)| {
        let mut wf = Workflow::open(&project, Some("ann")).unwrap();
        f(&mut wf)
    };
    let vote = |user: &str, t: &str, rev: u32, v: Verdict| {
        let mut wf = Workflow::open(&project, Some(user)).unwrap();
        let comment = if v == Verdict::SendBack { "no" } else { "" };
        wf.vote(t, rev, v, comment, vec![]).unwrap();
    };
    let submit = |t: &str, m: &Mask| {
        in_ann(&mut |wf| {
            wf.submit(t, m, Category::Turn, Source::Manual, 3.0)
                .unwrap();
        })
    };
    // Train 1: in review.
    submit(&token(Split::Train, 1), &road(W, H, 101));
    // Val 1: sent back.
    let t = token(Split::Val, 1);
    submit(&t, &road(W, H, 106));
    vote("r1", &t, 1, Verdict::SendBack);
    vote("r2", &t, 1, Verdict::SendBack);
    // Val 2: sent back, then revision 2 accepted.
    let t = token(Split::Val, 2);
    submit(&t, &road(W, H, 107));
    vote("r1", &t, 1, Verdict::SendBack);
    vote("r2", &t, 1, Verdict::SendBack);
    let m = road(W, H, 207);
    submit(&t, &m);
    vote("r1", &t, 2, Verdict::Accept);
    vote("r2", &t, 2, Verdict::Accept);
    accepted.insert(t, m);
    // Val 3: accepted by the panel.
    let t = token(Split::Val, 3);
    let m = road(W, H, 108);
    submit(&t, &m);
    vote("r1", &t, 1, Verdict::Accept);
    vote("max", &t, 1, Verdict::Accept);
    accepted.insert(t, m);
    Fixture {
        _tmp: tmp,
        dir,
        root,
        accepted,
    }
}

impl Fixture {
    fn project(&self) -> Project {
        Project::open(&self.root).unwrap()
    }

    fn export(
        &self,
        out: &Path,
        opts: &ExportOptions,
    ) -> Result<export::ExportReport, ExportError> {
        let project = self.project();
        let wf = Workflow::open(&project, None).unwrap();
        let progress = Progress::new();
        let r = export::export(&project, &wf, out, opts, &progress, &AtomicBool::new(false));
        if r.is_ok() {
            assert_eq!(progress.done(), progress.total());
        }
        r
    }
}

fn opts(formats: &[Format]) -> ExportOptions {
    ExportOptions::new(formats.iter().copied())
}

/// Every file under `dir`, relative, with its bytes (links: their target).
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(p);
            } else if t.is_symlink() {
                out.insert(
                    rel,
                    fs::read_link(&p)
                        .unwrap()
                        .to_string_lossy()
                        .into_owned()
                        .into_bytes(),
                );
            } else {
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn names(dir: &Path) -> BTreeSet<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn rnr_round_trip_through_import_keeps_masks_commands_boxes_and_splits() {
    let fx = fixture();
    let out = fx.dir.join("rnr");
    let report = fx.export(&out, &opts(&[Format::Rnr])).unwrap();
    // Talk2Car's own test split has no place in the RNR layout.
    let expected: BTreeSet<&String> = fx
        .accepted
        .keys()
        .filter(|t| !t.starts_with(&format!("{:08x}", Split::Test as u32 + 1)))
        .collect();
    assert_eq!(report.counts.samples, expected.len(), "{report:?}");
    assert_eq!(
        names(&out),
        BTreeSet::from(
            [
                "imgs",
                "val_masks_new",
                "talk2car_w_rpn_no_duplicates.json",
                "talk2car_test.json",
                MANIFEST_FILE
            ]
            .map(String::from)
        )
    );
    // Train 1 is not accepted, so dense indices renumber train: 0, 2, 3 keep their order,
    // the new sample (no release index) comes last.
    let trainval: Value =
        serde_json::from_slice(&fs::read(out.join("talk2car_w_rpn_no_duplicates.json")).unwrap())
            .unwrap();
    let train = trainval["train"].as_object().unwrap();
    let order: Vec<&str> = (0..train.len())
        .map(|i| train[&i.to_string()]["command_token"].as_str().unwrap())
        .collect();
    let want: Vec<String> = [0, 2, 3, 4].map(|i| token(Split::Train, i)).to_vec();
    assert_eq!(order, want);
    assert_eq!(
        train["0"]["centernet"],
        serde_json::json!([{"bbox": [1.0, 2.0, 3.0, 4.0], "score": 0.875}])
    );

    // The reference loader's way of reading it: indices 0..n, images and masks where it
    // looks, opened with Pillow as it opens them, masks with value > 0 as foreground.
    let loaded = loaders("rnr", &out);
    assert_eq!(loaded.keys().collect::<BTreeSet<_>>(), expected);
    for (t, r) in &loaded {
        assert_eq!(r["sha256"], mask_digest(&fx.accepted[t]).as_str(), "{t}");
        assert_eq!(r["shape"], serde_json::json!([H, W]));
    }

    // Import it into a new project, masks accepted.
    let new = fx.dir.join("reimported");
    let imgs = out.join("imgs");
    let rep = ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        s(&out.join("talk2car_w_rpn_no_duplicates.json")),
        s(&out.join("talk2car_test.json")),
        "--images",
        s(&imgs),
        "--regseg-test-images",
        s(&imgs),
        "--out",
        s(&new),
        "--user",
        "max",
        "--masks",
        "accepted",
        "--json",
    ]));
    let rep: Value = serde_json::from_str(&rep).unwrap();
    assert_eq!(rep["images_missing"], 0, "{rep}");
    assert_eq!(rep["masks"]["imported"], expected.len(), "{rep}");
    let original = fx.project();
    let again = Project::open(&new).unwrap();
    let wf = Workflow::open(&again, None).unwrap();
    assert_eq!(again.samples().len(), expected.len());
    for t in &expected {
        let (a, b) = (original.sample(t).unwrap(), again.sample(t).unwrap());
        assert_eq!(
            (&a.command, a.split, a.box2d, &a.proposals, a.image_size),
            (&b.command, b.split, b.box2d, &b.proposals, b.image_size),
            "{t}"
        );
        let flow = wf.state().sample(t).expect("imported revision");
        assert_eq!(flow.state, regseg_core::sample_state::SampleState::Accepted);
        let mask = again.masks().get(&flow.latest().unwrap().mask).unwrap();
        assert_eq!(&mask, &fx.accepted[*t], "{t}");
        // The image travelled too.
        assert_eq!(
            fs::read(original.image_path(a)).unwrap(),
            fs::read(again.image_path(b)).unwrap(),
            "{t}"
        );
    }
}

#[test]
fn pycocotools_loads_instances_and_decodes_every_mask_as_ours() {
    let fx = fixture();
    let out = fx.dir.join("coco");
    let mut o = opts(&[Format::Refcoco, Format::Png]);
    o.images = ImageMode::None;
    let report = fx.export(&out, &o).unwrap();
    assert_eq!(report.counts.samples, fx.accepted.len());
    let loaded = loaders("coco", &out);
    assert_eq!(
        loaded.keys().collect::<BTreeSet<_>>(),
        fx.accepted.keys().collect::<BTreeSet<_>>()
    );
    let project = fx.project();
    for (t, r) in &loaded {
        let m = &fx.accepted[t];
        assert_eq!(r["sha256"], mask_digest(m).as_str(), "{t}: decoded mask");
        assert_eq!(r["shape"], serde_json::json!([H, W]), "{t}");
        assert_eq!(r["image_size"], serde_json::json!([H, W]), "{t}");
        assert_eq!(r["area"], m.count_foreground(), "{t}");
        assert_eq!(
            r["ann_area"], r["area"],
            "{t}: area as pycocotools computes it"
        );
        assert_eq!(
            r["ann_bbox"], r["bbox"],
            "{t}: bbox as pycocotools computes it"
        );
        let smp = project.sample(t).unwrap();
        assert_eq!(r["raw"], smp.command.as_str());
        assert_eq!(r["split"], smp.split.as_str());
        let b = smp.box2d.map(|b| vec![b.x, b.y, b.w, b.h]);
        assert_eq!(r["referred_box"], serde_json::json!(b));
    }
    // Overridden category, sentence tokens.
    let t0 = token(Split::Train, 0);
    assert_eq!(loaded[&t0]["action_category"], "other");
    assert_eq!(
        loaded[&token(Split::Train, 1 + 1)]["sent"],
        "turn left after the bus"
    );
    // Talk2Car's test images and Test-RegSeg's share names but are different pictures.
    assert_eq!(
        loaded[&token(Split::Test, 0)]["file_name"],
        "img_test_0.jpg"
    );
    assert_eq!(
        loaded[&token(Split::RegsegTest, 0)]["file_name"],
        "regseg_test/img_test_0.jpg"
    );

    // The PNG index: one row per sample, quoted where needed, masks named by token.
    let csv = fs::read_to_string(out.join("index.csv")).unwrap();
    assert_eq!(csv.lines().count(), fx.accepted.len() + 1);
    assert!(
        csv.contains(",\"follow the white car, then \"\"stop\"\" near it\"\n"),
        "{csv}"
    );
    for (t, m) in &fx.accepted {
        let png =
            regseg_core::mask_png::read_png_file(&out.join(format!("masks/{t}.png"))).unwrap();
        assert_eq!(&png, m, "{t}");
    }
}

#[test]
fn same_state_gives_a_byte_identical_export_and_verify_catches_a_flipped_byte() {
    let fx = fixture();
    let all = opts(&[Format::Rnr, Format::Refcoco, Format::Png]);
    let (a, b) = (fx.dir.join("a"), fx.dir.join("b"));
    let ra = fx.export(&a, &all).unwrap();
    let rb = fx.export(&b, &all).unwrap();
    assert_eq!(ra.state_digest, rb.state_digest);
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs between two exports of one state");
    }
    // Replacing the previous export of the same state gives the same bytes again.
    let again = fx.export(&a, &all).unwrap();
    assert!(again.replaced_previous);
    assert_eq!(tree(&a), tb);
    assert!(
        !names(&fx.dir).iter().any(|n| n.starts_with('.')),
        "no staging folder left: {:?}",
        names(&fx.dir)
    );

    let manifest: Value = serde_json::from_slice(&ta[MANIFEST_FILE]).unwrap();
    assert_eq!(manifest["tool"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(manifest["counts"]["samples"], fx.accepted.len());
    assert_eq!(manifest["counts"]["per_split"]["regseg_test"], 3);
    assert_eq!(manifest["counts"]["per_category"]["other"], 1);
    assert_eq!(manifest["files"].as_array().unwrap().len(), ta.len() - 1);

    let v = verify(&a);
    assert_eq!(v.status, VerifyStatus::Complete, "{v:?}");
    ok(&regseg(&["export", "--verify", s(&a)]));

    // Flip one byte of one mask.
    let victim = a.join("val_masks_new/gt_img_ann_val_0.png");
    let mut bytes = fs::read(&victim).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x01;
    fs::write(&victim, bytes).unwrap();
    let v = verify(&a);
    assert_eq!(v.status, VerifyStatus::Damaged);
    assert_eq!(v.changed.len(), 1);
    assert_eq!(v.changed[0].path, "val_masks_new/gt_img_ann_val_0.png");
    let out = regseg(&["export", "--verify", s(&a), "--json"]);
    assert!(!out.status.success());
    let j: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["status"], "damaged");
    // A missing file and an added one are named too.
    fs::remove_file(a.join("refs.json")).unwrap();
    fs::write(a.join("imgs/extra.jpg"), "x").unwrap();
    let v = verify(&a);
    assert_eq!(v.missing, ["refs.json"]);
    assert_eq!(v.extra, ["imgs/extra.jpg"]);
    // A changed manifest is caught too.
    let text = fs::read_to_string(b.join(MANIFEST_FILE)).unwrap();
    let n = fx.accepted.len();
    let changed = text.replacen(
        &format!("\"samples\": {n}"),
        &format!("\"samples\": {}", n + 1),
        1,
    );
    assert_ne!(changed, text);
    fs::write(b.join(MANIFEST_FILE), changed).unwrap();
    let v = verify(&b);
    assert_eq!(v.status, VerifyStatus::Damaged);
    assert_eq!(v.changed[0].path, MANIFEST_FILE, "{v:?}");
    // A changed state changes the digest.
    let project = fx.project();
    let mut wf = Workflow::open(&project, Some("max")).unwrap();
    wf.reopen(&token(Split::Val, 0), "wrong lane").unwrap();
    drop(wf);
    let rc = fx.export(&fx.dir.join("c"), &all).unwrap();
    assert_ne!(rc.state_digest, ra.state_digest);
    assert_eq!(rc.counts.samples, ra.counts.samples - 1);
}

#[test]
fn links_and_options_select_what_they_say() {
    let fx = fixture();
    // All latest revisions: the in-review and sent-back samples too.
    let mut o = opts(&[Format::Png]);
    o.include = Include::AllLatest;
    o.images = ImageMode::Link;
    o.splits = Some(BTreeSet::from([Split::Train, Split::Val]));
    let out = fx.dir.join("latest");
    let r = fx.export(&out, &o).unwrap();
    assert_eq!(r.counts.samples, 9);
    let csv = fs::read_to_string(out.join("index.csv")).unwrap();
    assert!(csv.contains(",needs_rework,1,"), "{csv}");
    assert!(csv.contains(",in_review,1,"), "{csv}");
    assert!(csv.contains(",accepted,2,"), "{csv}");
    let link = out.join("imgs/img_train_0.jpg");
    assert!(
        fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(verify(&out).status, VerifyStatus::Complete);

    // Release indices kept: gaps, and a note saying the reference loader wants 0..n.
    let mut o = opts(&[Format::Rnr]);
    o.indices = IndexMode::Keep;
    o.images = ImageMode::None;
    let out = fx.dir.join("keep");
    let r = fx.export(&out, &o).unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("--indices dense")),
        "{r:?}"
    );
    let masks = names(&out.join("val_masks_new"));
    for i in [0, 2, 3, 4] {
        assert!(
            masks.contains(&format!("gt_img_ann_train_{i}.png")),
            "{masks:?}"
        );
    }
    assert!(!out.join("imgs").exists());

    // A split the format cannot hold, asked for explicitly.
    let mut o = opts(&[Format::Rnr]);
    o.splits = Some(BTreeSet::from([Split::Test]));
    let e = fx.export(&fx.dir.join("t"), &o).unwrap_err().to_string();
    assert!(e.contains("no place for split test"), "{e}");
    assert!(!fx.dir.join("t").exists());

    // On a worker thread, as the app runs it: progress polled, cancel honoured.
    let worker = |target: PathBuf, cancel: bool| {
        let progress = Arc::new(Progress::new());
        let cancel = Arc::new(AtomicBool::new(cancel));
        let (p, c, root) = (progress.clone(), cancel.clone(), fx.root.clone());
        let handle = std::thread::spawn(move || {
            export::export_project(&root, &target, &opts(&[Format::Rnr]), &p, &c)
        });
        let r = handle.join().unwrap();
        (r, progress)
    };
    let (r, progress) = worker(fx.dir.join("worker"), false);
    let r = r.unwrap();
    assert_eq!(progress.done(), progress.total());
    // One unit per sample, one per image (each sample has its own here).
    assert_eq!(progress.total(), 2 * r.counts.samples);
    assert_eq!(progress.stage(), export::Stage::Done);
    // Cancelled: nothing written.
    let target = fx.dir.join("cancelled");
    let (e, _) = worker(target.clone(), true);
    let e = e.unwrap_err();
    assert!(matches!(e, ExportError::Cancelled), "{e}");
    assert!(!target.exists());
    assert!(!names(&fx.dir).iter().any(|n| n.starts_with(".cancelled")));
}

#[test]
fn refuses_foreign_files_and_targets_it_cannot_create() {
    let fx = fixture();
    let target = fx.dir.join("mine");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("thesis.tex"), "do not touch").unwrap();
    let out = regseg(&[
        "export",
        s(&fx.root),
        "--out",
        s(&target),
        "--format",
        "rnr",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not empty") && err.contains("thesis.tex"),
        "{err}"
    );
    assert_eq!(names(&target), BTreeSet::from(["thesis.tex".to_string()]));
    assert_eq!(
        fs::read_to_string(target.join("thesis.tex")).unwrap(),
        "do not touch"
    );

    // A previous export with a foreign file added: refused too, nothing deleted.
    let prev = fx.dir.join("prev");
    fx.export(&prev, &opts(&[Format::Png])).unwrap();
    fs::write(prev.join("masks/notes.txt"), "mine").unwrap();
    let e = fx
        .export(&prev, &opts(&[Format::Png]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("masks/notes.txt"), "{e}");
    assert!(prev.join("masks/notes.txt").exists() && prev.join(MANIFEST_FILE).exists());

    // An export of another project.
    fs::remove_file(prev.join("masks/notes.txt")).unwrap();
    let mut m: Value =
        serde_json::from_slice(&fs::read(prev.join(MANIFEST_FILE)).unwrap()).unwrap();
    m["project"]["name"] = "someone else's".into();
    fs::write(prev.join(MANIFEST_FILE), m.to_string()).unwrap();
    let e = fx
        .export(&prev, &opts(&[Format::Png]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("someone else's"), "{e}");

    // A target that cannot be created: its parent is a regular file. (chmod would not
    // stop root, which the tests run as; a file in the way stops everyone.)
    let file = fx.dir.join("a-file");
    fs::write(&file, "x").unwrap();
    let bad = file.join("export");
    let e = fx
        .export(&bad, &opts(&[Format::Rnr]))
        .unwrap_err()
        .to_string();
    assert!(e.contains(s(&file)), "{e}");
    assert_eq!(fs::read_to_string(&file).unwrap(), "x");
    // A target that is a file.
    let e = fx
        .export(&file, &opts(&[Format::Rnr]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("is not a folder"), "{e}");
}

#[test]
fn a_missing_image_stops_the_export_or_leaves_the_sample_out() {
    let fx = fixture();
    let gone = token(Split::Val, 0);
    let project = fx.project();
    fs::remove_file(project.image_path(project.sample(&gone).unwrap())).unwrap();
    let target = fx.dir.join("out");
    let out = regseg(&[
        "export",
        s(&fx.root),
        "--out",
        s(&target),
        "--format",
        "rnr,refcoco",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("img_val_0.jpg") && err.contains("--on-missing-image skip"),
        "{err}"
    );
    assert!(!target.exists());

    let out = ok(&regseg(&[
        "export",
        s(&fx.root),
        "--out",
        s(&target),
        "--format",
        "rnr,refcoco",
        "--on-missing-image",
        "skip",
        "--json",
    ]));
    let r: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["counts"]["samples"], fx.accepted.len() - 1);
    assert_eq!(r["skipped"][0]["token"], gone.as_str());
    assert!(
        r["skipped"][0]["reason"]
            .as_str()
            .unwrap()
            .contains("image missing")
    );
    let m: Value = serde_json::from_slice(&fs::read(target.join(MANIFEST_FILE)).unwrap()).unwrap();
    assert_eq!(m["skipped"][0]["token"], gone.as_str());
    let refs = fs::read_to_string(target.join("refs.json")).unwrap();
    assert!(!refs.contains(&gone));
    // With --images none nothing looks at the images.
    let none = fx.dir.join("none");
    ok(&regseg(&[
        "export",
        s(&fx.root),
        "--out",
        s(&none),
        "--format",
        "rnr",
        "--images",
        "none",
    ]));
}

/// A project big enough for an export to take a while: full-size masks, large images.
fn slow_fixture(dir: &Path, n: u32) -> PathBuf {
    let root = dir.join("big");
    let images = dir.join("big-images");
    fs::create_dir_all(&images).unwrap();
    let blob: Vec<u8> = (0..4_000_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    let samples: Vec<Sample> = (0..n)
        .map(|i| {
            fs::write(images.join(format!("img_train_{i}.jpg")), &blob).unwrap();
            Sample {
                image_size: Some([1600, 900]),
                rnr_index: Some(i),
                suggested_category: Category::StopPark,
                ..Sample::new(
                    format!("{i:032x}"),
                    Split::Train,
                    format!("img_train_{i}.jpg"),
                    "park behind the red van",
                )
            }
        })
        .collect();
    let file = ProjectFile {
        image_roots: BTreeMap::from([("main".to_string(), s(&images).to_string())]),
        ..common::project_file("big", &[("max", &[Role::Annotator, Role::Maintainer])])
    };
    let project = Project::create(&root, file, &samples).unwrap();
    let mut wf = Workflow::open(&project, Some("max")).unwrap();
    for (i, smp) in samples.iter().enumerate() {
        let hash = wf.masks().put(&road(1600, 900, i as u32)).unwrap();
        wf.submit_stored(
            &smp.token,
            &hash,
            Category::StopPark,
            Source::Manual,
            0.0,
            true,
        )
        .unwrap();
    }
    root
}

#[cfg(unix)]
#[test]
fn a_killed_export_leaves_no_manifest_and_verify_says_incomplete() {
    let tmp = tempfile::tempdir().unwrap();
    let root = slow_fixture(tmp.path(), 60);
    let parent = tmp.path().join("exports");
    fs::create_dir(&parent).unwrap();
    let target = parent.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args([
            "export",
            s(&root),
            "--out",
            s(&target),
            "--format",
            "rnr,refcoco",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until it has written into its staging folder, then kill it.
    let started = std::time::Instant::now();
    let staging = loop {
        let found = fs::read_dir(&parent)
            .unwrap()
            .filter_map(Result::ok)
            .map(|e| e.path())
            .find(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                name.starts_with(".out.export-") && p.join("imgs").is_dir()
            });
        if let Some(p) = found {
            break p;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the export ended before it was killed"
        );
        assert!(
            started.elapsed().as_secs() < 60,
            "no staging folder appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!target.exists(), "the target only ever appears complete");
    assert!(!staging.join(MANIFEST_FILE).exists());
    let v = regseg(&["export", "--verify", s(&staging)]);
    assert!(!v.status.success());
    assert!(String::from_utf8_lossy(&v.stdout).contains("incomplete export"));
    let v = regseg(&["export", "--verify", s(&target), "--json"]);
    assert!(!v.status.success());
    let j: Value = serde_json::from_slice(&v.stdout).unwrap();
    assert_eq!(j["status"], "missing");
    assert_eq!(j["interrupted"][0], s(&staging));
    // The next export goes through and points at the leftover (which it does not delete).
    let r = ok(&regseg(&[
        "export",
        s(&root),
        "--out",
        s(&target),
        "--format",
        "rnr",
        "--images",
        "none",
        "--json",
    ]));
    let r: Value = serde_json::from_str(&r).unwrap();
    assert!(
        r["notes"][0]
            .as_str()
            .unwrap()
            .contains("interrupted export"),
        "{r}"
    );
    assert!(staging.exists());
    assert_eq!(verify(&target).status, VerifyStatus::Complete);
}

#[cfg(unix)]
#[test]
fn a_write_error_leaves_nothing_and_names_the_file() {
    // A file-size limit makes writes past it fail (EFBIG), as a full disk would; the
    // signal it also raises is ignored so the write returns the error.
    let fx = fixture();
    let target = fx.dir.join("full");
    let script = format!(
        "trap '' XFSZ; ulimit -f 8; exec {} export {} --out {} --format rnr,refcoco,png",
        env!("CARGO_BIN_EXE_regseg"),
        s(&fx.root),
        s(&target)
    );
    let big = fx.dir.join("images/img_train_0.jpg");
    fs::write(&big, vec![7u8; 10_000]).unwrap();
    let out = Command::new("bash")
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("imgs/img_train_0.jpg") && err.contains("cannot write"),
        "{err}"
    );
    assert!(!target.exists());
    assert!(
        !names(&fx.dir).iter().any(|n| n.starts_with(".full.export")),
        "the staging folder was removed: {:?}",
        names(&fx.dir)
    );
}

/// An export killed just after its swap leaves the export it replaced (with its manifest)
/// in a folder beside the target: `--verify` and the next export name it.
#[test]
fn the_old_export_left_by_a_kill_after_the_swap_is_reported() {
    let fx = fixture();
    let target = fx.dir.join("out");
    let export = || {
        let r = ok(&regseg(&[
            "export",
            s(&fx.root),
            "--out",
            s(&target),
            "--format",
            "rnr",
            "--images",
            "none",
            "--json",
        ]));
        serde_json::from_str::<Value>(&r).unwrap()
    };
    export();
    // The state a kill between the swap and the removal leaves: the old export, whole.
    let aside = fx.dir.join(".out.export-4242-0-0");
    fs::create_dir_all(&aside).unwrap();
    for e in fs::read_dir(&target).unwrap().map(Result::unwrap) {
        if e.file_type().unwrap().is_file() {
            fs::copy(e.path(), aside.join(e.file_name())).unwrap();
        }
    }
    assert!(aside.join(MANIFEST_FILE).is_file());
    let v = regseg(&["export", "--verify", s(&target)]);
    let text = String::from_utf8_lossy(&v.stdout);
    assert!(
        text.contains(".out.export-4242-0-0") && text.contains("copy of the export it replaced"),
        "{text}"
    );
    let v = regseg(&["export", "--verify", s(&target), "--json"]);
    let j: Value = serde_json::from_slice(&v.stdout).unwrap();
    assert_eq!(j["interrupted"][0], s(&aside), "{j}");
    let r = export();
    assert!(
        r["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains(".out.export-4242-0-0")),
        "{r}"
    );
    assert!(aside.exists(), "reported, not deleted");
}
