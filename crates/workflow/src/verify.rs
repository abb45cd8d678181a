//! `regseg verify`: every log's hash chain and sequence, every referenced mask and its
//! hash. A break names the file and line.

use std::collections::HashSet;
use std::fs;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use regseg_core::confine;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::Project;

use super::capped_lines::{CappedLines, MAX_LINE, Piece};
use super::event::{EVENT_VERSION, Event, EventKind, GENESIS};
use super::log::{
    CLOCK_SLACK, LogCursor, MAX_QUARANTINE, chain_breaks, counts_in_log, log_user, quarantine_path,
};
use super::sign;
use super::state::Refusal;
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

/// The number of lines of a log as the clock bound counts them (its newlines, plus one),
/// in one streaming pass.
fn count_lines(path: &Path) -> std::io::Result<u64> {
    let mut f = fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 1u64;
    loop {
        match f.read(&mut buf) {
            Ok(0) => return Ok(n),
            Ok(k) => n += memchr::memchr_iter(b'\n', &buf[..k]).count() as u64,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// A mask a counted submit names, and where.
struct MaskRef {
    hash: String,
    log: PathBuf,
    line: usize,
}

/// The clock bound: an honest clock never exceeds the number of lines in all logs plus
/// the slack (`log::CLOCK_SLACK`).
struct ClockBound {
    total_lines: u64,
    limit: u64,
}

/// Checks every log in `events/` and every mask the events name.
pub fn verify(project: &Project) -> VerifyReport {
    let mut report = VerifyReport::default();
    let dir = project.events_dir();
    let (logs, total_lines) = logs_to_read(&dir, &mut report);
    let bound = ClockBound {
        total_lines,
        limit: total_lines + CLOCK_SLACK,
    };
    let mut masks = Vec::new();
    for (path, user) in &logs {
        check_log(path, user, &bound, &mut report, &mut masks);
    }
    check_masks(project, masks, &mut report);
    report_refusals(project, &dir, &mut report);
    report
}

/// The logs of `events/` that can be read, with their users, and the number of lines in
/// all of them (one streaming pass each: the clock bound needs it before any is checked).
/// A file that is not a user's log, or cannot be read, is a break.
fn logs_to_read(dir: &Path, report: &mut VerifyReport) -> (Vec<(PathBuf, String)>, u64) {
    let mut logs: Vec<PathBuf> = fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    logs.sort();
    let mut read: Vec<(PathBuf, String)> = Vec::new();
    let mut total_lines = 0u64;
    for path in &logs {
        let Some(user) = log_user(path) else {
            if path.extension().is_some_and(|x| x == "jsonl") {
                report.breaks.push(finding(
                    path,
                    None,
                    "not read: the file name is not <user>.jsonl for a valid user name (letters, digits, '.', '_', '-'); events in it do not count",
                ));
            }
            continue;
        };
        report.logs += 1;
        if let Err(e) = confine::regular_or_absent(path) {
            report.breaks.push(finding(
                path,
                None,
                format!("not read: {}; events in it do not count", e.why),
            ));
            continue;
        }
        match count_lines(path) {
            Ok(n) => {
                total_lines += n;
                read.push((path.clone(), user));
            }
            Err(e) => report
                .breaks
                .push(finding(path, None, format!("cannot read: {e}"))),
        }
    }
    (read, total_lines)
}

/// The quarantined lines of a log by hash (a quarantine file is never held whole).
fn read_quarantine(qpath: &Path, report: &mut VerifyReport) -> HashSet<[u8; 32]> {
    let mut quarantined: HashSet<[u8; 32]> = HashSet::new();
    match confine::regular_or_absent(qpath) {
        Ok(true) if fs::metadata(qpath).is_ok_and(|m| m.len() > MAX_QUARANTINE) => {
            report.warnings.push(finding(
                qpath,
                None,
                format!("larger than {MAX_QUARANTINE} bytes: not read, and nothing more is copied into it"),
            ));
        }
        Ok(true) => {
            if let Ok(f) = fs::File::open(qpath) {
                let f = f.take(MAX_QUARANTINE);
                let mut lines = CappedLines::new(BufReader::new(f), MAX_LINE);
                while let Ok(Some((piece, _))) = lines.next_line() {
                    if let Piece::Line(l) = piece
                        && !l.is_empty()
                    {
                        quarantined.insert(Sha256::digest(l).into());
                    }
                }
            }
        }
        Ok(false) => {}
        Err(e) => {
            report
                .breaks
                .push(finding(qpath, None, format!("not read: {}", e.why)));
        }
    }
    quarantined
}

/// One log being checked line by line: where it is, whose, and what its lines so far left.
struct LogWalk<'a> {
    path: &'a Path,
    user: &'a str,
    bound: &'a ClockBound,
    /// The hash of the line before (the genesis hash before the first).
    prev_hash: String,
    /// What the log's counted lines left (the reader's rule, `log::counts_in_log`): once
    /// a log has a signed line, every later line must be signed, with a clock above the
    /// one before.
    counted: LogCursor,
}

impl LogWalk<'_> {
    /// One event's checks: its version, its clock against the bound, the reader's rule
    /// and the hash chain. A counted submit's mask is kept for [`check_masks`].
    fn event(
        &mut self,
        ev: &Event,
        line: &[u8],
        line_no: usize,
        report: &mut VerifyReport,
        masks: &mut Vec<MaskRef>,
    ) {
        let path = self.path;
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
        if ev.clock > self.bound.limit {
            report.breaks.push(finding(
                path,
                Some(line_no),
                format!(
                    "clock {} is beyond what the project's {} log lines can reach (a hand-made line?): not counted",
                    ev.clock, self.bound.total_lines
                ),
            ));
        }
        let signed = sign::split_line(line).is_signed();
        let counts = counts_in_log(ev, line_no, signed, Some(self.user), &self.counted);
        for why in chain_breaks(
            ev,
            self.prev_hash.as_bytes(),
            self.counted.last_seq,
            counts.is_ok(),
        ) {
            report.breaks.push(finding(path, Some(line_no), why));
        }
        match counts {
            Ok(()) => {
                self.counted.signed |= signed;
                self.counted.last_seq = ev.seq;
                self.counted.last_clock = ev.clock;
                if let EventKind::Submit { mask, .. } = &ev.kind {
                    masks.push(MaskRef {
                        hash: mask.clone(),
                        log: path.to_path_buf(),
                        line: line_no,
                    });
                }
            }
            Err(why) => report.breaks.push(finding(path, Some(line_no), why)),
        }
    }
}

/// A line over the cap: a break, complete or torn.
fn too_long(path: &Path, line_no: usize, len: u64, complete: bool) -> Finding {
    let message = if complete {
        format!(
            "a line of {len} bytes, longer than the {MAX_LINE} a log line may have: not read, not counted"
        )
    } else {
        format!(
            "torn last line of {len} bytes, longer than the {MAX_LINE} a log line may have: not counted; its user's next open cuts it"
        )
    };
    finding(path, Some(line_no), message)
}

/// A torn last line (no newline, not an event): a warning, saying whether it is in
/// quarantine yet.
fn torn_last_line(
    path: &Path,
    line_no: usize,
    line: &[u8],
    quarantined: &HashSet<[u8; 32]>,
) -> Finding {
    let q = if quarantined.contains(&<[u8; 32]>::from(Sha256::digest(line))) {
        "quarantined"
    } else {
        "it is quarantined when its user next opens the project"
    };
    finding(
        path,
        Some(line_no),
        format!(
            "torn last line ({} bytes, no newline; a crash cut it): not counted; {q}",
            line.len()
        ),
    )
}

/// Checks one log: each line in turn (caps, torn tail, parse, the event's checks), then
/// what is said of the file as a whole (CR LF endings, quarantined lines).
fn check_log(
    path: &Path,
    user: &str,
    bound: &ClockBound,
    report: &mut VerifyReport,
    masks: &mut Vec<MaskRef>,
) {
    let quarantined = read_quarantine(&quarantine_path(path), report);
    let file = match fs::File::open(path) {
        Ok(f) => f,
        Err(e) => {
            report
                .breaks
                .push(finding(path, None, format!("cannot read: {e}")));
            return;
        }
    };
    let mut lines = CappedLines::new(BufReader::with_capacity(1 << 16, file), MAX_LINE);
    let mut walk = LogWalk {
        path,
        user,
        bound,
        prev_hash: GENESIS.to_string(),
        counted: LogCursor::default(),
    };
    let mut line_no = 0usize;
    let mut crlf = 0usize;
    loop {
        let (piece, complete) = match lines.next_line() {
            Ok(Some(next)) => next,
            Ok(None) => break,
            Err(e) => {
                report
                    .breaks
                    .push(finding(path, None, format!("cannot read: {e}")));
                break;
            }
        };
        line_no += 1;
        let line = match piece {
            Piece::Line(l) => l,
            Piece::TooLong { len, hash } => {
                report.breaks.push(too_long(path, line_no, len, complete));
                walk.prev_hash = hex::encode(hash);
                continue;
            }
        };
        let parsed = serde_json::from_slice::<Event>(line);
        if !complete && parsed.is_err() {
            report
                .warnings
                .push(torn_last_line(path, line_no, line, &quarantined));
            break;
        }
        if !complete {
            report.warnings.push(finding(
                path,
                Some(line_no),
                "the last line is complete but has no newline: counted; its user's next open adds the newline",
            ));
        }
        if line.ends_with(b"\r") {
            crlf += 1;
        }
        let hash = sha256_hex(line);
        // A blank line is in the chain but holds no event.
        if !line.iter().all(u8::is_ascii_whitespace) {
            match parsed {
                Err(e) => report.breaks.push(finding(
                    path,
                    Some(line_no),
                    format!("not a valid event: {e}"),
                )),
                Ok(ev) => walk.event(&ev, line, line_no, report, masks),
            }
        }
        walk.prev_hash = hash;
    }
    if crlf > 0 {
        report.warnings.push(finding(
            path,
            None,
            format!(
                "{crlf} line(s) end in CR LF: the file's line endings were converted (git `core.autocrlf`?), which changes its bytes and breaks the hash chain; \
                 restore the original bytes (e.g. `git config core.autocrlf false`, then check the file out again; the project's .gitattributes says `* -text`)"
            ),
        ));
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

/// Every mask a counted submit names, once each: a SHA-256 name, present, with content
/// that matches it.
fn check_masks(project: &Project, masks: Vec<MaskRef>, report: &mut VerifyReport) {
    let store = project.masks();
    let mut seen = HashSet::new();
    for MaskRef { hash, log, line } in masks {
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
        match confine::read_regular(&path) {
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
}

/// What the fold did not count, as the workflow opened read-only sees it, and its note
/// on signatures.
fn report_refusals(project: &Project, dir: &Path, report: &mut VerifyReport) {
    let Ok(wf) = Workflow::open(project, None) else {
        return;
    };
    for ig in &wf.state().ignored {
        let (file, line) = match wf.line_of(&ig.user, ig.seq) {
            Some((f, l)) => (f.to_path_buf(), Some(l)),
            None => (dir.to_path_buf(), None),
        };
        let f = finding(
            &file,
            line,
            format!("event {} does not count: {}", ig.event, ig.reason),
        );
        // A bad signature or a vote on a mask nobody here submitted is data that
        // cannot be trusted; a rule refusal is a stale or raced action.
        match ig.refusal {
            Refusal::Signature | Refusal::OtherMask => report.breaks.push(f),
            Refusal::Rule => report.warnings.push(f),
        }
    }
    if let Some(note) = wf.signing_note() {
        report.warnings.push(finding(dir, None, note));
    }
}
