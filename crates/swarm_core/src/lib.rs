//! The simulation core of swarm: Braitenberg vehicles as an ECS.
//!
//! Every vehicle, point agent and stimulus source is a `bevy_ecs` entity. A vehicle's state is
//! its components ([`Position`], [`Heading`], [`HeadingTrig`], and this tick's
//! [`SensorReadings`] and [`WheelSpeeds`]), generic over the working precision ([`Real`]:
//! `f64` or `f32`); its body and wiring are data, shared by its kind ([`KindIndex`] into
//! [`VehicleKinds`]). A tick runs the ordered sets of [`SimSystems`]: stimuli, sense, act,
//! integrate, boundary; an extract schedule copies what outputs need. Each phase is written
//! once, over chunks of 64 vehicles' columns, with swarm's own reproducible vector maths
//! ([`lanes`]), so every SIMD path, thread count and resumed run gives the same bits.
//!
//! The crate does no IO; [`SimState`] is the whole dynamic state as plain data, for
//! checkpoints and tests.
//!
//! # Extending
//!
//! [`Simulation::add_systems`] adds systems of your own to any set, [`Simulation::insert`]
//! adds components to chosen vehicles, and [`Simulation::spawn`], [`Simulation::despawn`] and
//! the [`SpawnAgent`] command change the population between ticks:
//!
//! ```
//! use bevy_ecs::prelude::*;
//! use glam::DVec2;
//! use swarm_core::prelude::*;
//!
//! /// Stops every vehicle that carries it.
//! #[derive(Component, Clone)]
//! struct Brake;
//!
//! fn brake<F: Real>(mut wheels: Query<&mut WheelSpeeds<F>, With<Brake>>) {
//!     for mut w in &mut wheels {
//!         w.0 = [F::ZERO; 2];
//!     }
//! }
//!
//! let mut kind = VehicleParams::seed_body("2b");
//! kind.connections = vec![
//!     Connection { sensor: 1, motor: 0, weight: 1.0, response: Response::Linear },
//!     Connection { sensor: 0, motor: 1, weight: 1.0, response: Response::Linear },
//! ];
//! let config = SimConfig {
//!     bounds: WorldBounds { min: DVec2::ZERO, max: DVec2::splat(2.0), boundary: Boundary::Torus },
//!     sources: Sources(vec![Source::light(DVec2::ONE, 1.0, FieldShape::Gaussian { sigma: 0.1 })]),
//!     kinds: VehicleKinds(vec![kind]),
//!     mutual: MutualSettings::default(),
//!     noise: NoiseSettings::default(),
//!     precision: Precision::F32,
//!     bodies: Default::default(),
//! };
//! let start = |x| (AgentBody::Vehicle(KindIndex(0)), Pose { position: DVec2::new(x, 0.5), heading: 0.0 });
//! let mut sim = Simulation::new(config, SimState::numbered(0, [start(0.5), start(1.5)]));
//! swarm_core::with_precision!(sim.precision(), F => sim.add_systems(SimSystems::Act, brake::<F>));
//! sim.insert([AgentId(1)], Brake);
//! sim.run(10);
//! let poses = sim.poses();
//! assert_ne!(poses[0].position, DVec2::new(0.5, 0.5));
//! assert_eq!(poses[1].position, DVec2::new(1.5, 0.5));
//! ```
//!
//! | module | concept |
//! |---|---|
//! | `components` | per-entity data |
//! | `config` | the simulation's fixed description as plain data |
//! | `bounds`, `field` | the world's edge rules; sources, their shapes and motion |
//! | `model` | the configuration in the working precision; this step's field |
//! | `phases` | the vehicle phases, written once, and the systems that run them |
//! | `mutual` | the field of the sources vehicles carry, exact or from a grid |
//! | `noise` | counter-based sensor and motor noise |
//! | `schedule` | the ordered system sets and schedules |
//! | `extract` | the agents copied out for outputs |
//! | `sim` | [`Simulation`]: build, extend, step, snapshot |
//! | [`lanes`] | reproducible vector maths and SIMD dispatch |

#![deny(unsafe_code)]

mod bodies;
mod bounds;
mod components;
mod config;
mod delay;
mod extract;
mod field;
pub mod lanes;
mod model;
mod mutual;
mod noise;
mod obstacles;
mod parallel;
mod phases;
mod schedule;
mod sim;

pub use bodies::{
    BodyModel, ContactCounts, IndexWanted, NeighbourIndex, Obstacle, ObstacleId, Overlaps,
    measure_overlaps,
};
pub use bounds::{Boundary, WorldBounds};
pub use components::{
    ActiveWindow, AgentId, GradientFollower, Heading, HeadingTrig, KindIndex, MAX_SENSORS,
    N_MOTORS, Pose, Position, SensorReadings, SourceField, SourceId, WheelSpeeds,
};
pub use components::{AgentBody, NextAgentId};
pub use config::{
    BodySettings, Connection, ContactSettings, Controller, Emission, Integrator, MotorLimits,
    MutualMethod, MutualSettings, NoiseDistribution, NoiseSettings, Precision, Proximity, Response,
    SensorSpec, SimClock, SimConfig, Sources, TurnLaw, VehicleKindError, VehicleKinds,
    VehicleParams,
};
pub use delay::{DelayLines, DelayState};
pub use extract::Extracted;
pub use field::{FieldShape, Modality, Motion, Source, field_at, nearest_source_distance};
pub use lanes::{Real, SimdChoice, SimdPath, SimdPathError};
pub use model::{ActiveField, Model};
pub use mutual::{EmissionGroup, Emitter, GRID_THRESHOLD, GaussianGrid, GridCost, MutualField};
pub use noise::{HEADING_PAIR, normal_pair, splitmix64, step_key, uniform_pair};
pub use obstacles::{ObstacleError, ObstacleShape};
pub use parallel::{MUTUAL_PARALLEL_THRESHOLD, PARALLEL_THRESHOLD, Parallelism, init_compute_pool};
pub use phases::{KeepSignals, PhaseMode};
pub use schedule::{ExtractSchedule, SimSystems, TickSchedule};
pub use sim::{AgentState, Columns, DriveError, SimBuildError, SimState, Simulation, SpawnAgent};

/// The world position of the body-frame point `body` of a vehicle at `pose` whose heading has
/// sine and cosine `(sin, cos)`: the seed's body transform, by the engine's own arithmetic (for
/// drawing sensors where the simulation senses).
pub fn body_to_world_with(pose: &Pose, (sin, cos): (f64, f64), body: glam::DVec2) -> glam::DVec2 {
    let (x, y) = phases::body_to_world(pose.position.x, pose.position.y, sin, cos, body.x, body.y);
    glam::DVec2::new(x, y)
}

/// Runs `$body` with `$F` the type of precision `$precision` (`f64` or `f32`): the way to add
/// a system generic over [`Real`] for a simulation's precision.
///
/// ```
/// # use swarm_core::{Precision, Real};
/// fn name<F: Real>() -> &'static str { F::NAME }
/// let got = swarm_core::with_precision!(Precision::F32, F => name::<F>());
/// assert_eq!(got, "f32");
/// ```
#[macro_export]
macro_rules! with_precision {
    ($precision:expr, $F:ident => $body:expr) => {
        match $precision {
            $crate::Precision::F64 => {
                type $F = f64;
                $body
            }
            $crate::Precision::F32 => {
                type $F = f32;
                $body
            }
        }
    };
}

/// Helpers for the unit tests.
#[cfg(test)]
pub(crate) mod testing {
    /// The 2 × 2 world of the seed with edge rule `boundary`.
    pub fn world(boundary: crate::Boundary) -> crate::WorldBounds {
        crate::WorldBounds {
            min: glam::DVec2::ZERO,
            max: glam::DVec2::splat(2.0),
            boundary,
        }
    }

    /// Uniform numbers in [0, 1) from a xorshift stream seeded with `seed` (non-zero): fixed
    /// inputs for tests, without a dependency.
    pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}

/// The types most users need.
pub mod prelude {
    pub use crate::{
        AgentBody, AgentId, AgentState, Boundary, Connection, FieldShape, Heading, HeadingTrig,
        KindIndex, Modality, MutualSettings, NoiseSettings, Pose, Position, Precision, Real,
        Response, SensorReadings, SimConfig, SimState, SimSystems, Simulation, Source, Sources,
        SpawnAgent, VehicleKinds, VehicleParams, WheelSpeeds, WorldBounds,
    };
}
