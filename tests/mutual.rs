//! Swarms that sense themselves: the grid method against the exact sum.

use swarm_core::Simulation;
use swarm_scenario::{Limits, parse_scenario, validate};

/// Sensor readings after one tick of `n` light-carrying vehicles on the 2 × 2 torus.
fn readings(n: u64, method: &str) -> Vec<[f64; 2]> {
    let text = format!(
        r#"(steps: 1, seed: 42,
            world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
            sources: [],
            vehicles: [(kind: "2b", count: {n}, carries: (amplitude: 1.0, field: Gaussian(sigma: 100.0)))],
            mutual: (method: {method}))"#
    );
    let path = std::path::Path::new("mutual.ron");
    let scenario = validate(
        path,
        parse_scenario(path, text.as_bytes()).unwrap(),
        Limits::default(),
    )
    .unwrap();
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    sim.tick();
    sim.snapshot()
        .agents
        .iter()
        .map(|a| [a.readings.0[0], a.readings.0[1]])
        .collect()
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
    // Two far apart read each other's tail only.
    let r = readings(2, "Exact");
    assert!(r.iter().flatten().all(|v| *v >= 0.0));
}

/// The same comparison at 100,000 vehicles, where the exact sum takes about a minute:
/// `cargo test --release --test tests mutual::report -- --ignored --nocapture`.
#[test]
#[ignore = "the exact sum at 100,000 vehicles takes about a minute"]
fn report_the_grid_error_at_a_hundred_thousand_vehicles() {
    let Comparison {
        largest,
        worst,
        wrong,
        ..
    } = compare(100_000);
    assert!(worst <= 1e-3 * largest && wrong == 0);
}
