//! The library as others extend it: systems of their own in any set, components on chosen
//! vehicles, agents spawned and despawned between ticks.

use bevy_ecs::prelude::*;
use glam::DVec2;
use swarm_core::{
    AgentBody, AgentId, KindIndex, Parallelism, PhaseMode, Pose, Position, Precision, Real,
    SensorReadings, SimClock, SimSystems, Simulation, SpawnAgent, WheelSpeeds,
};

use crate::util::scenario_from_text;

/// `n` random 2b vehicles around the seed's light on a torus, in `precision`.
fn swarm(n: u64, precision: &str) -> swarm_scenario::Scenario {
    scenario_from_text(
        "swarm.ron",
        &format!(
            r#"(steps: 100, seed: 3,
                world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
                sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 2.0))],
                vehicles: [(kind: "2b", count: {n}), (kind: "2a", count: {n})],
                precision: {precision})"#
        ),
    )
}

fn blind<F: Real>(mut readings: Query<&mut SensorReadings<F, 2>>) {
    for mut r in &mut readings {
        r.0 = [F::ZERO; 2];
    }
}

#[test]
fn a_system_between_sense_and_act_changes_what_act_reads() {
    for precision in ["F64", "F32"] {
        let s = swarm(50, precision);
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        swarm_core::with_precision!(sim.precision(), F => sim.add_systems(SimSystems::Sense, blind::<F>));
        assert_eq!(sim.phase_mode(), PhaseMode::Split);
        let before = sim.poses();
        sim.run(20);
        // Blind vehicles 2a and 2b have no drive at all: nobody moves.
        assert_eq!(sim.poses(), before, "{precision}");
        let mut free = Simulation::new(s.config.clone(), s.initial_state());
        free.run(20);
        assert_ne!(free.poses(), before, "{precision}");
    }
}

fn full_ahead<F: Real>(mut wheels: Query<&mut WheelSpeeds<F>>) {
    for mut w in &mut wheels {
        w.0 = [F::ONE; 2];
    }
}

#[test]
fn a_system_between_act_and_integrate_sets_the_wheels() {
    let s = swarm(20, "F64");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    sim.add_systems(SimSystems::Act, full_ahead::<f64>);
    let before = sim.poses();
    sim.run(10);
    for (a, b) in before.iter().zip(sim.poses()) {
        // Equal wheels: no turn, and 0.005 · (r/D) · 2 = 0.005 a step, straight on.
        assert_eq!(a.heading, b.heading);
        let step = DVec2::new(a.heading.cos(), a.heading.sin()) * 0.05;
        let expected = s.config.bounds.wrap_point(a.position + step);
        assert!((b.position - expected).length() < 1e-12, "{a:?} -> {b:?}");
    }
}

/// The steps the systems of each tick saw on the clock.
#[derive(Resource, Default)]
struct Seen(Vec<(u64, &'static str)>);

#[test]
fn the_clock_advances_inside_the_schedule() {
    let s = swarm(5, "F64");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    sim.world_mut().insert_resource(Seen::default());
    sim.add_systems(
        SimSystems::Stimuli,
        |clock: Res<SimClock>, mut seen: ResMut<Seen>| seen.0.push((clock.step, "stimuli")),
    );
    sim.add_systems(
        SimSystems::Boundary,
        |clock: Res<SimClock>, mut seen: ResMut<Seen>| seen.0.push((clock.step, "boundary")),
    );
    sim.add_systems(
        SimSystems::Extract,
        |clock: Res<SimClock>, mut seen: ResMut<Seen>| seen.0.push((clock.step, "extract")),
    );
    sim.run(2);
    sim.extract();
    assert_eq!(sim.step(), 2);
    assert_eq!(
        sim.world().resource::<Seen>().0,
        [
            (0, "stimuli"),
            (0, "boundary"),
            (1, "stimuli"),
            (1, "boundary"),
            (2, "extract")
        ]
    );
}

#[derive(Component, Clone)]
struct Tag(u8);

#[test]
fn components_go_to_a_group_or_to_chosen_ids() {
    let s = swarm(30, "F32");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    let second = s.entry_ids(1).unwrap();
    assert_eq!(second, 30..60);
    // Each entry's ids and body, and every agent's body, as placing them gives them.
    let placed: Vec<_> = s.initial_state().agents.iter().map(|a| a.body).collect();
    assert_eq!(s.agent_bodies().collect::<Vec<_>>(), placed);
    let entries: Vec<_> = s.entry_agents().collect();
    assert_eq!(entries.len(), 2);
    for (e, (ids, body)) in entries.into_iter().enumerate() {
        assert_eq!(Some(ids.clone()), s.entry_ids(e));
        assert!(
            ids.clone().all(|id| placed[id as usize] == body),
            "entry {e}"
        );
    }
    assert_ne!(placed[0], placed[30], "the test needs entries of two kinds");
    assert_eq!(sim.insert(second.map(AgentId), Tag(1)), 30);
    assert_eq!(
        sim.insert([AgentId(3), AgentId(4), AgentId(999)], Tag(2)),
        2
    );
    let world = sim.world_mut();
    let mut tags: Vec<(u32, u8)> = world
        .query::<(&AgentId, &Tag)>()
        .iter(world)
        .map(|(id, t)| (id.0, t.0))
        .collect();
    tags.sort();
    let mut want: Vec<(u32, u8)> = vec![(3, 2), (4, 2)];
    want.extend((30..60).map(|id| (id, 1)));
    assert_eq!(tags, want);
    // Tagged vehicles now sit in other tables; the run is unchanged by that.
    sim.run(15);
    let mut plain = Simulation::new(s.config.clone(), s.initial_state());
    plain.run(15);
    assert_eq!(sim.poses(), plain.poses());
}

/// Takes away every vehicle that reaches the light and puts a new one of its kind on the
/// left edge, at a height drawn from its id and the step: a deterministic system, run in the
/// table's order.
fn recycle<F: Real>(
    mut commands: Commands,
    clock: Res<SimClock>,
    vehicles: Query<(Entity, &AgentId, &KindIndex, &Position<F>)>,
) {
    for (entity, id, kind, p) in &vehicles {
        let at = DVec2::new(p.x.to_f64(), p.y.to_f64());
        if at.distance(DVec2::ONE) < 0.3 {
            commands.entity(entity).despawn();
            let height = (swarm_core::splitmix64(u64::from(id.0) ^ clock.step) >> 11) as f64
                / (1u64 << 53) as f64;
            let pose = Pose {
                position: DVec2::new(0.0, 2.0 * height),
                heading: 0.0,
            };
            commands.queue(SpawnAgent::new(AgentBody::Vehicle(*kind), pose));
        }
    }
}

#[test]
fn agents_spawned_and_despawned_by_a_system_keep_ids_and_results_independent_of_threads() {
    for precision in ["F64", "F32"] {
        let s = swarm(3_000, precision);
        let run = |parallelism| {
            let mut sim = Simulation::new(s.config.clone(), s.initial_state());
            sim.set_parallelism(parallelism);
            swarm_core::with_precision!(sim.precision(), F => sim.add_systems(SimSystems::Boundary, recycle::<F>));
            sim.run(80);
            sim.snapshot()
        };
        let (serial, parallel) = (run(Parallelism::Serial), run(Parallelism::Parallel));
        assert_eq!(serial, parallel, "{precision}");
        // The population stays the same, new ids follow the old ones, and outputs are in id
        // order.
        assert_eq!(serial.agents.len(), 6_000);
        assert!(serial.next_id > 6_000, "nobody reached the light");
        assert!(serial.agents.windows(2).all(|w| w[0].id < w[1].id));
        assert!(serial.agents.iter().any(|a| a.id.0 >= 6_000));
        assert!(serial.agents.iter().all(|a| a.id.0 < serial.next_id));
    }
}

#[test]
fn agents_spawned_and_despawned_between_ticks_never_reuse_an_id() {
    let s = swarm(10, "F64");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    sim.run(3);
    assert_eq!(sim.despawn([AgentId(0), AgentId(19), AgentId(77)]), 2);
    let pose = Pose {
        position: DVec2::new(0.2, 0.2),
        heading: 1.0,
    };
    let id = sim.spawn(AgentBody::Vehicle(KindIndex(1)), pose).unwrap();
    assert_eq!(id, AgentId(20));
    assert!(sim.spawn(AgentBody::Vehicle(KindIndex(7)), pose).is_err());
    let extracted = sim.extract();
    assert_eq!(extracted.ids.len(), 19);
    assert_eq!(extracted.ids.first(), Some(&AgentId(1)));
    assert_eq!(extracted.ids.last(), Some(&AgentId(20)));
    assert_eq!(extracted.poses.last(), Some(&pose));
    sim.run(3);
    assert_eq!(sim.n_agents(), 19);
    assert_eq!(sim.precision(), Precision::F64);
}
