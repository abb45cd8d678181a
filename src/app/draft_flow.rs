//! The shell's side of drafts: autosave on the writer thread (every few seconds, on
//! sample and view switches, on exit), unconfirmed drafts kept in memory, restoring a
//! draft when its sample opens (and opening on the newest one after a crash), discarding.

use std::time::{Duration, Instant};

use crate::core::drafts::Draft;

use super::draft_writer::Written;
use super::{Notice, RegsegApp, short_time};

/// Where the current sample's draft stands: the edit count last sent to the writer, and
/// when the writer last confirmed a save.
pub(super) struct DraftMark {
    pub(super) token: String,
    pub(super) sent_edits: u64,
    pub(super) sent_at: Instant,
    pub(super) saved_at: Option<String>,
}

pub(super) struct InFlight {
    draft: Draft,
    /// Saves sent and not yet answered.
    pending: u32,
}

impl RegsegApp {
    /// After a crash or kill, opens on the sample whose draft was saved last, so the work
    /// in progress is the first thing shown (restored, with a notice, when it loads).
    pub(super) fn resume_draft(mut self) -> Self {
        let newest = self.draft_store.tokens().ok().and_then(|tokens| {
            tokens
                .into_iter()
                .filter_map(|t| {
                    let record = self.draft_store.dir().join(format!("{t}.json"));
                    let modified = std::fs::metadata(record).ok()?.modified().ok()?;
                    Some((modified, t))
                })
                .max()
        });
        if let Some(i) = newest.and_then(|(_, t)| self.project.sample_index(&t)) {
            self.selected = i;
        }
        self
    }

    /// How often edits are autosaved (tests use a short interval).
    pub fn set_autosave_interval(&mut self, every: Duration) {
        self.autosave_every = every;
    }

    /// Sends the current mask to the draft writer if it changed since the last send and,
    /// unless `now`, the interval has passed.
    pub(super) fn autosave(&mut self, now: bool) {
        let (Some(writer), Some(editing)) = (&self.draft_writer, &self.annotate.editing) else {
            return;
        };
        let session = &editing.session;
        // Mid-stroke, wait for the stroke to end (unless leaving the sample).
        if session.is_stroking() && !now {
            return;
        }
        let edits = session.edits();
        let mark = match &mut self.draft {
            Some(m) if m.token == session.token() => m,
            _ => return,
        };
        if edits == mark.sent_edits || (!now && mark.sent_at.elapsed() < self.autosave_every) {
            return;
        }
        let draft = crate::core::drafts::Draft {
            token: session.token().to_string(),
            mask: session.mask().clone(),
            base_revision: session.base_revision(),
            time_spent: session.elapsed_secs(),
            saved_at: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true),
        };
        writer.save(
            &draft.token,
            draft.mask.clone(),
            draft.base_revision,
            draft.time_spent,
        );
        let entry = self
            .in_flight
            .entry(draft.token.clone())
            .or_insert(InFlight {
                draft: draft.clone(),
                pending: 0,
            });
        entry.draft = draft;
        entry.pending += 1;
        mark.sent_edits = edits;
        mark.sent_at = Instant::now();
    }

    pub(super) fn receive_drafts(&mut self) {
        let Some(writer) = &self.draft_writer else {
            return;
        };
        for written in writer.poll() {
            match written {
                Written::Saved { token, saved_at } => {
                    if let Some(f) = self.in_flight.get_mut(&token) {
                        f.pending = f.pending.saturating_sub(1);
                        if f.pending == 0 {
                            self.in_flight.remove(&token);
                        }
                    }
                    if let Some(m) = self.draft.as_mut().filter(|m| m.token == token) {
                        m.saved_at = Some(saved_at);
                    }
                }
                Written::Discarded => {}
                Written::Failed { token, error } => {
                    // Kept in memory (pending or not) until a later save succeeds.
                    if let Some(f) = self.in_flight.get_mut(&token) {
                        f.pending = f.pending.saturating_sub(1);
                    }
                    self.notice = Some(Notice {
                        text: format!("draft of {token} not saved: {error}"),
                        error: true,
                    });
                }
            }
        }
    }

    /// The user's unsubmitted draft of `token`, if one was left (after a crash, a kill or
    /// a move to another sample), with a notice saying so. A draft that cannot be used is
    /// left on disk and said why.
    pub(super) fn restore_draft(
        &mut self,
        token: &str,
        size: [u32; 2],
        latest: Option<u32>,
    ) -> Option<crate::core::drafts::Draft> {
        let in_memory = self.in_flight.get(token).map(|f| f.draft.clone());
        let draft = match in_memory
            .map(|d| Ok(Some(d)))
            .unwrap_or_else(|| self.draft_store.load(token))
        {
            Ok(d) => d?,
            Err(e) => {
                self.notice = Some(Notice {
                    text: format!("your draft of {token} cannot be restored: {e}"),
                    error: true,
                });
                return None;
            }
        };
        if [draft.mask.width(), draft.mask.height()] != size {
            self.notice = Some(Notice {
                text: format!(
                    "your draft of {token} is {} x {} but the image is {} x {}; not restored",
                    draft.mask.width(),
                    draft.mask.height(),
                    size[0],
                    size[1]
                ),
                error: true,
            });
            return None;
        }
        let newer = match (latest, draft.base_revision) {
            (Some(l), Some(b)) if l > b => format!("; revision {l} was submitted since"),
            (Some(l), None) => format!("; revision {l} was submitted since"),
            _ => String::new(),
        };
        self.notice = Some(Notice {
            text: format!(
                "restored your unsubmitted draft of {token} (saved {}){newer}",
                short_time(&draft.saved_at)
            ),
            error: false,
        });
        Some(draft)
    }

    /// Deletes the current sample's draft and reloads it from its latest revision.
    pub(super) fn discard_draft(&mut self) {
        let Some(token) = self.editing_token().map(str::to_string) else {
            return;
        };
        if let Some(writer) = &self.draft_writer {
            writer.discard(&token);
        }
        self.in_flight.remove(&token);
        self.discarded_draft = Some(token.clone());
        // Forget the sample so the next frame loads it afresh (the image is cached).
        self.annotate.shown = None;
        self.draft = None;
        self.notice = Some(Notice {
            text: format!("discarded your draft of {token}"),
            error: false,
        });
    }
}
