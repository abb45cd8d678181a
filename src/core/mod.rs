//! The pure core: samples, masks and their codecs, projects, import, categories, status,
//! export.
//! Nothing in here depends on egui or tch.

pub mod atomic_file;
pub mod category;
pub mod click_region;
pub mod confine;
pub mod degrade;
pub mod drafts;
pub mod export;
pub mod glove;
pub mod horizon;
pub mod import_report;
pub mod length_bucket;
pub mod mask;
pub mod mask_png;
pub mod mask_store;
pub mod metrics;
pub mod names;
pub mod new_project;
pub mod paint;
pub mod plan;
pub mod project;
pub mod project_models;
pub mod proposal_cache;
pub mod queue;
pub mod review_queue;
pub mod rle;
pub mod rng;
pub mod rnr_masks;
pub mod sample;
pub mod sample_project;
pub mod sample_state;
pub mod scripted_annotator;
pub mod scripted_clicker;
pub mod stats_report;
pub mod status;
pub mod superpixels;
pub mod talk2car_import;
pub mod team_queue;
pub mod team_settings;
#[cfg(test)]
pub(crate) mod test_fixtures;
pub mod text;
pub mod train_schedule;
pub mod trusted_code;
pub mod workflow;
