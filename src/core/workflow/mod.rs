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

pub use error::WorkflowError;
pub use event::{Event, EventKind, Pin, Scribble, Source, Verdict};
pub use keystore::KeyStore;
pub use state::{Decision, Refusal, Revision, SampleFlow, WorkflowState};
pub use store::Workflow;
