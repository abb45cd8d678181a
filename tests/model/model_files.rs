//! The RNR model through the CLI and the library: parameter counts of the `rnr` preset,
//! importing reference-format safetensors (exact names and shapes from
//! `tests/data/reference/rnr_*_state_dict.tsv`) and predicting with the result, refusals naming the
//! tensor, the model file round trip, and TorchScript (traced with tch itself).

use std::path::{Path, PathBuf};
use std::process::Output;

use regseg_model::layers::InitMode;
use regseg_model::model_file::{Model, Provenance};
use regseg_model::net::Net;
use regseg_model::predict::{self, Segmenter};
use regseg_model::torchscript::{self, CodeConsent, Output as TsOutput, TorchScriptModel};
use regseg_text::config::{Embedding, ModelConfig, Tokenizer};
use regseg_text::vocab::Vocabulary;
use tch::{Device, Kind, Tensor};

use crate::common::{ok, regseg, regseg_in};
use crate::reference_torch;

pub(crate) fn fails(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "expected a failure; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn spec_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference")
}

/// (name, shape, is_int64) rows of a state-dict TSV.
fn tsv(name: &str) -> Vec<(String, Vec<i64>, bool)> {
    let text = std::fs::read_to_string(spec_dir().join(name)).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            let shape: Vec<i64> = f[1]
                .trim_matches(['[', ']'])
                .split(',')
                .filter(|s| !s.trim().is_empty())
                .map(|s| s.trim().parse().unwrap())
                .collect();
            (f[0].to_string(), shape, f[2] == "torch.int64")
        })
        .collect()
}

/// Random values of a sane scale for each reference tensor.
fn reference_tensor(name: &str, shape: &[i64], int: bool) -> Tensor {
    let opts = (Kind::Float, Device::Cpu);
    if int {
        return Tensor::from(7i64).view(shape);
    }
    let last = name.rsplit('.').next().unwrap();
    match (last, shape.len()) {
        ("running_var", _) => Tensor::rand(shape, opts) + 0.5,
        ("running_mean", _) | ("bias", _) => Tensor::randn(shape, opts) * 0.01,
        (_, 1) => Tensor::rand(shape, opts) * 0.2 + 0.9,
        _ => {
            let fan_in: i64 = shape[1..].iter().product();
            Tensor::randn(shape, opts) * (1.0 / fan_in as f64).sqrt()
        }
    }
}

fn write_reference(path: &Path, rows: &[(String, Vec<i64>, bool)]) {
    let tensors: Vec<(String, Tensor)> = rows
        .iter()
        .map(|(n, s, i)| (n.clone(), reference_tensor(n, s, *i)))
        .collect();
    Tensor::write_safetensors(&tensors, path).unwrap();
}

/// The two reference files (backbone, head) in `dir`.
fn write_reference_files(dir: &Path) -> (PathBuf, PathBuf) {
    tch::manual_seed(42);
    let backbone = dir.join("backbone.safetensors");
    let head = dir.join("head.safetensors");
    write_reference(&backbone, &tsv("rnr_backbone_state_dict.tsv"));
    write_reference(&head, &tsv("rnr_tbm_state_dict.tsv"));
    (backbone, head)
}

pub(crate) fn test_image(dir: &Path, w: u32, h: u32) -> PathBuf {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([
            (x * 255 / w) as u8,
            (y * 255 / h) as u8,
            ((x + y) % 256) as u8,
        ])
    });
    let p = dir.join("scene.png");
    img.save(&p).unwrap();
    p
}

fn json_of(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).unwrap()
}

#[test]
fn info_rnr_preset_counts_match_the_reference() {
    let j = json_of(&regseg(&["model", "info", "--preset", "rnr", "--json"]));
    assert_eq!(j["trainable"], 81_550_208);
    assert_eq!(j["frozen"], 42_500_160);
    let text = ok(&regseg(&["model", "info", "--preset", "rnr"]));
    assert!(text.contains("trainable parameters: 81,550,208"), "{text}");
    assert!(text.contains("frozen parameters: 42,500,160"), "{text}");
    // The rnr preset's variables are exactly the reference's names and shapes.
    let net = Net::new(&ModelConfig::rnr(), Device::Cpu, InitMode::Zeros).unwrap();
    let mut ours: Vec<(String, Vec<i64>, bool)> = net
        .var_specs()
        .into_iter()
        .map(|v| (v.name, v.shape, v.kind == Kind::Int64))
        .collect();
    let mut want = tsv("rnr_backbone_state_dict.tsv");
    want.extend(tsv("rnr_tbm_state_dict.tsv"));
    ours.sort();
    want.sort();
    assert_eq!(ours.len(), want.len());
    for (a, b) in ours.iter().zip(&want) {
        assert_eq!(a, b);
    }
}

/// One test, so that the ~500 MB of reference files are written once and removed after.
#[test]
fn import_reference_then_predict_and_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let (backbone, head) = write_reference_files(dir.path());
    import_and_predict(dir.path(), &backbone, &head);
    refusals(dir.path(), &backbone, &head);
}

fn import_and_predict(dir: &Path, backbone: &Path, head: &Path) {
    let glove = dir.join("glove.txt");
    let vec = |s: f32| {
        (0..300)
            .map(|i| format!("{}", s * (i as f32 % 7.0 - 3.0) / 10.0))
            .collect::<Vec<_>>()
            .join(" ")
    };
    std::fs::write(
        &glove,
        format!("Park {}\ncar {}\n. {}\n", vec(1.0), vec(-0.5), vec(0.2)),
    )
    .unwrap();
    let model = dir.join("rnr.safetensors");
    let (b, h, g, m) = (
        backbone.to_str().unwrap(),
        head.to_str().unwrap(),
        glove.to_str().unwrap(),
        model.to_str().unwrap(),
    );
    let out = ok(&regseg(&[
        "model",
        "import-reference",
        "--backbone",
        b,
        "--head",
        h,
        "--glove",
        g,
        "--out",
        m,
    ]));
    assert!(out.contains("nothing missing or unexpected"), "{out}");
    assert!(out.contains("624 backbone + 101 head tensors"), "{out}");

    // The values arrive under the same names, bit for bit.
    let model_bytes = std::fs::read(&model).unwrap();
    let st_model = safetensors::SafeTensors::deserialize(&model_bytes).unwrap();
    let head_bytes = std::fs::read(head).unwrap();
    let st_head = safetensors::SafeTensors::deserialize(&head_bytes).unwrap();
    for name in [
        "transformer_encoder.layers.0.self_attn.in_proj_weight",
        "conv_upsample.deconv.6.0.weight",
        "aspp_decoder.convs.4.2.running_var",
        "conv_fuse.1.num_batches_tracked",
    ] {
        assert_eq!(
            st_model.tensor(name).unwrap().data(),
            st_head.tensor(name).unwrap().data(),
            "{name}"
        );
    }
    let (_, meta) = safetensors::SafeTensors::read_metadata(&model_bytes).unwrap();
    let meta = meta.metadata().clone().unwrap();
    assert_eq!(meta["regseg.format"], "regseg-model");
    let provenance: serde_json::Value = serde_json::from_str(&meta["regseg.provenance"]).unwrap();
    assert_eq!(provenance["source"], "import-reference");
    let vocab: serde_json::Value = serde_json::from_str(&meta["regseg.vocabulary"]).unwrap();
    assert_eq!(vocab["words"], serde_json::json!(["Park", "car", "."]));
    assert_eq!(
        st_model.tensor("vocabulary.vectors").unwrap().shape(),
        [3, 300]
    );
    drop(st_model);
    drop(model_bytes);

    let img = test_image(dir, 320, 180);
    let (npy, mask, overlay) = (
        dir.join("p.npy"),
        dir.join("mask.png"),
        dir.join("overlay.png"),
    );
    let j = json_of(&regseg(&[
        "predict",
        "--model",
        m,
        "--image",
        img.to_str().unwrap(),
        "--command",
        "Park behind the car.",
        "--out-npy",
        npy.to_str().unwrap(),
        "--out-mask",
        mask.to_str().unwrap(),
        "--out-overlay",
        overlay.to_str().unwrap(),
        "--threshold",
        "0.1",
        "--json",
    ]));
    assert_eq!(
        j["tokens"],
        serde_json::json!(["Park", "behind", "the", "car", "."])
    );
    assert_eq!(j["unknown_words"], serde_json::json!(["behind", "the"]));
    let p = j["max_probability"].as_f64().unwrap();
    assert!(p.is_finite() && (0.0..=1.0).contains(&p), "{p}");
    let npy_len = std::fs::metadata(&npy).unwrap().len();
    assert_eq!(npy_len, 128 + 448 * 448 * 4);
    let m = regseg_core::mask_png::read_png_file(&mask).unwrap();
    assert_eq!((m.width(), m.height()), (320, 180));
    let o = image::open(&overlay).unwrap();
    assert_eq!((o.width(), o.height()), (320, 180));
    std::fs::remove_file(&model).unwrap();
}

/// A file missing a tensor, or with a wrong shape or an extra tensor, is refused, naming
/// the tensors.
fn refusals(dir: &Path, backbone: &Path, head: &Path) {
    let ones = |rows: &[(String, Vec<i64>, bool)], path: &Path| {
        let t: Vec<(String, Tensor)> = rows
            .iter()
            .map(|(n, s, i)| {
                let kind = if *i { Kind::Int64 } else { Kind::Float };
                (n.clone(), Tensor::ones(s.as_slice(), (kind, Device::Cpu)))
            })
            .collect();
        Tensor::write_safetensors(&t, path).unwrap();
    };
    let out = dir.join("out.safetensors");
    let o = out.to_str().unwrap();

    // A head file missing one tensor.
    let mut rows = tsv("rnr_tbm_state_dict.tsv");
    rows.retain(|(n, _, _)| n != "transformer_encoder.norm.bias");
    let missing = dir.join("missing.safetensors");
    ones(&rows, &missing);
    let err = fails(&regseg(&[
        "model",
        "import-reference",
        "--backbone",
        backbone.to_str().unwrap(),
        "--head",
        missing.to_str().unwrap(),
        "--out",
        o,
    ]));
    assert!(
        err.contains("1 missing: transformer_encoder.norm.bias"),
        "{err}"
    );

    // A backbone file with one wrong shape and one extra tensor.
    let mut rows = tsv("rnr_backbone_state_dict.tsv");
    for r in rows.iter_mut() {
        if r.0 == "layer3.7.conv2.weight" {
            r.1 = vec![256, 256, 1, 1];
        }
    }
    rows.push(("fc.weight".into(), vec![10, 2048], false));
    std::fs::remove_file(&missing).unwrap();
    let wrong = dir.join("wrong.safetensors");
    ones(&rows, &wrong);
    let err = fails(&regseg(&[
        "model",
        "import-reference",
        "--backbone",
        wrong.to_str().unwrap(),
        "--head",
        head.to_str().unwrap(),
        "--out",
        o,
    ]));
    assert!(
        err.contains(
            "layer3.7.conv2.weight: expected [256, 256, 3, 3] f32, found [256, 256, 1, 1] f32"
        ),
        "{err}"
    );
    assert!(err.contains("1 unexpected: fc.weight"), "{err}");
    assert!(!out.exists());
}

fn tiny_config() -> ModelConfig {
    let mut c = ModelConfig::demo();
    c.channels = 16;
    c.heads = 4;
    c.ff_dim = 32;
    c.aspp_channels = 16;
    c.head_widths = [16, 8, 8];
    c.preprocessing.image_size = 64;
    c.preprocessing.max_words = 8;
    c
}

fn tiny_glove() -> Vocabulary {
    let words: Vec<String> = ["go", "left", "car", "."]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let vectors: Vec<f32> = (0..words.len() * 300)
        .map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0)
        .collect();
    Vocabulary::vectors(words, vectors, 300).unwrap()
}

fn tiny_model(embedding: Embedding, seed: i64) -> Model {
    let mut c = tiny_config();
    let vocab = match embedding {
        Embedding::Glove => tiny_glove(),
        Embedding::Learned { .. } => {
            let v = Vocabulary::learned(["go".into(), "left".into()], 300);
            c.embedding = Embedding::Learned {
                vocab_size: v.len() as i64,
            };
            v
        }
    };
    tch::manual_seed(seed);
    let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
    Model::new(net, vocab, Provenance::now("test", vec![])).unwrap()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn model_file_round_trip_gives_the_same_output() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::open(test_image(dir.path(), 96, 80))
        .unwrap()
        .to_rgb8();
    for embedding in [Embedding::Glove, Embedding::Learned { vocab_size: 0 }] {
        let model = tiny_model(embedding.clone(), 5);
        let path = dir.path().join("m.safetensors");
        model.save(&path).unwrap();
        let back = Model::load(&path, Device::Cpu).unwrap();
        assert_eq!(back.net.config(), model.net.config());
        assert_eq!(back.vocab, model.vocab);
        assert_eq!(back.provenance, model.provenance);
        let a = predict::predict(&model, &img, "go left.").unwrap();
        let b = predict::predict(&back, &img, "go left.").unwrap();
        assert_eq!(a.probabilities, b.probabilities, "{embedding:?}");
        // A file whose tensors do not fit its config is refused, naming the tensor.
        let mut vars = Tensor::read_safetensors(&path).unwrap();
        vars.retain(|(n, _)| n != "conv_3x3.layer3.0.bias");
        let bytes = std::fs::read(&path).unwrap();
        let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
        let meta = meta.metadata().clone().unwrap();
        let broken = dir.path().join("broken.safetensors");
        regseg_model::model_file::write_tensors(&broken, vars, meta).unwrap();
        let err = Model::load(&broken, Device::Cpu).err().unwrap().to_string();
        assert!(err.contains("1 missing: conv_3x3.layer3.0.bias"), "{err}");
    }
}

/// Model files name their tokeniser: one saved with the earlier `words_punct` rules loads
/// with them and tokenises exactly as before; new models default to spaCy's rules.
#[test]
fn model_files_keep_their_tokenizer() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(tiny_config().preprocessing.tokenizer, Tokenizer::Spacy);
    let command = "Don't go (left), car.";
    for (tokenizer, name, tokens) in [
        (
            Tokenizer::WordsPunct,
            "words_punct",
            vec!["Don't", "go", "(", "left", ")", ",", "car", "."],
        ),
        (
            Tokenizer::Whitespace,
            "whitespace",
            vec!["Don't", "go", "(left),", "car."],
        ),
        (
            Tokenizer::Spacy,
            "spacy",
            vec!["Do", "n't", "go", "(", "left", ")", ",", "car"],
        ),
    ] {
        let mut model = tiny_model(Embedding::Glove, 3);
        let mut c = model.net.config().clone();
        c.preprocessing.tokenizer = tokenizer;
        tch::manual_seed(3);
        model.net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
        let path = dir.path().join(format!("{name}.safetensors"));
        model.save(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
        let header = format!("{:?}", meta.metadata());
        assert!(
            header.contains(&format!("\\\"tokenizer\\\":\\\"{name}\\\"")),
            "{header}"
        );
        let back = Model::load(&path, Device::Cpu).unwrap();
        let p = &back.net.config().preprocessing;
        assert_eq!(p.tokenizer, tokenizer);
        // T = 8 in the tiny config: spaCy's nine tokens are truncated to eight.
        let e = regseg_model::preprocess::encode_command(command, &back.vocab, p);
        assert_eq!(e.tokens, tokens, "{name}");
    }
}

#[test]
fn torchscript_traced_with_tch_loads_and_predicts() {
    let dir = tempfile::tempdir().unwrap();
    // A hand-made module: probability = sigmoid(mean image channel + mean of real words'
    // first feature), at 64 x 64.
    let inputs = [
        Tensor::zeros([1, 3, 64, 64], (Kind::Float, Device::Cpu)),
        Tensor::zeros([1, 8, 300], (Kind::Float, Device::Cpu)),
        Tensor::ones([1, 8], (Kind::Bool, Device::Cpu)),
    ];
    let mut f = |x: &[Tensor]| {
        let img = x[0].mean_dim([1i64].as_slice(), true, Kind::Float);
        let m = x[2].to_kind(Kind::Float);
        let w = (x[1].select(2, 0) * &m).sum(Kind::Float) / m.sum(Kind::Float).clamp_min(1.0);
        vec![(img + w).sigmoid()]
    };
    let module = tch::CModule::create_by_tracing("Toy", "forward", &inputs, &mut f).unwrap();
    let pt = dir.path().join("toy.pt");
    module.save(&pt).unwrap();
    let vocab_path = dir.path().join("toy.vocab.safetensors");
    regseg_model::model_file::save_vocabulary(&vocab_path, &tiny_glove()).unwrap();
    let mut p = tiny_config().preprocessing;
    p.image_size = 64;
    let sidecar = torchscript::Sidecar {
        format: torchscript::FORMAT.into(),
        output: TsOutput::Probabilities,
        threshold: 0.5,
        word_dim: 300,
        preprocessing: p,
        vocabulary: Some("toy.vocab.safetensors".into()),
    };
    std::fs::write(
        torchscript::sidecar_path(&pt),
        serde_json::to_string(&sidecar).unwrap(),
    )
    .unwrap();
    let ts = TorchScriptModel::load(&pt, Device::Cpu).unwrap();
    let img = image::RgbImage::from_pixel(50, 40, image::Rgb([128, 128, 128]));
    let pred = predict::predict(&ts, &img, "go car").unwrap();
    assert_eq!(pred.size, 64);
    // Expected by hand: mean normalised grey + mean of the two words' first components.
    let grey: f32 = (0..3)
        .map(|c| (128.0 / 255.0 - [0.485, 0.456, 0.406][c]) / [0.229, 0.224, 0.225][c])
        .sum::<f32>()
        / 3.0;
    let v = tiny_glove();
    let w = (v.vector("go").unwrap()[0] + v.vector("car").unwrap()[0]) / 2.0;
    let want = 1.0 / (1.0 + (-(grey + w)).exp());
    assert!(
        (pred.probabilities[100] - want).abs() < 1e-5,
        "{} vs {want}",
        pred.probabilities[100]
    );
    // predict::open tells TorchScript from a model file.
    let opened = predict::open(&pt, Device::Cpu, &CodeConsent::GRANTED).unwrap();
    assert!(opened.describe().starts_with("TorchScript"));

    // TorchScript is code: without the user's yes a module is not loaded, and the CLI says
    // why and what to pass.
    let refused = predict::open(&pt, Device::Cpu, &CodeConsent::REFUSED)
        .err()
        .expect("refused without consent");
    let why = format!("{refused:#}");
    assert!(
        why.contains("runs the code it contains") && why.contains("--allow-torchscript"),
        "{why}"
    );
    let image = dir.path().join("grey.png");
    img.save(&image).unwrap();
    let home = dir.path().join("home");
    let predict_with = |module: &Path, yes: bool| {
        let mut args = vec![
            "predict",
            "--model",
            module.to_str().unwrap(),
            "--image",
            image.to_str().unwrap(),
            "--command",
            "go car",
        ];
        if yes {
            args.push("--allow-torchscript");
        }
        regseg_in(&home, &args)
    };
    let err = fails(&predict_with(&pt, false));
    assert!(err.contains("runs the code it contains"), "{err}");
    let out = predict_with(&pt, true);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("is a TorchScript module: loading it runs"),
        "the CLI says so when it loads one"
    );
    // A project's own models/ is shared and may be hostile: its modules ask too, once per
    // content. The yes given above is remembered for these bytes, wherever they lie.
    let project = dir.path().join("project");
    std::fs::create_dir_all(project.join("models")).unwrap();
    let own = project.join("models/toy.pt");
    let other = tch::CModule::create_by_tracing("Other", "forward", &inputs, &mut |x| {
        vec![
            x[0].mean_dim([1i64].as_slice(), true, Kind::Float)
                .sigmoid(),
        ]
    })
    .unwrap();
    other.save(&own).unwrap();
    std::fs::copy(
        torchscript::sidecar_path(&pt),
        torchscript::sidecar_path(&own),
    )
    .unwrap();
    std::fs::copy(&vocab_path, project.join("models/toy.vocab.safetensors")).unwrap();
    let err = fails(&predict_with(&own, false));
    assert!(
        err.contains("models/toy.pt") && err.contains("you have not said yes to this content"),
        "{err}"
    );
    ok(&predict_with(&own, true));
    ok(&predict_with(&own, false));
    assert_eq!(
        std::fs::read_dir(home.join("trusted-code"))
            .unwrap()
            .count(),
        2,
        "one yes per content"
    );
    // New bytes under the same name ask again; known bytes under a new name do not.
    std::fs::copy(&pt, &own).unwrap();
    ok(&predict_with(&own, false));
    std::fs::write(&own, b"PK\x03\x04 other bytes").unwrap();
    let err = fails(&predict_with(&own, false));
    assert!(err.contains("you have not said yes"), "{err}");
}

#[test]
fn torchscript_export_predicts_like_the_native_model() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::open(test_image(dir.path(), 70, 90))
        .unwrap()
        .to_rgb8();
    for (embedding, output) in [
        (Embedding::Glove, TsOutput::Probabilities),
        (Embedding::Learned { vocab_size: 0 }, TsOutput::Logits),
    ] {
        let mut model = tiny_model(embedding, 9);
        let pt = dir.path().join("m.pt");
        torchscript::export(&mut model, &pt, output).unwrap();
        assert!(model.net.var_store().trainable_variables()[0].requires_grad());
        let ts = TorchScriptModel::load(&pt, Device::Cpu).unwrap();
        assert_eq!(ts.sidecar().output, output);
        for cmd in ["go left .", "car tree go"] {
            let a = predict::predict(&model, &img, cmd).unwrap();
            let b = predict::predict(&ts, &img, cmd).unwrap();
            let d = max_abs_diff(&a.probabilities, &b.probabilities);
            assert!(d < 1e-5, "{output:?} {cmd:?}: {d}");
        }
        assert_eq!(ts.threshold(), model.net.config().threshold);
    }
}

#[test]
fn new_demo_model_through_the_cli_and_predict() {
    let dir = tempfile::tempdir().unwrap();
    let words = dir.path().join("words.txt");
    std::fs::write(&words, "park\nthe\ncar\nleft\n").unwrap();
    let m = dir.path().join("demo.safetensors");
    let m2 = dir.path().join("demo2.safetensors");
    for path in [&m, &m2] {
        let out = ok(&regseg(&[
            "model",
            "new",
            "--preset",
            "demo",
            "--seed",
            "3",
            "--vocab",
            words.to_str().unwrap(),
            "--out",
            path.to_str().unwrap(),
        ]));
        assert!(out.contains("6 words"), "{out}");
    }
    // Same seed, same weights.
    let (a, b) = (std::fs::read(&m).unwrap(), std::fs::read(&m2).unwrap());
    let (sa, sb) = (
        safetensors::SafeTensors::deserialize(&a).unwrap(),
        safetensors::SafeTensors::deserialize(&b).unwrap(),
    );
    for name in [
        "layer4.1.conv2.weight",
        "text_encoder.embedding.weight",
        "aspp_decoder.project.0.weight",
    ] {
        assert_eq!(
            sa.tensor(name).unwrap().data(),
            sb.tensor(name).unwrap().data(),
            "{name}"
        );
    }
    let info = json_of(&regseg(&[
        "model",
        "info",
        "--model",
        m.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(info["config"]["embedding"]["kind"], "learned");
    assert_eq!(info["vocabulary"]["kind"], "learned");
    let img = test_image(dir.path(), 200, 120);
    let mask = dir.path().join("mask.png");
    let out = ok(&regseg(&[
        "predict",
        "--model",
        m.to_str().unwrap(),
        "--image",
        img.to_str().unwrap(),
        "--command",
        "park left of the red car",
        "--out-mask",
        mask.to_str().unwrap(),
    ]));
    assert!(out.contains("6 words (2 unknown)"), "{out}");
    let mk = regseg_core::mask_png::read_png_file(&mask).unwrap();
    assert_eq!((mk.width(), mk.height()), (200, 120));
}

/// Our forward pass against an independent plain-PyTorch implementation of the same
/// architecture (`benches/rnr_reference_forward.py --check`), loading the same model file.
/// PyTorch comes from the torch wheel `./dev setup` installs (see `reference_torch.rs`, or
/// `REGSEG_REFERENCE_PYTHON`); without it the test says on stderr that it skipped the
/// check, and fails in CI. `REGSEG_REFERENCE_FULL=1` adds the `rnr` and `demo` presets at
/// 448 x 448.
#[test]
fn reference_pytorch_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let reference = match reference_torch::find(dir.path()) {
        Ok(r) => r,
        Err(why) => return reference_torch::skipped("reference_pytorch_agrees", &why),
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/rnr_reference_forward.py");
    let mut cases = vec![("tiny-tbm", tiny_model(Embedding::Glove, 11))];
    let mut baseline = tiny_model(Embedding::Learned { vocab_size: 0 }, 12);
    let mut c = baseline.net.config().clone();
    c.arch = regseg_text::config::Arch::Baseline;
    tch::manual_seed(12);
    baseline.net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
    cases.push(("tiny-baseline-learned", baseline));
    if std::env::var("REGSEG_REFERENCE_FULL").is_ok_and(|v| v == "1") {
        for preset in ["rnr", "demo"] {
            tch::manual_seed(13);
            let c = ModelConfig::preset(preset).unwrap();
            let net = Net::new(&c, Device::Cpu, InitMode::Random).unwrap();
            let m =
                Model::new(net, Vocabulary::empty(300), Provenance::now("test", vec![])).unwrap();
            cases.push((preset, m));
        }
    }
    for (name, model) in cases {
        // Non-trivial BatchNorm statistics and biases (the defaults would hide mistakes).
        tch::no_grad(|| {
            for (n, mut t) in model.net.var_store().variables() {
                if n.ends_with("running_var") {
                    let _ = t.uniform_(0.5, 2.0);
                } else if n.ends_with("running_mean") || n.ends_with(".bias") {
                    let _ = t.uniform_(-0.1, 0.1);
                } else if n.ends_with(".weight") && t.dim() == 1 {
                    let _ = t.uniform_(0.5, 1.5);
                }
            }
        });
        let path = dir.path().join(format!("{name}.safetensors"));
        model.save(&path).unwrap();
        let io = dir.path().join(format!("{name}-io.safetensors"));
        let out = reference
            .command()
            .arg(&script)
            .args([
                "--check",
                path.to_str().unwrap(),
                "--out",
                io.to_str().unwrap(),
            ])
            .args(["--real-words", "5"])
            .output()
            .unwrap();
        ok(&out);
        let t: std::collections::HashMap<String, Tensor> =
            Tensor::read_safetensors(&io).unwrap().into_iter().collect();
        let run = |w: &str, m: &str| {
            tch::no_grad(|| {
                model.net.forward_t(
                    &t["image"],
                    regseg_model::text_encoder::Words::Vectors(&t[w]),
                    &t[m],
                    false,
                )
            })
        };
        let (a, b) = (run("words", "word_mask"), run("words_b", "word_mask_b"));
        let max = |x: &Tensor| x.abs().max().double_value(&[]);
        let (ta, tb) = (&t["logits"], &t["logits_b"]);
        let (scale, diff) = (max(ta), max(&(&a - ta)));
        // The text path alone: how the output moves with the command.
        let (text_scale, text_diff) = (max(&(tb - ta)), max(&((&b - &a) - (tb - ta))));
        eprintln!(
            "{name}: max |logit| {scale:.4e}, max |difference| {diff:.3e}; \
             text effect {text_scale:.4e}, its difference {text_diff:.3e}"
        );
        assert!(diff <= 1e-4 * scale, "{name}: {diff} (scale {scale})");
        assert!(text_scale > 0.0, "{name}: the command changes nothing");
        // The text path is a difference of logits, so it also carries their f32 rounding:
        // where the command moves the output little (the random baseline: 1e-5 on logits
        // of 8e-2), a few ulps of the logits would otherwise fail it.
        let rounding = 8.0 * f64::from(f32::EPSILON) * scale;
        assert!(
            text_diff <= 1e-3 * text_scale + rounding,
            "{name}: text path {text_diff} (scale {text_scale}, rounding {rounding:.3e})"
        );
    }
}

/// `regseg model half`: fp16 storage halves the file, loads as f32, and predicts what
/// the f32 file predicts within fp16's rounding.
#[test]
fn a_half_model_file_is_half_the_size_and_predicts_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let model = tiny_model(Embedding::Learned { vocab_size: 4 }, 31);
    let full = dir.path().join("full.model");
    model.save(&full).unwrap();
    let half = dir.path().join("half.model");
    ok(&regseg(&[
        "model",
        "half",
        "--model",
        full.to_str().unwrap(),
        "--out",
        half.to_str().unwrap(),
    ]));
    let (a, b) = (
        std::fs::metadata(&full).unwrap().len(),
        std::fs::metadata(&half).unwrap().len(),
    );
    assert!(b < a * 55 / 100, "{b} bytes against {a}");
    let back = Model::load(&half, Device::Cpu).unwrap();
    for (_, t) in back.net.var_store().variables() {
        assert!(
            matches!(t.kind(), Kind::Float | Kind::Int64),
            "{:?}",
            t.kind()
        );
    }
    let img = image::RgbImage::from_fn(96, 54, |x, y| {
        image::Rgb([(x * 2) as u8, (y * 4) as u8, 90])
    });
    let p = predict::predict(&model, &img, "go left.").unwrap();
    let q = predict::predict(&back, &img, "go left.").unwrap();
    let d = max_abs_diff(&p.probabilities, &q.probabilities);
    assert!(d < 2e-2, "fp16 storage moved a probability by {d}");
}
