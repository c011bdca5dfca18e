//! `swarm bench`: the vehicle model over agent counts, source counts and thread counts (or a
//! scenario file's model over thread counts), and frames per second of a scenario. Each thread count runs in its own child process, since
//! bevy's compute pool is sized once per process.

use std::path::Path;
use std::process::{Command, ExitCode, Stdio};

use anyhow::{Context, Result, bail};

use crate::bench_model::median;
use crate::cli::{BenchArgs, Verbosity};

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
        .arg(out.join(swarm_study::RunDir::FRAMES));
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
    let manifest = swarm_study::Manifest::read(&out).context("the bench run's run.json")?;
    let frames = manifest.frames.map_or(0, |f| f.count) as f64;
    let wall = manifest.timings.wall_seconds;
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
