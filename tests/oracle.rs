//! A plain scalar stepper of the model, written apart from the engine for these tests only:
//! one agent at a time, in f64 with the standard library's `exp`, `sin_cos` and `rem_euclid`,
//! straight from the README's description of a tick. The engine must agree with it to
//! rounding from any state, for every scenario.

use glam::DVec2;
use swarm_core::{
    AgentBody, AgentState, Boundary, FieldShape, MAX_SENSORS, Pose, Response, SimConfig, SimState,
    WorldBounds, normal_pair, step_key,
};

/// The field of one source of `shape` and `amplitude` at squared distance `d2`.
fn shape_value(shape: FieldShape, amplitude: f64, d2: f64) -> f64 {
    match shape {
        FieldShape::Gaussian { sigma } => amplitude * (-sigma * d2).exp(),
        FieldShape::InverseSquare { core } => amplitude / (1.0 + d2 / (core * core)),
    }
}

fn response(r: Response, s: f64) -> f64 {
    match r {
        Response::Linear => s,
        Response::Inhibitory { level } => (level - s).max(0.0),
        Response::Sigmoid { threshold, slope } => 1.0 / (1.0 + (-slope * (s - threshold)).exp()),
        Response::Peaked { center, width } => (-((s - center) / width).powi(2)).exp(),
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
                            let (z0, z1) = normal_pair::<f64>(key, a.id.0, (i / 2) as u64);
                            readings[i] += config.noise.sensor * [z0, z1][i % 2];
                        }
                    }
                    let mut wheels = kind.bias;
                    for conn in &kind.connections {
                        wheels[conn.motor] +=
                            conn.weight * response(conn.response, readings[conn.sensor]);
                    }
                    if config.noise.motor > 0.0 {
                        let (z0, z1) = normal_pair::<f64>(key, a.id.0, 2);
                        wheels[0] += config.noise.motor * z0;
                        wheels[1] += config.noise.motor * z1;
                    }
                    let ratio = kind.wheel_radius / kind.body_diameter;
                    pose.heading += kind.heading_step * ratio * (wheels[1] - wheels[0]);
                    let forward = kind.position_step * ratio * (wheels[1] + wheels[0]);
                    pose.position += forward * DVec2::new(pose.heading.cos(), pose.heading.sin());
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
    }
}
