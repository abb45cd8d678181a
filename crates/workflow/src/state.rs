//! The folded state: per sample, its revisions, rounds, votes, conflicts and comments.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use regseg_core::category::Category;
use regseg_core::project::{Role, Settings};
use regseg_core::sample_state::SampleState;

use super::event::{Pin, Scribble, Source, Task, Verdict};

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
    /// The submit event's Lamport clock: orders two submits within one millisecond.
    pub clock: u64,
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
    pub gold: Option<GoldRecord>,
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
    pub assignments: Assignments,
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

// Gold samples (`gold.rs`) and assignments (`assign.rs`): the records the fold keeps.

/// What a sample being gold adds to its flow.
#[derive(Clone, Debug, PartialEq)]
pub struct GoldRecord {
    /// The reference: the accepted revision's mask when it was marked.
    pub mask: String,
    /// That revision's number and author.
    pub revision: u32,
    pub author: String,
    /// The maintainer who marked it, and the `gold` event.
    pub by: String,
    pub event: String,
    pub time: String,
    /// Annotators' submits on it, one per annotator (their first), in the order.
    pub attempts: Vec<Attempt>,
    pub traps: Vec<Trap>,
    /// Every event about the gold sample that the people served it must not see: the
    /// `gold` and `trap` events, attempts and trap votes (`view.rs` strips them), kept
    /// after an unmarking too.
    pub hidden: Vec<String>,
    /// Marked now; `false` once unmarked (its attempts and traps then no longer count).
    pub active: bool,
}

/// An annotator's submit on a gold sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Attempt {
    pub user: String,
    pub mask: String,
    pub event: String,
    pub time: String,
    pub time_spent: f64,
}

/// A review trap: a degraded copy of the gold mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Trap {
    pub name: String,
    pub mask: String,
    pub kinds: Vec<String>,
    pub event: String,
    pub time: String,
    /// Reviewers' votes on it, one per reviewer, in the order.
    pub votes: Vec<VoteRecord>,
}

impl GoldRecord {
    pub fn attempt_of(&self, user: &str) -> Option<&Attempt> {
        self.attempts.iter().find(|a| a.user == user)
    }

    /// The trap whose mask is `mask`.
    pub fn trap_with_mask(&self, mask: &str) -> Option<&Trap> {
        self.traps.iter().find(|t| t.mask == mask)
    }
}

impl Trap {
    pub fn vote_of(&self, user: &str) -> Option<&VoteRecord> {
        self.votes.iter().find(|v| v.user == user)
    }
}

/// Who has which sample: one annotator, any number of reviewers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Assignments {
    /// Sample -> its annotator.
    pub annotate: BTreeMap<String, String>,
    /// Sample -> its reviewers.
    pub review: BTreeMap<String, BTreeSet<String>>,
}

impl Assignments {
    pub fn is_empty(&self) -> bool {
        self.annotate.is_empty() && self.review.is_empty()
    }

    /// Whether `sample` is given to someone for `task`, and whether to `user`.
    pub fn holder(&self, sample: &str, task: Task, user: &str) -> Holder {
        match task {
            Task::Annotate => match self.annotate.get(sample) {
                None => Holder::Nobody,
                Some(u) if u == user => Holder::Me,
                Some(_) => Holder::Others,
            },
            Task::Review => match self.review.get(sample) {
                None => Holder::Nobody,
                Some(us) if us.contains(user) => Holder::Me,
                Some(us) if us.is_empty() => Holder::Nobody,
                Some(_) => Holder::Others,
            },
        }
    }

    /// How many samples each member has for `task`.
    pub fn members(&self, task: Task) -> BTreeMap<&str, Vec<&str>> {
        let mut m: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
        match task {
            Task::Annotate => {
                for (s, u) in &self.annotate {
                    m.entry(u).or_default().push(s);
                }
            }
            Task::Review => {
                for (s, us) in &self.review {
                    for u in us {
                        m.entry(u).or_default().push(s);
                    }
                }
            }
        }
        m
    }
}

/// Who a sample is given to, seen from one person.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Holder {
    Me,
    Others,
    Nobody,
}
