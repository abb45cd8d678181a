//! Fixtures the integration tests share: builders for samples and project files, the
//! Python runner, the CLI runner.
#![allow(dead_code)] // each test crate uses its own subset

pub mod app;

use regseg::core::project::{Member, ProjectFile, Role};
use regseg::core::sample::{Box2d, Sample, Split};

/// The creation time of every test project, so two runs write the same bytes.
pub const CREATED: &str = "2026-12-13T00:00:00Z";

/// A `project.json` named `name` with `roster` (name, roles), the default settings and
/// images in the project's `images/` folder. Change the rest with struct update syntax:
/// `ProjectFile { settings, ..project_file("p", &[]) }`.
pub fn project_file(name: &str, roster: &[(&str, &[Role])]) -> ProjectFile {
    ProjectFile {
        created: CREATED.into(),
        ..ProjectFile::new(
            name,
            roster
                .iter()
                .map(|(name, roles)| Member::new(*name, roles))
                .collect(),
        )
    }
}

/// A sample with only the required fields (category suggested from `command`); add the
/// rest with struct update syntax: `Sample { image_size: …, ..sample_of(…) }`.
pub fn sample_of(token: &str, split: Split, image: &str, command: &str) -> Sample {
    Sample::new(token, split, image, command)
}

/// Sample number `i` of a test project: one of three commands, a small image size, a box.
pub fn sample(token: String, split: Split, i: usize, size: [u32; 2]) -> Sample {
    let command = [
        "park behind the red van",
        "follow the white car",
        "turn left after the bus",
    ][i % 3];
    Sample {
        image_size: Some(size),
        box2d: Some(Box2d {
            x: 4.0,
            y: 4.0,
            w: 8.0,
            h: 6.0,
        }),
        object_class: Some("vehicle.car".into()),
        ..Sample::new(token, split, format!("img_{split}_{i}.jpg"), command)
    }
}

/// The Python with pycocotools, numpy and Pillow that the interop tests run: `$REGSEG_PYTHON`, or
/// the project's `.venv` (made by `./dev setup`).
pub fn python() -> std::path::PathBuf {
    let (path, source) = match std::env::var_os("REGSEG_PYTHON") {
        Some(p) => (std::path::PathBuf::from(p), "REGSEG_PYTHON"),
        None => (
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
            "the project's .venv",
        ),
    };
    assert!(
        path.exists(),
        "the interop tests need Python with pycocotools, numpy and Pillow, but {} (from {source}) \
         does not exist: run `./dev setup`, or set REGSEG_PYTHON",
        path.display()
    );
    path
}

/// Runs the `regseg` binary (on the CPU, whatever the machine has), with a data home of
/// this test binary's own (never the real one): tests that need one to themselves use
/// `regseg_in`.
pub fn regseg(args: &[&str]) -> std::process::Output {
    regseg_in(shared_home(), args)
}

/// One temporary data home per test binary, made on first use.
fn shared_home() -> &'static std::path::Path {
    static HOME: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    HOME.get_or_init(|| tempfile::tempdir().expect("a temporary data home"))
        .path()
}

/// Runs the `regseg` binary with its data home (keys, caches, the yeses to TorchScript
/// modules) in `home`.
pub fn regseg_in(home: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_regseg"))
        .args(args)
        .env("REGSEG_DEVICE", "cpu")
        .env("REGSEG_HOME", home)
        .output()
        .unwrap()
}

/// The stdout of a run that must have succeeded (both streams shown if not).
pub fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A small TBM (C = 16, 64 x 64 input, T = 8) with a learned embedding over `words`,
/// seeded: a real model file fast enough for tests. Returns the file's SHA-256.
pub fn write_tiny_model(path: &std::path::Path, words: &[&str], seed: i64) -> String {
    use regseg::model::config::{Embedding, ModelConfig};
    use regseg::model::layers::InitMode;
    use regseg::model::model_file::{Model, Provenance};
    use regseg::model::net::Net;
    use regseg::model::vocab::Vocabulary;
    use sha2::Digest;
    let mut c = ModelConfig::demo();
    c.channels = 16;
    c.heads = 4;
    c.ff_dim = 32;
    c.aspp_channels = 16;
    c.head_widths = [16, 8, 8];
    c.preprocessing.image_size = 64;
    c.preprocessing.max_words = 8;
    let vocab = Vocabulary::learned(words.iter().map(|w| w.to_string()), 300);
    c.embedding = Embedding::Learned {
        vocab_size: vocab.len() as i64,
    };
    tch::manual_seed(seed);
    let net = Net::new(&c, tch::Device::Cpu, InitMode::Random).unwrap();
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).unwrap();
    }
    Model::new(net, vocab, Provenance::now("test", vec![]))
        .unwrap()
        .save(path)
        .unwrap();
    hex::encode(sha2::Sha256::digest(std::fs::read(path).unwrap()))
}
