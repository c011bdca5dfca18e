//! How swarm opens, writes and locks files.
//!
//! - A run or sweep directory has one writer at a time, held by an exclusive lock on its
//!   `.lock` file ([`DirLock`]).
//! - Outputs are opened without following a symbolic link at their own path, and inputs that
//!   swarm wrote itself are read only when they are regular files of a bounded size.
//! - Files are replaced atomically ([`write_atomic`]): a reader sees the old content or all
//!   of the new.

use std::fs;
use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

use crate::error::{Error, IoContext, Result};

/// The lock file of a run or sweep directory.
pub const LOCK_FILE: &str = ".lock";

/// `O_NOFOLLOW` for `OpenOptionsExt::custom_flags`.
fn no_follow() -> i32 {
    rustix::fs::OFlags::NOFOLLOW.bits() as i32
}

/// `O_NONBLOCK`, so that opening a FIFO to read does not wait for a writer.
fn no_block() -> i32 {
    rustix::fs::OFlags::NONBLOCK.bits() as i32
}

/// An exclusive lock on a directory's [`LOCK_FILE`], released when dropped (or when the
/// process ends, however it ends). The file holds the holder's process id.
#[derive(Debug)]
pub struct DirLock {
    _file: fs::File,
}

impl DirLock {
    /// Takes the lock of `dir`, which must exist, or fails at once with [`Error::Locked`]
    /// naming the process that holds it. `what` names the directory in messages.
    pub fn acquire(dir: &Path, what: &str) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(no_follow())
            .open(&path)
            .at("open the lock file", &path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = (&file).take(32).read_to_string(&mut text);
                return Err(Error::Locked {
                    what: what.to_string(),
                    dir: dir.to_path_buf(),
                    pid: text.trim().parse().ok(),
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(e).at("lock", &path),
        }
        file.set_len(0)
            .and_then(|()| file.write_all(format!("{}\n", std::process::id()).as_bytes()))
            .at("write the lock file", &path)?;
        Ok(DirLock { _file: file })
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory, synced, then
/// renamed, so `path` always holds either its old content or all of the new.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Some(name) = path.file_name() else {
        return Err(Error::Other(format!(
            "the output path {} has no file name",
            path.display()
        )));
    };
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    let result = (|| -> std::io::Result<()> {
        let mut file = fresh_file(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.at("write", path)
}

/// True when `dir` exists and holds anything.
pub fn is_nonempty_dir(dir: &Path) -> Result<bool> {
    match fs::read_dir(dir) {
        Ok(mut entries) => Ok(entries.next().is_some()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e).at("read directory", dir),
    }
}

/// Removes whatever is at the temporary name `tmp` (a stale file, or a link planted there),
/// so that nothing is written through it; nothing there is fine.
pub fn remove_stale(tmp: &Path) -> std::io::Result<()> {
    match fs::remove_file(tmp) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Creates the temporary file `tmp` afresh: whatever is at that name (a stale file, or a link
/// planted there) is removed first, never written through.
pub fn fresh_file(tmp: &Path) -> std::io::Result<fs::File> {
    remove_stale(tmp)?;
    fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)
}

/// Creates (or truncates) `path` for writing, refusing a symbolic link at `path` instead of
/// writing through it.
pub fn create_output(path: &Path) -> Result<fs::File> {
    refuse_link(path)?;
    fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .custom_flags(no_follow())
        .open(path)
        .at("create", path)
}

/// Opens an existing output to read and write, refusing a symbolic link at `path`.
pub fn open_output(path: &Path) -> Result<fs::File> {
    refuse_link(path)?;
    fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(no_follow())
        .open(path)
        .at("open", path)
}

/// Fails with [`Error::Link`] when `path` is a symbolic link.
pub fn refuse_link(path: &Path) -> Result<()> {
    if fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(Error::Link {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// Opens `path` to read it whole: it must be a regular file (not a FIFO, a device or a
/// directory, which could block or never end) of at most `max_bytes`.
pub fn open_regular(path: &Path, max_bytes: u64) -> Result<fs::File> {
    let file = fs::OpenOptions::new()
        .read(true)
        .custom_flags(no_block())
        .open(path)
        .at("read", path)?;
    let meta = file.metadata().at("read", path)?;
    if !meta.is_file() {
        return Err(Error::NotRegular {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > max_bytes {
        return Err(Error::TooLarge {
            path: path.to_path_buf(),
            size: meta.len(),
            limit: max_bytes,
        });
    }
    Ok(file)
}

/// Reads `path` whole through [`open_regular`].
pub fn read_regular(path: &Path, max_bytes: u64) -> Result<Vec<u8>> {
    let file = open_regular(path, max_bytes)?;
    let mut bytes = Vec::new();
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .at("read", path)?;
    if bytes.len() as u64 > max_bytes {
        return Err(Error::Grew {
            path: path.to_path_buf(),
        });
    }
    Ok(bytes)
}

/// The same file, compared by device and inode (so through links and `..`), when both exist.
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// The sha256 of `bytes`, as lowercase hex: how manifests and sweep indexes name the
/// scenario they ran.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    let digest = sha2::Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}
