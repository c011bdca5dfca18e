//! `checkpoint.bin`: everything needed to continue a run exactly where it stopped.
//!
//! Layout: the 8-byte magic `SWARMCKP`, the format version (u32, little-endian), the payload
//! length (u64, little-endian), the payload (postcard), and the sha256 of the payload. A file
//! that is cut short, padded, or altered in any byte fails one of these checks.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use swarm_core::SimState;

use swarm_study::{RunDir, write_atomic};

use crate::frames::{FramePlan, FramesCheckpoint};

const MAGIC: &[u8; 8] = b"SWARMCKP";

/// The largest checkpoint read: far above what the vehicle limit allows.
const MAX_CHECKPOINT_BYTES: u64 = 64 << 30;

/// The format version; a checkpoint of another version is refused.
pub const FORMAT_VERSION: u32 = 6;

/// The effective settings of a run: everything the original command decided.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunPlan {
    /// The scenario file as given on the command line.
    pub scenario_file: String,
    /// The output directory, absolute.
    pub out_dir: std::path::PathBuf,
    /// Updates to run in all.
    pub steps: u64,
    /// The seed.
    pub seed: u64,
    /// Threads asked for (`None`: all cores).
    pub threads: Option<u16>,
    /// Trajectory interval.
    pub record_every: u64,
    /// Checkpoint interval, if any.
    pub checkpoint_every: Option<u64>,
    /// The `--set` overrides (including `--steps` and `--seed`), in order.
    pub overrides: Vec<String>,
    /// The vehicle limit.
    pub max_vehicles: u64,
    /// Frames, if any.
    pub frames: Option<FramePlan>,
    /// How the trajectory is written.
    pub trajectory_format: swarm_study::TrajectoryFormat,
    /// The vehicles the trajectory records; all when `None`.
    pub record_ids: Option<Vec<usize>>,
}

/// A whole checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The run it belongs to: `run_id` of its `run.json`.
    pub run_id: String,
    /// The sha256 of `scenario.ron` in the output directory.
    pub scenario_sha256: String,
    /// The run's settings.
    pub plan: RunPlan,
    /// The simulation state, including its step.
    pub state: SimState,
    /// The bytes of `trajectory.csv` that belong to steps up to the checkpoint.
    pub trajectory_len: u64,
    /// The xxh3 of those bytes.
    pub trajectory_xxh3: u64,
    /// The frames so far and the trail layer.
    pub frames: Option<FramesCheckpoint>,
    /// Seconds spent simulating up to the checkpoint.
    pub simulate_seconds: f64,
    /// When the run started, in seconds since the Unix epoch.
    pub started_unix: f64,
    /// Contacts summed up to the checkpoint, when the scenario resolves bodies.
    pub contacts: Option<swarm_study::ContactTotals>,
}

fn sha256(bytes: &[u8]) -> [u8; 32] {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).into()
}

impl Checkpoint {
    /// Writes the checkpoint atomically to `dir/checkpoint.bin`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let payload = postcard::to_allocvec(self).context("cannot encode the checkpoint")?;
        let mut bytes = Vec::with_capacity(payload.len() + 52);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&payload);
        bytes.extend_from_slice(&sha256(&payload));
        Ok(write_atomic(&dir.join(RunDir::CHECKPOINT), &bytes)?)
    }

    /// Reads and verifies `dir/checkpoint.bin`.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(RunDir::CHECKPOINT);
        let bytes = swarm_study::disk::read_regular(&path, MAX_CHECKPOINT_BYTES)?;
        let damaged = |why: &str| {
            anyhow::anyhow!(
                "{} is damaged: {why}; it cannot be resumed from",
                path.display()
            )
        };
        if bytes.len() < 20 + 32 || &bytes[..8] != MAGIC {
            return Err(damaged("it does not start like a swarm checkpoint"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or_default());
        if version != FORMAT_VERSION {
            bail!(
                "{} has format version {version}, but this swarm reads version {FORMAT_VERSION}",
                path.display()
            );
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or_default());
        if Some(bytes.len() as u64) != len.checked_add(20 + 32) {
            return Err(damaged("its length does not match its header"));
        }
        let payload = &bytes[20..bytes.len() - 32];
        if sha256(payload)[..] != bytes[bytes.len() - 32..] {
            return Err(damaged("its checksum does not match its contents"));
        }
        postcard::from_bytes(payload).map_err(|e| damaged(&format!("cannot decode it ({e})")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;
    use swarm_core::{AgentBody, KindIndex, Pose};

    fn sample() -> Checkpoint {
        let pose = Pose {
            position: DVec2::new(0.1, 0.2),
            heading: 7.5,
        };
        Checkpoint {
            run_id: "0123456789abcdef".to_string(),
            trajectory_xxh3: 7,
            scenario_sha256: "ab".repeat(32),
            plan: RunPlan {
                scenario_file: "s.ron".into(),
                out_dir: "/tmp/x".into(),
                steps: 10,
                seed: 3,
                threads: Some(2),
                record_every: 1,
                checkpoint_every: Some(5),
                overrides: vec!["steps=10".into()],
                max_vehicles: 100,
                frames: None,
                trajectory_format: swarm_study::TrajectoryFormat::Csv,
                record_ids: None,
            },
            state: SimState::numbered(5, [(AgentBody::Vehicle(KindIndex(0)), pose)]),
            trajectory_len: 1234,
            frames: None,
            simulate_seconds: 0.5,
            started_unix: 1.0,
            contacts: Some(swarm_study::ContactTotals {
                vehicle_pairs: 3,
                obstacle: 1,
            }),
        }
    }

    #[test]
    fn round_trips_and_refuses_any_damage() {
        let dir = std::env::temp_dir().join(format!("swarm-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ck = sample();
        ck.write(&dir).unwrap();
        let back = Checkpoint::read(&dir).unwrap();
        assert_eq!(back.state, ck.state);
        assert_eq!(back.trajectory_len, 1234);
        let path = dir.join(RunDir::CHECKPOINT);
        let good = std::fs::read(&path).unwrap();
        // Every single-byte change, every truncation and an extension are refused.
        for k in 0..good.len() {
            let mut bad = good.clone();
            bad[k] ^= 0x40;
            std::fs::write(&path, &bad).unwrap();
            assert!(Checkpoint::read(&dir).is_err(), "flipped byte {k} accepted");
        }
        for n in 0..good.len() {
            std::fs::write(&path, &good[..n]).unwrap();
            assert!(
                Checkpoint::read(&dir).is_err(),
                "truncation to {n} accepted"
            );
        }
        let mut longer = good.clone();
        longer.push(0);
        std::fs::write(&path, &longer).unwrap();
        assert!(Checkpoint::read(&dir).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
