//! `swarm plot`: the seed's Figure 1 kind of picture for a finished run.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use glam::DVec2;
use swarm_core::AgentBody;
use swarm_render::{PlotInput, encode_png, plot_run};

use swarm_study::{RunDir, read_trajectory, write_atomic};

use crate::cli::Verbosity;
use crate::load::load_scenario;

/// Reads a run's trajectory, CSV or NPY, into per-agent paths.
fn read_paths(run_dir: &RunDir, n_agents: usize) -> Result<Vec<Vec<(u64, DVec2)>>> {
    let mut paths = vec![Vec::new(); n_agents];
    read_trajectory(run_dir, n_agents, |r| {
        paths[r.id].push((r.step, r.position))
    })?;
    Ok(paths)
}

/// `swarm plot`.
pub fn plot(
    run_dir: &Path,
    output: Option<&Path>,
    size: (u32, u32),
    force: bool,
    verbosity: Verbosity,
) -> Result<ExitCode> {
    let run = RunDir::new(run_dir);
    let scenario_path = run.scenario_path();
    if !run_dir.is_dir() {
        bail!("{} is not a directory", run_dir.display());
    }
    if !scenario_path.is_file() || run.trajectory_file().is_none() {
        bail!(
            "{} is not a run directory: it needs scenario.ron and trajectory.csv or trajectory.npy, as `swarm run` writes them",
            run_dir.display()
        );
    }
    if let Some(out) = output {
        let protected = crate::run::run_files(run_dir, &scenario_path);
        crate::guard::check_file_output("-o", out, force, &protected)?;
    }
    let (_, scenario) = load_scenario(&scenario_path, &[], swarm_scenario::DEFAULT_MAX_VEHICLES)?;
    let n_kinds = scenario.config.kinds.0.len();
    let mut kind_names: Vec<String> = scenario
        .config
        .kinds
        .0
        .iter()
        .map(|k| k.name.clone())
        .collect();
    kind_names.push("gradient".to_string());
    let paths = read_paths(&run, scenario.n_agents as usize)?;
    let paths: Vec<(usize, Vec<(u64, DVec2)>)> = scenario
        .agent_bodies()
        .zip(paths)
        .map(|(body, path)| {
            let kind = match body {
                AgentBody::Vehicle(k) => usize::from(k.0),
                AgentBody::Gradient(_) => n_kinds,
            };
            (kind, path)
        })
        .collect();
    // The scenario's name as run.json recorded it, or the directory's.
    let name = run
        .manifest()
        .ok()
        .map(|m| m.scenario_file)
        .and_then(|f| {
            Path::new(&f)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .or_else(|| {
            run_dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_default();
    let plural = if paths.len() == 1 { "" } else { "s" };
    let title = format!(
        "{name}: {} agent{plural}, {} steps",
        paths.len(),
        scenario.steps()
    );
    let input = PlotInput {
        bounds: scenario.config.bounds,
        sources: &scenario.config.sources.0,
        obstacles: &scenario.config.bodies.obstacles,
        paths: &paths,
        kind_names: &kind_names,
        title: &title,
    };
    let canvas = plot_run(&input, size.0, size.1)?;
    let png = encode_png(&canvas).context("cannot encode the plot")?;
    let out = output.map_or_else(|| run_dir.join(RunDir::PLOT), Path::to_path_buf);
    write_atomic(&out, &png)?;
    if verbosity != Verbosity::Quiet {
        eprintln!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
