//! Model files from a folder that may be hostile: a crafted config is refused from the
//! header, naming the file and the field, before anything is sized from it.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::{regseg, write_tiny_model};

/// `path`'s safetensors header with its `regseg.config` JSON edited by `edit`.
fn edit_config(path: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let meta = &mut header["__metadata__"]["regseg.config"];
    let mut config: serde_json::Value = serde_json::from_str(meta.as_str().unwrap()).unwrap();
    edit(&mut config);
    *meta = config.to_string().into();
    let mut json = serde_json::to_vec(&header).unwrap();
    // safetensors pads the header to 8 bytes with spaces.
    while !json.len().is_multiple_of(8) {
        json.push(b' ');
    }
    let mut out = (json.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&json);
    out.extend_from_slice(&bytes[8 + n..]);
    std::fs::write(path, out).unwrap();
}

#[test]
fn crafted_model_configs_are_refused_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let image = dir.path().join("grey.png");
    image::RgbImage::from_pixel(40, 30, image::Rgb([128, 128, 128]))
        .save(&image)
        .unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, &str, Edit); 4] = [
        ("max_words", "preprocessing.max_words", |c| {
            c["preprocessing"]["max_words"] = 1_000_000_000u64.into()
        }),
        ("image_size", "preprocessing.image_size", |c| {
            c["preprocessing"]["image_size"] = 100_000.into()
        }),
        ("std", "preprocessing.std[0]", |c| {
            c["preprocessing"]["std"][0] = 0.0.into()
        }),
        ("vocab", "embedding.vocab_size", |c| {
            c["embedding"]["vocab_size"] = 1_000_000_000_000u64.into()
        }),
    ];
    for (name, field, edit) in cases {
        let model = dir.path().join(format!("{name}.model"));
        write_tiny_model(&model, &["go", "car"], 1);
        edit_config(&model, edit);
        let started = Instant::now();
        let out = regseg(&[
            "predict",
            "--model",
            model.to_str().unwrap(),
            "--image",
            image.to_str().unwrap(),
            "--command",
            "go car",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.model: model config: {field}")),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "{name}: refused only after {:?}",
            started.elapsed()
        );
    }
}
