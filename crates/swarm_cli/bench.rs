//! `swarm bench`: the vehicle model over agent counts, source counts and thread counts (or a
//! scenario file's model over thread counts), and frames per second of a scenario. Each thread count runs in its own child process, since
//! bevy's compute pool is sized once per process.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::cli::{Verbosity, parse_size};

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

/// The median.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One end-to-end run with frames; returns frames per second of wall time.
fn frames_per_second(
    scenario: &Path,
    size: Option<(u32, u32)>,
    steps: u64,
    dir: &Path,
) -> Result<f64> {
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    let out = dir.join("run");
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(&out)
        .arg("--frames")
        .arg(out.join("frames"));
    cmd.args([
        "--force",
        "-q",
        "--steps",
        &steps.to_string(),
        "--record-every",
        &steps.to_string(),
    ]);
    if let Some((w, h)) = size {
        cmd.args(["--size", &format!("{w}x{h}")]);
    }
    let status = cmd
        .stdout(Stdio::null())
        .status()
        .context("cannot start swarm run")?;
    if !status.success() {
        bail!("swarm run {} failed ({status})", scenario.display());
    }
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("run.json")).context("cannot read the bench run's run.json")?,
    )
    .context("cannot parse the bench run's run.json")?;
    let frames = manifest["frames"]["count"].as_f64().unwrap_or(0.0);
    let wall = manifest["timings"]["wall_seconds"].as_f64().unwrap_or(0.0);
    if frames == 0.0 || wall <= 0.0 {
        bail!("the bench run wrote no frames");
    }
    Ok(frames / wall)
}

/// `swarm bench`.
pub fn bench(args: &BenchArgs, verbosity: Verbosity) -> Result<ExitCode> {
    match &args.render {
        Some(scenario) => bench_render(args, scenario, verbosity),
        None => crate::bench_model::bench_model(args, verbosity),
    }
}

fn bench_render(args: &BenchArgs, render: &Path, verbosity: Verbosity) -> Result<ExitCode> {
    let steps = args.steps.unwrap_or(400);
    if !render.is_file() {
        bail!("{}: no such scenario file", render.display());
    }
    let dir = std::env::temp_dir().join(format!("swarm-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = (|| -> Result<()> {
        let mut fps = Vec::new();
        for r in 0..args.repeats {
            let f = frames_per_second(render, args.size, steps, &dir)?;
            if verbosity == Verbosity::Verbose {
                eprintln!("repeat {r}: {f:.1} frames/s");
            }
            fps.push(f);
        }
        let ours = median(fps.clone());
        let size = args
            .size
            .map_or_else(|| "scenario's".to_string(), |(w, h)| format!("{w}x{h}"));
        println!("scenario,size,steps,repeats,median_frames_per_s,min,max");
        println!(
            "{},{size},{},{},{ours:.1},{:.1},{:.1}",
            render.display(),
            steps,
            args.repeats,
            fps.iter().copied().fold(f64::INFINITY, f64::min),
            fps.iter().copied().fold(0.0, f64::max)
        );
        if let Some(script) = &args.baseline {
            let out = Command::new("python3")
                .arg(script)
                .args([
                    "--frames",
                    "100",
                    "--repeats",
                    &args.repeats.min(3).to_string(),
                ])
                .arg("--out")
                .arg(dir.join("baseline"))
                .output()
                .context("cannot run python3 for the baseline")?;
            if !out.status.success() {
                bail!(
                    "the baseline script failed:\n{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            let text = String::from_utf8_lossy(&out.stdout);
            let base: f64 = text
                .lines()
                .rev()
                .find_map(|l| l.strip_prefix("median_frames_per_s="))
                .and_then(|v| v.trim().parse().ok())
                .context("the baseline script printed no median_frames_per_s= line")?;
            println!(
                "baseline {}: {base:.2} frames/s; ratio {:.1}x",
                script.display(),
                ours / base
            );
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result?;
    Ok(ExitCode::SUCCESS)
}
