//! A project's workflow, open for one user: the folded state of every log, and the write
//! path (mask file first, then one fsync'd event line) through the rules.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ed25519_dalek::SigningKey;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_store::MaskStore;
use regseg_core::names;
use regseg_core::project::{Project, Role, Settings};
use regseg_core::sample_state::SampleState;

use super::capped_lines::MAX_LINE;
use super::error::WorkflowError;
use super::event::{Event, EventKind, Pin, Scribble, Source, Verdict};
use super::fold::{Journal, apply_signed, fold_journaled, sort_events};
use super::keystore::KeyStore;
use super::lines::{LineAt, LineSigs, ReadLines, preverify};
use super::log::{
    CLOCK_SLACK, LogCursor, LogProblem, LogWriter, OpenedLog, log_path, log_user, read_from,
};
use super::rules::{self, Landing};
use super::sigcache::VerifiedCache;
use super::sign;
use super::state::{KeyState, Refusal, WorkflowState};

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
    view: Option<super::view::ViewerState>,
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
        let hidden = super::gold::hidden_events(&self.state);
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
        self.view = super::view::for_viewer(&self.state, todo, self.user.as_deref());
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

    /// One line for people about what `regseg verify` would explain: lines not counted,
    /// chain breaks, events the rules refused. `None` when there is nothing to say.
    pub fn integrity_hint(&self) -> Option<String> {
        let mut parts = Vec::new();
        let problems = self.problems().len();
        if problems > 0 {
            parts.push(format!("{problems} log line(s) or file(s) not counted"));
        }
        if !self.chain_breaks.is_empty() {
            parts.push(format!(
                "{} hash-chain break(s) (lines changed, removed or inserted)",
                self.chain_breaks.len()
            ));
        }
        let refused = |r: Refusal| self.state.ignored.iter().filter(|i| i.refusal == r).count();
        if refused(Refusal::Signature) > 0 {
            parts.push(format!(
                "{} event(s) refused: signature missing, wrong or made with another user's key",
                refused(Refusal::Signature)
            ));
        }
        if refused(Refusal::OtherMask) > 0 {
            parts.push(format!(
                "{} vote(s) not counted: they judged another mask than the counted revision's",
                refused(Refusal::OtherMask)
            ));
        }
        if refused(Refusal::Rule) > 0 {
            parts.push(format!(
                "{} event(s) refused by the rules",
                refused(Refusal::Rule)
            ));
        }
        let hint = (!parts.is_empty()).then(|| {
            format!(
                "{}; run `regseg verify` for each with its file and line",
                parts.join(", ")
            )
        });
        // A cache file that was there and not used (tampered, foreign, oversized): said,
        // though nothing is lost (every signature is checked again, the file rewritten).
        let cache = self.checked.refused().map(|why| {
            format!("the verified-signature cache was not used ({why}); every signature was checked again")
        });
        match (hint, cache) {
            (Some(h), Some(c)) => Some(format!("{h}; {c}")),
            (h, c) => h.or(c),
        }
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

    /// Reads what was appended to any log since the last look and folds it in.
    pub fn refresh(&mut self) -> Result<(), WorkflowError> {
        let mut logs: Vec<PathBuf> = match fs::read_dir(&self.events_dir) {
            Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(WorkflowError::io(&self.events_dir, e)),
        };
        logs.retain(|p| {
            if log_user(p).is_some() {
                return true;
            }
            let is_log = p.extension().is_some_and(|x| x == "jsonl");
            if is_log && !self.unread.contains_key(p) {
                let name = p.file_name().unwrap_or_default().to_string_lossy();
                let why = names::check_user(name.strip_suffix(".jsonl").unwrap_or(&name))
                    .err()
                    .map(|e| e.to_string())
                    .unwrap_or_default();
                self.unread.insert(
                    p.clone(),
                    LogProblem {
                        file: p.clone(),
                        line: 0,
                        message: format!(
                            "not read: its name is not <user>.jsonl for a valid user name ({why})"
                        ),
                        torn: false,
                    },
                );
            }
            false
        });
        logs.sort();
        // Logs are read and parsed in parallel (the bulk of a first open), then taken in
        // name order as before.
        let cursors = &self.cursors;
        let results: Vec<_> = {
            use rayon::prelude::*;
            logs.into_par_iter()
                .map(|path| {
                    let cursor = cursors.get(&path).cloned().unwrap_or_default();
                    let read = read_from(&path, &cursor);
                    (path, read)
                })
                .collect()
        };
        let mut reads = Vec::new();
        for (path, read) in results {
            match read {
                Ok(read) => reads.push((path, read)),
                Err(WorkflowError::UnsafeLog { why, .. }) => {
                    self.unread.entry(path.clone()).or_insert(LogProblem {
                        file: path,
                        line: 0,
                        message: format!("not read: {why}; events in it do not count"),
                        torn: false,
                    });
                }
                Err(e) => return Err(e),
            }
        }
        // An honest clock never exceeds the number of lines in all logs (see CLOCK_SLACK).
        let total_lines: u64 = self
            .cursors
            .iter()
            .filter(|(p, _)| !reads.iter().any(|(r, _)| r == *p))
            .map(|(_, c)| c.lines as u64)
            .chain(reads.iter().map(|(_, r)| r.cursor.lines as u64))
            .sum();
        let clock_limit = total_lines + CLOCK_SLACK;
        let mut fresh = Vec::new();
        for (path, read) in reads {
            self.torn.remove(&path);
            for p in read.problems {
                if p.torn {
                    self.torn.insert(path.clone(), p);
                } else {
                    // Only the log's owner copies it to quarantine (when it opens the log),
                    // so reading a project never writes to it.
                    self.problems.push(p);
                }
            }
            self.cursors.insert(path.clone(), read.cursor);
            self.chain_breaks.extend(read.chain_breaks);
            let file: Arc<Path> = Arc::from(path.as_path());
            let lines = read.lines.into_iter().zip(read.sigs).zip(read.hashes);
            for (e, ((line, sig), hash)) in read.events.into_iter().zip(lines) {
                if e.clock > clock_limit {
                    self.problems.push(LogProblem {
                        file: path.clone(),
                        line,
                        message: format!(
                            "clock {} is beyond what the project's {total_lines} log lines can reach (a hand-made line?); not counted",
                            e.clock
                        ),
                        torn: false,
                    });
                    continue;
                }
                self.lines.insert(
                    &e.user,
                    e.seq,
                    LineAt {
                        file: Arc::clone(&file),
                        line,
                        sig,
                        hash,
                    },
                );
                fresh.push(e);
            }
        }
        if fresh.is_empty() {
            return Ok(());
        }
        sort_events(&mut fresh);
        let appends_at_end = match (self.events.last(), fresh.first()) {
            (Some(last), Some(first)) => first.order_key() > last.order_key(),
            _ => true,
        };
        let rewind = if appends_at_end {
            None
        } else {
            self.rewind_point(&fresh)
        };
        let known = &self.known;
        let is_known = |t: &str| known.contains_key(t);
        if appends_at_end {
            let keys = self
                .state
                .signing
                .keys
                .iter()
                .filter_map(|(u, k)| Some((u.clone(), *k.active()?)))
                .collect();
            preverify(
                &self.project_id,
                &self.lines,
                &mut self.checked,
                &fresh,
                keys,
            );
            let mut sigs = LineSigs {
                project: &self.project_id,
                lines: &self.lines,
                checked: &mut self.checked,
            };
            fold_journaled(
                &mut self.state,
                &is_known,
                &fresh,
                &mut sigs,
                &mut self.journal,
            );
            self.events.extend(fresh);
        } else if let Some(at) = rewind {
            // Someone's events belong a little before ours in the order: take back the
            // events after them and fold from there.
            let mut tail = self.events.split_off(at);
            tail.extend(fresh);
            sort_events(&mut tail);
            let keys = self
                .state
                .signing
                .keys
                .iter()
                .filter_map(|(u, k)| Some((u.clone(), *k.active()?)))
                .collect();
            preverify(
                &self.project_id,
                &self.lines,
                &mut self.checked,
                &tail,
                keys,
            );
            let mut sigs = LineSigs {
                project: &self.project_id,
                lines: &self.lines,
                checked: &mut self.checked,
            };
            fold_journaled(
                &mut self.state,
                &is_known,
                &tail,
                &mut sigs,
                &mut self.journal,
            );
            self.events.extend(tail);
        } else {
            // Someone's events belong before ours in the order: fold everything again.
            self.events.extend(fresh);
            sort_events(&mut self.events);
            preverify(
                &self.project_id,
                &self.lines,
                &mut self.checked,
                &self.events,
                HashMap::new(),
            );
            self.state =
                WorkflowState::new(self.initial_roster.clone(), self.initial_settings.clone());
            let mut sigs = LineSigs {
                project: &self.project_id,
                lines: &self.lines,
                checked: &mut self.checked,
            };
            self.journal.clear();
            fold_journaled(
                &mut self.state,
                &is_known,
                &self.events,
                &mut sigs,
                &mut self.journal,
            );
        }
        self.checked.save_if_worth_it();
        self.rebuild_view();
        Ok(())
    }

    /// Where the events `fresh` (sorted) go among the folded ones, if the journal can take
    /// the folded events after that point back (it then has).
    fn rewind_point(&mut self, fresh: &[Event]) -> Option<usize> {
        let first = fresh.first()?.order_key();
        let at = self.events.partition_point(|e| e.order_key() < first);
        let back = self.events.len() - at;
        self.journal.undo(&mut self.state, back).then_some(at)
    }

    /// Where `user`'s counted event `seq` is: its log and line.
    pub fn line_of(&self, user: &str, seq: u64) -> Option<(&Path, usize)> {
        let l = self.lines.get(user, seq)?;
        Some((&l.file, l.line))
    }

    /// The key `user` signs with in this project: the one the roster holds for them (its
    /// secret from the key store), or, where they have none yet, the store's current key
    /// (made now if there is none), which a `key` event registers before their next event.
    /// `Ok(true)`: that registration is still to be written.
    fn ensure_signer(&mut self, user: &str) -> Result<bool, WorkflowError> {
        match self.state.signing.keys.get(user) {
            Some(KeyState::Revoked) => Err(WorkflowError::KeyRevoked { user: user.into() }),
            Some(KeyState::Active(k)) => {
                let k = *k;
                if self.signer.as_ref().map(|s| s.verifying_key().to_bytes()) != Some(k) {
                    self.signer = Some(self.keys.find(user, &k)?.ok_or_else(|| {
                        let ours = self
                            .keys
                            .keys(user)
                            .ok()
                            .and_then(|ks| ks.into_iter().find(|(_, r)| !r))
                            .map(|(s, _)| sign::key_hex(&s.verifying_key()))
                            .unwrap_or_else(|| "(none yet)".into());
                        WorkflowError::ForeignKey {
                            user: user.into(),
                            registered: sign::fingerprint(&k),
                            ours,
                            dir: self.keys.dir().join(user),
                        }
                    })?);
                }
                Ok(false)
            }
            None => {
                self.signer = Some(self.keys.current_or_new(user)?);
                Ok(true)
            }
        }
    }

    /// The public key (hex) this user signs with here, making one if there is none.
    pub fn signing_key_hex(&mut self) -> Result<String, WorkflowError> {
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        self.ensure_signer(&user)?;
        Ok(self
            .signer
            .as_ref()
            .map(|s| sign::key_hex(&s.verifying_key()))
            .unwrap_or_default())
    }

    /// One line for people when events were refused for their signature or for judging
    /// another mask (what the app's status bar says on opening); `None` otherwise.
    pub fn untrusted_hint(&self) -> Option<String> {
        let n = self
            .state
            .ignored
            .iter()
            .filter(|i| i.refusal != Refusal::Rule)
            .count();
        (n > 0).then(|| {
            format!(
                "{n} event(s) not counted: a missing, wrong or foreign signature, or a vote on another mask; run `regseg verify` for each with its file and line"
            )
        })
    }

    /// One line for people about signatures: how much of the history nothing proves
    /// (unsigned lines from before signing), or `None` when every counted line is signed.
    pub fn signing_note(&self) -> Option<String> {
        let s = &self.state.signing;
        if s.unsigned == 0 {
            return None;
        }
        Some(match &s.since {
            None => format!(
                "unsigned project: its {} event(s) carry no signature (written before regseg signed events), so nothing proves who wrote them; signing starts with the next event",
                s.unsigned
            ),
            Some(since) => format!(
                "{} unsigned event(s) from before signing started (at {since}) are unverified; {} signed event(s) verified",
                s.unsigned, s.verified
            ),
        })
    }

    /// The write path: refresh, check the rules, register the user's key if the roster
    /// has none for them, append (signed), fold.
    pub(super) fn write(&mut self, kind: EventKind) -> Result<Event, WorkflowError> {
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
    fn write_one(&mut self, user: &str, kind: EventKind) -> Result<Event, WorkflowError> {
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
    fn next_clock(&self) -> Result<u64, WorkflowError> {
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

    /// Rotates the user's signing key: a new key is made and stored, a `key` event
    /// signed by the old key registers it, and the old key is kept as retired.
    pub fn rotate_key(&mut self) -> Result<Event, WorkflowError> {
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        self.refresh()?;
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        if self.ensure_signer(&user)? {
            // No key registered yet: register one first, then rotate it.
            self.write(EventKind::Key {
                member: user.clone(),
                public: self
                    .signer
                    .as_ref()
                    .map(|s| sign::key_hex(&s.verifying_key())),
            })?;
        }
        let old = self
            .signer
            .as_ref()
            .map(|s| s.verifying_key().to_bytes())
            .ok_or(WorkflowError::NoUser)?;
        // A rotation that could not be written makes no key either.
        self.next_clock()?;
        let new = sign::generate().map_err(|why| WorkflowError::io(self.keys.dir(), why))?;
        self.keys.store(&user, &new)?;
        let event = self.write_one(
            &user,
            EventKind::Key {
                member: user.clone(),
                public: Some(sign::key_hex(&new.verifying_key())),
            },
        )?;
        self.keys.retire(&user, &old)?;
        self.signer = Some(new);
        Ok(event)
    }

    /// Registers (`Some(hex)`) or revokes (`None`) a member's key: the member's own
    /// revocation, or a maintainer's act for anyone.
    pub fn set_key(&mut self, member: &str, public: Option<&str>) -> Result<Event, WorkflowError> {
        self.write(EventKind::Key {
            member: member.into(),
            public: public.map(str::to_string),
        })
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
