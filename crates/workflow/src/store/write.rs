//! The write API: every action as an event, through the rules first (a refused action
//! writes nothing), the user's key registered before their first event, then appended
//! signed and folded. A submit stores its mask first.

use std::sync::Arc;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::project::{Role, Settings};

use crate::capped_lines::MAX_LINE;
use crate::error::WorkflowError;
use crate::event::{Event, EventKind, Pin, Scribble, Source, Verdict};
use crate::fold::apply_signed;
use crate::lines::{LineAt, LineSigs};
use crate::log::CLOCK_SLACK;
use crate::rules::{self, Landing};
use crate::sign;
use crate::state::WorkflowState;

use super::Workflow;

impl Workflow {
    /// The write path: refresh, check the rules, register the user's key if the roster
    /// has none for them, append (signed), fold.
    pub(crate) fn write(&mut self, kind: EventKind) -> Result<Event, WorkflowError> {
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        // The caps first: a refused event writes nothing, not even the key before it.
        check_caps(&kind)?;
        self.refresh()?;
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        if self.ensure_signer(&user)? {
            // Ask the rules first: a refused action writes nothing, not even the key.
            let known = &self.known;
            let is_known = |t: &str| known.contains_key(t);
            if !rules::check(&self.state, &is_known, &user, &kind)?.counts() {
                // Late, raced or conflicting: `write_one` says why, writing nothing.
                return self.write_one(&user, kind);
            }
            let public = self
                .signer
                .as_ref()
                .map(|s| sign::key_hex(&s.verifying_key()));
            let registers_itself = matches!(&kind, EventKind::Key { member, public: p } if *member == user && *p == public);
            if registers_itself {
                return self.write_one(&user, kind);
            }
            self.write_one(
                &user,
                EventKind::Key {
                    member: user.clone(),
                    public,
                },
            )?;
        }
        self.write_one(&user, kind)
    }

    /// Appends one event signed with the current signer, after the rules.
    pub(super) fn write_one(
        &mut self,
        user: &str,
        kind: EventKind,
    ) -> Result<Event, WorkflowError> {
        let user = user.to_string();
        let known = &self.known;
        let is_known = |t: &str| known.contains_key(t);
        match rules::check(&self.state, &is_known, &user, &kind)? {
            Landing::Apply | Landing::GoldAttempt | Landing::TrapVote => {}
            Landing::LateVote | Landing::VoteOnConflict => {
                return Err(late_vote_error(&self.state, &kind));
            }
            Landing::OtherMask => {
                // `vote_marked` names the mask it sees, so only a caller's own event can
                // name another.
                let EventKind::Vote {
                    sample, revision, ..
                } = &kind
                else {
                    unreachable!("only votes judge masks")
                };
                return Err(WorkflowError::NoSuchRevision {
                    sample: sample.clone(),
                    revision: *revision,
                });
            }
            Landing::ConflictingRevision => {
                let EventKind::Submit {
                    sample, revision, ..
                } = &kind
                else {
                    unreachable!("only submits conflict")
                };
                return Err(rules::submit_refusal(&self.state, sample, *revision));
            }
        }
        let clock = self.next_clock()?;
        let time = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        let writer = self.writer.as_mut().ok_or(WorkflowError::NoUser)?;
        let signer = self.signer.as_ref().map(|k| (k, &self.project_id));
        let (event, sig) = writer.append(&user, clock, time, kind, signer)?;
        self.cursors
            .insert(writer.path().to_path_buf(), writer.cursor().clone());
        let mut hash = [0u8; 32];
        hex::decode_to_slice(&writer.cursor().last_hash, &mut hash)
            .expect("the writer's last hash is 64 hex digits");
        self.lines.insert(
            &user,
            event.seq,
            LineAt {
                file: Arc::from(writer.path()),
                line: writer.cursor().lines,
                sig,
                hash,
            },
        );
        let mut sigs = LineSigs {
            project: &self.project_id,
            lines: &self.lines,
            checked: &mut self.checked,
        };
        self.journal.record(&self.state, &event);
        apply_signed(&mut self.state, &is_known, &event, &mut sigs);
        self.events.push(event.clone());
        self.rebuild_view();
        Ok(event)
    }

    /// The clock of the user's next event, such that it counts: past every clock folded
    /// (the order then puts it last, in this session and in a fresh open), and past the
    /// last clock the reader took from the user's own log, counted or not (the reader
    /// refuses a signed line that does not pass it). Refused, writing nothing, where that
    /// clock is one the refresh does not count (a hand-made line ahead of the project).
    pub(super) fn next_clock(&self) -> Result<u64, WorkflowError> {
        let writer = self.writer.as_ref().ok_or(WorkflowError::NoUser)?;
        let own = writer.cursor();
        let seen = self
            .state
            .max_clock
            .max(self.events.last().map_or(0, |e| e.clock))
            .max(own.last_clock);
        // The refresh counts clocks up to the lines on disk plus the slack; this event's
        // line is one more, and its clock one more than the one it passes.
        let lines: u64 = self.cursors.values().map(|c| c.lines as u64).sum();
        if own.last_clock > lines + CLOCK_SLACK {
            return Err(WorkflowError::ClockAhead {
                path: writer.path().to_path_buf(),
                line: own.last_clock_line,
                clock: own.last_clock,
                lines,
            });
        }
        // Counted clocks are bounded by the lines on disk: no overflow.
        seen.checked_add(1)
            .ok_or_else(|| WorkflowError::ClockExhausted {
                clock: seen,
                event: self
                    .events
                    .iter()
                    .find(|e| e.clock == seen)
                    .map(|e| e.id())
                    .unwrap_or_default(),
            })
    }

    fn next_revision(&self, sample: &str) -> u32 {
        // As the user sees it: a gold sample served as to do takes revision 1.
        self.state()
            .sample(sample)
            .and_then(|f| f.latest())
            .map(|r| r.number + 1)
            .unwrap_or(1)
    }

    /// Stores the mask (content-addressed, durable) and submits it as the next revision.
    pub fn submit(
        &mut self,
        sample: &str,
        mask: &Mask,
        category: Category,
        source: Source,
        time_spent: f64,
    ) -> Result<Event, WorkflowError> {
        self.submit_replying(sample, mask, category, source, time_spent, "")
    }

    /// `submit` with the annotator's reply to the last round's notes, which the reviewers
    /// of the new revision see beside it.
    pub fn submit_replying(
        &mut self,
        sample: &str,
        mask: &Mask,
        category: Category,
        source: Source,
        time_spent: f64,
        reply: &str,
    ) -> Result<Event, WorkflowError> {
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        // A user who cannot sign here (a revoked key, a secret this machine lacks) is
        // refused before the mask is stored: no unused mask is left behind.
        self.refresh()?;
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        self.ensure_signer(&user)?;
        let hash = self
            .masks
            .put(mask)
            .map_err(|e| WorkflowError::io(self.masks.dir(), e))?;
        self.write_submit(sample, &hash, category, source, time_spent, false, reply)
    }

    /// Submits a mask already in `masks/` (e.g. an imported one, or a conflict adopted).
    pub fn submit_stored(
        &mut self,
        sample: &str,
        mask_hash: &str,
        category: Category,
        source: Source,
        time_spent: f64,
        pre_accepted: bool,
    ) -> Result<Event, WorkflowError> {
        self.write_submit(
            sample,
            mask_hash,
            category,
            source,
            time_spent,
            pre_accepted,
            "",
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn write_submit(
        &mut self,
        sample: &str,
        mask_hash: &str,
        category: Category,
        source: Source,
        time_spent: f64,
        pre_accepted: bool,
        reply: &str,
    ) -> Result<Event, WorkflowError> {
        if !self.masks.contains(mask_hash) {
            return Err(WorkflowError::MissingMask {
                mask: mask_hash.into(),
            });
        }
        self.refresh()?;
        let revision = self.next_revision(sample);
        self.write(EventKind::Submit {
            sample: sample.into(),
            revision,
            mask: mask_hash.into(),
            category,
            source,
            time_spent,
            pre_accepted,
            reply: reply.trim().to_string(),
        })
    }

    /// Submits a conflicting revision's mask (one that lost a race) as the next revision,
    /// by the current user, when the sample accepts a submit again. The conflict is named
    /// by its mask's SHA-256 (or a unique prefix of 8 or more hex digits), or by its
    /// submit event `user#seq` where only one conflict has it.
    pub fn adopt_conflict(
        &mut self,
        sample: &str,
        conflict_event: &str,
    ) -> Result<Event, WorkflowError> {
        let conflict = self
            .state
            .sample(sample)
            .ok_or_else(|| "no conflicting revision by that name".to_string())
            .and_then(|f| f.conflict_named(conflict_event).cloned())
            .map_err(|why| WorkflowError::NoSuchConflict {
                sample: sample.into(),
                event: conflict_event.into(),
                why,
            })?;
        self.submit_stored(
            sample,
            &conflict.mask,
            conflict.category,
            conflict.source,
            0.0,
            false,
        )
    }

    pub fn vote(
        &mut self,
        sample: &str,
        revision: u32,
        verdict: Verdict,
        comment: &str,
        pins: Vec<Pin>,
    ) -> Result<Event, WorkflowError> {
        self.vote_marked(sample, revision, verdict, comment, pins, Vec::new())
    }

    /// [`vote`](Self::vote) with freehand scribbles on the image as well as pins.
    pub fn vote_marked(
        &mut self,
        sample: &str,
        revision: u32,
        verdict: Verdict,
        comment: &str,
        pins: Vec<Pin>,
        scribbles: Vec<Scribble>,
    ) -> Result<Event, WorkflowError> {
        self.check_on_image(sample, pins.iter().chain(scribbles.iter().flatten()))?;
        // Name the submit seen, so a race with another revision cannot redirect the vote.
        // As the reviewer sees it: a trap is the revision they were shown.
        let seen = self
            .state()
            .sample(sample)
            .and_then(|f| f.revisions.iter().find(|r| r.number == revision));
        let of = seen.map(|r| r.event.clone());
        // And the mask judged: a vote counts only for a revision with this mask.
        let mask = seen.map(|r| r.mask.clone());
        self.write(EventKind::Vote {
            sample: sample.into(),
            revision,
            of,
            mask,
            verdict,
            comment: comment.into(),
            pins,
            scribbles,
        })
    }

    pub fn reopen(&mut self, sample: &str, reason: &str) -> Result<Event, WorkflowError> {
        self.write(EventKind::Reopen {
            sample: sample.into(),
            reason: reason.into(),
        })
    }

    pub fn set_category(
        &mut self,
        sample: &str,
        category: Category,
    ) -> Result<Event, WorkflowError> {
        let previous = self
            .category_of(sample)
            .ok_or_else(|| WorkflowError::UnknownSample {
                sample: sample.into(),
            })?;
        self.write(EventKind::Category {
            sample: sample.into(),
            category,
            previous,
        })
    }

    pub fn set_roster(&mut self, member: &str, roles: Vec<Role>) -> Result<Event, WorkflowError> {
        self.write(EventKind::Roster {
            member: member.into(),
            roles,
        })
    }

    pub fn set_settings(&mut self, settings: Settings) -> Result<Event, WorkflowError> {
        self.write(EventKind::Settings { settings })
    }

    pub fn comment(
        &mut self,
        sample: &str,
        revision: Option<u32>,
        text: &str,
        pins: Vec<Pin>,
    ) -> Result<Event, WorkflowError> {
        self.check_on_image(sample, pins.iter())?;
        self.write(EventKind::Comment {
            sample: sample.into(),
            revision,
            text: text.into(),
            pins,
        })
    }
}

impl Workflow {
    /// Pins and scribble points must lie on the sample's image (when its size is known).
    fn check_on_image<'a>(
        &self,
        sample: &str,
        mut points: impl Iterator<Item = &'a Pin>,
    ) -> Result<(), WorkflowError> {
        let Some(&[w, h]) = self.sizes.get(sample) else {
            return Ok(());
        };
        let off = points.find(|p| {
            !(p.x.is_finite() && p.y.is_finite())
                || p.x < 0.0
                || p.y < 0.0
                || p.x > w as f32
                || p.y > h as f32
        });
        match off {
            Some(p) => Err(WorkflowError::BadValue {
                field: "pin",
                why: format!("({}, {}) lies outside the {w} x {h} image", p.x, p.y),
            }),
            None => Ok(()),
        }
    }
}

/// The caps on one event (its marks, its line's length), checked before anything is
/// written; `LogWriter::append` checks them again on the line itself.
fn check_caps(kind: &EventKind) -> Result<(), WorkflowError> {
    kind.marks_within_caps()
        .map_err(|why| WorkflowError::BadValue {
            field: "marks",
            why: format!("{why}; nothing was written"),
        })?;
    // The envelope (user, seq, clock, time, prev) and the signature add under 512 bytes.
    let len = serde_json::to_vec(kind).map_or(0, |b| b.len()) + 512;
    if len > MAX_LINE {
        return Err(WorkflowError::BadValue {
            field: "event",
            why: format!(
                "its line would be about {len} bytes, more than the {MAX_LINE} a log line may have; nothing was written"
            ),
        });
    }
    Ok(())
}

fn late_vote_error(state: &WorkflowState, kind: &EventKind) -> WorkflowError {
    let EventKind::Vote {
        sample, revision, ..
    } = kind
    else {
        unreachable!("only votes land late")
    };
    let latest = state
        .sample(sample)
        .and_then(|f| f.latest())
        .map(|r| r.number)
        .unwrap_or(0);
    if *revision < latest {
        WorkflowError::Superseded {
            sample: sample.clone(),
            revision: *revision,
            latest,
        }
    } else {
        WorkflowError::RoundDecided {
            sample: sample.clone(),
            revision: *revision,
        }
    }
}
