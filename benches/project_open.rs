//! Opening a project of 10,000 samples (the spec's size), state folded.

use std::collections::BTreeMap;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg::core::category::{self, Category};
use regseg::core::project::{Member, Project, ProjectFile, Role, SCHEMA_VERSION, Settings};
use regseg::core::sample::{Box2d, Box3d, NuscenesIds, Sample, Split};

fn samples(n: usize) -> Vec<Sample> {
    let commands = [
        "park behind the red van on the right",
        "follow the white car in the left lane",
        "turn right at the intersection after the bus",
        "switch to the left lane behind the silver truck",
    ];
    (0..n)
        .map(|i| {
            let command = commands[i % commands.len()].to_string();
            Sample {
                token: format!("{:032x}", i as u128 * 0x9e37_79b9_7f4a_7c15),
                split: [Split::Train, Split::Val, Split::Test][i % 3],
                image: format!("img_train_{i}.jpg"),
                image_root: None,
                image_size: Some([1600, 900]),
                suggested_category: category::suggest(&command).category,
                command,
                box2d: Some(Box2d {
                    x: 800.0,
                    y: 450.0,
                    w: 60.0,
                    h: 40.0,
                }),
                box3d: Some(Box3d {
                    translation: [1.2, 1.5, 23.4],
                    size: [1.9, 4.6, 1.7],
                    rotation: [0.5, -0.5, 0.5, -0.5],
                }),
                object_class: Some("vehicle.car".into()),
                nuscenes: NuscenesIds {
                    scene_token: Some(format!("{:032x}", i / 10)),
                    sample_token: Some(format!("{:032x}", i / 3)),
                    box_token: Some(format!("{:032x}", i * 7)),
                },
                rnr_index: Some(i as u32),
                proposals: vec![],
            }
        })
        .collect()
}

fn open_project(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path().join("p");
    let file = ProjectFile {
        schema_version: SCHEMA_VERSION,
        name: "bench".into(),
        created: "2026-12-13T00:00:00Z".into(),
        settings: Settings::default(),
        roster: vec![Member {
            name: "m".into(),
            roles: vec![Role::Maintainer],
        }],
        image_roots: BTreeMap::from([("main".into(), "images".into())]),
    };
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
