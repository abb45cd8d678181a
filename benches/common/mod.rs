//! Fixtures the benches share: a sample at the spec's data size and a project file.
#![allow(dead_code)] // each bench uses its own subset

use std::collections::BTreeMap;

use regseg::core::category;
use regseg::core::project::{Member, ProjectFile, Role, SCHEMA_VERSION, Settings};
use regseg::core::sample::{Box2d, NuscenesIds, Sample, Split};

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
    let command = commands[i % commands.len()].to_string();
    Sample {
        token: format!("{:032x}", i as u128 * 0x9e37_79b9_7f4a_7c15),
        split,
        image,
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
        box3d: None,
        object_class: Some("vehicle.car".into()),
        nuscenes: NuscenesIds {
            scene_token: Some(format!("{:032x}", i / 10)),
            sample_token: Some(format!("{:032x}", i / 3)),
            box_token: Some(format!("{:032x}", i * 7)),
        },
        rnr_index: Some(i as u32),
        proposals: vec![],
    }
}

/// A project file with `roster` and one image folder.
pub fn project_file(name: &str, roster: &[(&str, &[Role])], images: &str) -> ProjectFile {
    ProjectFile {
        schema_version: SCHEMA_VERSION,
        name: name.into(),
        created: "2026-12-13T00:00:00Z".into(),
        settings: Settings::default(),
        roster: roster
            .iter()
            .map(|(n, roles)| Member {
                name: n.to_string(),
                roles: roles.to_vec(),
            })
            .collect(),
        image_roots: BTreeMap::from([("main".into(), images.into())]),
    }
}

/// The project's seeded generator, so every run benches the same data (and the Python
/// peers read the same files).
pub use regseg::core::rng::Rng;

/// Uniform in [lo, hi), as f32 (the benches' image coordinates).
pub fn uniform(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    rng.range(lo as f64, hi as f64) as f32
}
