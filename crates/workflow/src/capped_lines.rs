//! A log read line by line with a cap on a line's length: a line up to the cap is held in
//! memory, a longer one is streamed past (measured and hashed, never held), so whatever a
//! file holds, its reader holds at most one capped line of it.

use std::io::{self, BufRead};

use sha2::{Digest, Sha256};

/// The longest line regseg writes or reads in a log or its quarantine file (1 MiB). The
/// largest line regseg writes is a vote with every mark it may carry (`event::MAX_PINS`
/// pins, `event::MAX_SCRIBBLE_POINTS` scribble points: about 600 KB).
pub const MAX_LINE: usize = 1 << 20;

/// One line, without its newline.
pub enum Piece<'a> {
    /// A line of at most the cap.
    Line(&'a [u8]),
    /// A line longer than the cap: its length in bytes and its SHA-256 (what the next
    /// line's `prev` names), its bytes not kept.
    TooLong { len: u64, hash: [u8; 32] },
}

impl Piece<'_> {
    /// The line's length in bytes (its newline not counted).
    pub fn len(&self) -> u64 {
        match self {
            Piece::Line(l) => l.len() as u64,
            Piece::TooLong { len, .. } => *len,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

pub struct CappedLines<R> {
    inner: R,
    line: Vec<u8>,
    cap: usize,
}

impl<R: BufRead> CappedLines<R> {
    pub fn new(inner: R, cap: usize) -> CappedLines<R> {
        CappedLines {
            inner,
            line: Vec::new(),
            cap,
        }
    }

    /// The next line and whether it ended in a newline (`false`: the file's last bytes);
    /// `None` at the end of the file.
    pub fn next_line(&mut self) -> io::Result<Option<(Piece<'_>, bool)>> {
        self.line.clear();
        let mut long: Option<(Sha256, u64)> = None;
        let mut read_any = false;
        let complete = loop {
            let avail = match self.inner.fill_buf() {
                Ok(a) => a,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if avail.is_empty() {
                if !read_any {
                    return Ok(None);
                }
                break false;
            }
            read_any = true;
            let (chunk, found) = match memchr::memchr(b'\n', avail) {
                Some(i) => (&avail[..i], true),
                None => (avail, false),
            };
            let n = chunk.len();
            match &mut long {
                Some((h, len)) => {
                    h.update(chunk);
                    *len += n as u64;
                }
                None if self.line.len() + n > self.cap => {
                    let mut h = Sha256::new();
                    h.update(&self.line);
                    h.update(chunk);
                    long = Some((h, (self.line.len() + n) as u64));
                    self.line = Vec::new();
                }
                None => self.line.extend_from_slice(chunk),
            }
            self.inner.consume(n + usize::from(found));
            if found {
                break true;
            }
        };
        Ok(Some(match long {
            Some((h, len)) => (
                Piece::TooLong {
                    len,
                    hash: h.finalize().into(),
                },
                complete,
            ),
            None => (Piece::Line(&self.line), complete),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A held line's bytes, or an over-long line's length and hash; and whether it ended
    /// in a newline.
    type Read = (Result<Vec<u8>, (u64, [u8; 32])>, bool);

    fn all(bytes: &[u8], cap: usize) -> Vec<Read> {
        let mut r = CappedLines::new(io::BufReader::with_capacity(4, bytes), cap);
        let mut out = Vec::new();
        while let Some((p, complete)) = r.next_line().unwrap() {
            out.push((
                match p {
                    Piece::Line(l) => Ok(l.to_vec()),
                    Piece::TooLong { len, hash } => Err((len, hash)),
                },
                complete,
            ));
        }
        out
    }

    #[test]
    fn lines_up_to_the_cap_are_held_and_longer_ones_measured_and_hashed() {
        let long = b"0123456789abcdef";
        let mut bytes = b"short\n\n".to_vec();
        bytes.extend_from_slice(long);
        bytes.extend_from_slice(b"\nlast");
        let got = all(&bytes, 8);
        let hash: [u8; 32] = Sha256::digest(long).into();
        assert_eq!(
            got,
            vec![
                (Ok(b"short".to_vec()), true),
                (Ok(vec![]), true),
                (Err((16, hash)), true),
                (Ok(b"last".to_vec()), false),
            ]
        );
        assert!(all(b"", 8).is_empty());
        assert_eq!(all(b"12345678", 8), vec![(Ok(b"12345678".to_vec()), false)]);
        let nine: [u8; 32] = Sha256::digest(b"123456789").into();
        assert_eq!(all(b"123456789", 8), vec![(Err((9, nine)), false)]);
    }
}
