//! Braitenberg vehicles of other projects, ported to scenarios and held step by step to the
//! trajectories their own code writes (`tests/data/ports/`, with the commands in
//! `tests/reference/ports/`).

use crate::util::{root, scenario_from_text};

/// The rows of a port's own trajectory: the step and three numbers (x, y and a heading in the
/// port's own frame).
fn their_rows(name: &str) -> Vec<[f64; 4]> {
    let text = std::fs::read_to_string(root().join("tests/data/ports").join(name)).unwrap();
    text.lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// The angle `a` brought into (−π, π].
fn wrapped(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a.rem_euclid(tau);
    if r > std::f64::consts::PI { r - tau } else { r }
}

/// The port `name` (`tests/data/ports/<name>.ron`) stepped beside its own trajectory: `theirs`
/// gives its pose at step k in this world's frame. Returns the largest position and heading
/// deviations over every step.
fn compare(name: &str, theirs: impl Fn(usize) -> (f64, f64, f64)) -> (f64, f64) {
    let path = root().join("tests/data/ports").join(format!("{name}.ron"));
    let s = scenario_from_text(
        path.to_str().unwrap(),
        &std::fs::read_to_string(&path).unwrap(),
    );
    let mut sim = swarm_core::Simulation::new(s.config.clone(), s.initial_state());
    let (mut worst_position, mut worst_heading) = (0f64, 0f64);
    for k in 0..=s.steps() as usize {
        let pose = sim.poses()[0];
        let (x, y, heading) = theirs(k);
        let dp = ((pose.position.x - x).powi(2) + (pose.position.y - y).powi(2)).sqrt();
        worst_position = worst_position.max(dp);
        worst_heading = worst_heading.max(wrapped(pose.heading - heading).abs());
        sim.tick();
    }
    eprintln!(
        "{name}: {} steps, position within {worst_position:e}, heading within {worst_heading:e}",
        s.steps()
    );
    (worst_position, worst_heading)
}

/// Gokulos's Vehicle 2, fear with a 1/d light, turning in degrees before it moves: every step
/// of 120 within 1e-10 in position and heading.
#[test]
fn gokulos_vehicle_2_agrees_step_by_step() {
    let theirs = their_rows("gokulos_vehicle2.csv");
    assert_eq!(theirs.len(), 121);
    let (position, heading) = compare("gokulos_vehicle2", |k| {
        let [t, x, y, d] = theirs[k];
        assert_eq!(t as usize, k);
        (x, -y, std::f64::consts::FRAC_PI_2 - d.to_radians())
    });
    // It turns by some 29 degrees and moves 250 pixels away from the sun.
    assert!(theirs[120][3] - theirs[0][3] > 20.0);
    assert!(
        position <= 1e-10 && heading <= 1e-10,
        "{position:e} {heading:e}"
    );
}

/// lucasrijllart/Sleep-Wake's vehicle, a 2b with a 1/d light, moving before it turns: every
/// step of 498 within 1e-10 in position and heading (measured: 1.3e-12 and 3.1e-15).
#[test]
fn sleep_wake_agrees_step_by_step() {
    let theirs = their_rows("sleep_wake.csv");
    assert_eq!(theirs.len(), 500);
    // Its first update moves nothing (its wheels start at 0), so step k is its t = k + 1.
    let (position, heading) = compare("sleep_wake", |k| {
        let [t, x, y, bearing] = theirs[k + 1];
        assert_eq!(t as usize, k + 1);
        (x, -y, bearing + std::f64::consts::FRAC_PI_2)
    });
    // It travels some 900 pixels: the agreement is not that of a vehicle standing still.
    assert!((theirs[499][2] - theirs[1][2]).abs() > 500.0);
    assert!(
        position <= 1e-10 && heading <= 1e-10,
        "{position:e} {heading:e}"
    );
}
