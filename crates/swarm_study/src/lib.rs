//! swarm's results on disk, for every front end (the command line, and later the Python
//! package and the live view):
//!
//! - [`RunDir`]: the files of one run, its manifest ([`Manifest`]) and its lock;
//! - [`TrajectoryWriter`] and [`read_trajectory`]: the trajectory, CSV or NPY;
//! - [`SweepDir`] and [`SweepIndex`]: the files of a sweep, and its index;
//! - [`Metric`], [`Metrics`] and [`summary_csv`]: what a study measures of each run;
//! - [`disk`]: atomic writes, locks, and files opened without following links;
//! - [`owned`]: what `--force` may remove.
//!
//! Every fallible call returns an [`Error`] that names its path. The crate does no
//! simulation; the scenarios it reads come from `swarm_scenario`.

#![forbid(unsafe_code)]

pub mod disk;
mod error;
pub mod owned;
mod run_dir;
mod summary;
mod sweep;
mod trajectory;

pub use disk::{DirLock, sha256_hex, write_atomic};
pub use error::{Error, Result};
pub use owned::{DirKind, check_own, clear_own};
pub use run_dir::{
    ContactTotals, FramesInfo, Manifest, RunDir, RunStatus, Settings, Timings, TrajectoryFormat,
    n_records, unix_now,
};
pub use summary::{Metric, Metrics, summary_csv};
pub use sweep::{IndexedRun, SweepDir, SweepIndex, ranges};
pub use trajectory::{
    TrajectoryRow, TrajectoryWriter, npy_header, read_trajectory, read_trajectory_csv,
    read_trajectory_npy,
};
