//! Per-user append-only logs: reading (tolerant of torn and broken lines) and the single
//! writer (an OS lock per log, one write + fsync per event).

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::core::atomic_file::sync_dir;
use crate::core::mask_store::sha256_hex;
use crate::core::{confine, names};

use super::error::WorkflowError;
use super::event::{EVENT_VERSION, Event, EventKind, GENESIS};
use super::sign::{self, LineSig};

/// A line that could not be used (or a whole file that was not read), with where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct LogProblem {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
    /// A last line without its newline: a crash (or a write in progress) cut it.
    pub torn: bool,
}

/// The largest seq or Lamport clock a line may carry beyond what the logs can hold: an
/// honest seq never exceeds its line number, and an honest clock never exceeds the number
/// of lines in all logs (each event's clock is one more than one it saw). The slack lets
/// a partial copy of a teammate's logs through (their clocks count lines we lack).
pub const CLOCK_SLACK: u64 = 1_000_000;

impl std::fmt::Display for LogProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            // The whole file (it was not read).
            0 => write!(f, "{}: {}", self.file.display(), self.message),
            n => write!(f, "{}: line {n}: {}", self.file.display(), self.message),
        }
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
    /// The clock of the last counted line (in a signed log, clocks must increase).
    pub last_clock: u64,
    /// A counted line of this log was signed: every later one must be too.
    pub signed: bool,
    /// The last line was complete but had no newline yet (its writer adds one on open,
    /// or was about to): a `\n` at `offset` belongs to it, not to a new line.
    pub unterminated: bool,
}

/// Events read from one log from a cursor on.
pub struct LogRead {
    pub events: Vec<Event>,
    /// The line number of each event in `events`.
    pub lines: Vec<usize>,
    /// The signature of each event's line.
    pub sigs: Vec<LineSig>,
    /// SHA-256 of each event's whole line as read (what the next line's `prev` names, and
    /// what the verified-signature cache knows a line by).
    pub hashes: Vec<[u8; 32]>,
    /// Counted events whose `prev` or `seq` does not follow the line before (a line was
    /// changed, removed or inserted): `regseg verify` explains; status hints at them.
    pub chain_breaks: Vec<LogProblem>,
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

/// The user a log file belongs to (`events/<user>.jsonl`, the name in the user-name
/// grammar), or `None` for other files.
pub fn log_user(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    name.strip_suffix(".jsonl")
        .filter(|u| names::check_user(u).is_ok())
        .map(str::to_string)
}

/// Opens a log for reading without following a symbolic link, and only if it is a
/// regular file (a FIFO would block, `/dev/zero` never ends). `None`: it does not exist.
fn open_log(path: &Path, write: bool) -> Result<Option<File>, WorkflowError> {
    let unsafe_log = |why: String| WorkflowError::UnsafeLog {
        path: path.to_path_buf(),
        why,
    };
    match confine::regular_or_absent(path) {
        Ok(true) => {}
        Ok(false) if !write => return Ok(None),
        Ok(false) => {}
        Err(e) => return Err(unsafe_log(e.why)),
    }
    let mut opts = OpenOptions::new();
    opts.read(true);
    if write {
        opts.append(true).create(true);
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // The check above and the open are two steps: refuse a link swapped in between.
        opts.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = match opts.open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && !write => return Ok(None),
        Err(e) => return Err(WorkflowError::io(path, e)),
    };
    let meta = file.metadata().map_err(|e| WorkflowError::io(path, e))?;
    if !meta.is_file() {
        return Err(unsafe_log("not a regular file".into()));
    }
    Ok(Some(file))
}

/// Reads `path` from `cursor` on. A missing file reads as empty; a symbolic link or a
/// special file is refused ([`WorkflowError::UnsafeLog`]) without being read.
pub fn read_from(path: &Path, cursor: &LogCursor) -> Result<LogRead, WorkflowError> {
    let mut bytes = Vec::new();
    if let Some(mut f) = open_log(path, false)? {
        f.seek(SeekFrom::Start(cursor.offset))
            .map_err(|e| WorkflowError::io(path, e))?;
        f.read_to_end(&mut bytes)
            .map_err(|e| WorkflowError::io(path, e))?;
    }
    let mut out = LogRead {
        events: Vec::new(),
        lines: Vec::new(),
        sigs: Vec::new(),
        hashes: Vec::new(),
        chain_breaks: Vec::new(),
        problems: Vec::new(),
        cursor: cursor.clone(),
        torn_tail: None,
    };
    if out.cursor.last_hash.is_empty() {
        out.cursor.last_hash = GENESIS.to_string();
    }
    // A cursor's hash is always 64 hex digits (GENESIS or one we wrote).
    let mut last_hex = [b'0'; 64];
    if out.cursor.last_hash.len() == 64 {
        last_hex.copy_from_slice(out.cursor.last_hash.as_bytes());
    }
    let owner = log_user(path);
    let mut start = 0usize;
    if out.cursor.unterminated && bytes.first() == Some(&b'\n') {
        // The newline of the last line we counted, added since.
        start = 1;
        out.cursor.offset += 1;
        out.cursor.unterminated = false;
    }
    while start < bytes.len() {
        let (line, complete) = match memchr::memchr(b'\n', &bytes[start..]) {
            Some(nl) => (&bytes[start..start + nl], true),
            None => (&bytes[start..], false),
        };
        let event = serde_json::from_slice::<Event>(line);
        if !complete && event.is_err() {
            out.problems.push(LogProblem {
                file: path.to_path_buf(),
                line: out.cursor.lines + 1,
                message: format!(
                    "torn last line ({} bytes without a newline: a crash or a write in progress); not counted",
                    line.len()
                ),
                torn: true,
            });
            out.torn_tail = Some(line.to_vec());
            break;
        }
        // A last line without its newline that parses is whole (a JSON object ends with
        // its last byte): it counts, and its writer adds the newline on its next open.
        out.cursor.lines += 1;
        out.cursor.offset += line.len() as u64 + complete as u64;
        out.cursor.unterminated = !complete;
        let (line_hash, sig) = sign::hash_and_split(line);
        // The previous line's hash as hex, on the stack: a String per line was a tenth of
        // a first open.
        let prev_hex = last_hex;
        hex::encode_to_slice(line_hash, &mut last_hex).expect("64 hex digits for 32 bytes");
        start += line.len() + 1;
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let line_no = out.cursor.lines;
        let problem = |message: String| LogProblem {
            file: path.to_path_buf(),
            line: line_no,
            message,
            torn: false,
        };
        match event {
            Ok(e) if owner.as_deref().is_some_and(|o| o != e.user) => out.problems.push(problem(format!(
                "an event by {:?} in this log; only the log's owner writes it: not counted",
                e.user
            ))),
            Ok(e) if e.seq > line_no as u64 || e.seq == 0 => out.problems.push(problem(format!(
                "seq {} on line {line_no}: a log's seq runs 1, 2, 3, … and cannot exceed its line number (a hand-made line?); not counted",
                e.seq
            ))),
            Ok(e) if e.seq <= out.cursor.last_seq => out.problems.push(problem(format!(
                "seq {} again (this log's last counted seq is {}): a replayed or duplicated line; not counted",
                e.seq, out.cursor.last_seq
            ))),
            Ok(e) => {
                if out.cursor.signed && !sig.is_signed() {
                    out.problems.push(problem(
                        "an unsigned line after signed ones in this log (regseg signs every line once a log is signed): not counted".into(),
                    ));
                    continue;
                }
                if (out.cursor.signed || sig.is_signed()) && e.clock <= out.cursor.last_clock {
                    out.problems.push(problem(format!(
                        "clock {} does not pass the clock {} of this log's previous line (a writer's clock only grows; a back-dated line?): not counted",
                        e.clock, out.cursor.last_clock
                    )));
                    continue;
                }
                if e.prev.as_bytes() != prev_hex || e.seq != out.cursor.last_seq + 1 {
                    out.chain_breaks.push(problem(
                        "hash chain or seq broken here (a line was changed, removed or inserted); run `regseg verify`".into(),
                    ));
                }
                out.cursor.signed |= sig.is_signed();
                out.cursor.last_seq = e.seq;
                out.cursor.last_clock = e.clock;
                out.events.push(e);
                out.lines.push(line_no);
                out.sigs.push(sig);
                out.hashes.push(line_hash);
            }
            Err(err) => out.problems.push(problem(format!(
                "not a valid event ({err}); quarantined, not counted"
            ))),
        }
    }
    out.cursor.last_hash = String::from_utf8_lossy(&last_hex).into_owned();
    Ok(out)
}

/// Copies a bad line into the log's quarantine file unless it is already there.
pub fn quarantine(log: &Path, line: &[u8]) -> Result<(), WorkflowError> {
    let q = quarantine_path(log);
    let unsafe_file = |e: confine::PathError| WorkflowError::UnsafeLog {
        path: q.clone(),
        why: e.why,
    };
    let existing = if confine::regular_or_absent(&q).map_err(unsafe_file)? {
        fs::read(&q).map_err(|e| WorkflowError::io(&q, e))?
    } else {
        Vec::new()
    };
    if existing.split(|&b| b == b'\n').any(|l| l == line) {
        return Ok(());
    }
    let mut opts = OpenOptions::new();
    opts.create(true).append(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NOFOLLOW);
    }
    let mut f = opts.open(&q).map_err(|e| WorkflowError::io(&q, e))?;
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
        names::check_user(user)?;
        fs::create_dir_all(events_dir).map_err(|e| WorkflowError::io(events_dir, e))?;
        let path = log_path(events_dir, user);
        let existed = confine::regular_or_absent(&path).map_err(|e| WorkflowError::UnsafeLog {
            path: path.clone(),
            why: e.why,
        })?;
        let mut file = open_log(&path, true)?.expect("opened for writing, so created");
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
        let mut cursor = read.cursor;
        if cursor.unterminated {
            // A whole last line that lost only its newline: finish it, never cut it.
            file.write_all(b"\n")
                .and_then(|_| file.sync_data())
                .map_err(|e| WorkflowError::io(&path, e))?;
            cursor.offset += 1;
            cursor.unterminated = false;
        }
        Ok(OpenedLog::Writer(LogWriter { path, file, cursor }))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one event with the next seq and the given Lamport clock, signed with
    /// `signer` for the project (unsigned without); returns it and its line's signature
    /// once it is on disk (fsync'd).
    pub fn append(
        &mut self,
        user: &str,
        clock: u64,
        time: String,
        kind: EventKind,
        signer: Option<(&ed25519_dalek::SigningKey, &[u8; 32])>,
    ) -> Result<(Event, LineSig), WorkflowError> {
        let event = Event {
            v: EVENT_VERSION,
            user: user.to_string(),
            // The seq never passes the line count (see `read_from`), so this cannot overflow.
            seq: self.cursor.last_seq.saturating_add(1),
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
        let (line, sig) = match signer {
            Some((key, project)) => sign::sign_line(key, project, &line),
            None => {
                let sig = sign::split_line(&line);
                (line, sig)
            }
        };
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
        self.cursor.last_clock = event.clock;
        self.cursor.signed |= sig.is_signed();
        Ok((event, sig))
    }

    pub fn cursor(&self) -> &LogCursor {
        &self.cursor
    }
}
