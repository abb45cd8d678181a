//! One forward pass of the RNR model at 448 x 448 on the CPU with 2 threads, batch 1, no
//! gradient, eval mode: the `rnr` preset (TBM, ResNet-101, C = 512; budget: no slower than
//! the reference PyTorch implementation in the same run, ~0.7 s here; see
//! `benches/rnr_reference_forward.py`) and the `demo` preset (ResNet-18, C = 128).
//!
//! Weights are random (`InitMode::Random`, seeded): the time does not depend on the values.
//! Under `cargo test --all-targets` (no `--bench`) criterion runs each once, as a smoke
//! test.

use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use regseg_model::layers::InitMode;
use regseg_model::net::Net;
use regseg_model::text_encoder::Words;
use regseg_text::config::ModelConfig;
use tch::{Device, Kind, Tensor};

fn forward(c: &mut Criterion) {
    tch::set_num_threads(2);
    let mut group = c.benchmark_group("model_forward_448_cpu_2threads");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(3));
    for preset in ["rnr", "demo"] {
        let config = ModelConfig::preset(preset).unwrap();
        tch::manual_seed(0);
        let net = Net::new(&config, Device::Cpu, InitMode::Random).unwrap();
        let s = config.preprocessing.image_size;
        let t = config.preprocessing.max_words;
        let image = Tensor::randn([1, 3, s, s], (Kind::Float, Device::Cpu));
        let words = Tensor::randn([1, t, config.word_dim], (Kind::Float, Device::Cpu));
        let mut mask = vec![false; t as usize];
        mask[..12].iter_mut().for_each(|m| *m = true);
        let mask = Tensor::from_slice(&mask).view([1, t]);
        group.bench_function(preset, |b| {
            b.iter(|| net.probabilities(&image, Words::Vectors(&words), &mask))
        });
    }
    group.finish();
}

criterion_group!(benches, forward);
criterion_main!(benches);
