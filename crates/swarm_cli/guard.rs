//! What swarm may touch on disk, and how it opens files.
//!
//! - `--force` replaces only files swarm writes, recognised by name in each kind of
//!   directory ([`DirKind`]); a directory holding anything else is refused and left alone.
//! - A run or sweep directory has one writer at a time, held by an exclusive lock on its
//!   `.lock` file ([`DirLock`]).
//! - Outputs are opened without following a symbolic link at their own path, and inputs that
//!   swarm wrote itself are read only when they are regular files of a bounded size.

use std::fs;
use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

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

/// The kinds of directory swarm writes, each with the names of what it writes there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirKind {
    /// The output directory of `swarm run` or of one run of a sweep.
    Run,
    /// A frames directory.
    Frames,
    /// A sweep directory.
    Sweep,
    /// A sweep's `runs/`: one run directory per run index.
    SweepRuns,
    /// A sweep's `logs/`: one log per run index.
    SweepLogs,
}

/// True for the temporary files swarm writes before renaming them: `.NAME.tmp`.
fn is_temp(name: &str) -> bool {
    name.len() > 5 && name.starts_with('.') && name.ends_with(".tmp")
}

fn is_index(text: &str) -> bool {
    !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit())
}

impl DirKind {
    /// What an entry named `name` of this kind of directory is when swarm wrote it: `Some(None)`
    /// for a file, `Some(Some(kind))` for a directory of that kind, `None` when swarm never
    /// writes it.
    fn own(self, name: &str, is_dir: bool) -> Option<Option<DirKind>> {
        let file = |ok: bool| (ok && !is_dir).then_some(None);
        match self {
            DirKind::Run => match name {
                "frames" if is_dir => Some(Some(DirKind::Frames)),
                "run.json" | "scenario.ron" | "trajectory.csv" | "trajectory.npy"
                | "checkpoint.bin" | "plot.png" | LOCK_FILE => file(true),
                _ => file(is_temp(name)),
            },
            DirKind::Frames => file(
                (name.starts_with("frame_") && name.ends_with(".png"))
                    || name == "frames.json"
                    || is_temp(name),
            ),
            DirKind::Sweep => match name {
                "runs" if is_dir => Some(Some(DirKind::SweepRuns)),
                "logs" if is_dir => Some(Some(DirKind::SweepLogs)),
                "sweep.json" | "tasks.jsonl" | "tasks.idx" | "sweep.ron" | "base.ron"
                | "sweep.sbatch" | "slurm_job" | "summary.csv" | "summary.png" | LOCK_FILE => {
                    file(true)
                }
                _ => file(is_temp(name)),
            },
            DirKind::SweepRuns => (is_dir && is_index(name)).then_some(Some(DirKind::Run)),
            DirKind::SweepLogs => file(name.strip_suffix(".log").is_some_and(is_index)),
        }
    }
}

/// What clearing a directory would remove, found before anything is removed.
#[derive(Default)]
struct Clearing {
    files: Vec<PathBuf>,
    /// Directories, deepest first once reversed.
    dirs: Vec<PathBuf>,
    /// Run directories inside, whose locks are taken before anything goes.
    runs: Vec<PathBuf>,
    foreign: Vec<PathBuf>,
}

/// Further entries an earlier run recorded as its own: a file (`None`) or a directory of a
/// kind, by path.
pub type Extra = (PathBuf, Option<DirKind>);

fn survey(
    dir: &Path,
    kind: DirKind,
    extra: &[Extra],
    keep_lock: bool,
    out: &mut Clearing,
) -> Result<()> {
    let entries =
        fs::read_dir(dir).with_context(|| format!("cannot read directory {}", dir.display()))?;
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot read directory {}", dir.display()))?;
        let path = entry.path();
        let name = entry.file_name();
        let file_type = entry
            .file_type()
            .with_context(|| format!("cannot inspect {}", path.display()))?;
        // A symbolic link is never swarm's: it is neither followed nor removed.
        let own = match name.to_str() {
            Some(name) if !file_type.is_symlink() => match extra.iter().find(|(p, _)| p == &path) {
                Some((_, None)) if file_type.is_file() => Some(None),
                Some((_, Some(sub))) if file_type.is_dir() => Some(Some(*sub)),
                _ => kind.own(name, file_type.is_dir()),
            },
            _ => None,
        };
        match own {
            None => out.foreign.push(path),
            Some(None) if keep_lock && name == LOCK_FILE => {}
            Some(None) => out.files.push(path),
            Some(Some(sub)) => {
                if sub == DirKind::Run {
                    out.runs.push(path.clone());
                }
                survey(&path, sub, &[], false, out)?;
                out.dirs.push(path);
            }
        }
    }
    Ok(())
}

/// Removes every output swarm wrote in `dir` (a directory of `kind`), and nothing else:
/// when `dir` holds anything swarm does not write there, nothing is removed and the command
/// is refused with the first few such names. `extra` lists further entries of `dir` that an
/// earlier run recorded as its own (an animation or a frames directory of another name). The
/// directory's own lock file stays; the locks of run directories inside are taken first, so
/// a run that is still being written is never cleared.
pub fn clear_own(dir: &Path, kind: DirKind, extra: &[Extra], what: &str) -> Result<()> {
    let Some(plan) = own_entries(dir, kind, extra, what)? else {
        return Ok(());
    };
    let _locks: Vec<DirLock> = plan
        .runs
        .iter()
        .map(|run| DirLock::acquire(run, "run directory"))
        .collect::<Result<_>>()?;
    for file in &plan.files {
        fs::remove_file(file).with_context(|| format!("cannot remove {}", file.display()))?;
    }
    for run in &plan.runs {
        let _ = fs::remove_file(run.join(LOCK_FILE));
    }
    for sub in &plan.dirs {
        fs::remove_dir(sub).with_context(|| format!("cannot remove {}", sub.display()))?;
    }
    Ok(())
}

/// The check of [`clear_own`], which writes and removes nothing: it fails when `dir` holds
/// anything swarm does not write there. Commands call it before they create anything, so
/// that a refused command leaves no trace (not even a lock file).
pub fn check_own(dir: &Path, kind: DirKind, extra: &[Extra], what: &str) -> Result<()> {
    own_entries(dir, kind, extra, what).map(|_| ())
}

fn own_entries(dir: &Path, kind: DirKind, extra: &[Extra], what: &str) -> Result<Option<Clearing>> {
    if !dir.exists() {
        return Ok(None);
    }
    let mut plan = Clearing::default();
    survey(dir, kind, extra, true, &mut plan)?;
    if !plan.foreign.is_empty() {
        let shown: Vec<String> = plan
            .foreign
            .iter()
            .take(5)
            .map(|p| {
                let rel = p.strip_prefix(dir).unwrap_or(p);
                format!("{:?}", rel.display().to_string())
            })
            .collect();
        let more = match plan.foreign.len() {
            n if n > 5 => format!(" and {} more", n - 5),
            _ => String::new(),
        };
        bail!(
            "{what} {} holds {} that swarm did not write ({}{more}); --force replaces only swarm's own outputs, so move them away or choose another directory",
            dir.display(),
            if plan.foreign.len() == 1 {
                "an entry"
            } else {
                "entries"
            },
            shown.join(", ")
        );
    }
    Ok(Some(plan))
}

/// An exclusive lock on a directory's [`LOCK_FILE`], released when dropped (or when the
/// process ends, however it ends). The file holds the holder's process id.
#[derive(Debug)]
pub struct DirLock {
    _file: fs::File,
}

impl DirLock {
    /// Takes the lock of `dir`, which must exist, or fails at once naming the process that
    /// holds it.
    pub fn acquire(dir: &Path, what: &str) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(no_follow())
            .open(&path)
            .with_context(|| format!("cannot open the lock file {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = (&file).take(32).read_to_string(&mut text);
                let holder = match text.trim().parse::<u32>() {
                    Ok(pid) => format!("swarm process {pid}"),
                    Err(_) => "another swarm process".to_string(),
                };
                bail!(
                    "{what} {} is being written by {holder}; wait for it to finish or stop it, then try again",
                    dir.display()
                );
            }
            Err(fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock {}", path.display()));
            }
        }
        file.set_len(0)
            .and_then(|()| file.write_all(format!("{}\n", std::process::id()).as_bytes()))
            .with_context(|| format!("cannot write the lock file {}", path.display()))?;
        Ok(DirLock { _file: file })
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
        .with_context(|| format!("cannot create {}", path.display()))
}

/// Opens an existing output to read and write, refusing a symbolic link at `path`.
pub fn open_output(path: &Path) -> Result<fs::File> {
    refuse_link(path)?;
    fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(no_follow())
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))
}

fn refuse_link(path: &Path) -> Result<()> {
    if fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        bail!(
            "{} is a symbolic link; swarm writes its outputs only as plain files, so remove the link",
            path.display()
        );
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
        .with_context(|| format!("cannot read {}", path.display()))?;
    let meta = file
        .metadata()
        .with_context(|| format!("cannot read {}", path.display()))?;
    if !meta.is_file() {
        bail!(
            "{} is not a regular file; swarm reads only the plain files it wrote",
            path.display()
        );
    }
    if meta.len() > max_bytes {
        bail!(
            "{} holds {} bytes, more than the {max_bytes} such a file can hold; it is not one swarm wrote",
            path.display(),
            meta.len()
        );
    }
    Ok(file)
}

/// Reads `path` whole through [`open_regular`].
pub fn read_regular(path: &Path, max_bytes: u64) -> Result<Vec<u8>> {
    let file = open_regular(path, max_bytes)?;
    let mut bytes = Vec::new();
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.len() as u64 > max_bytes {
        bail!("{} grew while it was read", path.display());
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

/// Checks that the file output `path` (given by `flag`) may be written: an existing file is
/// replaced only with `force`, never when it is one of `protected` (the command's inputs and
/// the run files it reads), and never through a symbolic link.
pub fn check_file_output(
    flag: &str,
    path: &Path,
    force: bool,
    protected: &[PathBuf],
) -> Result<()> {
    if let Some(p) = protected.iter().find(|p| same_file(p, path)) {
        bail!(
            "{flag} {} is {}, which swarm reads and never replaces; choose another file",
            path.display(),
            p.display()
        );
    }
    refuse_link(path)?;
    if path.is_dir() {
        bail!("{flag} {} is a directory; give a file name", path.display());
    }
    if path.exists() && !force {
        bail!(
            "{flag} {} already exists; pass --force to replace it, or choose another file",
            path.display()
        );
    }
    Ok(())
}

/// Refuses a path that is not valid UTF-8: run plans and manifests record paths as text,
/// and a path that cannot be recorded would stop a checkpoint halfway through a run.
pub fn utf8_path<'a>(what: &str, path: &'a Path) -> Result<&'a str> {
    path.to_str().with_context(|| {
        format!(
            "{what} {} is not valid UTF-8; swarm records its paths as text, so choose a UTF-8 name",
            path.display()
        )
    })
}
