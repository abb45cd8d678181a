//! Event lines: what one person did, as written to `events/<user>.jsonl`.
//!
//! A line is `{"v":1,"user":…,"seq":n,"clock":lamport,"time":…,"prev":…,"kind":…,…payload}`.
//! `prev` is the SHA-256 of the previous line's bytes in the same file (64 zeros for the
//! first), so any edit or loss inside a log breaks its chain where it happened.

use serde::{Deserialize, Serialize};

use regseg_core::category::Category;
use regseg_core::project::{Role, Settings};

use super::error::WorkflowError;

pub const EVENT_VERSION: u32 = 1;
/// `prev` of a log's first line.
pub const GENESIS: &str = "0000000000000000000000000000000000000000000000000000000000000000";

/// A point on the image (pixels), used to show reviewers' concerns.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pin {
    pub x: f32,
    pub y: f32,
}

/// A freehand line a reviewer drew on the image (its points, image pixels), to show where
/// a problem is when a point is not enough (a missed lane, a ragged edge).
pub type Scribble = Vec<Pin>;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Accept,
    SendBack,
}

/// Where a revision's mask came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Source {
    /// Painted by hand.
    Manual,
    /// Pre-annotated by a model, then corrected: `id` is the model file's SHA-256,
    /// `edited` the fraction of the image's pixels changed by hand after taking the
    /// proposal, `threshold` the probability cut that made the proposal (absent in logs
    /// written before it was recorded).
    Model {
        id: String,
        edited: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        threshold: Option<f64>,
    },
    /// An existing mask file brought in by `regseg import` (e.g. the RNR release).
    Import { file: String },
}

/// What happened: the part of a line after the envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    Submit {
        sample: String,
        /// The revision number this submit creates (1 for the first).
        revision: u32,
        /// SHA-256 of the mask PNG in `masks/`.
        mask: String,
        category: Category,
        source: Source,
        /// Seconds the annotator spent.
        #[serde(default)]
        time_spent: f64,
        /// An imported revision a maintainer declares accepted without a review round.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        pre_accepted: bool,
        /// The annotator's answer to the last round's notes, for the reviewers of this
        /// revision (optional; logs written before it read as no reply).
        #[serde(default, skip_serializing_if = "String::is_empty")]
        reply: String,
    },
    Vote {
        sample: String,
        revision: u32,
        /// The submit event (`user#seq`) of the revision voted on: when two revisions with
        /// one number raced, this says which one the reviewer saw.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        of: Option<String>,
        /// SHA-256 of the mask the reviewer judged: a vote counts only for a revision
        /// with this mask (absent in logs written before votes carried it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mask: Option<String>,
        verdict: Verdict,
        #[serde(default, skip_serializing_if = "String::is_empty")]
        comment: String,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        pins: Vec<Pin>,
        /// Absent in logs written before scribbles existed: none.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        scribbles: Vec<Scribble>,
    },
    Category {
        sample: String,
        category: Category,
        previous: Category,
    },
    Reopen {
        sample: String,
        reason: String,
    },
    /// Sets a member's roles; no roles removes them from the roster.
    Roster {
        member: String,
        roles: Vec<Role>,
    },
    Settings {
        settings: Settings,
    },
    /// Registers, rotates or revokes `member`'s signing key (docs/workflow.md, "Signed
    /// events"): `public` is the new ed25519 public key as 64 hex digits, or null to
    /// revoke. Written by the member (a first registration signed by the new key, a
    /// rotation or revocation by the old one) or by a maintainer.
    Key {
        member: String,
        public: Option<String>,
    },
    Comment {
        sample: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        revision: Option<u32>,
        text: String,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        pins: Vec<Pin>,
    },
    /// A maintainer marks an accepted sample as gold (`mask`: its accepted revision's
    /// mask, the reference) or unmarks it (`null`); see `gold.rs`.
    Gold {
        sample: String,
        mask: Option<String>,
    },
    /// A maintainer's review trap on a gold sample: a degraded copy of the gold mask
    /// (`mask`), named, with the degradations that made it (`kinds`); see `gold.rs`.
    Trap {
        sample: String,
        name: String,
        mask: String,
        kinds: Vec<String>,
    },
    /// A maintainer gives samples to a member for a task, or takes them back
    /// (`remove`); see `assign.rs`.
    Assign {
        samples: Vec<String>,
        member: String,
        task: Task,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        remove: bool,
    },
}

/// The most pins one vote or comment carries: the writer refuses more, the reader does
/// not count a line with more.
pub const MAX_PINS: usize = 256;
/// The most scribbles one vote carries, and the most points all of them together have.
pub const MAX_SCRIBBLES: usize = 256;
pub const MAX_SCRIBBLE_POINTS: usize = 16_384;

impl EventKind {
    /// Whether the event's marks (pins, scribbles) stay within the caps; the error says
    /// which cap they pass.
    pub fn marks_within_caps(&self) -> Result<(), String> {
        let (pins, scribbles): (&[Pin], &[Scribble]) = match self {
            EventKind::Vote {
                pins, scribbles, ..
            } => (pins, scribbles),
            EventKind::Comment { pins, .. } => (pins, &[]),
            _ => return Ok(()),
        };
        let points: usize = scribbles.iter().map(Vec::len).sum();
        if pins.len() > MAX_PINS {
            Err(format!("{} pins, at most {MAX_PINS}", pins.len()))
        } else if scribbles.len() > MAX_SCRIBBLES {
            Err(format!(
                "{} scribbles, at most {MAX_SCRIBBLES}",
                scribbles.len()
            ))
        } else if points > MAX_SCRIBBLE_POINTS {
            Err(format!(
                "{points} scribble points, at most {MAX_SCRIBBLE_POINTS}"
            ))
        } else {
            Ok(())
        }
    }

    /// The sample an event is about, if any.
    pub fn sample(&self) -> Option<&str> {
        match self {
            EventKind::Submit { sample, .. }
            | EventKind::Vote { sample, .. }
            | EventKind::Category { sample, .. }
            | EventKind::Reopen { sample, .. }
            | EventKind::Comment { sample, .. }
            | EventKind::Gold { sample, .. }
            | EventKind::Trap { sample, .. } => Some(sample),
            EventKind::Roster { .. }
            | EventKind::Settings { .. }
            | EventKind::Key { .. }
            | EventKind::Assign { .. } => None,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            EventKind::Submit { .. } => "submit",
            EventKind::Vote { .. } => "vote",
            EventKind::Category { .. } => "category",
            EventKind::Reopen { .. } => "reopen",
            EventKind::Roster { .. } => "roster",
            EventKind::Settings { .. } => "settings",
            EventKind::Key { .. } => "key",
            EventKind::Comment { .. } => "comment",
            EventKind::Gold { .. } => "gold",
            EventKind::Trap { .. } => "trap",
            EventKind::Assign { .. } => "assign",
        }
    }
}

/// One event line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub v: u32,
    pub user: String,
    /// 1, 2, 3, … within the user's log.
    pub seq: u64,
    /// Lamport clock: greater than every clock the writer had seen.
    pub clock: u64,
    /// Wall-clock time, RFC 3339 UTC; shown to people, never used for ordering.
    pub time: String,
    pub prev: String,
    #[serde(flatten)]
    pub kind: EventKind,
}

impl Event {
    /// The key this event's line must verify against: a member's first `key` event (while
    /// `registered` is false: no key is on record for its user) is signed by the key it
    /// registers, which proves the writer holds the secret; every other line by the key
    /// the roster holds for its user (`held`, `None` when none is active). The one rule
    /// for the fold and the parallel pre-check of signatures (`lines`), which must agree.
    pub fn signing_key(&self, registered: bool, held: Option<[u8; 32]>) -> Option<[u8; 32]> {
        let registering = match &self.kind {
            EventKind::Key {
                member,
                public: Some(p),
            } if *member == self.user && !registered => super::sign::parse_key(p).ok(),
            _ => None,
        };
        registering.or(held)
    }

    /// The total order every machine agrees on: Lamport clock, then user, then seq.
    pub fn order_key(&self) -> (u64, &str, u64) {
        (self.clock, self.user.as_str(), self.seq)
    }

    /// A short id for messages: `user#seq`.
    pub fn id(&self) -> String {
        format!("{}#{}", self.user, self.seq)
    }
}

/// What a member is given a sample for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    Annotate,
    Review,
}

impl Task {
    pub fn id(self) -> &'static str {
        match self {
            Task::Annotate => "annotate",
            Task::Review => "review",
        }
    }

    pub fn parse(s: &str) -> Option<Task> {
        match s {
            "annotate" => Some(Task::Annotate),
            "review" => Some(Task::Review),
            _ => None,
        }
    }

    /// The role the task needs.
    pub fn role(self) -> Role {
        match self {
            Task::Annotate => Role::Annotator,
            Task::Review => Role::Reviewer,
        }
    }
}

/// Pins and scribbles must be finite points (where they lie on the image is checked by
/// the writer, which knows the image's size).
pub(crate) fn check_marks(kind: &EventKind) -> Result<(), WorkflowError> {
    let (pins, scribbles): (&[Pin], &[Scribble]) = match kind {
        EventKind::Vote {
            pins, scribbles, ..
        } => (pins, scribbles),
        EventKind::Comment { pins, .. } => (pins, &[]),
        _ => return Ok(()),
    };
    let bad = pins
        .iter()
        .chain(scribbles.iter().flatten())
        .find(|p| !p.x.is_finite() || !p.y.is_finite());
    match bad {
        Some(p) => Err(WorkflowError::BadValue {
            field: "pin",
            why: format!("({}, {}) is not a point on the image", p.x, p.y),
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_has_the_spec_shape_and_round_trips() {
        let e = Event {
            v: EVENT_VERSION,
            user: "ann".into(),
            seq: 1,
            clock: 1,
            time: "2026-12-13T10:00:00Z".into(),
            prev: GENESIS.into(),
            kind: EventKind::Vote {
                sample: "s".into(),
                revision: 1,
                of: Some("bob#1".into()),
                mask: Some("ab".repeat(32)),
                verdict: Verdict::SendBack,
                comment: "misses the right lane".into(),
                pins: vec![Pin { x: 10.0, y: 20.5 }],
                scribbles: vec![vec![Pin { x: 1.0, y: 2.0 }, Pin { x: 30.5, y: 4.0 }]],
            },
        };
        let line = serde_json::to_string(&e).unwrap();
        assert!(
            line.starts_with(r#"{"v":1,"user":"ann","seq":1,"clock":1,"time":"#),
            "{line}"
        );
        assert!(line.contains(r#""kind":"vote""#) && line.contains(r#""verdict":"send_back""#));
        assert!(line.contains(r#""scribbles":[[{"x":1.0,"y":2.0},{"x":30.5,"y":4.0}]]"#));
        assert_eq!(serde_json::from_str::<Event>(&line).unwrap(), e);
    }

    #[test]
    fn a_submit_carries_its_reply_and_older_lines_read_as_no_reply() {
        let old = r#"{"kind":"submit","sample":"s","revision":2,"mask":"ab","category":"stop_park","source":{"type":"manual"},"time_spent":3.0}"#;
        let kind: EventKind = serde_json::from_str(old).unwrap();
        let EventKind::Submit { reply, .. } = &kind else {
            panic!("{kind:?}");
        };
        assert_eq!(reply, "");
        // No reply writes no field, so the line is what it was before replies existed.
        assert!(!serde_json::to_string(&kind).unwrap().contains("reply"));
        let mut with = kind.clone();
        if let EventKind::Submit { reply, .. } = &mut with {
            *reply = "widened it".into();
        }
        let line = serde_json::to_string(&with).unwrap();
        assert!(line.contains(r#""reply":"widened it""#), "{line}");
        assert_eq!(serde_json::from_str::<EventKind>(&line).unwrap(), with);
    }

    #[test]
    fn a_model_source_records_the_threshold_and_older_lines_read_without_it() {
        let src = Source::Model {
            id: "ab".repeat(32),
            edited: 0.125,
            threshold: Some(0.4),
        };
        let json = serde_json::to_string(&src).unwrap();
        assert!(json.contains(r#""threshold":0.4"#), "{json}");
        assert_eq!(serde_json::from_str::<Source>(&json).unwrap(), src);
        let old: Source =
            serde_json::from_str(r#"{"type":"model","id":"rnr-v1","edited":0.12}"#).unwrap();
        assert_eq!(
            old,
            Source::Model {
                id: "rnr-v1".into(),
                edited: 0.12,
                threshold: None
            }
        );
    }

    #[test]
    fn a_vote_without_marks_writes_no_mark_fields_and_older_lines_read() {
        let kind = EventKind::Vote {
            sample: "s".into(),
            revision: 1,
            of: None,
            mask: None,
            verdict: Verdict::Accept,
            comment: String::new(),
            pins: vec![],
            scribbles: vec![],
        };
        let json = serde_json::to_string(&kind).unwrap();
        assert!(
            !json.contains("pins") && !json.contains("scribbles"),
            "{json}"
        );
        let old = r#"{"kind":"vote","sample":"s","revision":1,"verdict":"send_back","comment":"c","pins":[{"x":1.0,"y":2.0}]}"#;
        let EventKind::Vote {
            scribbles, pins, ..
        } = serde_json::from_str(old).unwrap()
        else {
            panic!("not a vote");
        };
        assert!(scribbles.is_empty());
        assert_eq!(pins.len(), 1);
    }
}
