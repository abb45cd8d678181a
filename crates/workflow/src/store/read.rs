//! The read path: what was appended to any log since the last look, read and parsed in
//! parallel, checked against the clock bound, and folded in the total order (at the end,
//! after a journaled rewind, or all over again).

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use regseg_core::names;

use crate::error::WorkflowError;
use crate::event::Event;
use crate::fold::{fold_journaled, sort_events};
use crate::lines::{LineAt, LineSigs, preverify};
use crate::log::{CLOCK_SLACK, LogProblem, log_user, read_from};
use crate::state::WorkflowState;

use super::Workflow;

impl Workflow {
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
}
