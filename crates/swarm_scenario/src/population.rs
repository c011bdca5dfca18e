//! Benchmark populations: random 2a and 2b vehicles on the seed's light or among K lights.
//! `swarm bench` and the criterion benches of `crates/swarm_bench` measure these same worlds.

use crate::{KindPreset, agent_rng, preset};
use glam::DVec2;
use rand::RngExt;
use swarm_core::{
    AgentBody, Boundary, FieldShape, KindIndex, MutualSettings, NoiseSettings, Pose, Precision,
    SimConfig, SimState, Simulation, Source, Sources, VehicleKinds, WorldBounds,
};

/// The configuration of [`vehicle_world`]: 2a and 2b kinds in the seed's 2 × 2 world with
/// edge rule `boundary`; for `sources` = 1 under the seed's light, otherwise among that many
/// Gaussian lights of width comparable to the seed scenarios at random positions, whose
/// amplitudes sum to 1.
pub fn vehicle_config(sources: u32, boundary: Boundary, precision: Precision) -> SimConfig {
    let kind = |name: &str| match preset(name) {
        Some(KindPreset::Vehicle(p)) => p,
        _ => unreachable!("2a and 2b are vehicle presets"),
    };
    let mut rng = agent_rng(0x0053_5741_524d, u64::MAX);
    let sources: Vec<Source> = if sources == 1 {
        vec![Source::light(
            DVec2::ONE,
            1.0,
            FieldShape::Gaussian { sigma: 0.1 },
        )]
    } else {
        (0..sources)
            .map(|_| {
                let p = DVec2::new(rng.random::<f64>() * 2.0, rng.random::<f64>() * 2.0);
                Source::light(
                    p,
                    1.0 / f64::from(sources),
                    FieldShape::Gaussian { sigma: 4.0 },
                )
            })
            .collect()
    };
    SimConfig {
        bounds: WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(2.0),
            boundary,
        },
        sources: Sources(sources),
        kinds: VehicleKinds(vec![kind("2a"), kind("2b")]),
        mutual: MutualSettings::default(),
        noise: NoiseSettings::default(),
        precision,
        bodies: Default::default(),
    }
}

/// Vehicle `id` of the bench worlds: kind 2a for even ids, 2b for odd, at a random pose
/// drawn from its own stream.
pub fn vehicle(id: u64) -> (AgentBody, Pose) {
    let mut r = agent_rng(1, id);
    let pose = Pose {
        position: DVec2::new(r.random::<f64>() * 2.0, r.random::<f64>() * 2.0),
        heading: r.random::<f64>() * std::f64::consts::TAU,
    };
    (AgentBody::Vehicle(KindIndex((id % 2) as u16)), pose)
}

/// `agents` vehicles ([`vehicle`]) in [`vehicle_config`]'s world, as data.
pub fn vehicle_world(
    agents: u64,
    sources: u32,
    boundary: Boundary,
    precision: Precision,
) -> (SimConfig, SimState) {
    let config = vehicle_config(sources, boundary, precision);
    (config, SimState::numbered(0, (0..agents).map(vehicle)))
}

/// [`vehicle_world`], built without holding the agents in a `Vec`.
pub fn vehicle_sim(
    agents: u64,
    sources: u32,
    boundary: Boundary,
    precision: Precision,
) -> Simulation {
    let config = vehicle_config(sources, boundary, precision);
    Simulation::from_fn(config, agents as usize, |i| vehicle(i as u64))
}

/// [`vehicle_world`] with the seed's light on a torus (so no vehicle leaves however long a
/// bench runs), built.
pub fn seed_world(n: u64) -> Simulation {
    vehicle_sim(n, 1, Boundary::Torus, Precision::F64)
}
