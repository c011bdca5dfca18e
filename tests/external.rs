//! Driving vehicles from outside: `controller: External`, `Simulation::set_drives`,
//! `set_poses` and `columns`, the engine half of the Python package.

use std::path::Path;

use glam::DVec2;
use swarm_core::{AgentBody, AgentId, Controller, DriveError, KindIndex, Pose, Simulation};

use crate::util::{load_scenario, scenario_from_text};

/// Two groups of the seed's 2b body on a torus, the first under `controller: External`.
const MIXED: &str = "(steps: 20, seed: 5,
    world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
    sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 2.0))],
    noise: (sensor: 0.01, motor: 0.02, heading: 0.01),
    vehicles: [(kind: \"2b\", count: 100, controller: External), (kind: \"2b\", count: 100)])";

fn drives_for(n: usize, step: u64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            [
                1.0 + (i as f64 * 0.37 + step as f64).sin(),
                2.0 - (i as f64 * 0.11).cos(),
            ]
        })
        .collect()
}

/// The poses after `steps` ticks with drives set before each, fused or split, in `precision`.
fn run(split: bool, f32: bool, steps: u64) -> Vec<Pose> {
    let s = scenario_from_text("mixed.ron", MIXED);
    let mut config = s.config.clone();
    if f32 {
        config.precision = swarm_core::Precision::F32;
    }
    assert_eq!(config.kinds.0[0].controller, Controller::External);
    assert_eq!(config.kinds.0[1].controller, Controller::Wiring);
    let mut sim = Simulation::new(config, s.initial_state());
    if split {
        sim.split_phases();
    }
    for step in 0..steps {
        assert_eq!(sim.set_drives(&drives_for(200, step)), Ok(100));
        sim.tick();
    }
    sim.poses()
}

#[test]
fn external_drives_give_the_same_bits_fused_and_split() {
    for f32 in [false, true] {
        assert_eq!(run(false, f32, 20), run(true, f32, 20), "f32: {f32}");
    }
}

#[test]
fn external_vehicles_take_the_drives_and_wired_ones_ignore_them() {
    let s = scenario_from_text("mixed.ron", MIXED);
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    sim.keep_signals();
    let mut drives = drives_for(200, 0);
    // Rows of wired vehicles are not used.
    for d in &mut drives[100..] {
        *d = [1e9, -1e9];
    }
    sim.set_drives(&drives).unwrap();
    sim.tick();
    let got = sim.drives();
    assert_eq!(
        &got[..100],
        &drives[..100],
        "set drives are used as they are, noise and all skipped"
    );
    assert!(got[100..].iter().all(|d| d.iter().all(|v| v.abs() < 100.0)));
    // The drives hold until set again.
    sim.tick();
    assert_eq!(&sim.drives()[..100], &drives[..100]);
    // The same scenario run without drives leaves the external vehicles where they stand
    // (heading noise still turns them on the spot).
    let mut still = Simulation::new(s.config.clone(), s.initial_state());
    let start = still.poses();
    still.run(5);
    let position = |p: &[Pose]| p.iter().map(|p| p.position).collect::<Vec<_>>();
    assert_eq!(position(&still.poses()[..100]), position(&start[..100]));
    assert_ne!(position(&still.poses()[100..]), position(&start[100..]));
}

#[test]
fn set_drives_refuses_wrong_rows_and_non_finite_values() {
    let s = scenario_from_text("mixed.ron", MIXED);
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    assert_eq!(
        sim.set_drives(&[[0.0; 2]; 3]),
        Err(DriveError::Rows {
            expected: 200,
            got: 3
        })
    );
    let mut drives = vec![[0.0; 2]; 200];
    drives[7][1] = f64::NAN;
    assert_eq!(
        sim.set_drives(&drives),
        Err(DriveError::NotFinite { row: 7 })
    );
    // After despawns, rows follow the living agents in id order.
    sim.despawn([AgentId(0), AgentId(50)]);
    let mut drives = vec![[0.0; 2]; 198];
    drives[49] = [3.0, 4.0]; // id 51
    sim.keep_signals();
    assert_eq!(sim.set_drives(&drives), Ok(98));
    sim.tick();
    assert_eq!(sim.drives()[49], [3.0, 4.0]);
}

#[test]
fn set_poses_equals_spawning_there() {
    let s = load_scenario("swarm_1k");
    let mut moved = Simulation::new(s.config.clone(), s.initial_state());
    moved.run(7);
    let reseeded = s.with_seed(Path::new("swarm_1k.ron"), 99).unwrap();
    let target = reseeded.initial_state();
    let poses: Vec<(AgentId, Pose)> = target.agents.iter().map(|a| (a.id, a.pose)).collect();
    assert_eq!(moved.set_poses(&poses), 1000);
    let mut fresh = Simulation::new(reseeded.config.clone(), target);
    assert_eq!(moved.poses(), fresh.poses());
    // From the same poses the next steps agree too (the heading's sine and cosine are those
    // a spawn computes), though the clocks differ: the field is static.
    moved.run(5);
    fresh.run(5);
    assert_eq!(moved.poses(), fresh.poses());
}

#[test]
fn with_seed_is_the_seed_override() {
    let s = load_scenario("swarm_1k");
    let text = std::fs::read_to_string(crate::util::scenario("swarm_1k.ron")).unwrap();
    let other = scenario_from_text("swarm_1k.ron", &text.replace("seed: 7", "seed: 12345"));
    let derived = s.with_seed(Path::new("swarm_1k.ron"), 12345).unwrap();
    assert_eq!(derived.config, other.config);
    assert_eq!(derived.initial_state(), other.initial_state());
}

#[test]
fn columns_are_the_extract_in_the_working_precision() {
    for name in ["zoo", "swarm_1k", "seed_gradient"] {
        let s = load_scenario(name);
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        sim.run(3);
        if name == "swarm_1k" {
            sim.despawn([AgentId(3)]);
            sim.spawn(
                AgentBody::Vehicle(KindIndex(1)),
                Pose {
                    position: DVec2::new(0.3, 0.4),
                    heading: 1.0,
                },
            )
            .unwrap();
        }
        let extracted = sim.extract().clone();
        let c = sim.columns::<f64>().unwrap();
        assert!(sim.columns::<f32>().is_none());
        assert_eq!(
            c.id,
            extracted.ids.iter().map(|i| i.0).collect::<Vec<_>>(),
            "{name}"
        );
        for (i, (body, pose)) in extracted.bodies.iter().zip(&extracted.poses).enumerate() {
            let kind = match body {
                AgentBody::Vehicle(k) => i32::from(k.0),
                AgentBody::Gradient(_) => -1,
            };
            assert_eq!(
                (c.kind[i], c.x[i], c.y[i], c.theta[i]),
                (kind, pose.position.x, pose.position.y, pose.heading)
            );
        }
        let n = c.id.len();
        let (mut id, mut kind) = (vec![0; n], vec![0; n]);
        let (mut x, mut y, mut theta) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        assert!(sim.columns_into::<f64>(&mut id, &mut kind, &mut x, &mut y, &mut theta));
        assert_eq!((id, kind, x, y, theta), (c.id, c.kind, c.x, c.y, c.theta));
        let mut short = vec![0.0; n - 1];
        assert!(!sim.columns_into::<f64>(
            &mut vec![0; n],
            &mut vec![0; n],
            &mut short.clone(),
            &mut short.clone(),
            &mut short
        ));
    }
}
