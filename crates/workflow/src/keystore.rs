//! Users' secret signing keys, in the data home (never in a project): `keys/<user>/`
//! holds `<fingerprint>.key` (the key this machine signs new registrations with) and
//! `<fingerprint>.retired` (keys rotated away, kept so a project whose roster still holds
//! one can be written and rotated). Each file is the 32-byte secret seed as 64 hex digits,
//! mode 0600, in a folder of mode 0700.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use ed25519_dalek::SigningKey;

use regseg_core::names;

use super::error::WorkflowError;
use super::sign::{self, fingerprint};

#[derive(Clone, Debug)]
pub struct KeyStore {
    dir: PathBuf,
}

impl KeyStore {
    /// `<data home>/keys` (see `regseg_core::data_home::data_home`; an error when there is
    /// no usable data home, so no key is ever written into the current folder).
    pub fn default_location() -> Result<KeyStore, WorkflowError> {
        Ok(KeyStore::at(
            regseg_core::data_home::data_home()?.join("keys"),
        ))
    }

    pub fn at(dir: impl Into<PathBuf>) -> KeyStore {
        KeyStore { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where the verified-signature cache of this data home lives: `verified/` beside
    /// `keys/` (see `sigcache.rs`).
    pub fn verified_dir(&self) -> PathBuf {
        match self.dir.parent() {
            Some(home) if !home.as_os_str().is_empty() => home.join("verified"),
            _ => self.dir.join("verified"),
        }
    }

    fn user_dir(&self, user: &str) -> Result<PathBuf, WorkflowError> {
        names::check_user(user)?;
        Ok(self.dir.join(user))
    }

    /// Every key of `user` this machine holds: (secret, retired), current ones first. A
    /// file that is not a readable private key is passed over, so it cannot hide the
    /// user's good keys; when no key reads, the first such file's problem is the error.
    pub fn keys(&self, user: &str) -> Result<Vec<(SigningKey, bool)>, WorkflowError> {
        let dir = self.user_dir(user)?;
        let mut names: Vec<PathBuf> = match fs::read_dir(&dir) {
            Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(WorkflowError::io(&dir, e)),
        };
        names.sort();
        let mut out = Vec::new();
        let mut unreadable = None;
        for path in names {
            let retired = match path.extension().and_then(|x| x.to_str()) {
                Some("key") => false,
                Some("retired") => true,
                _ => continue,
            };
            match read_key(&path) {
                Ok(key) => out.push((key, retired)),
                Err(e) => {
                    unreadable.get_or_insert(e);
                }
            }
        }
        if let Some(e) = unreadable.filter(|_| out.is_empty()) {
            return Err(e);
        }
        out.sort_by_key(|(_, retired)| *retired);
        Ok(out)
    }

    /// The secret of `public`, if this machine holds it.
    pub fn find(&self, user: &str, public: &[u8; 32]) -> Result<Option<SigningKey>, WorkflowError> {
        Ok(self
            .keys(user)?
            .into_iter()
            .map(|(k, _)| k)
            .find(|k| k.verifying_key().as_bytes() == public))
    }

    /// The key `user` registers in a project that has none for them: the current one,
    /// made now if there is none.
    pub fn current_or_new(&self, user: &str) -> Result<SigningKey, WorkflowError> {
        if let Some((k, _)) = self.keys(user)?.into_iter().find(|(_, r)| !r) {
            return Ok(k);
        }
        let key = sign::generate().map_err(|why| WorkflowError::io(&self.dir, why))?;
        self.store(user, &key)
    }

    /// Writes a new key as current; if another process wrote one first, that one wins
    /// and is returned (two windows of one user must not register two keys).
    pub fn store(&self, user: &str, key: &SigningKey) -> Result<SigningKey, WorkflowError> {
        let dir = self.user_dir(user)?;
        create_private_dir(&dir)?;
        let name = dir.join(format!(
            "{}.key",
            fingerprint(key.verifying_key().as_bytes())
        ));
        // One temporary name per call, not per process: two threads storing a key for
        // one user (two tests, two workers) must not write, link and remove each other's.
        static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = dir.join(format!(".{}-{call}.tmp", std::process::id()));
        let mut opts = fs::OpenOptions::new();
        opts.write(true).create(true).truncate(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(0o600);
        }
        let mut f = opts.open(&tmp).map_err(|e| WorkflowError::io(&tmp, e))?;
        f.write_all(hex::encode(key.to_bytes()).as_bytes())
            .and_then(|_| f.sync_all())
            .map_err(|e| WorkflowError::io(&tmp, e))?;
        drop(f);
        // A hard link never replaces: exactly one writer makes the name.
        let linked = fs::hard_link(&tmp, &name);
        let _ = fs::remove_file(&tmp);
        match linked {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(WorkflowError::io(&name, e)),
        }
        regseg_core::atomic_file::sync_dir(&dir).map_err(|e| WorkflowError::io(&dir, e))?;
        Ok(self
            .keys(user)?
            .into_iter()
            .find(|(_, r)| !r)
            .map(|(k, _)| k)
            .unwrap_or_else(|| key.clone()))
    }

    /// After a rotation: `old` is kept as retired, no longer the current key.
    pub fn retire(&self, user: &str, old: &[u8; 32]) -> Result<(), WorkflowError> {
        let dir = self.user_dir(user)?;
        let fp = fingerprint(old);
        let from = dir.join(format!("{fp}.key"));
        if from.is_file() {
            let to = dir.join(format!("{fp}.retired"));
            fs::rename(&from, &to).map_err(|e| WorkflowError::io(&from, e))?;
        }
        Ok(())
    }
}

fn create_private_dir(dir: &Path) -> Result<(), WorkflowError> {
    fs::create_dir_all(dir).map_err(|e| WorkflowError::io(dir, e))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(dir, fs::Permissions::from_mode(0o700))
            .map_err(|e| WorkflowError::io(dir, e))?;
    }
    Ok(())
}

fn read_key(path: &Path) -> Result<SigningKey, WorkflowError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let meta = fs::metadata(path).map_err(|e| WorkflowError::io(path, e))?;
        if meta.permissions().mode() & 0o077 != 0 {
            return Err(WorkflowError::io(
                path,
                format!(
                    "a secret key readable by others (mode {:o}); `chmod 600` it",
                    meta.permissions().mode() & 0o777
                ),
            ));
        }
    }
    let text = regseg_core::confine::read_regular(path).map_err(|e| WorkflowError::io(path, e))?;
    let mut seed = [0u8; 32];
    hex::decode_to_slice(text.trim_ascii(), &mut seed)
        .map_err(|_| WorkflowError::io(path, "not a secret key (64 hex digits)"))?;
    Ok(SigningKey::from_bytes(&seed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_is_made_once_private_and_found_again() {
        let dir = tempfile::tempdir().unwrap();
        let store = KeyStore::at(dir.path().join("keys"));
        let k = store.current_or_new("ann").unwrap();
        assert_eq!(
            store.current_or_new("ann").unwrap().to_bytes(),
            k.to_bytes()
        );
        let public = k.verifying_key().to_bytes();
        assert!(store.find("ann", &public).unwrap().is_some());
        assert!(store.find("bob", &public).unwrap().is_none());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let file = dir
                .path()
                .join(format!("keys/ann/{}.key", fingerprint(&public)));
            assert_eq!(
                fs::metadata(&file).unwrap().permissions().mode() & 0o777,
                0o600
            );
            fs::set_permissions(&file, fs::Permissions::from_mode(0o644)).unwrap();
            let err = store.keys("ann").unwrap_err().to_string();
            assert!(err.contains("readable by others"), "{err}");
            fs::set_permissions(&file, fs::Permissions::from_mode(0o600)).unwrap();
        }
        // Retired keys are still found, but a new registration uses a current one.
        store.retire("ann", &public).unwrap();
        assert!(store.find("ann", &public).unwrap().is_some());
        let fresh = store.current_or_new("ann").unwrap();
        assert_ne!(fresh.to_bytes(), k.to_bytes());
        assert!(store.keys("../x").is_err(), "names are checked");
    }

    /// A stray or broken file beside a user's key does not hide the key.
    #[test]
    fn threads_storing_keys_for_one_user_at_once_all_succeed_and_agree() {
        let dir = tempfile::tempdir().unwrap();
        let store = KeyStore::at(dir.path().join("keys"));
        let keys: Vec<SigningKey> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..8)
                .map(|_| s.spawn(|| store.current_or_new("roy").unwrap()))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let current = store.current_or_new("roy").unwrap();
        // Each call returned a key this machine holds; the one current key is among them.
        for k in &keys {
            assert!(
                store
                    .find("roy", k.verifying_key().as_bytes())
                    .unwrap()
                    .is_some()
            );
        }
        assert!(keys.iter().any(|k| k.to_bytes() == current.to_bytes()));
    }

    #[test]
    fn a_bad_file_beside_a_key_does_not_hide_it() {
        let dir = tempfile::tempdir().unwrap();
        let store = KeyStore::at(dir.path().join("keys"));
        let k = store.current_or_new("ann").unwrap();
        let public = k.verifying_key().to_bytes();
        // Sorted first, before the real key's fingerprint; then one readable by others.
        let junk = dir.path().join("keys/ann/0000-junk.key");
        fs::write(&junk, "not hex").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(&junk, fs::Permissions::from_mode(0o600)).unwrap();
            let open = dir.path().join("keys/ann/0001-open.retired");
            fs::write(&open, hex::encode([7u8; 32])).unwrap();
            fs::set_permissions(&open, fs::Permissions::from_mode(0o644)).unwrap();
        }
        assert_eq!(store.keys("ann").unwrap().len(), 1);
        assert!(store.find("ann", &public).unwrap().is_some());
        assert_eq!(
            store.current_or_new("ann").unwrap().to_bytes(),
            k.to_bytes(),
            "the good key is found, no second one made"
        );
        // With no good key left, the broken file is the error, named.
        fs::remove_file(
            dir.path()
                .join(format!("keys/ann/{}.key", fingerprint(&public))),
        )
        .unwrap();
        let err = store.keys("ann").unwrap_err().to_string();
        assert!(
            err.contains("0000-junk.key") && err.contains("64 hex"),
            "{err}"
        );
    }
}
