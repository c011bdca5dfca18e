//! Spawning and despawning from a system: every vehicle that reaches a light is taken away,
//! and a new one of its kind enters at the left edge of the world.
//!
//! `cargo run --example recycle`
//!
//! The system runs in `SimSystems::Boundary`, after the vehicles have moved, and changes the
//! population through commands, which the schedule applies at the end of the tick. New
//! vehicles get ids that were never used; outputs stay in id order; and because the system
//! visits vehicles in the tables' own (deterministic) order and draws nothing at random, the
//! run is the same on one thread and on the task pool.

use bevy_ecs::prelude::*;
use glam::DVec2;
use swarm_core::prelude::*;
use swarm_core::{Parallelism, SimClock, SpawnAgent, splitmix64, with_precision};

/// The lights of `scenarios/swarm_1k.ron`.
const LIGHTS: [DVec2; 3] = [
    DVec2::new(0.6, 0.6),
    DVec2::new(1.4, 0.8),
    DVec2::new(1.0, 1.5),
];

/// How many vehicles reached a light, so far.
#[derive(Resource, Default)]
struct Arrivals(u64);

fn recycle<F: Real>(
    mut commands: Commands,
    clock: Res<SimClock>,
    mut arrivals: ResMut<Arrivals>,
    vehicles: Query<(Entity, &AgentId, &KindIndex, &Position<F>)>,
) {
    for (entity, id, kind, p) in &vehicles {
        let at = DVec2::new(p.x.to_f64(), p.y.to_f64());
        if LIGHTS.iter().any(|l| l.distance(at) < 0.05) {
            arrivals.0 += 1;
            commands.entity(entity).despawn();
            // A height drawn from the old id and the step: deterministic, whatever the order.
            let u = (splitmix64(u64::from(id.0) ^ clock.step.rotate_left(32)) >> 11) as f64;
            let pose = Pose {
                position: DVec2::new(0.0, 2.0 * u / (1u64 << 53) as f64),
                heading: 0.0,
            };
            commands.queue(SpawnAgent::new(AgentBody::Vehicle(*kind), pose));
        }
    }
}

fn run(
    scenario: &swarm_scenario::Scenario,
    parallelism: Parallelism,
    steps: u64,
) -> (SimState, u64) {
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    sim.set_parallelism(parallelism);
    sim.world_mut().insert_resource(Arrivals::default());
    with_precision!(sim.precision(), F => sim.add_systems(SimSystems::Boundary, recycle::<F>));
    sim.run(steps);
    let arrivals = sim.world().resource::<Arrivals>().0;
    (sim.snapshot(), arrivals)
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/swarm_1k.ron");
    let (_, scenario) = swarm_scenario::load(&path, &[], swarm_scenario::Limits::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let steps = 600;
    let (serial, arrivals) = run(&scenario, Parallelism::Serial, steps);
    let (parallel, _) = run(&scenario, Parallelism::Parallel, steps);
    let newest = serial.agents.iter().map(|a| a.id.0).max().unwrap_or(0);
    println!(
        "{steps} steps: {arrivals} vehicles reached a light and were replaced; {} vehicles now, ids up to {newest}, the next id {}; serial and parallel runs {}",
        serial.agents.len(),
        serial.next_id,
        if serial == parallel {
            "identical"
        } else {
            "DIFFERENT"
        }
    );
    assert!(arrivals > 0, "no vehicle reached a light");
    assert_eq!(serial.agents.len() as u64, scenario.n_agents);
    assert_eq!(u64::from(serial.next_id), scenario.n_agents + arrivals);
    assert!(serial.agents.windows(2).all(|w| w[0].id < w[1].id));
    assert!(serial == parallel, "the run depends on the thread count");
}
