//! The trajectory of a run, `trajectory.csv` or `trajectory.npy`: written as the run goes,
//! and read back a row at a time.

use std::fs;
use std::io::{BufRead, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

use swarm_core::Pose;

use crate::disk::{create_output, open_output, open_regular};
use crate::error::{Error, IoContext, Result};
use crate::run_dir::RunDir;
use crate::run_dir::TrajectoryFormat;

/// The NPY v1.0 header for a float64 array of `shape`, padded to 64 bytes.
pub fn npy_header(shape: [u64; 3]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        shape[0], shape[1], shape[2]
    );
    let unpadded = 10 + dict.len() + 1;
    let total = unpadded.div_ceil(64) * 64;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&((total - 10) as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.resize(total - 1, b' ');
    out.push(b'\n');
    out
}

/// The trajectory, written as the run goes.
pub struct TrajectoryWriter {
    path: PathBuf,
    out: BufWriter<Hashed>,
    line: String,
    bytes: u64,
    format: TrajectoryFormat,
    /// The vehicles recorded, in id order; all when `None`.
    ids: Option<Vec<usize>>,
}

impl TrajectoryWriter {
    /// The CSV header line.
    pub const HEADER: &'static str = "step,id,x,y,theta\n";

    /// Creates `path` and writes the header: the CSV line, or the NPY header for
    /// `records` × `vehicles` rows.
    pub fn create(
        path: &Path,
        format: TrajectoryFormat,
        ids: Option<Vec<usize>>,
        records: u64,
        vehicles: u64,
    ) -> Result<Self> {
        let file = create_output(path)?;
        let mut writer = TrajectoryWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(
                1 << 20,
                Hashed {
                    file,
                    hash: xxhash_rust::xxh3::Xxh3::new(),
                },
            ),
            line: String::with_capacity(128),
            bytes: 0,
            format,
            ids,
        };
        match format {
            TrajectoryFormat::Csv => writer.write_raw(Self::HEADER.as_bytes())?,
            TrajectoryFormat::Npy => {
                let m = writer.ids.as_ref().map_or(vehicles, |v| v.len() as u64);
                writer.write_raw(&npy_header([records, m, 5]))?;
            }
        }
        Ok(writer)
    }

    /// Opens an existing trajectory, cut back to its first `len` bytes, to append to it. Those
    /// bytes must hash to `xxh3`, as they did when the checkpoint was written.
    pub fn resume(
        path: &Path,
        len: u64,
        xxh3: u64,
        format: TrajectoryFormat,
        ids: Option<Vec<usize>>,
    ) -> Result<Self> {
        let mut file = open_output(path)?;
        let actual = file.metadata().at("read", path)?.len();
        if actual < len {
            return Err(Error::Other(format!(
                "{} holds {actual} bytes but the checkpoint says {len} were written; it was changed or cut after the checkpoint",
                path.display()
            )));
        }
        let mut hash = xxhash_rust::xxh3::Xxh3::new();
        let mut prefix = std::io::BufReader::with_capacity(1 << 20, (&file).take(len));
        loop {
            let chunk = prefix.fill_buf().at("read", path)?;
            if chunk.is_empty() {
                break;
            }
            hash.update(chunk);
            let n = chunk.len();
            prefix.consume(n);
        }
        if hash.digest() != xxh3 {
            return Err(Error::Other(format!(
                "the first {len} bytes of {} are not the ones the checkpoint was written after; the trajectory was changed, or the checkpoint comes from another run",
                path.display()
            )));
        }
        file.set_len(len).at("truncate", path)?;
        file.seek(std::io::SeekFrom::End(0)).at("seek in", path)?;
        Ok(TrajectoryWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 20, Hashed { file, hash }),
            line: String::with_capacity(128),
            bytes: len,
            format,
            ids,
        })
    }

    fn write_raw(&mut self, bytes: &[u8]) -> Result<()> {
        self.out.write_all(bytes).at("write", &self.path)?;
        self.bytes += bytes.len() as u64;
        Ok(())
    }

    fn row(&mut self, step: u64, id: usize, pose: &Pose) -> Result<()> {
        match self.format {
            TrajectoryFormat::Csv => {
                use std::fmt::Write as _;
                self.line.clear();
                let _ = writeln!(
                    self.line,
                    "{step},{id},{},{},{}",
                    pose.position.x, pose.position.y, pose.heading
                );
                let line = std::mem::take(&mut self.line);
                let res = self.write_raw(line.as_bytes());
                self.line = line;
                res
            }
            TrajectoryFormat::Npy => {
                let mut rec = [0u8; 40];
                for (k, v) in [
                    step as f64,
                    id as f64,
                    pose.position.x,
                    pose.position.y,
                    pose.heading,
                ]
                .iter()
                .enumerate()
                {
                    rec[k * 8..k * 8 + 8].copy_from_slice(&v.to_le_bytes());
                }
                self.write_raw(&rec)
            }
        }
    }

    /// Appends one row per recorded vehicle for `step`.
    pub fn record(&mut self, step: u64, poses: &[Pose]) -> Result<()> {
        match self.ids.take() {
            Some(ids) => {
                let res = ids
                    .iter()
                    .try_for_each(|&id| self.row(step, id, &poses[id]));
                self.ids = Some(ids);
                res
            }
            None => poses
                .iter()
                .enumerate()
                .try_for_each(|(id, pose)| self.row(step, id, pose)),
        }
    }

    /// Flushes and syncs the file, and returns its length and the xxh3 of its bytes.
    pub fn sync(&mut self) -> Result<(u64, u64)> {
        self.out.flush().at("write", &self.path)?;
        let hashed = self.out.get_ref();
        hashed.file.sync_all().at("sync", &self.path)?;
        Ok((self.bytes, hashed.hash.digest()))
    }
}

/// The trajectory file under its write buffer, hashing (xxh3) every byte that reaches it, so
/// that a checkpoint can name the prefix it belongs to: hashed a buffer at a time, not a row
/// at a time.
struct Hashed {
    file: fs::File,
    hash: xxhash_rust::xxh3::Xxh3,
}

impl Write for Hashed {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// One row of a trajectory: an agent's pose after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryRow {
    /// Steps completed.
    pub step: u64,
    /// The agent's id.
    pub id: usize,
    /// Where it is.
    pub position: glam::DVec2,
    /// Its heading in radians (0 for point agents).
    pub theta: f64,
}

/// Reads the trajectory of the run in `dir`, CSV or NPY, and hands each row to `row` in file
/// order, without holding the file in memory. Every error names the file and the row; ids
/// must be below `n_agents`.
pub fn read_trajectory(
    dir: &RunDir,
    n_agents: usize,
    row: impl FnMut(TrajectoryRow),
) -> Result<()> {
    let Some(path) = dir.trajectory_file() else {
        return Err(Error::Other(format!(
            "{} holds no {} or {}",
            dir.path().display(),
            RunDir::TRAJECTORY_CSV,
            RunDir::TRAJECTORY_NPY
        )));
    };
    if path.extension().is_some_and(|e| e == "npy") {
        read_trajectory_npy(&path, n_agents, row)
    } else {
        read_trajectory_csv(&path, n_agents, row)
    }
}

fn check_id(path: &Path, at: String, id: usize, n_agents: usize) -> Result<()> {
    if id >= n_agents {
        return Err(Error::Row {
            path: path.to_path_buf(),
            at,
            reason: format!("agent id {id} but the scenario has {n_agents} agents"),
        });
    }
    Ok(())
}

/// [`read_trajectory`] of a CSV file.
pub fn read_trajectory_csv(
    path: &Path,
    n_agents: usize,
    mut row: impl FnMut(TrajectoryRow),
) -> Result<()> {
    let file = open_regular(path, u64::MAX)?;
    let mut lines = std::io::BufReader::with_capacity(1 << 20, file).lines();
    let header = lines
        .next()
        .transpose()
        .at("read", path)?
        .unwrap_or_default();
    if !header.starts_with("step,id,x,y,theta") {
        return Err(Error::Row {
            path: path.to_path_buf(),
            at: "1".into(),
            reason: format!(
                "expected the header step,id,x,y,theta, found {:?}",
                header.chars().take(80).collect::<String>()
            ),
        });
    }
    for (k, line) in lines.enumerate() {
        let at = (k + 2).to_string();
        let line = line.map_err(|e| Error::Row {
            path: path.to_path_buf(),
            at: at.clone(),
            reason: format!("cannot read the row: {e}"),
        })?;
        let bad = || Error::Row {
            path: path.to_path_buf(),
            at: at.clone(),
            reason: format!(
                "malformed row {:?}",
                line.chars().take(80).collect::<String>()
            ),
        };
        let mut cols = line.split(',');
        let mut next = || cols.next().ok_or_else(bad);
        let step: u64 = next()?.parse().map_err(|_| bad())?;
        let id: usize = next()?.parse().map_err(|_| bad())?;
        let x: f64 = next()?.parse().map_err(|_| bad())?;
        let y: f64 = next()?.parse().map_err(|_| bad())?;
        let theta: f64 = next()?.parse().map_err(|_| bad())?;
        check_id(path, at, id, n_agents)?;
        row(TrajectoryRow {
            step,
            id,
            position: glam::DVec2::new(x, y),
            theta,
        });
    }
    Ok(())
}

/// [`read_trajectory`] of an NPY file as swarm writes it: float64 rows of step, id, x, y and
/// theta.
pub fn read_trajectory_npy(
    path: &Path,
    n_agents: usize,
    mut row: impl FnMut(TrajectoryRow),
) -> Result<()> {
    let malformed = |reason: String| Error::Malformed {
        path: path.to_path_buf(),
        reason,
    };
    let file = open_regular(path, u64::MAX)?;
    let len = file.metadata().at("read", path)?.len();
    let mut input = std::io::BufReader::with_capacity(1 << 20, file);
    let mut head = [0u8; 10];
    input.read_exact(&mut head).map_err(|e| {
        Error::Other(format!(
            "{} is too short to be an NPY file: {e}",
            path.display()
        ))
    })?;
    if &head[..8] != b"\x93NUMPY\x01\x00" {
        return Err(Error::Other(format!(
            "{} is not an NPY file of version 1.0 as swarm writes it",
            path.display()
        )));
    }
    let dict_len = u64::from(u16::from_le_bytes([head[8], head[9]]));
    let mut dict = vec![0u8; dict_len as usize];
    input
        .read_exact(&mut dict)
        .map_err(|e| malformed(format!("the NPY header is cut short: {e}")))?;
    let dict = String::from_utf8_lossy(&dict);
    if !dict.contains("'descr': '<f8'") || !dict.contains("'fortran_order': False") {
        return Err(malformed(format!(
            "expected a little-endian float64 array in C order, found the header {:?}",
            dict.trim()
        )));
    }
    let body = len.saturating_sub(10 + dict_len);
    if body % 40 != 0 {
        return Err(malformed(format!(
            "{body} bytes of data is not a whole number of rows of 5 float64"
        )));
    }
    let mut rec = [0u8; 40];
    for k in 0..body / 40 {
        input.read_exact(&mut rec).map_err(|e| Error::Row {
            path: path.to_path_buf(),
            at: format!("row {k}"),
            reason: format!("cannot read the row: {e}"),
        })?;
        let v = |i: usize| f64::from_le_bytes(rec[i * 8..i * 8 + 8].try_into().unwrap_or_default());
        let (step, id) = (v(0), v(1));
        let whole = |f: f64| f.is_finite() && f >= 0.0 && f.fract() == 0.0 && f < 2f64.powi(53);
        if !(whole(step) && whole(id)) {
            return Err(malformed(format!(
                "row {k} has step {step} and id {id}, which are not whole numbers"
            )));
        }
        let id = id as usize;
        check_id(path, format!("row {k}"), id, n_agents)?;
        row(TrajectoryRow {
            step: step as u64,
            id,
            position: glam::DVec2::new(v(2), v(3)),
            theta: v(4),
        });
    }
    Ok(())
}
