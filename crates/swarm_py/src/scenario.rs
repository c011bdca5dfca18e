//! `swarm.Scenario`: a validated scenario, from a file or from text.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use swarm_core::{AgentBody, Precision};
use swarm_scenario::Override;

use crate::{bad, message};

/// A scenario, parsed and checked as `swarm run` checks it: every field, the vehicle limit
/// and the memory this process may still allocate.
#[pyclass(module = "swarm._swarm", frozen)]
pub struct Scenario {
    pub(crate) inner: swarm_scenario::Scenario,
    /// The file it came from, or the name given to text.
    pub(crate) name: String,
}

/// Parses `--set`-style overrides.
fn overrides(set: &[String]) -> PyResult<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse(s).map_err(|e| bad(message(&e))))
        .collect()
}

impl Scenario {
    /// The most sensors any kind has: the width of readings and observations.
    pub(crate) fn n_sensors(&self) -> usize {
        self.inner
            .config
            .kinds
            .0
            .iter()
            .map(|k| k.sensors.len())
            .max()
            .unwrap_or(0)
    }
}

#[pymethods]
impl Scenario {
    /// Loads the scenario file `path`, with `set` overrides (`"path=value"` strings), as
    /// `swarm run PATH --set …` does. Raises `SwarmError` with the command's message.
    #[staticmethod]
    #[pyo3(signature = (path, set = Vec::new()))]
    fn load(py: Python<'_>, path: PathBuf, set: Vec<String>) -> PyResult<Self> {
        let overrides = overrides(&set)?;
        let limits = swarm::run_limits(swarm_scenario::DEFAULT_MAX_VEHICLES);
        let (_, inner) = py
            .detach(|| swarm_scenario::load(&path, &overrides, limits))
            .map_err(|e| bad(message(&e)))?;
        Ok(Scenario {
            inner,
            name: path.display().to_string(),
        })
    }

    /// Parses scenario `text` (RON), with `set` overrides; errors name the text `name`.
    #[staticmethod]
    #[pyo3(signature = (text, set = Vec::new(), name = "<string>".to_string()))]
    fn from_str(text: &str, set: Vec<String>, name: String) -> PyResult<Self> {
        let overrides = overrides(&set)?;
        let path = Path::new(&name);
        let limits = swarm::run_limits(swarm_scenario::DEFAULT_MAX_VEHICLES);
        let check = || -> Result<swarm_scenario::Scenario, swarm_scenario::ScenarioError> {
            if text.len() as u64 > swarm_scenario::MAX_SCENARIO_BYTES {
                return Err(swarm_scenario::ScenarioError::TooLarge {
                    path: path.to_path_buf(),
                    size: text.len() as u64,
                    limit: swarm_scenario::MAX_SCENARIO_BYTES,
                });
            }
            swarm_scenario::load_text(path, text.as_bytes(), &overrides, limits)
        };
        let inner = check().map_err(|e| bad(message(&e)))?;
        Ok(Scenario { inner, name })
    }

    /// The same scenario under another seed, as `--set seed=…` gives; an error when, with
    /// obstacles, a group vehicle finds no spot clear of them under that seed.
    fn with_seed(&self, seed: u64) -> PyResult<Scenario> {
        let inner = (self.inner)
            .with_seed(std::path::Path::new(&self.name), seed)
            .map_err(|e| bad(message(&e)))?;
        Ok(Scenario {
            inner,
            name: self.name.clone(),
        })
    }

    /// The scenario as RON text, overrides applied: running it reproduces this scenario.
    fn to_ron(&self) -> String {
        swarm_scenario::to_ron(&self.inner.raw)
    }

    /// The file it came from, or the name given to its text.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The number of agents.
    #[getter]
    fn n_agents(&self) -> u64 {
        self.inner.n_agents
    }

    /// The number of updates a run takes.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }

    /// The seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }

    /// `"f64"` or `"f32"`.
    #[getter]
    fn precision(&self) -> &'static str {
        match self.inner.config.precision {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }

    /// The most sensors any kind has: the width of readings and observations.
    #[getter(n_sensors)]
    fn py_n_sensors(&self) -> usize {
        self.n_sensors()
    }

    /// The names of the kind table's entries, indexed by `state()["kind"]`.
    #[getter]
    fn kinds(&self) -> Vec<String> {
        self.inner
            .config
            .kinds
            .0
            .iter()
            .map(|k| k.name.clone())
            .collect()
    }

    /// Whether any vehicle takes its drives from `set_drive` (`controller: External`).
    #[getter]
    fn external(&self) -> bool {
        self.inner.agent_bodies().any(|body| match body {
            AgentBody::Vehicle(k) => {
                self.inner.config.kinds.0[usize::from(k.0)].controller
                    == swarm_core::Controller::External
            }
            AgentBody::Gradient(_) => false,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}: {} agents, {} steps, seed {}, {})",
            self.name,
            self.inner.n_agents,
            self.inner.steps(),
            self.inner.seed(),
            self.precision()
        )
    }
}
