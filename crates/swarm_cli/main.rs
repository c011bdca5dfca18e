//! The `swarm` command line: run, validate and inspect Braitenberg swarm scenarios.

#![forbid(unsafe_code)]

mod bench;
mod bench_model;
mod checkpoint;
mod cli;
mod frames;
mod guard;
mod load;
mod output;
mod plot;
mod run;
mod signals;
mod sweep;

use std::process::ExitCode;

use clap::{CommandFactory, Parser};

use crate::cli::{Cli, Command, SweepAction, Verbosity};

/// The exit code for bad input of any kind.
const EXIT_BAD_INPUT: u8 = 2;

fn main() -> ExitCode {
    let args = match Cli::try_parse() {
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
            crate::bench_model::worker(&model, steps, repeats, usize::from(threads), simd)
        }
        Command::Bench(args) => crate::bench::bench(&args, verbosity),
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "swarm", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
    }
}
