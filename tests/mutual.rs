//! Swarms that sense themselves: the grid method against the exact sum.

use swarm_core::{MAX_SENSORS, Parallelism, Pose, Precision, Simulation};

/// `n` light-carrying 2b vehicles at random on the 2 × 2 torus, sensed by `method`, with
/// sensor gain `gain` (the kind's own when `None`).
fn carriers(n: u64, method: &str, precision: &str, gain: Option<f64>) -> swarm_scenario::Scenario {
    let gain = gain.map_or(String::new(), |k| format!("gain: {k:?}, "));
    let text = format!(
        r#"(steps: 1, seed: 42,
            world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
            sources: [],
            vehicles: [(kind: "2b", count: {n}, {gain}carries: (amplitude: 1.0, field: Gaussian(sigma: 100.0)))],
            mutual: (method: {method}), precision: {precision})"#
    );
    crate::util::scenario_from_text("mutual.ron", &text)
}

/// The sensor readings of `n` light-carrying vehicles at random on the 2 × 2 torus.
fn readings(n: u64, method: &str) -> Vec<[f64; 2]> {
    let s = carriers(n, method, "F64", None);
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    assert_eq!(sim.precision(), Precision::F64);
    sim.readings().iter().map(|r| [r[0], r[1]]).collect()
}

/// The grid against the exact sum at `n` vehicles.
struct Comparison {
    /// The largest exact reading.
    largest: f64,
    /// The largest difference between a grid and an exact reading.
    worst: f64,
    /// Vehicles whose exact left-right difference exceeds 1% of its RMS.
    considered: usize,
    /// Of those, the ones whose grid difference has the other sign.
    wrong: usize,
}

fn compare(n: u64) -> Comparison {
    let exact = readings(n, "Exact");
    let grid = readings(n, "Grid");
    let largest = exact.iter().flatten().copied().fold(0.0, f64::max);
    let worst = exact
        .iter()
        .flatten()
        .zip(grid.iter().flatten())
        .map(|(e, g)| (e - g).abs())
        .fold(0.0, f64::max);
    let diffs: Vec<(f64, f64)> = exact
        .iter()
        .zip(&grid)
        .map(|(e, g)| (e[0] - e[1], g[0] - g[1]))
        .collect();
    let rms = (diffs.iter().map(|(e, _)| e * e).sum::<f64>() / diffs.len() as f64).sqrt();
    let considered: Vec<_> = diffs.iter().filter(|(e, _)| e.abs() > 0.01 * rms).collect();
    let wrong = considered
        .iter()
        .filter(|(e, g)| e.signum() != g.signum())
        .count();
    let c = Comparison {
        largest,
        worst,
        considered: considered.len(),
        wrong,
    };
    eprintln!(
        "{n} vehicles: largest exact reading {:.4}, worst grid error {:.3e} ({:.3e} of it); {} of {} steering signs differ",
        c.largest,
        c.worst,
        c.worst / c.largest,
        c.wrong,
        c.considered
    );
    c
}

#[test]
fn the_grid_meets_its_error_bound_at_ten_thousand_vehicles() {
    let Comparison {
        largest,
        worst,
        considered,
        wrong,
    } = compare(10_000);
    assert!(largest > 1.0, "the swarm barely senses itself: {largest}");
    assert!(
        worst <= 1e-3 * largest,
        "worst error {worst} is more than 1e-3 of {largest}"
    );
    // The left-right difference, which steers, has the exact sign wherever it matters.
    assert!(
        considered > 9000,
        "{considered} differences above 1% of the RMS"
    );
    assert_eq!(wrong, 0, "{wrong} of {considered} steering signs differ");
}

#[test]
fn a_vehicle_does_not_sense_its_own_source() {
    // One carrier alone reads nothing from itself: exactly nothing by the exact sum, and by
    // the grid only the grid's own error, well under 1e-3 of what its own light would give
    // (10 · exp(−100 · 0.05²) = 7.8 at its sensors).
    let r = readings(1, "Exact");
    assert!(r[0].iter().all(|v| *v == 0.0), "{:?}", r[0]);
    let r = readings(1, "Grid");
    assert!(r[0].iter().all(|v| v.abs() < 2e-3 * 7.8), "{:?}", r[0]);
    // Two placed 0.15 apart, facing each other, read exactly each other's light: each sensor
    // of gain 10 at r·(cos π/4, ±sin π/4) in the body frame reads 10·exp(−100 d²) of the other
    // vehicle, and nothing of its own.
    let text = r#"(steps: 1, seed: 0,
        world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
        sources: [],
        vehicles: [
            (kind: "2b", pose: (x: 0.85, y: 1.0, theta: 0.0), carries: (amplitude: 1.0, field: Gaussian(sigma: 100.0))),
            (kind: "2b", pose: (x: 1.0, y: 1.0, theta: 3.141592653589793), carries: (amplitude: 1.0, field: Gaussian(sigma: 100.0))),
        ],
        mutual: (method: Exact))"#;
    let s = crate::util::scenario_from_text("pair.ron", text);
    let got = Simulation::new(s.config.clone(), s.initial_state()).readings();
    let q = 0.05 * std::f64::consts::FRAC_PI_4.cos();
    for (k, side) in [(0, 1.0), (1, -1.0)] {
        let at = glam::DVec2::new(0.85 + q, 1.0 + side * q);
        let expected = 10.0 * (-100.0 * at.distance_squared(glam::DVec2::new(1.0, 1.0))).exp();
        assert!(expected > 0.1, "{expected}");
        assert!(
            (got[0][k] - expected).abs() <= 1e-12 * expected,
            "sensor {k}: {} against {expected}",
            got[0][k]
        );
    }
    // The second, its mirror image, reads the same.
    for k in 0..2 {
        assert!(
            (got[1][k] - got[0][k]).abs() <= 1e-12 * got[0][k],
            "{got:?}"
        );
    }
}

/// The same comparison at 100,000 vehicles, where the exact sum takes about four minutes in
/// a release build: set `SWARM_HEAVY_TESTS=1` and run
/// `cargo test --release --test tests mutual::the_grid -- --nocapture`.
#[test]
fn the_grid_meets_its_error_bound_at_a_hundred_thousand_vehicles() {
    if std::env::var_os("SWARM_HEAVY_TESTS").is_none() {
        eprintln!("skipped: set SWARM_HEAVY_TESTS=1 to run the exact sum at 100,000 vehicles");
        return;
    }
    let Comparison {
        largest,
        worst,
        wrong,
        ..
    } = compare(100_000);
    assert!(worst <= 1e-3 * largest && wrong == 0);
}

/// The largest reading of `reference`, and the largest difference of `other` from it, over
/// both sensors of every vehicle.
fn largest_and_worst(reference: &[[f64; MAX_SENSORS]], other: &[[f64; MAX_SENSORS]]) -> (f64, f64) {
    let largest = reference.iter().flatten().copied().fold(0.0, f64::max);
    let worst = reference
        .iter()
        .zip(other)
        .flat_map(|(a, b)| (0..2).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0, f64::max);
    (largest, worst)
}

/// f32 state with carried sources: readings within the grid's own bound of the exact f64
/// sum, from the f32-rounded positions.
#[test]
fn f32_carriers_stay_within_the_grid_bound() {
    let exact = {
        let s = carriers(10_000, "Exact", "F32", None);
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        assert_eq!(sim.precision(), Precision::F32);
        // The exact f64 sum at the f32 state's positions.
        let config = swarm_core::SimConfig {
            precision: Precision::F64,
            ..s.config.clone()
        };
        let mut f64_sim = Simulation::new(config, sim.snapshot());
        f64_sim.readings()
    };
    let s = carriers(10_000, "Grid", "F32", None);
    let grid = Simulation::new(s.config.clone(), s.initial_state()).readings();
    let (largest, worst) = largest_and_worst(&exact, &grid);
    eprintln!("f32 grid against f64 exact: {worst:e} of {largest}");
    assert!(worst <= 1e-3 * largest, "{worst:e} of {largest}");
}

/// Carried sources: every SIMD path, the serial and the parallel loops (8 splat chunks,
/// 20,000 carriers), the split phases and a run restored from a snapshot give the same bits.
#[test]
fn mutual_sensing_is_the_same_on_every_path_split_and_resume() {
    let bits = |poses: Vec<Pose>| -> Vec<[u64; 3]> {
        poses
            .iter()
            .map(|p| [p.position.x, p.position.y, p.heading].map(f64::to_bits))
            .collect()
    };
    for precision in ["F64", "F32"] {
        let s = carriers(20_000, "Grid", precision, Some(0.01));
        let mut reference = Simulation::new(s.config.clone(), s.initial_state());
        reference.run(30);
        let want = bits(reference.poses());
        assert!(want != bits(s.initial_state().agents.iter().map(|a| a.pose).collect()));
        for path in crate::precision::simd_paths() {
            for (first, second) in [
                (Parallelism::Serial, Parallelism::Parallel),
                (Parallelism::Parallel, Parallelism::Serial),
            ] {
                let mut sim = Simulation::new(s.config.clone(), s.initial_state());
                sim.set_simd_path(path);
                sim.set_parallelism(first);
                sim.run(12);
                let mut sim = Simulation::new(s.config.clone(), sim.snapshot());
                sim.set_simd_path(path);
                sim.set_parallelism(second);
                sim.split_phases();
                sim.run(18);
                assert!(
                    bits(sim.poses()) == want,
                    "{precision} {path:?} {first:?} then {second:?}, split"
                );
            }
        }
    }
}
