//! Gold samples and review traps (docs/workflow.md, "Gold samples, traps and
//! assignments"): the rules for the `gold` and `trap` events, and for the submits and
//! votes that land on a gold sample, and how the fold records them.
//!
//! A gold sample is an accepted sample a maintainer marked: its accepted mask becomes
//! the reference. Annotators are served it as a to-do sample (`view.rs`); what they
//! submit is an attempt, scored against the reference (`quality.rs`), never a revision.
//! A trap is a degraded copy of the reference that reviewers are served as a revision in
//! review; their votes on it are kept with the trap, never with the sample's rounds.
//! Neither ever changes the sample's state, revisions or rounds, so exports and the
//! review statistics never see them.

use regseg_core::project::Role;
use regseg_core::sample_state::SampleState;

use super::error::WorkflowError;
use super::event::{Event, EventKind, Verdict};
use super::landing::Landing;
use super::state::{VoteRecord, WorkflowState};
// The gold record is part of a sample's state (`state.rs`).
pub use super::state::{Attempt, GoldRecord, Trap};

/// The sample's gold record while it is marked gold.
pub fn active(flow: &super::state::SampleFlow) -> Option<&GoldRecord> {
    flow.gold.as_ref().filter(|g| g.active)
}

fn active_mut(flow: &mut super::state::SampleFlow) -> Option<&mut GoldRecord> {
    flow.gold.as_mut().filter(|g| g.active)
}

fn refused(why: impl Into<String>) -> WorkflowError {
    WorkflowError::BadValue {
        field: "gold",
        why: why.into(),
    }
}

fn need_maintainer(
    state: &WorkflowState,
    user: &str,
    action: &'static str,
) -> Result<(), WorkflowError> {
    if state.has_role(user, Role::Maintainer) {
        Ok(())
    } else {
        Err(WorkflowError::NotAMaintainer {
            user: user.into(),
            action,
        })
    }
}

/// A trap's name: 1 to 64 of `a-z A-Z 0-9 - _ : . +`.
pub fn check_trap_name(name: &str) -> Result<(), WorkflowError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_:.+".contains(&b));
    if ok {
        Ok(())
    } else {
        Err(refused(format!(
            "trap name {name:?}: 1 to 64 letters, digits or - _ : . +"
        )))
    }
}

/// The rules for `gold` and `trap` events: only a maintainer writes them; a sample is
/// marked gold when it is accepted and with its accepted mask, once; a trap needs a
/// gold sample, a new name and a mask that is neither the gold one nor another trap's
/// (votes find their trap by the mask they judged).
pub fn check_mark(
    state: &WorkflowState,
    user: &str,
    kind: &EventKind,
) -> Result<Landing, WorkflowError> {
    match kind {
        EventKind::Gold { sample, mask } => {
            need_maintainer(state, user, "mark gold samples")?;
            let flow = state.sample(sample);
            let gold = flow.and_then(active);
            match mask {
                None if gold.is_none() => Err(refused(format!("{sample} is not a gold sample"))),
                None => Ok(Landing::Apply),
                Some(_) if gold.is_some() => Err(refused(format!("{sample} is already gold"))),
                Some(mask) => {
                    let st = state.state_of(sample);
                    let latest = flow.and_then(|f| f.latest());
                    match latest {
                        Some(rev) if st == SampleState::Accepted && rev.mask == *mask => {
                            Ok(Landing::Apply)
                        }
                        Some(_) if st == SampleState::Accepted => Err(refused(format!(
                            "{sample}: mask {mask} is not its accepted revision's"
                        ))),
                        _ => Err(WorkflowError::WrongState {
                            sample: sample.clone(),
                            state: st,
                            what: "only accepted samples are marked gold",
                        }),
                    }
                }
            }
        }
        EventKind::Trap {
            sample,
            name,
            mask,
            kinds,
        } => {
            need_maintainer(state, user, "make review traps")?;
            check_trap_name(name)?;
            let Some(gold) = state.sample(sample).and_then(active) else {
                return Err(refused(format!(
                    "{sample} is not a gold sample; traps are made from gold samples"
                )));
            };
            if kinds.is_empty() || kinds.iter().any(|k| k.trim().is_empty() || k.len() > 64) {
                return Err(refused(
                    "a trap names the degradations that made it (1 to 64 characters each)",
                ));
            }
            if *mask == gold.mask {
                return Err(refused(format!(
                    "trap {name} on {sample}: its mask is the gold mask; degrade it"
                )));
            }
            if let Some(t) = gold
                .traps
                .iter()
                .find(|t| t.name == *name || t.mask == *mask)
            {
                return Err(refused(format!(
                    "{sample} already has trap {} with that name or mask",
                    t.name
                )));
            }
            Ok(Landing::Apply)
        }
        _ => unreachable!("only gold and trap events are marks"),
    }
}

/// For a submit or a vote on a gold sample (or a reopen of one): how it lands, or why it
/// is refused. `None`: not about a gold sample, the ordinary rules decide. Refusals say
/// what they would say about any sample, so they tell an annotator or a reviewer nothing.
pub fn check_served(
    state: &WorkflowState,
    user: &str,
    kind: &EventKind,
) -> Option<Result<Landing, WorkflowError>> {
    let sample = kind.sample()?;
    let gold = active(state.sample(sample)?)?;
    if let Err(e) = super::event::check_marks(kind) {
        return Some(Err(e));
    }
    Some(match kind {
        EventKind::Submit {
            pre_accepted,
            time_spent,
            ..
        } => {
            if !state.has_role(user, Role::Annotator) {
                Err(WorkflowError::NotAnAnnotator { user: user.into() })
            } else if *pre_accepted {
                Err(WorkflowError::PreAcceptNotAllowed)
            } else if !time_spent.is_finite() || *time_spent < 0.0 {
                Err(WorkflowError::BadValue {
                    field: "time spent",
                    why: format!("{time_spent} s; it must be a number of seconds, at least 0"),
                })
            } else if gold.attempt_of(user).is_some() {
                Err(WorkflowError::WrongState {
                    sample: sample.into(),
                    state: SampleState::InReview,
                    what: "its revision is being reviewed; wait for the verdict",
                })
            } else {
                Ok(Landing::GoldAttempt)
            }
        }
        EventKind::Vote {
            revision,
            mask: Some(mask),
            verdict,
            comment,
            ..
        } => {
            let Some(trap) = gold.trap_with_mask(mask) else {
                // A vote on a real revision: the ordinary rules.
                return None;
            };
            if !state.has_role(user, Role::Reviewer) {
                Err(WorkflowError::NotAReviewer { user: user.into() })
            } else if trap.vote_of(user).is_some() {
                Err(WorkflowError::AlreadyVoted {
                    user: user.into(),
                    sample: sample.into(),
                    revision: *revision,
                })
            } else if *verdict == Verdict::SendBack && comment.trim().is_empty() {
                Err(WorkflowError::SendBackNeedsComment)
            } else {
                Ok(Landing::TrapVote)
            }
        }
        EventKind::Reopen { .. } => Err(refused(format!(
            "{sample} is a gold sample; unmark it (`regseg gold --remove`) before reopening it"
        ))),
        _ => return None,
    })
}

/// Applies a `gold` or `trap` event, an attempt or a trap vote (the rules let it land).
pub fn apply(state: &mut WorkflowState, e: &Event, landing: Landing) {
    let Some(sample) = e.kind.sample() else {
        return;
    };
    let Some(flow) = state.samples.get_mut(sample) else {
        return;
    };
    match &e.kind {
        EventKind::Gold { mask: None, .. } => {
            // Unmarked: its attempts and traps go with it; the events stay hidden from
            // the people who were served them.
            if let Some(g) = flow.gold.as_mut() {
                g.active = false;
                g.attempts.clear();
                g.traps.clear();
                g.hidden.push(e.id());
            }
        }
        EventKind::Gold {
            mask: Some(mask), ..
        } => {
            let (revision, author) = flow
                .latest()
                .map_or((0, String::new()), |r| (r.number, r.author.clone()));
            let mut hidden = flow.gold.take().map(|g| g.hidden).unwrap_or_default();
            hidden.push(e.id());
            flow.gold = Some(GoldRecord {
                mask: mask.clone(),
                revision,
                author,
                by: e.user.clone(),
                event: e.id(),
                time: e.time.clone(),
                attempts: Vec::new(),
                traps: Vec::new(),
                hidden,
                active: true,
            });
        }
        EventKind::Trap {
            name, mask, kinds, ..
        } => {
            if let Some(g) = active_mut(flow) {
                g.traps.push(Trap {
                    name: name.clone(),
                    mask: mask.clone(),
                    kinds: kinds.clone(),
                    event: e.id(),
                    time: e.time.clone(),
                    votes: Vec::new(),
                });
                g.hidden.push(e.id());
            }
        }
        EventKind::Submit {
            mask, time_spent, ..
        } if landing == Landing::GoldAttempt => {
            if let Some(g) = active_mut(flow) {
                g.attempts.push(Attempt {
                    user: e.user.clone(),
                    mask: mask.clone(),
                    event: e.id(),
                    time: e.time.clone(),
                    time_spent: *time_spent,
                });
                g.hidden.push(e.id());
            }
        }
        EventKind::Vote {
            mask: Some(mask),
            verdict,
            comment,
            pins,
            scribbles,
            ..
        } if landing == Landing::TrapVote => {
            if let Some(g) = active_mut(flow) {
                if let Some(t) = g.traps.iter_mut().find(|t| t.mask == *mask) {
                    t.votes.push(VoteRecord {
                        user: e.user.clone(),
                        verdict: *verdict,
                        comment: comment.clone(),
                        pins: pins.clone(),
                        scribbles: scribbles.clone(),
                        time: e.time.clone(),
                        event: e.id(),
                        mask: Some(mask.clone()),
                    });
                }
                g.hidden.push(e.id());
            }
        }
        _ => {}
    }
}

/// One gold sample as `regseg gold --list` shows it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Listing {
    pub sample: String,
    pub mask: String,
    pub revision: u32,
    pub attempts: usize,
    pub traps: Vec<TrapListing>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrapListing {
    pub name: String,
    pub kinds: Vec<String>,
    pub mask: String,
    pub votes: usize,
}

/// The gold samples in project order, with their attempts and traps counted.
pub fn listing(state: &WorkflowState, samples: &[regseg_core::sample::Sample]) -> Vec<Listing> {
    samples
        .iter()
        .filter_map(|s| {
            let g = active(state.sample(&s.token)?)?;
            Some(Listing {
                sample: s.token.clone(),
                mask: g.mask.clone(),
                revision: g.revision,
                attempts: g.attempts.len(),
                traps: g
                    .traps
                    .iter()
                    .map(|t| TrapListing {
                        name: t.name.clone(),
                        kinds: t.kinds.clone(),
                        mask: t.mask.clone(),
                        votes: t.votes.len(),
                    })
                    .collect(),
            })
        })
        .collect()
}

/// The ids of the events about gold samples that only maintainers see (the `gold` and
/// `trap` events, attempts, trap votes), for `history` and the like.
pub fn hidden_events(state: &WorkflowState) -> std::collections::HashSet<&str> {
    state
        .samples
        .values()
        .filter_map(|f| f.gold.as_ref())
        .flat_map(|g| g.hidden.iter().map(String::as_str))
        .collect()
}

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet};

    use super::*;
    use crate::assign::Task;
    use crate::event::{EVENT_VERSION, GENESIS, Source};
    use crate::fold::{Journal, fold, fold_journaled};
    use crate::sign::Bare;
    use regseg_core::category::Category;
    use regseg_core::project::Settings;

    fn events() -> Vec<Event> {
        let kinds: Vec<(&str, EventKind)> = vec![
            (
                "a1",
                EventKind::Submit {
                    sample: "s1".into(),
                    revision: 1,
                    mask: "m".into(),
                    category: Category::Turn,
                    source: Source::Manual,
                    time_spent: 1.0,
                    pre_accepted: false,
                    reply: String::new(),
                },
            ),
            ("r1", vote("m", Verdict::Accept)),
            ("r2", vote("m", Verdict::Accept)),
            (
                "boss",
                EventKind::Gold {
                    sample: "s1".into(),
                    mask: Some("m".into()),
                },
            ),
            (
                "boss",
                EventKind::Trap {
                    sample: "s1".into(),
                    name: "t".into(),
                    mask: "t".into(),
                    kinds: vec!["shift:4".into()],
                },
            ),
            (
                "a2",
                EventKind::Submit {
                    sample: "s1".into(),
                    revision: 1,
                    mask: "x".into(),
                    category: Category::Turn,
                    source: Source::Manual,
                    time_spent: 2.0,
                    pre_accepted: false,
                    reply: String::new(),
                },
            ),
            ("r3", vote("t", Verdict::SendBack)),
            (
                "boss",
                EventKind::Assign {
                    samples: vec!["s1".into()],
                    member: "a2".into(),
                    task: Task::Annotate,
                    remove: false,
                },
            ),
            (
                "boss",
                EventKind::Gold {
                    sample: "s1".into(),
                    mask: None,
                },
            ),
        ];
        kinds
            .into_iter()
            .enumerate()
            .map(|(i, (user, kind))| Event {
                v: EVENT_VERSION,
                user: user.into(),
                seq: i as u64 + 1,
                clock: i as u64 + 1,
                time: "2026-12-24T00:00:00Z".into(),
                prev: GENESIS.into(),
                kind,
            })
            .collect()
    }

    fn vote(mask: &str, verdict: Verdict) -> EventKind {
        EventKind::Vote {
            sample: "s1".into(),
            revision: 1,
            of: None,
            mask: Some(mask.into()),
            verdict,
            comment: "c".into(),
            pins: vec![],
            scribbles: vec![],
        }
    }

    fn start() -> WorkflowState {
        let roster: BTreeMap<String, BTreeSet<Role>> = [
            ("a1", Role::Annotator),
            ("a2", Role::Annotator),
            ("r1", Role::Reviewer),
            ("r2", Role::Reviewer),
            ("r3", Role::Reviewer),
            ("boss", Role::Maintainer),
        ]
        .into_iter()
        .map(|(u, r)| (u.to_string(), BTreeSet::from([r])))
        .collect();
        WorkflowState::new(roster, Settings::default())
    }

    #[test]
    fn attempts_and_trap_votes_never_touch_the_rounds_and_unmarking_drops_them() {
        let ev = events();
        let mut state = start();
        fold(&mut state, &|t| t == "s1", &ev[..8]);
        assert!(state.ignored.is_empty(), "{:?}", state.ignored);
        let flow = state.sample("s1").unwrap();
        assert_eq!(flow.state, SampleState::Accepted);
        assert_eq!((flow.revisions.len(), flow.conflicts.len()), (1, 0));
        let g = active(flow).unwrap();
        assert_eq!(g.attempts[0].user, "a2");
        assert_eq!(g.traps[0].votes[0].user, "r3");
        assert_eq!(g.hidden.len(), 4, "gold, trap, attempt, trap vote");
        assert_eq!(state.assignments.annotate["s1"], "a2");
        fold(&mut state, &|t| t == "s1", &ev[8..]);
        let flow = state.sample("s1").unwrap();
        assert!(active(flow).is_none());
        assert_eq!(hidden_events(&state).len(), 5, "still hidden once unmarked");
    }

    #[test]
    fn taking_gold_events_back_and_folding_again_is_a_fold_from_scratch() {
        let ev = events();
        let mut full = start();
        fold(&mut full, &|t| t == "s1", &ev);
        for cut in 0..=ev.len() {
            let mut state = start();
            let mut journal = Journal::new(100);
            fold_journaled(&mut state, &|t| t == "s1", &ev, &mut Bare, &mut journal);
            assert!(journal.undo(&mut state, ev.len() - cut));
            fold_journaled(
                &mut state,
                &|t| t == "s1",
                &ev[cut..],
                &mut Bare,
                &mut journal,
            );
            assert_eq!(state, full, "cut at {cut}");
        }
    }
}
