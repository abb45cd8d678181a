//! A project's workflow, open for one user: the folded state of every log, and the write
//! path (mask file first, then one fsync'd event line) through the rules.
//!
//! One concept a file: this one holds `Workflow` (opening as a user, what it holds and
//! shows); `read.rs` the read path (logs read and parsed in parallel, folded in order);
//! `write.rs` the write API (the rules first, then the event signed and appended, and
//! folded); `keys.rs` the user's signing key (found, made, registered, rotated);
//! `messages.rs` the one-line texts for people (what `regseg verify` would explain,
//! untrusted events, how much of the history is signed).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use ed25519_dalek::SigningKey;

use regseg_core::category::Category;
use regseg_core::mask_store::MaskStore;
use regseg_core::names;
use regseg_core::project::{Project, Role, Settings};
use regseg_core::sample_state::SampleState;

use crate::error::WorkflowError;
use crate::event::Event;
use crate::fold::Journal;
use crate::keystore::KeyStore;
use crate::lines::ReadLines;
use crate::log::{LogCursor, LogProblem, LogWriter, OpenedLog, log_path};
use crate::sigcache::VerifiedCache;
use crate::sign;
use crate::state::WorkflowState;

mod keys;
mod messages;
mod read;
mod write;

pub struct Workflow {
    events_dir: PathBuf,
    masks: MaskStore,
    /// Sample token -> the category suggested at import.
    known: HashMap<String, Category>,
    initial_roster: BTreeMap<String, BTreeSet<Role>>,
    initial_settings: Settings,
    cursors: BTreeMap<PathBuf, LogCursor>,
    events: Vec<Event>,
    state: WorkflowState,
    problems: Vec<LogProblem>,
    torn: BTreeMap<PathBuf, LogProblem>,
    /// Files in `events/` that were not read at all (a link, a special file, a name
    /// outside the user-name grammar), reported once each.
    unread: BTreeMap<PathBuf, LogProblem>,
    /// Counted events where a log's hash chain or seq breaks.
    chain_breaks: Vec<LogProblem>,
    /// Sample token -> image size, where known: pins must lie on the image.
    sizes: HashMap<String, [u32; 2]>,
    user: Option<String>,
    writer: Option<LogWriter>,
    /// What this project's lines are signed for (`sign::project_id`).
    project_id: [u8; 32],
    /// Where the user's secret keys are.
    keys: KeyStore,
    /// The key the user signs with, once known (at the first write).
    signer: Option<SigningKey>,
    /// Every counted event's line, by user and seq.
    lines: ReadLines,
    /// Signatures already verified (line hash, key): this session's and, read from the
    /// data home, earlier sessions' (`sigcache.rs`).
    checked: VerifiedCache,
    /// The last events folded, to take back when others' events land just before them.
    journal: Journal,
    /// The state as the user may see it, where it differs from the folded one (gold
    /// samples and traps served, marks of gold taken out: `view.rs`).
    view: Option<crate::view::ViewerState>,
}

/// How many of the last folded events a refresh can take back (see [`Journal`]).
const JOURNAL: usize = 4096;

impl Workflow {
    /// Opens the project's workflow. With a user, takes that user's log lock; if another
    /// process holds it, the workflow opens read-only ([`Workflow::read_only`] says why).
    pub fn open(project: &Project, user: Option<&str>) -> Result<Workflow, WorkflowError> {
        Workflow::open_with_keys(project, user, KeyStore::default_location()?)
    }

    /// [`open`](Self::open), with the user's secret keys in `keys` (tests, several
    /// identities on one machine) instead of the data home's.
    pub fn open_with_keys(
        project: &Project,
        user: Option<&str>,
        keys: KeyStore,
    ) -> Result<Workflow, WorkflowError> {
        let events_dir = project.events_dir();
        let initial_roster: BTreeMap<String, BTreeSet<Role>> = project
            .file
            .roster
            .iter()
            .map(|m| (m.name.clone(), m.roles.iter().copied().collect()))
            .collect();
        let initial_settings = project.file.settings.clone();
        let project_id = sign::project_id(&project.file.name, &project.file.created);
        let checked = VerifiedCache::deferred(&keys.verified_dir(), project_id);
        let mut wf = Workflow {
            events_dir,
            masks: project.masks(),
            known: project
                .samples()
                .iter()
                .map(|s| (s.token.clone(), s.suggested_category))
                .collect(),
            state: WorkflowState::new(initial_roster.clone(), initial_settings.clone()),
            initial_roster,
            initial_settings,
            cursors: BTreeMap::new(),
            events: Vec::new(),
            problems: Vec::new(),
            torn: BTreeMap::new(),
            unread: BTreeMap::new(),
            chain_breaks: Vec::new(),
            sizes: project
                .samples()
                .iter()
                .filter_map(|s| Some((s.token.clone(), s.image_size?)))
                .collect(),
            user: user.map(str::to_string),
            writer: None,
            project_id,
            keys,
            signer: None,
            lines: ReadLines::default(),
            checked,
            journal: Journal::new(JOURNAL),
            view: None,
        };
        wf.refresh()?;
        // Only a roster member gets a log (and its lock); others stay readers. A name
        // outside the grammar is never a roster member (roster events check it too).
        if let Some(u) =
            user.filter(|u| wf.state.roster.contains_key(*u) && names::check_user(u).is_ok())
        {
            if let OpenedLog::Writer(w) = LogWriter::open(&wf.events_dir, u)? {
                wf.writer = Some(w);
            }
            // The writer may have cut a torn tail off its log (after the last complete line,
            // where our cursor stands), or the previous owner may have finished a line:
            // an incremental read settles both.
            wf.refresh()?;
        }
        Ok(wf)
    }

    /// The state as the user sees it: for a maintainer the folded state; for anyone
    /// else, gold samples and traps served and every mark of gold taken out (`view.rs`).
    pub fn state(&self) -> &WorkflowState {
        self.view.as_ref().map_or(&self.state, |v| &v.state)
    }

    /// The folded state as it is, gold records included: for the quality report, the
    /// progress counts and exports, which must not depend on who looks.
    pub fn true_state(&self) -> &WorkflowState {
        &self.state
    }

    /// The gold samples served to the user (an annotator), in the order their queue
    /// places them (`view::place_gold`).
    pub fn served_gold(&self) -> &[String] {
        self.view.as_ref().map_or(&[], |v| &v.served_gold)
    }

    /// The samples whose review trap the user (a reviewer) is shown.
    pub fn served_traps(&self) -> &[String] {
        self.view.as_ref().map_or(&[], |v| &v.served_traps)
    }

    /// All events in the total order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The events the user may see, in the total order: all of them for a maintainer;
    /// for anyone else, none of the `gold` and `trap` events, attempts and trap votes.
    pub fn visible_events(&self) -> Vec<&Event> {
        if self.view.is_none() {
            return self.events.iter().collect();
        }
        let hidden = crate::gold::hidden_events(&self.state);
        self.events
            .iter()
            .filter(|e| !hidden.contains(e.id().as_str()))
            .collect()
    }

    /// Builds the user's view again after the folded state changed.
    fn rebuild_view(&mut self) {
        let done = self
            .state
            .samples
            .values()
            .filter(|f| matches!(f.state, SampleState::InReview | SampleState::Accepted))
            .count();
        let todo = self.known.len().saturating_sub(done);
        self.view = crate::view::for_viewer(&self.state, todo, self.user.as_deref());
    }

    pub fn user(&self) -> Option<&str> {
        self.user.as_deref()
    }

    pub fn masks(&self) -> &MaskStore {
        &self.masks
    }

    /// Lines that were not counted: broken lines, torn last lines, and files not read.
    pub fn problems(&self) -> Vec<&LogProblem> {
        self.problems
            .iter()
            .chain(self.torn.values())
            .chain(self.unread.values())
            .collect()
    }

    /// The verified-signature cache (`sigcache.rs`): what it held when read, what this
    /// session verified, why a file that was there was not used.
    pub fn signature_cache(&self) -> &VerifiedCache {
        &self.checked
    }

    /// Counted events where a log's hash chain or seq breaks (see `regseg verify`).
    pub fn chain_breaks(&self) -> &[LogProblem] {
        &self.chain_breaks
    }

    /// Why this workflow cannot write, if it cannot.
    pub fn read_only(&self) -> Option<WorkflowError> {
        match (&self.user, &self.writer) {
            (None, _) => Some(WorkflowError::NoUser),
            (Some(u), None) if names::check_user(u).is_err() => {
                names::check_user(u).err().map(WorkflowError::from)
            }
            (Some(u), None) if !self.state.roster.contains_key(u) => {
                Some(WorkflowError::NotAMember { user: u.clone() })
            }
            (Some(u), None) => Some(WorkflowError::ReadOnly {
                user: u.clone(),
                path: log_path(&self.events_dir, u),
            }),
            (Some(_), Some(_)) => None,
        }
    }

    /// The category a sample has now: the last override, else the suggestion.
    pub fn category_of(&self, token: &str) -> Option<Category> {
        let suggested = *self.known.get(token)?;
        Some(
            self.state
                .sample(token)
                .and_then(|f| f.category_override())
                .unwrap_or(suggested),
        )
    }

    /// Where `user`'s counted event `seq` is: its log and line.
    pub fn line_of(&self, user: &str, seq: u64) -> Option<(&Path, usize)> {
        let l = self.lines.get(user, seq)?;
        Some((&l.file, l.line))
    }
}
