//! The fuzzers' inputs under a plain `cargo test`: every seed (`fuzz/seeds/<target>/`)
//! and every input a fuzzer ever found a panic, hang or out-of-memory with
//! (`fuzz/regressions/<target>/`, kept when the parser was fixed) goes through the same
//! target function the fuzzer runs (`fuzz/src/targets.rs`, included here over
//! `regseg::core`), so a fixed parser stays fixed without the fuzzer. README, "Fuzzing".

use std::path::Path;

#[path = "../../fuzz/src/targets.rs"]
#[allow(dead_code)]
mod targets;

type Target = fn(&[u8]);

const TARGETS: [(&str, Target); 11] = [
    ("event_line", targets::event_line),
    ("event_log", targets::event_log),
    ("samples_jsonl", targets::samples_jsonl),
    ("project_json", targets::project_json),
    ("draft", targets::draft),
    ("talk2car", targets::talk2car),
    ("mask_png", targets::mask_png),
    ("rle", targets::rle),
    ("manifest", targets::manifest),
    ("model_header", targets::model_header),
    ("glove", targets::glove),
];

/// Runs every file of `fuzz/<kind>/<target>/` through its target; returns how many.
fn replay(kind: &str, name: &str, target: Target) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(kind)
        .join(name);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
    files.sort();
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        let outcome = std::panic::catch_unwind(|| target(&bytes));
        assert!(outcome.is_ok(), "{name}: {} panics", file.display());
    }
    files.len()
}

#[test]
fn every_seed_and_kept_finding_runs_clean() {
    let mut seeds = 0;
    for (name, target) in TARGETS {
        let n = replay("seeds", name, target);
        assert!(n > 0, "no seeds for the fuzz target {name}");
        seeds += n;
        replay("regressions", name, target);
    }
    targets::remove_scratch();
    assert!(seeds >= 20);
}

/// Every target of `fuzz/run` is replayed here.
#[test]
fn every_fuzz_target_is_replayed() {
    let run =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/run")).unwrap();
    let line = run
        .lines()
        .find(|l| l.starts_with("TARGETS=("))
        .expect("fuzz/run lists its targets");
    let listed: Vec<&str> = line["TARGETS=(".len()..line.len() - 1]
        .split_whitespace()
        .collect();
    let here: Vec<&str> = TARGETS.iter().map(|(n, _)| *n).collect();
    assert_eq!(listed, here);
}
