//! The shell's side of drafts: autosave on the writer thread (every few seconds, on
//! sample and view switches, on exit), unconfirmed drafts kept in memory, restoring a
//! draft when its sample opens (and opening on the newest one after a crash), discarding.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use regseg_core::drafts::{Draft, DraftStore};
use regseg_core::project::Project;

use super::annotate::view::Editing;
use super::draft_writer::{DraftWriter, Written};
use super::{AUTOSAVE_EVERY, Workspace, short_time, task};

/// Where the current sample's draft stands: the edit count last sent to the writer, and
/// when the writer last confirmed a save.
pub(super) struct DraftMark {
    pub(super) token: String,
    pub(super) sent_edits: u64,
    pub(super) sent_at: Instant,
    pub(super) saved_at: Option<String>,
}

struct InFlight {
    draft: Draft,
    /// Saves sent and not yet answered.
    pending: u32,
}

/// The user's drafts: read here, written by the worker (none in a read-only window).
pub(super) struct Drafts {
    store: DraftStore,
    writer: Option<DraftWriter>,
    /// The current sample's draft.
    pub(super) mark: Option<DraftMark>,
    pub(super) autosave_every: Duration,
    /// A draft just discarded: the reload that follows must not pick it up again before
    /// the writer has deleted it.
    discarded: Option<String>,
    /// Drafts sent to the writer and not yet confirmed (or failed), newest per sample:
    /// coming back to a sample before its save lands, or after a failed save, restores
    /// from here, so nothing painted is lost to the race or the error.
    in_flight: HashMap<String, InFlight>,
}

impl Drafts {
    /// The drafts of `user` in `project`; written only if `writable`.
    pub(super) fn new(ctx: &egui::Context, project: &Project, user: &str, writable: bool) -> Self {
        let store = DraftStore::new(project, user);
        let writer = writable.then(|| DraftWriter::spawn(store.clone(), task::waker(ctx)));
        Drafts {
            store,
            writer,
            mark: None,
            autosave_every: AUTOSAVE_EVERY,
            discarded: None,
            in_flight: HashMap::new(),
        }
    }

    /// Whether drafts are written (not in a read-only window).
    pub(super) fn writes(&self) -> bool {
        self.writer.is_some()
    }

    /// The sample whose draft was saved last: after a crash or kill, the app opens on it,
    /// so the work in progress is the first thing shown (restored, with a notice).
    pub(super) fn newest(&self) -> Option<String> {
        let tokens = self.store.tokens().ok()?;
        tokens
            .into_iter()
            .filter_map(|t| {
                let record = self.store.dir().join(format!("{t}.json"));
                let modified = std::fs::metadata(record).ok()?.modified().ok()?;
                Some((modified, t))
            })
            .max()
            .map(|(_, t)| t)
    }

    /// Whether the sample being edited has edits not yet sent to the writer.
    pub(super) fn unsaved(&self, editing: Option<&Editing>) -> bool {
        self.mark
            .as_ref()
            .zip(editing)
            .is_some_and(|(m, e)| e.session.edits() != m.sent_edits)
    }

    /// Sends the current mask to the draft writer if it changed since the last send and,
    /// unless `now`, the interval has passed.
    pub(super) fn autosave(&mut self, editing: Option<&Editing>, now: bool) {
        let (Some(writer), Some(editing)) = (&self.writer, editing) else {
            return;
        };
        let session = &editing.session;
        // Mid-stroke, wait for the stroke to end (unless leaving the sample).
        if session.is_stroking() && !now {
            return;
        }
        let edits = session.edits();
        let mark = match &mut self.mark {
            Some(m) if m.token == session.token() => m,
            _ => return,
        };
        if edits == mark.sent_edits || (!now && mark.sent_at.elapsed() < self.autosave_every) {
            return;
        }
        let draft = Draft {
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

    /// The writer's answers: saves confirmed, failures said in the status bar.
    pub(super) fn receive(&mut self, ws: &mut Workspace) {
        let Some(writer) = &mut self.writer else {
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
                    if let Some(m) = self.mark.as_mut().filter(|m| m.token == token) {
                        m.saved_at = Some(saved_at);
                    }
                }
                Written::Discarded => {}
                Written::Stopped { error } => {
                    // What was sent and not confirmed stays in memory (`in_flight`).
                    ws.say(format!("drafts are no longer saved: {error}"), true);
                }
                Written::Failed { token, error } => {
                    // Kept in memory (pending or not) until a later save succeeds.
                    if let Some(f) = self.in_flight.get_mut(&token) {
                        f.pending = f.pending.saturating_sub(1);
                    }
                    ws.say(format!("draft of {token} not saved: {error}"), true);
                }
            }
        }
    }

    /// The user's unsubmitted draft of `token`, if one was left (after a crash, a kill or
    /// a move to another sample) and not just discarded, with a notice saying so. A draft
    /// that cannot be used is left on disk and said why.
    pub(super) fn restore(
        &mut self,
        ws: &mut Workspace,
        token: &str,
        size: [u32; 2],
        latest: Option<u32>,
    ) -> Option<Draft> {
        if self.discarded.take_if(|t| t == token).is_some() {
            return None;
        }
        let in_memory = self.in_flight.get(token).map(|f| f.draft.clone());
        let draft = match in_memory
            .map(|d| Ok(Some(d)))
            .unwrap_or_else(|| self.store.load(token))
        {
            Ok(d) => d?,
            Err(e) => {
                ws.say(
                    format!("your draft of {token} cannot be restored: {e}"),
                    true,
                );
                return None;
            }
        };
        if [draft.mask.width(), draft.mask.height()] != size {
            ws.say(
                format!(
                    "your draft of {token} is {} x {} but the image is {} x {}; not restored",
                    draft.mask.width(),
                    draft.mask.height(),
                    size[0],
                    size[1]
                ),
                true,
            );
            return None;
        }
        let newer = match (latest, draft.base_revision) {
            (Some(l), Some(b)) if l > b => format!("; revision {l} was submitted since"),
            (Some(l), None) => format!("; revision {l} was submitted since"),
            _ => String::new(),
        };
        ws.say(
            format!(
                "restored your unsubmitted draft of {token} (saved {}){newer}",
                short_time(&draft.saved_at)
            ),
            false,
        );
        Some(draft)
    }

    /// Deletes the draft of `token`; the reload that follows starts from its latest
    /// revision.
    pub(super) fn discard(&mut self, token: &str) {
        if let Some(writer) = &self.writer {
            writer.discard(token);
        }
        self.in_flight.remove(token);
        self.discarded = Some(token.to_string());
        self.mark = None;
    }

    /// `token` was submitted with `edits` edits: its draft is deleted, and the edits count
    /// as saved.
    pub(super) fn submitted(&mut self, token: &str, edits: u64) {
        if let Some(writer) = &self.writer {
            writer.discard(token);
        }
        self.in_flight.remove(token);
        if let Some(m) = self.mark.as_mut().filter(|m| m.token == token) {
            m.sent_edits = edits;
            m.saved_at = None;
        }
    }

    /// Waits until the writer has written everything sent (on exit).
    pub(super) fn flush(&mut self) {
        if let Some(writer) = &mut self.writer {
            writer.flush();
        }
    }
}
