//! Every refusal of the workflow rules, typed, with a message a person can act on.

use std::path::PathBuf;

use thiserror::Error;

use regseg_core::sample_state::SampleState;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum WorkflowError {
    #[error("{user} is not on the project's roster; only roster members can write")]
    NotAMember { user: String },
    #[error("{user} is not an annotator; only annotators submit revisions")]
    NotAnAnnotator { user: String },
    #[error("{user} is not a reviewer; only reviewers vote")]
    NotAReviewer { user: String },
    #[error("{user} is not a maintainer; only maintainers {action}")]
    NotAMaintainer { user: String, action: &'static str },
    #[error("no sample {sample:?} in this project")]
    UnknownSample { sample: String },
    #[error("sample {sample} has no revision {revision}")]
    NoSuchRevision { sample: String, revision: u32 },
    #[error("{user} wrote revision {revision} of {sample}; nobody reviews their own revision")]
    OwnRevision {
        user: String,
        sample: String,
        revision: u32,
    },
    #[error("{user} already voted on revision {revision} of {sample}")]
    AlreadyVoted {
        user: String,
        sample: String,
        revision: u32,
    },
    #[error(
        "revision {revision} of {sample} is superseded by revision {latest}; vote on the latest"
    )]
    Superseded {
        sample: String,
        revision: u32,
        latest: u32,
    },
    #[error("revision {revision} of {sample} was already decided; the round is closed")]
    RoundDecided { sample: String, revision: u32 },
    #[error("a \"send back\" needs a comment saying what to fix")]
    SendBackNeedsComment,
    #[error("sample {sample} is {}; {what}", state.id())]
    WrongState {
        sample: String,
        state: SampleState,
        what: &'static str,
    },
    #[error("sample {sample}: the next revision is {expected}, not {got}")]
    WrongRevisionNumber {
        sample: String,
        expected: u32,
        got: u32,
    },
    #[error("sample {sample}: {event:?}: {why}")]
    NoSuchConflict {
        sample: String,
        event: String,
        why: String,
    },
    #[error("{field} must not be empty")]
    Empty { field: &'static str },
    #[error("invalid settings: quorum {quorum} must be between 1 and the panel size {panel_size}")]
    BadSettings { panel_size: u32, quorum: u32 },
    #[error("invalid settings: {why}")]
    BadModelSetting { why: String },
    #[error("the roster would have no maintainer left")]
    LastMaintainer,
    #[error("pre-accepted revisions come only from a maintainer's import")]
    PreAcceptNotAllowed,
    #[error("mask {mask} is not in the project's masks/ folder")]
    MissingMask { mask: String },
    #[error(
        "{path}: another regseg of user {user} is writing this project; this window is read-only \
         (close the other one to write)"
    )]
    ReadOnly { user: String, path: PathBuf },
    #[error("no user given: open the project as a roster member to write")]
    NoUser,
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error(transparent)]
    BadName(#[from] regseg_core::names::NameError),
    #[error(transparent)]
    NoDataHome(#[from] regseg_core::data_home::DataHomeError),
    #[error("{field}: {why}")]
    BadValue { field: &'static str, why: String },
    #[error(
        "{path}: not read: {why}; a log must be a regular file named <user>.jsonl (nothing was written)"
    )]
    UnsafeLog { path: PathBuf, why: String },
    #[error(
        "the project's Lamport clock is at {clock}, the most an event may carry; the event that set it is {event} (see `regseg verify`); nothing was written"
    )]
    ClockExhausted { clock: u64, event: String },
    #[error(
        "{}: line {line} carries clock {clock}, beyond what the project's {lines} log lines can reach (a hand-made line?); \
         a line after it would have to pass that clock and would not count either, so nothing was written; \
         take that line out of the log (`regseg verify` names it) and write again", path.display()
    )]
    ClockAhead {
        path: PathBuf,
        line: usize,
        clock: u64,
        lines: u64,
    },
    #[error(
        "{user}'s signing key was revoked; only a maintainer can register a new one (`regseg key PROJECT --user MAINTAINER --set {user} --public HEX`)"
    )]
    KeyRevoked { user: String },
    #[error(
        "the roster holds signing key {registered} for {user}, and this machine ({dir}) does not have its secret; \
         copy {user}'s key folder from the machine that made it, or ask a maintainer to register this machine's key {ours}"
    )]
    ForeignKey {
        user: String,
        registered: String,
        ours: String,
        dir: PathBuf,
    },
    #[error("{path}: not written: the event would not read back ({reason})")]
    UnreadableEvent { path: PathBuf, reason: String },
}

impl WorkflowError {
    pub(crate) fn io(path: &std::path::Path, e: impl std::fmt::Display) -> WorkflowError {
        WorkflowError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
