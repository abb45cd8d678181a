//! Pre-annotation of one sample on the CPU with 2 threads: cold (image preprocessing,
//! backbone, fusion and head) and with the image's backbone features cached (fusion and
//! head only: a second command on the same image, or a re-run after editing the command).
//!
//! - `demo`: the whole `Preannotator::propose` path from a decoded 1600 x 900 image
//!   (budget: cold <= 0.2 s, cached <= 0.5 x cold);
//! - `rnr`: the network alone at 448 (backbone + rest vs rest), beside
//!   `benches/rnr_reference_forward.py`, the same network in plain PyTorch, which
//!   `./dev bench` runs after this.
//!
//! Weights are random (seeded): the time does not depend on the values.

use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use image::RgbImage;
use regseg_model::layers::InitMode;
use regseg_model::model_file::{Model, Provenance};
use regseg_model::net::Net;
use regseg_model::preannotate::Preannotator;
use regseg_model::text_encoder::Words;
use regseg_model::torchscript::CodeConsent;
use regseg_text::config::{Embedding, ModelConfig};
use regseg_text::vocab::Vocabulary;
use tch::{Device, Kind, Tensor};

fn scene() -> RgbImage {
    RgbImage::from_fn(1600, 900, |x, y| {
        let v = ((x * 7 + y * 13) % 251) as u8;
        image::Rgb([v, v.wrapping_mul(3), 255 - v])
    })
}

fn demo(c: &mut Criterion) {
    tch::set_num_threads(2);
    let mut group = c.benchmark_group("preannotate_cpu_2threads");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(20)
        .measurement_time(Duration::from_secs(10))
        .warm_up_time(Duration::from_secs(2));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.model");
    let mut config = ModelConfig::demo();
    let words: Vec<String> = ["park", "behind", "the", "red", "van", "follow", "bus"]
        .iter()
        .map(|w| w.to_string())
        .collect();
    config.embedding = Embedding::Learned {
        vocab_size: words.len() as i64 + 2,
    };
    tch::manual_seed(0);
    let net = Net::new(&config, Device::Cpu, InitMode::Random).unwrap();
    let vocab = Vocabulary::learned(words.clone(), config.word_dim as usize);
    Model::new(net, vocab, Provenance::now("bench", vec![]))
        .unwrap()
        .save(&path)
        .unwrap();
    let mut pre = Preannotator::open(&path, Device::Cpu, &CodeConsent::GRANTED).unwrap();
    let img = scene();
    group.bench_function("demo_224_cold", |b| {
        b.iter(|| {
            pre.clear_cache();
            pre.propose(&img, "scene", "park behind the red van")
                .unwrap()
        })
    });
    pre.propose(&img, "scene", "park behind the red van")
        .unwrap();
    group.bench_function("demo_224_features_cached", |b| {
        b.iter(|| pre.propose(&img, "scene", "follow the bus").unwrap())
    });
    group.finish();
}

fn rnr(c: &mut Criterion) {
    tch::set_num_threads(2);
    let mut group = c.benchmark_group("preannotate_cpu_2threads");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(3));
    let config = ModelConfig::rnr();
    tch::manual_seed(0);
    let net = Net::new(&config, Device::Cpu, InitMode::Random).unwrap();
    let s = config.preprocessing.image_size;
    let t = config.preprocessing.max_words;
    let image = Tensor::randn([1, 3, s, s], (Kind::Float, Device::Cpu));
    let words = Tensor::randn([1, t, config.word_dim], (Kind::Float, Device::Cpu));
    let mut mask = vec![false; t as usize];
    mask[..12].iter_mut().for_each(|m| *m = true);
    let mask = Tensor::from_slice(&mask).view([1, t]);
    group.bench_function("rnr_448_cold", |b| {
        b.iter(|| net.probabilities(&image, Words::Vectors(&words), &mask))
    });
    let features = net.backbone_features(&image);
    group.bench_function("rnr_448_features_cached", |b| {
        b.iter(|| net.probabilities_from_features(&features, Words::Vectors(&words), &mask))
    });
    group.finish();
}

criterion_group!(benches, demo, rnr);
criterion_main!(benches);
