//! `swarm run`, `swarm resume` and `swarm validate`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use swarm_core::Simulation;
use swarm_scenario::{Limits, Override, Scenario};

use crate::checkpoint::{CHECKPOINT_FILE, Checkpoint, RunPlan};
use crate::cli::{RunArgs, Verbosity};
use crate::frames::{FrameWriter, clear_old_frames, make_animations};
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

/// `swarm run`: resolves the plan, checks every directory, then runs from step 0.
pub fn run(args: &RunArgs, verbosity: Verbosity) -> Result<ExitCode> {
    let started = Instant::now();
    let simd = args
        .simd
        .as_deref()
        .map(crate::bench_model::parse_simd)
        .transpose()?;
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
    let out_dir = std::path::absolute(&out_dir)
        .with_context(|| format!("cannot resolve {}", out_dir.display()))?;
    if let Some(ids) = &args.record_ids
        && let Some(&last) = ids.0.last()
        && last as u64 >= scenario.n_agents
    {
        bail!(
            "--record-ids: vehicle {last} does not exist; the scenario has {} vehicles (ids 0 to {})",
            scenario.n_agents,
            scenario.n_agents.saturating_sub(1)
        );
    }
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
    let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_FILE));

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

    let plan = RunPlan {
        scenario_file: args.scenario.display().to_string(),
        out_dir,
        steps: scenario.steps(),
        seed: scenario.seed(),
        threads: args.threads,
        record_every: args.record_every,
        checkpoint_every: args.checkpoint_every,
        overrides: specs,
        max_vehicles: args.max_vehicles,
        frames: frame_plan,
        trajectory_format: args.trajectory_format,
        record_ids: args.record_ids.clone().map(|l| l.0),
    };
    execute(Job {
        plan: &plan,
        scenario: &scenario,
        scenario_sha256: sha256_hex(&copy),
        resume: None,
        simd,
        started,
        verbosity,
    })
}

/// `swarm resume`: continues a run from its checkpoint to the original final step.
pub fn resume(dir: &Path, threads: Option<u16>, verbosity: Verbosity) -> Result<ExitCode> {
    let started = Instant::now();
    if !dir.is_dir() {
        bail!("{} is not a directory", dir.display());
    }
    let manifest_path = dir.join("run.json");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&manifest_path).with_context(|| {
            format!(
                "{} is not a run directory: cannot read run.json",
                dir.display()
            )
        })?)
        .with_context(|| format!("{} is damaged", manifest_path.display()))?;
    if manifest["status"] == "complete" {
        if verbosity != Verbosity::Quiet {
            eprintln!(
                "{}: the run is already complete; nothing to resume",
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if !dir.join(CHECKPOINT_FILE).exists() {
        bail!(
            "{} has no {CHECKPOINT_FILE}: the run was not started with --checkpoint-every and was not interrupted cleanly, so it cannot be resumed",
            dir.display()
        );
    }
    let checkpoint = Checkpoint::read(dir)?;
    let scenario_path = dir.join("scenario.ron");
    let bytes = std::fs::read(&scenario_path)
        .with_context(|| format!("cannot read {}", scenario_path.display()))?;
    let sha = sha256_hex(&bytes);
    if sha != checkpoint.scenario_sha256 {
        bail!(
            "{} does not match the checkpoint (sha256 {sha}, the checkpoint was written for {}); it was changed after the run started",
            scenario_path.display(),
            checkpoint.scenario_sha256
        );
    }
    // scenario.ron is the effective scenario, so no overrides are applied again.
    let (_, scenario) = load_scenario(&scenario_path, &[], checkpoint.plan.max_vehicles)?;
    let mut plan = checkpoint.plan.clone();
    // The run continues in the directory given, wherever it has moved; frames that lived
    // inside it move with it.
    let new_dir =
        std::path::absolute(dir).with_context(|| format!("cannot resolve {}", dir.display()))?;
    if let Some(frames) = &mut plan.frames
        && let Ok(inside) = frames.dir.strip_prefix(&plan.out_dir)
    {
        frames.dir = new_dir.join(inside);
    }
    plan.out_dir = new_dir;
    if threads.is_some() {
        plan.threads = threads;
    }
    if checkpoint.state.agents.len() as u64 != scenario.n_agents {
        bail!(
            "{} holds {} agents but the scenario has {}",
            dir.join(CHECKPOINT_FILE).display(),
            checkpoint.state.agents.len(),
            scenario.n_agents
        );
    }
    execute(Job {
        plan: &plan,
        scenario: &scenario,
        scenario_sha256: sha,
        resume: Some(checkpoint),
        simd: None,
        started,
        verbosity,
    })
}

/// One run to carry out: what [`execute`] needs.
pub(crate) struct Job<'a> {
    /// The settings.
    pub plan: &'a RunPlan,
    /// The validated scenario.
    pub scenario: &'a Scenario,
    /// The sha256 of `OUT/scenario.ron`.
    pub scenario_sha256: String,
    /// The checkpoint to continue from, if resuming.
    pub resume: Option<Checkpoint>,
    /// A forced SIMD path.
    pub simd: Option<swarm_core::SimdPath>,
    /// When the command started.
    pub started: Instant,
    /// How much to say.
    pub verbosity: Verbosity,
}

/// Runs `job.plan` from step 0 or from `job.resume` to its final step.
pub(crate) fn execute(job: Job<'_>) -> Result<ExitCode> {
    let (plan, scenario) = (job.plan, job.scenario);
    let out_dir = &plan.out_dir;
    let threads = match plan.threads {
        Some(n) => usize::from(n),
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let threads_used = swarm_core::init_compute_pool(threads);
    let steps = plan.steps;
    let started_unix = job
        .resume
        .as_ref()
        .map_or_else(unix_now, |c| c.started_unix);
    let mut manifest = Manifest {
        swarm_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario_file: plan.scenario_file.clone(),
        scenario_sha256: job.scenario_sha256.clone(),
        settings: Settings {
            steps,
            seed: plan.seed,
            threads: threads_used,
            record_every: plan.record_every,
            overrides: plan.overrides.clone(),
            precision: scenario.config.precision.name(),
            // Known once the simulation is built, below.
            simd: "pending",
        },
        agents: scenario.n_agents,
        status: RunStatus::Running,
        frames: plan.frames.as_ref().map(|p| FramesInfo {
            dir: p.dir.display().to_string(),
            every: p.every,
            width: p.settings.width,
            height: p.settings.height,
            count: 0,
        }),
        step: job.resume.as_ref().map_or(0, |c| c.state.step),
        error: None,
        timings: Timings {
            started_unix,
            ..Timings::default()
        },
    };
    manifest.write(out_dir)?;
    let outcome = simulate(job, &mut manifest);
    if let Err(err) = &outcome {
        manifest.status = RunStatus::Failed;
        manifest.error = Some(format!("{err:#}"));
        manifest.timings.finished_unix = Some(unix_now());
        // Best effort: whatever stopped the run (a full disk, say) may stop this write too,
        // and then `run.json` still says `running`.
        let _ = manifest.write(out_dir);
    }
    outcome
}

/// The body of [`execute`] once `run.json` exists: builds or restores the simulation, runs
/// it to the final step and finishes the outputs and `manifest`.
fn simulate(job: Job<'_>, manifest: &mut Manifest) -> Result<ExitCode> {
    let Job {
        plan,
        scenario,
        scenario_sha256,
        resume,
        simd,
        started,
        verbosity,
    } = job;
    let out_dir = &plan.out_dir;
    let steps = plan.steps;
    let threads_used = manifest.settings.threads;
    let started_unix = manifest.timings.started_unix;

    let initial = scenario.initial_state();
    let bodies: Vec<_> = match plan.frames {
        Some(_) => initial.agents.iter().map(|a| a.body).collect(),
        None => Vec::new(),
    };
    let trajectory_path = out_dir.join(plan.trajectory_format.file_name());
    let mut poses = Vec::new();
    let start: Vec<_> = match plan.frames {
        Some(_) => initial.agents.iter().map(|a| a.pose).collect(),
        None => Vec::new(),
    };
    let (mut sim, mut trajectory, mut frames, mut simulate_seconds) = match resume {
        None => {
            let mut sim = Simulation::new(scenario.config.clone(), initial);
            let mut trajectory = TrajectoryWriter::create(
                &trajectory_path,
                plan.trajectory_format,
                plan.record_ids.clone(),
                crate::output::n_records(steps, plan.record_every),
                scenario.n_agents,
            )?;
            sim.poses_into(&mut poses);
            trajectory.record(0, &poses)?;
            let frames = match &plan.frames {
                Some(fp) => Some(FrameWriter::start(
                    fp,
                    &scenario.config,
                    &bodies,
                    &poses,
                    threads_used,
                    None,
                )?),
                None => None,
            };
            (sim, trajectory, frames, 0.0)
        }
        Some(ck) => {
            drop(initial);
            let sim = Simulation::try_new(scenario.config.clone(), ck.state)
                .context("the checkpoint's state does not fit its scenario")?;
            let trajectory = TrajectoryWriter::resume(
                &trajectory_path,
                ck.trajectory_len,
                plan.trajectory_format,
                plan.record_ids.clone(),
            )?;
            let frames = match (&plan.frames, &ck.frames) {
                (Some(fp), Some(saved)) => Some(FrameWriter::start(
                    fp,
                    &scenario.config,
                    &bodies,
                    &start,
                    threads_used,
                    Some(saved),
                )?),
                (None, None) => None,
                _ => bail!("the checkpoint's frames do not match its settings"),
            };
            (sim, trajectory, frames, ck.simulate_seconds)
        }
    };
    drop(bodies);
    drop(start);
    if let Some(path) = simd {
        sim.set_simd_path(path);
    }
    manifest.settings.simd = sim.simd_path().name();
    manifest.write(out_dir)?;
    let first = sim.step() + 1;
    if verbosity == Verbosity::Verbose {
        eprintln!(
            "running {} agents from step {} to {steps} on {threads_used} threads into {}",
            scenario.n_agents,
            first - 1,
            out_dir.display()
        );
    }

    let stop = StopSignal::install()?;
    let progress = progress_bar(steps, first - 1, verbosity);
    let mut interrupted = None;
    let checkpoint_now = |sim: &mut Simulation,
                          trajectory: &mut TrajectoryWriter,
                          frames: &mut Option<FrameWriter>,
                          simulate_seconds: f64|
     -> Result<()> {
        let trajectory_len = trajectory.sync()?;
        let frames = match frames {
            Some(f) => Some(f.sync()?),
            None => None,
        };
        Checkpoint {
            scenario_sha256: scenario_sha256.clone(),
            plan: plan.clone(),
            state: sim.snapshot(),
            trajectory_len,
            frames,
            simulate_seconds,
            started_unix,
        }
        .write(out_dir)
    };
    for step in first..=steps {
        let t = Instant::now();
        sim.tick();
        simulate_seconds += t.elapsed().as_secs_f64();
        let record = step.is_multiple_of(plan.record_every) || step == steps;
        if record || frames.is_some() {
            sim.poses_into(&mut poses);
        }
        if record || frames.is_some() {
            check_finite(step, &poses)?;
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
        if plan
            .checkpoint_every
            .is_some_and(|k| step.is_multiple_of(k))
            && step < steps
        {
            checkpoint_now(&mut sim, &mut trajectory, &mut frames, simulate_seconds)?;
            manifest.step = step;
            manifest.write(out_dir)?;
        }
    }
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    let done = sim.step();
    if interrupted.is_some() {
        checkpoint_now(&mut sim, &mut trajectory, &mut frames, simulate_seconds)?;
    } else {
        trajectory.sync()?;
    }
    if let Some(frames) = frames {
        let listed = frames.finish()?;
        if interrupted.is_none()
            && let Some(fp) = &plan.frames
        {
            make_animations(fp, &listed)?;
        }
        if let Some(info) = &mut manifest.frames {
            info.count = listed.len();
        }
    }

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
    manifest.write(out_dir).context("cannot finish the run")?;
    if let Some(signal) = interrupted {
        if verbosity != Verbosity::Quiet {
            eprintln!(
                "interrupted by signal {signal} after step {done} of {steps}; `swarm resume {}` continues it",
                out_dir.display()
            );
        }
        return Ok(ExitCode::from(StopSignal::exit_code(signal)));
    }
    // A complete run needs no checkpoint.
    let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_FILE));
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

/// Stops a run whose numbers have overflowed, instead of writing infinities and NaNs.
fn check_finite(step: u64, poses: &[swarm_core::Pose]) -> Result<()> {
    if let Some((id, pose)) = poses
        .iter()
        .enumerate()
        .find(|(_, p)| !(p.position.is_finite() && p.heading.is_finite()))
    {
        bail!(
            "the simulation diverged at step {step}: agent {id} reached x = {:e}, y = {:e}, theta = {:e}; \
             the field's amplitudes or the world's size are too large for f64",
            pose.position.x,
            pose.position.y,
            pose.heading
        );
    }
    Ok(())
}

fn progress_bar(steps: u64, at: u64, verbosity: Verbosity) -> Option<indicatif::ProgressBar> {
    if verbosity == Verbosity::Quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_position(at);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
    {
        bar.set_style(style);
    }
    Some(bar)
}
