//! `swarm bench` of the vehicle model: random 2a and 2b vehicles on the seed's light or
//! among K lights, timed after a warm-up, one child process per thread count.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use swarm_core::{Boundary, Precision, SimdPath, Simulation};

use crate::cli::Verbosity;
use crate::cli::{BenchArgs, parse_simd};
use swarm_study::write_atomic;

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

/// A field of `/proc/self/status` in bytes: `VmRSS` (resident now) or `VmHWM` (peak).
fn status_bytes(field: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// What a bench worker builds.
#[derive(Clone, Debug)]
pub enum Model {
    /// `agents` random 2a and 2b vehicles among `sources` lights.
    Random {
        /// The state's precision.
        precision: Precision,
        /// Vehicles.
        agents: u64,
        /// Lights.
        sources: u32,
    },
    /// The model of a scenario file with `--set` overrides, at its own count.
    Scenario(PathBuf, Vec<String>),
}

/// `swarm bench-worker`: runs one configuration on this process's thread count and prints
/// its CSV row. One process per configuration keeps the peak-memory reading its own. With
/// `overlap`, it then runs `steps` more steps, untimed, builds the world again and runs its
/// first 2 steps, and notes the deepest overlaps at the start and after any of these steps.
pub fn worker(
    model: &Model,
    steps: u64,
    repeats: u32,
    threads: usize,
    simd: Option<SimdPath>,
    overlap: bool,
) -> Result<ExitCode> {
    let threads = swarm_core::init_compute_pool(threads);
    let before = status_bytes("VmRSS:").unwrap_or(0);
    let build = || -> Result<(Simulation, Precision, u64, u32)> {
        Ok(match model {
            &Model::Random {
                precision,
                agents,
                sources,
            } => {
                let sim = swarm_scenario::population::vehicle_sim(
                    agents,
                    sources,
                    Boundary::SeedJump,
                    precision,
                );
                (sim, precision, agents, sources)
            }
            Model::Scenario(path, set) => {
                let overrides = crate::load::parse_overrides(set)?;
                let (_, s) = crate::load::load_scenario(
                    path,
                    &overrides,
                    swarm_scenario::DEFAULT_MAX_VEHICLES,
                )?;
                let sources = s.config.sources.0.len() as u32;
                let sim = Simulation::new(s.config.clone(), s.initial_state());
                (sim, s.config.precision, s.n_agents, sources)
            }
        })
    };
    let (mut sim, precision, agents, sources) = build()?;
    if let Some(path) = simd {
        sim.set_simd_path(path);
    }
    sim.run(2);
    let peak = status_bytes("VmHWM:").unwrap_or(0);
    let mut times = Vec::with_capacity(repeats as usize);
    for _ in 0..repeats {
        let t = Instant::now();
        sim.run(steps);
        times.push(t.elapsed().as_secs_f64() / steps as f64);
    }
    let row = Row {
        precision: precision.name().into(),
        agents,
        sources,
        threads,
        steps,
        seconds_per_step: median(times),
        bytes_per_agent: peak.saturating_sub(before) as f64 / agents as f64,
    };
    println!("{}", row.csv());
    let mut note = format!("simd {}", sim.simd_path().name());
    let contacts = sim.contact_counts();
    if contacts.examined > 0 {
        // The last timed step's pairs, per vehicle, and pair evaluations at the median speed.
        let per = |v: u64| v as f64 / agents as f64;
        note.push_str(&format!(
            "; contacts: {:.1} pairs examined and {:.1} in contact per vehicle a step, {:.3e} pair evaluations/s",
            per(contacts.examined),
            per(contacts.touching),
            contacts.examined as f64 / row.seconds_per_step
        ));
    }
    if overlap {
        let mut worst = swarm_core::Overlaps::default();
        for _ in 0..steps {
            sim.tick();
            worst = worst.max(sim.overlaps());
        }
        // The first steps, from the start, again: measuring them in the warm-up would have
        // counted the measure's memory in the peak.
        drop(sim);
        let mut fresh = build()?.0;
        if let Some(path) = simd {
            fresh.set_simd_path(path);
        }
        worst = worst.max(fresh.overlaps());
        for _ in 0..2 {
            fresh.tick();
            worst = worst.max(fresh.overlaps());
        }
        note.push_str(&format!(
            "; deepest overlaps at the start, after each of the first 2 steps and after each of {steps} more steps: {:.3e} D between vehicles, {:.3e} D into obstacles or walls, at most {} centres inside",
            worst.vehicles, worst.obstacles, worst.centres_inside
        ));
    }
    eprintln!("# {note}");
    Ok(ExitCode::SUCCESS)
}

/// `swarm bench` without `--render`.
pub fn bench_model(args: &BenchArgs, verbosity: Verbosity) -> Result<ExitCode> {
    // Clap leaves `requires = "scenario"` unchecked beside --agents, which conflicts with it.
    if args.scenario.is_none() {
        if args.overlap {
            bail!("--overlap measures a scenario's bodies and needs --scenario");
        }
        if !args.set.is_empty() {
            bail!("--set overrides a field of the --scenario file and needs --scenario");
        }
    }
    let mut precisions = Vec::new();
    for p in &args.precision {
        precisions.push(match p.as_str() {
            "f64" => Precision::F64,
            "f32" => Precision::F32,
            other => bail!("--precision {other:?}: the precisions are f64 and f32"),
        });
    }
    let simd = match &args.simd {
        Some(name) => Some(parse_simd(name)?),
        None => None,
    };
    let steps = args.steps.unwrap_or(20);
    let threads: Vec<u16> = match &args.threads {
        Some(t) => t.clone(),
        None => vec![std::thread::available_parallelism().map_or(1, |n| n.get()) as u16],
    };
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    let models: Vec<Model> = match &args.scenario {
        Some(path) => {
            // Refused here, with the loader's message and exit code 2, before any worker.
            let overrides = crate::load::parse_overrides(&args.set)?;
            crate::load::load_scenario(path, &overrides, swarm_scenario::DEFAULT_MAX_VEHICLES)?;
            vec![Model::Scenario(path.clone(), args.set.clone())]
        }
        None => precisions
            .iter()
            .flat_map(|&precision| {
                args.sources.iter().flat_map(move |&sources| {
                    args.agents.iter().map(move |&agents| Model::Random {
                        precision,
                        agents,
                        sources,
                    })
                })
            })
            .collect(),
    };
    let mut rows = Vec::new();
    for model in &models {
        for &t in &threads {
            let mut cmd = Command::new(&exe);
            cmd.arg("bench-worker");
            let what = match model {
                Model::Random {
                    precision,
                    agents,
                    sources,
                } => {
                    cmd.args(["--precision", precision.name()])
                        .args(["--agents", &agents.to_string()])
                        .args(["--sources", &sources.to_string()]);
                    format!("{} {agents} agents {sources} sources", precision.name())
                }
                Model::Scenario(path, set) => {
                    cmd.arg("--scenario").arg(path);
                    for o in set {
                        cmd.arg("--set").arg(o);
                    }
                    path.display().to_string()
                }
            };
            cmd.args(["--steps", &steps.to_string()])
                .args(["--repeats", &args.repeats.to_string()])
                .args(["--threads", &t.to_string()]);
            if let Some(path) = simd {
                cmd.args(["--simd", path.name()]);
            }
            if args.overlap {
                cmd.arg("--overlap");
            }
            let out = cmd
                .stderr(Stdio::piped())
                .output()
                .context("cannot start a bench worker")?;
            let stderr = String::from_utf8_lossy(&out.stderr);
            if !out.status.success() {
                bail!(
                    "the bench worker for {what} on {t} threads failed ({}): {}",
                    out.status,
                    stderr.trim()
                );
            }
            let path_note = stderr
                .lines()
                .find_map(|l| l.strip_prefix("# "))
                .unwrap_or("")
                .to_string();
            for line in String::from_utf8_lossy(&out.stdout).lines() {
                let row = Row::parse(line)
                    .with_context(|| format!("the bench worker printed {line:?}"))?;
                if verbosity != Verbosity::Quiet {
                    eprintln!(
                        "{} {:>9} agents {:>4} sources {:>2} threads: {:>11.3} µs/step {:>10.3e} agent-steps/s {:>6.1} B/agent ({path_note})",
                        row.precision,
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
    Ok(write_atomic(path, &png)?)
}
