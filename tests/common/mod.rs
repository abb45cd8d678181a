//! Fixtures the integration tests share: builders for samples and project files, the
//! Python runner, the CLI runner.
#![allow(dead_code)] // each test crate uses its own subset

pub mod app;

// The builders for samples and project files live in regseg-core (its `testing`
// feature), shared with the crates' own integration tests.
#[allow(unused_imports)] // each test crate uses its own subset
pub use regseg_core::test_fixtures::integration::{CREATED, project_file, sample, sample_of};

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
    use regseg_model::layers::InitMode;
    use regseg_model::model_file::{Model, Provenance};
    use regseg_model::net::Net;
    use regseg_text::config::{Embedding, ModelConfig};
    use regseg_text::vocab::Vocabulary;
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
    // libtorch's generator is one per process: two tests seeding it at once would each
    // draw the other's numbers, so the seeded weights are made one model at a time.
    static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let net = {
        let _one = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
        tch::manual_seed(seed);
        Net::new(&c, tch::Device::Cpu, InitMode::Random).unwrap()
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).unwrap();
    }
    Model::new(net, vocab, Provenance::now("test", vec![]))
        .unwrap()
        .save(path)
        .unwrap();
    hex::encode(sha2::Sha256::digest(std::fs::read(path).unwrap()))
}
