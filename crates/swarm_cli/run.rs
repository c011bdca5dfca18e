//! `swarm run` and `swarm validate`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use swarm_core::Simulation;
use swarm_scenario::{Limits, Override, Scenario};

use crate::cli::{RunArgs, Verbosity};
use crate::frames::{FrameWriter, clear_old_frames};
use crate::output::{
    FramesInfo, Manifest, RunStatus, Settings, Timings, TrajectoryWriter, check_dir, prepare_dir,
    sha256_hex, unix_now, write_atomic,
};
use crate::signals::StopSignal;

/// Memory available to new allocations, from `/proc/meminfo`, when the system says.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Parses the `--set` flags.
pub fn parse_overrides(specs: &[String]) -> Result<Vec<Override>> {
    specs
        .iter()
        .map(|s| Override::parse(s).map_err(anyhow::Error::from))
        .collect()
}

/// Loads a scenario with overrides, checked against the vehicle limit and free memory.
pub fn load_scenario(
    path: &Path,
    overrides: &[Override],
    max_vehicles: u64,
) -> Result<(Vec<u8>, Scenario)> {
    let limits = Limits {
        max_vehicles,
        available_memory: available_memory(),
    };
    Ok(swarm_scenario::load(path, overrides, limits)?)
}

/// `swarm validate`.
pub fn validate(path: &Path, set: &[String], verbosity: Verbosity) -> Result<ExitCode> {
    let overrides = parse_overrides(set)?;
    let (_, scenario) = load_scenario(path, &overrides, swarm_scenario::DEFAULT_MAX_VEHICLES)?;
    if verbosity != Verbosity::Quiet {
        println!(
            "{}: ok: {} agents, {} sources, {} steps",
            path.display(),
            scenario.n_agents,
            scenario.config.sources.0.len(),
            scenario.steps()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn default_out_dir(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned());
    PathBuf::from("out").join(stem.unwrap_or_else(|| "run".to_string()))
}

/// `swarm run`.
pub fn run(args: &RunArgs, verbosity: Verbosity) -> Result<ExitCode> {
    let started = Instant::now();
    let started_unix = unix_now();
    let mut specs = args.set.clone();
    if let Some(steps) = args.steps {
        specs.push(format!("steps={steps}"));
    }
    if let Some(seed) = args.seed {
        specs.push(format!("seed={seed}"));
    }
    let overrides = parse_overrides(&specs)?;
    let (bytes, scenario) = load_scenario(&args.scenario, &overrides, args.max_vehicles)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&args.scenario));
    let frame_plan = crate::frames::plan(args, &scenario, &out_dir)?;
    // Every directory is checked before anything is written.
    check_dir(&out_dir, args.force, "output directory")?;
    if let Some(plan) = &frame_plan {
        check_dir(&plan.dir, args.force, "frames directory")?;
    }
    prepare_dir(&out_dir, args.force, "output directory")?;
    if let Some(plan) = &frame_plan {
        clear_old_frames(&plan.dir)?;
    }

    let threads = usize::from(args.threads.unwrap_or(0));
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    let threads_used = swarm_core::init_compute_pool(threads);

    // The copy is byte for byte when nothing was overridden, and the effective scenario
    // otherwise, so running the copy always reproduces the run.
    let copy = if overrides.is_empty() {
        bytes
    } else {
        let mut text = format!(
            "// {} with overrides: {}\n",
            args.scenario.display(),
            specs.join(" ")
        );
        text.push_str(&swarm_scenario::to_ron(&scenario.raw));
        text.into_bytes()
    };
    write_atomic(&out_dir.join("scenario.ron"), &copy)?;

    let steps = scenario.steps();
    let mut manifest = Manifest {
        swarm_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario_file: args.scenario.display().to_string(),
        scenario_sha256: sha256_hex(&copy),
        settings: Settings {
            steps,
            seed: scenario.seed(),
            threads: threads_used,
            record_every: args.record_every,
            overrides: specs.clone(),
        },
        agents: scenario.n_agents,
        status: RunStatus::Running,
        frames: frame_plan.as_ref().map(|p| FramesInfo {
            dir: p.dir.display().to_string(),
            every: p.every,
            width: p.settings.width,
            height: p.settings.height,
            count: 0,
        }),
        step: 0,
        timings: Timings {
            started_unix,
            ..Timings::default()
        },
    };
    manifest.write(&out_dir)?;
    if verbosity == Verbosity::Verbose {
        eprintln!(
            "running {} agents for {steps} steps on {threads_used} threads into {}",
            scenario.n_agents,
            out_dir.display()
        );
    }

    let state = scenario.initial_state();
    let bodies: Vec<_> = match frame_plan {
        Some(_) => state.agents.iter().map(|a| a.body).collect(),
        None => Vec::new(),
    };
    let mut sim = Simulation::new(scenario.config.clone(), state);
    let mut trajectory = TrajectoryWriter::create(&out_dir.join("trajectory.csv"))?;
    let mut poses = Vec::new();
    sim.poses_into(&mut poses);
    trajectory.record(0, &poses)?;
    let mut frames = match &frame_plan {
        Some(plan) => Some(FrameWriter::start(
            plan,
            &scenario.config,
            &bodies,
            &poses,
            threads_used,
        )?),
        None => None,
    };
    drop(bodies);

    let stop = StopSignal::install()?;
    let progress = progress_bar(steps, verbosity);
    let mut simulate_seconds = 0.0;
    let mut interrupted = None;
    for step in 1..=steps {
        let t = Instant::now();
        sim.tick();
        simulate_seconds += t.elapsed().as_secs_f64();
        let record = step % args.record_every == 0 || step == steps;
        if record || frames.is_some() {
            sim.poses_into(&mut poses);
        }
        if record {
            trajectory.record(step, &poses)?;
        }
        if let Some(frames) = &mut frames {
            frames.after_step(step, step == steps, &poses)?;
        }
        if let Some(bar) = &progress {
            bar.set_position(step);
        }
        if let Some(signal) = stop.received() {
            interrupted = Some(signal);
            break;
        }
    }
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    trajectory.finish()?;
    if let Some(frames) = frames {
        let count = frames.finish()?;
        if let Some(info) = &mut manifest.frames {
            info.count = count;
        }
    }

    let done = sim.step();
    manifest.status = if interrupted.is_some() {
        RunStatus::Interrupted
    } else {
        RunStatus::Complete
    };
    manifest.step = done;
    manifest.timings.finished_unix = Some(unix_now());
    manifest.timings.wall_seconds = started.elapsed().as_secs_f64();
    manifest.timings.simulate_seconds = simulate_seconds;
    manifest.timings.steps_per_second = if simulate_seconds > 0.0 {
        done as f64 / simulate_seconds
    } else {
        0.0
    };
    manifest.write(&out_dir).context("cannot finish the run")?;
    if let Some(signal) = interrupted {
        if verbosity != Verbosity::Quiet {
            eprintln!(
                "interrupted by signal {signal} after step {done} of {steps}; outputs up to it are in {}",
                out_dir.display()
            );
        }
        return Ok(ExitCode::from(StopSignal::exit_code(signal)));
    }
    if verbosity != Verbosity::Quiet {
        eprintln!(
            "{} agents, {done} steps in {:.3} s ({:.0} steps/s) -> {}",
            scenario.n_agents,
            simulate_seconds,
            manifest.timings.steps_per_second,
            out_dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn progress_bar(steps: u64, verbosity: Verbosity) -> Option<indicatif::ProgressBar> {
    if verbosity == Verbosity::Quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
    {
        bar.set_style(style);
    }
    Some(bar)
}
