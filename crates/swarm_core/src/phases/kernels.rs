//! The four phases of a vehicle's tick over one chunk of [`LANES`] vehicles of one kind,
//! each written once, generic over the precision and (for readings) the sensor count.
//!
//! The arguments are arrays of components, straight from bevy's table columns or padded
//! copies of a short last chunk. The loops run over all lanes with no dependence between
//! them, so the compiler vectorises them at the width of the calling [`crate::SimdPath`], and a
//! lane's result does not depend on which chunk, batch or thread it was computed in.

// The kernels index several arrays of one length with one counter: the form the vectoriser
// handles best.
#![expect(
    clippy::needless_range_loop,
    reason = "lane loops index several arrays"
)]

use crate::bodies::{BodyView, Rays};
use crate::bounds::{Boundary, near_image, reflect_coordinate, wrap_coordinate};
use crate::components::{
    AgentId, Heading, HeadingTrig, N_MOTORS, Position, SensorReadings, WheelSpeeds,
};
use crate::config::{Integrator, TurnLaw};
use crate::field::{Shape, gaussian, inverse_square, lamp, power};
use crate::lanes::{LANES, Real, atan, sin_cos_lanes};
use crate::model::{
    ActiveField, BoundsModel, KindModel, NoiseModel, ResponseModel, clamp, inhibitory, peaked,
    sigmoid, step_response,
};
use crate::mutual::MutualView;
use crate::noise::{HEADING_PAIR, MOTOR_PAIR, deviate_pairs, widen};

/// The world position of body-frame point `(px, py)` of a vehicle at `(x, y)` whose heading
/// has sine `sin` and cosine `cos`: the seed's affine body transform, in the order `np.dot`
/// sums it.
#[inline(always)]
pub(crate) fn body_to_world<F: Real>(x: F, y: F, sin: F, cos: F, px: F, py: F) -> (F, F) {
    (cos * px + (-sin) * py + x, sin * px + cos * py + y)
}

/// What sensing needs besides the vehicles.
pub(crate) struct SenseContext<'a, F: Real> {
    /// This step's sources.
    pub(crate) field: &'a ActiveField<F>,
    /// The world.
    pub(crate) bounds: BoundsModel<F>,
    /// The carried sources, when any vehicle carries one.
    pub(crate) mutual: Option<MutualView<'a>>,
    /// Obstacles and other bodies, when proximity sensors or shadows read them.
    pub(crate) bodies: Option<BodyView<'a, F>>,
    /// Noise.
    pub(crate) noise: NoiseModel<F>,
    /// This step's noise key.
    pub(crate) key: u64,
}

/// Lanes of one quantity per sensor or per motor: `[channel][lane]`.
pub(crate) type ByChannel<F, const N: usize> = [[F; LANES]; N];

/// Sense: every sensor of every lane reads the field of its modality from this tick's poses
/// (and the sources other vehicles carry), times its gain, plus sensor noise. Returns the
/// readings by sensor; [`store_readings`] writes them to the components. `near` is scratch
/// for the bodies proximity sensors may see, kept from chunk to chunk to save allocations.
#[inline(always)]
#[expect(
    clippy::too_many_arguments,
    reason = "a chunk's columns, its kind and scratch"
)]
pub(crate) fn sense<F: Real, const S: usize>(
    cx: &SenseContext<'_, F>,
    kind: &KindModel<F>,
    kind_index: usize,
    ids: &[AgentId; LANES],
    live: usize,
    pos: &[Position<F>; LANES],
    trig: &[HeadingTrig<F>; LANES],
    near: &mut Vec<u32>,
) -> ByChannel<F, S> {
    let b = &cx.bounds;
    let torus = b.boundary == Boundary::Torus;
    // The pose by coordinate, read once for all sensors.
    let (mut x, mut y, mut sin, mut cos) = (
        [F::ZERO; LANES],
        [F::ZERO; LANES],
        [F::ZERO; LANES],
        [F::ZERO; LANES],
    );
    for i in 0..LANES {
        (x[i], y[i], sin[i], cos[i]) = (pos[i].x, pos[i].y, trig[i].sin, trig[i].cos);
    }
    let mut readings = [[F::ZERO; LANES]; S];
    // Every proximity sensor's ray, by sensor and lane: from `ray_o[k]` along `ray_d[k]`, of
    // the sensor's length.
    let mut ray_o = [[[F::ZERO; LANES]; 2]; S];
    let mut ray_d = [[[F::ZERO; LANES]; 2]; S];
    if cx.bodies.is_some() && kind.sight.is_some() {
        for (k, sensor) in kind.sensors.iter().take(S).enumerate() {
            let Some(ray) = sensor.proximity else {
                continue;
            };
            for i in 0..LANES {
                let (wx, wy) = body_to_world(x[i], y[i], sin[i], cos[i], sensor.x, sensor.y);
                let ux = cos[i] * ray.cos - sin[i] * ray.sin;
                let uy = sin[i] * ray.cos + cos[i] * ray.sin;
                (ray_o[k][0][i], ray_o[k][1][i]) = (wx, wy);
                (ray_d[k][0][i], ray_d[k][1][i]) = (ux * ray.range, uy * ray.range);
            }
        }
    }
    // For each lane, the first body or obstacle along each of its proximity sensors' rays,
    // as a fraction of the ray (walls aside, 1 for none): `seen[i][k]` for sensor `k`. The
    // rays of one vehicle are the lanes here, so that every body and obstacle it may see is
    // tested against all of them at once.
    let mut seen = [[F::ONE; S]; LANES];
    if let (Some(view), Some(sight)) = (&cx.bodies, kind.sight) {
        let reach = view.reach(sight);
        for i in 0..live {
            near.clear();
            view.candidates(ids[i].0, [x[i], y[i]], reach, near);
            let obstacles = view.obstacles([x[i], y[i]]);
            if near.is_empty() && obstacles.is_empty() {
                continue;
            }
            let mut rays = Rays {
                o: [[F::ZERO; S]; 2],
                d: [[F::ZERO; S]; 2],
                a: [F::ZERO; S],
                live: [false; S],
            };
            for (k, sensor) in kind.sensors.iter().take(S).enumerate() {
                let Some(ray) = sensor.proximity else {
                    continue;
                };
                for c in 0..2 {
                    rays.o[c][k] = ray_o[k][c][i];
                    rays.d[c][k] = ray_d[k][c][i];
                }
                rays.a[k] = ray.range * ray.range;
                rays.live[k] = true;
            }
            view.nearest(near, obstacles, &rays, &mut seen[i]);
        }
    }
    for (k, acc) in readings.iter_mut().enumerate() {
        let sensor = &kind.sensors[k];
        if sensor.proximity.is_some() {
            // An infrared sensor: the first wall, body or obstacle along its ray.
            if let Some(view) = &cx.bodies {
                let mut first = [F::ONE; LANES];
                for i in 0..LANES {
                    first[i] = seen[i][k];
                }
                let [ox, oy] = &ray_o[k];
                let [dx, dy] = &ray_d[k];
                view.proximity(&first, live, [ox, oy], [dx, dy], acc);
            }
            for v in acc.iter_mut() {
                *v = sensor.gain * *v;
            }
            continue;
        }
        let (mut wx, mut wy) = ([F::ZERO; LANES], [F::ZERO; LANES]);
        for i in 0..LANES {
            (wx[i], wy[i]) = body_to_world(x[i], y[i], sin[i], cos[i], sensor.x, sensor.y);
        }
        let shadows = cx.bodies.as_ref().filter(|v| v.model.occlusion);
        for term in cx.field.terms(sensor.modality) {
            let mut d2 = [F::ZERO; LANES];
            if torus {
                for i in 0..LANES {
                    let dx = near_image(wx[i] - term.x, b.size[0], b.half[0]);
                    let dy = near_image(wy[i] - term.y, b.size[1], b.half[1]);
                    d2[i] = dx * dx + dy * dy;
                }
            } else {
                for i in 0..LANES {
                    let (dx, dy) = (wx[i] - term.x, wy[i] - term.y);
                    d2[i] = dx * dx + dy * dy;
                }
            }
            // Lanes whose segment to the source an obstacle cuts sense nothing of it.
            let lit = shadows.map(|view| {
                let mut lit = [true; LANES];
                for i in 0..live {
                    let (mut dx, mut dy) = (term.x - wx[i], term.y - wy[i]);
                    if torus {
                        dx = near_image(dx, b.size[0], b.half[0]);
                        dy = near_image(dy, b.size[1], b.half[1]);
                    }
                    lit[i] = !view.shadowed([wx[i], wy[i]], [dx, dy]);
                }
                lit
            });
            let lit = lit.as_ref();
            let a = term.amplitude;
            match term.shape {
                Shape::Gaussian { neg_sigma } => {
                    add_lanes(acc, lit, |i| gaussian(a, neg_sigma, d2[i]));
                }
                Shape::InverseSquare { core2 } => {
                    add_lanes(acc, lit, |i| inverse_square(a, core2, d2[i]));
                }
                Shape::Power { core, neg_exponent } => {
                    add_lanes(acc, lit, |i| power(a, core, neg_exponent, d2[i]));
                }
                Shape::Lamp { height, height2 } => {
                    add_lanes(acc, lit, |i| lamp(a, height, height2, d2[i]));
                }
            }
        }
        if let Some(m) = &cx.mutual {
            m.add_lanes(kind_index, k, sensor.modality, &wx, &wy, ids, live, acc);
        }
        for v in acc.iter_mut() {
            *v = sensor.gain * *v;
        }
    }
    let sigma = cx.noise.sensor;
    if sigma > F::ZERO {
        let (mut a, mut z) = ([0f32; LANES], [0f32; LANES]);
        for pair in 0..S.div_ceil(2) {
            let (first, second) = (2 * pair, 2 * pair + 1);
            deviate_pairs(cx.key, ids, pair as u64, cx.noise.uniform, &mut a, &mut z);
            for i in 0..LANES {
                readings[first][i] += sigma * widen::<F>(a[i]);
            }
            if second < S {
                for i in 0..LANES {
                    readings[second][i] += sigma * widen::<F>(z[i]);
                }
            }
        }
    }
    readings
}

/// Adds `value(i)` to every lane of `acc`, or, with shadows, to the lanes `lit` marks.
#[inline(always)]
fn add_lanes<F: Real>(
    acc: &mut [F; LANES],
    lit: Option<&[bool; LANES]>,
    value: impl Fn(usize) -> F,
) {
    match lit {
        None => {
            for i in 0..LANES {
                acc[i] += value(i);
            }
        }
        Some(lit) => {
            for i in 0..LANES {
                if lit[i] {
                    acc[i] += value(i);
                }
            }
        }
    }
}

/// Writes readings by sensor into the components.
#[inline(always)]
pub(crate) fn store_readings<F: Real, const S: usize>(
    readings: &ByChannel<F, S>,
    out: &mut [SensorReadings<F, S>; LANES],
) {
    for i in 0..LANES {
        let mut row = [F::ZERO; S];
        for k in 0..S {
            row[k] = readings[k][i];
        }
        out[i].0 = row;
    }
}

/// Reads the components' readings by sensor.
#[inline(always)]
pub(crate) fn load_readings<F: Real, const S: usize>(
    readings: &[SensorReadings<F, S>; LANES],
) -> ByChannel<F, S> {
    let mut by_sensor = [[F::ZERO; LANES]; S];
    for i in 0..LANES {
        for k in 0..S {
            by_sensor[k][i] = readings[i].0[k];
        }
    }
    by_sensor
}

/// What acting needs besides the vehicles.
pub(crate) struct ActContext<F> {
    /// Noise.
    pub(crate) noise: NoiseModel<F>,
    /// This step's noise key.
    pub(crate) key: u64,
}

/// Act: the readings through the kind's wiring to the two motors, plus motor noise. Returns
/// the drive by motor; [`store_wheels`] writes it to the components.
#[inline(always)]
pub(crate) fn act<F: Real, const S: usize>(
    cx: &ActContext<F>,
    kind: &KindModel<F>,
    ids: &[AgentId; LANES],
    readings: &ByChannel<F, S>,
) -> ByChannel<F, N_MOTORS> {
    let mut wheels = [[kind.bias[0]; LANES], [kind.bias[1]; LANES]];
    for c in &kind.connections {
        // `VehicleParams::check` keeps both in range; the clamps only spare the loop its
        // bounds checks.
        debug_assert!(c.sensor < S && c.motor < N_MOTORS);
        let s = &readings[c.sensor.min(S.saturating_sub(1))];
        let (w, weight) = (&mut wheels[c.motor % N_MOTORS], c.weight);
        match c.response {
            ResponseModel::Linear => {
                for i in 0..LANES {
                    w[i] += weight * s[i];
                }
            }
            ResponseModel::Inhibitory { level } => {
                for i in 0..LANES {
                    w[i] += weight * inhibitory(level, s[i]);
                }
            }
            ResponseModel::Sigmoid {
                threshold,
                neg_slope,
            } => {
                for i in 0..LANES {
                    w[i] += weight * sigmoid(threshold, neg_slope, s[i]);
                }
            }
            ResponseModel::Peaked { center, width } => {
                for i in 0..LANES {
                    w[i] += weight * peaked(center, width, s[i]);
                }
            }
            ResponseModel::Step { threshold, height } => {
                for i in 0..LANES {
                    w[i] += weight * step_response(threshold, height, s[i]);
                }
            }
        }
    }
    let sigma = cx.noise.motor;
    if sigma > F::ZERO {
        let (mut a, mut z) = ([0f32; LANES], [0f32; LANES]);
        deviate_pairs(cx.key, ids, MOTOR_PAIR, cx.noise.uniform, &mut a, &mut z);
        for i in 0..LANES {
            wheels[0][i] += sigma * widen::<F>(a[i]);
            wheels[1][i] += sigma * widen::<F>(z[i]);
        }
    }
    if let Some((lo, hi)) = kind.limits {
        for w in &mut wheels {
            for v in w.iter_mut() {
                *v = clamp(*v, lo, hi);
            }
        }
    }
    wheels
}

/// Writes the drive by motor into the components.
#[inline(always)]
pub(crate) fn store_wheels<F: Real>(
    wheels: &ByChannel<F, N_MOTORS>,
    out: &mut [WheelSpeeds<F>; LANES],
) {
    for i in 0..LANES {
        out[i].0 = [wheels[0][i], wheels[1][i]];
    }
}

/// Reads the components' drive by motor.
#[inline(always)]
pub(crate) fn load_wheels<F: Real>(wheels: &[WheelSpeeds<F>; LANES]) -> ByChannel<F, N_MOTORS> {
    let mut by_motor = [[F::ZERO; LANES]; N_MOTORS];
    for i in 0..LANES {
        [by_motor[0][i], by_motor[1][i]] = wheels[i].0;
    }
    by_motor
}

/// Integrate: the heading change (the kind's [`TurnLaw`], plus heading noise) and the forward
/// step, combined by
/// the kind's [`Integrator`]; the new heading's sine and cosine are kept for the next step's
/// sensing. The default, the seed's Euler step, turns first and then moves along the new
/// heading.
#[inline(always)]
pub(crate) fn integrate<F: Real>(
    cx: &ActContext<F>,
    kind: &KindModel<F>,
    ids: &[AgentId; LANES],
    wheels: &ByChannel<F, N_MOTORS>,
    pos: &mut [Position<F>; LANES],
    heading: &mut [Heading<F>; LANES],
    trig: &mut [HeadingTrig<F>; LANES],
) {
    let sigma = cx.noise.heading;
    if kind.integrator == Integrator::TurnThenMove
        && kind.turn == TurnLaw::Linear
        && sigma <= F::ZERO
    {
        seed_step(kind, wheels, pos, heading, trig);
    } else {
        general_step(cx, kind, ids, wheels, pos, heading, trig);
    }
}

/// [`integrate`] for every rule but the seed's, kept out of line so that the fused kernel of
/// a seed-like kind stays as small as before the rules existed (inlined, it cost the f32
/// tick 5 to 8 %); it runs at the baseline vector width, with the same bits.
#[inline(never)]
fn general_step<F: Real>(
    cx: &ActContext<F>,
    kind: &KindModel<F>,
    ids: &[AgentId; LANES],
    wheels: &ByChannel<F, N_MOTORS>,
    pos: &mut [Position<F>; LANES],
    heading: &mut [Heading<F>; LANES],
    trig: &mut [HeadingTrig<F>; LANES],
) {
    let [left, right] = wheels;
    let sigma = cx.noise.heading;
    let mut forward = [F::ZERO; LANES];
    let mut turn = [F::ZERO; LANES];
    for i in 0..LANES {
        forward[i] = kind.ratio * (right[i] + left[i]);
        turn[i] = kind.heading_step * (kind.ratio * (right[i] - left[i]));
    }
    if kind.turn == TurnLaw::Atan {
        for t in turn.iter_mut() {
            *t = atan(*t);
        }
    }
    if sigma > F::ZERO {
        let (mut a, mut z) = ([0f32; LANES], [0f32; LANES]);
        deviate_pairs(cx.key, ids, HEADING_PAIR, cx.noise.uniform, &mut a, &mut z);
        for i in 0..LANES {
            turn[i] += sigma * widen::<F>(a[i]);
        }
    }
    let mut h = [F::ZERO; LANES];
    for i in 0..LANES {
        h[i] = heading[i].0 + turn[i];
    }
    match kind.integrator {
        Integrator::TurnThenMove => {}
        Integrator::MoveThenTurn => {
            // Along the old heading, whose sine and cosine the last step kept.
            for i in 0..LANES {
                pos[i].x += kind.position_step * forward[i] * trig[i].cos;
                pos[i].y += kind.position_step * forward[i] * trig[i].sin;
            }
        }
        Integrator::Arc => {
            // The chord of the arc: length 2 (s/θ) sin(θ/2) = s · sinc(θ/2), at the heading
            // halfway through the turn θ.
            let half = F::from_f64(0.5);
            let (mut mid, mut half_turn) = ([F::ZERO; LANES], [F::ZERO; LANES]);
            for i in 0..LANES {
                half_turn[i] = half * turn[i];
                mid[i] = heading[i].0 + half_turn[i];
            }
            let (mut s_half, mut c_half) = ([F::ZERO; LANES], [F::ZERO; LANES]);
            sin_cos_lanes(&half_turn, &mut s_half, &mut c_half);
            let (mut s_mid, mut c_mid) = ([F::ZERO; LANES], [F::ZERO; LANES]);
            sin_cos_lanes(&mid, &mut s_mid, &mut c_mid);
            for i in 0..LANES {
                let sinc = if half_turn[i] == F::ZERO {
                    F::ONE
                } else {
                    s_half[i] / half_turn[i]
                };
                let chord = kind.position_step * forward[i] * sinc;
                pos[i].x += chord * c_mid[i];
                pos[i].y += chord * s_mid[i];
            }
        }
    }
    for i in 0..LANES {
        heading[i].0 = h[i];
    }
    let (mut sin, mut cos) = ([F::ZERO; LANES], [F::ZERO; LANES]);
    sin_cos_lanes(&h, &mut sin, &mut cos);
    for i in 0..LANES {
        trig[i] = HeadingTrig {
            sin: sin[i],
            cos: cos[i],
        };
    }
    if kind.integrator == Integrator::TurnThenMove {
        for i in 0..LANES {
            pos[i].x += kind.position_step * forward[i] * cos[i];
            pos[i].y += kind.position_step * forward[i] * sin[i];
        }
    }
}

/// The seed's step in one pass: turn, then move along the new heading; the same operations
/// as [`integrate`]'s general path with `TurnThenMove`, `Linear` and no heading noise, fused
/// into two loops.
#[inline(always)]
fn seed_step<F: Real>(
    kind: &KindModel<F>,
    wheels: &ByChannel<F, N_MOTORS>,
    pos: &mut [Position<F>; LANES],
    heading: &mut [Heading<F>; LANES],
    trig: &mut [HeadingTrig<F>; LANES],
) {
    let [left, right] = wheels;
    let mut forward = [F::ZERO; LANES];
    let mut h = [F::ZERO; LANES];
    for i in 0..LANES {
        forward[i] = kind.ratio * (right[i] + left[i]);
        let turn = kind.ratio * (right[i] - left[i]);
        h[i] = heading[i].0 + kind.heading_step * turn;
        heading[i].0 = h[i];
    }
    let (mut sin, mut cos) = ([F::ZERO; LANES], [F::ZERO; LANES]);
    sin_cos_lanes(&h, &mut sin, &mut cos);
    for i in 0..LANES {
        trig[i] = HeadingTrig {
            sin: sin[i],
            cos: cos[i],
        };
        pos[i].x += kind.position_step * forward[i] * cos[i];
        pos[i].y += kind.position_step * forward[i] * sin[i];
    }
}

/// The edge rule on positions alone; returns, per lane, 1 where a wall reflected the x
/// coordinate, 2 where it reflected y (3 for both), 0 elsewhere.
#[inline(always)]
pub(crate) fn bound_positions<F: Real, const L: usize>(
    b: &BoundsModel<F>,
    pos: &mut [Position<F>; L],
) -> [u8; L] {
    let ([x0, y0], [x1, y1]) = (b.min, b.max);
    let mut flips = [0u8; L];
    match b.boundary {
        Boundary::SeedJump => {
            let jump = |v: F, lo: F, hi: F| {
                if v < lo {
                    hi
                } else if v > hi {
                    lo
                } else {
                    v
                }
            };
            for p in pos.iter_mut() {
                p.x = jump(p.x, x0, x1);
                p.y = jump(p.y, y0, y1);
            }
        }
        Boundary::Torus => {
            for p in pos.iter_mut() {
                if !(p.x >= x0 && p.x < x1 && p.y >= y0 && p.y < y1) {
                    p.x = wrap_coordinate(p.x, x0, x1);
                    p.y = wrap_coordinate(p.y, y0, y1);
                }
            }
        }
        Boundary::Reflect => {
            for (p, flip) in pos.iter_mut().zip(&mut flips) {
                if p.x < x0 || p.x > x1 {
                    p.x = reflect_coordinate(p.x, x0, x1);
                    *flip |= 1;
                }
                if p.y < y0 || p.y > y1 {
                    p.y = reflect_coordinate(p.y, y0, y1);
                    *flip |= 2;
                }
            }
        }
        Boundary::Walls => {
            for p in pos.iter_mut() {
                p.x = clamp(p.x, x0, x1);
                p.y = clamp(p.y, y0, y1);
            }
        }
        Boundary::Open => {}
    }
    flips
}

/// Boundary: the edge rule; a reflecting wall also mirrors the heading (`π − θ` off a wall
/// across x, `−θ` off one across y), and the cached sine and cosine follow it.
#[inline(always)]
pub(crate) fn boundary<F: Real>(
    b: &BoundsModel<F>,
    pos: &mut [Position<F>; LANES],
    heading: &mut [Heading<F>; LANES],
    trig: &mut [HeadingTrig<F>; LANES],
) {
    let flips = bound_positions(b, pos);
    if b.boundary != Boundary::Reflect {
        return;
    }
    let pi = F::from_f64(std::f64::consts::PI);
    for i in 0..LANES {
        if flips[i] != 0 {
            let mut h = heading[i].0;
            if flips[i] & 1 != 0 {
                h = pi - h;
            }
            if flips[i] & 2 != 0 {
                h = -h;
            }
            heading[i].0 = h;
            trig[i] = HeadingTrig::of(h);
        }
    }
}
