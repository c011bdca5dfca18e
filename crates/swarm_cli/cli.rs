//! Argument definitions and dispatch.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, CommandFactory, Parser, Subcommand};

/// A headless simulator for swarms of Braitenberg vehicles.
#[derive(Debug, Parser)]
#[command(name = "swarm", version, about, propagate_version = true)]
pub struct Cli {
    /// Print nothing but errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Print more about what is being done.
    #[arg(short, long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario and write its trajectory, manifest and copy of the scenario.
    Run(RunArgs),
    /// Check a scenario and say what is wrong with it.
    Validate {
        /// The scenario file.
        scenario: PathBuf,
        /// Override a field, as `PATH=VALUE` (repeatable).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Print a shell completion script.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// Arguments of `swarm run`.
#[derive(Debug, Args, Clone)]
pub struct RunArgs {
    /// The scenario file (RON).
    pub scenario: PathBuf,
    /// The output directory [default: out/<scenario file stem>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the number of updates.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Override the seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a field, as `PATH=VALUE`, e.g. `vehicles[0].pose.x=0.7` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Record the trajectory every K steps (step 0 and the last step always).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub record_every: u64,
    /// Replace the results of an earlier run in the output directory.
    #[arg(long)]
    pub force: bool,
    /// The most vehicles a scenario may hold.
    #[arg(long, default_value_t = swarm_scenario::DEFAULT_MAX_VEHICLES)]
    pub max_vehicles: u64,
}

/// Verbosity for messages on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// A progress bar on terminals and a summary line.
    Normal,
    /// Also what is being done.
    Verbose,
}

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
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
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "swarm", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
    }
}
