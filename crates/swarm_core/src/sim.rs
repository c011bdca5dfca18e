//! The simulation: a world of agents, its schedule, and its state as plain data.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{
    AgentId, GradientFollower, KindIndex, Pose, SensorReadings, Vehicle, WheelSpeeds,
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
    /// Its last readings (vehicles only; zero otherwise).
    pub readings: SensorReadings,
    /// Its last wheel speeds (vehicles only; zero otherwise).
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
}

impl Simulation {
    /// Builds the world from a configuration and a state.
    pub fn new(config: SimConfig, state: SimState) -> Self {
        // Parallel systems need the compute pool; one sized to the machine is made if the
        // caller has not sized it already.
        bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
        let mut world = World::new();
        let n_agents = state.agents.len();
        world.insert_resource(config.bounds);
        world.insert_resource(crate::resources::ActiveSources(config.sources.0.clone()));
        world.insert_resource(config.sources);
        world.insert_resource(crate::mutual::MutualField::new(config.mutual));
        world.insert_resource(config.noise);
        world.insert_resource(config.kinds);
        world.insert_resource(SimClock { step: state.step });
        world.insert_resource(Parallelism::for_agents(n_agents));
        let mut vehicles = Vec::new();
        let mut followers = Vec::new();
        for (idx, agent) in state.agents.into_iter().enumerate() {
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
        Simulation {
            world,
            schedule: build_schedule(),
            n_agents,
        }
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
        }
    }

    /// Writes every agent's pose into `out`, indexed by agent id.
    pub fn poses_into(&mut self, out: &mut Vec<Pose>) {
        out.clear();
        out.resize(self.n_agents, Pose::default());
        let mut query = self.world.query::<(&AgentId, &Pose)>();
        for (id, pose) in query.iter(&self.world) {
            out[id.0 as usize] = *pose;
        }
    }

    /// Every agent's pose, indexed by agent id.
    pub fn poses(&mut self) -> Vec<Pose> {
        let mut out = Vec::new();
        self.poses_into(&mut out);
        out
    }

    /// The whole dynamic state, as plain data.
    pub fn snapshot(&mut self) -> SimState {
        let blank = AgentState::new(AgentBody::Vehicle(KindIndex(0)), Pose::default());
        let mut agents = vec![blank; self.n_agents];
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
