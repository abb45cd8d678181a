//! `regseg verify`: every log's hash chain and sequence, every referenced mask and its
//! hash. A break names the file and line.

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::core::mask_store::sha256_hex;
use crate::core::project::Project;

use super::event::{EVENT_VERSION, Event, EventKind, GENESIS};
use super::log::{log_user, quarantine_path};
use super::store::Workflow;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    pub file: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}: line {l}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct VerifyReport {
    pub logs: usize,
    pub events: usize,
    pub masks_checked: usize,
    /// Anything that means data was changed, lost or is missing: exit code 1.
    pub breaks: Vec<Finding>,
    /// Worth knowing, nothing lost: torn last lines, quarantined lines, events the
    /// rules did not let count.
    pub warnings: Vec<Finding>,
}

impl VerifyReport {
    pub fn is_clean(&self) -> bool {
        self.breaks.is_empty()
    }

    pub fn to_text(&self) -> String {
        let mut s = format!(
            "{} logs, {} events, {} mask files checked: {}\n",
            self.logs,
            self.events,
            self.masks_checked,
            if self.is_clean() {
                "no breaks"
            } else {
                "BROKEN"
            }
        );
        for b in &self.breaks {
            s += &format!("break: {b}\n");
        }
        for w in &self.warnings {
            s += &format!("warning: {w}\n");
        }
        s
    }
}

fn finding(file: &Path, line: Option<usize>, message: impl Into<String>) -> Finding {
    Finding {
        file: file.display().to_string(),
        line,
        message: message.into(),
    }
}

/// Checks every log in `events/` and every mask the events name.
pub fn verify(project: &Project) -> VerifyReport {
    let mut report = VerifyReport::default();
    let dir = project.events_dir();
    let mut logs: Vec<PathBuf> = fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    logs.sort();
    let mut masks: Vec<(String, PathBuf, usize)> = Vec::new();
    for path in &logs {
        let Some(user) = log_user(path) else { continue };
        report.logs += 1;
        let bytes = match fs::read(path) {
            Ok(b) => b,
            Err(e) => {
                report
                    .breaks
                    .push(finding(path, None, format!("cannot read: {e}")));
                continue;
            }
        };
        let quarantined = fs::read(quarantine_path(path)).unwrap_or_default();
        let quarantined: HashSet<&[u8]> = quarantined
            .split(|&b| b == b'\n')
            .filter(|l| !l.is_empty())
            .collect();
        let mut prev_hash = GENESIS.to_string();
        let mut expected_seq = 1u64;
        let mut start = 0usize;
        let mut line_no = 0usize;
        while start < bytes.len() {
            line_no += 1;
            let Some(nl) = bytes[start..].iter().position(|&b| b == b'\n') else {
                let tail = &bytes[start..];
                let q = if quarantined.contains(tail) {
                    "quarantined"
                } else {
                    "it is quarantined when its user next opens the project"
                };
                report.warnings.push(finding(
                    path,
                    Some(line_no),
                    format!(
                        "torn last line ({} bytes, no newline; a crash cut it): not counted; {q}",
                        tail.len()
                    ),
                ));
                break;
            };
            let line = &bytes[start..start + nl];
            start += nl + 1;
            let hash = sha256_hex(line);
            match serde_json::from_slice::<Event>(line) {
                Err(e) => {
                    report.breaks.push(finding(
                        path,
                        Some(line_no),
                        format!("not a valid event: {e}"),
                    ));
                }
                Ok(ev) => {
                    report.events += 1;
                    if ev.v > EVENT_VERSION {
                        report.breaks.push(finding(
                            path,
                            Some(line_no),
                            format!(
                                "event version {} is newer than this regseg's ({EVENT_VERSION})",
                                ev.v
                            ),
                        ));
                    }
                    if ev.user != user {
                        report.breaks.push(finding(
                            path,
                            Some(line_no),
                            format!(
                                "event by {:?} in {user}'s log; only {user} writes this file",
                                ev.user
                            ),
                        ));
                    }
                    if ev.seq != expected_seq {
                        report.breaks.push(finding(
                            path,
                            Some(line_no),
                            format!("seq {} where {expected_seq} was expected (an event is missing or repeated)", ev.seq),
                        ));
                    }
                    if ev.prev != prev_hash {
                        report.breaks.push(finding(
                            path,
                            Some(line_no),
                            "hash chain broken: prev does not match the previous line (a line was changed, removed or inserted)",
                        ));
                    }
                    expected_seq = ev.seq + 1;
                    if let EventKind::Submit { mask, .. } = &ev.kind {
                        masks.push((mask.clone(), path.clone(), line_no));
                    }
                }
            }
            prev_hash = hash;
        }
        if !quarantined.is_empty() {
            report.warnings.push(finding(
                &quarantine_path(path),
                None,
                format!(
                    "{} quarantined line(s) kept for inspection",
                    quarantined.len()
                ),
            ));
        }
    }
    let store = project.masks();
    let mut seen = HashSet::new();
    for (hash, log, line) in masks {
        if !seen.insert(hash.clone()) {
            continue;
        }
        report.masks_checked += 1;
        let Ok(path) = store.path_of(&hash) else {
            report.breaks.push(finding(
                &log,
                Some(line),
                format!("mask {hash:?} is not a SHA-256 name"),
            ));
            continue;
        };
        match fs::read(&path) {
            Err(e) => report.breaks.push(finding(
                &log,
                Some(line),
                format!("mask {} is missing ({e})", path.display()),
            )),
            Ok(bytes) if sha256_hex(&bytes) != hash => report.breaks.push(finding(
                &path,
                None,
                format!(
                    "content does not match its name (referenced at {}:{line})",
                    log.display()
                ),
            )),
            Ok(_) => {}
        }
    }
    if let Ok(wf) = Workflow::open(project, None) {
        for ig in &wf.state().ignored {
            report.warnings.push(finding(
                &dir,
                None,
                format!("event {} does not count: {}", ig.event, ig.reason),
            ));
        }
    }
    report
}
