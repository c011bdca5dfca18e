//! `swarm run`, `swarm resume` and `swarm validate`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use swarm_core::Simulation;
use swarm_scenario::{Limits, Scenario};
use swarm_study::{
    ContactTotals, DirKind, FramesInfo, Manifest, RunDir, RunStatus, Settings, Timings,
    TrajectoryWriter, sha256_hex, unix_now, write_atomic,
};

use crate::checkpoint::{Checkpoint, RunPlan};
use crate::cli::{RunArgs, Verbosity};
use crate::frames::{FrameWriter, make_animations};
use crate::load::{load_scenario, parse_overrides};
use crate::output::{IdList, check_dir, prepare_dir};
use crate::signals::StopSignal;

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
        .map(crate::cli::parse_simd)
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
        && let Some(last) = ids.last()
        && last as u64 >= scenario.n_agents
    {
        bail!(
            "--record-ids: vehicle {last} does not exist; the scenario has {} vehicles (ids 0 to {})",
            scenario.n_agents,
            scenario.n_agents.saturating_sub(1)
        );
    }
    let frame_plan = crate::frames::plan(args, &scenario, &out_dir)?;
    if !args.no_space_check {
        check_space(args, &scenario, &out_dir, frame_plan.as_ref())?;
    }
    // Every path is checked before anything is written.
    crate::guard::utf8_path("the output directory", &out_dir)?;
    check_dir(&out_dir, args.force, "output directory")?;
    if let Some(plan) = &frame_plan {
        crate::guard::utf8_path("the frames directory", &plan.dir)?;
        check_dir(&plan.dir, args.force, "frames directory")?;
        let protected = run_files(&out_dir, &args.scenario);
        for (flag, file) in [("--gif", &plan.gif), ("--mp4", &plan.mp4)] {
            if let Some(file) = file {
                crate::guard::utf8_path(flag, file)?;
                crate::guard::check_file_output(flag, file, args.force, &protected)?;
            }
        }
    }
    // The copy is byte for byte when nothing was overridden, and the effective scenario
    // otherwise, so running the copy always reproduces the run.
    let copy = if overrides.is_empty() {
        bytes
    } else {
        let header = format!(
            "{} with overrides: {}",
            args.scenario.display(),
            specs.join(" ")
        );
        scenario_copy(&header, &scenario, args.max_vehicles)?
    };
    let extra = if args.force {
        earlier_outputs(&out_dir)
    } else {
        Vec::new()
    };
    if args.force {
        swarm_study::owned::check_own(&out_dir, DirKind::Run, &extra, "output directory")?;
        if let Some(plan) = &frame_plan
            && !plan.dir.starts_with(&out_dir)
        {
            swarm_study::owned::check_own(&plan.dir, DirKind::Frames, &[], "frames directory")?;
        }
    }
    prepare_dir(&out_dir, args.force, "output directory")?;
    let _lock = swarm_study::disk::DirLock::acquire(&out_dir, "output directory")?;
    if args.force {
        swarm_study::owned::clear_own(&out_dir, DirKind::Run, &extra, "output directory")?;
        if let Some(plan) = &frame_plan
            && !plan.dir.starts_with(&out_dir)
        {
            swarm_study::owned::clear_own(&plan.dir, DirKind::Frames, &[], "frames directory")?;
        }
    }
    write_atomic(&out_dir.join(RunDir::SCENARIO), &copy)?;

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
        record_ids: args.record_ids.as_ref().map(IdList::expand),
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

/// Bytes a trajectory row takes in CSV, as measured on typical runs (step, id and three
/// floats in shortest round-trip form).
const CSV_ROW_BYTES: u64 = 64;

/// Bytes a PNG frame takes per pixel, as measured on typical frames (1.2 for 640x480 of a
/// thousand vehicles, 2 for 1024x1024 of a hundred thousand).
const PNG_BYTES_PER_PIXEL: u64 = 2;

/// The free space of the file system holding `path`, or its nearest existing ancestor.
fn free_space(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    let dir = path.ancestors().find(|p| p.is_dir())?;
    let stat = rustix::fs::statvfs(dir).ok()?;
    let dev = std::fs::metadata(dir).ok()?.dev();
    Some((stat.f_bavail.saturating_mul(stat.f_frsize), dev))
}

/// Refuses a run whose outputs would not fit on disk, with the estimate and the free space:
/// a render section and a large `--steps` once wrote 24 GB of frames before the disk filled.
fn check_space(
    args: &RunArgs,
    scenario: &Scenario,
    out_dir: &Path,
    frames: Option<&crate::frames::FramePlan>,
) -> Result<()> {
    let steps = scenario.steps();
    let vehicles = args
        .record_ids
        .as_ref()
        .map_or(scenario.n_agents, IdList::len);
    let rows = swarm_study::n_records(steps, args.record_every).saturating_mul(vehicles);
    let row_bytes = match args.trajectory_format {
        swarm_study::TrajectoryFormat::Csv => CSV_ROW_BYTES,
        swarm_study::TrajectoryFormat::Npy => 40,
    };
    let trajectory = rows.saturating_mul(row_bytes);
    let mut needs: Vec<(PathBuf, u64, String)> = vec![(
        out_dir.to_path_buf(),
        trajectory,
        format!("the trajectory {}", swarm_scenario::human_bytes(trajectory)),
    )];
    if let Some(fp) = frames {
        let count = swarm_study::n_records(steps, fp.every);
        let pixels = u64::from(fp.settings.width) * u64::from(fp.settings.height);
        let bytes = count.saturating_mul(pixels.saturating_mul(PNG_BYTES_PER_PIXEL));
        needs.push((
            fp.dir.clone(),
            bytes,
            format!(
                "{count} frames of {}x{} {}",
                fp.settings.width,
                fp.settings.height,
                swarm_scenario::human_bytes(bytes)
            ),
        ));
    }
    // Outputs on one file system add up.
    let mut by_device: Vec<(u64, u64, u64, PathBuf, Vec<String>)> = Vec::new();
    for (path, bytes, what) in needs {
        let Some((free, dev)) = free_space(&path) else {
            continue;
        };
        match by_device.iter_mut().find(|d| d.0 == dev) {
            Some(d) => {
                d.2 = d.2.saturating_add(bytes);
                d.4.push(what);
            }
            None => by_device.push((dev, free, bytes, path, vec![what])),
        }
    }
    for (_, free, bytes, path, what) in by_device {
        if bytes > free {
            bail!(
                "this run would write an estimated {} ({}) but {} has {} free; lower --steps, raise --record-every or --frame-every, or pass --no-space-check to run anyway",
                swarm_scenario::human_bytes(bytes),
                what.join(", "),
                path.ancestors()
                    .find(|p| p.is_dir())
                    .unwrap_or(&path)
                    .display(),
                swarm_scenario::human_bytes(free)
            );
        }
    }
    Ok(())
}

/// The files of a run directory that swarm reads back, and the scenario a run starts from:
/// no output flag may name one of them.
pub fn run_files(out_dir: &Path, scenario: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = [
        RunDir::MANIFEST,
        RunDir::SCENARIO,
        RunDir::TRAJECTORY_CSV,
        RunDir::TRAJECTORY_NPY,
        RunDir::CHECKPOINT,
    ]
    .iter()
    .map(|f| out_dir.join(f))
    .collect();
    files.push(scenario.to_path_buf());
    files
}

/// What the run.json already in `dir` says its run wrote beside the fixed names: a frames
/// directory of another name and animations inside `dir`.
fn earlier_outputs(dir: &Path) -> Vec<swarm_study::owned::Extra> {
    let Some(frames) = Manifest::read(dir).ok().and_then(|m| m.frames) else {
        return Vec::new();
    };
    let mut extra = vec![(PathBuf::from(frames.dir), Some(DirKind::Frames))];
    for file in [frames.gif, frames.mp4].into_iter().flatten() {
        extra.push((PathBuf::from(file), None));
    }
    // Only entries directly inside the directory count; anything else is not this run's.
    extra.retain(|(p, _)| p.parent() == Some(dir));
    extra
}

/// The effective scenario as RON, headed by `header` as a comment, checked to read back to
/// the same scenario before anything runs: what swarm writes, it can read.
pub fn scenario_copy(header: &str, scenario: &Scenario, max_vehicles: u64) -> Result<Vec<u8>> {
    let body = swarm_scenario::to_ron(&scenario.raw);
    let mut text = String::new();
    for line in header.lines() {
        text.push_str("// ");
        // A comment ends at a line break of any kind, so none may be left inside one.
        text.extend(line.chars().map(|c| if c.is_control() { ' ' } else { c }));
        text.push('\n');
    }
    text.push_str(&body);
    let path = Path::new("scenario.ron");
    let reread = swarm_scenario::parse_scenario(path, text.as_bytes())
        .map_err(anyhow::Error::from)
        .and_then(|raw| {
            let limits = Limits {
                max_vehicles,
                available_memory: None,
            };
            Ok(swarm_scenario::validate(path, raw, limits)?)
        });
    match reread {
        Ok(again) if swarm_scenario::to_ron(&again.raw) == body => Ok(text.into_bytes()),
        Ok(_) => bail!(
            "the effective scenario does not read back as itself, so its copy could not reproduce the run; this is a bug in swarm, please report it"
        ),
        Err(err) => bail!(
            "the effective scenario cannot be written so that it reads back ({err:#}); check the --set and sweep values"
        ),
    }
}

/// `swarm resume`: continues a run from its checkpoint to the original final step.
pub fn resume(dir: &Path, threads: Option<u16>, verbosity: Verbosity) -> Result<ExitCode> {
    if !dir.is_dir() {
        bail!("{} is not a directory", dir.display());
    }
    let lock = swarm_study::disk::DirLock::acquire(dir, "run directory")?;
    resume_locked(dir, threads, verbosity, &lock)
}

/// [`resume`] once the caller holds the directory's lock.
pub(crate) fn resume_locked(
    dir: &Path,
    threads: Option<u16>,
    verbosity: Verbosity,
    _lock: &swarm_study::disk::DirLock,
) -> Result<ExitCode> {
    let started = Instant::now();
    let manifest = Manifest::read(dir)?;
    if manifest.status == RunStatus::Complete {
        if verbosity != Verbosity::Quiet {
            eprintln!(
                "{}: the run is already complete; nothing to resume",
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if !dir.join(RunDir::CHECKPOINT).exists() {
        bail!(
            "{} has no {}: the run was not started with --checkpoint-every and was not interrupted cleanly, so it cannot be resumed",
            dir.display(),
            RunDir::CHECKPOINT
        );
    }
    let checkpoint = Checkpoint::read(dir)?;
    if manifest.run_id != checkpoint.run_id {
        bail!(
            "{} belongs to run {}, but run.json describes run {:?}; a checkpoint resumes only the run that wrote it",
            dir.join(RunDir::CHECKPOINT).display(),
            checkpoint.run_id,
            manifest.run_id
        );
    }
    let scenario_path = dir.join(RunDir::SCENARIO);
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
    // Where the animations go must still exist, or the whole rest of the run would be spent
    // before failing at the end.
    if let Some(frames) = &plan.frames {
        for (flag, file) in [("--gif", &frames.gif), ("--mp4", &frames.mp4)] {
            if let Some(file) = file
                && !file
                    .parent()
                    .is_some_and(|p| p.is_dir() || p == plan.out_dir)
            {
                bail!(
                    "the run writes its {flag} to {}, but that directory no longer exists; create it again, then resume",
                    file.display()
                );
            }
        }
    }
    if threads.is_some() {
        plan.threads = threads;
    }
    if checkpoint.state.agents.len() as u64 != scenario.n_agents {
        bail!(
            "{} holds {} agents but the scenario has {}",
            dir.join(RunDir::CHECKPOINT).display(),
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
    let run_id = match &job.resume {
        Some(ck) => ck.run_id.clone(),
        None => new_run_id(out_dir),
    };
    let mut manifest = Manifest {
        swarm_version: env!("CARGO_PKG_VERSION").to_string(),
        run_id,
        scenario_file: plan.scenario_file.clone(),
        scenario_sha256: job.scenario_sha256.clone(),
        settings: Settings {
            steps,
            seed: plan.seed,
            threads: threads_used,
            record_every: plan.record_every,
            overrides: plan.overrides.clone(),
            precision: scenario.config.precision.name().to_string(),
            // Known once the simulation is built, below.
            simd: "pending".to_string(),
        },
        agents: scenario.n_agents,
        status: RunStatus::Running,
        frames: plan.frames.as_ref().map(|p| FramesInfo {
            dir: p.dir.display().to_string(),
            every: p.every,
            width: p.settings.width,
            height: p.settings.height,
            count: 0,
            gif: p.gif.as_ref().map(|g| g.display().to_string()),
            mp4: p.mp4.as_ref().map(|m| m.display().to_string()),
        }),
        step: job.resume.as_ref().map_or(0, |c| c.state.step),
        error: None,
        contacts: None,
        timings: Timings {
            started_unix,
            ..Timings::default()
        },
    };
    // Signals are caught from before the world is built, so that one arriving while a large
    // world is set up still ends in a checkpoint and an `interrupted` run.json.
    let stop = StopSignal::install()?;
    manifest.write(out_dir)?;
    let outcome = simulate(job, &mut manifest, &stop);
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

/// A run under way: the simulation and the outputs written from it, with what a checkpoint
/// of it needs.
struct Running<'a> {
    plan: &'a RunPlan,
    sim: Simulation,
    trajectory: TrajectoryWriter,
    frames: Option<FrameWriter>,
    /// Seconds spent stepping, over every session of the run.
    simulate_seconds: f64,
    /// Contacts summed over every session of the run, when bodies are resolved.
    contacts: Option<ContactTotals>,
    /// The poses of the last step copied out, reused from step to step.
    poses: Vec<swarm_core::Pose>,
    run_id: String,
    scenario_sha256: String,
    started_unix: f64,
}

impl<'a> Running<'a> {
    /// Builds the world and writes step 0, or restores a checkpoint and reopens its outputs.
    fn start(job: &Job<'a>, resume: Option<Checkpoint>, manifest: &Manifest) -> Result<Self> {
        let (plan, scenario) = (job.plan, job.scenario);
        let threads = manifest.settings.threads;
        let drawn = plan.frames.is_some();
        let bodies: Vec<_> = scenario.agent_bodies().filter(|_| drawn).collect();
        let trajectory_path = plan.out_dir.join(plan.trajectory_format.file_name());
        let mut poses = Vec::new();
        let mut contacts = scenario
            .config
            .resolves_bodies()
            .then(ContactTotals::default);
        let (sim, trajectory, frames, simulate_seconds) = match resume {
            None => {
                let (initial, report) = scenario.initial_state_with_report();
                if let Some(warning) = report.warning()
                    && job.verbosity != Verbosity::Quiet
                {
                    eprintln!("warning: {warning}");
                }
                let mut sim = Simulation::new(scenario.config.clone(), initial);
                let mut trajectory = TrajectoryWriter::create(
                    &trajectory_path,
                    plan.trajectory_format,
                    plan.record_ids.clone(),
                    swarm_study::n_records(plan.steps, plan.record_every),
                    scenario.n_agents,
                )?;
                sim.poses_into(&mut poses);
                check_finite(0, &poses)?;
                trajectory.record(0, &poses)?;
                let frames = match &plan.frames {
                    Some(fp) => Some(FrameWriter::start(
                        fp,
                        &scenario.config,
                        &bodies,
                        &poses,
                        threads,
                        None,
                        fp.settings.rays.then(|| sim.readings()),
                    )?),
                    None => None,
                };
                (sim, trajectory, frames, 0.0)
            }
            Some(ck) => {
                // The frames' start (for trails) is the initial state's; it is placed only
                // when drawn.
                let start: Vec<_> = if drawn {
                    scenario
                        .initial_state()
                        .agents
                        .iter()
                        .map(|a| a.pose)
                        .collect()
                } else {
                    Vec::new()
                };
                if contacts.is_some() != ck.contacts.is_some() {
                    bail!("the checkpoint's contact counts do not match its scenario");
                }
                contacts = ck.contacts;
                let sim = Simulation::try_new(scenario.config.clone(), ck.state)
                    .context("the checkpoint's state does not fit its scenario")?;
                let trajectory = TrajectoryWriter::resume(
                    &trajectory_path,
                    ck.trajectory_len,
                    ck.trajectory_xxh3,
                    plan.trajectory_format,
                    plan.record_ids.clone(),
                )?;
                let frames = match (&plan.frames, &ck.frames) {
                    (Some(fp), Some(saved)) => Some(FrameWriter::start(
                        fp,
                        &scenario.config,
                        &bodies,
                        &start,
                        threads,
                        Some(saved),
                        None,
                    )?),
                    (None, None) => None,
                    _ => bail!("the checkpoint's frames do not match its settings"),
                };
                (sim, trajectory, frames, ck.simulate_seconds)
            }
        };
        Ok(Running {
            plan,
            sim,
            trajectory,
            frames,
            simulate_seconds,
            contacts,
            poses,
            run_id: manifest.run_id.clone(),
            scenario_sha256: job.scenario_sha256.clone(),
            started_unix: manifest.timings.started_unix,
        })
    }

    /// One step: the tick, then its trajectory rows and frame, when due.
    fn advance(&mut self, step: u64) -> Result<()> {
        let t = Instant::now();
        self.sim.tick();
        self.simulate_seconds += t.elapsed().as_secs_f64();
        if let Some(total) = &mut self.contacts {
            let counts = self.sim.contact_counts();
            total.vehicle_pairs += counts.vehicle_pairs;
            total.obstacle += counts.obstacle;
        }
        let last = step == self.plan.steps;
        let record = step.is_multiple_of(self.plan.record_every) || last;
        if record || self.frames.is_some() {
            self.sim.poses_into(&mut self.poses);
            check_finite(step, &self.poses)?;
        }
        if record {
            self.trajectory.record(step, &self.poses)?;
        }
        if let Some(frames) = &mut self.frames {
            let readings = frames
                .wants_readings(step, last)
                .then(|| self.sim.readings());
            frames.after_step(step, last, &self.poses, readings)?;
        }
        Ok(())
    }

    /// Syncs every output and writes `checkpoint.bin` for the step reached.
    fn checkpoint(&mut self) -> Result<()> {
        let (trajectory_len, trajectory_xxh3) = self.trajectory.sync()?;
        let frames = match &mut self.frames {
            Some(f) => Some(f.sync()?),
            None => None,
        };
        Checkpoint {
            run_id: self.run_id.clone(),
            scenario_sha256: self.scenario_sha256.clone(),
            plan: self.plan.clone(),
            state: self.sim.snapshot(),
            trajectory_len,
            trajectory_xxh3,
            frames,
            simulate_seconds: self.simulate_seconds,
            started_unix: self.started_unix,
            contacts: self.contacts,
        }
        .write(&self.plan.out_dir)
    }

    /// Closes the outputs once the steps are done or a signal stopped them: a checkpoint when
    /// stopped (or before animations, which a signal may stop too), the frame list, the
    /// animations. Returns the frames written and the signal that stopped the run, if any.
    fn finish(
        mut self,
        mut interrupted: Option<i32>,
        stop: &StopSignal,
        threads: usize,
    ) -> Result<(usize, Option<i32>)> {
        let animations = self
            .plan
            .frames
            .as_ref()
            .filter(|fp| interrupted.is_none() && (fp.gif.is_some() || fp.mp4.is_some()));
        if interrupted.is_some() || animations.is_some() {
            self.checkpoint()?;
        } else {
            self.trajectory.sync()?;
        }
        let Some(frames) = self.frames.take() else {
            return Ok((0, interrupted));
        };
        let listed = frames.finish()?;
        if let Some(fp) = animations
            && let Err(err) = make_animations(fp, &listed, stop, threads)
        {
            match crate::signals::Stopped::of(&err) {
                Some(signal) => interrupted = Some(signal),
                None => return Err(err),
            }
        }
        Ok((listed.len(), interrupted))
    }
}

/// The body of [`execute`] once `run.json` exists: builds or restores the simulation, runs
/// it to the final step and finishes the outputs and `manifest`.
fn simulate(mut job: Job<'_>, manifest: &mut Manifest, stop: &StopSignal) -> Result<ExitCode> {
    let (plan, verbosity) = (job.plan, job.verbosity);
    let (out_dir, steps) = (&plan.out_dir, plan.steps);
    let threads = manifest.settings.threads;
    let resume = job.resume.take();
    let mut run = Running::start(&job, resume, manifest)?;
    if let Some(path) = job.simd {
        run.sim.set_simd_path(path);
    }
    manifest.settings.simd = run.sim.simd_path().name().to_string();
    manifest.write(out_dir)?;
    let first = run.sim.step() + 1;
    if verbosity == Verbosity::Verbose {
        eprintln!(
            "running {} agents from step {} to {steps} on {threads} threads into {}",
            job.scenario.n_agents,
            first - 1,
            out_dir.display()
        );
    }

    // A signal is noticed at the end of a step.
    let progress = progress_bar(steps, first - 1, verbosity);
    let mut interrupted = None;
    for step in first..=steps {
        run.advance(step)?;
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
            run.checkpoint()?;
            manifest.step = step;
            manifest.write(out_dir)?;
        }
    }
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    let done = run.sim.step();
    let simulate_seconds = run.simulate_seconds;
    manifest.contacts = run.contacts;
    let (frames_written, interrupted) = run.finish(interrupted, stop, threads)?;
    if let Some(info) = &mut manifest.frames {
        info.count = frames_written;
    }
    finish_manifest(
        manifest,
        out_dir,
        interrupted,
        done,
        simulate_seconds,
        job.started,
    )?;
    report(&job, manifest, interrupted, done)
}

/// Writes the final `run.json`: its status, step and timings.
fn finish_manifest(
    manifest: &mut Manifest,
    out_dir: &Path,
    interrupted: Option<i32>,
    done: u64,
    simulate_seconds: f64,
    started: Instant,
) -> Result<()> {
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
    manifest.write(out_dir).context("cannot finish the run")
}

/// The run's last words: how to resume it when a signal stopped it, or, once complete, its
/// checkpoint removed and a summary line. The exit code.
fn report(
    job: &Job<'_>,
    manifest: &Manifest,
    interrupted: Option<i32>,
    done: u64,
) -> Result<ExitCode> {
    let out_dir = &job.plan.out_dir;
    let quiet = job.verbosity == Verbosity::Quiet;
    if let Some(signal) = interrupted {
        if !quiet {
            eprintln!(
                "interrupted by signal {signal} after step {done} of {}; `swarm resume {}` continues it",
                job.plan.steps,
                out_dir.display()
            );
        }
        return Ok(ExitCode::from(StopSignal::exit_code(signal)));
    }
    // A complete run needs no checkpoint.
    let _ = std::fs::remove_file(out_dir.join(RunDir::CHECKPOINT));
    if !quiet {
        eprintln!(
            "{} agents, {done} steps in {:.3} s ({:.3} s of it simulating, {:.0} steps/s) -> {}",
            job.scenario.n_agents,
            manifest.timings.wall_seconds,
            manifest.timings.simulate_seconds,
            manifest.timings.steps_per_second,
            out_dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
/// A new run's identity: unique across runs and machines in practice (the time, the process
/// and the directory, hashed), and never reused by a resume.
fn new_run_id(out_dir: &Path) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let seed = format!("{nanos}:{}:{}", std::process::id(), out_dir.display());
    sha256_hex(seed.as_bytes())[..16].to_string()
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

/// The progress bar's rate: whole steps per second, as the summary line gives it.
fn rate_text(per_sec: f64) -> String {
    format!("{per_sec:.0} steps/s")
}

fn progress_bar(steps: u64, at: u64, verbosity: Verbosity) -> Option<indicatif::ProgressBar> {
    if verbosity == Verbosity::Quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_position(at);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {rate}  eta {eta}")
    {
        bar.set_style(style.with_key(
            "rate",
            |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&rate_text(state.per_sec()));
            },
        ));
    }
    Some(bar)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_progress_rate_is_whole_steps_per_second() {
        assert_eq!(super::rate_text(2990.9011), "2991 steps/s");
        assert_eq!(super::rate_text(0.4), "0 steps/s");
    }
}
