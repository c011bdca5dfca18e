//! The `swarm` command line: run, validate and inspect Braitenberg swarm scenarios.

#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    swarm::main_with_args(std::env::args_os())
}
