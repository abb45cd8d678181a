//! Opening a project of 10,000 samples (the spec's size), state folded.

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_core::category::Category;
use regseg_core::project::{Project, Role};
use regseg_core::sample::{Box3d, Sample, Split};

mod common;
use common::COMMANDS;

fn samples(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|i| {
            let split = [Split::Train, Split::Val, Split::Test][i % 3];
            let mut s = common::sample(i, split, format!("img_train_{i}.jpg"), &COMMANDS[..4]);
            // The full record an import writes, 3-D box included: what open has to parse.
            s.box3d = Some(Box3d {
                translation: [1.2, 1.5, 23.4],
                size: [1.9, 4.6, 1.7],
                rotation: [0.5, -0.5, 0.5, -0.5],
            });
            s
        })
        .collect()
}

fn open_project(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    let file = common::project_file("bench", &[("m", &[Role::Maintainer])], "images");
    Project::create(&root, file, &samples(10_000)).expect("create");
    c.bench_function("project_open_10k_samples", |b| {
        b.iter(|| {
            let p = Project::open(&root).expect("open");
            let n = p
                .samples()
                .iter()
                .filter(|s| s.suggested_category != Category::Other)
                .count();
            std::hint::black_box(n)
        })
    });
}

criterion_group!(benches, open_project);
criterion_main!(benches);
