//! A run directory: the files `swarm run` writes, its manifest `run.json`, and its lock.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::disk::{DirLock, read_regular, write_atomic};
use crate::error::{Error, Result};

/// The directory of one run, as `swarm run --out` or one run of a sweep writes it. It names
/// every file of a run; nothing else spells those names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// The manifest.
    pub const MANIFEST: &'static str = "run.json";
    /// The scenario as it ran, with every override applied.
    pub const SCENARIO: &'static str = "scenario.ron";
    /// The trajectory as CSV.
    pub const TRAJECTORY_CSV: &'static str = "trajectory.csv";
    /// The trajectory as NPY.
    pub const TRAJECTORY_NPY: &'static str = "trajectory.npy";
    /// The checkpoint a run resumes from.
    pub const CHECKPOINT: &'static str = "checkpoint.bin";
    /// What `swarm plot` writes by default.
    pub const PLOT: &'static str = "plot.png";
    /// The frames directory, unless `--frames` names another.
    pub const FRAMES: &'static str = "frames";
    /// The index of a frames directory, inside it.
    pub const FRAMES_INDEX: &'static str = "frames.json";

    /// The file name of frame `index` in a frames directory.
    pub fn frame_name(index: usize) -> String {
        format!("frame_{index:06}.png")
    }

    /// The run directory at `path`, which need not exist yet.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir { path: path.into() }
    }

    /// The directory itself.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `run.json`.
    pub fn manifest_path(&self) -> PathBuf {
        self.path.join(Self::MANIFEST)
    }

    /// `scenario.ron`.
    pub fn scenario_path(&self) -> PathBuf {
        self.path.join(Self::SCENARIO)
    }

    /// `checkpoint.bin`.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.path.join(Self::CHECKPOINT)
    }

    /// The trajectory file of `format`.
    pub fn trajectory_path(&self, format: TrajectoryFormat) -> PathBuf {
        self.path.join(format.file_name())
    }

    /// The trajectory this run holds, CSV or NPY, whichever is there.
    pub fn trajectory_file(&self) -> Option<PathBuf> {
        [TrajectoryFormat::Csv, TrajectoryFormat::Npy]
            .iter()
            .map(|f| self.trajectory_path(*f))
            .find(|p| p.is_file())
    }

    /// Reads the manifest; see [`Manifest::read`].
    pub fn manifest(&self) -> Result<Manifest> {
        Manifest::read(&self.path)
    }

    /// True when the manifest can be read and says the run is complete.
    pub fn is_complete(&self) -> bool {
        self.manifest()
            .is_ok_and(|m| m.status == RunStatus::Complete)
    }

    /// Takes the directory's lock; see [`DirLock::acquire`].
    pub fn lock(&self, what: &str) -> Result<DirLock> {
        DirLock::acquire(&self.path, what)
    }
}

/// The status of a run, as `run.json` records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Outputs are being written and are incomplete.
    Running,
    /// The run stopped early on a signal.
    Interrupted,
    /// The run stopped on an error (`error` says which); outputs up to `step` are
    /// complete, and a checkpoint, if any, resumes it.
    Failed,
    /// Every output is complete.
    Complete,
}

/// The run manifest, `run.json`: written and read through this one type.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// The version of swarm that wrote it.
    pub swarm_version: String,
    /// This run's identity, drawn when it starts and kept through resumes; its checkpoint
    /// carries the same, so a checkpoint from another run is refused. Empty in the
    /// manifests of older versions.
    #[serde(default)]
    pub run_id: String,
    /// The scenario as given on the command line.
    pub scenario_file: String,
    /// The sha256 of `scenario.ron` in the output directory.
    pub scenario_sha256: String,
    /// The effective settings after overrides.
    pub settings: Settings,
    /// The number of agents.
    pub agents: u64,
    /// Where the run is.
    pub status: RunStatus,
    /// The frames written, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<FramesInfo>,
    /// The last step whose outputs are complete.
    pub step: u64,
    /// Why the run failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Contacts summed over the steps run, for scenarios with contacts, obstacles or walls.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<ContactTotals>,
    /// How long things took.
    pub timings: Timings,
}

/// What `run.json` says about frames.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FramesInfo {
    /// The frames directory.
    pub dir: String,
    /// A frame every this many steps.
    pub every: u64,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Frames written so far.
    pub count: usize,
    /// The animated GIF, once asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gif: Option<String>,
    /// The MP4, once asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mp4: Option<String>,
}

/// The effective settings of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Settings {
    /// Updates to run.
    pub steps: u64,
    /// The seed.
    pub seed: u64,
    /// Threads of the compute pool actually used.
    pub threads: usize,
    /// Trajectory interval.
    pub record_every: u64,
    /// The `--set` overrides, in order.
    pub overrides: Vec<String>,
    /// `f64` or `f32`.
    pub precision: String,
    /// The kernels' SIMD path: `baseline`, `avx2` or `avx512`.
    pub simd: String,
}

/// Contacts summed over the steps of a run (of every session of a resumed one).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContactTotals {
    /// Pairs of vehicles in contact, summed over steps.
    pub vehicle_pairs: u64,
    /// Vehicles touching an obstacle or a wall, summed over steps.
    pub obstacle: u64,
}

/// Timings of a run.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Timings {
    /// Start, in seconds since the Unix epoch.
    pub started_unix: f64,
    /// End, in seconds since the Unix epoch, once finished.
    pub finished_unix: Option<f64>,
    /// Wall time so far, in seconds.
    pub wall_seconds: f64,
    /// Seconds spent stepping the simulation.
    pub simulate_seconds: f64,
    /// Updates per second of simulation time.
    pub steps_per_second: f64,
}

impl Manifest {
    /// The largest `run.json` read, with room to spare.
    pub const MAX_BYTES: u64 = 1 << 20;

    /// Reads `dir/run.json`: a regular file of at most [`Manifest::MAX_BYTES`], in this
    /// type's form. A file that cannot be read is [`Error::NotADir`]; one that does not
    /// parse is [`Error::Damaged`].
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(RunDir::MANIFEST);
        let bytes = read_regular(&path, Self::MAX_BYTES).map_err(|source| Error::NotADir {
            kind: "run",
            dir: dir.to_path_buf(),
            file: RunDir::MANIFEST,
            source: Box::new(source),
        })?;
        serde_json::from_slice(&bytes).map_err(|e| Error::Damaged {
            path,
            reason: e.to_string(),
        })
    }

    /// Writes the manifest atomically to `dir/run.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Other(format!("cannot encode run.json: {e}")))?;
        text.push('\n');
        write_atomic(&dir.join(RunDir::MANIFEST), text.as_bytes())
    }
}

/// Seconds since the Unix epoch, as manifests record times.
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// How the trajectory is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryFormat {
    /// `trajectory.csv`: `step,id,x,y,theta`, floats in shortest round-trip form.
    #[default]
    Csv,
    /// `trajectory.npy`: a little-endian float64 array of shape (records, vehicles, 5) holding
    /// step, id, x, y and theta, as `numpy.load` reads it.
    Npy,
}

impl TrajectoryFormat {
    /// The file name in the run directory.
    pub fn file_name(self) -> &'static str {
        match self {
            TrajectoryFormat::Csv => RunDir::TRAJECTORY_CSV,
            TrajectoryFormat::Npy => RunDir::TRAJECTORY_NPY,
        }
    }
}

/// The number of recorded steps of a run of `steps` updates recorded every `every`: step 0,
/// every multiple of `every`, and the last.
pub fn n_records(steps: u64, every: u64) -> u64 {
    1 + steps / every + u64::from(!steps.is_multiple_of(every))
}
