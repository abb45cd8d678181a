//! The verified-signature cache: which (line, key) pairs of a project this machine has
//! already checked, kept in the user's data home (never in the project folder) so that
//! reopening a project verifies only lines it has not seen.
//!
//! An entry is `(SHA-256 of the whole line as read, public key)`, meaning "the line with
//! these exact bytes carries a valid ed25519 signature by this key for this project". That
//! is a fact about bytes, not about where a line sits: the fold still decides, as without
//! the cache, which key the roster holds for the line's user at its point in the order,
//! and the reader still checks seq, chain, clock and owner. The cache only answers the
//! question "does this signature verify under this key?" for bytes it has seen verify. A
//! changed line (an edit, another log swapped in with the same length) hashes differently
//! and is verified again; a line checked under another key is not in the cache for this
//! key.
//!
//! The file is `<data home>/verified/<project id hex>.bin`: a header with the project id,
//! the entries, and an HMAC-SHA-256 tag under `<data home>/verified/mac.key` (32 random
//! bytes, mode 0600, made on first use). A file whose tag, header or size is wrong is
//! ignored (every line is verified again and the file rewritten): a cache copied from
//! another machine, another project's cache renamed, a flipped bit or a hand-added entry
//! cannot vouch for a line. Someone who can read the data home's `mac.key` can forge
//! entries, but they can read the secret signing keys beside it too.

use std::collections::HashSet;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

const MAGIC: &[u8; 16] = b"regseg verified1";
const TAG: usize = 32;
const ENTRY: usize = 64;
const HEADER: usize = MAGIC.len() + 32 + 8;
/// The most entries a cache file holds (one per signed line and key: 40 times a project of
/// 100,000 events): a larger file is not read (it is ignored and rebuilt), and a larger
/// cache is kept in memory only.
pub const MAX_ENTRIES: usize = 1 << 22;
/// The largest cache file read.
const MAX_FILE: u64 = (HEADER + MAX_ENTRIES * ENTRY + TAG) as u64;

/// (SHA-256 of the line, public key).
pub type Entry = ([u8; 32], [u8; 32]);

/// The verified (line, key) pairs of one project.
#[derive(Debug)]
pub struct VerifiedCache {
    /// `None`: not kept on disk (no data home given).
    dir: Option<PathBuf>,
    project: [u8; 32],
    entries: HashSet<Entry>,
    /// Entries verified (or confirmed) since the file was last written.
    unsaved: usize,
    /// How many entries the file held when read (0 if none, or if it was refused).
    loaded: usize,
    /// How many entries the file holds now (as read, or as last written here).
    on_disk: usize,
    /// Why the file on disk was not used, if it was there and not used.
    refused: Option<String>,
    /// Entries added in this session (signatures verified here, not found in the file).
    added: usize,
    /// The file is read at the first question (an unsigned project never asks one).
    deferred: bool,
}

impl VerifiedCache {
    fn empty(dir: Option<PathBuf>, project: [u8; 32]) -> VerifiedCache {
        VerifiedCache {
            dir,
            project,
            entries: HashSet::new(),
            unsaved: 0,
            loaded: 0,
            on_disk: 0,
            refused: None,
            added: 0,
            deferred: false,
        }
    }

    /// [`load`](Self::load), put off until the cache is first asked or told something:
    /// opening an unsigned project then reads no file.
    pub fn deferred(dir: &Path, project: [u8; 32]) -> VerifiedCache {
        let mut c = VerifiedCache::empty(Some(dir.to_path_buf()), project);
        c.deferred = true;
        c
    }

    fn ensure_loaded(&mut self) {
        if self.deferred
            && let Some(dir) = self.dir.clone()
        {
            // Nothing was inserted before: insert and contains both load first.
            *self = VerifiedCache::load(&dir, self.project);
        }
        self.deferred = false;
    }

    /// An in-memory cache only (nothing read or written).
    pub fn in_memory(project: [u8; 32]) -> VerifiedCache {
        VerifiedCache::empty(None, project)
    }

    /// The cache of `project` in `dir` (`<data home>/verified`); a missing, unreadable or
    /// refused file gives an empty cache.
    pub fn load(dir: &Path, project: [u8; 32]) -> VerifiedCache {
        let mut c = VerifiedCache::empty(Some(dir.to_path_buf()), project);
        let path = c.path().expect("a folder");
        let bytes = match regseg_core::confine::regular_or_absent(&path) {
            Ok(true) => match read_capped(&path) {
                Ok(Some(b)) => b,
                Ok(None) => {
                    c.refused = Some(format!(
                        "{}: larger than the {MAX_FILE} bytes a cache of at most {MAX_ENTRIES} entries has; not read (ignored, and rebuilt)",
                        path.display()
                    ));
                    return c;
                }
                Err(e) => {
                    c.refused = Some(format!("{}: {e}", path.display()));
                    return c;
                }
            },
            Ok(false) => return c,
            Err(e) => {
                c.refused = Some(format!("{}: {}", path.display(), e.why));
                return c;
            }
        };
        let Some(key) = read_mac_key(dir) else {
            c.refused = Some("no MAC key to check it with".into());
            return c;
        };
        match parse(&bytes, &project, &key) {
            Ok(entries) => {
                c.loaded = entries.len();
                c.on_disk = entries.len();
                c.entries = entries;
            }
            Err(why) => c.refused = Some(format!("{}: {why}", path.display())),
        }
        c
    }

    /// `<dir>/<project id hex>.bin`.
    pub fn path(&self) -> Option<PathBuf> {
        let dir = self.dir.as_ref()?;
        Some(dir.join(format!("{}.bin", hex::encode(self.project))))
    }

    pub fn contains(&mut self, line: &[u8; 32], key: &[u8; 32]) -> bool {
        self.ensure_loaded();
        self.entries.contains(&(*line, *key))
    }

    /// Records that `line` verified under `key` (call only after a successful check).
    pub fn insert(&mut self, line: [u8; 32], key: [u8; 32]) {
        self.ensure_loaded();
        if self.entries.insert((line, key)) {
            self.unsaved += 1;
            self.added += 1;
        }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Signatures verified in this session (not found in the cache).
    pub fn added(&self) -> usize {
        self.added
    }

    /// Entries the file held when it was read.
    pub fn loaded(&self) -> usize {
        self.loaded
    }

    /// Why a cache file that was there was not used.
    pub fn refused(&self) -> Option<&str> {
        self.refused.as_deref()
    }

    /// Writes the file if what was verified since the last write is at least a quarter of
    /// what the file holds: a reader or writer that refreshes often rewrites it a few
    /// dozen times over a project's life, not at every refresh (the rest is written when
    /// the cache is dropped). Errors are ignored: the cache only saves time.
    pub fn save_if_worth_it(&mut self) {
        let worth = self.unsaved > 0 && self.unsaved * 4 >= self.on_disk;
        if worth {
            let _ = self.save();
        }
    }

    /// Writes the file now (temp file, rename), if there is anything new.
    pub fn save(&mut self) -> std::io::Result<()> {
        let Some(dir) = self.dir.clone() else {
            return Ok(());
        };
        if self.unsaved == 0 || self.entries.len() > MAX_ENTRIES {
            // More than a file may hold: kept in memory only (a reader would ignore it).
            return Ok(());
        }
        create_private_dir(&dir)?;
        let key = mac_key(&dir)?;
        let mut bytes = Vec::with_capacity(HEADER + self.entries.len() * ENTRY + TAG);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&self.project);
        bytes.extend_from_slice(&(self.entries.len() as u64).to_le_bytes());
        for (line, k) in &self.entries {
            bytes.extend_from_slice(line);
            bytes.extend_from_slice(k);
        }
        let tag = hmac(&key, &bytes);
        bytes.extend_from_slice(&tag);
        let path = self.path().expect("a folder");
        let tmp = dir.join(format!(
            ".{}.{}.tmp",
            hex::encode(&self.project[..8]),
            std::process::id()
        ));
        let mut f = private_file(&tmp)?;
        f.write_all(&bytes)?;
        drop(f);
        fs::rename(&tmp, &path)?;
        self.unsaved = 0;
        self.on_disk = self.entries.len();
        Ok(())
    }
}

impl Drop for VerifiedCache {
    /// What this session verified and did not write yet is written now (errors ignored).
    fn drop(&mut self) {
        let _ = self.save();
    }
}

/// The file's bytes, or `None` when it is larger than [`MAX_FILE`] (its length is checked
/// first, and no more than that is read even if it grows meanwhile).
fn read_capped(path: &Path) -> std::io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let f = fs::File::open(path)?;
    if f.metadata()?.len() > MAX_FILE {
        return Ok(None);
    }
    let mut bytes = Vec::new();
    f.take(MAX_FILE + 1).read_to_end(&mut bytes)?;
    Ok((bytes.len() as u64 <= MAX_FILE).then_some(bytes))
}

fn parse(bytes: &[u8], project: &[u8; 32], key: &[u8; 32]) -> Result<HashSet<Entry>, String> {
    if bytes.len() < HEADER + TAG || &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a verified-signature cache".into());
    }
    let (body, tag) = bytes.split_at(bytes.len() - TAG);
    if !constant_time_eq(&hmac(key, body), tag) {
        return Err("its MAC does not match (changed, or made with another key)".into());
    }
    if &body[MAGIC.len()..MAGIC.len() + 32] != project {
        return Err("made for another project".into());
    }
    let n = u64::from_le_bytes(body[MAGIC.len() + 32..HEADER].try_into().expect("8 bytes"));
    let entries = &body[HEADER..];
    if entries.len() % ENTRY != 0 || (entries.len() / ENTRY) as u64 != n {
        return Err("its size does not match its count".into());
    }
    Ok(entries
        .chunks_exact(ENTRY)
        .map(|e| {
            (
                e[..32].try_into().expect("32 bytes"),
                e[32..].try_into().expect("32 bytes"),
            )
        })
        .collect())
}

/// HMAC-SHA-256 (RFC 2104) with a 32-byte key.
fn hmac(key: &[u8; 32], message: &[u8]) -> [u8; 32] {
    let mut ipad = [0x36u8; 64];
    let mut opad = [0x5cu8; 64];
    for (i, k) in key.iter().enumerate() {
        ipad[i] ^= k;
        opad[i] ^= k;
    }
    let inner = Sha256::new()
        .chain_update(ipad)
        .chain_update(message)
        .finalize();
    Sha256::new()
        .chain_update(opad)
        .chain_update(inner)
        .finalize()
        .into()
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

fn mac_key_path(dir: &Path) -> PathBuf {
    dir.join("mac.key")
}

fn read_mac_key(dir: &Path) -> Option<[u8; 32]> {
    let path = mac_key_path(dir);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // A key others could read (or write) vouches for nothing.
        let meta = fs::symlink_metadata(&path).ok()?;
        if !meta.is_file() || meta.permissions().mode() & 0o077 != 0 {
            return None;
        }
    }
    let text = fs::read(&path).ok()?;
    let mut key = [0u8; 32];
    hex::decode_to_slice(text.trim_ascii(), &mut key).ok()?;
    Some(key)
}

/// The MAC key, made now if there is none (exactly one process makes it).
fn mac_key(dir: &Path) -> std::io::Result<[u8; 32]> {
    if let Some(k) = read_mac_key(dir) {
        return Ok(k);
    }
    let mut key = [0u8; 32];
    getrandom::fill(&mut key).map_err(|e| std::io::Error::other(e.to_string()))?;
    let path = mac_key_path(dir);
    let tmp = dir.join(format!(".mac.{}.tmp", std::process::id()));
    let mut f = private_file(&tmp)?;
    f.write_all(hex::encode(key).as_bytes())
        .and_then(|_| f.sync_all())?;
    drop(f);
    // A hard link never replaces: if another process made one first, its key wins.
    let linked = fs::hard_link(&tmp, &path);
    let _ = fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(key),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => read_mac_key(dir)
            .ok_or_else(|| std::io::Error::other("the cache's MAC key is not usable")),
        Err(e) => Err(e),
    }
}

fn private_file(path: &Path) -> std::io::Result<fs::File> {
    let mut opts = fs::OpenOptions::new();
    opts.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(0o600).custom_flags(libc::O_NOFOLLOW);
    }
    opts.open(path)
}

fn create_private_dir(dir: &Path) -> std::io::Result<()> {
    fs::create_dir_all(dir)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(dir, fs::Permissions::from_mode(0o700))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_round_trip_and_a_changed_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let v = dir.path().join("verified");
        let mut c = VerifiedCache::load(&v, [1; 32]);
        assert!(c.is_empty() && c.refused().is_none());
        c.insert([2; 32], [3; 32]);
        c.insert([4; 32], [3; 32]);
        c.save().unwrap();
        let mut again = VerifiedCache::load(&v, [1; 32]);
        assert_eq!(again.loaded(), 2);
        assert!(again.contains(&[2; 32], &[3; 32]));
        assert!(!again.contains(&[2; 32], &[4; 32]));
        // Deferred: no file read until the first question, then the same entries.
        let mut later = VerifiedCache::deferred(&v, [1; 32]);
        assert_eq!(later.loaded(), 0, "read before it was asked");
        assert!(later.contains(&[4; 32], &[3; 32]));
        assert_eq!(later.loaded(), 2);
        // Another project's id: its own (absent) file, not this one.
        assert!(VerifiedCache::load(&v, [9; 32]).is_empty());
        // Renamed to another project's name: made for another project.
        let path = again.path().unwrap();
        let other = VerifiedCache::in_memory([9; 32]);
        let other_path = v.join(format!("{}.bin", hex::encode(other.project)));
        fs::copy(&path, &other_path).unwrap();
        let renamed = VerifiedCache::load(&v, [9; 32]);
        assert!(renamed.is_empty());
        assert!(renamed.refused().unwrap().contains("another project"));
        // A flipped bit, an added entry, a truncation: the MAC does not match.
        let bytes = fs::read(&path).unwrap();
        let mut flipped = bytes.clone();
        flipped[HEADER + 5] ^= 1;
        let mut added = bytes[..bytes.len() - TAG].to_vec();
        added.extend_from_slice(&[7; 64]);
        added.extend_from_slice(&bytes[bytes.len() - TAG..]);
        for bad in [flipped, added, bytes[..bytes.len() - 1].to_vec(), vec![]] {
            fs::write(&path, &bad).unwrap();
            let c = VerifiedCache::load(&v, [1; 32]);
            assert!(c.is_empty(), "a changed cache file was used");
            assert!(c.refused().is_some());
        }
        // Another machine's MAC key: refused.
        fs::write(&path, &bytes).unwrap();
        fs::remove_file(v.join("mac.key")).unwrap();
        assert!(VerifiedCache::load(&v, [1; 32]).is_empty());
        mac_key(&v).unwrap();
        assert!(VerifiedCache::load(&v, [1; 32]).refused().is_some());
    }

    #[test]
    fn hmac_matches_rfc_4231() {
        // RFC 4231 test case 2 uses a 4-byte key; test case 1's 20-byte key, zero-padded
        // to 32 bytes, is the same HMAC key (keys shorter than the block are padded).
        let mut key = [0u8; 32];
        key[..20].copy_from_slice(&[0x0b; 20]);
        assert_eq!(
            hex::encode(hmac(&key, b"Hi There")),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"
        );
    }
}
