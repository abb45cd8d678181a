//! The reviewer's queue: revisions in review that await this person's vote.

use crate::WorkflowState;
use regseg_core::project::Role;
use regseg_core::sample::Sample;
use regseg_core::sample_state::SampleState;

/// Why a sample is in the queue: the revision to vote on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReviewItem {
    /// Index into the project's samples.
    pub index: usize,
    pub revision: u32,
    pub author: String,
    /// When the revision was submitted (RFC 3339), the queue's order: oldest first.
    pub submitted: String,
    /// The submit's Lamport clock, for two submits within one millisecond.
    pub clock: u64,
}

/// Samples in review whose latest revision `reviewer` did not write and has not voted on,
/// oldest submit first. Empty for someone who is not a reviewer.
pub fn awaiting_vote(samples: &[Sample], state: &WorkflowState, reviewer: &str) -> Vec<ReviewItem> {
    if !state.has_role(reviewer, Role::Reviewer) {
        return Vec::new();
    }
    in_review(samples, state, Some(reviewer))
}

/// Every sample in review with its latest revision, oldest submit first; with `reviewer`,
/// only those that await their vote.
pub fn in_review(
    samples: &[Sample],
    state: &WorkflowState,
    reviewer: Option<&str>,
) -> Vec<ReviewItem> {
    let mut items: Vec<ReviewItem> = samples
        .iter()
        .enumerate()
        .filter_map(|(index, s)| {
            let flow = state.sample(&s.token)?;
            if flow.state != SampleState::InReview {
                return None;
            }
            let rev = flow.latest()?;
            let awaits = reviewer.is_none_or(|r| {
                let voted = rev.votes.iter().chain(&rev.late_votes).any(|v| v.user == r);
                rev.author != r && !voted
            });
            awaits.then(|| ReviewItem {
                index,
                revision: rev.number,
                author: rev.author.clone(),
                submitted: rev.time.clone(),
                clock: rev.clock,
            })
        })
        .collect();
    // Two submits in one millisecond: the Lamport clock keeps their order.
    items.sort_by(|a, b| {
        (a.submitted.as_str(), a.clock, a.index).cmp(&(b.submitted.as_str(), b.clock, b.index))
    });
    items
}
