//! The folded state: per sample, its revisions, rounds, votes, conflicts and comments.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use regseg_core::category::Category;
use regseg_core::project::{Role, Settings};
use regseg_core::sample_state::SampleState;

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
    /// The mask the vote names (absent in older logs).
    pub mask: Option<String>,
}

/// A vote whose mask is not the revision's: what it judged.
#[derive(Clone, Debug, PartialEq)]
pub struct OtherMaskVote {
    pub vote: VoteRecord,
    /// SHA-256 of the mask the reviewer saw.
    pub mask: String,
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
    /// Votes on this revision's number that judged another mask (kept, not counted).
    pub other_mask_votes: Vec<OtherMaskVote>,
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
    /// Set while a maintainer has it marked as gold: the reference mask, the annotators'
    /// scored attempts, the review traps (`gold.rs`; never shown to annotators and
    /// reviewers, see `Workflow::state`).
    pub gold: Option<super::gold::GoldRecord>,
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
            gold: None,
        }
    }

    pub fn latest(&self) -> Option<&Revision> {
        self.revisions.last()
    }

    /// The conflicting revision a name stands for: its mask's SHA-256 (or a prefix of at
    /// least 8 hex digits naming one mask), or, where it is unique, its event `user#seq`.
    pub fn conflict_named(&self, name: &str) -> Result<&Revision, String> {
        let by_mask: Vec<&Revision> = if name.len() >= 8 {
            self.conflicts
                .iter()
                .filter(|c| c.mask.starts_with(name))
                .collect()
        } else {
            Vec::new()
        };
        let found: Vec<&Revision> = if by_mask.is_empty() {
            self.conflicts.iter().filter(|c| c.event == name).collect()
        } else {
            by_mask
        };
        let masks: std::collections::BTreeSet<&str> =
            found.iter().map(|c| c.mask.as_str()).collect();
        match (found.first(), masks.len()) {
            (None, _) => Err("no conflicting revision by that name".into()),
            (Some(c), 1) => Ok(c),
            _ => Err(format!(
                "{name:?} names {} conflicting revisions; name one by its mask: {}",
                found.len(),
                masks.into_iter().collect::<Vec<_>>().join(", ")
            )),
        }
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

/// Why the fold did not count an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// It broke a workflow rule (a stale or raced action): worth knowing, nothing forged.
    Rule,
    /// Its signature is missing (in a signed project), wrong, or made with a key that is
    /// not the one the roster held for its user at that point.
    Signature,
    /// A vote on a mask that is not the counted revision's (e.g. cast in another copy of
    /// the project on another revision with the same number).
    OtherMask,
}

/// An event the fold did not apply, and why (it broke a rule when it was read).
#[derive(Clone, Debug, PartialEq)]
pub struct IgnoredEvent {
    /// `user#seq`.
    pub event: String,
    pub user: String,
    pub seq: u64,
    pub reason: String,
    pub refusal: Refusal,
}

/// A user's signing key as the roster holds it at a point of the fold.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum KeyState {
    Active([u8; 32]),
    /// Revoked (by its owner or a maintainer): the user's lines are refused until a
    /// maintainer registers a new key.
    Revoked,
}

impl KeyState {
    pub fn active(&self) -> Option<&[u8; 32]> {
        match self {
            KeyState::Active(k) => Some(k),
            KeyState::Revoked => None,
        }
    }
}

/// What the fold learnt about signatures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signing {
    /// Each member's key now (after every counted `key` event).
    pub keys: BTreeMap<String, KeyState>,
    /// The first counted `key` event (`user#seq`): from it on, every line must be signed.
    pub since: Option<String>,
    /// Events counted without a signature, before signing started: nothing proves who
    /// wrote them.
    pub unsigned: usize,
    /// Events counted with a verified signature.
    pub verified: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkflowState {
    pub roster: BTreeMap<String, BTreeSet<Role>>,
    pub settings: Settings,
    /// Only samples some event touched; the rest are unannotated.
    pub samples: HashMap<String, SampleFlow>,
    pub ignored: Vec<IgnoredEvent>,
    pub signing: Signing,
    /// The greatest Lamport clock seen.
    pub max_clock: u64,
    pub events: usize,
    /// Who has which samples to annotate or review (`assign.rs`).
    pub assignments: super::assign::Assignments,
}

impl WorkflowState {
    pub fn new(roster: BTreeMap<String, BTreeSet<Role>>, settings: Settings) -> WorkflowState {
        WorkflowState {
            roster,
            settings,
            samples: HashMap::new(),
            ignored: Vec::new(),
            signing: Signing::default(),
            max_clock: 0,
            events: 0,
            assignments: Default::default(),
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
