//! The app driven through egui_kittest on the real `RegsegApp`, one module per view or
//! concern. The integration tests are four binaries, not one per file: each links egui,
//! wgpu and libtorch, so every extra binary costs a link and a few hundred MB of disk.

#[path = "../common/mod.rs"]
mod common;

mod accessibility;
mod annotate;
mod click;
mod drafts;
mod first_run;
mod model_tab;
mod plan;
mod preannotate;
mod queue;
mod reasons;
mod review;
mod rounds;
mod shell;
mod snapshots;
mod start;
mod team;
mod tools;
mod window;
