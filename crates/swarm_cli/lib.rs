//! The `swarm` command line as a library: [`main_with_args`] is the binary, and
//! [`try_main`] runs a command for another front end and hands back its error.

#![forbid(unsafe_code)]

mod bench;
mod bench_model;
mod checkpoint;
mod cli;
mod frames;
mod guard;
mod live;
mod load;
mod output;
mod plot;
mod run;
mod serve;
mod signals;
mod sweep;

use std::process::ExitCode;

use clap::{CommandFactory, Parser};

use crate::cli::{Cli, Command, SweepAction, Verbosity};

pub use crate::load::run_limits;

/// The exit code for bad input of any kind.
const EXIT_BAD_INPUT: u8 = 2;

/// Runs the `swarm` command line on `args` (the program's name first) as the binary does:
/// prints what it prints, and returns its exit code (2 for bad input of any kind).
pub fn main_with_args<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let args = match Cli::try_parse_from(args) {
        Ok(args) => args,
        Err(err) => {
            // clap prints help and version to stdout with success, usage errors with code 2.
            let _ = err.print();
            return ExitCode::from(err.exit_code().clamp(0, 255) as u8);
        }
    };
    match dispatch(args) {
        Ok(code) => code,
        Err(err) => {
            if is_broken_pipe(&err) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {err:#}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// Runs the command line `args` (the program's name first) without printing its errors:
/// the exit code of a command that ran (0, or 128 + the signal that stopped it), or the message the binary prints after `error: `
/// (and exits 2 for) when the command refused its input. This is how other front ends (the
/// Python package) run `swarm run` itself, so that they write what it writes.
pub fn try_main<I, T>(args: I) -> Result<u8, String>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let args = Cli::try_parse_from(args).map_err(|e| e.to_string().trim_end().to_string())?;
    let code = dispatch(args).map_err(|err| format!("{err:#}"))?;
    // `ExitCode` shows its number only by comparison.
    Ok((0..=u8::MAX)
        .find(|&k| ExitCode::from(k) == code)
        .unwrap_or(u8::MAX))
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Runs the chosen subcommand.
fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    let verbosity = if cli.quiet {
        Verbosity::Quiet
    } else if cli.verbose {
        Verbosity::Verbose
    } else {
        Verbosity::Normal
    };
    match cli.command {
        Command::Run(args) => crate::run::run(&args, verbosity),
        Command::Validate { scenario, set } => crate::run::validate(&scenario, &set, verbosity),
        Command::Resume { run_dir, threads } => crate::run::resume(&run_dir, threads, verbosity),
        Command::Plot {
            run_dir,
            output,
            size,
            force,
        } => crate::plot::plot(&run_dir, output.as_deref(), size, force, verbosity),
        Command::Serve(args) => crate::serve::serve(&args, verbosity),
        Command::Sweep(args) => match args.action {
            Some(SweepAction::Collect(opts)) => crate::sweep::collect(&opts, verbosity),
            None => {
                let (Some(sweep), Some(out)) = (args.sweep, args.out) else {
                    anyhow::bail!("swarm sweep needs a sweep file and --out DIR");
                };
                let opts = crate::sweep::SweepOptions {
                    sweep,
                    out,
                    force: args.force,
                    resume: args.resume,
                    jobs: args.jobs.map(|j| j as usize),
                    slurm: args.slurm,
                    wait: args.wait,
                    slurm_settings: swarm_scenario::RawSlurm {
                        partition: args.partition,
                        time: args.time,
                        cpus_per_task: args.cpus_per_task,
                        throttle: args.throttle,
                    },
                };
                crate::sweep::sweep(&opts, verbosity)
            }
        },
        Command::SweepTask {
            dir,
            index,
            threads,
        } => crate::sweep::task(&dir, index, threads, verbosity),
        Command::BenchWorker {
            precision,
            agents,
            sources,
            scenario,
            set,
            steps,
            repeats,
            threads,
            simd,
            overlap,
        } => {
            let precision = match precision.as_str() {
                "f32" => swarm_core::Precision::F32,
                _ => swarm_core::Precision::F64,
            };
            let simd = simd.as_deref().map(crate::cli::parse_simd).transpose()?;
            let model = match scenario {
                Some(path) => crate::bench_model::Model::Scenario(path, set),
                None => crate::bench_model::Model::Random {
                    precision,
                    agents,
                    sources,
                },
            };
            crate::bench_model::worker(&model, steps, repeats, usize::from(threads), simd, overlap)
        }
        Command::Bench(args) => crate::bench::bench(&args, verbosity),
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "swarm", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
    }
}
