//! The seed's behaviours, shown statistically over many seeded starts.

use glam::DVec2;
use swarm_core::{Boundary, Pose, Simulation};

/// `n` vehicles of `kind` at random poses at distance 0.4 to 0.8 from a light at (0, 0) on an
/// open plane, with the seed's body and field.
fn distances(kind: &str, n: usize, steps: u64) -> Vec<(f64, f64, f64)> {
    let text = format!(
        r#"(steps: {steps}, seed: 5,
            world: (min: (x: -3.0, y: -3.0), max: (x: 3.0, y: 3.0), boundary: Open),
            sources: [(position: (x: 0.0, y: 0.0), field: Gaussian(sigma: 0.1))],
            vehicles: [(kind: "{kind}", count: {n}, region: (min: (x: -0.8, y: -0.8), max: (x: 0.8, y: 0.8)))])"#
    );
    let scenario = crate::util::scenario_from_text("behaviour.ron", &text);
    assert_eq!(scenario.config.bounds.boundary, Boundary::Open);
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    let dist = |p: &Pose| p.position.distance(DVec2::ZERO);
    let start: Vec<f64> = sim.poses().iter().map(dist).collect();
    let mut closest = start.clone();
    for _ in 0..steps {
        sim.tick();
        for (c, p) in closest.iter_mut().zip(sim.poses()) {
            *c = c.min(dist(&p));
        }
    }
    let end: Vec<f64> = sim.poses().iter().map(dist).collect();
    (0..n).map(|i| (start[i], closest[i], end[i])).collect()
}

#[test]
fn vehicle_2a_moves_away_from_the_source() {
    let runs = distances("2a", 200, 300);
    let fled = runs
        .iter()
        .filter(|(start, _, end)| end > &(start + 0.5))
        .count();
    assert!(
        fled >= 190,
        "only {fled} of 200 fear vehicles ended farther than 0.5 beyond their start"
    );
    // Only vehicles that start almost on the light ever come near it.
    let near = runs.iter().filter(|(_, closest, _)| *closest < 0.1).count();
    assert!(
        near <= 40,
        "{near} of 200 fear vehicles came within 0.1 of the source"
    );
}

#[test]
fn vehicle_2b_charges_the_source() {
    // Aggression charges through the light and overshoots, so the test looks at the closest
    // approach, not at the final distance.
    let runs = distances("2b", 200, 300);
    let reached = runs.iter().filter(|(_, closest, _)| *closest < 0.1).count();
    assert!(
        reached >= 170,
        "only {reached} of 200 aggressive vehicles came within 0.1 of the source"
    );
}

#[test]
fn seed_2b_approaches_the_source_and_2a_retreats() {
    // Distances to the light over the seed runs. The seed's edge rule makes later steps jump
    // across the square, so only the first steps, before any vehicle reaches an edge, are
    // compared with the start; the closest approach is taken over the whole run.
    let run = |kind: &str| {
        let text =
            std::fs::read_to_string(crate::util::scenario(&format!("seed_{kind}.ron"))).unwrap();
        let scenario = crate::util::scenario_from_text("seed.ron", &text);
        let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
        let mut d = vec![sim.poses()[0].position.distance(DVec2::ONE)];
        for _ in 0..scenario.steps() {
            sim.tick();
            d.push(sim.poses()[0].position.distance(DVec2::ONE));
        }
        d
    };
    let (a, b) = (run("2a"), run("2b"));
    assert!(
        a[10] > a[0] + 0.1,
        "2a went from {} to {} in 10 steps",
        a[0],
        a[10]
    );
    assert!(
        b[10] < a[0] - 0.3,
        "2b went from {} to {} in 10 steps",
        b[0],
        b[10]
    );
    let closest = |d: &[f64]| d.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(closest(&b) < 0.1, "2b closest approach {}", closest(&b));
    assert!(closest(&a) > 0.3, "2a closest approach {}", closest(&a));
}
