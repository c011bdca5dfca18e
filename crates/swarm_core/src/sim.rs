//! The simulation: a world of agents, its schedules, and its state as plain data.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::IntoScheduleConfigs;
use bevy_ecs::system::ScheduleSystem;
use serde::{Deserialize, Serialize};

use crate::bodies::{
    BodyModel, BodyScratch, ContactCounts, IndexWanted, NeighbourIndex, Obstacle, ObstacleId,
    Overlaps,
};
use crate::bounds::WorldBounds;
use crate::components::{
    ActiveWindow, AgentBody, AgentId, GradientFollower, Heading, HeadingTrig, KindIndex,
    MAX_SENSORS, N_MOTORS, NextAgentId, Pose, Position, SensorReadings, SourceField, SourceId,
    WheelSpeeds,
};
use crate::config::BodySettings;
use crate::config::{
    Controller, NoiseSettings, Precision, SimClock, SimConfig, Sources, VehicleKindError,
    VehicleKinds,
};
use crate::delay::{DelayLines, DelayState, any_delay};
use crate::extract::Extracted;
use crate::field::{Modality, Motion, Source};
use crate::lanes::{Real, SimdChoice, SimdPath};
use crate::model::{ActiveField, Model, SourceScratch};
use crate::mutual::MutualField;
use crate::obstacles::{ObstacleError, ObstacleShape};
use crate::parallel::Parallelism;
use crate::phases::{KeepSignals, PhaseMode};
use crate::schedule::{
    Core, SimSystems, extract_schedule, sense_schedule, set_schedule, tick_schedule,
    with_sensor_count,
};

/// One agent's dynamic state, as plain data.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Its identifier.
    pub id: AgentId,
    /// What the agent is.
    pub body: AgentBody,
    /// Where it is (exactly, in f64, whatever the working precision).
    pub pose: Pose,
}

/// The whole dynamic state of a simulation's own model as plain data: enough, with its
/// [`SimConfig`], to continue the run bit for bit. Readings and wheel speeds are not in it:
/// they are recomputed from the poses at the start of every tick, except the past readings of
/// delayed kinds, which are (`delays`). Components that systems of your own add are not in
/// it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Updates completed.
    pub step: u64,
    /// The id the next spawned agent gets: ids are never reused.
    pub next_id: u32,
    /// Every living agent, in id order.
    pub agents: Vec<AgentState>,
    /// The past readings of every vehicle of a kind with a `delay`, in id order; empty when
    /// no kind delays.
    #[serde(default)]
    pub delays: Vec<DelayState>,
}

impl SimState {
    /// The state at step `step` of `agents`, numbered 0, 1, … in order.
    pub fn numbered(step: u64, agents: impl IntoIterator<Item = (AgentBody, Pose)>) -> Self {
        let agents: Vec<AgentState> = agents
            .into_iter()
            .enumerate()
            .map(|(i, (body, pose))| AgentState {
                id: AgentId(i as u32),
                body,
                pose,
            })
            .collect();
        SimState {
            step,
            next_id: agents.len() as u32,
            agents,
            delays: Vec::new(),
        }
    }
}

/// Why a simulation could not be built, or an agent not spawned.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SimBuildError {
    /// A kind fails [`crate::VehicleParams::check`].
    Kind {
        /// The kind's index.
        kind: usize,
        /// What is wrong with it.
        error: VehicleKindError,
    },
    /// An agent names a kind that does not exist.
    NoSuchKind {
        /// The agent.
        agent: u32,
        /// The kind it names.
        kind: u16,
        /// How many kinds there are.
        kinds: usize,
    },
    /// Agent ids are not increasing, or reach `next_id`.
    BadIds {
        /// The first agent out of order.
        agent: u32,
    },
    /// An obstacle fails [`ObstacleShape::check`].
    Obstacle {
        /// The obstacle's index.
        obstacle: usize,
        /// What is wrong with it.
        error: ObstacleError,
    },
}

impl std::fmt::Display for SimBuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimBuildError::Kind { kind, error } => write!(f, "kind {kind}: {error}"),
            SimBuildError::NoSuchKind { agent, kind, kinds } => {
                write!(
                    f,
                    "agent {agent} is of kind {kind} but there are {kinds} kinds"
                )
            }
            SimBuildError::BadIds { agent } => write!(
                f,
                "agent ids must increase and stay below next_id; agent {agent} does not"
            ),
            SimBuildError::Obstacle { obstacle, error } => {
                write!(f, "obstacle {obstacle}: {error}")
            }
        }
    }
}

impl std::error::Error for SimBuildError {}

/// The state as columns, from [`Simulation::columns`]: row `i` is the `i`-th living agent in
/// id order.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns<F> {
    /// Its id.
    pub id: Vec<u32>,
    /// Its kind's index in [`VehicleKinds`], or −1 for a point agent.
    pub kind: Vec<i32>,
    /// Its x coordinate.
    pub x: Vec<F>,
    /// Its y coordinate.
    pub y: Vec<F>,
    /// Its heading in radians (0 for a point agent).
    pub theta: Vec<F>,
}

/// Why [`Simulation::set_drives`] refused its drives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DriveError {
    /// There must be one row per living agent.
    Rows {
        /// The living agents.
        expected: usize,
        /// The rows given.
        got: usize,
    },
    /// A drive is NaN or infinite.
    NotFinite {
        /// Its row.
        row: usize,
    },
}

impl std::fmt::Display for DriveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DriveError::Rows { expected, got } => write!(
                f,
                "expected one drive per agent, {expected} rows of (left, right), got {got}"
            ),
            DriveError::NotFinite { row } => {
                write!(f, "the drive of row {row} is not finite")
            }
        }
    }
}

impl std::error::Error for DriveError {}

/// A running simulation: a bevy [`World`] in which every vehicle, point agent and source is an
/// entity, and the schedules that step and extract it.
///
/// ```
/// use swarm_core::prelude::*;
/// use glam::DVec2;
///
/// let mut kind = VehicleParams::seed_body("2b");
/// kind.connections = vec![
///     Connection { sensor: 1, motor: 0, weight: 1.0, response: Response::Linear },
///     Connection { sensor: 0, motor: 1, weight: 1.0, response: Response::Linear },
/// ];
/// let config = SimConfig {
///     bounds: WorldBounds { min: DVec2::ZERO, max: DVec2::splat(2.0), boundary: Boundary::SeedJump },
///     sources: Sources(vec![Source::light(DVec2::ONE, 1.0, FieldShape::Gaussian { sigma: 0.1 })]),
///     kinds: VehicleKinds(vec![kind]),
///     mutual: MutualSettings::default(),
///     noise: NoiseSettings::default(),
///     precision: Precision::F64,
///     bodies: Default::default(),
/// };
/// let start = Pose { position: DVec2::splat(0.5), heading: 0.0 };
/// let state = SimState::numbered(0, [(AgentBody::Vehicle(KindIndex(0)), start)]);
/// let mut sim = Simulation::new(config, state);
/// sim.run(10);
/// assert_eq!(sim.step(), 10);
/// assert!(sim.poses()[0].position.distance(start.position) > 0.0);
/// ```
pub struct Simulation {
    world: World,
    tick: Schedule,
    extract: Schedule,
    sense: Schedule,
    precision: Precision,
    /// The sensor counts of the kinds, for which phase systems exist.
    sensor_counts: Vec<usize>,
    /// The schedules of [`Simulation::run_set`], made when first asked for.
    set_schedules: Vec<(SimSystems, Schedule)>,
}

impl Simulation {
    /// Builds the world from a configuration and a state.
    ///
    /// # Panics
    ///
    /// If [`Simulation::try_new`] fails: a kind fails [`crate::VehicleParams::check`], an agent
    /// names a kind that does not exist, or the ids are not increasing below `next_id`.
    /// Scenario validation refuses all of these.
    pub fn new(config: SimConfig, state: SimState) -> Self {
        Simulation::try_new(config, state).unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Simulation::new`], or why the configuration and state cannot make one.
    pub fn try_new(config: SimConfig, state: SimState) -> Result<Self, SimBuildError> {
        let agents = &state.agents;
        for (i, a) in agents.iter().enumerate() {
            let previous = i.checked_sub(1).map(|p| agents[p].id);
            if previous.is_some_and(|p| p >= a.id) || a.id.0 >= state.next_id {
                return Err(SimBuildError::BadIds { agent: a.id.0 });
            }
        }
        let mut sim = Simulation::build(config, state.step, state.next_id, agents.len(), &|i| {
            agents[i]
        })?;
        crate::with_precision!(sim.precision, F => {
            sim.world
                .insert_resource(DelayLines::<F>::from_states(&state.delays, state.step));
        });
        Ok(sim)
    }

    /// [`Simulation::new`] for the `n_agents` agents `agent(0)`, `agent(1)`, …, numbered 0,
    /// 1, …, at step 0, without holding them all in a `Vec` first: they are built straight
    /// into the ECS tables, kind by kind. `agent` is called once per id for the count and once
    /// more per id for each kind present, and must give the same agent every time.
    ///
    /// # Panics
    ///
    /// As [`Simulation::new`].
    pub fn from_fn(
        config: SimConfig,
        n_agents: usize,
        agent: impl Fn(usize) -> (AgentBody, Pose),
    ) -> Self {
        let agent = |i: usize| {
            let (body, pose) = agent(i);
            AgentState {
                id: AgentId(i as u32),
                body,
                pose,
            }
        };
        Simulation::build(config, 0, n_agents as u32, n_agents, &agent)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Not generic over `agent`: a generic builder would be compiled again, with every
    /// system and kernel it schedules, in each crate that calls [`Simulation::from_fn`]
    /// (optimized builds share no generic code between crates).
    fn build(
        config: SimConfig,
        step: u64,
        next_id: u32,
        n_agents: usize,
        agent: &dyn Fn(usize) -> AgentState,
    ) -> Result<Self, SimBuildError> {
        let kinds = &config.kinds.0;
        for (k, kind) in kinds.iter().enumerate() {
            kind.check()
                .map_err(|error| SimBuildError::Kind { kind: k, error })?;
        }
        // Vehicles are spawned kind by kind, so that each kind's vehicles sit in one run of
        // the table and the kernels see one kind's parameters a chunk at a time.
        let mut per_kind = vec![0usize; kinds.len()];
        let mut followers = 0;
        for i in 0..n_agents {
            let a = agent(i);
            match a.body {
                AgentBody::Vehicle(k) if usize::from(k.0) < kinds.len() => {
                    per_kind[usize::from(k.0)] += 1
                }
                AgentBody::Vehicle(k) => {
                    return Err(SimBuildError::NoSuchKind {
                        agent: a.id.0,
                        kind: k.0,
                        kinds: kinds.len(),
                    });
                }
                AgentBody::Gradient(_) => followers += 1,
            }
        }
        // Parallel systems need the compute pool; one sized to the machine is made if the
        // caller has not sized it already.
        bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
        let mut sensor_counts: Vec<usize> = kinds.iter().map(|k| k.sensors.len()).collect();
        sensor_counts.sort_unstable();
        sensor_counts.dedup();
        let precision = config.precision;
        let mut world = World::new();
        world.insert_resource(config.bounds);
        world.insert_resource(MutualField::new(config.mutual));
        world.insert_resource(config.noise);
        world.insert_resource(SimClock { step });
        world.insert_resource(NextAgentId(next_id));
        world.insert_resource(Parallelism::Auto);
        world.insert_resource(SimdChoice(SimdPath::detect()));
        world.insert_resource(precision);
        // A delay sits between sensing and acting, so the phases run split.
        world.insert_resource(if any_delay(&config.kinds) {
            PhaseMode::Split
        } else {
            PhaseMode::Fused
        });
        world.insert_resource(KeepSignals(false));
        world.insert_resource(SourceScratch::default());
        world.insert_resource(Extracted::default());
        spawn_sources(&mut world, &config.sources);
        for (i, shape) in config.bodies.obstacles.iter().enumerate() {
            shape
                .check()
                .map_err(|error| SimBuildError::Obstacle { obstacle: i, error })?;
            world.spawn((ObstacleId(i as u32), Obstacle(shape.clone())));
        }
        world.insert_resource(ContactCounts::default());
        world.insert_resource(IndexWanted(false));
        crate::with_precision!(precision, F => {
            world.insert_resource(BodyModel::<F>::new(&config.bodies, &config.kinds, &config.bounds));
            world.insert_resource(NeighbourIndex::<F>::default());
            world.insert_resource(BodyScratch::<F>::default());
            world.insert_resource(Model::<F>::new(&config.kinds, &config.bounds, &config.noise));
            world.insert_resource(ActiveField::<F>::default());
            world.insert_resource(DelayLines::<F>::from_states(&[], step));
            // Stored in space order where a neighbour index will be read.
            let spatial = world.resource::<BodyModel<F>>().indexed();
            spawn_agents::<F>(&mut world, &config.kinds, n_agents, agent, &per_kind, followers, spatial);
        });
        world.insert_resource(config.kinds);
        let (tick, extract, sense) = crate::with_precision!(precision, F => (
            tick_schedule::<F>(&sensor_counts),
            extract_schedule::<F>(),
            sense_schedule::<F>(&sensor_counts),
        ));
        Ok(Simulation {
            world,
            tick,
            extract,
            sense,
            precision,
            sensor_counts,
            set_schedules: Vec::new(),
        })
    }

    /// The working precision.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The SIMD path the kernels run on (detected from the CPU at start).
    pub fn simd_path(&self) -> SimdPath {
        self.world.resource::<SimdChoice>().0
    }

    /// Runs the kernels on `path` instead of the detected one. Every path gives the same
    /// bits; this exists to show that, and for benchmarks.
    pub fn set_simd_path(&mut self, path: SimdPath) {
        self.world.resource_mut::<SimdChoice>().0 = path;
    }

    /// Overrides whether systems use the task pool (they choose by size otherwise). Results
    /// are the same either way; this exists for benchmarks and tests.
    pub fn set_parallelism(&mut self, parallelism: Parallelism) {
        *self.world.resource_mut::<Parallelism>() = parallelism;
    }

    /// Whether the four vehicle phases run fused or split.
    pub fn phase_mode(&self) -> PhaseMode {
        *self.world.resource::<PhaseMode>()
    }

    /// Runs the phases split, one system per set, as they run when a system of yours sits
    /// between them. Results are the same; this exists to show that, and for benchmarks.
    pub fn split_phases(&mut self) {
        self.world.insert_resource(PhaseMode::Split);
    }

    /// The number of living agents.
    pub fn n_agents(&mut self) -> usize {
        self.world.query::<&AgentId>().iter(&self.world).len()
    }

    /// Updates completed so far.
    pub fn step(&self) -> u64 {
        self.world.resource::<SimClock>().step
    }

    /// Runs one update: the tick schedule, whose last system advances the clock.
    pub fn tick(&mut self) {
        self.tick.run(&mut self.world);
    }

    /// Runs `n` updates.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.tick();
        }
    }

    /// Runs the simulation's own systems of one set alone, as the split phases run them, on
    /// the current state, without advancing the clock: for benchmarks and tools that look at
    /// one phase at a time.
    pub fn run_set(&mut self, set: SimSystems) {
        let index = match self.set_schedules.iter().position(|(s, _)| *s == set) {
            Some(i) => i,
            None => {
                let schedule = crate::with_precision!(self.precision, F => {
                    set_schedule::<F>(set, &self.sensor_counts)
                });
                self.set_schedules.push((set, schedule));
                self.set_schedules.len() - 1
            }
        };
        self.set_schedules[index].1.run(&mut self.world);
    }

    /// Adds `systems` to `set`, after the set's own systems and before the next set's.
    ///
    /// A system in [`SimSystems::Sense`], [`SimSystems::Act`] or [`SimSystems::Integrate`] sits
    /// between two vehicle phases, so the phases then run split, one system per set (with the
    /// same results); systems in [`SimSystems::Extract`] join the extract schedule. A system
    /// that reads or writes the vehicles' state names the working precision, so write it
    /// generic over [`Real`] and add it for [`Simulation::precision`] with
    /// [`crate::with_precision!`].
    pub fn add_systems<M>(
        &mut self,
        set: SimSystems,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        let systems = systems.in_set(set).after(Core(set));
        if set == SimSystems::Extract {
            self.extract.add_systems(systems);
        } else {
            self.tick.add_systems(systems);
        }
        if set.splits_phases() {
            self.world.insert_resource(PhaseMode::Split);
        }
        self.keep_signals();
        self
    }

    /// Writes every tick's [`SensorReadings`] and [`WheelSpeeds`] to their components from now
    /// on, for reading them between ticks through [`Simulation::world`]. Adding a system does
    /// this too; without either, nothing can read them, and the fused phases keep them in
    /// registers instead (the components then hold zeros).
    pub fn keep_signals(&mut self) {
        self.world.insert_resource(KeepSignals(true));
    }

    /// Inserts a clone of `bundle` into each living agent whose id is in `ids` (a group's
    /// ids, say, or chosen ones); returns how many it reached.
    pub fn insert<B: Bundle + Clone>(
        &mut self,
        ids: impl IntoIterator<Item = AgentId>,
        bundle: B,
    ) -> usize {
        let entities = self.entities_of(ids);
        for &e in &entities {
            self.world.entity_mut(e).insert(bundle.clone());
        }
        entities.len()
    }

    /// Spawns an agent between ticks with the next unused id, and returns the id.
    pub fn spawn(&mut self, body: AgentBody, pose: Pose) -> Result<AgentId, SimBuildError> {
        spawn_agent(&mut self.world, body, pose).map(|(id, _)| id)
    }

    /// Despawns the living agents whose ids are in `ids`; returns how many there were. Their
    /// ids are never given out again.
    pub fn despawn(&mut self, ids: impl IntoIterator<Item = AgentId>) -> usize {
        let entities = self.entities_of(ids);
        for &e in &entities {
            self.world.despawn(e);
        }
        entities.len()
    }

    /// The entities of the living agents whose ids are in `ids`, in id order.
    pub fn entities_of(&mut self, ids: impl IntoIterator<Item = AgentId>) -> Vec<Entity> {
        let mut wanted: Vec<AgentId> = ids.into_iter().collect();
        wanted.sort_unstable();
        wanted.dedup();
        let mut found: Vec<(AgentId, Entity)> = self
            .world
            .query::<(Entity, &AgentId)>()
            .iter(&self.world)
            .filter(|(_, id)| wanted.binary_search(id).is_ok())
            .map(|(e, id)| (*id, e))
            .collect();
        found.sort_unstable_by_key(|(id, _)| *id);
        found.into_iter().map(|(_, e)| e).collect()
    }

    /// The ECS world, read only.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The ECS world: its components and resources are the simulation's state and
    /// configuration, to change between ticks as systems would.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// Runs the extract schedule on the current state and returns the copy: every agent in
    /// id order, at [`Extracted::step`].
    pub fn extract(&mut self) -> &Extracted {
        self.extract.run(&mut self.world);
        self.world.resource::<Extracted>()
    }

    /// Writes every living agent's pose into `out`, in id order.
    pub fn poses_into(&mut self, out: &mut Vec<Pose>) {
        out.clear();
        out.extend_from_slice(&self.extract().poses);
    }

    /// Every living agent's pose, in id order.
    pub fn poses(&mut self) -> Vec<Pose> {
        self.extract().poses.clone()
    }

    /// What every living agent's sensors read in the current state, in id order: the readings
    /// the next tick acts on, or for a kind with a `delay` acts on that many ticks later (gains
    /// applied and sensor noise added; zero for point agents and past a kind's sensor count).
    /// Computing them changes nothing the next tick uses.
    pub fn readings(&mut self) -> Vec<[f64; MAX_SENSORS]> {
        self.sense.run(&mut self.world);
        // Each row goes to the slot of its id, as the extract places poses.
        let slots = self.world.resource::<NextAgentId>().0 as usize;
        let mut rows = vec![[0.0; MAX_SENSORS]; slots];
        let mut present = vec![false; slots];
        crate::with_precision!(self.precision, F => {
            for &count in &self.sensor_counts {
                with_sensor_count!(count, S => {
                    let mut query = self.world.query::<(&AgentId, &SensorReadings<F, S>)>();
                    for (id, r) in query.iter(&self.world) {
                        let row = &mut rows[id.0 as usize];
                        for (slot, v) in row.iter_mut().zip(r.0) {
                            *slot = v.to_f64();
                        }
                        present[id.0 as usize] = true;
                    }
                });
            }
        });
        let mut followers = self
            .world
            .query_filtered::<&AgentId, With<GradientFollower>>();
        for id in followers.iter(&self.world) {
            present[id.0 as usize] = true;
        }
        if present.iter().all(|&p| p) {
            return rows;
        }
        rows.into_iter()
            .zip(present)
            .filter(|(_, p)| *p)
            .map(|(r, _)| r)
            .collect()
    }

    /// Moves the living agents named in `poses` to new poses between ticks, as if they had
    /// been spawned there (the heading's sine and cosine by the integration's own function,
    /// so the result does not depend on how they got there); returns how many it reached.
    /// The clock, the other agents, the drives and the delay lines stay as they are.
    pub fn set_poses(&mut self, poses: &[(AgentId, Pose)]) -> usize {
        let slots = self.world.resource::<NextAgentId>().0 as usize;
        let mut wanted: Vec<Option<Pose>> = vec![None; slots];
        for (id, pose) in poses {
            if let Some(slot) = wanted.get_mut(id.0 as usize) {
                *slot = Some(*pose);
            }
        }
        let mut reached = 0;
        crate::with_precision!(self.precision, F => {
            let mut query = self.world.query::<(
                &AgentId,
                &mut Position<F>,
                Option<(&mut Heading<F>, &mut HeadingTrig<F>)>,
            )>();
            for (id, mut p, turning) in query.iter_mut(&mut self.world) {
                let Some(pose) = wanted[id.0 as usize] else {
                    continue;
                };
                *p = position::<F>(pose);
                if let Some((mut h, mut t)) = turning {
                    let heading = F::from_f64(pose.heading);
                    h.0 = heading;
                    *t = HeadingTrig::of(heading);
                }
                reached += 1;
            }
        });
        reached
    }

    /// Every living agent's id, kind, position and heading, in id order, as columns in the
    /// working precision `F`: the cheapest copy of the state (no `f64` round trip, no
    /// bodies), for handing to array libraries. `None` when `F` is not
    /// [`Simulation::precision`].
    pub fn columns<F: Real>(&mut self) -> Option<Columns<F>> {
        if F::NAME != self.precision.name() {
            return None;
        }
        let slots = self.world.resource::<NextAgentId>().0 as usize;
        let mut out = Columns {
            id: vec![0; slots],
            kind: vec![0; slots],
            x: vec![F::ZERO; slots],
            y: vec![F::ZERO; slots],
            theta: vec![F::ZERO; slots],
        };
        let present = self.fill_slots(
            &mut out.id,
            &mut out.kind,
            &mut out.x,
            &mut out.y,
            &mut out.theta,
        );
        if present.iter().all(|&p| p) {
            return Some(out);
        }
        fn keep<T>(v: Vec<T>, present: &[bool]) -> Vec<T> {
            v.into_iter()
                .zip(present)
                .filter(|(_, p)| **p)
                .map(|(v, _)| v)
                .collect()
        }
        Some(Columns {
            id: keep(out.id, &present),
            kind: keep(out.kind, &present),
            x: keep(out.x, &present),
            y: keep(out.y, &present),
            theta: keep(out.theta, &present),
        })
    }

    /// [`Simulation::columns`] into slices of one row per living agent, reusing their
    /// memory; `false` (and nothing written) when a slice's length is not the number of
    /// living agents or `F` is not the working precision.
    pub fn columns_into<F: Real>(
        &mut self,
        id: &mut [u32],
        kind: &mut [i32],
        x: &mut [F],
        y: &mut [F],
        theta: &mut [F],
    ) -> bool {
        let n = self.n_agents();
        if F::NAME != self.precision.name()
            || [id.len(), kind.len(), x.len(), y.len(), theta.len()] != [n; 5]
        {
            return false;
        }
        let slots = self.world.resource::<NextAgentId>().0 as usize;
        if slots == n {
            // Every id below `next_id` is alive, so each row is the slot of its id.
            self.fill_slots(id, kind, x, y, theta);
            return true;
        }
        let Some(c) = self.columns::<F>() else {
            return false;
        };
        id.copy_from_slice(&c.id);
        kind.copy_from_slice(&c.kind);
        x.copy_from_slice(&c.x);
        y.copy_from_slice(&c.y);
        theta.copy_from_slice(&c.theta);
        true
    }

    /// Writes every living agent's columns to the slot of its id (slices of
    /// [`NextAgentId`] rows); returns which slots hold an agent.
    fn fill_slots<F: Real>(
        &mut self,
        id: &mut [u32],
        kind: &mut [i32],
        x: &mut [F],
        y: &mut [F],
        theta: &mut [F],
    ) -> Vec<bool> {
        let mut present = vec![false; id.len()];
        let mut vehicles = self
            .world
            .query::<(&AgentId, &KindIndex, &Position<F>, &Heading<F>)>();
        for (a, k, p, h) in vehicles.iter(&self.world) {
            let slot = a.0 as usize;
            id[slot] = a.0;
            kind[slot] = i32::from(k.0);
            x[slot] = p.x;
            y[slot] = p.y;
            theta[slot] = h.0;
            present[slot] = true;
        }
        let mut followers = self
            .world
            .query_filtered::<(&AgentId, &Position<F>), With<GradientFollower>>();
        for (a, p) in followers.iter(&self.world) {
            let slot = a.0 as usize;
            id[slot] = a.0;
            kind[slot] = -1;
            x[slot] = p.x;
            y[slot] = p.y;
            theta[slot] = F::ZERO;
            present[slot] = true;
        }
        present
    }

    /// Every living agent's wheel drives of the last tick, in id order: what the motors
    /// got (zero for point agents). The fused phases store them only when something can read
    /// them, so call [`Simulation::keep_signals`] before ticking, or they read zero.
    pub fn drives(&mut self) -> Vec<[f64; N_MOTORS]> {
        let mut found: Vec<(AgentId, [f64; N_MOTORS])> = Vec::new();
        crate::with_precision!(self.precision, F => {
            let mut query = self.world.query::<(&AgentId, &WheelSpeeds<F>)>();
            found.extend(query.iter(&self.world).map(|(id, w)| (*id, w.0.map(F::to_f64))));
        });
        let mut followers = self
            .world
            .query_filtered::<&AgentId, With<GradientFollower>>();
        found.extend(followers.iter(&self.world).map(|id| (*id, [0.0; N_MOTORS])));
        found.sort_unstable_by_key(|(id, _)| *id);
        found.into_iter().map(|(_, d)| d).collect()
    }

    /// Sets the wheel drives of the vehicles whose kind is [`Controller::External`], from
    /// `drives`, one row per living agent in id order (the order of
    /// [`Simulation::extract`]); the rows of other agents are not used. The drives hold until
    /// they are set again. Returns how many vehicles took a drive.
    pub fn set_drives(&mut self, drives: &[[f64; N_MOTORS]]) -> Result<usize, DriveError> {
        let mut ids: Vec<AgentId> = self
            .world
            .query::<&AgentId>()
            .iter(&self.world)
            .copied()
            .collect();
        if drives.len() != ids.len() {
            return Err(DriveError::Rows {
                expected: ids.len(),
                got: drives.len(),
            });
        }
        if let Some(row) = drives.iter().position(|d| !d.iter().all(|v| v.is_finite())) {
            return Err(DriveError::NotFinite { row });
        }
        // Ids are unique, so they are exactly 0..n when the largest is n - 1; only others
        // need sorting, to find each id's row.
        let dense = ids
            .iter()
            .map(|id| id.0 as usize + 1)
            .max()
            .is_none_or(|end| end == ids.len());
        if !dense {
            ids.sort_unstable();
        }
        let external: Vec<bool> = self
            .world
            .resource::<VehicleKinds>()
            .0
            .iter()
            .map(|k| k.controller == Controller::External)
            .collect();
        if !external.contains(&true) {
            return Ok(0);
        }
        let mut reached = 0;
        crate::with_precision!(self.precision, F => {
            let mut query = self.world.query::<(&AgentId, &KindIndex, &mut WheelSpeeds<F>)>();
            for (id, kind, mut wheels) in query.iter_mut(&mut self.world) {
                if !external.get(kind.0 as usize).copied().unwrap_or(false) {
                    continue;
                }
                let row = if dense {
                    id.0 as usize
                } else {
                    match ids.binary_search(id) {
                        Ok(row) => row,
                        Err(_) => continue,
                    }
                };
                wheels.0 = drives[row].map(F::from_f64);
                reached += 1;
            }
        });
        Ok(reached)
    }

    /// The whole dynamic state, as plain data.
    pub fn snapshot(&mut self) -> SimState {
        let extracted = self.extract();
        let agents = extracted
            .ids
            .iter()
            .zip(&extracted.bodies)
            .zip(&extracted.poses)
            .map(|((&id, &body), &pose)| AgentState { id, body, pose })
            .collect();
        let delays = crate::with_precision!(self.precision, F => {
            self.world.resource::<DelayLines<F>>().states()
        });
        SimState {
            step: self.step(),
            next_id: self.world.resource::<NextAgentId>().0,
            agents,
            delays,
        }
    }

    /// The configuration as it stands: the world, the source entities in id order, the
    /// kinds and the settings.
    pub fn config(&mut self) -> SimConfig {
        let mut sources: Vec<(SourceId, Source)> = self
            .world
            .query::<(
                &SourceId,
                &SourceField,
                &Modality,
                &Motion,
                Option<&ActiveWindow>,
            )>()
            .iter(&self.world)
            .map(|(id, f, modality, motion, window)| {
                let source = Source {
                    position: f.position,
                    amplitude: f.amplitude,
                    shape: f.shape,
                    modality: *modality,
                    motion: motion.clone(),
                    active: window.map(|w| [w.from, w.until]),
                };
                (*id, source)
            })
            .collect();
        sources.sort_by_key(|(id, _)| *id);
        let obstacles = self.obstacle_shapes();
        let (contacts, occlusion) = crate::with_precision!(self.precision, F => {
            let model = self.world.resource::<BodyModel<F>>();
            (model.contacts, model.occlusion)
        });
        SimConfig {
            bounds: *self.world.resource::<WorldBounds>(),
            sources: Sources(sources.into_iter().map(|(_, s)| s).collect()),
            kinds: self.world.resource::<VehicleKinds>().clone(),
            mutual: self.world.resource::<MutualField>().settings,
            noise: *self.world.resource::<NoiseSettings>(),
            precision: self.precision,
            bodies: BodySettings {
                contacts,
                obstacles,
                occlusion,
            },
        }
    }

    /// What the last step's contact resolution counted.
    pub fn contact_counts(&self) -> ContactCounts {
        *self.world.resource::<ContactCounts>()
    }

    /// Every obstacle's shape, in id order.
    fn obstacle_shapes(&mut self) -> Vec<ObstacleShape> {
        let mut shapes: Vec<(ObstacleId, ObstacleShape)> = self
            .world
            .query::<(&ObstacleId, &Obstacle)>()
            .iter(&self.world)
            .map(|(id, o)| (*id, o.0.clone()))
            .collect();
        shapes.sort_by_key(|(id, _)| *id);
        shapes.into_iter().map(|(_, s)| s).collect()
    }

    /// How deep the vehicles' bodies overlap each other, the obstacles and the walls now,
    /// measured from the poses in f64 ([`crate::measure_overlaps`]): what the contact rule
    /// bounds. About linear in the vehicles; point agents have no body.
    pub fn overlaps(&mut self) -> Overlaps {
        let kind_radius: Vec<f64> = (self.world.resource::<VehicleKinds>().0.iter())
            .map(crate::VehicleParams::body_radius)
            .collect();
        let bounds = *self.world.resource::<WorldBounds>();
        let shapes = self.obstacle_shapes();
        let extracted = self.extract();
        let (mut centres, mut radii) = (Vec::new(), Vec::new());
        for id in &extracted.ids {
            let slot = id.0 as usize;
            if let AgentBody::Vehicle(kind) = extracted.bodies[slot] {
                centres.push(extracted.poses[slot].position);
                radii.push(kind_radius[usize::from(kind.0)]);
            }
        }
        crate::measure_overlaps(&centres, &radii, &bounds, &shapes)
    }

    /// Builds the [`NeighbourIndex`] before sensing every tick even when no proximity sensor
    /// reads it, for systems of yours that query it (a `Res<NeighbourIndex<F>>`).
    pub fn keep_index(&mut self) {
        self.world.insert_resource(IndexWanted(true));
    }
}

/// A [`Command`] that spawns an agent with the next unused id, for systems that add agents
/// during a tick (they appear in the world when the schedule applies its commands).
///
/// # Panics
///
/// When applied, if the body names a kind that does not exist.
pub struct SpawnAgent<B: Bundle = ()> {
    /// What the agent is.
    pub body: AgentBody,
    /// Where it starts.
    pub pose: Pose,
    /// Components of your own to give it.
    pub extra: B,
}

impl SpawnAgent {
    /// A spawn of `body` at `pose`, with nothing extra.
    pub fn new(body: AgentBody, pose: Pose) -> Self {
        SpawnAgent {
            body,
            pose,
            extra: (),
        }
    }
}

impl<B: Bundle> SpawnAgent<B> {
    /// The same spawn, with `extra` inserted into the new agent.
    pub fn with<C: Bundle>(self, extra: C) -> SpawnAgent<C> {
        SpawnAgent {
            body: self.body,
            pose: self.pose,
            extra,
        }
    }
}

impl<B: Bundle> Command for SpawnAgent<B> {
    type Out = ();

    fn apply(self, world: &mut World) {
        match spawn_agent(world, self.body, self.pose) {
            Ok((_, entity)) => {
                world.entity_mut(entity).insert(self.extra);
            }
            Err(e) => panic!("cannot spawn an agent: {e}"),
        }
    }
}

/// Spawns one agent with the next unused id.
fn spawn_agent(
    world: &mut World,
    body: AgentBody,
    pose: Pose,
) -> Result<(AgentId, Entity), SimBuildError> {
    let id = AgentId(world.resource::<NextAgentId>().0);
    let sensors = match body {
        AgentBody::Vehicle(k) => {
            let kinds = &world.resource::<VehicleKinds>().0;
            match kinds.get(usize::from(k.0)) {
                Some(kind) => kind.sensors.len(),
                None => {
                    return Err(SimBuildError::NoSuchKind {
                        agent: id.0,
                        kind: k.0,
                        kinds: kinds.len(),
                    });
                }
            }
        }
        AgentBody::Gradient(_) => 0,
    };
    world.resource_mut::<NextAgentId>().0 += 1;
    let state = AgentState { id, body, pose };
    let precision = *world.resource::<Precision>();
    let entity = crate::with_precision!(precision, F => match body {
        AgentBody::Vehicle(_) => with_sensor_count!(sensors, S => {
            world.spawn(vehicle_bundle::<F, S>(&state)).id()
        }),
        AgentBody::Gradient(f) => world.spawn(follower_bundle::<F>(&state, f)).id(),
    });
    Ok((id, entity))
}

/// A vehicle's components.
type VehicleBundle<F, const S: usize> = (
    AgentId,
    KindIndex,
    Position<F>,
    Heading<F>,
    HeadingTrig<F>,
    SensorReadings<F, S>,
    WheelSpeeds<F>,
);

/// The components of vehicle `a` with `S` sensors, in precision `F`; the heading's sine and
/// cosine by the integration's own function, so a restored run continues bit for bit.
fn vehicle_bundle<F: Real, const S: usize>(a: &AgentState) -> VehicleBundle<F, S> {
    let kind = match a.body {
        AgentBody::Vehicle(k) => k,
        AgentBody::Gradient(_) => KindIndex(0),
    };
    let heading = F::from_f64(a.pose.heading);
    (
        a.id,
        kind,
        position::<F>(a.pose),
        Heading(heading),
        HeadingTrig::of(heading),
        SensorReadings::default(),
        WheelSpeeds::default(),
    )
}

fn follower_bundle<F: Real>(
    a: &AgentState,
    f: GradientFollower,
) -> (AgentId, Position<F>, GradientFollower) {
    (a.id, position::<F>(a.pose), f)
}

fn position<F: Real>(pose: Pose) -> Position<F> {
    Position {
        x: F::from_f64(pose.position.x),
        y: F::from_f64(pose.position.y),
    }
}

/// An iterator that knows its exact length, so that `spawn_batch` reserves the table once.
struct Exact<I> {
    inner: I,
    left: usize,
}

impl<I: Iterator> Iterator for Exact<I> {
    type Item = I::Item;

    fn next(&mut self) -> Option<I::Item> {
        let item = self.inner.next()?;
        self.left = self.left.saturating_sub(1);
        Some(item)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl<I: Iterator> ExactSizeIterator for Exact<I> {}

/// Spawns the agents: vehicles kind by kind, each kind in id order or, when `spatial`, in
/// [`spatial_order`]; then the point agents.
fn spawn_agents<F: Real>(
    world: &mut World,
    kinds: &VehicleKinds,
    n_agents: usize,
    agent: &dyn Fn(usize) -> AgentState,
    per_kind: &[usize],
    followers: usize,
    spatial: bool,
) {
    for (k, &count) in per_kind.iter().enumerate() {
        if count == 0 {
            continue;
        }
        let body = AgentBody::Vehicle(KindIndex(k as u16));
        let of_kind: Box<dyn Iterator<Item = AgentState>> = if spatial {
            let order = spatial_order(n_agents, agent, body);
            Box::new(order.into_iter().map(|i| agent(i as usize)))
        } else {
            Box::new((0..n_agents).map(agent).filter(move |a| a.body == body))
        };
        with_sensor_count!(kinds.0[k].sensors.len(), S => {
            world.spawn_batch(Exact {
                inner: of_kind.map(|a| vehicle_bundle::<F, S>(&a)),
                left: count,
            });
        });
    }
    if followers > 0 {
        let points = (0..n_agents).map(agent).filter_map(|a| match a.body {
            AgentBody::Gradient(f) => Some(follower_bundle::<F>(&a, f)),
            AgentBody::Vehicle(_) => None,
        });
        world.spawn_batch(Exact {
            inner: points,
            left: followers,
        });
    }
}

/// The places among `agent(0..n_agents)` of the agents of `body`, in the Z order of their
/// positions across the box that holds them (ties, and positions that are not finite, in
/// place order).
///
/// With a neighbour index, vehicles are spawned, and so stored, in this order: neighbours in
/// the world sit near each other in the tables, so the passes over the tables (sensing,
/// gathering the bodies) read the index nearly in sequence instead of at random. Results do
/// not depend on storage order, so the order changes no bit; as the vehicles move it decays
/// towards random. It takes 16 bytes a vehicle while spawning.
fn spatial_order(
    n_agents: usize,
    agent: &dyn Fn(usize) -> AgentState,
    body: AgentBody,
) -> Vec<u32> {
    let positions = || {
        (0..n_agents).filter_map(|i| {
            let a = agent(i);
            (a.body == body).then_some((i as u32, a.pose.position.to_array()))
        })
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (_, p) in positions() {
        for k in 0..2 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    // Each coordinate on 16 bits of the box, the bits of x and y interleaved.
    let cell = |v: f64, k: usize| -> u64 {
        let span = hi[k] - lo[k];
        if !(v.is_finite() && span > 0.0) {
            return 0;
        }
        (((v - lo[k]) / span) * 65535.0).clamp(0.0, 65535.0) as u64
    };
    let spread = |mut v: u64| -> u64 {
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    };
    // The key above the place, so that sorting the words sorts by key, then place.
    let mut keyed: Vec<u64> = positions()
        .map(|(i, p)| (spread(cell(p[0], 0)) | (spread(cell(p[1], 1)) << 1)) << 32 | u64::from(i))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|w| w as u32).collect()
}

/// Spawns one entity per source, in scenario order.
fn spawn_sources(world: &mut World, sources: &Sources) {
    for (i, s) in sources.0.iter().enumerate() {
        let mut e = world.spawn((
            SourceId(i as u32),
            SourceField {
                position: s.position,
                amplitude: s.amplitude,
                shape: s.shape,
            },
            s.modality,
            s.motion.clone(),
        ));
        if let Some([from, until]) = s.active {
            e.insert(ActiveWindow { from, until });
        }
    }
}
