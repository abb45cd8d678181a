//! What reviewers said about a sample's last decided round: the comments, pins and
//! scribbles an annotator works from when the sample comes back to them.

use super::event::{Pin, Scribble, Verdict};
use super::state::{Decision, Revision, SampleFlow};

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
    Some((rev.number, notes_on(flow, rev)))
}

/// One decided review round: the revision judged, how it ended, what was said.
#[derive(Clone, Debug, PartialEq)]
pub struct Round {
    pub revision: u32,
    pub decision: Decision,
    pub notes: Vec<ReviewNote>,
}

/// Every decided round of `flow`, the latest first: an accepted sample shows its accept
/// as the current round, and the send-backs before it as history.
pub fn decided_rounds(flow: &SampleFlow) -> Vec<Round> {
    flow.revisions
        .iter()
        .rev()
        .filter_map(|r| {
            Some(Round {
                revision: r.number,
                decision: r.decision?,
                notes: notes_on(flow, r),
            })
        })
        .collect()
}

/// The votes with something said on `rev` and the comments about it, in time order.
fn notes_on(flow: &SampleFlow, rev: &Revision) -> Vec<ReviewNote> {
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
    notes
}

/// What `user` said about the revisions of `flow` before `revision` (their votes and
/// comments, with the revision each was about), oldest first: a reviewer on round 2 sees
/// what they asked for on round 1 beside the revision that answers it.
pub fn own_earlier_notes(flow: &SampleFlow, user: &str, revision: u32) -> Vec<(u32, ReviewNote)> {
    let mut notes: Vec<(u32, ReviewNote)> = flow
        .revisions
        .iter()
        .filter(|r| r.number < revision)
        .flat_map(|r| {
            r.votes
                .iter()
                .chain(&r.late_votes)
                .filter(|v| v.user == user)
                .map(|v| {
                    let note = ReviewNote {
                        user: v.user.clone(),
                        verdict: Some(v.verdict),
                        text: v.comment.clone(),
                        pins: v.pins.clone(),
                        scribbles: v.scribbles.clone(),
                        time: v.time.clone(),
                    };
                    (r.number, note)
                })
        })
        .collect();
    notes.extend(
        flow.comments
            .iter()
            .filter(|c| c.user == user && c.revision.is_some_and(|r| r < revision))
            .map(|c| {
                let note = ReviewNote {
                    user: c.user.clone(),
                    verdict: None,
                    text: c.text.clone(),
                    pins: c.pins.clone(),
                    scribbles: Vec::new(),
                    time: c.time.clone(),
                };
                (c.revision.unwrap_or(0), note)
            }),
    );
    notes.sort_by(|a, b| (a.0, &a.1.time).cmp(&(b.0, &b.1.time)));
    notes
}
