//! The simulation: a world of agents, its schedule, and its state as plain data.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{
    AgentId, GradientFollower, KindIndex, Pose, SensorReadings, Vehicle, WheelSpeeds,
};
use crate::lanes::{Real, SimdPath};
use crate::packed::{
    MutualView, PackIter, PackedModel, Precision, SimdChoice, VehiclePack, gather_packs,
    sense_pack_on, step_packs,
};
use crate::parallel::Parallelism;
use crate::resources::{SimClock, Sources, VehicleKinds, WorldBounds};
use crate::schedule::build_schedule;

/// What an agent is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum AgentBody {
    /// A differential-drive vehicle of the given kind.
    Vehicle(KindIndex),
    /// A point agent climbing the gradient.
    Gradient(GradientFollower),
}

/// One agent's full dynamic state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// What the agent is.
    pub body: AgentBody,
    /// Where it is.
    pub pose: Pose,
    /// Its last readings, for vehicles of the general engine; zero otherwise. Readings are
    /// functions of the pose and the step, recomputed before use: never state to restore.
    pub readings: SensorReadings,
    /// Its last wheel speeds, like `readings`.
    pub wheels: WheelSpeeds,
}

impl AgentState {
    /// A fresh agent at `pose`, with nothing sensed yet.
    pub fn new(body: AgentBody, pose: Pose) -> Self {
        AgentState {
            body,
            pose,
            readings: SensorReadings::default(),
            wheels: WheelSpeeds::default(),
        }
    }
}

/// Everything that does not change while the simulation runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The world rectangle and its edge rule.
    pub bounds: WorldBounds,
    /// The stimulus sources.
    pub sources: Sources,
    /// The vehicle kinds that [`KindIndex`] points into.
    pub kinds: VehicleKinds,
    /// How carried sources are sensed.
    pub mutual: crate::resources::MutualSettings,
    /// Sensor and motor noise.
    pub noise: crate::resources::NoiseSettings,
    /// The floating-point type of the state; [`Precision::F32`] needs the packed engine.
    #[serde(default)]
    pub precision: Precision,
}

/// Which systems step the vehicles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// One entity per agent and one system per phase; every feature.
    General,
    /// [`crate::packed`]: vehicles in packs, one vectorised pass per tick.
    Packed(Precision),
}

impl Engine {
    /// The name `run.json` records: `general`, `packed-f64` or `packed-f32`.
    pub fn name(self) -> &'static str {
        match self {
            Engine::General => "general",
            Engine::Packed(Precision::F64) => "packed-f64",
            Engine::Packed(Precision::F32) => "packed-f32",
        }
    }
}

/// The whole dynamic state of a simulation as plain data: enough, with its [`SimConfig`],
/// to continue the run bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Updates completed.
    pub step: u64,
    /// Every agent, in id order.
    pub agents: Vec<AgentState>,
}

/// A running simulation.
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
/// };
/// let start = Pose { position: DVec2::splat(0.5), heading: 0.0 };
/// let agents = vec![AgentState::new(AgentBody::Vehicle(KindIndex(0)), start)];
/// let mut sim = Simulation::new(config, SimState { step: 0, agents });
/// sim.run(10);
/// assert_eq!(sim.step(), 10);
/// ```
pub struct Simulation {
    world: World,
    schedule: Schedule,
    n_agents: usize,
    engine: Engine,
}

impl Simulation {
    /// Builds the world from a configuration and a state.
    ///
    /// Scenarios that [`crate::packed::unsupported`] accepts run on the packed engine, the
    /// others on the general systems.
    ///
    /// # Panics
    ///
    /// If `config.precision` is [`Precision::F32`] and the scenario needs the general
    /// engine, which runs in f64 only (scenario validation refuses such scenarios).
    pub fn new(config: SimConfig, state: SimState) -> Self {
        let agents = &state.agents;
        Simulation::from_fn(config, state.step, agents.len(), |i| agents[i])
    }

    /// [`Simulation::new`] for the `n_agents` agents `agent(0)`, `agent(1)`, …, at step
    /// `step`, without holding them all in a `Vec` first: the packed engine builds its packs
    /// straight into the ECS table. `agent` is called twice per id and must give the same
    /// agent both times.
    ///
    /// # Panics
    ///
    /// As [`Simulation::new`].
    pub fn from_fn(
        config: SimConfig,
        step: u64,
        n_agents: usize,
        agent: impl Fn(usize) -> AgentState,
    ) -> Self {
        Simulation::build(config, step, n_agents, agent, false)
    }

    /// [`Simulation::new`] on the general systems even where the packed engine could run,
    /// to compare the engines and to benchmark the general systems.
    ///
    /// # Panics
    ///
    /// If `config.precision` is [`Precision::F32`].
    pub fn new_general(config: SimConfig, state: SimState) -> Self {
        let agents = &state.agents;
        Simulation::build(config, state.step, agents.len(), |i| agents[i], true)
    }

    fn build(
        config: SimConfig,
        step: u64,
        n_agents: usize,
        agent: impl Fn(usize) -> AgentState,
        force_general: bool,
    ) -> Self {
        // Parallel systems need the compute pool; one sized to the machine is made if the
        // caller has not sized it already.
        bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
        let mut world = World::new();
        let mut per_kind = vec![0usize; config.kinds.0.len()];
        let mut followers = false;
        for i in 0..n_agents {
            match agent(i).body {
                AgentBody::Vehicle(k) => per_kind[usize::from(k.0)] += 1,
                AgentBody::Gradient(_) => followers = true,
            }
        }
        let why = match force_general {
            true => Some("a forced general engine"),
            false => crate::packed::unsupported(&config, followers),
        };
        let engine = match (why, config.precision) {
            (None, precision) => Engine::Packed(precision),
            (Some(_), Precision::F64) => Engine::General,
            (Some(why), Precision::F32) => panic!("precision F32 does not support {why}"),
        };
        world.insert_resource(config.bounds);
        world.insert_resource(crate::resources::ActiveSources(config.sources.0.clone()));
        world.insert_resource(crate::mutual::MutualField::new(config.mutual));
        world.insert_resource(config.noise);
        world.insert_resource(SimClock { step });
        // A packed vehicle that senses carried sources samples the field scalar per lane and
        // costs about as much as a general one, so it goes parallel as early.
        let carriers = config.kinds.0.iter().any(|k| k.carries.is_some());
        world.insert_resource(match engine {
            Engine::Packed(_) if !carriers => Parallelism::for_packed(n_agents),
            _ => Parallelism::for_agents(n_agents),
        });
        world.insert_resource(SimdChoice(SimdPath::detect()));
        world.insert_resource(config.precision);
        let agents = (0..n_agents).map(agent);
        let schedule = match engine {
            Engine::General => {
                spawn_general(&mut world, agents);
                build_schedule()
            }
            Engine::Packed(Precision::F64) => {
                spawn_packed::<f64>(&mut world, &config, agents, &per_kind)
            }
            Engine::Packed(Precision::F32) => {
                spawn_packed::<f32>(&mut world, &config, agents, &per_kind)
            }
        };
        world.insert_resource(config.sources);
        world.insert_resource(config.kinds);
        Simulation {
            world,
            schedule,
            n_agents,
            engine,
        }
    }

    /// The engine stepping this simulation.
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// The SIMD path of the packed engine's kernels (detected from the CPU at start).
    pub fn simd_path(&self) -> SimdPath {
        self.world.resource::<SimdChoice>().0
    }

    /// Runs the packed kernels on `path` instead of the detected one. Every path gives the
    /// same bits; this exists to show that, and for benchmarks.
    ///
    /// # Errors
    ///
    /// If this CPU cannot run `path`.
    pub fn set_simd_path(&mut self, path: SimdPath) -> Result<(), String> {
        if !path.is_supported() {
            return Err(format!(
                "this CPU cannot run the {} path (it can run: {})",
                path.name(),
                SimdPath::supported()
                    .iter()
                    .map(|p| p.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        self.world.resource_mut::<SimdChoice>().0 = path;
        Ok(())
    }

    /// The number of agents.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// Updates completed so far.
    pub fn step(&self) -> u64 {
        self.world.resource::<SimClock>().step
    }

    /// Runs one update.
    pub fn tick(&mut self) {
        self.schedule.run(&mut self.world);
        self.world.resource_mut::<SimClock>().step += 1;
    }

    /// Runs `n` updates.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.tick();
        }
    }

    /// Overrides whether per-agent systems use the task pool (they choose by size otherwise).
    ///
    /// Results are the same either way; this exists for benchmarks and tests.
    pub fn set_parallel(&mut self, enabled: bool) {
        self.world.resource_mut::<Parallelism>().enabled = enabled;
    }

    /// The ECS world, for benchmarks and tools that run single systems on it. Changing its
    /// components or resources outside the schedule voids the invariants the systems keep.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The fixed configuration.
    pub fn config(&self) -> SimConfig {
        SimConfig {
            bounds: *self.world.resource::<WorldBounds>(),
            sources: self.world.resource::<Sources>().clone(),
            kinds: self.world.resource::<VehicleKinds>().clone(),
            mutual: self.world.resource::<crate::mutual::MutualField>().settings,
            noise: *self.world.resource::<crate::resources::NoiseSettings>(),
            precision: *self.world.resource::<Precision>(),
        }
    }

    /// Writes every agent's pose into `out`, indexed by agent id.
    pub fn poses_into(&mut self, out: &mut Vec<Pose>) {
        out.clear();
        out.resize(self.n_agents, Pose::default());
        match self.engine {
            Engine::General => {
                let mut query = self.world.query::<(&AgentId, &Pose)>();
                for (id, pose) in query.iter(&self.world) {
                    out[id.0 as usize] = *pose;
                }
            }
            Engine::Packed(Precision::F64) => packed_poses::<f64>(&mut self.world, |id, _, p| {
                out[id as usize] = p;
            }),
            Engine::Packed(Precision::F32) => packed_poses::<f32>(&mut self.world, |id, _, p| {
                out[id as usize] = p;
            }),
        }
    }

    /// Every agent's pose, indexed by agent id.
    pub fn poses(&mut self) -> Vec<Pose> {
        let mut out = Vec::new();
        self.poses_into(&mut out);
        out
    }

    /// What every agent's sensors read in the current state, indexed by agent id: the
    /// readings the next tick acts on (gains applied; zero for gradient followers and for
    /// sensors a kind does not have). Computing them changes nothing the next tick uses.
    pub fn readings(&mut self) -> Vec<SensorReadings> {
        use bevy_ecs::system::RunSystemOnce;
        let mut out = vec![SensorReadings::default(); self.n_agents];
        match self.engine {
            Engine::General => {
                let world = &mut self.world;
                let ran = world
                    .run_system_once(crate::sensing::update_sources)
                    .and_then(|()| world.run_system_once(crate::mutual::rebuild_mutual_field))
                    .and_then(|()| world.run_system_once(crate::sensing::sense_light));
                ran.expect("the general engine's resources are present");
                let mut query = world.query::<(&AgentId, &SensorReadings)>();
                for (id, readings) in query.iter(world) {
                    out[id.0 as usize] = *readings;
                }
            }
            Engine::Packed(Precision::F64) => packed_readings::<f64>(&mut self.world, &mut out),
            Engine::Packed(Precision::F32) => packed_readings::<f32>(&mut self.world, &mut out),
        }
        out
    }

    /// The whole dynamic state, as plain data.
    pub fn snapshot(&mut self) -> SimState {
        let blank = AgentState::new(AgentBody::Vehicle(KindIndex(0)), Pose::default());
        let mut agents = vec![blank; self.n_agents];
        let mut put = |id: u32, kind: u16, pose: Pose| {
            agents[id as usize] = AgentState::new(AgentBody::Vehicle(KindIndex(kind)), pose);
        };
        match self.engine {
            Engine::General => {}
            Engine::Packed(Precision::F64) => packed_poses::<f64>(&mut self.world, &mut put),
            Engine::Packed(Precision::F32) => packed_poses::<f32>(&mut self.world, &mut put),
        }
        let mut vq = self
            .world
            .query::<(&AgentId, &Pose, &KindIndex, &SensorReadings, &WheelSpeeds)>();
        for (id, pose, kind, readings, wheels) in vq.iter(&self.world) {
            agents[id.0 as usize] = AgentState {
                body: AgentBody::Vehicle(*kind),
                pose: *pose,
                readings: *readings,
                wheels: *wheels,
            };
        }
        let mut gq = self.world.query::<(&AgentId, &Pose, &GradientFollower)>();
        for (id, pose, follower) in gq.iter(&self.world) {
            agents[id.0 as usize] = AgentState::new(AgentBody::Gradient(*follower), *pose);
        }
        SimState {
            step: self.step(),
            agents,
        }
    }

    /// Replaces the simulation with one built from `config` and `state`.
    pub fn restore(config: SimConfig, state: SimState) -> Self {
        Simulation::new(config, state)
    }
}

/// Spawns one entity per agent for the general systems.
fn spawn_general(world: &mut World, agents: impl Iterator<Item = AgentState>) {
    let mut vehicles = Vec::new();
    let mut followers = Vec::new();
    for (idx, agent) in agents.enumerate() {
        let id = AgentId(idx as u32);
        match agent.body {
            AgentBody::Vehicle(kind) => vehicles.push((
                id,
                agent.pose,
                crate::components::HeadingTrig::of(agent.pose.heading),
                kind,
                agent.readings,
                agent.wheels,
                Vehicle,
            )),
            AgentBody::Gradient(follower) => followers.push((id, agent.pose, follower)),
        }
    }
    world.spawn_batch(vehicles);
    world.spawn_batch(followers);
}

/// Spawns the packs of the packed engine in precision `F`; returns its schedule.
fn spawn_packed<F: Real>(
    world: &mut World,
    config: &SimConfig,
    agents: impl Iterator<Item = AgentState>,
    per_kind: &[usize],
) -> Schedule {
    world.insert_resource(PackedModel::<F>::new(config));
    let vehicles = agents.enumerate().map(|(id, a)| match a.body {
        AgentBody::Vehicle(kind) => (id as u32, kind.0, a.pose),
        AgentBody::Gradient(_) => unreachable!("the packed engine has no gradient followers"),
    });
    world.spawn_batch(PackIter::<F, _>::new(vehicles, per_kind));
    let mut schedule = Schedule::default();
    schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
    schedule.configure_sets((crate::SimSystems::Stimuli, crate::SimSystems::Sense).chain());
    schedule.add_systems((
        gather_packs::<F>.in_set(crate::SimSystems::Stimuli),
        step_packs::<F>.in_set(crate::SimSystems::Sense),
    ));
    schedule
}

/// What every live lane's sensors read now: the carried sources are gathered from the
/// current poses, as the next tick will gather them.
fn packed_readings<F: Real>(world: &mut World, out: &mut [SensorReadings]) {
    use bevy_ecs::system::RunSystemOnce;
    world
        .run_system_once(gather_packs::<F>)
        .expect("the packed engine's resources are present");
    let field = world.resource::<crate::mutual::MutualField>();
    let kinds = &world.resource::<VehicleKinds>().0;
    let own = field.own_table(kinds);
    let view = MutualView {
        field,
        bounds: world.resource::<WorldBounds>(),
        own: &own,
    };
    let mutual = (!field.is_empty()).then_some(&view);
    let model = world.resource::<PackedModel<F>>();
    let path = world.resource::<SimdChoice>().0;
    let mut query = world
        .try_query::<&VehiclePack<F>>()
        .expect("packs are registered");
    for pack in query.iter(world) {
        let readings = sense_pack_on(path, model, mutual, pack);
        for i in 0..usize::from(pack.len) {
            let slot = &mut out[pack.id[i] as usize].0;
            for (s, r) in slot.iter_mut().zip(&readings) {
                *s = r[i].to_f64();
            }
        }
    }
}

/// Calls `visit(id, kind, pose)` for every live lane of every pack.
fn packed_poses<F: Real>(world: &mut World, mut visit: impl FnMut(u32, u16, Pose)) {
    let mut query = world.query::<&VehiclePack<F>>();
    for pack in query.iter(world) {
        for i in 0..usize::from(pack.len) {
            visit(pack.id[i], pack.kind, pack.pose(i));
        }
    }
}
