//! Per-user append-only logs: reading (tolerant of torn and broken lines) and the single
//! writer (an OS lock per log, one write + fsync per event).

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::core::atomic_file::sync_dir;
use crate::core::mask_store::sha256_hex;

use super::error::WorkflowError;
use super::event::{EVENT_VERSION, Event, EventKind, GENESIS};

/// A line that could not be used, with where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct LogProblem {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
    /// A last line without its newline: a crash (or a write in progress) cut it.
    pub torn: bool,
}

impl std::fmt::Display for LogProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: line {}: {}",
            self.file.display(),
            self.line,
            self.message
        )
    }
}

/// How far a log has been read: resume from here to read only what was appended.
#[derive(Clone, Debug, Default)]
pub struct LogCursor {
    /// Bytes up to and including the last complete line.
    pub offset: u64,
    pub lines: usize,
    /// SHA-256 of the last complete line (what the next line's `prev` must be).
    pub last_hash: String,
    pub last_seq: u64,
}

/// Events read from one log from a cursor on.
pub struct LogRead {
    pub events: Vec<Event>,
    pub problems: Vec<LogProblem>,
    pub cursor: LogCursor,
    /// Bytes after the last newline (a torn line), if any.
    pub torn_tail: Option<Vec<u8>>,
}

pub fn log_path(events_dir: &Path, user: &str) -> PathBuf {
    events_dir.join(format!("{user}.jsonl"))
}

pub fn quarantine_path(log: &Path) -> PathBuf {
    let mut name = log.file_name().unwrap_or_default().to_os_string();
    name.push(".quarantine");
    log.with_file_name(name)
}

/// The user a log file belongs to (`events/<user>.jsonl`), or `None` for other files.
pub fn log_user(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    name.strip_suffix(".jsonl")
        .filter(|u| !u.is_empty())
        .map(str::to_string)
}

/// Reads `path` from `cursor` on. A missing file reads as empty.
pub fn read_from(path: &Path, cursor: &LogCursor) -> Result<LogRead, WorkflowError> {
    let mut bytes = Vec::new();
    match File::open(path) {
        Ok(mut f) => {
            f.seek(SeekFrom::Start(cursor.offset))
                .map_err(|e| WorkflowError::io(path, e))?;
            f.read_to_end(&mut bytes)
                .map_err(|e| WorkflowError::io(path, e))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(WorkflowError::io(path, e)),
    }
    let mut out = LogRead {
        events: Vec::new(),
        problems: Vec::new(),
        cursor: cursor.clone(),
        torn_tail: None,
    };
    if out.cursor.last_hash.is_empty() {
        out.cursor.last_hash = GENESIS.to_string();
    }
    let mut start = 0usize;
    while start < bytes.len() {
        let Some(nl) = bytes[start..].iter().position(|&b| b == b'\n') else {
            out.problems.push(LogProblem {
                file: path.to_path_buf(),
                line: out.cursor.lines + 1,
                message: format!(
                    "torn last line ({} bytes without a newline: a crash or a write in progress); not counted",
                    bytes.len() - start
                ),
                torn: true,
            });
            out.torn_tail = Some(bytes[start..].to_vec());
            break;
        };
        let line = &bytes[start..start + nl];
        out.cursor.lines += 1;
        out.cursor.offset += nl as u64 + 1;
        out.cursor.last_hash = sha256_hex(line);
        start += nl + 1;
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match serde_json::from_slice::<Event>(line) {
            Ok(e) => {
                out.cursor.last_seq = out.cursor.last_seq.max(e.seq);
                out.events.push(e);
            }
            Err(err) => out.problems.push(LogProblem {
                file: path.to_path_buf(),
                line: out.cursor.lines,
                message: format!("not a valid event ({err}); quarantined, not counted"),
                torn: false,
            }),
        }
    }
    Ok(out)
}

/// Copies a bad line into the log's quarantine file unless it is already there.
pub fn quarantine(log: &Path, line: &[u8]) -> Result<(), WorkflowError> {
    let q = quarantine_path(log);
    let existing = fs::read(&q).unwrap_or_default();
    if existing.split(|&b| b == b'\n').any(|l| l == line) {
        return Ok(());
    }
    let mut f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&q)
        .map_err(|e| WorkflowError::io(&q, e))?;
    let mut buf = line.to_vec();
    buf.push(b'\n');
    f.write_all(&buf)
        .and_then(|_| f.sync_all())
        .map_err(|e| WorkflowError::io(&q, e))
}

/// The one writer of a user's log, holding its OS lock for as long as it lives.
pub struct LogWriter {
    path: PathBuf,
    file: File,
    cursor: LogCursor,
}

/// The outcome of trying to become a log's writer.
pub enum OpenedLog {
    Writer(LogWriter),
    /// Another process holds the lock.
    Locked,
}

impl LogWriter {
    /// Takes the log's lock. A torn last line left by a crash is moved to the quarantine
    /// file and cut off, so the next event starts on a line of its own.
    pub fn open(events_dir: &Path, user: &str) -> Result<OpenedLog, WorkflowError> {
        fs::create_dir_all(events_dir).map_err(|e| WorkflowError::io(events_dir, e))?;
        let path = log_path(events_dir, user);
        let existed = path.exists();
        let file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&path)
            .map_err(|e| WorkflowError::io(&path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => return Ok(OpenedLog::Locked),
            Err(fs::TryLockError::Error(e)) => return Err(WorkflowError::io(&path, e)),
        }
        if !existed {
            sync_dir(events_dir).map_err(|e| WorkflowError::io(events_dir, e))?;
        }
        let read = read_from(&path, &LogCursor::default())?;
        for p in read.problems.iter().filter(|p| !p.torn) {
            // Broken complete lines stay in place (the chain goes on from their bytes);
            // a copy goes to quarantine so the user can see what was not counted.
            let bytes = fs::read(&path).map_err(|e| WorkflowError::io(&path, e))?;
            if let Some(line) = bytes.split(|&b| b == b'\n').nth(p.line - 1) {
                quarantine(&path, line)?;
            }
        }
        if let Some(tail) = &read.torn_tail {
            quarantine(&path, tail)?;
            file.set_len(read.cursor.offset)
                .map_err(|e| WorkflowError::io(&path, e))?;
            file.sync_all().map_err(|e| WorkflowError::io(&path, e))?;
        }
        Ok(OpenedLog::Writer(LogWriter {
            path,
            file,
            cursor: read.cursor,
        }))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one event with the next seq and the given Lamport clock; returns it once
    /// it is on disk (fsync'd).
    pub fn append(
        &mut self,
        user: &str,
        clock: u64,
        time: String,
        kind: EventKind,
    ) -> Result<Event, WorkflowError> {
        let event = Event {
            v: EVENT_VERSION,
            user: user.to_string(),
            seq: self.cursor.last_seq + 1,
            clock,
            time,
            prev: self.cursor.last_hash.clone(),
            kind,
        };
        let line = serde_json::to_vec(&event).map_err(|e| WorkflowError::io(&self.path, e))?;
        // JSON has no NaN or infinity (serde_json writes null): a line that would not parse
        // would be quarantined on the next load, so it is refused before it is written.
        if let Err(e) = serde_json::from_slice::<Event>(&line) {
            return Err(WorkflowError::UnreadableEvent {
                path: self.path.clone(),
                reason: e.to_string(),
            });
        }
        let mut buf = line.clone();
        buf.push(b'\n');
        // One write of the whole line: a crash leaves at most a torn tail, never a mix.
        self.file
            .write_all(&buf)
            .and_then(|_| self.file.sync_data())
            .map_err(|e| WorkflowError::io(&self.path, e))?;
        self.cursor.offset += buf.len() as u64;
        self.cursor.lines += 1;
        self.cursor.last_hash = sha256_hex(&line);
        self.cursor.last_seq = event.seq;
        Ok(event)
    }

    pub fn cursor(&self) -> &LogCursor {
        &self.cursor
    }
}
