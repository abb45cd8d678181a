//! The fuzzers' inputs under a plain `cargo test`: every seed (`fuzz/seeds/<target>/`)
//! and every input a fuzzer ever found a panic, hang or out-of-memory with
//! (`fuzz/regressions/<target>/`, kept when the parser was fixed) goes through the same
//! target function the fuzzer runs (`fuzz/src/targets.rs`, included here over
//! `regseg_core`), so a fixed parser stays fixed without the fuzzer. CONTRIBUTING.md, "Fuzzing".

use std::path::Path;

#[path = "../../fuzz/src/targets.rs"]
#[allow(dead_code)]
mod targets;

type Target = fn(&[u8]);

const TARGETS: [(&str, Target); 14] = [
    ("event_line", targets::event_line),
    ("log_line_caps", targets::log_line_caps),
    ("event_log", targets::event_log),
    ("samples_jsonl", targets::samples_jsonl),
    ("project_json", targets::project_json),
    ("draft", targets::draft),
    ("talk2car", targets::talk2car),
    ("mask_png", targets::mask_png),
    ("rle", targets::rle),
    ("manifest", targets::manifest),
    ("model_header", targets::model_header),
    ("torch_file", targets::torch_file),
    ("model_config", targets::model_config),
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

/// The signed seeds (`fuzz/make_signed_seeds.sh`) are logs whose every line passes the
/// signature, chain and key checks over the fuzz fixtures' project: were they refused
/// (a changed fixture, say), the fuzzer would start from refusals only and rarely reach
/// the fold of signed lines.
#[test]
fn the_signed_seed_counts_every_line() {
    use regseg_core::project::Project;
    use regseg_workflow::Workflow;
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for sub in ["samples", "events", "masks", "drafts", "images"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
    }
    std::fs::copy(
        fuzz.join("fixtures/project.json"),
        root.join("project.json"),
    )
    .unwrap();
    std::fs::copy(
        fuzz.join("fixtures/samples.jsonl"),
        root.join("samples/samples.jsonl"),
    )
    .unwrap();
    let seed = std::fs::read(fuzz.join("seeds/event_log/signed")).unwrap();
    let users = ["max", "ana", "ben", "rev-kim", "rev-lee"];
    let logs: Vec<&[u8]> = seed.split(|&b| b == 0).collect();
    assert_eq!(logs.len(), users.len());
    let lines: usize = logs
        .iter()
        .map(|l| l.iter().filter(|&&b| b == b'\n').count())
        .sum();
    for (user, log) in users.iter().zip(&logs) {
        std::fs::write(root.join(format!("events/{user}.jsonl")), log).unwrap();
    }
    let project = Project::open(root).unwrap();
    let wf = Workflow::open(&project, None).unwrap();
    assert!(wf.problems().is_empty(), "{:?}", wf.problems());
    assert_eq!(wf.events().len(), lines);
    assert_eq!(wf.state().signing.unsigned, 0, "every line is signed");
    assert_eq!(wf.state().signing.verified, lines);
    assert_eq!(
        std::fs::read(fuzz.join("seeds/event_line/signed")).unwrap(),
        logs[1],
        "event_line's signed seed is ana's log"
    );
}
