//! Every vehicle kind, from its own scenario file, shown statistically: each file's single
//! vehicle is replaced by a group of 100 placed at random from the scenario's seed, in the
//! same world and light, and the kind's behaviour must show in nearly all of them.

use glam::DVec2;
use swarm_core::{Pose, Simulation};
use swarm_scenario::{Limits, RawScenario, parse_scenario, validate};

use crate::util::scenario;

fn load(name: &str) -> RawScenario {
    let path = scenario(name);
    let text = std::fs::read(&path).unwrap();
    parse_scenario(&path, &text).unwrap()
}

/// Runs `raw` with its one vehicle replaced by `n` random ones (optionally in `region`, with
/// a common `heading`), returning the poses at every step.
fn run_group(
    mut raw: RawScenario,
    n: u64,
    seed: u64,
    region: Option<(DVec2, DVec2)>,
    steps: u64,
) -> Vec<Vec<Pose>> {
    let v = &mut raw.vehicles[0];
    v.pose = None;
    v.count = Some(n);
    v.region = region.map(|(min, max)| swarm_scenario::RawRect {
        min: swarm_scenario::RawPoint { x: min.x, y: min.y },
        max: swarm_scenario::RawPoint { x: max.x, y: max.y },
    });
    raw.seed = seed;
    raw.steps = steps;
    let scenario = validate(std::path::Path::new("zoo.ron"), raw, Limits::default()).unwrap();
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    let mut out = vec![sim.poses()];
    for _ in 0..steps {
        sim.tick();
        out.push(sim.poses());
    }
    out
}

const LIGHT: DVec2 = DVec2::ONE;

fn dist(p: &Pose) -> f64 {
    p.position.distance(LIGHT)
}

#[test]
fn kind_1_goes_straight_at_a_speed_that_follows_the_light() {
    let raw = load("kind_1.ron");
    let run = run_group(raw, 100, 1, None, 60);
    let mut checked = 0;
    for pair in run.windows(2) {
        for (a, b) in pair[0].iter().zip(&pair[1]) {
            assert_eq!(a.heading, b.heading, "vehicle 1 never turns");
            let step = b.position - a.position;
            if step.length() > 0.5 {
                continue; // the seed's edge rule moved it
            }
            // One sensor of gain 10 on the nose drives both wheels: speed = pstep·(r/D)·2·s.
            let nose = a.position + DVec2::new(a.heading.cos(), a.heading.sin()) * 0.05;
            let reading = 10.0 * (-0.1 * nose.distance_squared(LIGHT)).exp();
            let expected = 0.005 * 0.5 * 2.0 * reading;
            assert!(
                (step.length() - expected).abs() < 1e-12,
                "speed {} vs {expected}",
                step.length()
            );
            checked += 1;
        }
    }
    assert!(checked > 5000);
}

#[test]
fn kind_3a_comes_to_rest_at_the_light_facing_it() {
    let raw = load("kind_3a.ron");
    let steps = raw.steps;
    let run = run_group(raw, 100, 2, None, steps);
    let (last, before) = (&run[steps as usize], &run[steps as usize - 1]);
    let mut resting = 0;
    let mut facing = 0;
    for id in 0..100 {
        let speed = last[id].position.distance(before[id].position);
        if dist(&last[id]) < 0.1 && speed < 1e-4 {
            resting += 1;
        }
        let to_light = (LIGHT - last[id].position).normalize();
        let heading = DVec2::new(last[id].heading.cos(), last[id].heading.sin());
        if heading.dot(to_light) > 0.9 {
            facing += 1;
        }
    }
    assert!(
        resting >= 95,
        "only {resting} of 100 love vehicles came to rest within 0.1 of the light"
    );
    assert!(facing >= 90, "only {facing} of 100 rest facing the light");
}

#[test]
fn kind_3b_turns_away_and_heads_out() {
    let raw = load("kind_3b.ron");
    let run = run_group(
        raw,
        100,
        3,
        Some((DVec2::splat(0.35), DVec2::splat(1.65))),
        400,
    );
    let closest = |id: usize| {
        run.iter()
            .map(|p| dist(&p[id]))
            .fold(f64::INFINITY, f64::min)
    };
    let farthest = |id: usize| run.iter().map(|p| dist(&p[id])).fold(0.0, f64::max);
    // It never approaches the light.
    let kept_away = (0..100)
        .filter(|&id| closest(id) > dist(&run[0][id]) - 0.05)
        .count();
    assert!(
        kept_away >= 98,
        "only {kept_away} of 100 explorers kept away from the light"
    );
    // Those not sitting almost on the light, where the inhibited wheels barely turn, head out.
    let movers: Vec<usize> = (0..100).filter(|&id| dist(&run[0][id]) > 0.3).collect();
    let out = movers
        .iter()
        .filter(|&&id| farthest(id) > dist(&run[0][id]) + 0.3)
        .count();
    assert!(
        movers.len() >= 60 && out * 100 >= 95 * movers.len(),
        "{out} of {} explorers headed out",
        movers.len()
    );
    // And it speeds up as the light weakens.
    let speed = |t: usize, id: usize| {
        run[t + 1][id]
            .position
            .distance(run[t][id].position)
            .min(0.1)
    };
    let faster = (0..100).filter(|&id| speed(150, id) > speed(0, id)).count();
    assert!(faster >= 95, "only {faster} of 100 explorers sped up");
}

#[test]
fn kind_4a_circles_the_light() {
    let raw = load("kind_4a.ron");
    let steps = raw.steps as usize;
    let run = run_group(raw, 100, 4, None, steps as u64);
    let mut orbiting = 0;
    for id in 0..100 {
        let tail = &run[steps / 2..];
        let near_ring = tail
            .iter()
            .filter(|poses| (0.45..1.0).contains(&dist(&poses[id])))
            .count();
        // Moving, not parked: it covers a good part of the ring.
        let travelled: f64 = tail
            .windows(2)
            .map(|w| w[1][id].position.distance(w[0][id].position).min(0.1))
            .sum();
        if near_ring as f64 > 0.9 * tail.len() as f64 && travelled > 2.0 {
            orbiting += 1;
        }
    }
    assert!(
        orbiting >= 90,
        "only {orbiting} of 100 vehicles 4a circle the light"
    );
}

#[test]
fn kind_4b_decides_by_its_threshold() {
    let raw = load("kind_4b.ron");
    // Above the threshold (within 0.72 of the light) it turns back at the threshold every
    // time it reaches it: it stays by the light.
    let steps = raw.steps;
    let near = run_group(
        raw.clone(),
        100,
        5,
        Some((DVec2::splat(0.6), DVec2::splat(1.4))),
        steps,
    );
    let stayed = (0..100)
        .filter(|&id| {
            near.iter().filter(|p| dist(&p[id]) < 0.8).count() as f64 > 0.9 * near.len() as f64
        })
        .count();
    assert!(
        stayed >= 95,
        "only {stayed} of 100 vehicles 4b above the threshold stayed by the light"
    );
    // Well below it, it ignores the light and keeps its heading.
    let far_corner = Some((DVec2::new(0.0, 0.0), DVec2::new(0.15, 0.15)));
    let far = run_group(raw, 100, 6, far_corner, 40);
    let ignoring = (0..100)
        .filter(|&id| (far[40][id].heading - far[0][id].heading).abs() < 1e-3)
        .count();
    assert!(
        ignoring >= 95,
        "only {ignoring} of 100 vehicles 4b below the threshold kept their heading"
    );
    // A 2b in the same place does not ignore it.
    let mut aggressive = load("kind_2b.ron");
    aggressive.vehicles[0].kind = "2b".into();
    let far = run_group(aggressive, 100, 6, far_corner, 40);
    let turned = (0..100)
        .filter(|&id| (far[40][id].heading - far[0][id].heading).abs() > 1e-2)
        .count();
    assert!(turned >= 95, "only {turned} of 100 vehicles 2b turned");
}

fn run_file(name: &str, seed: u64) -> Vec<Vec<Pose>> {
    let mut raw = load(name);
    raw.seed = seed;
    let steps = raw.steps;
    let scenario = validate(std::path::Path::new(name), raw, Limits::default()).unwrap();
    let mut sim = Simulation::new(scenario.config.clone(), scenario.initial_state());
    let mut out = vec![sim.poses()];
    for _ in 0..steps {
        sim.tick();
        out.push(sim.poses());
    }
    out
}

/// The distance on the 2 × 2 torus.
fn torus(a: DVec2, b: DVec2) -> f64 {
    let d = (a - b).abs();
    DVec2::new(d.x.min(2.0 - d.x), d.y.min(2.0 - d.y)).length()
}

#[test]
fn hunters_close_in_on_light_carrying_prey() {
    let mut ratios = Vec::new();
    for seed in 0..16 {
        let run = run_file("chase.ron", seed);
        // Prey are ids 0..20, hunters 20..30.
        let gap = |t: usize| {
            (20..30)
                .map(|h| {
                    (0..20)
                        .map(|p| torus(run[t][h].position, run[t][p].position))
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / 10.0
        };
        ratios.push(gap(200) / gap(0));
    }
    // Over 16 seeded starts the hunters end up, on average, much nearer their prey than they
    // began, and nearer in nearly every run.
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let closer = ratios.iter().filter(|r| **r < 1.0).count();
    assert!(
        mean < 0.75 && closer >= 14,
        "distance to prey changed by {ratios:.2?}"
    );
}

#[test]
fn aggression_follows_a_moving_light() {
    let mut following = 0;
    for seed in 0..8 {
        let run = run_file("moving_light.ron", seed);
        let light = |t: usize| {
            let a = std::f64::consts::TAU * t as f64 / 600.0;
            DVec2::ONE + 0.5 * DVec2::new(a.cos(), a.sin())
        };
        let gap = |t: usize| {
            run[t]
                .iter()
                .map(|p| p.position.distance(light(t)))
                .sum::<f64>()
                / run[t].len() as f64
        };
        let late = (400..=600).map(gap).sum::<f64>() / 201.0;
        if late < 0.6 * gap(0) {
            following += 1;
        }
    }
    assert!(
        following >= 7,
        "the vehicles followed the moving light in only {following} of 8 runs"
    );
}

#[test]
fn a_flock_of_ten_thousand_settles() {
    let run = run_file("flock_10k.ron", 10);
    let speed = |t: usize| {
        run[t]
            .iter()
            .zip(&run[t + 1])
            .map(|(a, b)| torus(a.position, b.position))
            .sum::<f64>()
            / run[t].len() as f64
    };
    let (early, late) = (speed(0), speed(run.len() - 2));
    assert!(early > 1e-3, "the flock never moved: {early}");
    assert!(
        late < 0.3 * early,
        "the flock did not settle: speed {early} then {late}"
    );
}
