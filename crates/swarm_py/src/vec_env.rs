//! `swarm.VecEnv`'s engine: many independent copies of a scenario, stepped in parallel in
//! one call.

use std::collections::BTreeMap;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use swarm_core::{AgentBody, AgentId, N_MOTORS, Parallelism, Pose};

use crate::scenario::Scenario;
use crate::{bad, message};

/// The reward terms, per vehicle per step.
const TERMS: [(&str, &str); 3] = [
    (
        "source_distance",
        "the distance to the nearest shining source after the step",
    ),
    (
        "approach",
        "how much nearer the nearest shining source the step brought it",
    ),
    ("speed", "the distance it moved in the step"),
];

/// Weights of the reward terms, in the order of [`TERMS`].
#[derive(Clone, Copy, Debug, Default)]
struct Weights([f64; 3]);

impl Weights {
    fn parse(weights: Option<BTreeMap<String, f64>>) -> PyResult<Self> {
        let Some(weights) = weights else {
            return Ok(Weights([-1.0, 0.0, 0.0]));
        };
        let mut w = [0.0; 3];
        for (name, value) in weights {
            if !value.is_finite() {
                return Err(bad(format!(
                    "reward weight {name:?} is {value}, not finite"
                )));
            }
            match TERMS.iter().position(|(t, _)| *t == name) {
                Some(i) => w[i] = value,
                None if name == "contacts" => {
                    return Err(bad(
                        "reward term \"contacts\" is not built in: the engine counts contacts per step, not per vehicle; a callable reward can score the poses in state()",
                    ));
                }
                None => {
                    let known: Vec<String> = TERMS
                        .iter()
                        .map(|(t, what)| format!("{t} ({what})"))
                        .collect();
                    return Err(bad(format!(
                        "unknown reward term {name:?}; the terms are {}",
                        known.join(", ")
                    )));
                }
            }
        }
        Ok(Weights(w))
    }

    fn needs_poses(&self) -> bool {
        self.0.iter().any(|&w| w != 0.0)
    }
}

/// The seed of episode `episode` (from 0) of copy `env` under `seed`: the sweep's derivation,
/// twice, so every episode of every copy draws its own placement.
fn episode_seed(seed: u64, env: u64, episode: u64) -> u64 {
    swarm_scenario::derive_seed(swarm_scenario::derive_seed(seed, env), episode)
}

/// How the copies are held.
enum Backend {
    /// Every copy's vehicles in one simulation, copy `e`'s with ids `e·N` to `e·N + N − 1`,
    /// so that one tick steps all of them on every core. Chosen when copies cannot affect
    /// each other and nothing depends on the clock: no vehicle carries a source or has a
    /// proximity sensor (so none senses another), contacts are off (so none touches
    /// another), no source moves or switches, and no kind delays its readings.
    /// Sensor and motor noise is then drawn by each vehicle's id in the batch.
    Batched(Box<swarm_core::Simulation>),
    /// One simulation per copy, stepped side by side; each episode is a fresh simulation
    /// of the scenario under its episode's seed, noise and all.
    PerCopy(Vec<swarm_core::Simulation>),
}

/// Whether the copies of `scenario` can share one simulation (see [`Backend::Batched`]):
/// no vehicle senses or touches another (carried sources, proximity sensors, which read other
/// bodies, and contacts would let copies in one world meet), and nothing depends on the
/// clock (delays, moving or switching sources), since copies reset at different steps.
fn batchable(scenario: &swarm_scenario::Scenario) -> bool {
    let config = &scenario.config;
    config.bodies.contacts.is_none()
        && !config.kinds.any_proximity()
        && config
            .kinds
            .0
            .iter()
            .all(|k| k.carries.is_none() && k.delay == 0)
        && config
            .sources
            .0
            .iter()
            .all(|s| s.motion == swarm_core::Motion::Static && s.active.is_none())
}

/// Many independent copies of one scenario, stepped together.
///
/// Copy `e`'s `k`-th episode places its vehicles as the scenario does under seed
/// `derive_seed(derive_seed(seed, e), k)` (the sweep's derivation of run seeds), so copies
/// differ in placement and each is reproducible. An episode is truncated after `max_steps`
/// steps and terminated when every vehicle is within `goal_radius` of a shining source; the
/// `step` after either resets that copy (gymnasium's next-step autoreset): its actions are
/// not used, and it returns the copy's first observation with zero reward.
#[pyclass(module = "swarm._swarm")]
pub struct VecEnv {
    scenario: swarm_scenario::Scenario,
    /// The scenario's name, for errors.
    name: String,
    seed: u64,
    num_envs: usize,
    backend: Backend,
    pool: rayon::ThreadPool,
    n_agents: usize,
    n_sensors: usize,
    max_steps: u64,
    goal_radius: Option<f64>,
    weights: Weights,
    /// Whether the copies share one simulation ([`Backend::Batched`]).
    batched: bool,
    /// Episodes begun per copy, the current one included.
    episode: Vec<u64>,
    /// Steps of each copy's current episode.
    steps: Vec<u64>,
    /// Each copy's episode ended at the last step: the next step resets it.
    done: Vec<bool>,
    /// Every vehicle's pose after the last step, copy by copy.
    last: Vec<Pose>,
    /// Every vehicle's distance to the nearest shining source after the last step.
    last_dist: Vec<f64>,
}

impl VecEnv {
    /// The scenario of copy `env`'s episode `episode`; an error when its seed leaves a
    /// vehicle no spot clear of the obstacles.
    fn copy_scenario(&self, env: u64, episode: u64) -> Result<swarm_scenario::Scenario, String> {
        let seed = episode_seed(self.seed, env, episode);
        (self.scenario)
            .with_seed(std::path::Path::new(&self.name), seed)
            .map_err(|e| format!("environment {env}, episode {episode}: {}", message(&e)))
    }

    /// A fresh simulation of one copy's episode.
    fn build_copy(&self, env: u64, episode: u64) -> Result<swarm_core::Simulation, String> {
        let scenario = self.copy_scenario(env, episode)?;
        let mut sim =
            swarm_core::Simulation::new(scenario.config.clone(), scenario.initial_state());
        sim.set_parallelism(Parallelism::Serial);
        Ok(sim)
    }

    /// The first poses of copy `env`'s episode `episode`, with the copy's ids in the batch.
    fn batch_poses(&self, env: u64, episode: u64) -> Result<Vec<(AgentId, Pose)>, String> {
        let first = env as u32 * self.n_agents as u32;
        let scenario = self.copy_scenario(env, episode)?;
        Ok((scenario.initial_state().agents.iter())
            .map(|a| (AgentId(first + a.id.0), a.pose))
            .collect())
    }

    /// Starts every copy's next episode, or with `restart` its episode 0 under `seed`.
    fn reset_all(&mut self, py: Python<'_>, seed: u64, restart: bool) -> Result<(), String> {
        let e = self.num_envs;
        if restart || self.episode.len() != e {
            self.seed = seed;
            self.episode = vec![0; e];
        }
        self.steps = vec![0; e];
        self.done = vec![false; e];
        let this = &*self;
        let episode = &this.episode;
        let backend = py.detach(|| {
            if this.batched {
                let poses: Vec<Vec<(AgentId, Pose)>> = this.pool.install(|| {
                    (0..e as u64)
                        .into_par_iter()
                        .map(|env| this.batch_poses(env, episode[env as usize]))
                        .collect::<Result<_, String>>()
                })?;
                let bodies: Vec<AgentBody> = this.scenario.agent_bodies().collect();
                let agents = poses
                    .into_iter()
                    .flatten()
                    .zip(bodies.iter().cycle())
                    .map(|((id, pose), &body)| swarm_core::AgentState { id, body, pose })
                    .collect();
                let state = swarm_core::SimState {
                    step: 0,
                    next_id: (e * this.n_agents) as u32,
                    agents,
                    delays: Vec::new(),
                };
                // The batch draws its noise under the environment's seed; the copies'
                // placements were drawn above under their episodes' seeds.
                let mut config = this.scenario.config.clone();
                config.noise.seed = this.seed;
                let mut sim =
                    swarm_core::Simulation::try_new(config, state).map_err(|e| message(&e))?;
                sim.set_parallelism(Parallelism::Parallel);
                Ok::<_, String>(Backend::Batched(Box::new(sim)))
            } else {
                Ok(Backend::PerCopy(this.pool.install(|| {
                    (0..e as u64)
                        .into_par_iter()
                        .map(|env| this.build_copy(env, episode[env as usize]))
                        .collect::<Result<_, String>>()
                })?))
            }
        })?;
        self.backend = backend;
        for k in &mut self.episode {
            *k += 1;
        }
        self.last = self.poses();
        let mut dist = vec![0.0; self.last.len()];
        for (env, d) in dist.chunks_mut(self.n_agents.max(1)).enumerate() {
            let rows = env * self.n_agents..(env + 1) * self.n_agents;
            self.distances(&self.last[rows], 0, d);
        }
        self.last_dist = dist;
        Ok(())
    }

    /// Every vehicle's pose now, copy by copy.
    fn poses(&mut self) -> Vec<Pose> {
        match &mut self.backend {
            Backend::Batched(sim) => sim.poses(),
            Backend::PerCopy(sims) => sims.iter_mut().flat_map(|s| s.poses()).collect(),
        }
    }

    /// Every vehicle's readings now, copy by copy, as float32 observations.
    fn observations(&mut self, py: Python<'_>) -> Vec<f32> {
        let (n, s) = (self.n_agents, self.n_sensors);
        let mut obs = vec![0f32; self.num_envs * n * s];
        let write = |rows: &[[f64; swarm_core::MAX_SENSORS]], out: &mut [f32]| {
            for (o, r) in out.chunks_mut(s.max(1)).zip(rows) {
                for (o, v) in o.iter_mut().zip(r) {
                    *o = *v as f32;
                }
            }
        };
        let pool = &self.pool;
        let backend = &mut self.backend;
        py.detach(|| match backend {
            Backend::Batched(sim) => write(&sim.readings(), &mut obs),
            Backend::PerCopy(sims) => pool.install(|| {
                sims.par_iter_mut()
                    .zip(obs.par_chunks_mut((n * s).max(1)))
                    .for_each(|(sim, out)| write(&sim.readings(), out))
            }),
        });
        obs
    }

    /// Each vehicle's distance to the nearest shining source at `poses`, copy `env`'s
    /// episode being at step `step`.
    fn distances(&self, poses: &[Pose], step: u64, out: &mut [f64]) {
        let config = &self.scenario.config;
        for (d, p) in out.iter_mut().zip(poses) {
            *d = swarm_core::nearest_source_distance(
                &config.sources.0,
                &config.bounds,
                step,
                p.position,
            );
        }
    }

    /// Scores one step of every copy: fills `reward` and `terminated`, and keeps the poses
    /// and distances for the next step.
    fn score(
        &mut self,
        after: Vec<Pose>,
        resetting: &[bool],
        reward: &mut [f32],
        terminated: &mut [bool],
    ) {
        if !self.weights.needs_poses() && self.goal_radius.is_none() {
            self.last = after;
            return;
        }
        let n = self.n_agents.max(1);
        let mut dist = std::mem::take(&mut self.last_dist);
        let this = &*self;
        this.pool.install(|| {
            reward
                .par_chunks_mut(n)
                .zip(dist.par_chunks_mut(n))
                .zip(this.last.par_chunks(n).zip(after.par_chunks(n)))
                .zip(terminated.par_iter_mut())
                .enumerate()
                .for_each(|(env, (((reward, dist), (before, after)), terminated))| {
                    let d0 = dist.to_vec();
                    this.distances(after, this.steps[env], dist);
                    if resetting[env] {
                        return;
                    }
                    let bounds = &this.scenario.config.bounds;
                    let mut all_near = this.goal_radius.is_some();
                    for (((r, p0), p1), (d0, d1)) in reward
                        .iter_mut()
                        .zip(before)
                        .zip(after)
                        .zip(d0.iter().zip(dist.iter()))
                    {
                        let moved = bounds.offset(p0.position, p1.position).length();
                        *r = [*d1, d0 - d1, moved]
                            .iter()
                            .zip(this.weights.0)
                            .map(|(t, w)| t * w)
                            .sum::<f64>() as f32;
                        if let Some(goal) = this.goal_radius {
                            all_near &= *d1 <= goal;
                        }
                    }
                    *terminated = all_near;
                })
        });
        self.last = after;
        self.last_dist = dist;
    }
}

/// What a step hands back: observations, rewards, terminated, truncated.
type StepOut<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

#[pymethods]
impl VecEnv {
    /// `num_envs` copies of `scenario`. `reward` weighs the built-in terms by name
    /// (`source_distance`, `approach`, `speed`; `{"source_distance": -1}` by default);
    /// `max_steps` is the episode length (the scenario's `steps` by default); `threads` is
    /// how many threads step the copies (all cores by default).
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed = 0, threads = None, reward = None, max_steps = None, goal_radius = None, batched = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Scenario,
        num_envs: usize,
        seed: u64,
        threads: Option<usize>,
        reward: Option<BTreeMap<String, f64>>,
        max_steps: Option<u64>,
        goal_radius: Option<f64>,
        batched: Option<bool>,
    ) -> PyResult<Self> {
        const MAX_ENVS: usize = 1 << 20;
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(bad(format!(
                "num_envs must be from 1 to {MAX_ENVS}; got {num_envs}"
            )));
        }
        let n_agents = scenario.inner.n_agents as usize;
        let total = (num_envs as u64).saturating_mul(n_agents as u64);
        if total > swarm_scenario::DEFAULT_MAX_VEHICLES || total > u64::from(u32::MAX) {
            return Err(bad(format!(
                "{num_envs} copies of {n_agents} agents make {total} agents, more than the {} allowed",
                swarm_scenario::DEFAULT_MAX_VEHICLES
            )));
        }
        let bytes = total.saturating_mul(swarm_scenario::ESTIMATED_BYTES_PER_VEHICLE);
        if let Some(free) = swarm::run_limits(swarm_scenario::DEFAULT_MAX_VEHICLES).available_memory
            && bytes > free
        {
            return Err(bad(format!(
                "{num_envs} copies of {n_agents} agents need about {}, more than the {} this process may still allocate",
                swarm_scenario::human_bytes(bytes),
                swarm_scenario::human_bytes(free)
            )));
        }
        let max_steps = max_steps.unwrap_or(scenario.inner.steps());
        if max_steps == 0 {
            return Err(bad("max_steps must be at least 1"));
        }
        if let Some(g) = goal_radius
            && !(g.is_finite() && g >= 0.0)
        {
            return Err(bad(format!(
                "goal_radius must be finite and not negative; got {g}"
            )));
        }
        let batched = match batched {
            None => batchable(&scenario.inner),
            Some(true) if !batchable(&scenario.inner) => {
                return Err(bad(
                    "batched=True needs copies that cannot affect each other and a world that does not depend on the clock: no carried sources, no proximity sensors, no contacts, no moving or switching sources, no delays",
                ));
            }
            Some(b) => b,
        };
        let threads = crate::simulation::compute_pool(threads)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("swarm-env-{i}"))
            .build()
            .map_err(|e| bad(e.to_string()))?;
        let mut env = VecEnv {
            scenario: scenario.inner.clone(),
            name: scenario.name.clone(),
            seed,
            num_envs,
            backend: Backend::PerCopy(Vec::new()),
            pool,
            n_agents,
            n_sensors: scenario.n_sensors(),
            max_steps,
            goal_radius,
            weights: Weights::parse(reward)?,
            batched,
            episode: Vec::new(),
            steps: Vec::new(),
            done: Vec::new(),
            last: Vec::new(),
            last_dist: Vec::new(),
        };
        env.reset_all(py, seed, true).map_err(bad)?;
        Ok(env)
    }

    /// Starts every copy's next episode, or, given `seed`, starts again from episode 0
    /// under that seed (as construction does); returns the observations, float32
    /// (num_envs, n_agents, n_sensors).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        self.reset_all(py, seed.unwrap_or(self.seed), seed.is_some())
            .map_err(bad)?;
        let obs = self.observations(py);
        let (e, n, s) = (self.num_envs, self.n_agents, self.n_sensors);
        Ok(PyArray1::from_vec(py, obs).reshape([e, n, s])?.into_any())
    }

    /// Steps every copy once with `actions`, float64 (num_envs, n_agents, 2): the (left,
    /// right) drive of each vehicle under `controller: External` (other rows are not used).
    /// Returns observations, rewards float32 (num_envs, n_agents), and terminated and
    /// truncated, bool (num_envs,).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<StepOut<'py>> {
        let (e, n, s) = (self.num_envs, self.n_agents, self.n_sensors);
        if actions.shape() != [e, n, N_MOTORS] {
            return Err(bad(format!(
                "actions must have shape ({e}, {n}, {N_MOTORS}); got {:?}",
                actions.shape()
            )));
        }
        let actions = actions
            .as_slice()
            .map_err(|_| bad("actions must be C-contiguous"))?;
        if let Some(k) = actions.iter().position(|a| !a.is_finite()) {
            let (env, rest) = (k / (n * N_MOTORS), k % (n * N_MOTORS));
            return Err(bad(format!(
                "actions[{env}, {}, {}] is {}, not finite",
                rest / N_MOTORS,
                rest % N_MOTORS,
                actions[k]
            )));
        }
        let drives: Vec<[f64; N_MOTORS]> = actions
            .chunks_exact(N_MOTORS)
            .map(|a| [a[0], a[1]])
            .collect();
        let resetting = self.done.clone();
        // The starts of the copies being reset first, so that a seed that cannot be placed
        // fails the step before anything moved; then the step, the others stepping and those
        // put at their next episode's start. The backend is taken out meanwhile, so that the
        // starts are built by the same `&self` methods as at construction.
        let mut backend = std::mem::replace(&mut self.backend, Backend::PerCopy(Vec::new()));
        let this = &*self;
        let stepped = py.detach(|| match &mut backend {
            Backend::Batched(sim) => {
                let restarts: Vec<(AgentId, Pose)> = this
                    .pool
                    .install(|| {
                        (0..e)
                            .into_par_iter()
                            .filter(|&env| resetting[env])
                            .map(|env| this.batch_poses(env as u64, this.episode[env]))
                            .collect::<Result<Vec<_>, String>>()
                    })?
                    .concat();
                sim.set_drives(&drives).map_err(|e| e.to_string())?;
                sim.tick();
                if !restarts.is_empty() {
                    sim.set_poses(&restarts);
                }
                Ok::<(), String>(())
            }
            Backend::PerCopy(sims) => this.pool.install(|| {
                let mut fresh: Vec<Option<swarm_core::Simulation>> = (0..e)
                    .into_par_iter()
                    .map(|env| {
                        resetting[env]
                            .then(|| this.build_copy(env as u64, this.episode[env]))
                            .transpose()
                    })
                    .collect::<Result<_, String>>()?;
                sims.par_iter_mut()
                    .zip(fresh.par_iter_mut())
                    .zip(drives.par_chunks(this.n_agents.max(1)))
                    .enumerate()
                    .try_for_each(|(env, ((sim, fresh), drives))| {
                        if let Some(start) = fresh.take() {
                            *sim = start;
                            return Ok(());
                        }
                        sim.set_drives(drives)
                            .map_err(|err| format!("environment {env}: {err}"))?;
                        sim.tick();
                        Ok(())
                    })
            }),
        });
        self.backend = backend;
        stepped.map_err(bad)?;
        let obs = self.observations(py);
        let after = self.poses();
        for ((episode, steps), &reset) in
            self.episode.iter_mut().zip(&mut self.steps).zip(&resetting)
        {
            if reset {
                *episode += 1;
                *steps = 0;
            } else {
                *steps += 1;
            }
        }
        let mut reward = vec![0f32; e * n];
        let mut terminated = vec![false; e];
        self.score(after, &resetting, &mut reward, &mut terminated);
        let truncated: Vec<bool> = (0..e)
            .map(|env| !resetting[env] && !terminated[env] && self.steps[env] >= self.max_steps)
            .collect();
        self.done = terminated
            .iter()
            .zip(&truncated)
            .map(|(a, b)| *a || *b)
            .collect();
        Ok((
            PyArray1::from_vec(py, obs).reshape([e, n, s])?.into_any(),
            PyArray1::from_vec(py, reward).reshape([e, n])?.into_any(),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
        ))
    }

    /// Every copy's vehicles now, as a dict of float64 arrays `x`, `y`, `theta` of shape
    /// (num_envs, n_agents), and `step` (num_envs,), the steps of each copy's episode.
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (e, n) = (self.num_envs, self.n_agents);
        let poses = &self.last;
        let column = |f: fn(&Pose) -> f64| PyArray1::from_iter(py, poses.iter().map(f));
        let dict = PyDict::new(py);
        dict.set_item("x", column(|p| p.position.x).reshape([e, n])?)?;
        dict.set_item("y", column(|p| p.position.y).reshape([e, n])?)?;
        dict.set_item("theta", column(|p| p.heading).reshape([e, n])?)?;
        dict.set_item("step", PyArray1::from_slice(py, &self.steps))?;
        Ok(dict)
    }

    /// Whether the copies share one simulation (`"batched"`) or have one each
    /// (`"per_copy"`); see the package's documentation.
    #[getter]
    fn backend(&self) -> &'static str {
        match self.backend {
            Backend::Batched(_) => "batched",
            Backend::PerCopy(_) => "per_copy",
        }
    }

    /// The number of copies.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Agents per copy.
    #[getter]
    fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// The observation width: the most sensors any kind has.
    #[getter]
    fn n_sensors(&self) -> usize {
        self.n_sensors
    }

    /// Steps per episode before truncation.
    #[getter]
    fn max_steps(&self) -> u64 {
        self.max_steps
    }

    /// The seed copy `env`'s episode `episode` (from 0) places its vehicles with, under the
    /// environment's `seed`.
    #[staticmethod]
    fn episode_seed(seed: u64, env: u64, episode: u64) -> u64 {
        episode_seed(seed, env, episode)
    }

    /// The names and meanings of the built-in reward terms.
    #[staticmethod]
    fn reward_terms() -> Vec<(&'static str, &'static str)> {
        TERMS.to_vec()
    }
}
