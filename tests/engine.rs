//! The engine's invariants: determinism goldens for every scenario on every SIMD path, fused
//! and split, serial and parallel; agreement with the scalar oracle; exact restores.

use std::collections::BTreeMap;

use swarm_core::{
    AgentBody, AgentId, Boundary, MutualMethod, Parallelism, Pose, Precision, SimConfig, SimState,
    Simulation,
};
use swarm_scenario::{Limits, RawScenario, Scenario, parse_scenario, validate};

use crate::precision::{deviation, simd_paths};
use crate::util::root;

/// Every scenario file, by name.
fn scenario_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(root().join("scenarios"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".ron").map(str::to_string)
        })
        .collect();
    names.sort();
    names
}

/// `scenarios/<name>.ron` with every group cut to at most `cap` vehicles, so that a test
/// steps every file quickly.
fn capped(name: &str, cap: u64) -> Scenario {
    let path = root().join("scenarios").join(format!("{name}.ron"));
    let mut raw: RawScenario = parse_scenario(&path, &std::fs::read(&path).unwrap()).unwrap();
    for v in &mut raw.vehicles {
        if let Some(c) = &mut v.count {
            *c = (*c).min(cap);
        }
    }
    validate(&path, raw, Limits::default()).unwrap()
}

/// FNV-1a over every agent's id and pose bits, in id order.
fn hash(poses: &[Pose]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (id, p) in poses.iter().enumerate() {
        for word in [
            id as u64,
            p.position.x.to_bits(),
            p.position.y.to_bits(),
            p.heading.to_bits(),
        ] {
            for byte in word.to_le_bytes() {
                h = (h ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    format!("{h:016x}")
}

const GOLDEN_STEPS: u64 = 40;
const GOLDEN_CAP: u64 = 2_500;

/// Every scenario file (groups cut to 2,500), 40 steps, in f64 and f32: the hash of the
/// poses is the one committed in `tests/data/determinism.txt` on every SIMD path, with the
/// phases fused and split, and serial and on the task pool. `SWARM_UPDATE_GOLDENS=1` writes
/// the file anew; review its diff.
#[test]
fn every_scenario_matches_its_determinism_golden_on_every_path_mode_and_split() {
    let golden_path = root().join("tests/data/determinism.txt");
    let mut got = BTreeMap::new();
    let paths = simd_paths();
    for name in scenario_names() {
        let s = capped(&name, GOLDEN_CAP);
        for precision in [Precision::F64, Precision::F32] {
            let mut config = s.config.clone();
            config.precision = precision;
            let mut hashes = Vec::new();
            for &path in &paths {
                for split in [false, true] {
                    for par in [Parallelism::Serial, Parallelism::Parallel] {
                        let mut sim = Simulation::new(config.clone(), s.initial_state());
                        sim.set_simd_path(path);
                        sim.set_parallelism(par);
                        if split {
                            sim.split_phases();
                        }
                        sim.run(GOLDEN_STEPS);
                        hashes.push((
                            format!("{path:?} split {split} {par:?}"),
                            hash(&sim.poses()),
                        ));
                    }
                }
            }
            let first = hashes[0].1.clone();
            for (how, h) in &hashes {
                assert_eq!(h, &first, "{name} {precision:?}: {how} differs");
            }
            got.insert(format!("{name} {}", precision.name()), first);
        }
    }
    let text: String = got.iter().map(|(k, v)| format!("{k} {v}\n")).collect();
    if std::env::var_os("SWARM_UPDATE_GOLDENS").is_some() {
        std::fs::write(&golden_path, &text).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&golden_path).unwrap_or_default();
    assert_eq!(
        text, want,
        "the determinism goldens changed; if that is intended, run with SWARM_UPDATE_GOLDENS=1 and review the diff"
    );
}

/// From the engine's own state at every step, one step of the engine and one of the scalar
/// oracle agree to rounding, for every scenario (groups cut to 300, carried sources summed
/// exactly), over 30 steps.
#[test]
fn the_engine_agrees_with_the_scalar_oracle_on_every_scenario() {
    for name in scenario_names() {
        let s = capped(&name, 300);
        let mut config: SimConfig = s.config.clone();
        if config.has_bodies() {
            // The oracle has no bodies; tests/bodies.rs checks contacts, obstacles,
            // proximity and shadows against brute-force computations of their own.
            eprintln!("{name}: bodies, not in the oracle");
            continue;
        }
        config.mutual.method = MutualMethod::Exact;
        let period = (config.bounds.boundary == Boundary::Torus).then_some(config.bounds.size().x);
        let mut sim = Simulation::new(config.clone(), s.initial_state());
        let mut worst: f64 = 0.0;
        for _ in 0..30 {
            let expected = crate::oracle::step(&config, &sim.snapshot());
            sim.tick();
            let poses: Vec<Pose> = expected.agents.iter().map(|a| a.pose).collect();
            worst = worst.max(deviation(&sim.poses(), &poses, period));
        }
        eprintln!("{name}: engine against the oracle, one step {worst:e}");
        assert!(worst <= 1e-13, "{name}: {worst:e}");
    }
}

/// With readings and wheel speeds kept, the fused and the split phases leave the same
/// readings and wheels too, not only the same poses, with noise and carried sources.
#[test]
fn fused_and_split_phases_leave_the_same_readings_and_wheels() {
    for name in ["zoo", "chase", "flock_10k"] {
        let s = capped(name, 3_000);
        for precision in [Precision::F64, Precision::F32] {
            let mut config = s.config.clone();
            config.precision = precision;
            config.noise.sensor = 0.01;
            config.noise.motor = 0.01;
            let run = |split: bool| {
                let mut sim = Simulation::new(config.clone(), s.initial_state());
                sim.keep_signals();
                if split {
                    sim.split_phases();
                }
                sim.run(25);
                let signals = signals(&mut sim, precision);
                (sim.poses(), signals)
            };
            let (fused, split) = (run(false), run(true));
            assert!(
                fused.1.iter().any(|r| r.iter().any(|v| *v != 0.0)),
                "{name}"
            );
            assert!(fused == split, "{name} {precision:?}");
        }
    }
}

/// Noise is added by the same arithmetic that runs without it: noise far below the last bit
/// of every reading and wheel speed (1e-300 in f64, 1e-30 in f32) leaves every scenario's
/// poses bit for bit as they are without noise, while noise of 1e-3 moves them wherever there
/// is a wheeled vehicle (gradient followers have no noisy channel).
#[test]
fn vanishing_noise_changes_no_bits() {
    for name in scenario_names() {
        let s = capped(&name, 500);
        if s.config.noise.sensor > 0.0 || s.config.noise.motor > 0.0 {
            continue;
        }
        let wheeled = s
            .initial_state()
            .agents
            .iter()
            .any(|a| matches!(a.body, swarm_core::AgentBody::Vehicle(_)));
        for (precision, tiny) in [(Precision::F64, 1e-300), (Precision::F32, 1e-30)] {
            let run = |amplitude: f64| {
                let mut config = s.config.clone();
                config.precision = precision;
                config.noise.sensor = amplitude;
                config.noise.motor = amplitude;
                let mut sim = Simulation::new(config, s.initial_state());
                sim.run(30);
                sim.poses()
            };
            let quiet = run(0.0);
            assert!(
                run(tiny) == quiet,
                "{name} {precision:?}: noise {tiny:e} moved a vehicle"
            );
            assert_eq!(
                run(1e-3) != quiet,
                wheeled,
                "{name} {precision:?}: noise 1e-3 should move exactly the wheeled vehicles"
            );
        }
    }
}

/// Every vehicle's readings (two sensors) and wheel speeds as last written, in id order.
fn signals(sim: &mut Simulation, precision: Precision) -> Vec<[f64; 4]> {
    use swarm_core::{Real, SensorReadings, WheelSpeeds};
    fn collect<F: Real>(sim: &mut Simulation) -> Vec<[f64; 4]> {
        let world = sim.world_mut();
        let mut q = world.query::<(&AgentId, &SensorReadings<F, 2>, &WheelSpeeds<F>)>();
        let mut rows: Vec<(AgentId, [f64; 4])> = q
            .iter(world)
            .map(|(id, r, w)| {
                let v = [r.0[0], r.0[1], w.0[0], w.0[1]].map(|x| x.to_f64());
                (*id, v)
            })
            .collect();
        rows.sort_by_key(|(id, _)| *id);
        rows.into_iter().map(|(_, v)| v).collect()
    }
    swarm_core::with_precision!(precision, F => collect::<F>(sim))
}

/// A snapshot taken mid-run restores bit for bit, in both precisions, with noise, moving and
/// switching sources, point agents and carried sources (grid and exact).
#[test]
fn snapshots_restore_bit_for_bit() {
    for name in [
        "zoo",
        "moving_light",
        "chase",
        "mutual_100k",
        "vehicles_as_data",
    ] {
        let s = capped(name, 6_000);
        for precision in [Precision::F64, Precision::F32] {
            let mut config = s.config.clone();
            config.precision = precision;
            let mut straight = Simulation::new(config.clone(), s.initial_state());
            straight.run(60);
            let mut first = Simulation::new(config.clone(), s.initial_state());
            first.run(25);
            let state: SimState = first.snapshot();
            let mut resumed = Simulation::new(config.clone(), state);
            resumed.run(35);
            assert_eq!(resumed.step(), 60);
            assert!(
                resumed.poses() == straight.poses(),
                "{name} {precision:?} differs after a restore"
            );
        }
    }
}

/// A point agent climbs the field of the sources that shine now, where they are now. A new
/// user tried: a follower at (1, 1), a source at (1.5, 1) that shines only from step 1000, one
/// at (0.5, 1) always; it must move left from the start, and the late source must pull it
/// right once it shines.
#[test]
fn issue_12_gradient_followers_climb_only_the_sources_that_shine() {
    let text = r#"(steps: 1200, seed: 0,
        world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Open),
        sources: [
            (position: (x: 1.5, y: 1.0), field: Gaussian(sigma: 2.0), active: (from: 1000)),
            (position: (x: 0.5, y: 1.0), field: Gaussian(sigma: 2.0)),
        ],
        vehicles: [(kind: "gradient", pose: (x: 1.0, y: 1.0, theta: 0.0))])"#;
    let s = crate::util::scenario_from_text("issue_12.ron", text);
    for precision in [Precision::F64, Precision::F32] {
        let mut config = s.config.clone();
        config.precision = precision;
        let mut sim = Simulation::new(config, s.initial_state());
        let mut xs = vec![sim.poses()[0].position.x];
        for _ in 0..1200 {
            sim.tick();
            xs.push(sim.poses()[0].position.x);
        }
        assert!(
            xs.windows(2).take(50).all(|w| w[1] < w[0]),
            "{precision:?}: {:?}",
            &xs[..5]
        );
        assert!(
            xs[999] < 0.6,
            "{precision:?}: it should have nearly reached 0.5, is at {}",
            xs[999]
        );
        // Once the second source shines, the follower, now near the first, is pulled right.
        assert!(
            xs[1001] > xs[1000],
            "{precision:?}: {} -> {}",
            xs[1000],
            xs[1001]
        );
        assert!(matches!(
            sim.snapshot().agents[0].body,
            AgentBody::Gradient(_)
        ));
    }
}
