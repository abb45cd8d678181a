//! Durable file writes: temp file in the same folder, fsync, rename, fsync the folder.
//!
//! A reader (or a crash) sees either the old file or the new one, never half of it. Every
//! file regseg replaces goes through here: [`write_atomic`] for bytes in memory,
//! [`write_atomic_with`] for anything that makes the file itself (a streamed writer, a
//! library that writes to a path, a hard link).

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically and durably, replacing any existing file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |tmp| {
        let mut file = OpenOptions::new().write(true).create_new(true).open(tmp)?;
        file.write_all(bytes)
    })
}

/// Writes `path` atomically and durably through a buffered writer: `fill` writes the
/// content (a stream of lines, say) into a new temporary file.
pub fn write_atomic_stream<E: From<io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), E> {
    write_atomic_with(path, |tmp| {
        let file = OpenOptions::new().write(true).create_new(true).open(tmp)?;
        let mut out = BufWriter::new(file);
        fill(&mut out)?;
        out.into_inner().map_err(|e| e.into_error())?;
        Ok(())
    })
}

/// Replaces `path` atomically and durably with a file that `make` creates at the temporary
/// path it is given (beside `path`, a hidden name). Then the temporary file is fsync'd,
/// renamed over `path` and the folder fsync'd. On any error the temporary file is removed
/// and `path` is left as it was.
pub fn write_atomic_with<E: From<io::Error>>(
    path: &Path,
    make: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let (dir, tmp) = temp_path(path)?;
    let result = make(&tmp).and_then(|()| {
        File::open(&tmp)?.sync_all()?;
        fs::rename(&tmp, path)?;
        sync_dir(&dir)?;
        Ok(())
    });
    if result.is_err() {
        // Leave nothing behind that could be mistaken for data.
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The folder of `path` and a temporary name in it that no other write uses:
/// `.<name>.tmp-<pid>-<n>` (hidden, so folder listings skip it).
fn temp_path(path: &Path) -> io::Result<(PathBuf, PathBuf)> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "path has no file name"))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        unique_suffix()
    ));
    Ok((dir.to_path_buf(), tmp))
}

/// Makes a rename or create in `dir` durable.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

fn unique_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    COUNTER.fetch_add(1, Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_content_and_leaves_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_make_leaves_the_old_file_and_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, b"old").unwrap();
        let err = write_atomic_with(&p, |tmp| {
            fs::write(tmp, b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "disk full");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_stream_or_a_made_file_replaces_the_old_one() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("lines.jsonl");
        write_atomic(&p, b"old\n").unwrap();
        write_atomic_stream(&p, |out| {
            for i in 0..3 {
                writeln!(out, "{i}")?;
            }
            io::Result::Ok(())
        })
        .unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "0\n1\n2\n");
        let src = dir.path().join("src");
        fs::write(&src, b"linked").unwrap();
        write_atomic_with(&p, |tmp| fs::hard_link(&src, tmp)).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"linked");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn missing_folder_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/a.json");
        assert!(write_atomic(&p, b"x").is_err());
    }
}
