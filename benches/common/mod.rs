//! Fixtures the benches share: a sample at the budget's data size and a project file.
#![allow(dead_code)] // each bench uses its own subset

use std::collections::BTreeMap;

use regseg_core::project::{Member, ProjectFile, Role};
use regseg_core::sample::{Box2d, NuscenesIds, Sample, Split};

pub const COMMANDS: [&str; 6] = [
    "park behind the red van on the right",
    "follow the white car in the left lane",
    "turn right at the intersection after the bus",
    "switch to the left lane behind the silver truck",
    "slow down, the pedestrian is crossing",
    "keep going straight past the parked cars",
];

/// Sample `i` of a generated project: a 1600 x 900 image, a box, nuScenes ids, a release
/// index; `commands` are cycled through.
pub fn sample(i: usize, split: Split, image: String, commands: &[&str]) -> Sample {
    Sample {
        image_size: Some([1600, 900]),
        box2d: Some(Box2d {
            x: 800.0,
            y: 450.0,
            w: 60.0,
            h: 40.0,
        }),
        object_class: Some("vehicle.car".into()),
        nuscenes: NuscenesIds {
            scene_token: Some(format!("{:032x}", i / 10)),
            sample_token: Some(format!("{:032x}", i / 3)),
            box_token: Some(format!("{:032x}", i * 7)),
        },
        rnr_index: Some(i as u32),
        ..Sample::new(
            format!("{:032x}", i as u128 * 0x9e37_79b9_7f4a_7c15),
            split,
            image,
            commands[i % commands.len()],
        )
    }
}

/// A project file with `roster` and one image folder.
pub fn project_file(name: &str, roster: &[(&str, &[Role])], images: &str) -> ProjectFile {
    ProjectFile {
        created: "2026-12-13T00:00:00Z".into(),
        image_roots: BTreeMap::from([("main".into(), images.into())]),
        ..ProjectFile::new(
            name,
            roster
                .iter()
                .map(|(n, roles)| Member::new(*n, roles))
                .collect(),
        )
    }
}

/// The project's seeded generator, so every run benches the same data (and the Python
/// peers read the same files).
pub use regseg_core::rng::Rng;

/// Uniform in [lo, hi), as f32 (the benches' image coordinates).
pub fn uniform(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    rng.range(lo as f64, hi as f64) as f32
}
