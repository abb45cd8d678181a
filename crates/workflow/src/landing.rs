//! How an event that passes the rules lands (`rules.rs`, `gold.rs`, `assign.rs`).

/// How an event that passes the rules lands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Landing {
    Apply,
    /// A vote whose round was decided (or whose revision was superseded) before it arrived.
    LateVote,
    /// A submit that lost a race: same revision number as an earlier one in the order, or
    /// one made while the sample was already back in review or accepted elsewhere.
    ConflictingRevision,
    /// A vote on a revision that lost a race: kept with that revision, not counted.
    VoteOnConflict,
    /// A vote that judged a mask no revision of that number in this state has (cast in
    /// another copy of the project): kept with the revision, not counted, reported.
    OtherMask,
    /// A submit on a gold sample: an attempt, scored, never a revision (`gold.rs`).
    GoldAttempt,
    /// A vote on a review trap: kept with the trap, never with a round (`gold.rs`).
    TrapVote,
}

impl Landing {
    /// Whether the event counts as written (the writer appends only these).
    pub fn counts(self) -> bool {
        matches!(
            self,
            Landing::Apply | Landing::GoldAttempt | Landing::TrapVote
        )
    }
}
