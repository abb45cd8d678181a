//! A project's workflow, open for one user: the folded state of every log, and the write
//! path (mask file first, then one fsync'd event line) through the rules.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs;
use std::path::PathBuf;

use crate::core::category::Category;
use crate::core::mask::Mask;
use crate::core::mask_store::MaskStore;
use crate::core::names;
use crate::core::project::{Project, Role, Settings};

use super::error::WorkflowError;
use super::event::{Event, EventKind, Pin, Scribble, Source, Verdict};
use super::fold::{apply, fold, sort_events};
use super::log::{
    CLOCK_SLACK, LogCursor, LogProblem, LogWriter, OpenedLog, log_path, log_user, read_from,
};
use super::rules::{self, Landing};
use super::state::WorkflowState;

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
}

impl Workflow {
    /// Opens the project's workflow. With a user, takes that user's log lock; if another
    /// process holds it, the workflow opens read-only ([`Workflow::read_only`] says why).
    pub fn open(project: &Project, user: Option<&str>) -> Result<Workflow, WorkflowError> {
        let events_dir = project.events_dir();
        let initial_roster: BTreeMap<String, BTreeSet<Role>> = project
            .file
            .roster
            .iter()
            .map(|m| (m.name.clone(), m.roles.iter().copied().collect()))
            .collect();
        let initial_settings = project.file.settings.clone();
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

    pub fn state(&self) -> &WorkflowState {
        &self.state
    }
    /// All events in the total order.
    pub fn events(&self) -> &[Event] {
        &self.events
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
        if !self.state.ignored.is_empty() {
            parts.push(format!(
                "{} event(s) refused by the rules",
                self.state.ignored.len()
            ));
        }
        (!parts.is_empty()).then(|| {
            format!(
                "{}; run `regseg verify` for each with its file and line",
                parts.join(", ")
            )
        })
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
        let mut reads = Vec::new();
        for path in logs {
            let cursor = self.cursors.get(&path).cloned().unwrap_or_default();
            match read_from(&path, &cursor) {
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
            for (e, line) in read.events.into_iter().zip(read.lines) {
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
                fresh.push(e);
            }
        }
        if fresh.is_empty() {
            return Ok(());
        }
        sort_events(&mut fresh);
        let known = &self.known;
        let is_known = |t: &str| known.contains_key(t);
        let appends_at_end = match (self.events.last(), fresh.first()) {
            (Some(last), Some(first)) => first.order_key() > last.order_key(),
            _ => true,
        };
        if appends_at_end {
            fold(&mut self.state, &is_known, &fresh);
            self.events.extend(fresh);
        } else {
            // Someone's events belong before ours in the order: fold everything again.
            self.events.extend(fresh);
            sort_events(&mut self.events);
            self.state =
                WorkflowState::new(self.initial_roster.clone(), self.initial_settings.clone());
            fold(&mut self.state, &is_known, &self.events);
        }
        Ok(())
    }

    /// The write path: refresh, check the rules, append, fold.
    fn write(&mut self, kind: EventKind) -> Result<Event, WorkflowError> {
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        self.refresh()?;
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        let known = &self.known;
        let is_known = |t: &str| known.contains_key(t);
        match rules::check(&self.state, &is_known, &user, &kind)? {
            Landing::Apply => {}
            Landing::LateVote | Landing::VoteOnConflict => {
                return Err(late_vote_error(&self.state, &kind));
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
        // Counted clocks are bounded by the lines on disk (see `refresh`): no overflow.
        let clock =
            self.state
                .max_clock
                .checked_add(1)
                .ok_or_else(|| WorkflowError::ClockExhausted {
                    clock: self.state.max_clock,
                    event: self
                        .events
                        .iter()
                        .find(|e| e.clock == self.state.max_clock)
                        .map(|e| e.id())
                        .unwrap_or_default(),
                })?;
        let time = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        let writer = self.writer.as_mut().ok_or(WorkflowError::NoUser)?;
        let event = writer.append(&user, clock, time, kind)?;
        self.cursors
            .insert(writer.path().to_path_buf(), writer.cursor().clone());
        apply(&mut self.state, &is_known, &event);
        self.events.push(event.clone());
        Ok(event)
    }

    fn next_revision(&self, sample: &str) -> u32 {
        self.state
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
    /// by the current user, when the sample accepts a submit again.
    pub fn adopt_conflict(
        &mut self,
        sample: &str,
        conflict_event: &str,
    ) -> Result<Event, WorkflowError> {
        let conflict = self
            .state
            .sample(sample)
            .and_then(|f| f.conflicts.iter().find(|c| c.event == conflict_event))
            .cloned()
            .ok_or_else(|| WorkflowError::NoSuchConflict {
                sample: sample.into(),
                event: conflict_event.into(),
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
        let of = self
            .state
            .sample(sample)
            .and_then(|f| f.revisions.iter().find(|r| r.number == revision))
            .map(|r| r.event.clone());
        self.write(EventKind::Vote {
            sample: sample.into(),
            revision,
            of,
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
