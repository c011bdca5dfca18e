//! The errors of reading and writing swarm's directories.

use std::path::PathBuf;

/// What went wrong with a run or sweep directory, or a file in one. Every variant names the
/// path; the message is meant for the person who typed the command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A system call on `path` failed.
    #[error("cannot {action} {}", path.display())]
    Io {
        /// What was being done: `read`, `create`, `remove`, …
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A file swarm reads back is a FIFO, a device or a directory.
    #[error("{} is not a regular file; swarm reads only the plain files it wrote", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
    },
    /// A file swarm reads back is larger than any it writes.
    #[error("{} holds {size} bytes, more than the {limit} such a file can hold; it is not one swarm wrote", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size in bytes.
        size: u64,
        /// The most swarm reads.
        limit: u64,
    },
    /// A file grew while it was read whole.
    #[error("{} grew while it was read", path.display())]
    Grew {
        /// The file.
        path: PathBuf,
    },
    /// An output path is a symbolic link, which swarm never writes through.
    #[error("{} is a symbolic link; swarm writes its outputs only as plain files, so remove the link", path.display())]
    Link {
        /// The link.
        path: PathBuf,
    },
    /// A file swarm wrote no longer holds what swarm wrote.
    #[error("{} is damaged: {reason}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A directory is not the kind it was given as, because its index file cannot be read.
    #[error("{} is not a {kind} directory: cannot read {file}", dir.display())]
    NotADir {
        /// `run` or `sweep`.
        kind: &'static str,
        /// The directory.
        dir: PathBuf,
        /// The file that names its kind: `run.json` or `sweep.json`.
        file: &'static str,
        /// Why it could not be read.
        #[source]
        source: Box<Error>,
    },
    /// Another process holds a directory's lock.
    #[error("{what} {} is being written by {}; wait for it to finish or stop it, then try again", dir.display(), holder(*pid))]
    Locked {
        /// What the directory is to the command: `output directory`, `run directory`, …
        what: String,
        /// The directory.
        dir: PathBuf,
        /// The holder's process id, as its lock file says.
        pid: Option<u32>,
    },
    /// `--force` was asked to clear a directory that holds what swarm did not write.
    #[error("{what} {} holds {} that swarm did not write ({}); --force replaces only swarm's own outputs, so move them away or choose another directory", dir.display(), if entries.len() == 1 { "an entry" } else { "entries" }, shown(dir, entries))]
    Foreign {
        /// What the directory is to the command.
        what: String,
        /// The directory.
        dir: PathBuf,
        /// Every entry swarm did not write, with its full path.
        entries: Vec<PathBuf>,
    },
    /// A trajectory row is malformed or names a vehicle outside the scenario.
    #[error("{}:{at}: {reason}", path.display())]
    Row {
        /// The trajectory.
        path: PathBuf,
        /// The line (CSV) or `row K` (NPY).
        at: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A file is not in the form swarm writes.
    #[error("{}: {reason}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// Anything else, said in a sentence that names its path.
    #[error("{0}")]
    Other(String),
}

/// A `Result` of [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

fn holder(pid: Option<u32>) -> String {
    match pid {
        Some(pid) => format!("swarm process {pid}"),
        None => "another swarm process".to_string(),
    }
}

/// The first five of `entries`, relative to `dir`, and how many more.
fn shown(dir: &std::path::Path, entries: &[PathBuf]) -> String {
    let names: Vec<String> = entries
        .iter()
        .take(5)
        .map(|p| {
            let rel = p.strip_prefix(dir).unwrap_or(p);
            format!("{:?}", rel.display().to_string())
        })
        .collect();
    let more = match entries.len() {
        n if n > 5 => format!(" and {} more", n - 5),
        _ => String::new(),
    };
    format!("{}{more}", names.join(", "))
}

/// Attaches a path and an action to an I/O error.
pub(crate) trait IoContext<T> {
    /// `cannot {action} {path}`.
    fn at(self, action: &'static str, path: &std::path::Path) -> Result<T>;
}

impl<T> IoContext<T> for std::io::Result<T> {
    fn at(self, action: &'static str, path: &std::path::Path) -> Result<T> {
        self.map_err(|source| Error::Io {
            action,
            path: path.to_path_buf(),
            source,
        })
    }
}
