//! The pure core: samples, masks and their codecs, projects, names, confinement, drafts,
//! paint, metrics, superpixels, the data home.
//! Nothing in here depends on egui or tch, nor on the workflow (`regseg-workflow`).

pub mod atomic_file;
pub mod camera;
pub mod category;
pub mod click_region;
pub mod confine;
pub mod data_home;
pub mod degrade;
pub mod drafts;
pub mod horizon;
pub mod imagery;
pub mod length_bucket;
pub mod mask;
pub mod mask_png;
pub mod mask_store;
pub mod metrics;
pub mod names;
pub mod paint;
pub mod pieces;
pub mod project;
pub mod project_models;
pub mod proposal_cache;
pub mod queue;
pub mod rle;
pub mod rng;
pub mod sample;
pub mod sample_state;
pub mod scripted_annotator;
pub mod scripted_clicker;
pub mod superpixels;
pub mod talk2car_camera;
pub mod team_settings;
/// Builders for tests (this crate's, and other crates' with the `testing` feature).
#[cfg(any(test, feature = "testing"))]
pub mod test_fixtures;
