//! The event-sourced review workflow (docs/workflow.md): per-user append-only logs, a pure
//! fold to per-sample state, the rules every write and every fold obeys, and `verify`.

pub mod assign;
pub mod assign_plan;
pub mod capped_lines;
pub mod error;
pub mod event;
pub mod fold;
pub mod gold;
pub mod keystore;
mod landing;
mod lines;
pub mod log;
pub mod notes;
pub mod quality;
pub mod rules;
pub mod sigcache;
pub mod sign;
pub mod state;
pub mod stats;
pub mod store;
mod team;
pub mod verify;
pub mod view;

// Import, export, status and queues: what reads or writes a project with its workflow.
pub mod export;
pub mod import_report;
pub mod new_project;
pub mod review_queue;
pub mod rnr_masks;
pub mod sample_project;
pub mod stats_report;
pub mod status;
pub mod talk2car_import;
pub mod team_queue;
pub mod trusted_code;

pub use error::WorkflowError;
pub use event::{Event, EventKind, Pin, Scribble, Source, Verdict};
pub use keystore::KeyStore;
pub use state::{Decision, Refusal, Revision, SampleFlow, WorkflowState};
pub use store::Workflow;
