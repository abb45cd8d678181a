//! Numbers from the command line and from a split's files are bounded or checked before
//! anything is sized from them: a clear refusal, at once, naming the flag or the file and
//! field.

use std::process::Output;
use std::time::{Duration, Instant};

use regseg_synth as synth;
use serde_json::Value;

use crate::common::regseg;

/// The stderr of a run that failed cleanly (no panic) within a few seconds.
fn refused(started: Instant, out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "not refused: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "refused only after {:?}: {err}",
        started.elapsed()
    );
    err
}

#[test]
fn huge_scene_counts_and_iterations_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let t = Instant::now();
    let err = refused(
        t,
        &regseg(&[
            "synth",
            "--out",
            out.to_str().unwrap(),
            "--scenes",
            "1000000000000",
        ]),
    );
    assert!(err.contains("--scenes") && err.contains("100000"), "{err}");
    assert!(!out.join("imgs").exists(), "nothing was written");
    let t = Instant::now();
    let err = refused(
        t,
        &regseg(&[
            "synth",
            "--out",
            out.to_str().unwrap(),
            "--size",
            "100000x100000",
        ]),
    );
    assert!(err.contains("out of range"), "{err}");

    let data = dir.path().join("val");
    synth::generate(
        &synth::SynthConfig {
            scenes: 1,
            seed: 3,
            width: 320,
            height: 180,
            split: synth::Split::Val,
            overlays: false,
            roughness: None,
        },
        &data,
    )
    .unwrap();
    let d = data.to_str().unwrap();
    let t = Instant::now();
    let err = refused(
        t,
        &regseg(&["plan", d, "--index", "0", "--iterations", "1000000000000"]),
    );
    assert!(
        err.contains("--iterations") && err.contains("50000"),
        "{err}"
    );
}

#[test]
fn a_camera_json_with_no_focal_length_or_under_the_road_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("val");
    synth::generate(
        &synth::SynthConfig {
            scenes: 1,
            seed: 3,
            width: 320,
            height: 180,
            split: synth::Split::Val,
            overlays: false,
            roughness: None,
        },
        &data,
    )
    .unwrap();
    let camera = data.join("camera.json");
    let good: Value = serde_json::from_slice(&std::fs::read(&camera).unwrap()).unwrap();
    for (field, value) in [
        ("fx", 0.0),
        ("fy", -5.0),
        ("camera_height_m", 0.0),
        ("camera_height_m", -1.5),
    ] {
        let mut bad = good.clone();
        bad[field] = value.into();
        std::fs::write(&camera, bad.to_string()).unwrap();
        let t = Instant::now();
        let err = refused(
            t,
            &regseg(&["plan", data.to_str().unwrap(), "--index", "0", "--json"]),
        );
        assert!(
            err.contains("camera.json: ") && err.contains(&format!("{field} {value}")),
            "{field} {value}: {err}"
        );
    }
}
