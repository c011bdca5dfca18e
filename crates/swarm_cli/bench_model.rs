//! `swarm bench` of the vehicle model: random 2a and 2b vehicles on the seed's light or
//! among K lights, timed after a warm-up, one child process per thread count.

use std::path::Path;
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use swarm_core::{Boundary, Simulation};

use crate::bench::{BenchArgs, median};
use crate::cli::Verbosity;
use crate::output::write_atomic;

/// The CSV header of `--csv`.
pub const CSV_HEADER: &str =
    "precision,agents,sources,threads,steps,seconds_per_step,agent_steps_per_s,bytes_per_agent";

/// One measured configuration.
#[derive(Clone, Debug)]
pub struct Row {
    precision: String,
    agents: u64,
    sources: u32,
    threads: usize,
    steps: u64,
    seconds_per_step: f64,
    bytes_per_agent: f64,
}

impl Row {
    fn agent_steps_per_s(&self) -> f64 {
        self.agents as f64 / self.seconds_per_step
    }

    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{:.6e},{:.4e},{:.1}",
            self.precision,
            self.agents,
            self.sources,
            self.threads,
            self.steps,
            self.seconds_per_step,
            self.agent_steps_per_s(),
            self.bytes_per_agent
        )
    }

    fn parse(line: &str) -> Option<Row> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 8 {
            return None;
        }
        Some(Row {
            precision: f[0].to_string(),
            agents: f[1].parse().ok()?,
            sources: f[2].parse().ok()?,
            threads: f[3].parse().ok()?,
            steps: f[4].parse().ok()?,
            seconds_per_step: f[5].parse().ok()?,
            bytes_per_agent: f[7].parse().ok()?,
        })
    }
}

/// Resident memory of this process, from `/proc/self/status`.
fn resident_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// `swarm bench-worker`: runs every configuration on this process's thread count and prints
/// one CSV row each.
pub fn worker(
    agents: &[u64],
    sources: &[u32],
    steps: u64,
    repeats: u32,
    threads: usize,
) -> Result<ExitCode> {
    let threads = swarm_core::init_compute_pool(threads);
    for &k in sources {
        for &n in agents {
            let before = resident_bytes().unwrap_or(0);
            let (config, state) = swarm_bench::vehicle_world(n, k, Boundary::SeedJump);
            let mut sim = Simulation::new(config, state);
            sim.run(2);
            let after = resident_bytes().unwrap_or(0);
            let mut times = Vec::with_capacity(repeats as usize);
            for _ in 0..repeats {
                let t = Instant::now();
                sim.run(steps);
                times.push(t.elapsed().as_secs_f64() / steps as f64);
            }
            let row = Row {
                precision: "f64".into(),
                agents: n,
                sources: k,
                threads,
                steps,
                seconds_per_step: median(times),
                bytes_per_agent: after.saturating_sub(before) as f64 / n as f64,
            };
            println!("{}", row.csv());
            drop(sim);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `swarm bench` without `--render`.
pub fn bench_model(args: &BenchArgs, verbosity: Verbosity) -> Result<ExitCode> {
    for p in &args.precision {
        match p.as_str() {
            "f64" => {}
            "f32" => bail!("--precision f32: the f32 path is not implemented yet; use f64"),
            other => bail!("--precision {other:?}: the precisions are f64 and f32"),
        }
    }
    let steps = args.steps.unwrap_or(20);
    let threads: Vec<u16> = match &args.threads {
        Some(t) => t.clone(),
        None => vec![std::thread::available_parallelism().map_or(1, |n| n.get()) as u16],
    };
    let list = |v: &[u64]| v.iter().map(u64::to_string).collect::<Vec<_>>().join(",");
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    let mut rows = Vec::new();
    for &t in &threads {
        let out = Command::new(&exe)
            .arg("bench-worker")
            .args(["--agents", &list(&args.agents)])
            .args([
                "--sources",
                &args
                    .sources
                    .iter()
                    .map(u32::to_string)
                    .collect::<Vec<_>>()
                    .join(","),
            ])
            .args([
                "--steps",
                &steps.to_string(),
                "--repeats",
                &args.repeats.to_string(),
            ])
            .args(["--threads", &t.to_string()])
            .stderr(Stdio::inherit())
            .output()
            .context("cannot start a bench worker")?;
        if !out.status.success() {
            bail!("the bench worker with {t} threads failed ({})", out.status);
        }
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let row =
                Row::parse(line).with_context(|| format!("the bench worker printed {line:?}"))?;
            if verbosity != Verbosity::Quiet {
                eprintln!(
                    "{:>9} agents {:>5} sources {:>3} threads: {:>10.3} µs/step {:>10.3e} agent-steps/s {:>6.1} B/agent",
                    row.agents,
                    row.sources,
                    row.threads,
                    row.seconds_per_step * 1e6,
                    row.agent_steps_per_s(),
                    row.bytes_per_agent
                );
            }
            rows.push(row);
        }
    }
    let mut csv = format!("{CSV_HEADER}\n");
    for r in &rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    match &args.csv {
        Some(path) => write_atomic(path, csv.as_bytes())?,
        None => print!("{csv}"),
    }
    if let Some(path) = &args.plot {
        plot(&rows, path)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn plot(rows: &[Row], path: &Path) -> Result<()> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in rows {
        let name = format!(
            "{} {} source{} {} thread{}",
            r.precision,
            r.sources,
            if r.sources == 1 { "" } else { "s" },
            r.threads,
            if r.threads == 1 { "" } else { "s" }
        );
        match series.iter_mut().find(|(n, _)| *n == name) {
            Some((_, pts)) => pts.push((r.agents as f64, r.agent_steps_per_s())),
            None => series.push((name, vec![(r.agents as f64, r.agent_steps_per_s())])),
        }
    }
    let canvas = swarm_render::plot_throughput(&series, 900, 600)?;
    let png = swarm_render::encode_png(&canvas).context("cannot encode the plot")?;
    write_atomic(path, &png)
}
