//! Vehicles as data: motor limits, integrators, the arctangent turn, the step response and
//! the power-law and lamp fields, each held to a scalar reference written here, each shown
//! to act, and each refused with its field path when malformed.

use glam::DVec2;
use swarm_core::{
    AgentId, Integrator, NoiseDistribution, Pose, Precision, Real, SensorReadings, Simulation,
    TurnLaw, WheelSpeeds,
};

use crate::util::{TempDir, load_scenario, scenario_from_text, stderr, swarm};

/// A scenario of one vehicle of a kind of its own at `pose`, with `kind` (its fields after
/// the name) and `sources`.
fn one_vehicle(kind: &str, sources: &str, pose: (f64, f64, f64)) -> String {
    format!(
        "(steps: 5, seed: 0, world: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: 4.0), boundary: Open),
          sources: [{sources}],
          kinds: [(name: \"k\", {kind})],
          vehicles: [(kind: \"k\", pose: (x: {}, y: {}, theta: {}))])",
        pose.0, pose.1, pose.2
    )
}

/// The vehicle's pose after one step, in `precision`.
fn one_step(text: &str, precision: Precision) -> Pose {
    let s = scenario_from_text("one.ron", text);
    let mut config = s.config.clone();
    config.precision = precision;
    let mut sim = Simulation::new(config, s.initial_state());
    sim.tick();
    sim.poses()[0]
}

/// The readings and wheel drives of every vehicle after the last tick.
fn signals<const S: usize>(sim: &mut Simulation) -> Vec<([f64; S], [f64; 2])> {
    fn collect<F: Real, const S: usize>(sim: &mut Simulation) -> Vec<([f64; S], [f64; 2])> {
        let world = sim.world_mut();
        let mut q = world.query::<(&AgentId, &SensorReadings<F, S>, &WheelSpeeds<F>)>();
        let mut rows: Vec<_> = q
            .iter(world)
            .map(|(id, r, w)| (*id, (r.0.map(|v| v.to_f64()), w.0.map(|v| v.to_f64()))))
            .collect();
        rows.sort_by_key(|(id, _)| *id);
        rows.into_iter().map(|(_, v)| v).collect()
    }
    swarm_core::with_precision!(sim.precision(), F => collect::<F, S>(sim))
}

const NO_SENSORS: &str =
    "sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0)], wiring: [[0.0, 0.0]]";

/// Each integrator and turn law against the rule written out here, from a heading where the
/// three integrators part: wheel drives 1 and 2 (bias only, no light), r/D = 1/2.
#[test]
fn integrators_and_turn_laws_follow_their_rules() {
    let (x0, y0, h0) = (1.0, 2.0, 0.3);
    let (ps, hs, ratio) = (0.005, 4.0, 0.5);
    let (left, right) = (1.0, 2.0);
    for integrator in ["TurnThenMove", "MoveThenTurn", "Arc"] {
        for turn_law in ["Linear", "Atan"] {
            let kind = format!(
                "{NO_SENSORS}, bias: [{left}, {right}], integrator: {integrator}, turn: {turn_law}"
            );
            let got = one_step(&one_vehicle(&kind, "", (x0, y0, h0)), Precision::F64);
            let mut turn = hs * ratio * (right - left);
            if turn_law == "Atan" {
                turn = f64::atan(turn);
            }
            let step = ps * ratio * (right + left);
            let (h1, p1) = match integrator {
                "TurnThenMove" => (
                    h0 + turn,
                    DVec2::new(x0, y0) + step * DVec2::from_angle(h0 + turn),
                ),
                "MoveThenTurn" => (h0 + turn, DVec2::new(x0, y0) + step * DVec2::from_angle(h0)),
                _ => {
                    // Round the centre of the turning circle, radius step / turn.
                    let r = step / turn;
                    let c = DVec2::new(x0, y0) + r * DVec2::new(-h0.sin(), h0.cos());
                    (
                        h0 + turn,
                        c + r * DVec2::new((h0 + turn).sin(), -(h0 + turn).cos()),
                    )
                }
            };
            let what = format!("{integrator} {turn_law}");
            assert!(
                (got.heading - h1).abs() < 1e-15,
                "{what}: heading {} against {h1}",
                got.heading
            );
            assert!(
                (got.position - p1).length() < 1e-15,
                "{what}: {} against {p1}",
                got.position
            );
        }
    }
    // With equal drives the arc is a straight line, exactly as the seed's step.
    let straight = |integrator: &str| {
        let kind = format!("{NO_SENSORS}, bias: [1.5, 1.5], integrator: {integrator}");
        one_step(&one_vehicle(&kind, "", (x0, y0, h0)), Precision::F64)
    };
    assert_eq!(straight("Arc"), straight("TurnThenMove"));
    assert_eq!(straight("MoveThenTurn"), straight("TurnThenMove"));
}

/// Motor limits clamp the summed drive, bias included, on either side or both.
#[test]
fn motor_limits_clamp_each_motors_drive() {
    let pose = (1.0, 1.0, 0.0);
    for (limits, want) in [
        ("(min: 0.0, max: 3.0)", [0.0, 3.0]),
        ("(min: -0.5)", [-0.5, 5.0]),
        ("(max: 1.0)", [-1.0, 1.0]),
    ] {
        let kind = format!("{NO_SENSORS}, bias: [-1.0, 5.0], motor_limits: {limits}");
        let s = scenario_from_text("one.ron", &one_vehicle(&kind, "", pose));
        for precision in [Precision::F64, Precision::F32] {
            let mut config = s.config.clone();
            config.precision = precision;
            let mut sim = Simulation::new(config, s.initial_state());
            sim.keep_signals();
            sim.tick();
            let wheels = signals::<1>(&mut sim)[0].1;
            assert_eq!(wheels, want, "{limits} in {precision:?}");
        }
    }
}

/// A power-law light and a lamp read what their formulas say, in both precisions; and a step
/// response drives a wheel by its height exactly when the reading reaches the threshold.
#[test]
fn new_fields_and_the_step_response_read_their_formulas() {
    // One sensor 0.05 ahead of a vehicle at (1, 1) facing +x: it sits at (1.05, 1).
    let sensor = DVec2::new(1.05, 1.0);
    let (a_pow, c, p) = (0.3, 0.05, 1.7);
    let (a_lamp, h) = (2.0, 0.25);
    let (at_pow, at_lamp) = (DVec2::new(1.6, 1.3), DVec2::new(0.7, 0.4));
    let sources = format!(
        "(position: (x: {}, y: {}), amplitude: {a_pow}, field: Power(core: {c}, exponent: {p})),
         (position: (x: {}, y: {}), amplitude: {a_lamp}, field: Lamp(height: {h}))",
        at_pow.x, at_pow.y, at_lamp.x, at_lamp.y
    );
    let expected = a_pow / (sensor.distance(at_pow) + c).powf(p)
        + a_lamp * h / (sensor.distance_squared(at_lamp) + h * h).sqrt();
    for (threshold, wheel) in [(expected - 1e-9, 0.75), (expected + 1e-9, 0.0)] {
        let kind = format!(
            "sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0)], wiring: [[1.0, 0.0]], response: Step(threshold: {threshold}, height: 0.75)"
        );
        let s = scenario_from_text("one.ron", &one_vehicle(&kind, &sources, (1.0, 1.0, 0.0)));
        for (precision, tol) in [(Precision::F64, 1e-15), (Precision::F32, 2e-7)] {
            let mut config = s.config.clone();
            config.precision = precision;
            let mut sim = Simulation::new(config, s.initial_state());
            sim.keep_signals();
            sim.tick();
            let (reading, wheels) = signals::<1>(&mut sim)[0];
            assert!(
                (reading[0] - expected).abs() <= tol * expected,
                "{precision:?}: {} against {expected}",
                reading[0]
            );
            if precision == Precision::F64 {
                assert_eq!(wheels, [wheel, 0.0], "threshold {threshold}");
            }
        }
    }
}

/// A change to a configuration.
type Change = dyn Fn(&mut swarm_core::SimConfig);

/// In `scenarios/vehicles_as_data.ron` every rule acts: limits clamp, the step response is on
/// for some vehicles and off for others, and undoing any one rule changes the run.
#[test]
fn every_rule_acts_in_its_scenario() {
    let s = load_scenario("vehicles_as_data");
    let mut sim = Simulation::new(s.config.clone(), s.initial_state());
    sim.keep_signals();
    let (mut clamped, mut on, mut off) = (0, 0, 0);
    for _ in 0..60 {
        sim.tick();
        let rows = signals::<2>(&mut sim);
        // Ids 0-19 saturate at [0, 2.5]; ids 40-59 step from bias 0.4 (and noise within 0.02)
        // to 1.9, capped at 1.6.
        clamped += rows[..20]
            .iter()
            .filter(|(_, w)| w.iter().any(|v| *v == 0.0 || *v == 2.5))
            .count();
        for (_, w) in &rows[40..] {
            for v in w {
                if *v == 1.6 {
                    on += 1;
                } else if *v < 0.5 {
                    off += 1;
                }
            }
        }
    }
    assert!(
        clamped > 0 && on > 0 && off > 0,
        "clamped {clamped}, on {on}, off {off}"
    );
    let run = |change: &Change| {
        let mut config = s.config.clone();
        change(&mut config);
        let mut sim = Simulation::new(config, s.initial_state());
        sim.run(60);
        sim.poses()
    };
    let base = run(&|_| {});
    let undone: [(&str, &Change); 8] = [
        ("delay 1", &|c| c.kinds.0[0].delay = 0),
        ("delay 3", &|c| c.kinds.0[2].delay = 0),
        ("motor limits", &|c| {
            c.kinds.0[0].motor_limits = Default::default()
        }),
        ("MoveThenTurn", &|c| {
            c.kinds.0[0].integrator = Integrator::TurnThenMove
        }),
        ("Arc", &|c| {
            c.kinds.0[1].integrator = Integrator::TurnThenMove
        }),
        ("Atan", &|c| c.kinds.0[1].turn = TurnLaw::Linear),
        ("heading noise", &|c| c.noise.heading = 0.0),
        ("uniform noise", &|c| {
            c.noise.distribution = NoiseDistribution::Gaussian
        }),
    ];
    for (what, change) in undone {
        assert_ne!(run(change), base, "undoing {what} changed nothing");
    }
}

/// Malformed new fields, and a custom sensor without its gain, exit 2 naming the field.
#[test]
fn malformed_new_fields_are_refused_with_their_path() {
    let dir = TempDir::new("vehicles");
    let good_sensor = "sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0)], wiring: [[1.0, 0.0]]";
    let cases = [
        (
            "sensors: [(position: (x: 0.05, y: 0.0))], wiring: [[1.0, 0.0]]".to_string(),
            String::new(),
            "kinds[0].sensors[0].gain",
        ),
        (
            format!("{good_sensor}, motor_limits: (min: 2.0, max: 1.0)"),
            String::new(),
            "kinds[0].motor_limits",
        ),
        (
            format!("{good_sensor}, motor_limits: ()"),
            String::new(),
            "kinds[0].motor_limits",
        ),
        (
            format!("{good_sensor}, motor_limits: (max: inf)"),
            String::new(),
            "kinds[0].motor_limits.max",
        ),
        (
            format!("{good_sensor}, integrator: Verlet"),
            String::new(),
            "kinds[0].integrator",
        ),
        (
            format!("{good_sensor}, turn: Tanh"),
            String::new(),
            "kinds[0].turn",
        ),
        (
            format!("{good_sensor}, response: Step(threshold: 1.0, height: NaN)"),
            String::new(),
            "kinds[0].response.height",
        ),
        (
            good_sensor.to_string(),
            "(position: (x: 1.0, y: 1.0), field: Power(core: 0.0, exponent: 2.0))".to_string(),
            "sources[0].field.core",
        ),
        (
            good_sensor.to_string(),
            "(position: (x: 1.0, y: 1.0), field: Power(core: 0.1, exponent: 0.0))".to_string(),
            "sources[0].field.exponent",
        ),
        (
            good_sensor.to_string(),
            "(position: (x: 1.0, y: 1.0), field: Lamp(height: -1.0))".to_string(),
            "sources[0].field.height",
        ),
    ];
    for (kind, sources, field) in cases {
        let path = dir.write("bad.ron", one_vehicle(&kind, &sources, (1.0, 1.0, 0.0)));
        let out = swarm(["validate", path.to_str().unwrap()]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{kind} {sources}: {err}");
        assert!(err.contains(field), "{field} not named: {err}");
        assert!(err.contains("bad.ron:"), "no place: {err}");
    }
}

/// A delayed kind's motors act on the readings of `delay` steps earlier, zeros before the
/// first: after each tick its readings are what its sensors read `delay` ticks before, and its
/// wheels the wiring of those; through a snapshot and a restore the history carries on.
#[test]
fn delayed_motors_act_on_the_readings_of_k_steps_earlier() {
    for delay in [1u32, 3] {
        let kind = format!(
            "sensors: [(position: (x: 0.05, y: 0.02), gain: 1.0), (position: (x: 0.05, y: -0.02), gain: 1.0)],
             wiring: [[0.0, 2.0], [3.0, 0.0]], bias: [0.25, 0.5], delay: {delay}"
        );
        let sources = "(position: (x: 1.5, y: 1.2), amplitude: 1.0, field: Gaussian(sigma: 2.0))";
        let s = scenario_from_text("one.ron", &one_vehicle(&kind, sources, (1.0, 1.0, 0.3)));
        let mut sim = Simulation::new(s.config.clone(), s.initial_state());
        sim.keep_signals();
        let mut sensed: Vec<[f64; 2]> = Vec::new();
        for t in 0..12 {
            let now = sim.readings()[0];
            sensed.push([now[0], now[1]]);
            sim.tick();
            let (readings, wheels) = signals::<2>(&mut sim)[0];
            let want = match (t as usize).checked_sub(delay as usize) {
                Some(earlier) => sensed[earlier],
                None => [0.0, 0.0],
            };
            assert_eq!(readings, want, "delay {delay}, tick {t}");
            assert_eq!(
                wheels,
                [0.25 + 3.0 * want[1], 0.5 + 2.0 * want[0]],
                "delay {delay}, tick {t}"
            );
            if t == 5 {
                // A restored simulation carries the history on, bit for bit.
                let state = sim.snapshot();
                assert_eq!(state.delays.len(), 1);
                let mut restored = Simulation::new(s.config.clone(), state);
                restored.run(6);
                let mut straight = Simulation::new(s.config.clone(), sim.snapshot());
                straight.run(6);
                assert_eq!(restored.poses(), straight.poses());
            }
        }
        assert!(sensed.iter().all(|r| r[0] > 0.0), "the light is sensed");
    }
}
