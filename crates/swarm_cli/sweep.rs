//! `swarm sweep`, `swarm sweep-task` and `swarm sweep collect`: many runs of one study,
//! on the local cores or as a Slurm array job, and their summary.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use swarm_scenario::{Limits, RawSlurm, SweepValue};
use swarm_study::DirKind;
use swarm_study::disk::{DirLock, is_nonempty_dir};
use swarm_study::{
    IndexedRun, Metric, Metrics, RunDir, SweepDir, SweepIndex, ranges, sha256_hex, summary_csv,
    write_atomic,
};

use crate::checkpoint::RunPlan;
use crate::cli::{CollectOptions, Verbosity};
use crate::load::available_memory;
use crate::run::execute;

/// Arguments of `swarm sweep SWEEP --out DIR`.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// The sweep file.
    pub sweep: PathBuf,
    /// The sweep directory.
    pub out: PathBuf,
    /// Replace a directory holding another sweep.
    pub force: bool,
    /// Only continue the sweep already in the directory.
    pub resume: bool,
    /// Local runs at once.
    pub jobs: Option<usize>,
    /// Submit to Slurm instead of running locally.
    pub slurm: bool,
    /// Block until the Slurm array is done.
    pub wait: bool,
    /// Slurm settings from flags, over the sweep file's.
    pub slurm_settings: RawSlurm,
}

/// `swarm sweep`.
pub fn sweep(opts: &SweepOptions, verbosity: Verbosity) -> Result<ExitCode> {
    let started = Instant::now();
    let limits = Limits {
        max_vehicles: swarm_scenario::DEFAULT_MAX_VEHICLES,
        available_memory: available_memory(),
    };
    let sweep = swarm_scenario::load_sweep(&opts.sweep, limits)?;
    let dir = std::path::absolute(&opts.out)
        .with_context(|| format!("cannot resolve {}", opts.out.display()))?;
    let index = SweepIndex {
        swarm_version: env!("CARGO_PKG_VERSION").to_string(),
        sweep_file: opts
            .sweep
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        base_sha256: sha256_hex(&sweep.base_text),
        seed: sweep.raw.seed,
        replicates: sweep.raw.replicates,
        parameters: sweep.parameters.clone(),
        record_every: sweep.raw.record_every.unwrap_or(1),
        checkpoint_every: sweep.raw.checkpoint_every,
        runs: sweep
            .runs
            .iter()
            .map(|r| IndexedRun {
                dir: SweepDir::run_dir_name(r.index),
                run: r.clone(),
            })
            .collect(),
    };

    let slurm_settings = opts.slurm.then(|| {
        let mut settings = sweep.raw.slurm.clone().unwrap_or_default();
        let flags = &opts.slurm_settings;
        settings.partition = flags.partition.clone().or(settings.partition);
        settings.time = flags.time.clone().or(settings.time);
        settings.cpus_per_task = flags.cpus_per_task.or(settings.cpus_per_task);
        settings.throttle = flags.throttle.or(settings.throttle);
        settings
    });
    if let Some(settings) = &slurm_settings {
        check_slurm_settings(settings, &dir)?;
        check_slurm()?;
    }
    crate::guard::utf8_path("the sweep directory", &dir)?;

    // A directory holding this same sweep is continued; anything else needs --force, which
    // replaces swarm's own files and refuses a directory holding anything else.
    let sweep_dir = SweepDir::new(&dir);
    let existing = sweep_dir
        .file(SweepDir::INDEX)
        .exists()
        .then(|| sweep_dir.index());
    let replace = match existing {
        Some(Ok(old)) if old.same_study(&index) => {
            if verbosity == Verbosity::Verbose {
                eprintln!("{}: continuing the sweep already there", dir.display());
            }
            false
        }
        Some(_) if !opts.force => bail!(
            "{} holds a different sweep (or a damaged sweep.json); pass --force to replace it",
            dir.display()
        ),
        None if opts.resume => bail!("{} holds no sweep to resume", dir.display()),
        None if is_nonempty_dir(&dir)? && !opts.force => bail!(
            "{} already holds files; pass --force to replace them, or choose another directory",
            dir.display()
        ),
        _ => opts.force,
    };
    if replace {
        swarm_study::owned::check_own(&dir, DirKind::Sweep, &[], "sweep directory")?;
    }
    fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let _lock = DirLock::acquire(&dir, "sweep directory")?;
    if replace {
        swarm_study::owned::clear_own(&dir, DirKind::Sweep, &[], "sweep directory")?;
    }
    for sub in [SweepDir::RUNS, SweepDir::LOGS] {
        fs::create_dir_all(dir.join(sub))
            .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
    }
    write_atomic(&sweep_dir.file(SweepDir::BASE), &sweep.base_text)?;
    let sweep_bytes =
        fs::read(&opts.sweep).with_context(|| format!("cannot read {}", opts.sweep.display()))?;
    write_atomic(&sweep_dir.file(SweepDir::SWEEP), &sweep_bytes)?;
    sweep_dir.write_index(&index)?;

    let missing = sweep_dir.missing_runs(&index);
    let total = index.runs.len();
    if missing.is_empty() {
        if verbosity != Verbosity::Quiet {
            eprintln!("all {total} runs of {} are complete", dir.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    if verbosity != Verbosity::Quiet && missing.len() < total {
        eprintln!(
            "{} of {total} runs are complete; running the other {}",
            total - missing.len(),
            missing.len()
        );
    }
    if let Some(settings) = &slurm_settings {
        let job = submit(&dir, &missing, settings, verbosity)?;
        if !opts.wait {
            return Ok(ExitCode::SUCCESS);
        }
        wait_for_job(&job)?;
    } else {
        let jobs = opts
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        if let Some(signal) = run_local(&dir, &missing, jobs.max(1), verbosity)? {
            if verbosity != Verbosity::Quiet {
                eprintln!(
                    "interrupted by signal {signal}; the runs that were going stopped at a checkpoint where they had one; run the same command again to finish the sweep"
                );
            }
            return Ok(ExitCode::from(crate::signals::StopSignal::exit_code(
                signal,
            )));
        }
    }
    let still = sweep_dir.missing_runs(&index);
    if !still.is_empty() {
        bail!(
            "{} of {total} runs did not complete ({}); their logs are in {}; run the same command again to finish them",
            still.len(),
            ranges(&still),
            sweep_dir.file(SweepDir::LOGS).display()
        );
    }
    if verbosity != Verbosity::Quiet {
        eprintln!(
            "{total} runs complete in {:.1} s -> {}",
            started.elapsed().as_secs_f64(),
            dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn task_command(dir: &Path, index: u64) -> Result<Command> {
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg("sweep-task")
        .arg(dir)
        .args(["--index", &index.to_string(), "--threads", "1", "-q"]);
    Ok(cmd)
}

/// Runs `missing` as child processes, `jobs` at a time. SIGINT or SIGTERM is passed on to
/// every run that is going, which checkpoints and stops; no new run starts, and the signal is
/// returned once all have stopped.
fn run_local(
    dir: &Path,
    missing: &[u64],
    jobs: usize,
    verbosity: Verbosity,
) -> Result<Option<i32>> {
    let stop = crate::signals::StopSignal::install()?;
    let bar = (verbosity != Verbosity::Quiet
        && std::io::IsTerminal::is_terminal(&std::io::stderr()))
    .then(|| indicatif::ProgressBar::new(missing.len() as u64));
    let mut queue = missing.iter().copied();
    let mut running: Vec<(u64, Child)> = Vec::new();
    let mut passed_on = None;
    loop {
        if passed_on.is_none()
            && let Some(signal) = stop.received()
        {
            for (_, child) in &running {
                crate::signals::pass_on(child, signal);
            }
            passed_on = Some(signal);
        }
        while running.len() < jobs && passed_on.is_none() {
            let Some(index) = queue.next() else { break };
            let log = swarm_study::disk::create_output(&SweepDir::new(dir).log(index))
                .with_context(|| format!("cannot create the log of run {index}"))?;
            let child = task_command(dir, index)?
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .context("cannot start a sweep task")?;
            running.push((index, child));
        }
        if running.is_empty() {
            break;
        }
        let mut k = 0;
        let mut finished = false;
        while k < running.len() {
            if running[k]
                .1
                .try_wait()
                .context("cannot wait for a sweep task")?
                .is_some()
            {
                running.swap_remove(k);
                finished = true;
                if let Some(bar) = &bar {
                    bar.inc(1);
                }
            } else {
                k += 1;
            }
        }
        if !finished {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    Ok(passed_on)
}

fn check_slurm() -> Result<()> {
    let ok = Command::new("sbatch")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        bail!(
            "--slurm needs Slurm's `sbatch` on PATH, and it was not found; run without --slurm to use the local cores"
        );
    }
    Ok(())
}

fn shell_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', "'\\''"))
}

/// Refuses what could change the meaning of the job script: a partition or time that is not
/// one plain word, and paths (the sweep directory, the swarm executable) holding a control
/// character, since `#SBATCH` lines and `sbatch` itself cannot quote a line break.
fn check_slurm_settings(settings: &RawSlurm, dir: &Path) -> Result<()> {
    for (flag, value) in [
        ("--partition (slurm.partition)", &settings.partition),
        ("--time (slurm.time)", &settings.time),
    ] {
        if let Some(value) = value {
            swarm_scenario::check_slurm_word(value)
                .map_err(|why| anyhow::anyhow!("{flag} {value:?} {why}"))?;
        }
    }
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    for (what, path) in [("the sweep directory", dir), ("the swarm executable", &exe)] {
        let text = crate::guard::utf8_path(what, path)?;
        if text.chars().any(char::is_control) {
            bail!(
                "{what} {text:?} holds a control character, which a Slurm job script cannot carry; choose another path"
            );
        }
    }
    Ok(())
}

/// The job script: the `#SBATCH` lines (whose values [`check_slurm_settings`] has checked)
/// and one command, every path in it quoted for the shell.
fn job_script(exe: &Path, dir: &Path, settings: &RawSlurm) -> String {
    let mut script = String::from("#!/bin/sh\n#SBATCH --job-name=swarm-sweep\n");
    if let Some(p) = &settings.partition {
        script.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &settings.time {
        script.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let cpus = settings.cpus_per_task.unwrap_or(1).max(1);
    script.push_str(&format!("#SBATCH --cpus-per-task={cpus}\n"));
    script.push_str(&format!(
        "exec {} sweep-task {} --index \"$SLURM_ARRAY_TASK_ID\" --threads {cpus} -q\n",
        shell_quote(&exe.to_string_lossy()),
        shell_quote(&dir.to_string_lossy())
    ));
    script
}

/// Writes `DIR/sweep.sbatch` and submits the missing runs as an array; returns the job id.
/// The log path goes to `sbatch` as an argument, never through the script.
fn submit(
    dir: &Path,
    missing: &[u64],
    settings: &RawSlurm,
    verbosity: Verbosity,
) -> Result<String> {
    let exe = std::env::current_exe().context("cannot find the swarm executable")?;
    let script = job_script(&exe, dir, settings);
    let script_path = dir.join(SweepDir::SBATCH);
    write_atomic(&script_path, script.as_bytes())?;
    let mut array = ranges(missing);
    if let Some(k) = settings.throttle {
        array.push_str(&format!("%{}", k.max(1)));
    }
    let mut log = std::ffi::OsString::from("--output=");
    log.push(dir.join(SweepDir::LOGS).join("%a.log"));
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(format!("--array={array}"))
        .arg(log)
        .arg(&script_path)
        .output()
        .context("cannot run sbatch")?;
    if !out.status.success() {
        bail!(
            "sbatch refused the sweep: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let job = String::from_utf8_lossy(&out.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap_or("")
        .to_string();
    if job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
        bail!(
            "sbatch printed no job id: {:?}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    write_atomic(
        &dir.join(SweepDir::SLURM_JOB),
        format!("{job}\n").as_bytes(),
    )?;
    if verbosity != Verbosity::Quiet {
        eprintln!(
            "submitted {} runs as Slurm array job {job} (--array={array})",
            missing.len()
        );
    }
    Ok(job)
}

/// Polls `squeue` until the job has left the queue.
fn wait_for_job(job: &str) -> Result<()> {
    loop {
        let out = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%i"])
            .output()
            .context("cannot run squeue")?;
        // squeue fails once a finished job is forgotten, and prints nothing once it is done.
        if !out.status.success() || out.stdout.iter().all(u8::is_ascii_whitespace) {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// `swarm sweep-task DIR --index I`: one run of a sweep; a complete run is skipped, an
/// interrupted one with a checkpoint is resumed, anything else starts again.
pub fn task(
    dir: &Path,
    index: u64,
    threads: Option<u16>,
    verbosity: Verbosity,
) -> Result<ExitCode> {
    let started = Instant::now();
    let sweep_dir = SweepDir::new(dir);
    let (sweep, entry) = match sweep_dir.task(index)? {
        Some(found) => found,
        None => {
            let sweep = sweep_dir.index()?;
            let Some(entry) = sweep.runs.iter().find(|r| r.run.index == index).cloned() else {
                bail!(
                    "{} has runs 0..{}, not {index}",
                    dir.display(),
                    sweep.runs.len()
                );
            };
            (sweep, entry)
        }
    };
    let entry = &entry;
    let run_dir =
        std::path::absolute(dir.join(&entry.dir)).context("cannot resolve the run directory")?;
    fs::create_dir_all(&run_dir).with_context(|| format!("cannot create {}", run_dir.display()))?;
    let lock = DirLock::acquire(&run_dir, "run directory")?;
    if RunDir::new(&run_dir).is_complete() {
        if verbosity != Verbosity::Quiet {
            eprintln!("run {index} is already complete");
        }
        return Ok(ExitCode::SUCCESS);
    }
    if run_dir.join(RunDir::CHECKPOINT).exists() {
        return crate::run::resume_locked(&run_dir, threads, verbosity, &lock);
    }
    // What an earlier attempt left is swarm's own, and is replaced; anything else stays.
    swarm_study::owned::clear_own(&run_dir, DirKind::Run, &[], "run directory")?;
    let base_path = sweep_dir.file(SweepDir::BASE);
    let base_bytes =
        swarm_study::disk::read_regular(&base_path, swarm_scenario::MAX_SCENARIO_BYTES)?;
    if sha256_hex(&base_bytes) != sweep.base_sha256 {
        bail!(
            "{} was changed after the sweep was expanded",
            base_path.display()
        );
    }
    let base = swarm_scenario::parse_scenario(&base_path, &base_bytes)?;
    let raw = swarm_scenario::run_scenario(&base, &entry.run)?;
    let limits = Limits {
        max_vehicles: swarm_scenario::DEFAULT_MAX_VEHICLES,
        available_memory: available_memory(),
    };
    let scenario = swarm_scenario::validate(&base_path, raw, limits)?;
    let specs: Vec<String> = entry
        .run
        .overrides
        .iter()
        .map(|o| format!("{}={}", o.path, o.text))
        .collect();
    let header = format!(
        "run {index} of sweep {}: base.ron with {}",
        sweep.sweep_file,
        specs.join(" ")
    );
    let copy = crate::run::scenario_copy(&header, &scenario, swarm_scenario::DEFAULT_MAX_VEHICLES)?;
    write_atomic(&run_dir.join(RunDir::SCENARIO), &copy)?;
    let plan = RunPlan {
        scenario_file: format!("base.ron (sweep run {index})"),
        out_dir: run_dir,
        steps: scenario.steps(),
        seed: scenario.seed(),
        threads,
        record_every: sweep.record_every,
        checkpoint_every: sweep.checkpoint_every,
        overrides: specs,
        max_vehicles: swarm_scenario::DEFAULT_MAX_VEHICLES,
        frames: None,
        trajectory_format: swarm_study::TrajectoryFormat::Csv,
        record_ids: None,
    };
    execute(crate::run::Job {
        plan: &plan,
        scenario: &scenario,
        scenario_sha256: sha256_hex(&copy),
        resume: None,
        simd: None,
        started,
        verbosity,
    })
}

/// `swarm sweep collect`.
pub fn collect(opts: &CollectOptions, verbosity: Verbosity) -> Result<ExitCode> {
    let metric: Metric = opts.metric.parse()?;
    if !(opts.near.is_finite() && opts.near > 0.0) {
        bail!("--near must be a positive distance");
    }
    let sweep_dir = SweepDir::new(&opts.dir);
    let index = sweep_dir.index()?;
    check_collect_outputs(opts)?;
    let param = parameter_column(&index, opts.param.as_deref())?;
    let missing = sweep_dir.missing_runs(&index);
    if !missing.is_empty() {
        bail!(
            "{} of {} runs are missing or incomplete ({}); finish them with `swarm sweep` on the same sweep file and directory",
            missing.len(),
            index.runs.len(),
            ranges(&missing)
        );
    }
    let metrics = every_run_metrics(opts, &sweep_dir, &index)?;
    let csv_path = opts
        .output
        .clone()
        .unwrap_or_else(|| sweep_dir.file(SweepDir::SUMMARY_CSV));
    write_atomic(&csv_path, summary_csv(&index, &metrics).as_bytes())?;
    let plot_path = opts
        .plot
        .clone()
        .unwrap_or_else(|| sweep_dir.file(SweepDir::SUMMARY_PNG));
    write_atomic(&plot_path, &summary_plot(&index, &metrics, param, metric)?)?;
    if verbosity != Verbosity::Quiet {
        eprintln!("wrote {} and {}", csv_path.display(), plot_path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuses `-o` and `--plot` files that would replace the sweep's own files, lie inside its
/// runs, or exist without `--force`.
fn check_collect_outputs(opts: &CollectOptions) -> Result<()> {
    let protected: Vec<PathBuf> = [
        SweepDir::INDEX,
        SweepDir::SWEEP,
        SweepDir::BASE,
        SweepDir::SBATCH,
    ]
    .iter()
    .map(|f| opts.dir.join(f))
    .collect();
    let runs = fs::canonicalize(opts.dir.join(SweepDir::RUNS)).ok();
    for (flag, file) in [("-o", &opts.output), ("--plot", &opts.plot)] {
        if let Some(file) = file {
            let parent = file.parent().filter(|p| !p.as_os_str().is_empty());
            let inside_runs = parent
                .and_then(|p| fs::canonicalize(p).ok())
                .zip(runs.as_ref())
                .is_some_and(|(p, runs)| p.starts_with(runs));
            if inside_runs {
                bail!(
                    "{flag} {} lies inside the sweep's runs, which swarm reads and never changes; choose another place",
                    file.display()
                );
            }
            crate::guard::check_file_output(flag, file, opts.force, &protected)?;
        }
    }
    Ok(())
}

/// The parameter on the plot's x axis: `--param`, or the first, or none (replicates).
fn parameter_column(index: &SweepIndex, param: Option<&str>) -> Result<Option<usize>> {
    match param {
        Some(p) => Ok(Some(index.parameter(p).with_context(|| {
            format!(
                "{p:?} is not a parameter of this sweep; they are: {}",
                index.parameters.join(", ")
            )
        })?)),
        None => Ok((!index.parameters.is_empty()).then_some(0)),
    }
}

/// The metrics of one run, its scenario loaded with the command line's limits.
fn run_metrics(run: &RunDir, near: f64) -> Result<Metrics> {
    let (_, scenario) = crate::load::load_scenario(
        &run.scenario_path(),
        &[],
        swarm_scenario::DEFAULT_MAX_VEHICLES,
    )?;
    Ok(Metrics::of_run(run, &scenario, near)?)
}

/// Every run's metrics, in index order, read on a pool of `--threads`.
fn every_run_metrics(
    opts: &CollectOptions,
    sweep_dir: &SweepDir,
    index: &SweepIndex,
) -> Result<Vec<Metrics>> {
    let threads = opts.threads.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        usize::from,
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the collect threads")?;
    let each: Vec<Result<Metrics>> = pool.install(|| {
        use rayon::prelude::*;
        index
            .runs
            .par_iter()
            .map(|r| {
                run_metrics(&sweep_dir.run(r), opts.near)
                    .with_context(|| format!("run {}", r.run.index))
            })
            .collect()
    });
    // The first failure in index order is the one reported, whatever the threads did.
    each.into_iter().collect()
}

/// `summary.png`: `metric` of every run against parameter `param` (or the replicate). Text
/// values are placed at 0, 1, 2, … in the order they first appear.
fn summary_plot(
    index: &SweepIndex,
    metrics: &[Metrics],
    param: Option<usize>,
    metric: Metric,
) -> Result<Vec<u8>> {
    let mut points = Vec::new();
    let mut categories: BTreeMap<String, usize> = BTreeMap::new();
    let mut numeric = true;
    for (entry, m) in index.runs.iter().zip(metrics) {
        let r = &entry.run;
        let x_label = match param {
            Some(k) => r.values[k].to_text(),
            None => r.replicate.to_string(),
        };
        let x = match param.map(|k| &r.values[k]) {
            Some(SweepValue::Integer(i)) => *i as f64,
            Some(SweepValue::Number(f)) => *f,
            Some(SweepValue::Text(_)) => {
                numeric = false;
                f64::NAN
            }
            None => f64::from(r.replicate),
        };
        let next = categories.len();
        categories.entry(x_label.clone()).or_insert(next);
        points.push((x, x_label, m.get(metric)));
    }
    let labels: Option<Vec<String>> = (!numeric).then(|| {
        let mut v: Vec<(usize, String)> = categories.iter().map(|(k, i)| (*i, k.clone())).collect();
        v.sort();
        v.into_iter().map(|(_, k)| k).collect()
    });
    let xy: Vec<(f64, f64)> = points
        .iter()
        .map(|(x, label, y)| {
            (
                if numeric {
                    *x
                } else {
                    categories[label] as f64
                },
                *y,
            )
        })
        .collect();
    let x_name = param.map_or("replicate".to_string(), |k| index.parameters[k].clone());
    let title = format!("{}: {} against {x_name}", index.sweep_file, metric.name());
    let canvas = swarm_render::plot_metric(
        &xy,
        labels.as_deref(),
        &x_name,
        metric.name(),
        &title,
        900,
        600,
    )?;
    swarm_render::encode_png(&canvas).context("cannot encode the plot")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The job script of a sweep directory whose name holds quotes, spaces, `$(…)` and
    /// backticks runs exactly one command, with the directory as one argument.
    #[test]
    fn the_job_script_quotes_every_path() {
        let base = std::env::temp_dir().join(format!("swarm-script-{}", std::process::id()));
        let dir = base.join("it's a $(touch pwned) `touch pwned2` dir");
        fs::create_dir_all(&dir).unwrap();
        let settings = RawSlurm {
            partition: Some("debug".into()),
            time: Some("00:10:00".into()),
            cpus_per_task: Some(2),
            throttle: None,
        };
        check_slurm_settings(&settings, &dir).unwrap();
        let script = job_script(Path::new("/bin/echo"), &dir, &settings);
        let lines: Vec<&str> = script.lines().collect();
        assert_eq!(
            lines[..5],
            [
                "#!/bin/sh",
                "#SBATCH --job-name=swarm-sweep",
                "#SBATCH --partition=debug",
                "#SBATCH --time=00:10:00",
                "#SBATCH --cpus-per-task=2"
            ]
        );
        assert_eq!(lines.len(), 6, "{script}");
        let path = base.join("job.sh");
        fs::write(&path, &script).unwrap();
        let out = Command::new("sh")
            .arg(&path)
            .current_dir(&base)
            .env("SLURM_ARRAY_TASK_ID", "7")
            .output()
            .unwrap();
        assert!(out.status.success());
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            format!("sweep-task {} --index 7 --threads 2 -q\n", dir.display())
        );
        assert!(!base.join("pwned").exists() && !base.join("pwned2").exists());
        // A line break in the directory, or a value that is not one word, is refused.
        let newline = base.join("a\nb");
        fs::create_dir_all(&newline).unwrap();
        assert!(check_slurm_settings(&settings, &newline).is_err());
        for bad in ["debug\ntouch x", "a b", "a;b", "$(x)", ""] {
            let s = RawSlurm {
                partition: Some(bad.into()),
                ..settings.clone()
            };
            assert!(check_slurm_settings(&s, &dir).is_err(), "{bad:?} accepted");
        }
        let _ = fs::remove_dir_all(&base);
    }
}
