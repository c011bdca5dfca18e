//! The command line's definitions: every subcommand's arguments, their parsers, and the
//! types every command shares. It imports no command, so every command can import it.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use swarm_core::SimdPath;

/// A headless simulator for swarms of Braitenberg vehicles.
#[derive(Debug, Parser)]
#[command(name = "swarm", version, about, propagate_version = true)]
pub struct Cli {
    /// Print nothing but errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Print more about what is being done.
    #[arg(short, long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// `swarm serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// A scenario file to run live, or a run directory to replay from its trajectory.
    pub target: PathBuf,
    /// The port (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// The address to listen on; only this machine can connect by default.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Override a field of the scenario, as `PATH=VALUE` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario and write its trajectory, manifest and copy of the scenario.
    Run(RunArgs),
    /// Check a scenario and say what is wrong with it.
    Validate {
        /// The scenario file.
        scenario: PathBuf,
        /// Override a field, as `PATH=VALUE` (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Continue an interrupted run from its checkpoint to the original final step.
    Resume {
        /// The run directory.
        run_dir: PathBuf,
        /// Worker threads [default: as the original run]. Results do not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Draw a finished run: paths over the field, x(t), y(t) and distance to the nearest source.
    Plot {
        /// The run directory (holding scenario.ron and trajectory.csv).
        run_dir: PathBuf,
        /// The image to write [default: RUN_DIR/plot.png].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Image size as WIDTHxHEIGHT.
        #[arg(long, default_value = "1200x700", value_parser = parse_size)]
        size: (u32, u32),
        /// Replace the file given with -o when it exists.
        #[arg(long)]
        force: bool,
    },
    /// Run a parameter sweep: locally in parallel, or as a Slurm array job with --slurm.
    Sweep(SweepArgs),
    /// Watch and steer a scenario live in the browser, or replay a run directory.
    Serve(ServeArgs),
    /// Run one run of a sweep (what each Slurm array task does).
    SweepTask {
        /// The sweep directory.
        dir: PathBuf,
        /// The run's index.
        #[arg(long)]
        index: u64,
        /// Worker threads. Results do not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Run benchmark configurations on this process's threads (what `swarm bench` runs).
    #[command(hide = true)]
    BenchWorker {
        #[arg(long, default_value = "f64")]
        precision: String,
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
        agents: u64,
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=65536))]
        sources: u32,
        /// A scenario file to time instead of random vehicles.
        #[arg(long)]
        scenario: Option<std::path::PathBuf>,
        /// Overrides of the scenario file.
        #[arg(long = "set")]
        set: Vec<String>,
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        repeats: u32,
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: u16,
        #[arg(long)]
        simd: Option<String>,
        /// Measure overlaps over as many more steps, untimed.
        #[arg(long)]
        overlap: bool,
    },
    /// Measure speed: the vehicle model over agent, source and thread counts, or frames per
    /// second of a scenario with --render.
    Bench(BenchArgs),
    /// Print a shell completion script.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// Arguments of `swarm run`.
#[derive(Debug, Args, Clone)]
pub struct RunArgs {
    /// The scenario file (RON).
    pub scenario: PathBuf,
    /// The output directory [default: out/STEM, STEM being the scenario file's stem].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the number of updates.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Override the seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a field, as `PATH=VALUE`, e.g. `vehicles[0].pose.x=0.7` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Run the packed kernels on this SIMD path (baseline, avx2, avx512) instead of the widest
    /// the CPU supports. Results do not depend on it.
    #[arg(long, value_name = "PATH")]
    pub simd: Option<String>,
    /// Record the trajectory every K steps (step 0 and the last step always).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub record_every: u64,
    /// Replace the results of an earlier run in the output directory.
    #[arg(long)]
    pub force: bool,
    /// Trajectory format: csv (trajectory.csv) or npy (trajectory.npy, for numpy.load).
    #[arg(long, value_enum, default_value_t = swarm_study::TrajectoryFormat::Csv)]
    pub trajectory_format: swarm_study::TrajectoryFormat,
    /// Record only these vehicles, e.g. 0,5,10-20.
    #[arg(long, value_parser = crate::output::parse_ids)]
    pub record_ids: Option<crate::output::IdList>,
    /// Write DIR/checkpoint.bin every K steps, for `swarm resume`.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// Write PNG frames to this directory [default: OUT/frames when the scenario has a
    /// render section].
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Write no frames, even when the scenario has a `render` section.
    #[arg(long, conflicts_with_all = ["frames", "gif", "mp4"])]
    pub no_frames: bool,
    /// Write a frame every K steps (the first and the last step always).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub frame_every: Option<u64>,
    /// Frame size as WIDTHxHEIGHT, e.g. 512x512.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Also write the frames as an animated GIF.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Also write the frames as an MP4 video (needs ffmpeg on PATH).
    #[arg(long)]
    pub mp4: Option<PathBuf>,
    /// The most vehicles a scenario may hold.
    #[arg(long, default_value_t = swarm_scenario::DEFAULT_MAX_VEHICLES)]
    pub max_vehicles: u64,
    /// Run even when the estimated size of the outputs exceeds the free disk space.
    #[arg(long)]
    pub no_space_check: bool,
}

/// Arguments of `swarm sweep`.
#[derive(Debug, Args, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file (RON).
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// The sweep directory.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Replace a directory that holds something else.
    #[arg(long)]
    pub force: bool,
    /// Continue the sweep already in the directory, and fail if there is none.
    #[arg(long)]
    pub resume: bool,
    /// Local runs at once [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub jobs: Option<u64>,
    /// Submit the runs as a Slurm array job instead of running them here.
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: wait until the array is done, and fail if any run is missing.
    #[arg(long, requires = "slurm")]
    pub wait: bool,
    /// Slurm partition.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Slurm time limit per task, e.g. 00:10:00.
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// CPUs per Slurm task.
    #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub cpus_per_task: Option<u32>,
    /// At most this many array tasks at once.
    #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u32).range(1..))]
    pub throttle: Option<u32>,
}

/// Subcommands of `swarm sweep`.
#[derive(Debug, Subcommand, Clone)]
pub enum SweepAction {
    /// Gather every run's metrics into DIR/summary.csv and plot one against a parameter.
    Collect(CollectOptions),
}

/// The largest frame side in pixels.
pub const MAX_FRAME_SIDE: u32 = 8192;

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 512x512, got {text:?}"))?;
    let side = |v: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{v:?} is not a whole number of pixels"))?;
        if n == 0 || n > MAX_FRAME_SIDE {
            return Err(format!(
                "a side of {n} pixels is outside 1..={MAX_FRAME_SIDE}"
            ));
        }
        Ok(n)
    };
    Ok((side(w)?, side(h)?))
}

/// Verbosity for messages on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// A progress bar on terminals and a summary line.
    Normal,
    /// Also what is being done.
    Verbose,
}

/// Arguments of `swarm bench`.
#[derive(Debug, Args, Clone)]
pub struct BenchArgs {
    /// Agent counts to run.
    #[arg(long, value_delimiter = ',', default_value = "1000,10000,100000,1000000",
          value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub agents: Vec<u64>,
    /// Source counts to run: 1 is the seed's light; K > 1 are K Gaussian lights at random.
    #[arg(long, value_delimiter = ',', default_value = "1",
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub sources: Vec<u32>,
    /// Thread counts to run [default: all cores].
    #[arg(long, value_delimiter = ',', value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<Vec<u16>>,
    /// Precisions to run: f64, f32, or both.
    #[arg(long, value_delimiter = ',', default_value = "f64")]
    pub precision: Vec<String>,
    /// Force a SIMD path of the packed kernels (baseline, avx2, avx512) instead of the
    /// widest this CPU runs.
    #[arg(long, value_name = "PATH")]
    pub simd: Option<String>,
    /// Write the table as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Plot throughput against agent count, log-log.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Instead of random vehicles, time the model of this scenario file: its vehicles,
    /// sources, carried sources and precision, at its own count (the mutual-sensing case is
    /// `scenarios/mutual_100k.ron`). Nothing is written but the table.
    #[arg(long, value_name = "SCENARIO",
          conflicts_with_all = ["agents", "sources", "precision", "render"])]
    pub scenario: Option<PathBuf>,
    /// Override a field of the --scenario file, as `swarm run --set` does (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE", requires = "scenario")]
    pub set: Vec<String>,
    /// After each configuration's timed steps, run as many more, untimed, then the first 2
    /// steps again from the start, and report the deepest overlap at the start and after any
    /// of these steps: between two vehicles (a fraction of D), of a vehicle into an obstacle
    /// or past a wall, and the most centres inside one. Needs --scenario.
    #[arg(long, requires = "scenario", conflicts_with = "render")]
    pub overlap: bool,
    /// Instead, measure frames per second of this scenario, simulated, drawn, encoded and
    /// written.
    #[arg(long, value_name = "SCENARIO")]
    pub render: Option<PathBuf>,
    /// Frame size as WIDTHxHEIGHT for --render [default: the scenario's].
    #[arg(long, value_parser = parse_size, requires = "render")]
    pub size: Option<(u32, u32)>,
    /// Steps per repeat [default: 20, or 400 with --render].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub steps: Option<u64>,
    /// Repeats; the median is reported.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeats: u32,
    /// Also time the matplotlib baseline script on the seed's frame, in the same run.
    #[arg(long, value_name = "SCRIPT")]
    pub baseline: Option<PathBuf>,
}

/// Options of `swarm sweep collect`.
#[derive(Debug, Clone, clap::Args)]
pub struct CollectOptions {
    /// The sweep directory.
    pub dir: PathBuf,
    /// The metric to plot: final_distance, mean_distance, mean_speed, time_near,
    /// wall_contacts or vehicle_contacts.
    #[arg(long, default_value = "mean_distance")]
    pub metric: String,
    /// The parameter on the x axis [default: the first].
    #[arg(long)]
    pub param: Option<String>,
    /// Distance to a source that counts as near, for time_near.
    #[arg(long, default_value_t = 0.1)]
    pub near: f64,
    /// The CSV to write [default: DIR/summary.csv].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The plot to write [default: DIR/summary.png].
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Replace the files given with -o and --plot when they exist.
    #[arg(long)]
    pub force: bool,
    /// Worker threads reading the runs [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
}

/// The SIMD path called `name`, if this CPU can run it.
pub fn parse_simd(name: &str) -> Result<SimdPath> {
    SimdPath::from_name(name).with_context(|| format!("--simd {name:?}"))
}
