//! One training step (forward, BCE loss, backward) on a batch of 8 on the CPU with 2
//! threads, the frozen backbone's features computed image by image (what a training run
//! without the feature cache does every epoch, and what an epoch 1 with it does) against
//! taken from the cache (every later epoch). An epoch is its batches times this, plus the
//! loader. For `demo` (224) and `rnr` (448); `benches/rnr_reference_forward.py --bench`
//! times the reference PyTorch forward in the same run.
//!
//! Weights and inputs are random (seeded): the time does not depend on the values.

use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use regseg_model::backbone::Features;
use regseg_model::layers::InitMode;
use regseg_model::net::{Net, bce_with_logits_loss};
use regseg_model::text_encoder::Words;
use regseg_text::config::ModelConfig;
use tch::{Device, Kind, Tensor};

const BATCH: i64 = 8;

fn cat(per: &[Features]) -> Features {
    Features::cat(per, Device::Cpu)
}

fn steps(c: &mut Criterion) {
    tch::set_num_threads(2);
    for (preset, samples, secs) in [("demo", 10, 20), ("rnr", 10, 60)] {
        let mut group = c.benchmark_group("train_step_batch8_cpu_2threads");
        group
            .sampling_mode(SamplingMode::Flat)
            .sample_size(samples)
            .measurement_time(Duration::from_secs(secs))
            .warm_up_time(Duration::from_secs(3));
        let config = ModelConfig::preset(preset).unwrap();
        tch::manual_seed(0);
        let net = Net::new(&config, Device::Cpu, InitMode::Random).unwrap();
        let s = config.preprocessing.image_size;
        let t = config.preprocessing.max_words;
        let images: Vec<Tensor> = (0..BATCH)
            .map(|_| Tensor::randn([1, 3, s, s], (Kind::Float, Device::Cpu)))
            .collect();
        let words = Tensor::randn([BATCH, t, config.word_dim], (Kind::Float, Device::Cpu));
        let mask = Tensor::ones([BATCH, t], (Kind::Bool, Device::Cpu));
        let target = Tensor::rand([BATCH, 1, s, s], (Kind::Float, Device::Cpu)).gt(0.9);
        let step = |f: &Features| {
            let logits = net.forward_from_features_t(f, Words::Vectors(&words), &mask, true);
            let loss = bce_with_logits_loss(&logits, &target.to_kind(Kind::Float));
            loss.backward();
            loss.double_value(&[])
        };
        group.bench_function(format!("{preset}_backbone_per_image"), |b| {
            b.iter(|| {
                let per: Vec<Features> = images.iter().map(|i| net.backbone_features(i)).collect();
                step(&cat(&per))
            })
        });
        let cached = cat(&images
            .iter()
            .map(|i| net.backbone_features(i))
            .collect::<Vec<_>>());
        group.bench_function(format!("{preset}_features_cached"), |b| {
            b.iter(|| step(&cached))
        });
        group.finish();
    }
}

criterion_group!(benches, steps);
criterion_main!(benches);
