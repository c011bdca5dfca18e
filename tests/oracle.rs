//! A plain scalar stepper of the model, written apart from the engine for these tests only:
//! one agent at a time, in f64 with the standard library's `exp`, `sin_cos` and `rem_euclid`,
//! straight from the README's description of a tick. The engine must agree with it to
//! rounding from any state, for every scenario.

use glam::DVec2;
use swarm_core::{
    AgentBody, AgentState, Boundary, Controller, DelayState, FieldShape, HEADING_PAIR, Integrator,
    MAX_SENSORS, NoiseDistribution, Pose, Response, SimConfig, SimState, TurnLaw, WorldBounds,
    normal_pair, step_key, uniform_pair,
};

/// The field of one source of `shape` and `amplitude` at squared distance `d2`.
fn shape_value(shape: FieldShape, amplitude: f64, d2: f64) -> f64 {
    match shape {
        FieldShape::Gaussian { sigma } => amplitude * (-sigma * d2).exp(),
        FieldShape::InverseSquare { core } => amplitude / (1.0 + d2 / (core * core)),
        FieldShape::Power { core, exponent } => amplitude / (d2.sqrt() + core).powf(exponent),
        FieldShape::Lamp { height } => amplitude * height / (d2 + height * height).sqrt(),
    }
}

fn response(r: Response, s: f64) -> f64 {
    match r {
        Response::Linear => s,
        Response::Inhibitory { level } => (level - s).max(0.0),
        Response::Sigmoid { threshold, slope } => 1.0 / (1.0 + (-slope * (s - threshold)).exp()),
        Response::Peaked { center, width } => (-((s - center) / width).powi(2)).exp(),
        Response::Step { threshold, height } => {
            if s >= threshold {
                height
            } else {
                0.0
            }
        }
    }
}

/// The edge rule on one pose; `turn` is false for point agents, which have no heading.
fn bound(b: &WorldBounds, pose: &mut Pose, turn: bool) {
    let p = &mut pose.position;
    match b.boundary {
        Boundary::SeedJump => {
            for (v, lo, hi) in [(&mut p.x, b.min.x, b.max.x), (&mut p.y, b.min.y, b.max.y)] {
                if *v < lo {
                    *v = hi;
                } else if *v > hi {
                    *v = lo;
                }
            }
        }
        Boundary::Torus => {
            for (v, lo, hi) in [(&mut p.x, b.min.x, b.max.x), (&mut p.y, b.min.y, b.max.y)] {
                let r = (*v - lo).rem_euclid(hi - lo);
                *v = if r >= hi - lo { lo } else { lo + r };
            }
        }
        Boundary::Reflect => {
            let fold = |v: f64, lo: f64, hi: f64| {
                let r = (v - lo).rem_euclid(2.0 * (hi - lo));
                lo + if r > hi - lo { 2.0 * (hi - lo) - r } else { r }
            };
            if p.x < b.min.x || p.x > b.max.x {
                p.x = fold(p.x, b.min.x, b.max.x);
                if turn {
                    pose.heading = std::f64::consts::PI - pose.heading;
                }
            }
            if p.y < b.min.y || p.y > b.max.y {
                p.y = fold(p.y, b.min.y, b.max.y);
                if turn {
                    pose.heading = -pose.heading;
                }
            }
        }
        Boundary::Walls => {
            p.x = p.x.clamp(b.min.x, b.max.x);
            p.y = p.y.clamp(b.min.y, b.max.y);
        }
        Boundary::Open => {}
    }
}

/// One tick of `state` under `config`, summing carried sources exactly.
pub fn step(config: &SimConfig, state: &SimState) -> SimState {
    let b = &config.bounds;
    let t = state.step;
    // The sources shining now, where they are now.
    let sources: Vec<(DVec2, f64, FieldShape, swarm_core::Modality)> = config
        .sources
        .0
        .iter()
        .filter(|s| s.is_active(t))
        .map(|s| (s.world_position_at(t, b), s.amplitude, s.shape, s.modality))
        .collect();
    let key = step_key(config.noise.seed, t);
    let deviates = |id: u32, pair: u64| match config.noise.distribution {
        NoiseDistribution::Gaussian => normal_pair::<f64>(key, id, pair),
        NoiseDistribution::Uniform => uniform_pair::<f64>(key, id, pair),
    };
    let carriers: Vec<(u32, DVec2, swarm_core::Emission)> = state
        .agents
        .iter()
        .filter_map(|a| match a.body {
            AgentBody::Vehicle(k) => config.kinds.0[usize::from(k.0)]
                .carries
                .map(|e| (a.id.0, a.pose.position, e)),
            AgentBody::Gradient(_) => None,
        })
        .collect();
    let delays = std::cell::RefCell::new(Vec::new());
    let agents = state
        .agents
        .iter()
        .map(|a| {
            let mut pose = a.pose;
            match a.body {
                AgentBody::Gradient(f) => {
                    let mut grad = DVec2::ZERO;
                    for (at, amplitude, shape, _) in &sources {
                        let d = b.offset(*at, pose.position);
                        let e = shape_value(*shape, *amplitude, d.length_squared());
                        grad += match *shape {
                            FieldShape::Gaussian { sigma } => -2.0 * sigma * d * e,
                            FieldShape::InverseSquare { core } => {
                                let q = 1.0 + d.length_squared() / (core * core);
                                -2.0 * amplitude / (core * core * q * q) * d
                            }
                            FieldShape::Power { core, exponent } => {
                                let r = d.length();
                                if r == 0.0 {
                                    DVec2::ZERO
                                } else {
                                    -exponent * amplitude / (r + core).powf(exponent + 1.0) * d / r
                                }
                            }
                            FieldShape::Lamp { height } => {
                                let q = d.length_squared() + height * height;
                                -amplitude * height / (q * q.sqrt()) * d
                            }
                        };
                    }
                    pose.position += f.step_size * grad;
                    bound(b, &mut pose, false);
                }
                AgentBody::Vehicle(k) => {
                    let kind = &config.kinds.0[usize::from(k.0)];
                    let (s, c) = pose.heading.sin_cos();
                    let mut readings = [0.0; MAX_SENSORS];
                    for (i, sensor) in kind.sensors.iter().enumerate() {
                        let at = pose.position
                            + DVec2::new(
                                c * sensor.position.x - s * sensor.position.y,
                                s * sensor.position.x + c * sensor.position.y,
                            );
                        let mut value = 0.0;
                        for (src, amplitude, shape, modality) in &sources {
                            if *modality == sensor.modality {
                                let d = b.offset(*src, at);
                                value += shape_value(*shape, *amplitude, d.length_squared());
                            }
                        }
                        for (id, p, e) in &carriers {
                            if *id != a.id.0 && e.modality == sensor.modality {
                                let d = b.offset(*p, at);
                                value += shape_value(e.shape, e.amplitude, d.length_squared());
                            }
                        }
                        readings[i] = sensor.gain * value;
                        if config.noise.sensor > 0.0 {
                            let (z0, z1) = deviates(a.id.0, (i / 2) as u64);
                            readings[i] += config.noise.sensor * [z0, z1][i % 2];
                        }
                    }
                    if kind.delay > 0 {
                        // The motors act on the readings of `delay` steps ago; this step's
                        // take the oldest row's place in the ring.
                        let (k, n) = (kind.delay as usize, kind.sensors.len());
                        let mut line = state
                            .delays
                            .iter()
                            .find(|d| d.id == a.id)
                            .cloned()
                            .unwrap_or(DelayState {
                                id: a.id,
                                next: 0,
                                past: vec![0.0; k * n],
                            });
                        let row = line.next as usize * n;
                        for (i, r) in readings.iter_mut().take(n).enumerate() {
                            std::mem::swap(r, &mut line.past[row + i]);
                        }
                        line.next = ((line.next as usize + 1) % k) as u32;
                        delays.borrow_mut().push(line);
                    }
                    let mut wheels = kind.bias;
                    for conn in &kind.connections {
                        wheels[conn.motor] +=
                            conn.weight * response(conn.response, readings[conn.sensor]);
                    }
                    if config.noise.motor > 0.0 {
                        let (z0, z1) = deviates(a.id.0, 2);
                        wheels[0] += config.noise.motor * z0;
                        wheels[1] += config.noise.motor * z1;
                    }
                    let limits = kind.motor_limits;
                    for w in &mut wheels {
                        *w = w
                            .max(limits.min.unwrap_or(f64::NEG_INFINITY))
                            .min(limits.max.unwrap_or(f64::INFINITY));
                    }
                    if kind.controller == Controller::External {
                        // Nothing sets the drives in a run from a file.
                        wheels = [0.0; 2];
                    }
                    let ratio = kind.wheel_radius / kind.body_diameter;
                    let mut turn = kind.heading_step * ratio * (wheels[1] - wheels[0]);
                    if kind.turn == TurnLaw::Atan {
                        turn = turn.atan();
                    }
                    if config.noise.heading > 0.0 {
                        turn += config.noise.heading * deviates(a.id.0, HEADING_PAIR).0;
                    }
                    let step = kind.position_step * ratio * (wheels[1] + wheels[0]);
                    let along = |h: f64| DVec2::new(h.cos(), h.sin());
                    match kind.integrator {
                        Integrator::TurnThenMove => {
                            pose.heading += turn;
                            pose.position += step * along(pose.heading);
                        }
                        Integrator::MoveThenTurn => {
                            pose.position += step * along(pose.heading);
                            pose.heading += turn;
                        }
                        Integrator::Arc => {
                            // The exact arc of radius step/turn: from the centre of the
                            // turning circle, or straight on without a turn.
                            if turn.abs() < 1e-6 {
                                // Where the radius is too large for the formula below to
                                // keep its digits: the chord's series to second order.
                                let chord = step * (1.0 - turn * turn / 24.0);
                                pose.position += chord * along(pose.heading + 0.5 * turn);
                            } else {
                                let radius = step / turn;
                                let (h0, h1) = (pose.heading, pose.heading + turn);
                                pose.position +=
                                    radius * DVec2::new(h1.sin() - h0.sin(), h0.cos() - h1.cos());
                            }
                            pose.heading += turn;
                        }
                    }
                    bound(b, &mut pose, true);
                }
            }
            AgentState { pose, ..*a }
        })
        .collect();
    SimState {
        step: t + 1,
        next_id: state.next_id,
        agents,
        delays: delays.into_inner(),
    }
}
