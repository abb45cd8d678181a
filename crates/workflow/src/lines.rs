//! Every counted event's line (its log, line number, signature and hash), by user and
//! seq, and the signature checks over them: what the fold asks (`LineSigs`) and the
//! parallel check ahead of it (`preverify`). `store/read.rs` fills it as it reads the logs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::event::{Event, EventKind};
use super::sigcache::VerifiedCache;
use super::sign::{self, LineSig, SigField, Signatures};

/// Where a counted event's line is, and its signature.
#[derive(Clone, Debug)]
pub(super) struct LineAt {
    /// Shared by every line of the log (one allocation, not one per line).
    pub(super) file: Arc<Path>,
    pub(super) line: usize,
    pub(super) sig: LineSig,
    /// SHA-256 of the whole line (what the verified-signature cache knows it by).
    pub(super) hash: [u8; 32],
}

/// Every counted event's line, by user and seq. A log's seqs run 1, 2, 3, … (the reader
/// refuses a seq beyond its line number), so each user's lines are a vector indexed by
/// seq, not a map.
#[derive(Debug, Default)]
pub(super) struct ReadLines {
    by_user: HashMap<String, Vec<Option<LineAt>>>,
    /// Whether any line is signed (or claims to be): until one is, there is no signature
    /// to check ahead of the fold.
    any_signed: bool,
}

impl ReadLines {
    pub(super) fn get(&self, user: &str, seq: u64) -> Option<&LineAt> {
        let i = usize::try_from(seq).ok()?.checked_sub(1)?;
        self.by_user.get(user)?.get(i)?.as_ref()
    }

    pub(super) fn insert(&mut self, user: &str, seq: u64, line: LineAt) {
        let Some(i) = usize::try_from(seq).ok().and_then(|s| s.checked_sub(1)) else {
            return;
        };
        self.any_signed |= line.sig.is_signed();
        let lines = self.by_user.entry(user.to_string()).or_default();
        if i >= lines.len() {
            lines.resize_with(i + 1, || None);
        }
        lines[i] = Some(line);
    }
}

/// The lines the fold asks about, and the signatures already checked.
pub(super) struct LineSigs<'a> {
    pub(super) project: &'a [u8; 32],
    pub(super) lines: &'a ReadLines,
    pub(super) checked: &'a mut VerifiedCache,
}

impl Signatures for LineSigs<'_> {
    fn field(&self, user: &str, seq: u64) -> Option<&SigField> {
        self.lines.get(user, seq).map(|l| &l.sig.sig)
    }

    fn verify(&mut self, user: &str, seq: u64, key: &[u8; 32]) -> Result<(), String> {
        let line = self.lines.get(user, seq).ok_or("the line was not read")?;
        if !matches!(line.sig.sig, SigField::Signed(_)) {
            return sign::verify(self.project, &line.sig, key);
        }
        if self.checked.contains(&line.hash, key) {
            return Ok(());
        }
        sign::verify(self.project, &line.sig, key)?;
        self.checked.insert(line.hash, *key);
        Ok(())
    }
}

/// Checks, in parallel, the signatures the fold of `events` (in the total order) is about
/// to ask for, so the fold finds them in the cache: each signed line against the key its
/// user is expected to hold at that point (`keys` at the start, then what the `key`
/// events among `events` register or revoke). Only a guess to save time: the fold still
/// asks for the key the roster actually holds (a key event the rules refuse is followed
/// here, and the fold then checks the line itself); only successful checks are recorded.
pub(super) fn preverify(
    project: &[u8; 32],
    lines: &ReadLines,
    cache: &mut VerifiedCache,
    events: &[Event],
    mut keys: HashMap<String, [u8; 32]>,
) {
    use rayon::prelude::*;
    if !lines.any_signed {
        return;
    }
    let mut jobs: Vec<(&LineAt, [u8; 32])> = Vec::new();
    for e in events {
        let line = lines.get(&e.user, e.seq);
        if let Some(line) = line.filter(|l| matches!(l.sig.sig, SigField::Signed(_)))
            && let Some(k) = e.signing_key(keys.contains_key(&e.user), keys.get(&e.user).copied())
            && !cache.contains(&line.hash, &k)
        {
            jobs.push((line, k));
        }
        if let EventKind::Key { member, public } = &e.kind {
            match public.as_deref().map(sign::parse_key) {
                Some(Ok(k)) => {
                    keys.insert(member.clone(), k);
                }
                Some(Err(_)) => {}
                None => {
                    keys.remove(member);
                }
            }
        }
    }
    // A few lines: the fold checks them itself.
    if jobs.len() < 16 {
        return;
    }
    let verified: Vec<([u8; 32], [u8; 32])> = jobs
        .par_iter()
        .with_min_len(64)
        .filter(|(line, key)| sign::verify(project, &line.sig, key).is_ok())
        .map(|(line, key)| (line.hash, *key))
        .collect();
    for (line, key) in verified {
        cache.insert(line, key);
    }
}
