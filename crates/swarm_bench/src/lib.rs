//! Worlds for swarm's benchmarks: random 2a and 2b vehicles on the seed's light.

use glam::DVec2;
use rand::RngExt;
use swarm_core::{
    AgentBody, AgentState, Boundary, FieldShape, KindIndex, MutualSettings, NoiseSettings, Pose,
    SimConfig, SimState, Simulation, Source, Sources, VehicleKinds, WorldBounds,
};
use swarm_scenario::{KindPreset, agent_rng, preset};

/// A simulation of `n` vehicles, half 2a and half 2b, at random poses in the seed's world
/// with its light, on a torus (so no vehicle leaves however long a bench runs).
pub fn seed_world(n: u64) -> Simulation {
    let kind = |name: &str| match preset(name) {
        Some(KindPreset::Vehicle(p)) => p,
        _ => unreachable!("2a and 2b are vehicle presets"),
    };
    let config = SimConfig {
        bounds: WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(2.0),
            boundary: Boundary::Torus,
        },
        sources: Sources(vec![Source::light(
            DVec2::ONE,
            1.0,
            FieldShape::Gaussian { sigma: 0.1 },
        )]),
        kinds: VehicleKinds(vec![kind("2a"), kind("2b")]),
        mutual: MutualSettings::default(),
        noise: NoiseSettings::default(),
    };
    let agents = (0..n)
        .map(|id| {
            let mut r = agent_rng(1, id);
            let pose = Pose {
                position: DVec2::new(r.random::<f64>() * 2.0, r.random::<f64>() * 2.0),
                heading: r.random::<f64>() * std::f64::consts::TAU,
            };
            AgentState::new(AgentBody::Vehicle(KindIndex((id % 2) as u16)), pose)
        })
        .collect();
    Simulation::new(config, SimState { step: 0, agents })
}
