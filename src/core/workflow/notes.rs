//! What reviewers said about a sample's last decided round: the comments, pins and
//! scribbles an annotator works from when the sample comes back to them.

use super::event::{Pin, Scribble, Verdict};
use super::state::SampleFlow;

/// One reviewer's vote or a free comment on the round.
#[derive(Clone, Debug, PartialEq)]
pub struct ReviewNote {
    pub user: String,
    /// None for a free comment (not a vote).
    pub verdict: Option<Verdict>,
    pub text: String,
    pub pins: Vec<Pin>,
    pub scribbles: Vec<Scribble>,
    pub time: String,
}

/// The notes of the latest revision once its round is decided (votes are blind before),
/// plus the comments written about that revision, in time order. The revision number
/// comes with them; empty when nothing was decided yet.
pub fn last_round_notes(flow: &SampleFlow) -> Option<(u32, Vec<ReviewNote>)> {
    let rev = flow.revisions.iter().rev().find(|r| r.decision.is_some())?;
    let mut notes: Vec<ReviewNote> = rev
        .votes
        .iter()
        .filter(|v| !v.comment.is_empty() || !v.pins.is_empty() || !v.scribbles.is_empty())
        .map(|v| ReviewNote {
            user: v.user.clone(),
            verdict: Some(v.verdict),
            text: v.comment.clone(),
            pins: v.pins.clone(),
            scribbles: v.scribbles.clone(),
            time: v.time.clone(),
        })
        .collect();
    notes.extend(
        flow.comments
            .iter()
            .filter(|c| c.revision == Some(rev.number))
            .map(|c| ReviewNote {
                user: c.user.clone(),
                verdict: None,
                text: c.text.clone(),
                pins: c.pins.clone(),
                scribbles: Vec::new(),
                time: c.time.clone(),
            }),
    );
    // RFC 3339 UTC times sort as text.
    notes.sort_by(|a, b| a.time.cmp(&b.time));
    Some((rev.number, notes))
}
