//! A sweep directory: the files `swarm sweep` writes, its index `sweep.json`, and the task
//! index each run reads its own line from.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use swarm_scenario::SweepRun;

use crate::disk::{open_regular, read_regular, write_atomic};
use crate::error::{Error, IoContext, Result};
use crate::run_dir::RunDir;

/// The directory of a sweep. It names every file of a sweep; nothing else spells those
/// names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepDir {
    path: PathBuf,
}

impl SweepDir {
    /// The expanded sweep.
    pub const INDEX: &'static str = "sweep.json";
    /// The task index's lines: the sweep without its runs, then one run per line.
    pub const TASKS: &'static str = "tasks.jsonl";
    /// Where each line of [`SweepDir::TASKS`] starts, as little-endian u64.
    pub const TASK_OFFSETS: &'static str = "tasks.idx";
    /// The sweep file as given.
    pub const SWEEP: &'static str = "sweep.ron";
    /// The base scenario every run starts from.
    pub const BASE: &'static str = "base.ron";
    /// The Slurm job script.
    pub const SBATCH: &'static str = "sweep.sbatch";
    /// The Slurm job id.
    pub const SLURM_JOB: &'static str = "slurm_job";
    /// `sweep collect`'s table.
    pub const SUMMARY_CSV: &'static str = "summary.csv";
    /// `sweep collect`'s plot.
    pub const SUMMARY_PNG: &'static str = "summary.png";
    /// The run directories.
    pub const RUNS: &'static str = "runs";
    /// One log per run.
    pub const LOGS: &'static str = "logs";
    /// The largest index file read: a sweep of [`swarm_scenario::MAX_SWEEP_RUNS`] runs with
    /// long values, with room to spare.
    pub const MAX_INDEX_BYTES: u64 = 2 << 30;

    /// The sweep directory at `path`, which need not exist yet.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        SweepDir { path: path.into() }
    }

    /// The directory itself.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A file of the sweep, by one of this type's names.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Where run `index` lives, relative to the sweep directory.
    pub fn run_dir_name(index: u64) -> String {
        format!("{}/{index}", Self::RUNS)
    }

    /// The directory of run `run`.
    pub fn run(&self, run: &IndexedRun) -> RunDir {
        RunDir::new(self.path.join(&run.dir))
    }

    /// The log of run `index`.
    pub fn log(&self, index: u64) -> PathBuf {
        self.path.join(Self::LOGS).join(format!("{index}.log"))
    }

    /// Reads and checks `sweep.json`.
    pub fn index(&self) -> Result<SweepIndex> {
        let path = self.file(Self::INDEX);
        let bytes =
            read_regular(&path, Self::MAX_INDEX_BYTES).map_err(|source| Error::NotADir {
                kind: "sweep",
                dir: self.path.clone(),
                file: Self::INDEX,
                source: Box::new(source),
            })?;
        let index: SweepIndex =
            serde_json::from_slice(&bytes).map_err(|e| damaged(&path, e.to_string()))?;
        index.check().map_err(|why| damaged(&path, why))?;
        Ok(index)
    }

    /// Writes `sweep.json` and the task index.
    pub fn write_index(&self, index: &SweepIndex) -> Result<()> {
        let mut text = serde_json::to_string_pretty(index).map_err(encode(Self::INDEX))?;
        text.push('\n');
        write_atomic(&self.file(Self::INDEX), text.as_bytes())?;
        self.write_task_index(index)
    }

    /// Writes `tasks.jsonl` (the index without its runs on the first line, then one run per
    /// line) and `tasks.idx` (where each line starts, as little-endian u64), so that a task
    /// reads its own line and not the whole sweep: `sweep.json` of a million runs is 300 MB.
    fn write_task_index(&self, index: &SweepIndex) -> Result<()> {
        let head = SweepIndex {
            runs: Vec::new(),
            ..index.clone()
        };
        let mut lines = serde_json::to_string(&head).map_err(encode(Self::TASKS))?;
        lines.push('\n');
        let mut offsets: Vec<u8> = Vec::with_capacity(8 * (index.runs.len() + 2));
        offsets.extend_from_slice(&0u64.to_le_bytes());
        for run in &index.runs {
            offsets.extend_from_slice(&(lines.len() as u64).to_le_bytes());
            lines.push_str(&serde_json::to_string(run).map_err(encode(Self::TASKS))?);
            lines.push('\n');
        }
        offsets.extend_from_slice(&(lines.len() as u64).to_le_bytes());
        write_atomic(&self.file(Self::TASKS), lines.as_bytes())?;
        write_atomic(&self.file(Self::TASK_OFFSETS), &offsets)
    }

    /// The index without its runs, and run `index`, read from the task index alone; `None`
    /// when the directory has no task index (a sweep expanded by an older swarm).
    pub fn task(&self, index: u64) -> Result<Option<(SweepIndex, IndexedRun)>> {
        let (idx_path, lines_path) = (self.file(Self::TASK_OFFSETS), self.file(Self::TASKS));
        if !idx_path.exists() {
            return Ok(None);
        }
        let damaged = |why: String| {
            Error::Other(format!(
                "the task index of {} ({} and {}) is damaged: {why}",
                self.path.display(),
                Self::TASKS,
                Self::TASK_OFFSETS
            ))
        };
        let mut idx = open_regular(&idx_path, Self::MAX_INDEX_BYTES)?;
        let n_runs = (idx.metadata().at("read", &idx_path)?.len() / 8).saturating_sub(2);
        if index >= n_runs {
            return Err(Error::Other(format!(
                "{} has runs 0..{n_runs}, not {index}",
                self.path.display()
            )));
        }
        let mut offset = |k: u64| -> Result<u64> {
            let mut word = [0u8; 8];
            idx.seek(SeekFrom::Start(8 * k))
                .and_then(|_| idx.read_exact(&mut word))
                .at("read", &idx_path)?;
            Ok(u64::from_le_bytes(word))
        };
        let (h0, h1) = (offset(0)?, offset(1)?);
        let (r0, r1) = (offset(index + 1)?, offset(index + 2)?);
        let mut lines = open_regular(&lines_path, Self::MAX_INDEX_BYTES)?;
        let len = lines.metadata().at("read", &lines_path)?.len();
        let mut line = |a: u64, b: u64| -> Result<Vec<u8>> {
            if !(a < b && b <= len && b - a <= 1 << 26) {
                return Err(damaged(format!(
                    "the line from byte {a} to {b} is not in {}",
                    Self::TASKS
                )));
            }
            let mut bytes = vec![0u8; (b - a) as usize];
            lines
                .seek(SeekFrom::Start(a))
                .and_then(|_| lines.read_exact(&mut bytes))
                .at("read", &lines_path)?;
            Ok(bytes)
        };
        let head: SweepIndex = serde_json::from_slice(&line(h0, h1)?)
            .map_err(|e| damaged(format!("its first line: {e}")))?;
        let run: IndexedRun = serde_json::from_slice(&line(r0, r1)?)
            .map_err(|e| damaged(format!("run {index}: {e}")))?;
        head.check_run(index as usize, &run).map_err(damaged)?;
        Ok(Some((head, run)))
    }

    /// The runs of `index` that are not complete, by index.
    pub fn missing_runs(&self, index: &SweepIndex) -> Vec<u64> {
        index
            .runs
            .iter()
            .filter(|r| !self.run(r).is_complete())
            .map(|r| r.run.index)
            .collect()
    }
}

fn damaged(path: &Path, reason: String) -> Error {
    Error::Damaged {
        path: path.to_path_buf(),
        reason,
    }
}

fn encode(file: &'static str) -> impl Fn(serde_json::Error) -> Error {
    move |e| Error::Other(format!("cannot encode {file}: {e}"))
}

/// `DIR/sweep.json`: the expanded sweep, which every task reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepIndex {
    /// The version of swarm that expanded it.
    pub swarm_version: String,
    /// The sweep file's name.
    pub sweep_file: String,
    /// The sha256 of the base scenario, `DIR/base.ron`.
    pub base_sha256: String,
    /// The sweep's seed.
    pub seed: u64,
    /// Runs per combination.
    pub replicates: u32,
    /// The parameter paths.
    pub parameters: Vec<String>,
    /// Trajectory interval of every run.
    pub record_every: u64,
    /// Checkpoint interval of every run.
    pub checkpoint_every: Option<u64>,
    /// Every run, with its directory.
    pub runs: Vec<IndexedRun>,
}

/// One run as `sweep.json` lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndexedRun {
    /// The run directory, relative to the sweep directory.
    pub dir: String,
    /// The run.
    #[serde(flatten)]
    pub run: SweepRun,
}

impl SweepIndex {
    /// What every reader relies on: run `k` is index `k`, lives in `runs/k`, and has one
    /// value per parameter, so a changed file can never send a task outside the sweep.
    pub fn check(&self) -> std::result::Result<(), String> {
        for (k, r) in self.runs.iter().enumerate() {
            self.check_run(k, r)?;
        }
        Ok(())
    }

    /// [`SweepIndex::check`] of one run, `k`.
    fn check_run(&self, k: usize, r: &IndexedRun) -> std::result::Result<(), String> {
        if r.run.index != k as u64 {
            return Err(format!("runs[{k}] has index {}", r.run.index));
        }
        let dir = SweepDir::run_dir_name(r.run.index);
        if r.dir != dir {
            return Err(format!("runs[{k}].dir is {:?}, not {dir:?}", r.dir));
        }
        if r.run.values.len() != self.parameters.len() {
            return Err(format!(
                "runs[{k}] has {} values for {} parameters",
                r.run.values.len(),
                self.parameters.len()
            ));
        }
        Ok(())
    }

    /// Everything that decides the runs' outputs, to tell whether a directory holds the same
    /// sweep.
    pub fn same_study(&self, other: &SweepIndex) -> bool {
        self.base_sha256 == other.base_sha256
            && self.runs == other.runs
            && self.record_every == other.record_every
            && self.checkpoint_every == other.checkpoint_every
    }

    /// The column of parameter `name`, if the sweep has it.
    pub fn parameter(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|q| q == name)
    }
}

/// Run indices as ranges: `0-3,5,7-9`.
pub fn ranges(indices: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < indices.len() {
        let start = indices[k];
        let mut end = start;
        while k + 1 < indices.len() && indices[k + 1] == end + 1 {
            k += 1;
            end = indices[k];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        k += 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_join_runs_of_consecutive_indices() {
        assert_eq!(ranges(&[]), "");
        assert_eq!(ranges(&[4]), "4");
        assert_eq!(ranges(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
    }
}
