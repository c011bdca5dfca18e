//! A component and a system of our own: every aggressive vehicle of `scenarios/swarm_1k.ron`
//! carries a battery that drains with its wheel speed, and stops it when it is empty.
//!
//! `cargo run --example battery [-- --precision f32]`
//!
//! The drain runs in `SimSystems::Act`, after the wiring has set the wheels and before the
//! integration moves the bodies, so an empty battery holds its vehicle exactly where it is.

use bevy_ecs::prelude::*;
use swarm_core::prelude::*;
use swarm_core::with_precision;

/// Charge left, in wheel-speed-steps: each step costs |left| + |right| of it.
#[derive(Component, Clone, Copy, Debug)]
struct Battery {
    charge: f64,
}

/// Drains every battery by its vehicle's wheel speeds; an empty one stops the wheels.
fn drain<F: Real>(mut vehicles: Query<(&mut Battery, &mut WheelSpeeds<F>)>) {
    for (mut battery, mut wheels) in &mut vehicles {
        if battery.charge <= 0.0 {
            wheels.0 = [F::ZERO; 2];
            continue;
        }
        let [left, right] = wheels.0.map(|w| w.to_f64());
        battery.charge -= left.abs() + right.abs();
    }
}

fn main() {
    let precision = match std::env::args().skip_while(|a| a != "--precision").nth(1) {
        Some(p) if p == "f32" => "F32",
        _ => "F64",
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/swarm_1k.ron");
    let set = swarm_scenario::Override::parse(&format!("precision={precision}")).unwrap();
    let (_, scenario) = swarm_scenario::load(&path, &[set], swarm_scenario::Limits::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());

    // The first group (the 500 vehicles 2b) gets batteries; the second runs free.
    let charged = scenario
        .entry_ids(0)
        .expect("the scenario has a first group");
    let n_charged = sim.insert(charged.clone().map(AgentId), Battery { charge: 30.0 });
    with_precision!(sim.precision(), F => sim.add_systems(SimSystems::Act, drain::<F>));

    // Run until most batteries are empty, note which are, and run on: those vehicles must
    // not move by a hair, while the free ones go on.
    sim.run(350);
    let empty = empty_batteries(&mut sim);
    let before = sim.poses();
    sim.run(50);
    let after = sim.poses();
    let held = empty.iter().filter(|&&id| after[id] == before[id]).count();
    let free = (0..after.len()).filter(|i| !charged.contains(&(*i as u32)));
    let (free_total, free_moving) = free.fold((0, 0), |(n, m), i| {
        (n + 1, m + usize::from(after[i] != before[i]))
    });
    println!(
        "{n_charged} vehicles with batteries, {} empty after 350 steps, {held} of them held still for the next 50; {free_moving} of {free_total} without batteries moved ({precision})",
        empty.len()
    );
    assert!(empty.len() > n_charged / 2, "too few batteries ran out");
    assert_eq!(held, empty.len(), "a vehicle with an empty battery moved");
    assert!(
        free_moving * 10 > free_total * 9,
        "the free vehicles stopped too"
    );
}

/// The ids of the vehicles whose battery is empty.
fn empty_batteries(sim: &mut Simulation) -> Vec<usize> {
    let world = sim.world_mut();
    let mut empty: Vec<usize> = world
        .query::<(&AgentId, &Battery)>()
        .iter(world)
        .filter(|(_, b)| b.charge <= 0.0)
        .map(|(id, _)| id.0 as usize)
        .collect();
    empty.sort_unstable();
    empty
}
