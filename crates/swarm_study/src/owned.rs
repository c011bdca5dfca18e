//! What `--force` may remove: only files swarm writes, recognised by name in each kind of
//! directory ([`DirKind`]). A directory holding anything else is refused and left alone.

use std::fs;
use std::path::{Path, PathBuf};

use crate::disk::{DirLock, LOCK_FILE};
use crate::error::{Error, IoContext, Result};
use crate::run_dir::RunDir;
use crate::sweep::SweepDir;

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
                RunDir::FRAMES if is_dir => Some(Some(DirKind::Frames)),
                RunDir::MANIFEST
                | RunDir::SCENARIO
                | RunDir::TRAJECTORY_CSV
                | RunDir::TRAJECTORY_NPY
                | RunDir::CHECKPOINT
                | RunDir::PLOT
                | LOCK_FILE => file(true),
                _ => file(is_temp(name)),
            },
            DirKind::Frames => file(
                (name.starts_with("frame_") && name.ends_with(".png"))
                    || name == RunDir::FRAMES_INDEX
                    || is_temp(name),
            ),
            DirKind::Sweep => match name {
                SweepDir::RUNS if is_dir => Some(Some(DirKind::SweepRuns)),
                SweepDir::LOGS if is_dir => Some(Some(DirKind::SweepLogs)),
                SweepDir::INDEX
                | SweepDir::TASKS
                | SweepDir::TASK_OFFSETS
                | SweepDir::SWEEP
                | SweepDir::BASE
                | SweepDir::SBATCH
                | SweepDir::SLURM_JOB
                | SweepDir::SUMMARY_CSV
                | SweepDir::SUMMARY_PNG
                | LOCK_FILE => file(true),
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
    for entry in fs::read_dir(dir).at("read directory", dir)? {
        let entry = entry.at("read directory", dir)?;
        let path = entry.path();
        let name = entry.file_name();
        let file_type = entry.file_type().at("inspect", &path)?;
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
/// when `dir` holds anything swarm does not write there, nothing is removed and
/// [`Error::Foreign`] names what it holds. `extra` lists further entries of `dir` that an
/// earlier run recorded as its own (an animation or a frames directory of another name). The
/// directory's own lock file stays; the locks of run directories inside are taken first, so
/// a run that is still being written is never cleared. `what` names the directory in
/// messages.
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
        fs::remove_file(file).at("remove", file)?;
    }
    for run in &plan.runs {
        let _ = fs::remove_file(run.join(LOCK_FILE));
    }
    for sub in &plan.dirs {
        fs::remove_dir(sub).at("remove", sub)?;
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
        return Err(Error::Foreign {
            what: what.to_string(),
            dir: dir.to_path_buf(),
            entries: plan.foreign,
        });
    }
    Ok(Some(plan))
}
