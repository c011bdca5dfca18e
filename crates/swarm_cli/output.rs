//! Files on disk: atomic writes, output directories, the run manifest and the trajectory.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use swarm_core::Pose;

/// Writes `bytes` to `path` through a temporary file in the same directory, synced, then
/// renamed, so `path` always holds either its old content or all of the new.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().context("output path has no file name")?;
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    let result = (|| -> std::io::Result<()> {
        let mut file = crate::guard::fresh_file(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(err) = result {
        let _ = fs::remove_file(&tmp);
        return Err(err).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}

/// True when `dir` exists and holds anything.
pub fn is_nonempty_dir(dir: &Path) -> Result<bool> {
    match fs::read_dir(dir) {
        Ok(mut entries) => Ok(entries.next().is_some()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e).with_context(|| format!("cannot read directory {}", dir.display())),
    }
}

/// Makes sure `dir` can take a run's outputs: it is created if missing, an empty one is
/// accepted, and one holding anything is refused unless `force` is set.
pub fn prepare_dir(dir: &Path, force: bool, what: &str) -> Result<()> {
    check_dir(dir, force, what)?;
    fs::create_dir_all(dir).with_context(|| format!("cannot create {what} {}", dir.display()))?;
    Ok(())
}

/// The check of `prepare_dir`, without creating anything.
pub fn check_dir(dir: &Path, force: bool, what: &str) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("{what} {} exists and is not a directory", dir.display());
    }
    if is_nonempty_dir(dir)? && !force {
        bail!(
            "{what} {} already holds results; pass --force to replace them, or choose another directory",
            dir.display()
        );
    }
    Ok(())
}

/// The status of a run, as `run.json` records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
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
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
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
    /// How long things took.
    pub timings: Timings,
}

/// What `run.json` says about frames.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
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
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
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

/// Timings of a run.
#[derive(Debug, Clone, Serialize, serde::Deserialize, Default)]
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
    /// type's form.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("run.json");
        let bytes = crate::guard::read_regular(&path, Self::MAX_BYTES).with_context(|| {
            format!(
                "{} is not a run directory: cannot read run.json",
                dir.display()
            )
        })?;
        serde_json::from_slice(&bytes).with_context(|| format!("{} is damaged", path.display()))
    }

    /// Writes the manifest atomically to `dir/run.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(self).context("cannot encode run.json")?;
        text.push('\n');
        write_atomic(&dir.join("run.json"), text.as_bytes())
    }
}

/// Seconds since the Unix epoch.
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// The sha256 of `bytes`, as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    let digest = sha2::Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// How the trajectory is written.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize, clap::ValueEnum,
)]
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
    /// The file name in the output directory.
    pub fn file_name(self) -> &'static str {
        match self {
            TrajectoryFormat::Csv => "trajectory.csv",
            TrajectoryFormat::Npy => "trajectory.npy",
        }
    }
}

/// The number of recorded steps of a run of `steps` updates recorded every `every`: step 0,
/// every multiple of `every`, and the last.
pub fn n_records(steps: u64, every: u64) -> u64 {
    1 + steps / every + u64::from(!steps.is_multiple_of(every))
}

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
        let file = crate::guard::create_output(path)?;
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
        let file = crate::guard::open_output(path)?;
        let actual = file
            .metadata()
            .with_context(|| format!("cannot read {}", path.display()))?
            .len();
        if actual < len {
            bail!(
                "{} holds {actual} bytes but the checkpoint says {len} were written; it was changed or cut after the checkpoint",
                path.display()
            );
        }
        let mut hash = xxhash_rust::xxh3::Xxh3::new();
        {
            use std::io::Read;
            let mut prefix = std::io::BufReader::with_capacity(1 << 20, (&file).take(len));
            loop {
                let chunk = std::io::BufRead::fill_buf(&mut prefix)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                if chunk.is_empty() {
                    break;
                }
                hash.update(chunk);
                let n = chunk.len();
                std::io::BufRead::consume(&mut prefix, n);
            }
        }
        if hash.digest() != xxh3 {
            bail!(
                "the first {len} bytes of {} are not the ones the checkpoint was written after; the trajectory was changed, or the checkpoint comes from another run",
                path.display()
            );
        }
        file.set_len(len)
            .with_context(|| format!("cannot truncate {}", path.display()))?;
        let mut file = file;
        use std::io::Seek;
        file.seek(std::io::SeekFrom::End(0))
            .with_context(|| format!("cannot seek in {}", path.display()))?;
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
        self.out
            .write_all(bytes)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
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
        self.out
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        let hashed = self.out.get_ref();
        hashed
            .file
            .sync_all()
            .with_context(|| format!("cannot sync {}", self.path.display()))?;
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

/// A list of vehicle ids as sorted, disjoint, inclusive ranges; it is expanded only once it
/// has been checked against the scenario, so that a long range costs nothing before then.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdList(pub Vec<(usize, usize)>);

impl IdList {
    /// The largest id, if any.
    pub fn last(&self) -> Option<usize> {
        self.0.last().map(|r| r.1)
    }

    /// How many ids it holds.
    pub fn len(&self) -> u64 {
        self.0.iter().map(|(a, b)| (b - a + 1) as u64).sum()
    }

    /// Every id, in order.
    pub fn expand(&self) -> Vec<usize> {
        self.0.iter().flat_map(|&(a, b)| a..=b).collect()
    }
}

/// The trajectory file of the run in `dir`, CSV or NPY, whichever it holds.
pub fn trajectory_file(dir: &Path) -> Option<PathBuf> {
    [TrajectoryFormat::Csv, TrajectoryFormat::Npy]
        .iter()
        .map(|f| dir.join(f.file_name()))
        .find(|p| p.is_file())
}

/// Reads the trajectory of the run in `dir`, CSV or NPY, and hands each row's step, id and
/// position to `row` in file order, without holding the file in memory. Every error names
/// the file and the row; ids must be below `n_agents`.
pub fn read_trajectory(
    dir: &Path,
    n_agents: usize,
    row: impl FnMut(u64, usize, glam::DVec2),
) -> Result<()> {
    let Some(path) = trajectory_file(dir) else {
        bail!(
            "{} holds no trajectory.csv or trajectory.npy",
            dir.display()
        );
    };
    if path.extension().is_some_and(|e| e == "npy") {
        read_trajectory_npy(&path, n_agents, row)
    } else {
        read_trajectory_csv(&path, n_agents, row)
    }
}

fn check_id(path: &Path, at: &str, id: usize, n_agents: usize) -> Result<()> {
    if id >= n_agents {
        bail!(
            "{}:{at}: agent id {id} but the scenario has {n_agents} agents",
            path.display()
        );
    }
    Ok(())
}

/// [`read_trajectory`] of a CSV file.
pub fn read_trajectory_csv(
    path: &Path,
    n_agents: usize,
    mut row: impl FnMut(u64, usize, glam::DVec2),
) -> Result<()> {
    use std::io::BufRead;
    let file = crate::guard::open_regular(path, u64::MAX)?;
    let mut lines = std::io::BufReader::with_capacity(1 << 20, file).lines();
    let header = lines
        .next()
        .transpose()
        .with_context(|| format!("cannot read {}", path.display()))?
        .unwrap_or_default();
    if !header.starts_with("step,id,x,y,theta") {
        bail!(
            "{}:1: expected the header step,id,x,y,theta, found {:?}",
            path.display(),
            header.chars().take(80).collect::<String>()
        );
    }
    for (k, line) in lines.enumerate() {
        let line = line.with_context(|| format!("cannot read {}:{}", path.display(), k + 2))?;
        let bad = || {
            format!(
                "{}:{}: malformed row {:?}",
                path.display(),
                k + 2,
                line.chars().take(80).collect::<String>()
            )
        };
        let mut cols = line.split(',');
        let mut next = || cols.next().with_context(bad);
        let step: u64 = next()?.parse().with_context(bad)?;
        let id: usize = next()?.parse().with_context(bad)?;
        let x: f64 = next()?.parse().with_context(bad)?;
        let y: f64 = next()?.parse().with_context(bad)?;
        check_id(path, &(k + 2).to_string(), id, n_agents)?;
        row(step, id, glam::DVec2::new(x, y));
    }
    Ok(())
}

/// [`read_trajectory`] of an NPY file as swarm writes it: float64 rows of step, id, x, y and
/// theta.
pub fn read_trajectory_npy(
    path: &Path,
    n_agents: usize,
    mut row: impl FnMut(u64, usize, glam::DVec2),
) -> Result<()> {
    use std::io::Read;
    let file = crate::guard::open_regular(path, u64::MAX)?;
    let len = file
        .metadata()
        .with_context(|| format!("cannot read {}", path.display()))?
        .len();
    let mut input = std::io::BufReader::with_capacity(1 << 20, file);
    let mut head = [0u8; 10];
    input
        .read_exact(&mut head)
        .with_context(|| format!("{} is too short to be an NPY file", path.display()))?;
    if &head[..8] != b"\x93NUMPY\x01\x00" {
        bail!(
            "{} is not an NPY file of version 1.0 as swarm writes it",
            path.display()
        );
    }
    let dict_len = u64::from(u16::from_le_bytes([head[8], head[9]]));
    let mut dict = vec![0u8; dict_len as usize];
    input
        .read_exact(&mut dict)
        .with_context(|| format!("{}: the NPY header is cut short", path.display()))?;
    let dict = String::from_utf8_lossy(&dict);
    if !dict.contains("'descr': '<f8'") || !dict.contains("'fortran_order': False") {
        bail!(
            "{}: expected a little-endian float64 array in C order, found the header {:?}",
            path.display(),
            dict.trim()
        );
    }
    let body = len.saturating_sub(10 + dict_len);
    if body % 40 != 0 {
        bail!(
            "{}: {body} bytes of data is not a whole number of rows of 5 float64",
            path.display()
        );
    }
    let mut rec = [0u8; 40];
    for k in 0..body / 40 {
        input
            .read_exact(&mut rec)
            .with_context(|| format!("cannot read {} at row {k}", path.display()))?;
        let v = |i: usize| f64::from_le_bytes(rec[i * 8..i * 8 + 8].try_into().unwrap_or_default());
        let (step, id) = (v(0), v(1));
        let whole = |f: f64| f.is_finite() && f >= 0.0 && f.fract() == 0.0 && f < 2f64.powi(53);
        if !(whole(step) && whole(id)) {
            bail!(
                "{}: row {k} has step {step} and id {id}, which are not whole numbers",
                path.display()
            );
        }
        let id = id as usize;
        check_id(path, &format!("row {k}"), id, n_agents)?;
        row(step as u64, id, glam::DVec2::new(v(2), v(3)));
    }
    Ok(())
}

/// Parses `--record-ids`: `0,5,10-20`, into sorted, merged ranges.
pub fn parse_ids(text: &str) -> std::result::Result<IdList, String> {
    let mut ranges = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let bad = || {
            format!(
                "{:?} is not a vehicle id or a range such as 10-20",
                part.chars().take(40).collect::<String>()
            )
        };
        let range = match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (usize, usize) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if b < a {
                    return Err(format!("the range {part} is empty"));
                }
                (a, b)
            }
            None => {
                let id = part.parse().map_err(|_| bad())?;
                (id, id)
            }
        };
        ranges.push(range);
    }
    ranges.sort_unstable();
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(ranges.len());
    for (a, b) in ranges {
        match merged.last_mut() {
            Some(last) if a <= last.1.saturating_add(1) => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    Ok(IdList(merged))
}
