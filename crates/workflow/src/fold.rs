//! The pure fold: events in the total order -> state. Same events, same state, on every
//! machine, whatever order the files were read in and whatever the wall clocks said.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use regseg_core::project::{Role, Settings};
use regseg_core::sample_state::SampleState;

use super::event::{Event, EventKind};
use super::rules::{self, Landing};
use super::sign::{self, Bare, SigField, Signatures, fingerprint};
use super::state::{
    CategoryChange, CommentRecord, Decision, IgnoredEvent, KeyState, OtherMaskVote, Refusal,
    Reopening, Revision, SampleFlow, Signing, VoteRecord, WorkflowState,
};

/// Sorts events into the total order (Lamport clock, user, seq).
pub fn sort_events(events: &mut [Event]) {
    events.sort_by(|a, b| a.order_key().cmp(&b.order_key()));
}

/// Folds bare events (already in the total order; no lines, so their signatures are
/// taken as checked) onto `state`.
pub fn fold<'a>(
    state: &mut WorkflowState,
    known: &dyn Fn(&str) -> bool,
    events: impl IntoIterator<Item = &'a Event>,
) {
    fold_signed(state, known, events, &mut Bare)
}

/// Folds events (already in the total order) onto `state`, asking `sigs` about the
/// signature of the line each was read from.
pub fn fold_signed<'a>(
    state: &mut WorkflowState,
    known: &dyn Fn(&str) -> bool,
    events: impl IntoIterator<Item = &'a Event>,
    sigs: &mut dyn Signatures,
) {
    for e in events {
        apply_signed(state, known, e, sigs);
    }
}

/// What one applied event may have changed, to take it back.
#[derive(Clone, Debug)]
struct Undo {
    /// The sample it touched, and that sample's flow before (`None`: not there).
    sample: Option<(String, Option<SampleFlow>)>,
    roster: Option<BTreeMap<String, BTreeSet<Role>>>,
    settings: Option<Settings>,
    assignments: Option<super::assign::Assignments>,
    /// The whole signing state before a `key` event; otherwise only its counters.
    signing: Option<Signing>,
    verified: usize,
    unsigned: usize,
    max_clock: u64,
    events: usize,
    ignored: usize,
}

/// The last events folded, with what each changed, so a refresh that finds events
/// belonging a little before the end of the order (another writer's, written at the same
/// time) takes back only the events after them and folds again from there, instead of
/// folding everything again. Taking back `n` events and folding them again gives the
/// state a fold from scratch gives (the fold is a left fold in the total order, and each
/// undo restores exactly what its event could change).
#[derive(Clone, Debug, Default)]
pub struct Journal {
    undo: VecDeque<Undo>,
    limit: usize,
}

impl Journal {
    /// A journal of the last `limit` events.
    pub fn new(limit: usize) -> Journal {
        Journal {
            undo: VecDeque::new(),
            limit,
        }
    }

    /// How many of the last events can be taken back.
    pub fn len(&self) -> usize {
        self.undo.len()
    }

    pub fn is_empty(&self) -> bool {
        self.undo.is_empty()
    }

    pub fn clear(&mut self) {
        self.undo.clear();
    }

    /// Records what `e` may change, before it is applied to `state`.
    pub fn record(&mut self, state: &WorkflowState, e: &Event) {
        if self.limit == 0 {
            return;
        }
        let kind = &e.kind;
        let undo = Undo {
            sample: kind
                .sample()
                .map(|s| (s.to_string(), state.samples.get(s).cloned())),
            roster: matches!(kind, EventKind::Roster { .. }).then(|| state.roster.clone()),
            settings: matches!(kind, EventKind::Settings { .. }).then(|| state.settings.clone()),
            assignments: matches!(kind, EventKind::Assign { .. })
                .then(|| state.assignments.clone()),
            signing: matches!(kind, EventKind::Key { .. }).then(|| state.signing.clone()),
            verified: state.signing.verified,
            unsigned: state.signing.unsigned,
            max_clock: state.max_clock,
            events: state.events,
            ignored: state.ignored.len(),
        };
        if self.undo.len() == self.limit {
            self.undo.pop_front();
        }
        self.undo.push_back(undo);
    }

    /// Takes the last `n` applied events back off `state`; `false` (and nothing done) if
    /// the journal does not reach that far.
    pub fn undo(&mut self, state: &mut WorkflowState, n: usize) -> bool {
        if n > self.undo.len() {
            return false;
        }
        for _ in 0..n {
            let u = self.undo.pop_back().expect("counted");
            if let Some((sample, before)) = u.sample {
                match before {
                    Some(flow) => {
                        state.samples.insert(sample, flow);
                    }
                    None => {
                        state.samples.remove(&sample);
                    }
                }
            }
            if let Some(r) = u.roster {
                state.roster = r;
            }
            if let Some(s) = u.settings {
                state.settings = s;
            }
            if let Some(a) = u.assignments {
                state.assignments = a;
            }
            if let Some(s) = u.signing {
                state.signing = s;
            }
            state.signing.verified = u.verified;
            state.signing.unsigned = u.unsigned;
            state.max_clock = u.max_clock;
            state.events = u.events;
            state.ignored.truncate(u.ignored);
        }
        true
    }
}

/// [`fold_signed`], recording each event in `journal` first. Only the last `limit`
/// events are recorded: the journal keeps no more, so on a long fold (a project's first
/// open) recording the others would only clone sample flows to drop them again.
pub fn fold_journaled(
    state: &mut WorkflowState,
    known: &dyn Fn(&str) -> bool,
    events: &[Event],
    sigs: &mut dyn Signatures,
    journal: &mut Journal,
) {
    let unrecorded = events.len().saturating_sub(journal.limit);
    if unrecorded > 0 {
        // Every entry it holds now would be pushed out by the recorded ones.
        journal.clear();
    }
    for (i, e) in events.iter().enumerate() {
        if i >= unrecorded {
            journal.record(state, e);
        }
        apply_signed(state, known, e, sigs);
    }
}

/// Applies one bare event (signature taken as checked); see [`apply_signed`].
pub fn apply(state: &mut WorkflowState, known: &dyn Fn(&str) -> bool, e: &Event) {
    apply_signed(state, known, e, &mut Bare)
}

/// Whether `e`'s line was made by the key the roster holds for its user at this point
/// (`Ok(Some(true))`), is an unsigned line from before the project signed its events
/// (`Ok(Some(false))`), or must not count (`Err`, why). `Ok(None)`: its writer is not on
/// the roster, which the rules refuse whatever the line's signature.
fn check_signature(
    state: &WorkflowState,
    sigs: &mut dyn Signatures,
    e: &Event,
) -> Result<Option<bool>, String> {
    if !state.roster.contains_key(&e.user) {
        return Ok(None);
    }
    check_member_signature(state, sigs, e).map(Some)
}

fn check_member_signature(
    state: &WorkflowState,
    sigs: &mut dyn Signatures,
    e: &Event,
) -> Result<bool, String> {
    let field = sigs.field(&e.user, e.seq);
    let bare = field.is_none();
    let signed = !matches!(field, None | Some(SigField::Unsigned));
    let keys = &state.signing.keys;
    let key = e.signing_key(
        keys.contains_key(&e.user),
        keys.get(&e.user).and_then(|k| k.active().copied()),
    );
    if bare {
        // No line to check (a bare event): taken as checked, except after a revocation.
        return match keys.get(&e.user) {
            Some(KeyState::Revoked) if key.is_none() => Err(format!(
                "{}'s signing key was revoked before this event",
                e.user
            )),
            _ => Ok(key.is_some()),
        };
    }
    let Some(key) = key else {
        if keys.get(&e.user) == Some(&KeyState::Revoked) {
            return Err(format!(
                "{}'s signing key was revoked before this line; only a maintainer can register a new one",
                e.user
            ));
        }
        if signed {
            return Err(format!(
                "signed, but {} has no key registered at this point (a `key` event registers one first)",
                e.user
            ));
        }
        return match &state.signing.since {
            Some(since) => Err(format!(
                "not signed, in a project that signs its events since {since} ({} has no key registered)",
                e.user
            )),
            None => Ok(false),
        };
    };
    if !signed {
        return Err(format!(
            "not signed, but the roster holds {}'s key {} at this point",
            e.user,
            fingerprint(&key)
        ));
    }
    match sigs.verify(&e.user, e.seq, &key) {
        Ok(()) => Ok(true),
        Err(why) => {
            let other = keys
                .iter()
                .filter(|(u, _)| **u != e.user)
                .filter_map(|(u, k)| Some((u, k.active()?)))
                .find(|(_, k)| sigs.verify(&e.user, e.seq, k).is_ok())
                .map(|(u, _)| u.clone());
            Err(match other {
                Some(u) => format!(
                    "signed with {u}'s key, not with {}'s ({}): a line forged in {}'s name",
                    e.user,
                    fingerprint(&key),
                    e.user
                ),
                None => format!(
                    "{why} for {}'s key {} (the line was changed after it was signed, or made with another key)",
                    e.user,
                    fingerprint(&key)
                ),
            })
        }
    }
}

/// Applies one event if its signature holds and the rules let it land; otherwise records
/// it as ignored.
pub fn apply_signed(
    state: &mut WorkflowState,
    known: &dyn Fn(&str) -> bool,
    e: &Event,
    sigs: &mut dyn Signatures,
) {
    state.events += 1;
    let ignored = |reason: String, refusal: Refusal| IgnoredEvent {
        event: e.id(),
        user: e.user.clone(),
        seq: e.seq,
        reason,
        refusal,
    };
    match check_signature(state, sigs, e) {
        Ok(Some(true)) => state.signing.verified += 1,
        Ok(Some(false)) => state.signing.unsigned += 1,
        Ok(None) => {}
        Err(why) => {
            // A forged line moves nothing, not even the clock.
            state.ignored.push(ignored(why, Refusal::Signature));
            return;
        }
    }
    state.max_clock = state.max_clock.max(e.clock);
    let landing = match rules::check(state, known, &e.user, &e.kind) {
        Ok(l) => l,
        Err(why) => {
            state.ignored.push(ignored(why.to_string(), Refusal::Rule));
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
    if matches!(landing, Landing::GoldAttempt | Landing::TrapVote) {
        // Kept with the gold sample; its state and rounds never change.
        super::gold::apply(state, e, landing);
        return;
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
                clock: e.clock,
                event: e.id(),
                pre_accepted: *pre_accepted,
                reply: reply.clone(),
                votes: Vec::new(),
                late_votes: Vec::new(),
                other_mask_votes: Vec::new(),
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
            mask,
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
                mask: mask.clone(),
            };
            if landing == Landing::VoteOnConflict {
                if let Some(c) = flow.conflicts.iter_mut().find(|c| match mask {
                    Some(m) => c.number == *revision && c.mask == *m,
                    None => Some(&c.event) == of.as_ref(),
                }) {
                    c.late_votes.push(record);
                }
                return;
            }
            let Some(rev) = flow.revisions.iter_mut().find(|r| r.number == *revision) else {
                return;
            };
            if landing == Landing::OtherMask {
                let judged = mask.clone().unwrap_or_default();
                state.ignored.push(ignored(
                    format!(
                        "a vote on revision {revision} of {sample} that judged mask {judged}, but the counted revision {revision} is mask {} ({}'s): the reviewer never saw this mask (merged copies of the project?); not counted",
                        rev.mask, rev.author
                    ),
                    Refusal::OtherMask,
                ));
                rev.other_mask_votes.push(OtherMaskVote {
                    vote: record,
                    mask: judged,
                });
                return;
            }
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
        EventKind::Key { member, public } => {
            let key = match public.as_deref().map(sign::parse_key) {
                Some(Ok(k)) => KeyState::Active(k),
                // The rules refused a key that does not parse.
                Some(Err(_)) => return,
                None => KeyState::Revoked,
            };
            state.signing.keys.insert(member.clone(), key);
            if state.signing.since.is_none() {
                state.signing.since = Some(e.id());
            }
        }
        EventKind::Gold { .. } | EventKind::Trap { .. } => super::gold::apply(state, e, landing),
        EventKind::Assign { .. } => super::assign::apply(state, e),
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

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet, HashMap};

    use ed25519_dalek::SigningKey;

    use super::*;
    use crate::event::{EVENT_VERSION, GENESIS, Source, Verdict};
    use crate::sign::{LineSig, key_hex, sign_line, split_line};
    use regseg_core::category::Category;
    use regseg_core::project::{Role, Settings};

    const PROJECT: [u8; 32] = [7; 32];

    fn key(user: &str) -> SigningKey {
        let mut seed = [0u8; 32];
        seed[..user.len()].copy_from_slice(user.as_bytes());
        SigningKey::from_bytes(&seed)
    }

    /// Events with their lines' signatures, as the store hands them to the fold.
    #[derive(Default)]
    struct Lines {
        events: Vec<Event>,
        sigs: HashMap<(String, u64), LineSig>,
        clock: u64,
    }

    impl Lines {
        /// Appends `user`'s next event, signed by `signer`'s key (unsigned for `None`).
        fn add(&mut self, user: &str, signer: Option<&str>, kind: EventKind) -> String {
            self.clock += 1;
            let seq = self.events.iter().filter(|e| e.user == user).count() as u64 + 1;
            let e = Event {
                v: EVENT_VERSION,
                user: user.into(),
                seq,
                clock: self.clock,
                time: "2026-12-18T00:00:00Z".into(),
                prev: GENESIS.into(),
                kind,
            };
            let unsigned = serde_json::to_vec(&e).unwrap();
            let sig = match signer {
                Some(s) => sign_line(&key(s), &PROJECT, &unsigned).1,
                None => split_line(&unsigned),
            };
            self.sigs.insert((user.into(), seq), sig);
            self.events.push(e.clone());
            e.id()
        }

        fn register(&mut self, user: &str) {
            self.add(
                user,
                Some(user),
                EventKind::Key {
                    member: user.into(),
                    public: Some(key_hex(&key(user).verifying_key())),
                },
            );
        }

        fn fold(&self) -> WorkflowState {
            let roster: BTreeMap<String, BTreeSet<Role>> = [
                ("ann", Role::Annotator),
                ("eve", Role::Annotator),
                ("rev1", Role::Reviewer),
                ("rev2", Role::Reviewer),
                ("boss", Role::Maintainer),
            ]
            .into_iter()
            .map(|(u, r)| (u.to_string(), BTreeSet::from([r])))
            .collect();
            let mut state = WorkflowState::new(roster, Settings::default());
            let mut sigs = Sigs(&self.sigs);
            fold_signed(&mut state, &|t| t == "s1", &self.events, &mut sigs);
            state
        }
    }

    struct Sigs<'a>(&'a HashMap<(String, u64), LineSig>);

    impl Signatures for Sigs<'_> {
        fn field(&self, user: &str, seq: u64) -> Option<&SigField> {
            self.0.get(&(user.to_string(), seq)).map(|l| &l.sig)
        }
        fn verify(&mut self, user: &str, seq: u64, key: &[u8; 32]) -> Result<(), String> {
            let line = self.0.get(&(user.to_string(), seq)).ok_or("no line")?;
            sign::verify(&PROJECT, line, key)
        }
    }

    fn submit(mask: &str) -> EventKind {
        EventKind::Submit {
            sample: "s1".into(),
            revision: 1,
            mask: mask.into(),
            category: Category::Turn,
            source: Source::Manual,
            time_spent: 1.0,
            pre_accepted: false,
            reply: String::new(),
        }
    }

    fn accept(mask: Option<&str>) -> EventKind {
        EventKind::Vote {
            sample: "s1".into(),
            revision: 1,
            of: None,
            mask: mask.map(str::to_string),
            verdict: Verdict::Accept,
            comment: String::new(),
            pins: vec![],
            scribbles: vec![],
        }
    }

    fn refusals(state: &WorkflowState) -> Vec<(String, Refusal)> {
        state
            .ignored
            .iter()
            .map(|i| (i.event.clone(), i.refusal))
            .collect()
    }

    #[test]
    fn signed_lines_count_and_forged_unsigned_or_foreign_ones_do_not() {
        let mut l = Lines::default();
        for u in ["ann", "rev1", "rev2", "eve"] {
            l.register(u);
        }
        l.add("ann", Some("ann"), submit("x"));
        // eve signs a vote in rev1's name; rev2's line has no signature.
        let forged = l.add("rev1", Some("eve"), accept(Some("x")));
        let unsigned = l.add("rev2", None, accept(Some("x")));
        let state = l.fold();
        assert_eq!(
            refusals(&state),
            [(forged, Refusal::Signature), (unsigned, Refusal::Signature)]
        );
        assert!(
            state.ignored[0].reason.contains("eve's key"),
            "{:?}",
            state.ignored
        );
        assert!(state.ignored[1].reason.contains("not signed"));
        let rev = state.sample("s1").unwrap().latest().unwrap();
        assert!(rev.votes.is_empty());
        assert_eq!((state.signing.verified, state.signing.unsigned), (5, 0));
        assert_eq!(state.signing.since.as_deref(), Some("ann#1"));
    }

    #[test]
    fn unsigned_history_counts_until_the_first_key_and_is_counted_as_such() {
        let mut l = Lines::default();
        l.add("ann", None, submit("x"));
        l.add("rev1", None, accept(None));
        l.register("rev2");
        let late = l.add("rev1", None, accept(None));
        let state = l.fold();
        assert_eq!((state.signing.unsigned, state.signing.verified), (2, 1));
        assert_eq!(refusals(&state), [(late, Refusal::Signature)]);
        assert_eq!(state.sample("s1").unwrap().latest().unwrap().votes.len(), 1);
    }

    #[test]
    fn rotation_and_revocation_change_the_key_from_their_point_on() {
        let mut l = Lines::default();
        l.register("ann");
        l.register("boss");
        // ann rotates to the key "ann2" (signed by the old one) and submits with it.
        l.add(
            "ann",
            Some("ann"),
            EventKind::Key {
                member: "ann".into(),
                public: Some(key_hex(&key("ann2").verifying_key())),
            },
        );
        l.add("ann", Some("ann2"), submit("x"));
        let old_key_line = l.add(
            "ann",
            Some("ann"),
            EventKind::Reopen {
                sample: "s1".into(),
                reason: "r".into(),
            },
        );
        // A maintainer revokes it: ann's next line is refused whatever signs it.
        l.add(
            "boss",
            Some("boss"),
            EventKind::Key {
                member: "ann".into(),
                public: None,
            },
        );
        let after = l.add("ann", Some("ann2"), submit("y"));
        let state = l.fold();
        assert_eq!(
            refusals(&state),
            [
                (old_key_line, Refusal::Signature),
                (after, Refusal::Signature)
            ]
        );
        assert!(state.ignored[1].reason.contains("revoked"));
        assert_eq!(state.signing.keys["ann"], KeyState::Revoked);
        assert_eq!(state.sample("s1").unwrap().revisions.len(), 1);
    }

    #[test]
    fn a_vote_counts_only_for_the_mask_it_judged_and_old_votes_still_count() {
        let mut l = Lines::default();
        l.add("ann", None, submit("x"));
        // rev1 judged mask y (another copy's revision 1); rev2's older vote has no mask.
        let other = l.add("rev1", None, accept(Some("y")));
        l.add("rev2", None, accept(None));
        let state = l.fold();
        assert_eq!(refusals(&state), [(other, Refusal::OtherMask)]);
        assert!(state.ignored[0].reason.contains("judged mask y"));
        let flow = state.sample("s1").unwrap();
        let rev = flow.latest().unwrap();
        assert_eq!(rev.votes.len(), 1);
        assert_eq!(rev.other_mask_votes[0].mask, "y");
        assert_eq!(flow.state, regseg_core::sample_state::SampleState::InReview);
    }

    #[test]
    fn taking_events_back_and_folding_again_is_a_fold_from_scratch() {
        let mut l = Lines::default();
        for u in ["ann", "rev1", "rev2", "boss"] {
            l.register(u);
        }
        l.add("ann", Some("ann"), submit("x"));
        l.add("rev1", Some("rev1"), accept(Some("x")));
        l.add(
            "boss",
            Some("boss"),
            EventKind::Roster {
                member: "zed".into(),
                roles: vec![Role::Reviewer],
            },
        );
        l.add("rev2", Some("eve"), accept(Some("x")));
        l.add("rev2", Some("rev2"), accept(Some("x")));
        let full = l.fold();
        let fold = |state: &mut WorkflowState, journal: &mut Journal, events: &[Event]| {
            fold_journaled(state, &|t| t == "s1", events, &mut Sigs(&l.sigs), journal)
        };
        // The roster before the fold (zed joins during it).
        let start = || {
            let roster = full
                .roster
                .iter()
                .filter(|(u, _)| *u != "zed")
                .map(|(u, r)| (u.clone(), r.clone()))
                .collect();
            WorkflowState::new(roster, Settings::default())
        };
        for cut in 0..=l.events.len() {
            // Fold all, take back everything after `cut`, fold the rest again.
            let mut state = start();
            let mut journal = Journal::new(100);
            fold(&mut state, &mut journal, &l.events);
            assert_eq!(state, full);
            assert!(journal.undo(&mut state, l.events.len() - cut));
            fold(&mut state, &mut journal, &l.events[cut..]);
            assert_eq!(state, full, "cut at {cut}");
        }
        // A journal shorter than the fold records only the events it keeps, and takes
        // back as far as it reaches, no further.
        let n = l.events.len();
        let mut state = start();
        let mut journal = Journal::new(3);
        fold(&mut state, &mut journal, &l.events[..2]);
        fold(&mut state, &mut journal, &l.events[2..]);
        assert_eq!((&state, journal.len()), (&full, 3));
        assert!(!journal.undo(&mut state, 4));
        assert!(journal.undo(&mut state, 3));
        fold(&mut state, &mut journal, &l.events[n - 3..]);
        assert_eq!(state, full);
        let mut j = Journal::new(2);
        let mut state = full.clone();
        for e in &l.events[..3] {
            j.record(&state, e);
        }
        assert_eq!(j.len(), 2);
        assert!(!j.undo(&mut state, 3), "beyond the journal");
        assert_eq!(state, full);
    }

    #[test]
    fn a_key_registered_for_someone_else_needs_a_maintainer() {
        let mut l = Lines::default();
        l.register("eve");
        let grab = l.add(
            "eve",
            Some("eve"),
            EventKind::Key {
                member: "ann".into(),
                public: Some(key_hex(&key("eve").verifying_key())),
            },
        );
        let state = l.fold();
        assert_eq!(refusals(&state), [(grab, Refusal::Rule)]);
        assert!(!state.signing.keys.contains_key("ann"));
    }
}
