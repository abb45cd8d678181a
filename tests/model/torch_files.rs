//! `model import-reference` on the authors' files as `torch.save` writes them: a whole
//! DeepLab checkpoint and the joint model's state dict, zip and legacy, bare and under
//! `state_dict`, with and without `module.` prefixes, written at test time by the torch
//! wheel `./dev` installs (`tests/interop/torch_save_checkpoints.py`). Where that Python
//! cannot run the test says so, and fails under CI (as the cross-check in
//! `model_files.rs`).

use std::path::Path;

use crate::common::{ok, regseg};
use crate::model_files::{fails, test_image};
use crate::reference_torch;

fn tensors(path: &Path) -> Vec<(String, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut out: Vec<(String, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, v)| (n, v.data().to_vec()))
        .collect();
    out.sort();
    out
}

fn predict_map(model: &Path, image: &Path, npy: &Path) -> Vec<u8> {
    ok(&regseg(&[
        "predict",
        "--model",
        model.to_str().unwrap(),
        "--image",
        image.to_str().unwrap(),
        "--command",
        "park behind the red van",
        "--out-npy",
        npy.to_str().unwrap(),
    ]));
    std::fs::read(npy).unwrap()
}

#[test]
fn torch_save_files_import_as_the_safetensors_path_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let reference = match reference_torch::find(d) {
        Ok(r) => r,
        Err(why) => {
            return reference_torch::skipped(
                "torch_save_files_import_as_the_safetensors_path_does",
                &why,
            );
        }
    };
    let orig = d.join("orig.model");
    let o = orig.to_str().unwrap();
    ok(&regseg(&[
        "model", "new", "--preset", "demo", "--seed", "3", "--out", o,
    ]));
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/torch_save_checkpoints.py");
    ok(&reference
        .command()
        .arg(&script)
        .arg(&orig)
        .arg(d)
        .output()
        .unwrap());

    let import = |backbone: &str, head: &str, out: &str| {
        regseg(&[
            "model",
            "import-reference",
            "--preset",
            "demo",
            "--backbone",
            d.join(backbone).to_str().unwrap(),
            "--head",
            d.join(head).to_str().unwrap(),
            "--out",
            d.join(out).to_str().unwrap(),
        ])
    };
    let base = ok(&import(
        "backbone.safetensors",
        "head.safetensors",
        "st.model",
    ));
    assert!(base.contains("120 backbone + 101 head tensors"), "{base}");
    let zip = ok(&import(
        "deeplab-resnet.pth.tar",
        "rnr-joint.pth",
        "zip.model",
    ));
    for says in [
        "deeplab-resnet.pth.tar: torch.save (zip); its state_dict entry (also in the file: \
         epoch, optimizer, best_pred); a whole DeepLab checkpoint: its 120 backbone.* tensors \
         taken, 6 others ignored (aspp.* 3, decoder.* 3)",
        "rnr-joint.pth: torch.save (zip); 101 module. prefixes stripped",
        "120 backbone + 101 head tensors, 0 words; nothing missing or unexpected (6 ignored)",
    ] {
        assert!(zip.contains(says), "{says}\n{zip}");
    }
    let legacy = ok(&import(
        "deeplab-resnet-legacy.pth.tar",
        "rnr-joint-legacy.pth",
        "legacy.model",
    ));
    for says in [
        "deeplab-resnet-legacy.pth.tar: torch.save (legacy); its state_dict entry",
        "rnr-joint-legacy.pth: torch.save (legacy); its state_dict entry (also in the file: epoch)",
    ] {
        assert!(legacy.contains(says), "{says}\n{legacy}");
    }

    // Every tensor arrives bit for bit (views and shared storages included), and the
    // maps are the safetensors path's.
    let want = tensors(&orig);
    let image = test_image(d, 320, 180);
    let map = predict_map(&d.join("st.model"), &image, &d.join("st.npy"));
    for m in ["st.model", "zip.model", "legacy.model"] {
        assert_eq!(tensors(&d.join(m)), want, "{m}");
        let npy = d.join(format!("{m}.npy"));
        assert_eq!(predict_map(&d.join(m), &image, &npy), map, "{m}");
    }

    // The words of a project's commands, kept from a GloVe file.
    let glove = d.join("glove.txt");
    let row = |w: &str| format!("{w} {}\n", vec!["0.5"; 300].join(" "));
    std::fs::write(&glove, ["the", "van", ".", "zebra"].map(row).concat()).unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("dataset/sample");
    let out = ok(&regseg(&[
        "model",
        "import-reference",
        "--preset",
        "demo",
        "--backbone",
        d.join("deeplab-resnet.pth.tar").to_str().unwrap(),
        "--head",
        d.join("rnr-joint.pth").to_str().unwrap(),
        "--glove",
        glove.to_str().unwrap(),
        "--vocab-from",
        sample.to_str().unwrap(),
        "--out",
        d.join("words.model").to_str().unwrap(),
    ]));
    assert!(out.contains("101 head tensors, 3 words"), "{out}");

    // A pickle that would run a command is refused, naming the file; nothing ran.
    let err = fails(&import("hostile.pth", "rnr-joint.pth", "x.model"));
    assert!(
        err.contains("hostile.pth: its state_dict entry is a posix.system object, not a dict"),
        "{err}"
    );
    assert!(!d.join("PWNED").exists());
    // A file cut short, and the joint model given as the backbone.
    let full = std::fs::read(d.join("rnr-joint-legacy.pth")).unwrap();
    std::fs::write(d.join("cut.pth"), &full[..full.len() / 2]).unwrap();
    let err = fails(&import("deeplab-resnet.pth.tar", "cut.pth", "x.model"));
    assert!(
        err.contains("cut.pth: storage") && err.contains("cut short"),
        "{err}"
    );
    let err = fails(&import("rnr-joint.pth", "rnr-joint.pth", "x.model"));
    assert!(
        err.contains("rnr-joint.pth (backbone) does not match the reference names and shapes: 120 missing: bn1.bias"),
        "{err}"
    );
    assert!(!d.join("x.model").exists());
}
