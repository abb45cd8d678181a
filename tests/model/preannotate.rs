//! Pre-annotation: cached backbone features give the same proposal as a cold run, and
//! `regseg preannotate` fills the proposal cache the app reads.

use std::path::Path;
use std::process::{Command, Output};

use regseg_core::proposal_cache::ProposalCache;
use regseg_model::model_file::Model;
use regseg_model::preannotate::{Preannotator, image_hash};
use regseg_model::predict;
use regseg_model::torchscript::CodeConsent;
use tch::Device;

use crate::common::{ok, write_tiny_model};

fn tiny_model(path: &Path) {
    let words = ["park", "behind", "the", "red", "van", "follow", "bus"];
    write_tiny_model(path, &words, 5);
}

fn scene(w: u32, h: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([
            (x * 255 / w) as u8,
            (y * 255 / h) as u8,
            ((x ^ y) % 256) as u8,
        ])
    })
}

#[test]
fn cached_features_give_the_cold_proposal_and_serve_a_second_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny.model");
    tiny_model(&path);
    let img = scene(160, 90);
    let mut pre = Preannotator::open(&path, Device::Cpu, &CodeConsent::GRANTED).unwrap();
    assert_eq!(pre.digest().len(), 64);
    let model = Model::load(&path, Device::Cpu).unwrap();
    for (command, cached) in [
        ("park behind the red van", false),
        ("follow the bus", true),
        ("park behind the red van", true),
    ] {
        let p = pre.propose(&img, "img-1", command).unwrap();
        assert_eq!(p.features_cached, cached, "{command}");
        let cold = predict::predict(&model, &img, command).unwrap();
        let diff = p
            .prediction
            .probabilities
            .iter()
            .zip(&cold.probabilities)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(diff < 1e-5, "{command}: {diff}");
    }
    assert_eq!(pre.cache().len(), 1);
    assert_eq!(pre.cache().stats(), (2, 1));
    // Another image is a miss.
    let p = pre
        .propose(&scene(100, 100), "img-2", "follow the bus")
        .unwrap();
    assert!(!p.features_cached);
}

fn run(home: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(args)
        .env("REGSEG_DEVICE", "cpu")
        .env("REGSEG_HOME", home)
        .output()
        .unwrap()
}

#[test]
fn preannotate_fills_the_cache_and_refuses_a_bad_model() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let data = dir.path().join("synth");
    let project = dir.path().join("p");
    let (d, p) = (data.to_str().unwrap(), project.to_str().unwrap());
    ok(&run(
        &home,
        &[
            "synth", "--out", d, "--scenes", "2", "--seed", "3", "--size", "160x90", "--split",
            "val",
        ],
    ));
    ok(&run(
        &home,
        &[
            "import",
            "talk2car",
            "--commands",
            &format!("{d}/val_commands.json"),
            "--images",
            &format!("{d}/imgs"),
            "--out",
            p,
        ],
    ));
    let model = dir.path().join("tiny.model");
    tiny_model(&model);
    let m = model.to_str().unwrap();
    let first: serde_json::Value = serde_json::from_str(&ok(&run(
        &home,
        &["preannotate", p, "--model", m, "--state", "all", "--json"],
    )))
    .unwrap();
    let n = first["samples"].as_u64().unwrap();
    assert!(n >= 4, "{first}");
    assert_eq!(first["computed"].as_u64(), Some(n), "{first}");
    assert!(first["failed"].as_array().unwrap().is_empty(), "{first}");
    // Talk2Car keeps one image copy per command: identical bytes share features.
    assert!(
        first["features_reused"].as_u64().unwrap() >= n - 2,
        "{first}"
    );
    let again: serde_json::Value = serde_json::from_str(&ok(&run(
        &home,
        &["preannotate", p, "--model", m, "--state", "all", "--json"],
    )))
    .unwrap();
    assert_eq!(again["already_cached"].as_u64(), Some(n), "{again}");
    assert_eq!(again["computed"].as_u64(), Some(0));
    // The app's reader finds every proposal.
    let digest = first["model_sha256"].as_str().unwrap();
    let cache = ProposalCache::new(&home.join("proposals"), digest);
    let proj = regseg_core::project::Project::open(&project).unwrap();
    for s in proj.samples() {
        let bytes = std::fs::read(proj.image_path(s)).unwrap();
        let map = cache.get(&image_hash(&bytes), &s.command).expect("cached");
        assert_eq!(map.size, 64);
    }
    // A corrupt cache file is not a proposal: computed again, not counted as cached.
    let s0 = &proj.samples()[0];
    let bytes = std::fs::read(proj.image_path(s0)).unwrap();
    std::fs::write(cache.path(&image_hash(&bytes), &s0.command), b"not a PNG").unwrap();
    let third: serde_json::Value = serde_json::from_str(&ok(&run(
        &home,
        &["preannotate", p, "--model", m, "--state", "all", "--json"],
    )))
    .unwrap();
    assert_eq!(third["already_cached"].as_u64(), Some(n - 1), "{third}");
    assert_eq!(third["computed"].as_u64(), Some(1), "{third}");
    assert!(cache.get(&image_hash(&bytes), &s0.command).is_some());
    // A corrupt model: named, nothing written.
    let bad = dir.path().join("bad.model");
    std::fs::write(&bad, b"not a model").unwrap();
    let home2 = dir.path().join("home2");
    let out = run(
        &home2,
        &["preannotate", p, "--model", bad.to_str().unwrap()],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.model"), "{err}");
    assert!(!home2.join("proposals").exists());
    // Every sample failed (the images are gone): not a success.
    std::fs::remove_dir_all(data.join("imgs")).unwrap();
    let out = run(
        &home,
        &["preannotate", p, "--model", m, "--state", "all", "--force"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("all {n} samples failed")), "{err}");
    // A TorchScript module in the project's own models/ (the folder may be hostile) is
    // not run without a yes to its content.
    std::fs::create_dir_all(project.join("models")).unwrap();
    std::fs::write(
        project.join("models/preannotate.model"),
        b"PK\x03\x04 a module nobody said yes to",
    )
    .unwrap();
    let out = run(&home, &["preannotate", p]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("preannotate.model") && err.contains("you have not said yes to this content"),
        "{err}"
    );
}

/// The shipped model's PGM on the sample project's 44 accepted samples was 72.7 % (32 of
/// 44) when it was committed; this leaves room for a few maxima that move with the thread
/// count, not for a broken or swapped model.
const SHIPPED_MIN_PGM: f64 = 55.0;

/// The shipped demo model (`assets/models/demo.model`): within the 40 MB budget, the
/// `demo` preset, loads through the same model file and `Segmenter` path as any model,
/// and points into the region on the sample project's accepted samples far more often
/// than the centre baseline does.
#[test]
fn the_shipped_demo_model_fits_its_budget_and_finds_regions_on_the_sample_project() {
    use regseg_core::sample::Split;
    use regseg_model::eval::{self, EvalOptions};
    use regseg_model::train::data::Dataset;
    let path = regseg_model::preannotate::shipped_demo_model();
    let bytes = std::fs::metadata(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .len();
    assert!(bytes <= 40_000_000, "{bytes} bytes");
    let model = Model::load(&path, Device::Cpu).unwrap();
    assert_eq!(model.net.config().preset, "demo");
    let sample = regseg_workflow::sample_project::bundled_dir();
    let samples = Dataset::from_project(&sample)
        .unwrap()
        .split(Split::Val, None);
    assert!(samples.len() >= 40, "{} accepted samples", samples.len());
    let r =
        eval::evaluate_model(&model, &samples, &EvalOptions::default(), &mut |_, _| {}).unwrap();
    let pgm = r.report.overall.pgm.unwrap();
    let centre = r.report.overall.centre_pgm.unwrap();
    assert!(
        pgm >= SHIPPED_MIN_PGM,
        "PGM {pgm:.1} % on the sample project"
    );
    assert!(
        pgm > centre + 20.0,
        "PGM {pgm:.1} % against the centre's {centre:.1} %"
    );
}
