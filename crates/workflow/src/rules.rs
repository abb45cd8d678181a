//! The workflow rules (docs/workflow.md), in one place: the writer asks them before
//! appending an event, and the fold asks them again for every event it reads, so a log
//! written by hand or by a stale copy cannot break the state.

use regseg_core::project::{Role, Settings};
use regseg_core::sample_state::SampleState;

use super::error::WorkflowError;
use super::event::{EventKind, Verdict, check_marks};
use super::state::{KeyState, WorkflowState};

// Its own leaf module, so gold.rs and assign.rs name it without a cycle through here.
pub use super::landing::Landing;

/// Why a new revision of `sample` cannot be submitted in its state, if it cannot.
fn state_refusal(state: &WorkflowState, sample: &str) -> Option<WorkflowError> {
    let what = match state.state_of(sample) {
        SampleState::InReview => "its revision is being reviewed; wait for the verdict",
        SampleState::Accepted => "a maintainer must reopen it first",
        SampleState::Unannotated | SampleState::NeedsRework => return None,
    };
    Some(WorkflowError::WrongState {
        sample: sample.into(),
        state: state.state_of(sample),
        what,
    })
}

/// Why the writer refuses a submit the fold would keep as a conflict: it knows the
/// sample's state, so a submit now would not be concurrent.
pub fn submit_refusal(state: &WorkflowState, sample: &str, revision: u32) -> WorkflowError {
    let latest = state
        .sample(sample)
        .and_then(|f| f.latest())
        .map(|r| r.number)
        .unwrap_or(0);
    match state_refusal(state, sample) {
        Some(refusal) if revision > latest => refusal,
        _ => WorkflowError::WrongRevisionNumber {
            sample: sample.into(),
            expected: latest + 1,
            got: revision,
        },
    }
}

/// Whether `user` may submit the next revision of `sample` now, and if not, why: the
/// same refusals a submit would meet, asked before the press so the app can grey the
/// tools and Submit out with the reason instead of refusing afterwards.
pub fn may_submit(state: &WorkflowState, user: &str, sample: &str) -> Result<(), WorkflowError> {
    if !state.roster.contains_key(user) {
        return Err(WorkflowError::NotAMember { user: user.into() });
    }
    if !state.has_role(user, Role::Annotator) {
        return Err(WorkflowError::NotAnAnnotator { user: user.into() });
    }
    state_refusal(state, sample).map_or(Ok(()), Err)
}

/// Checks `kind` written by `user` against `state`. `known` says whether a sample exists.
pub fn check(
    state: &WorkflowState,
    known: &dyn Fn(&str) -> bool,
    user: &str,
    kind: &EventKind,
) -> Result<Landing, WorkflowError> {
    if !state.roster.contains_key(user) {
        return Err(WorkflowError::NotAMember { user: user.into() });
    }
    if let Some(sample) = kind.sample()
        && !known(sample)
    {
        return Err(WorkflowError::UnknownSample {
            sample: sample.into(),
        });
    }
    if let Some(landing) = super::gold::check_served(state, user, kind) {
        return landing;
    }
    let by = By { state, user };
    match kind {
        EventKind::Submit {
            sample,
            revision,
            pre_accepted,
            time_spent,
            ..
        } => by.submit(sample, *revision, *pre_accepted, *time_spent),
        EventKind::Vote {
            sample,
            revision,
            of,
            mask,
            verdict,
            comment,
            ..
        } => {
            check_marks(kind)?;
            by.vote(
                sample,
                *revision,
                of.as_deref(),
                mask.as_deref(),
                *verdict,
                comment,
            )
        }
        EventKind::Category { .. } => by.category(),
        EventKind::Reopen { sample, reason } => by.reopen(sample, reason),
        EventKind::Roster { member, roles } => by.roster(member, roles),
        EventKind::Settings { settings } => by.settings(settings),
        EventKind::Key { member, public } => by.key(member, public.as_deref()),
        EventKind::Gold { .. } | EventKind::Trap { .. } => by.gold_mark(kind),
        EventKind::Assign { .. } => by.assign(known, kind),
        EventKind::Comment { text, .. } => {
            check_marks(kind)?;
            by.comment(text)
        }
    }
}

/// A member writing an event, and the state it lands on: the rules of each event kind.
struct By<'a> {
    state: &'a WorkflowState,
    user: &'a str,
}

impl By<'_> {
    /// The writer holds `role` (to do `action`, said when a maintainer is needed).
    fn need(&self, role: Role, action: &'static str) -> Result<(), WorkflowError> {
        if self.state.has_role(self.user, role) {
            return Ok(());
        }
        Err(match role {
            Role::Annotator => WorkflowError::NotAnAnnotator {
                user: self.user.into(),
            },
            Role::Reviewer => WorkflowError::NotAReviewer {
                user: self.user.into(),
            },
            Role::Maintainer => WorkflowError::NotAMaintainer {
                user: self.user.into(),
                action,
            },
        })
    }

    /// A submit: by an annotator, the next revision number (an earlier one is a conflict),
    /// on a sample open for one.
    fn submit(
        &self,
        sample: &str,
        revision: u32,
        pre_accepted: bool,
        time_spent: f64,
    ) -> Result<Landing, WorkflowError> {
        self.need(Role::Annotator, "submit")?;
        if !time_spent.is_finite() || time_spent < 0.0 {
            return Err(WorkflowError::BadValue {
                field: "time spent",
                why: format!("{time_spent} s; it must be a number of seconds, at least 0"),
            });
        }
        if pre_accepted && !self.state.has_role(self.user, Role::Maintainer) {
            return Err(WorkflowError::PreAcceptNotAllowed);
        }
        let flow = self.state.sample(sample);
        let latest = flow.and_then(|f| f.latest()).map(|r| r.number).unwrap_or(0);
        if revision >= 1 && revision <= latest {
            return Ok(Landing::ConflictingRevision);
        }
        if revision != latest + 1 {
            return Err(WorkflowError::WrongRevisionNumber {
                sample: sample.to_string(),
                expected: latest + 1,
                got: revision,
            });
        }
        match self.state.state_of(sample) {
            SampleState::Unannotated | SampleState::NeedsRework => Ok(Landing::Apply),
            // The writer never writes this (see `submit_refusal`); in a log it means
            // the submit raced a vote or another submit on another machine.
            SampleState::InReview | SampleState::Accepted => Ok(Landing::ConflictingRevision),
        }
    }

    /// A vote: by a reviewer, on the revision whose mask it judged, not the voter's own, once.
    fn vote(
        &self,
        sample: &str,
        revision: u32,
        of: Option<&str>,
        mask: Option<&str>,
        verdict: Verdict,
        comment: &str,
    ) -> Result<Landing, WorkflowError> {
        self.need(Role::Reviewer, "vote")?;
        let flow = self.state.sample(sample);
        let no_such = || WorkflowError::NoSuchRevision {
            sample: sample.to_string(),
            revision,
        };
        let rev = flow
            .and_then(|f| f.revisions.iter().find(|r| r.number == revision))
            .ok_or_else(no_such)?;
        // The mask the reviewer judged decides which revision the vote is about; the
        // submit's `user#seq` (`of`) only where older votes lack the mask.
        if let Some(mask) = mask.filter(|m| *m != rev.mask) {
            let on_conflict = flow.is_some_and(|f| {
                f.conflicts
                    .iter()
                    .any(|c| c.number == revision && c.mask == mask)
            });
            return Ok(if on_conflict {
                Landing::VoteOnConflict
            } else {
                Landing::OtherMask
            });
        }
        if let Some(of) = of.filter(|of| *of != rev.event && mask.is_none()) {
            let on_conflict = flow.is_some_and(|f| {
                f.conflicts
                    .iter()
                    .any(|c| c.number == revision && c.event == of)
            });
            return if on_conflict {
                Ok(Landing::VoteOnConflict)
            } else {
                Err(no_such())
            };
        }
        if rev.author == self.user {
            return Err(WorkflowError::OwnRevision {
                user: self.user.into(),
                sample: sample.to_string(),
                revision,
            });
        }
        if rev
            .votes
            .iter()
            .chain(&rev.late_votes)
            .any(|v| v.user == self.user)
        {
            return Err(WorkflowError::AlreadyVoted {
                user: self.user.into(),
                sample: sample.to_string(),
                revision,
            });
        }
        if verdict == Verdict::SendBack && comment.trim().is_empty() {
            return Err(WorkflowError::SendBackNeedsComment);
        }
        let latest = flow.and_then(|f| f.latest()).map(|r| r.number).unwrap_or(0);
        if revision < latest || rev.decision.is_some() {
            return Ok(Landing::LateVote);
        }
        Ok(Landing::Apply)
    }

    /// A category change: by an annotator or a maintainer.
    fn category(&self) -> Result<Landing, WorkflowError> {
        if self.state.has_role(self.user, Role::Annotator)
            || self.state.has_role(self.user, Role::Maintainer)
        {
            Ok(Landing::Apply)
        } else {
            Err(WorkflowError::NotAnAnnotator {
                user: self.user.into(),
            })
        }
    }

    /// A reopen: by a maintainer, of an accepted sample, with a reason.
    fn reopen(&self, sample: &str, reason: &str) -> Result<Landing, WorkflowError> {
        self.need(Role::Maintainer, "reopen accepted samples")?;
        if reason.trim().is_empty() {
            return Err(WorkflowError::Empty {
                field: "the reason for reopening",
            });
        }
        let st = self.state.state_of(sample);
        if st != SampleState::Accepted {
            return Err(WorkflowError::WrongState {
                sample: sample.to_string(),
                state: st,
                what: "only accepted samples are reopened",
            });
        }
        Ok(Landing::Apply)
    }

    /// A roster change: by a maintainer, for a valid name, leaving a maintainer.
    fn roster(&self, member: &str, roles: &[Role]) -> Result<Landing, WorkflowError> {
        self.need(Role::Maintainer, "change the roster")?;
        regseg_core::names::check_user(member)?;
        let maintainers_left = self
            .state
            .roster
            .iter()
            .filter(|(name, r)| {
                if *name == member {
                    roles.contains(&Role::Maintainer)
                } else {
                    r.contains(&Role::Maintainer)
                }
            })
            .count();
        if maintainers_left == 0 && !roles.contains(&Role::Maintainer) {
            return Err(WorkflowError::LastMaintainer);
        }
        Ok(Landing::Apply)
    }

    /// A settings change: by a maintainer, to settings that hold.
    fn settings(&self, settings: &Settings) -> Result<Landing, WorkflowError> {
        self.need(Role::Maintainer, "change the settings")?;
        if let Some(m) = &settings.preannotation_model
            && let Err(why) = m.check()
        {
            return Err(WorkflowError::BadModelSetting { why });
        }
        if let Err(why) = settings.team.check() {
            return Err(WorkflowError::BadValue {
                field: "settings",
                why,
            });
        }
        if settings.check().is_err() {
            return Err(WorkflowError::BadSettings {
                panel_size: settings.panel_size,
                quorum: settings.quorum,
            });
        }
        Ok(Landing::Apply)
    }

    /// A key event: for a member, a valid key; another member's key only by a maintainer.
    fn key(&self, member: &str, public: Option<&str>) -> Result<Landing, WorkflowError> {
        regseg_core::names::check_user(member)?;
        if !self.state.roster.contains_key(member) {
            return Err(WorkflowError::NotAMember {
                user: member.to_string(),
            });
        }
        if let Some(p) = public
            && let Err(why) = super::sign::parse_key(p)
        {
            return Err(WorkflowError::BadValue {
                field: "public key",
                why,
            });
        }
        let current = self.state.signing.keys.get(member);
        if member != self.user {
            self.need(
                Role::Maintainer,
                "register, rotate or revoke another member's key",
            )?;
        } else if public.is_some() && current == Some(&KeyState::Revoked) {
            return Err(WorkflowError::KeyRevoked {
                user: member.to_string(),
            });
        } else if public.is_none() && current.is_none() {
            return Err(WorkflowError::BadValue {
                field: "key revocation",
                why: format!("{member} has no key to revoke"),
            });
        }
        Ok(Landing::Apply)
    }

    /// A gold mark or a review trap: the rules in `gold.rs`.
    fn gold_mark(&self, kind: &EventKind) -> Result<Landing, WorkflowError> {
        super::gold::check_mark(self.state, self.user, kind)
    }

    /// An assignment: the rules in `assign.rs`.
    fn assign(
        &self,
        known: &dyn Fn(&str) -> bool,
        kind: &EventKind,
    ) -> Result<Landing, WorkflowError> {
        super::assign::check(self.state, known, self.user, kind)
    }

    /// A comment: not empty.
    fn comment(&self, text: &str) -> Result<Landing, WorkflowError> {
        if text.trim().is_empty() {
            return Err(WorkflowError::Empty {
                field: "the comment",
            });
        }
        Ok(Landing::Apply)
    }
}
