//! The folded state: per sample, its revisions, rounds, votes, conflicts and comments.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::core::category::Category;
use crate::core::project::{Role, Settings};
use crate::core::sample_state::SampleState;

use super::event::{Pin, Scribble, Source, Verdict};

#[derive(Clone, Debug, PartialEq)]
pub struct VoteRecord {
    pub user: String,
    pub verdict: Verdict,
    pub comment: String,
    pub pins: Vec<Pin>,
    pub scribbles: Vec<Scribble>,
    pub time: String,
    pub event: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    Accepted,
    SentBack,
}

/// One submitted revision; each opens one review round.
#[derive(Clone, Debug, PartialEq)]
pub struct Revision {
    pub number: u32,
    pub author: String,
    pub mask: String,
    pub category: Category,
    pub source: Source,
    pub time_spent: f64,
    pub time: String,
    pub event: String,
    pub pre_accepted: bool,
    /// The annotator's reply to the previous round's notes ("" for none).
    pub reply: String,
    /// Votes that counted, in order.
    pub votes: Vec<VoteRecord>,
    /// Votes that came after the round was decided (kept, marked late, not counted).
    pub late_votes: Vec<VoteRecord>,
    pub decision: Option<Decision>,
}

impl Revision {
    pub fn accepts(&self) -> u32 {
        self.votes
            .iter()
            .filter(|v| v.verdict == Verdict::Accept)
            .count() as u32
    }
    pub fn rejections(&self) -> u32 {
        self.votes
            .iter()
            .filter(|v| v.verdict == Verdict::SendBack)
            .count() as u32
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CommentRecord {
    pub user: String,
    pub revision: Option<u32>,
    pub text: String,
    pub pins: Vec<Pin>,
    pub time: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CategoryChange {
    pub user: String,
    pub from: Category,
    pub to: Category,
    pub time: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Reopening {
    pub user: String,
    pub reason: String,
    pub time: String,
    /// The accepted revision that was reopened.
    pub revision: u32,
}

/// Everything the events say about one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleFlow {
    pub state: SampleState,
    pub revisions: Vec<Revision>,
    /// Revisions submitted concurrently with the one that won (same number, later in the
    /// total order): kept, flagged, adoptable.
    pub conflicts: Vec<Revision>,
    pub category_changes: Vec<CategoryChange>,
    pub comments: Vec<CommentRecord>,
    pub reopenings: Vec<Reopening>,
    /// Ids of every event about this sample, in the total order.
    pub history: Vec<String>,
}

impl SampleFlow {
    pub fn new() -> SampleFlow {
        SampleFlow {
            state: SampleState::Unannotated,
            revisions: Vec::new(),
            conflicts: Vec::new(),
            category_changes: Vec::new(),
            comments: Vec::new(),
            reopenings: Vec::new(),
            history: Vec::new(),
        }
    }

    pub fn latest(&self) -> Option<&Revision> {
        self.revisions.last()
    }

    /// The category people chose last, if anyone overrode the suggestion.
    pub fn category_override(&self) -> Option<Category> {
        self.category_changes.last().map(|c| c.to)
    }
}

impl Default for SampleFlow {
    fn default() -> Self {
        SampleFlow::new()
    }
}

/// An event the fold did not apply, and why (it broke a rule when it was read).
#[derive(Clone, Debug, PartialEq)]
pub struct IgnoredEvent {
    pub event: String,
    pub reason: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkflowState {
    pub roster: BTreeMap<String, BTreeSet<Role>>,
    pub settings: Settings,
    /// Only samples some event touched; the rest are unannotated.
    pub samples: HashMap<String, SampleFlow>,
    pub ignored: Vec<IgnoredEvent>,
    /// The greatest Lamport clock seen.
    pub max_clock: u64,
    pub events: usize,
}

impl WorkflowState {
    pub fn new(roster: BTreeMap<String, BTreeSet<Role>>, settings: Settings) -> WorkflowState {
        WorkflowState {
            roster,
            settings,
            samples: HashMap::new(),
            ignored: Vec::new(),
            max_clock: 0,
            events: 0,
        }
    }

    pub fn has_role(&self, user: &str, role: Role) -> bool {
        self.roster.get(user).is_some_and(|r| r.contains(&role))
    }

    pub fn sample(&self, token: &str) -> Option<&SampleFlow> {
        self.samples.get(token)
    }

    pub fn state_of(&self, token: &str) -> SampleState {
        self.samples
            .get(token)
            .map(|s| s.state)
            .unwrap_or(SampleState::Unannotated)
    }

    /// The votes of a sample's current round that `viewer` may see: with blind voting (the
    /// project setting, on by default), none until the viewer has cast their own or the
    /// round is decided (annotators and maintainers see them once decided); without it,
    /// all of them.
    pub fn visible_votes<'a>(&'a self, token: &str, viewer: &str) -> Vec<&'a VoteRecord> {
        let Some(rev) = self.samples.get(token).and_then(SampleFlow::latest) else {
            return Vec::new();
        };
        let voted = rev.votes.iter().any(|v| v.user == viewer);
        if !self.settings.blind_votes || rev.decision.is_some() || voted {
            rev.votes.iter().collect()
        } else {
            Vec::new()
        }
    }
}
