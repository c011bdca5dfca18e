//! The packed engine's precisions and SIMD paths: f32 against f64 within the documented
//! bounds, every SIMD path bit for bit, and the packed engine against the general systems.

use swarm_bench::vehicle_world;
use swarm_core::{Boundary, Engine, Pose, Precision, SimdPath, Simulation};

use crate::util::{TempDir, load_scenario, scenario, stderr, swarm, swarm_ok};

/// The largest coordinate or heading difference between two pose lists; on a torus of side
/// `period` coordinates are compared across the seam.
fn deviation(a: &[Pose], b: &[Pose], period: Option<f64>) -> f64 {
    let d = |u: f64, v: f64| {
        let e = (u - v).abs();
        period.map_or(e, |p| e.min(p - e))
    };
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            d(p.position.x, q.position.x)
                .max(d(p.position.y, q.position.y))
                .max((p.heading - q.heading).abs())
        })
        .fold(0.0, f64::max)
}

/// The torus period of a square world, for [`deviation`].
fn period(config: &swarm_core::SimConfig) -> Option<f64> {
    let b = config.bounds;
    assert_eq!(b.size().x, b.size().y);
    (b.boundary == Boundary::Torus).then_some(b.size().x)
}

/// Per-vehicle deviations of f32 from f64 on 2,000 random 2a/2b vehicles among `sources`
/// lights on a torus: (largest one-step error over 100 steps, each step started from the same
/// f32-exact state in both precisions; the deviation of every vehicle after 100 steps).
fn f32_errors(sources: u32) -> (f64, Vec<f64>) {
    let (config, state) = vehicle_world(2_000, sources, Boundary::Torus, Precision::F64);
    let mut c32 = config.clone();
    c32.precision = Precision::F32;
    let mut wide = Simulation::new(config.clone(), state.clone());
    let mut narrow = Simulation::new(c32, state);
    assert_eq!(narrow.engine(), Engine::Packed(Precision::F32));
    let mut one_step: f64 = 0.0;
    for _ in 0..100 {
        let mut reference = Simulation::new(config.clone(), narrow.snapshot());
        reference.tick();
        wide.tick();
        narrow.tick();
        one_step = one_step.max(deviation(&narrow.poses(), &reference.poses(), Some(2.0)));
    }
    let (a, b) = (narrow.poses(), wide.poses());
    let mut each: Vec<f64> = (0..a.len())
        .map(|i| deviation(&a[i..=i], &b[i..=i], Some(2.0)))
        .collect();
    each.sort_by(f64::total_cmp);
    (one_step, each)
}

#[test]
fn f32_tracks_f64_within_the_documented_bounds() {
    // One step: a few f32 ulps of the largest coordinate or heading.
    for sources in [1, 16] {
        let (one, each) = f32_errors(sources);
        let (median, p90) = (each[each.len() / 2], each[each.len() * 9 / 10]);
        eprintln!(
            "{sources} sources: one step {one:e}; after 100 steps median {median:e}, 90th percentile {p90:e}"
        );
        assert!(one <= 1e-5, "{sources} sources: one step {one:e}");
        assert!(
            median <= 1e-3,
            "{sources} sources: median after 100 steps {median:e}"
        );
    }
    // The seed's single vehicles over their 100 steps, in which a difference grows about
    // 1e5-fold (packed f64 and the general systems start 1e-16 apart and end 1e-11 apart).
    for name in ["seed_2a", "seed_2b"] {
        let s = load_scenario(name);
        let mut c32 = s.config.clone();
        c32.precision = Precision::F32;
        let mut wide = Simulation::new(s.config.clone(), s.initial_state());
        let mut narrow = Simulation::new(c32, s.initial_state());
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            wide.tick();
            narrow.tick();
            worst = worst.max(deviation(&narrow.poses(), &wide.poses(), None));
        }
        eprintln!("{name}: f32 against f64 over 100 steps {worst:e}");
        assert!(worst <= 1e-2, "{name}: {worst:e}");
    }
}

/// The packed engine and the general systems take the same step from the same state (they
/// differ only in the last bits of exp and sin_cos), for every scenario the packed engine
/// runs; over 100 steps the seed's vehicles stay within 1e-9 of each other. Swarms near
/// sharp lights are chaotic (a difference grows about 2.5 times a step), so over many steps
/// they are compared statistically by the behaviour tests instead.
#[test]
fn packed_engine_agrees_with_the_general_systems() {
    let mut names: Vec<String> = std::fs::read_dir(crate::util::root().join("scenarios"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".ron").map(str::to_string)
        })
        .collect();
    names.sort();
    let mut checked = 0;
    for name in &names {
        let s = load_scenario(name);
        if s.n_agents > 20_000 {
            continue;
        }
        let mut packed = Simulation::new(s.config.clone(), s.initial_state());
        if !matches!(packed.engine(), Engine::Packed(_)) {
            continue;
        }
        let period = period(&s.config);
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let mut general = Simulation::new_general(s.config.clone(), packed.snapshot());
            general.tick();
            packed.tick();
            worst = worst.max(deviation(&packed.poses(), &general.poses(), period));
        }
        eprintln!("{name}: packed against general, one step {worst:e}");
        assert!(worst <= 1e-12, "{name}: {worst:e}");
        checked += 1;
    }
    assert!(
        checked >= 10,
        "only {checked} scenarios run on the packed engine"
    );
    for name in ["seed_2a", "seed_2b"] {
        let s = load_scenario(name);
        let mut packed = Simulation::new(s.config.clone(), s.initial_state());
        let mut general = Simulation::new_general(s.config.clone(), s.initial_state());
        packed.run(100);
        general.run(100);
        let worst = deviation(&packed.poses(), &general.poses(), None);
        eprintln!("{name}: packed against general, 100 steps {worst:e}");
        assert!(worst <= 1e-9, "{name}: {worst:e}");
    }
}

#[test]
fn every_simd_path_gives_the_same_bits() {
    let paths = SimdPath::supported();
    eprintln!("paths: {paths:?}");
    for precision in [Precision::F64, Precision::F32] {
        for boundary in [Boundary::SeedJump, Boundary::Torus, Boundary::Reflect] {
            let (config, state) = vehicle_world(1_000, 16, boundary, precision);
            let mut runs = Vec::new();
            for &path in &paths {
                let mut sim = Simulation::new(config.clone(), state.clone());
                sim.set_simd_path(path).unwrap();
                sim.run(200);
                let bits: Vec<[u64; 3]> = sim
                    .poses()
                    .iter()
                    .map(|p| [p.position.x, p.position.y, p.heading].map(f64::to_bits))
                    .collect();
                runs.push(bits);
            }
            for (path, bits) in paths.iter().zip(&runs) {
                assert!(
                    bits == &runs[0],
                    "{path:?} {precision:?} {boundary:?} differs"
                );
            }
        }
    }
}

/// `swarm run --simd P` for every path this CPU runs: the same trajectory bytes, and
/// `run.json` names the path, the engine and the precision.
#[test]
fn run_records_its_path_and_every_path_writes_the_same_trajectory() {
    let dir = TempDir::new("simd");
    let mut first: Option<Vec<u8>> = None;
    for path in SimdPath::supported() {
        let out = dir.join(path.name());
        swarm_ok([
            "run".as_ref(),
            scenario("swarm_1k.ron").as_os_str(),
            "--steps".as_ref(),
            "50".as_ref(),
            "--simd".as_ref(),
            path.name().as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "-q".as_ref(),
        ]);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        let settings = &manifest["settings"];
        assert_eq!(settings["simd"], path.name());
        assert_eq!(settings["engine"], "packed-f64");
        assert_eq!(settings["precision"], "f64");
        let bytes = std::fs::read(out.join("trajectory.csv")).unwrap();
        match &first {
            None => first = Some(bytes),
            Some(b) => assert!(b == &bytes, "{path:?} wrote a different trajectory"),
        }
    }
}

#[test]
fn a_scenario_selects_f32_and_f32_refuses_what_it_cannot_run() {
    let dir = TempDir::new("f32");
    let out = dir.join("out");
    swarm_ok([
        "run".as_ref(),
        scenario("seed_2b.ron").as_os_str(),
        "--set".as_ref(),
        "precision=F32".as_ref(),
        "--no-frames".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(manifest["settings"]["precision"], "f32");
    assert_eq!(manifest["settings"]["engine"], "packed-f32");
    // Every recorded value is an f32 widened to f64.
    for row in crate::util::read_trajectory(&out.join("trajectory.csv")) {
        for v in [row.x, row.y, row.theta] {
            assert_eq!(f64::from(v as f32), v, "{v} is not an f32");
        }
    }
    for (name, extra, why) in [
        ("zoo", "seed=1", "gradient followers"),
        ("moving_light", "seed=1", "moving"),
        ("kind_2a", "noise=(sensor: 0.01, motor: 0.0)", "noise"),
    ] {
        let res = swarm([
            "validate".as_ref(),
            scenario(&format!("{name}.ron")).as_os_str(),
            "--set".as_ref(),
            "precision=F32".as_ref(),
            "--set".as_ref(),
            extra.as_ref(),
        ]);
        assert_eq!(res.status.code(), Some(2), "{name}");
        let msg = stderr(&res);
        assert!(
            msg.contains("precision") && msg.contains(why),
            "{name}: {msg}"
        );
    }
}

/// The packed engine's parallel and serial loops give the same bits (the thread-count test
/// in `cli.rs` runs scenarios below the packed engine's parallel threshold).
#[test]
fn packed_parallel_and_serial_give_the_same_bits() {
    for precision in [Precision::F64, Precision::F32] {
        let (config, state) = vehicle_world(5_000, 16, Boundary::Torus, precision);
        let poses: Vec<Vec<Pose>> = [false, true]
            .into_iter()
            .map(|parallel| {
                let mut sim = Simulation::new(config.clone(), state.clone());
                sim.set_parallel(parallel);
                sim.run(100);
                sim.poses()
            })
            .collect();
        assert!(poses[0] == poses[1], "{precision:?}");
    }
}

/// A snapshot restores the packed engine bit for bit in both precisions: the restored run
/// recomputes the cached sine and cosine with the same function the kernel used.
#[test]
fn packed_snapshot_restores_bit_for_bit() {
    for precision in [Precision::F64, Precision::F32] {
        for boundary in [Boundary::SeedJump, Boundary::Reflect] {
            let (config, state) = vehicle_world(1_000, 4, boundary, precision);
            let mut straight = Simulation::new(config.clone(), state.clone());
            straight.run(100);
            let mut first = Simulation::new(config.clone(), state);
            first.run(50);
            let mut resumed = Simulation::restore(config.clone(), first.snapshot());
            resumed.run(50);
            assert_eq!(resumed.step(), 100);
            assert!(
                resumed.poses() == straight.poses(),
                "{precision:?} {boundary:?}"
            );
        }
    }
}
