//! The `swarm` command line: run, validate and inspect Braitenberg swarm scenarios.

#![forbid(unsafe_code)]

mod bench;
mod bench_model;
mod checkpoint;
mod cli;
mod frames;
mod guard;
mod output;
mod plot;
mod run;
mod signals;
mod sweep;

use std::process::ExitCode;

use clap::Parser;

/// The exit code for bad input of any kind.
const EXIT_BAD_INPUT: u8 = 2;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) => {
            // clap prints help and version to stdout with success, usage errors with code 2.
            let _ = err.print();
            return ExitCode::from(err.exit_code().clamp(0, 255) as u8);
        }
    };
    match cli::dispatch(args) {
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
