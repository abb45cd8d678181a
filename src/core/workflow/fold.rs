//! The pure fold: events in the total order -> state. Same events, same state, on every
//! machine, whatever order the files were read in and whatever the wall clocks said.

use crate::core::sample_state::SampleState;

use super::event::{Event, EventKind};
use super::rules::{self, Landing};
use super::state::{
    CategoryChange, CommentRecord, Decision, IgnoredEvent, Reopening, Revision, VoteRecord,
    WorkflowState,
};

/// Sorts events into the total order (Lamport clock, user, seq).
pub fn sort_events(events: &mut [Event]) {
    events.sort_by(|a, b| a.order_key().cmp(&b.order_key()));
}

/// Folds events (already in the total order) onto `state`.
pub fn fold<'a>(
    state: &mut WorkflowState,
    known: &dyn Fn(&str) -> bool,
    events: impl IntoIterator<Item = &'a Event>,
) {
    for e in events {
        apply(state, known, e);
    }
}

/// Applies one event if the rules let it land; otherwise records it as ignored.
pub fn apply(state: &mut WorkflowState, known: &dyn Fn(&str) -> bool, e: &Event) {
    state.max_clock = state.max_clock.max(e.clock);
    state.events += 1;
    let landing = match rules::check(state, known, &e.user, &e.kind) {
        Ok(l) => l,
        Err(why) => {
            state.ignored.push(IgnoredEvent {
                event: e.id(),
                reason: why.to_string(),
            });
            return;
        }
    };
    if let Some(sample) = e.kind.sample() {
        state
            .samples
            .entry(sample.to_string())
            .or_default()
            .history
            .push(e.id());
    }
    let panel = state.settings.panel_size;
    let quorum = state.settings.quorum;
    match &e.kind {
        EventKind::Submit {
            sample,
            revision,
            mask,
            category,
            source,
            time_spent,
            pre_accepted,
            reply,
        } => {
            let flow = state.samples.entry(sample.clone()).or_default();
            let rev = Revision {
                number: *revision,
                author: e.user.clone(),
                mask: mask.clone(),
                category: *category,
                source: source.clone(),
                time_spent: *time_spent,
                time: e.time.clone(),
                event: e.id(),
                pre_accepted: *pre_accepted,
                reply: reply.clone(),
                votes: Vec::new(),
                late_votes: Vec::new(),
                decision: pre_accepted.then_some(Decision::Accepted),
            };
            if landing == Landing::ConflictingRevision {
                flow.conflicts.push(rev);
            } else {
                flow.state = if *pre_accepted {
                    SampleState::Accepted
                } else {
                    SampleState::InReview
                };
                flow.revisions.push(rev);
            }
        }
        EventKind::Vote {
            sample,
            revision,
            of,
            verdict,
            comment,
            pins,
            scribbles,
        } => {
            let flow = state.samples.entry(sample.clone()).or_default();
            let record = VoteRecord {
                user: e.user.clone(),
                verdict: *verdict,
                comment: comment.clone(),
                pins: pins.clone(),
                scribbles: scribbles.clone(),
                time: e.time.clone(),
                event: e.id(),
            };
            if landing == Landing::VoteOnConflict {
                if let Some(c) = flow
                    .conflicts
                    .iter_mut()
                    .find(|c| Some(&c.event) == of.as_ref())
                {
                    c.late_votes.push(record);
                }
                return;
            }
            let Some(rev) = flow.revisions.iter_mut().find(|r| r.number == *revision) else {
                return;
            };
            if landing == Landing::LateVote {
                rev.late_votes.push(record);
                return;
            }
            rev.votes.push(record);
            if rev.accepts() >= quorum {
                rev.decision = Some(Decision::Accepted);
                flow.state = SampleState::Accepted;
            } else if rev.rejections() > panel.saturating_sub(quorum) {
                rev.decision = Some(Decision::SentBack);
                flow.state = SampleState::NeedsRework;
            }
        }
        EventKind::Category {
            sample,
            category,
            previous,
        } => {
            let flow = state.samples.entry(sample.clone()).or_default();
            flow.category_changes.push(CategoryChange {
                user: e.user.clone(),
                from: *previous,
                to: *category,
                time: e.time.clone(),
            });
        }
        EventKind::Reopen { sample, reason } => {
            let flow = state.samples.entry(sample.clone()).or_default();
            let revision = flow.latest().map(|r| r.number).unwrap_or(0);
            flow.reopenings.push(Reopening {
                user: e.user.clone(),
                reason: reason.clone(),
                time: e.time.clone(),
                revision,
            });
            flow.state = SampleState::NeedsRework;
        }
        EventKind::Roster { member, roles } => {
            if roles.is_empty() {
                state.roster.remove(member);
            } else {
                state
                    .roster
                    .insert(member.clone(), roles.iter().copied().collect());
            }
        }
        EventKind::Settings { settings } => state.settings = settings.clone(),
        EventKind::Comment {
            sample,
            revision,
            text,
            pins,
        } => {
            let flow = state.samples.entry(sample.clone()).or_default();
            flow.comments.push(CommentRecord {
                user: e.user.clone(),
                revision: *revision,
                text: text.clone(),
                pins: pins.clone(),
                time: e.time.clone(),
            });
        }
    }
}
