//! Per-user append-only logs: reading (tolerant of torn and broken lines) and the single
//! writer (an OS lock per log, one write + fsync per event).

use std::collections::{BTreeSet, HashSet};
use std::fs::{self, File, OpenOptions};
use std::io::{BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use regseg_core::atomic_file::sync_dir;
use regseg_core::mask_store::sha256_hex;
use regseg_core::{confine, names};

use super::capped_lines::{CappedLines, MAX_LINE, Piece};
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

/// The largest clock a line may carry at all (2^53, the largest integer every JSON reader
/// holds exactly): no project reaches it (a clock grows by one an event). The reader
/// refuses a line beyond it, so such a line never becomes the clock a writer must pass.
pub const MAX_CLOCK: u64 = 1 << 53;

/// The largest quarantine file regseg reads or adds to (64 MiB): copies of bad lines are
/// for people to look at, and past this there is nothing more to learn from them.
pub const MAX_QUARANTINE: u64 = 64 << 20;

/// The most problems one read of one log lists line by line; the rest are counted in one
/// more problem, so a file of junk lines cannot make the list outgrow the file.
pub const MAX_PROBLEMS: usize = 10_000;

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
    /// The line number of that line (0: none yet).
    pub last_clock_line: usize,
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
    /// Bytes after the last newline (a torn line), if any; empty when that line is longer
    /// than [`MAX_LINE`] (its bytes are not held, and no copy of it is kept).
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

/// Reads `path` from `cursor` on, one line at a time (a line longer than [`MAX_LINE`] is
/// streamed past and reported, never held). A missing file reads as empty; a symbolic
/// link or a special file is refused ([`WorkflowError::UnsafeLog`]) without being read.
pub fn read_from(path: &Path, cursor: &LogCursor) -> Result<LogRead, WorkflowError> {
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
    let Some(mut f) = open_log(path, false)? else {
        return Ok(out);
    };
    f.seek(SeekFrom::Start(cursor.offset))
        .map_err(|e| WorkflowError::io(path, e))?;
    let mut reader = CappedLines::new(BufReader::with_capacity(1 << 16, f), MAX_LINE);
    // A cursor's hash is always 64 hex digits (GENESIS or one we wrote).
    let mut last_hex = [b'0'; 64];
    if out.cursor.last_hash.len() == 64 {
        last_hex.copy_from_slice(out.cursor.last_hash.as_bytes());
    }
    let owner = log_user(path);
    let mut first = true;
    let mut unlisted = 0usize;
    let mut report = |out: &mut LogRead, p: LogProblem| {
        if out.problems.len() < MAX_PROBLEMS || p.torn {
            out.problems.push(p);
        } else {
            unlisted += 1;
        }
    };
    while let Some((piece, complete)) =
        reader.next_line().map_err(|e| WorkflowError::io(path, e))?
    {
        if std::mem::take(&mut first) && out.cursor.unterminated && complete && piece.is_empty() {
            // The newline of the last line we counted, added since.
            out.cursor.offset += 1;
            out.cursor.unterminated = false;
            continue;
        }
        let line = match piece {
            Piece::Line(line) => line,
            Piece::TooLong { len, hash } => {
                let problem = LogProblem {
                    file: path.to_path_buf(),
                    line: out.cursor.lines + 1,
                    message: if complete {
                        format!(
                            "a line of {len} bytes, longer than the {MAX_LINE} a log line may have: not read, not counted (and not copied to quarantine)"
                        )
                    } else {
                        format!(
                            "torn last line of {len} bytes without a newline, longer than the {MAX_LINE} a log line may have: not counted; its writer cuts it without a copy"
                        )
                    },
                    torn: !complete,
                };
                report(&mut out, problem);
                if !complete {
                    out.torn_tail = Some(Vec::new());
                    break;
                }
                out.cursor.lines += 1;
                out.cursor.offset += len + 1;
                out.cursor.unterminated = false;
                hex::encode_to_slice(hash, &mut last_hex).expect("64 hex digits for 32 bytes");
                continue;
            }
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
        out.cursor.offset += line.len() as u64 + u64::from(complete);
        out.cursor.unterminated = !complete;
        let (line_hash, sig) = sign::hash_and_split(line);
        // The previous line's hash as hex, on the stack: a String per line was a tenth of
        // a first open.
        let prev_hex = last_hex;
        hex::encode_to_slice(line_hash, &mut last_hex).expect("64 hex digits for 32 bytes");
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
        let e = match event {
            Ok(e) => e,
            Err(err) => {
                report(
                    &mut out,
                    problem(format!(
                        "not a valid event ({err}); quarantined, not counted"
                    )),
                );
                continue;
            }
        };
        if let Err(why) = counts_in_log(&e, line_no, sig.is_signed(), owner.as_deref(), &out.cursor)
        {
            report(&mut out, problem(why));
            continue;
        }
        let breaks = chain_breaks(&e, &prev_hex, out.cursor.last_seq, true);
        if !breaks.is_empty() {
            out.chain_breaks.push(problem(format!(
                "{}; run `regseg verify`",
                breaks.join("; ")
            )));
        }
        out.cursor.signed |= sig.is_signed();
        out.cursor.last_seq = e.seq;
        out.cursor.last_clock = e.clock;
        out.cursor.last_clock_line = line_no;
        out.events.push(e);
        out.lines.push(line_no);
        out.sigs.push(sig);
        out.hashes.push(line_hash);
    }
    if unlisted > 0 {
        out.problems.push(LogProblem {
            file: path.to_path_buf(),
            line: 0,
            message: format!(
                "{unlisted} more line(s) not counted, beyond the first {MAX_PROBLEMS} listed (and not copied to quarantine)"
            ),
            torn: false,
        });
    }
    out.cursor.last_hash = String::from_utf8_lossy(&last_hex).into_owned();
    Ok(out)
}

/// Where a line breaks its log's hash chain: its `prev` is not `prev_hex`, the hash of the
/// line before it (any line, counted or not), or, for a line that `counts` in its log, its
/// seq does not follow `last_seq`, the log's last counted seq. The one rule, with one set of
/// messages, for the reader and `regseg verify`; a line is counted all the same.
pub fn chain_breaks(e: &Event, prev_hex: &[u8], last_seq: u64, counts: bool) -> Vec<String> {
    let mut out = Vec::new();
    if e.prev.as_bytes() != prev_hex {
        out.push(
            "hash chain broken: prev does not match the previous line (a line was changed, removed or inserted)"
                .to_string(),
        );
    }
    let expected = last_seq.saturating_add(1);
    if counts && e.seq != expected {
        out.push(format!(
            "seq {} where {expected} was expected (an event is missing or repeated)",
            e.seq
        ));
    }
    out
}

/// Whether a parsed line counts in its log, given what the log's earlier counted lines
/// left in `cursor` (line `line_no`, `signed` if it carries a `sig` field, in the log of
/// `owner`); the error says why not. The one rule for the reader and `regseg verify`.
pub fn counts_in_log(
    e: &Event,
    line_no: usize,
    signed: bool,
    owner: Option<&str>,
    cursor: &LogCursor,
) -> Result<(), String> {
    if let Some(o) = owner.filter(|o| *o != e.user) {
        return Err(format!(
            "an event by {:?} in {o}'s log; only the log's owner writes it: not counted",
            e.user
        ));
    }
    if e.seq > line_no as u64 || e.seq == 0 {
        return Err(format!(
            "seq {} cannot be on line {line_no} (a log's seq runs 1, 2, 3, …; a hand-made line?): not counted",
            e.seq
        ));
    }
    if e.seq <= cursor.last_seq {
        return Err(format!(
            "seq {} where {} was expected: a replayed or duplicated line (this log's last counted seq is {}); not counted",
            e.seq,
            cursor.last_seq + 1,
            cursor.last_seq
        ));
    }
    if e.clock > MAX_CLOCK {
        return Err(format!(
            "clock {} is beyond {MAX_CLOCK}, more than any project reaches (a hand-made line?): not counted",
            e.clock
        ));
    }
    e.kind
        .marks_within_caps()
        .map_err(|why| format!("{why} (a hand-made line?): not counted"))?;
    if cursor.signed && !signed {
        return Err(
            "an unsigned line after signed ones in this log (regseg signs every line once a log is signed): not counted".into(),
        );
    }
    if (cursor.signed || signed) && e.clock <= cursor.last_clock {
        return Err(format!(
            "clock {} does not pass the clock {} of this log's previous line (a writer's clock only grows; a back-dated line?): not counted",
            e.clock, cursor.last_clock
        ));
    }
    Ok(())
}

/// A log's quarantine file, open for adding lines not yet in it.
struct Quarantine {
    path: PathBuf,
    /// SHA-256 of each line already in the file.
    has: HashSet<[u8; 32]>,
    file: Option<File>,
    /// The file's length before this copy, `None` if this copy made it.
    was: Option<u64>,
    /// Past [`MAX_QUARANTINE`]: not read, nothing added.
    full: bool,
}

impl Quarantine {
    fn open(log: &Path) -> Result<Quarantine, WorkflowError> {
        let path = quarantine_path(log);
        let unsafe_file = |e: confine::PathError| WorkflowError::UnsafeLog {
            path: path.clone(),
            why: e.why,
        };
        let mut has = HashSet::new();
        let mut was = None;
        let mut full = false;
        if confine::regular_or_absent(&path).map_err(unsafe_file)? {
            let f = File::open(&path).map_err(|e| WorkflowError::io(&path, e))?;
            let len = f.metadata().map_err(|e| WorkflowError::io(&path, e))?.len();
            was = Some(len);
            full = len > MAX_QUARANTINE;
            let f = std::io::Read::take(f, if full { 0 } else { MAX_QUARANTINE });
            let mut lines = CappedLines::new(BufReader::new(f), MAX_LINE);
            while let Some((piece, _)) =
                lines.next_line().map_err(|e| WorkflowError::io(&path, e))?
            {
                if let Piece::Line(l) = piece {
                    has.insert(Sha256::digest(l).into());
                }
            }
        }
        Ok(Quarantine {
            path,
            has,
            file: None,
            was,
            full,
        })
    }

    /// Adds `line` unless it is there already (or the file is past [`MAX_QUARANTINE`]).
    fn add(&mut self, line: &[u8]) -> Result<(), WorkflowError> {
        if self.full || !self.has.insert(Sha256::digest(line).into()) {
            return Ok(());
        }
        if self.file.is_none() {
            let mut opts = OpenOptions::new();
            opts.create(true).append(true);
            #[cfg(unix)]
            {
                use std::os::unix::fs::OpenOptionsExt;
                opts.custom_flags(libc::O_NOFOLLOW);
            }
            self.file = Some(
                opts.open(&self.path)
                    .map_err(|e| WorkflowError::io(&self.path, e))?,
            );
        }
        let f = self.file.as_mut().expect("opened above");
        let mut buf = line.to_vec();
        buf.push(b'\n');
        f.write_all(&buf)
            .map_err(|e| WorkflowError::io(&self.path, e))
    }

    /// Makes the copies durable; if that (or a copy) failed, takes them back: the file is
    /// cut to its old length, or removed if this made it, so a full disk leaves no torn
    /// or empty quarantine file.
    fn finish(mut self, copied: Result<(), WorkflowError>) -> Result<(), WorkflowError> {
        let Some(f) = self.file.take() else {
            return copied;
        };
        let result =
            copied.and_then(|()| f.sync_all().map_err(|e| WorkflowError::io(&self.path, e)));
        if result.is_err() {
            match self.was {
                Some(len) => {
                    let _ = f.set_len(len);
                }
                None => {
                    drop(f);
                    let _ = fs::remove_file(&self.path);
                }
            }
        }
        result
    }
}

/// Copies the complete lines `bad` (line numbers) of `log` and a torn tail into the
/// log's quarantine file, each unless it is already there, in one pass over the log.
fn quarantine(log: &Path, bad: &BTreeSet<usize>, tail: Option<&[u8]>) -> Result<(), WorkflowError> {
    if bad.is_empty() && tail.is_none_or(<[u8]>::is_empty) {
        return Ok(());
    }
    let mut q = Quarantine::open(log)?;
    let copied = (|| {
        if let Some(&last) = bad.last() {
            let f = File::open(log).map_err(|e| WorkflowError::io(log, e))?;
            let mut lines = CappedLines::new(BufReader::with_capacity(1 << 16, f), MAX_LINE);
            let mut n = 0usize;
            while let Some((piece, _)) = lines.next_line().map_err(|e| WorkflowError::io(log, e))? {
                n += 1;
                if let Piece::Line(l) = piece
                    && bad.contains(&n)
                {
                    q.add(l)?;
                }
                if n >= last {
                    break;
                }
            }
        }
        match tail {
            Some(t) if !t.is_empty() => q.add(t),
            _ => Ok(()),
        }
    })();
    q.finish(copied)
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
        // Broken complete lines stay in place (the chain goes on from their bytes); a copy
        // goes to quarantine so the user can see what was not counted. A torn tail is
        // copied, then cut (one longer than MAX_LINE is cut without a copy).
        let bad: BTreeSet<usize> = read
            .problems
            .iter()
            .filter(|p| !p.torn && p.line > 0)
            .map(|p| p.line)
            .collect();
        quarantine(&path, &bad, read.torn_tail.as_deref())?;
        if read.torn_tail.is_some() {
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
        if let Err(why) = event.kind.marks_within_caps() {
            return Err(WorkflowError::BadValue {
                field: "marks",
                why: format!("{why}; nothing was written"),
            });
        }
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
        if line.len() > MAX_LINE {
            return Err(WorkflowError::BadValue {
                field: "event",
                why: format!(
                    "its line would be {} bytes, more than the {MAX_LINE} a log line may have; nothing was written",
                    line.len()
                ),
            });
        }
        let mut buf = line.clone();
        buf.push(b'\n');
        // One write of the whole line: a crash leaves at most a torn tail, never a mix.
        if let Err(e) = self
            .file
            .write_all(&buf)
            .and_then(|_| self.file.sync_data())
        {
            // A full disk (or any failed write) cut the line short: take back what reached
            // the file, so the log is as it was and the next write starts on a line of its
            // own (no torn tail, no quarantine copy).
            let restored = self
                .file
                .set_len(self.cursor.offset)
                .and_then(|_| self.file.sync_data());
            let what = match restored {
                Ok(()) => "nothing was written".to_string(),
                Err(r) => format!(
                    "the partial line could not be taken back ({r}); it is cut when the log is next opened"
                ),
            };
            return Err(WorkflowError::Io {
                path: self.path.clone(),
                message: format!("{e}; {what}"),
            });
        }
        self.cursor.offset += buf.len() as u64;
        self.cursor.lines += 1;
        self.cursor.last_hash = sha256_hex(&line);
        self.cursor.last_seq = event.seq;
        self.cursor.last_clock = event.clock;
        self.cursor.last_clock_line = self.cursor.lines;
        self.cursor.signed |= sig.is_signed();
        Ok((event, sig))
    }

    pub fn cursor(&self) -> &LogCursor {
        &self.cursor
    }
}
