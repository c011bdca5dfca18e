//! The simulation core of swarm: Braitenberg vehicles as an ECS.
//!
//! Two engines step the same model ([`Engine`]). On the general systems, vehicles are
//! entities with a [`Pose`], a [`KindIndex`] into the shared [`VehicleKinds`],
//! [`SensorReadings`] and [`WheelSpeeds`], and each tick runs the systems of [`SimSystems`]
//! in order: sense, act, integrate, wrap. The packed engine ([`packed`]) holds vehicles 64 to
//! an entity and runs the same phases pack by pack with vectorised maths ([`lanes`]), in f64
//! or f32; it covers every scenario without noise, moving sources and gradient followers,
//! including swarms that sense the sources they carry. The crate does no IO; [`SimState`] is the whole dynamic state as
//! plain data, for checkpoints and tests.
//!
//! | module | concept |
//! |---|---|
//! | `components` | per-agent data |
//! | `resources` | world bounds, sources, vehicle kinds, clock |
//! | `field` | source shapes and their gradients |
//! | `sensing`, `motors`, `kinematics`, `wrap` | the systems of one tick |
//! | `schedule` | the ordered system sets |
//! | `packed`, `lanes` | the packed engine and its reproducible vector maths |
//! | `sim` | the [`Simulation`] wrapper, engine choice, snapshot and restore |

mod components;
mod field;
mod kinematics;
pub mod lanes;
mod motors;
mod mutual;
mod noise;
pub mod packed;
mod parallel;
mod resources;
mod schedule;
mod sensing;
mod sim;
mod wrap;

pub use components::{
    AgentId, GradientFollower, HeadingTrig, KindIndex, MAX_SENSORS, N_MOTORS, Pose, SensorReadings,
    Vehicle, WheelSpeeds,
};
pub use field::{FieldShape, Modality, Motion, Source, nearest_source_distance};
pub use kinematics::{follow_gradient, integrate_kinematics, integrate_pose};
pub use lanes::SimdPath;
pub use motors::{drive_motors, motor_drive};
pub use mutual::{
    EmissionGroup, Emitter, GRID_THRESHOLD, GaussianGrid, MutualField, rebuild_mutual_field,
};
pub use noise::normal;
pub use packed::Precision;
pub use parallel::{PACKED_PARALLEL_THRESHOLD, PARALLEL_THRESHOLD, Parallelism, init_compute_pool};
pub use resources::{
    ActiveSources, Connection, Emission, MutualMethod, MutualSettings, NoiseSettings, Response,
    SensorSpec, SimClock, Sources, VehicleKinds, VehicleParams, WorldBounds,
};
pub use schedule::{SimSystems, build_schedule};
pub use sensing::{
    body_to_world, body_to_world_with, field_at, field_of, sense_light, update_sources,
};
pub use sim::{AgentBody, AgentState, Engine, SimConfig, SimState, Simulation};
pub use wrap::{Boundary, apply_boundary, wrap_positions};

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
        AgentBody, AgentState, Boundary, Connection, FieldShape, KindIndex, Modality,
        MutualSettings, NoiseSettings, Pose, Precision, Response, SimConfig, SimState, Simulation,
        Source, Sources, VehicleKinds, VehicleParams, WorldBounds,
    };
}
