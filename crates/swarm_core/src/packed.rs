//! The packed engine: vehicles stored [`PACK`] to an entity, stepped by vectorised kernels.
//!
//! A [`VehiclePack`] holds up to [`PACK`] vehicles of one kind as arrays, one per field
//! (x, y, heading, and the heading's sine and cosine kept from the last step). One entity
//! per pack instead of per vehicle keeps bevy's fixed cost of an entity (72 bytes measured,
//! more than the whole f32 state of a vehicle) to about one byte a vehicle, and hands each
//! kernel contiguous lanes to vectorise.
//!
//! One system, [`step_packs`], runs the whole tick for each pack while its data are in
//! cache: [`sense_pack`], [`drive_pack`], [`integrate_pack`] and [`wrap_pack`], the same
//! phases and the same arithmetic, in the same order, as the general systems. Readings and
//! wheel speeds live on the stack for the duration of one pack and are never stored: they
//! are functions of the pose and the step.
//!
//! The engine runs in `f64` or `f32` ([`Precision`]); its kernels are compiled for every
//! [`SimdPath`] and give the same bits on each. It covers every scenario without carried
//! sources, noise, moving or scheduled sources and gradient followers
//! ([`unsupported`]); the others run on the general systems.

// The kernels index several arrays of one length with one counter: that is the form the
// vectoriser handles best and the clearest to read next to the scalar systems.
#![allow(clippy::needless_range_loop)]

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{MAX_SENSORS, Pose};
use crate::field::{FieldShape, Source};
use crate::lanes::{Real, SimdPath, dispatch, exp_lanes, sin_cos_lanes};
use crate::parallel::Parallelism;
use crate::resources::{Response, VehicleParams, WorldBounds, min_image};
use crate::sim::SimConfig;
use crate::wrap::{Boundary, reflect_coordinate, wrap_coordinate};

/// Vehicles per pack: the lane count of the kernels' loops.
pub const PACK: usize = 64;

/// The floating-point type the simulation state and arithmetic use.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Precision {
    /// Double precision, the seed-exact default.
    #[default]
    F64,
    /// Single precision: half the memory and twice the lanes; see the README for its error.
    F32,
}

impl Precision {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => f64::NAME,
            Precision::F32 => f32::NAME,
        }
    }
}

/// The SIMD path the packed kernels run on.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimdChoice(pub SimdPath);

/// Up to [`PACK`] vehicles of one kind, as arrays.
///
/// Lanes `len..PACK` are padding: they are stepped like the others (which costs nothing in
/// vector code) but never reported.
#[derive(Component, Clone, Debug)]
pub struct VehiclePack<F: Real> {
    /// The kind of every vehicle in the pack, an index into `VehicleKinds`.
    pub kind: u16,
    /// The number of live lanes.
    pub len: u16,
    /// Each lane's agent id.
    pub id: [u32; PACK],
    /// Positions, x.
    pub x: [F; PACK],
    /// Positions, y.
    pub y: [F; PACK],
    /// Headings, never reduced to a range.
    pub heading: [F; PACK],
    /// `sin(heading)`, as the last integration computed it.
    pub sin: [F; PACK],
    /// `cos(heading)`.
    pub cos: [F; PACK],
}

impl<F: Real> VehiclePack<F> {
    /// An empty pack of kind `kind`; padding lanes sit at the origin facing +x.
    pub fn new(kind: u16) -> Self {
        VehiclePack {
            kind,
            len: 0,
            id: [0; PACK],
            x: [F::ZERO; PACK],
            y: [F::ZERO; PACK],
            heading: [F::ZERO; PACK],
            sin: [F::ZERO; PACK],
            cos: [F::ONE; PACK],
        }
    }

    /// Whether every lane is taken.
    pub fn is_full(&self) -> bool {
        usize::from(self.len) == PACK
    }

    /// Adds vehicle `id` at `pose` (rounded to `F`) in the next free lane.
    pub fn push(&mut self, id: u32, pose: &Pose) {
        let i = usize::from(self.len);
        assert!(i < PACK, "pack is full");
        self.id[i] = id;
        self.x[i] = F::from_f64(pose.position.x);
        self.y[i] = F::from_f64(pose.position.y);
        self.heading[i] = F::from_f64(pose.heading);
        (self.sin[i], self.cos[i]) = F::sin_cos(self.heading[i]);
        self.len += 1;
    }

    /// Lane `i`'s pose, exactly, in f64.
    pub fn pose(&self, i: usize) -> Pose {
        Pose {
            position: glam::DVec2::new(self.x[i].to_f64(), self.y[i].to_f64()),
            heading: self.heading[i].to_f64(),
        }
    }
}

/// One source as a sensor of a packed kind sees it.
#[derive(Clone, Copy, Debug)]
pub struct PackedSource<F> {
    x: F,
    y: F,
    amplitude: F,
    shape: PackedShape<F>,
}

#[derive(Clone, Copy, Debug)]
enum PackedShape<F> {
    /// `exp(neg_sigma * d^2)`.
    Gaussian { neg_sigma: F },
    /// `1 / (1 + d^2 / core2)`.
    InverseSquare { core2: F },
}

/// A sensor of a packed kind, with the sources of its modality in scenario order.
#[derive(Clone, Debug)]
pub struct PackedSensor<F> {
    px: F,
    py: F,
    gain: F,
    sources: Vec<PackedSource<F>>,
}

#[derive(Clone, Copy, Debug)]
enum PackedResponse<F> {
    Linear,
    Inhibitory { level: F },
    Sigmoid { threshold: F, neg_slope: F },
    Peaked { center: F, width: F },
}

#[derive(Clone, Copy, Debug)]
struct PackedConnection<F> {
    sensor: usize,
    motor: usize,
    weight: F,
    response: PackedResponse<F>,
}

/// A vehicle kind's parameters in the engine's precision.
#[derive(Clone, Debug)]
pub struct PackedKind<F> {
    sensors: Vec<PackedSensor<F>>,
    connections: Vec<PackedConnection<F>>,
    bias: [F; 2],
    ratio: F,
    position_step: F,
    heading_step: F,
}

/// The world rectangle in the engine's precision.
#[derive(Clone, Copy, Debug)]
struct PackedBounds<F> {
    min: [F; 2],
    max: [F; 2],
    size: [F; 2],
    boundary: Boundary,
}

/// Everything the kernels read: kinds, sources and bounds, converted once to `F`.
#[derive(Resource, Clone, Debug)]
pub struct PackedModel<F> {
    kinds: Vec<PackedKind<F>>,
    bounds: PackedBounds<F>,
}

/// Why `config` cannot run on the packed engine, or `None` if it can.
pub fn unsupported(config: &SimConfig, has_gradient_followers: bool) -> Option<&'static str> {
    if has_gradient_followers {
        Some("gradient followers")
    } else if config.kinds.0.iter().any(|k| k.carries.is_some()) {
        Some("vehicles that carry sources")
    } else if config.noise.sensor > 0.0 || config.noise.motor > 0.0 {
        Some("sensor or motor noise")
    } else if config.sources.0.iter().any(|s| !s.is_static()) {
        Some("moving or scheduled sources")
    } else {
        None
    }
}

impl<F: Real> PackedModel<F> {
    /// Converts `config` (which [`unsupported`] accepts) to the engine's precision.
    pub fn new(config: &SimConfig) -> Self {
        let f = F::from_f64;
        let source = |s: &Source| PackedSource {
            x: f(s.position.x),
            y: f(s.position.y),
            amplitude: f(s.amplitude),
            shape: match s.shape {
                FieldShape::Gaussian { sigma } => PackedShape::Gaussian {
                    neg_sigma: f(-sigma),
                },
                FieldShape::InverseSquare { core } => PackedShape::InverseSquare {
                    core2: f(core * core),
                },
            },
        };
        let kind = |k: &VehicleParams| PackedKind {
            sensors: k
                .sensors
                .iter()
                .map(|s| PackedSensor {
                    px: f(s.position.x),
                    py: f(s.position.y),
                    gain: f(s.gain),
                    sources: config
                        .sources
                        .0
                        .iter()
                        .filter(|src| src.modality == s.modality)
                        .map(source)
                        .collect(),
                })
                .collect(),
            connections: k
                .connections
                .iter()
                .map(|c| PackedConnection {
                    sensor: c.sensor,
                    motor: c.motor,
                    weight: f(c.weight),
                    response: match c.response {
                        Response::Linear => PackedResponse::Linear,
                        Response::Inhibitory { level } => {
                            PackedResponse::Inhibitory { level: f(level) }
                        }
                        Response::Sigmoid { threshold, slope } => PackedResponse::Sigmoid {
                            threshold: f(threshold),
                            neg_slope: f(-slope),
                        },
                        Response::Peaked { center, width } => PackedResponse::Peaked {
                            center: f(center),
                            width: f(width),
                        },
                    },
                })
                .collect(),
            bias: k.bias.map(f),
            ratio: f(k.wheel_radius / k.body_diameter),
            position_step: f(k.position_step),
            heading_step: f(k.heading_step),
        };
        let b: &WorldBounds = &config.bounds;
        PackedModel {
            kinds: config.kinds.0.iter().map(kind).collect(),
            bounds: PackedBounds {
                min: [f(b.min.x), f(b.min.y)],
                max: [f(b.max.x), f(b.max.y)],
                size: [f(b.size().x), f(b.size().y)],
                boundary: b.boundary,
            },
        }
    }
}

/// The readings of one pack: `[sensor][lane]`, already multiplied by the gains.
pub type PackReadings<F> = [[F; PACK]; MAX_SENSORS];

/// The drive of each motor of one pack: `[motor][lane]`.
pub type PackWheels<F> = [[F; PACK]; 2];

/// Sense: the field at every sensor of every lane, from the cached trigonometry.
#[inline(always)]
pub fn sense_pack<F: Real>(model: &PackedModel<F>, pack: &VehiclePack<F>) -> PackReadings<F> {
    let kind = &model.kinds[usize::from(pack.kind)];
    let b = &model.bounds;
    let torus = b.boundary == Boundary::Torus;
    let mut readings = [[F::ZERO; PACK]; MAX_SENSORS];
    let (mut wx, mut wy, mut t) = ([F::ZERO; PACK], [F::ZERO; PACK], [F::ZERO; PACK]);
    for (acc, sensor) in readings.iter_mut().zip(&kind.sensors) {
        // The seed's body transform, in np.dot's order, as `body_to_world_with` writes it.
        for i in 0..PACK {
            wx[i] = pack.cos[i] * sensor.px + (-pack.sin[i]) * sensor.py + pack.x[i];
            wy[i] = pack.sin[i] * sensor.px + pack.cos[i] * sensor.py + pack.y[i];
        }
        for src in &sensor.sources {
            for i in 0..PACK {
                let (mut dx, mut dy) = (wx[i] - src.x, wy[i] - src.y);
                if torus {
                    dx = min_image(dx, b.size[0]);
                    dy = min_image(dy, b.size[1]);
                }
                t[i] = dx * dx + dy * dy;
            }
            match src.shape {
                PackedShape::Gaussian { neg_sigma } => {
                    for v in t.iter_mut() {
                        *v = neg_sigma * *v;
                    }
                    exp_lanes(&mut t);
                    for i in 0..PACK {
                        acc[i] += src.amplitude * t[i];
                    }
                }
                PackedShape::InverseSquare { core2 } => {
                    for i in 0..PACK {
                        acc[i] += src.amplitude / (F::ONE + t[i] / core2);
                    }
                }
            }
        }
        for v in acc.iter_mut() {
            *v = sensor.gain * *v;
        }
    }
    readings
}

/// Act: the readings through the kind's wiring to the two motors.
#[inline(always)]
pub fn drive_pack<F: Real>(
    model: &PackedModel<F>,
    kind: u16,
    readings: &PackReadings<F>,
) -> PackWheels<F> {
    let kind = &model.kinds[usize::from(kind)];
    let mut wheels = [[kind.bias[0]; PACK], [kind.bias[1]; PACK]];
    let mut t = [F::ZERO; PACK];
    for c in &kind.connections {
        let s = &readings[c.sensor];
        match c.response {
            PackedResponse::Linear => t = *s,
            PackedResponse::Inhibitory { level } => {
                for i in 0..PACK {
                    let v = level - s[i];
                    t[i] = if v > F::ZERO { v } else { F::ZERO };
                }
            }
            PackedResponse::Sigmoid {
                threshold,
                neg_slope,
            } => {
                for i in 0..PACK {
                    t[i] = neg_slope * (s[i] - threshold);
                }
                exp_lanes(&mut t);
                for v in t.iter_mut() {
                    *v = F::ONE / (F::ONE + *v);
                }
            }
            PackedResponse::Peaked { center, width } => {
                for i in 0..PACK {
                    let z = (s[i] - center) / width;
                    t[i] = -(z * z);
                }
                exp_lanes(&mut t);
            }
        }
        let w = &mut wheels[c.motor];
        for i in 0..PACK {
            w[i] += c.weight * t[i];
        }
    }
    wheels
}

/// Integrate: the seed's Euler step, heading first, then the position along the new
/// heading, whose sine and cosine are kept for the next step's sensing.
#[inline(always)]
pub fn integrate_pack<F: Real>(
    model: &PackedModel<F>,
    pack: &mut VehiclePack<F>,
    wheels: &PackWheels<F>,
) {
    let kind = &model.kinds[usize::from(pack.kind)];
    let [left, right] = wheels;
    let mut forward = [F::ZERO; PACK];
    for i in 0..PACK {
        forward[i] = kind.ratio * (right[i] + left[i]);
        let turn = kind.ratio * (right[i] - left[i]);
        pack.heading[i] += kind.heading_step * turn;
    }
    sin_cos_lanes(&pack.heading, &mut pack.sin, &mut pack.cos);
    for i in 0..PACK {
        pack.x[i] += kind.position_step * forward[i] * pack.cos[i];
        pack.y[i] += kind.position_step * forward[i] * pack.sin[i];
    }
}

/// Wrap: the world's edge rule, as `apply_boundary` applies it to one pose.
#[inline(always)]
pub fn wrap_pack<F: Real>(model: &PackedModel<F>, pack: &mut VehiclePack<F>) {
    let b = &model.bounds;
    let ([x0, y0], [x1, y1]) = (b.min, b.max);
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
            for i in 0..PACK {
                pack.x[i] = jump(pack.x[i], x0, x1);
                pack.y[i] = jump(pack.y[i], y0, y1);
            }
        }
        Boundary::Torus => {
            for i in 0..PACK {
                if !(pack.x[i] >= x0 && pack.x[i] < x1 && pack.y[i] >= y0 && pack.y[i] < y1) {
                    pack.x[i] = wrap_coordinate(pack.x[i], x0, x1);
                    pack.y[i] = wrap_coordinate(pack.y[i], y0, y1);
                }
            }
        }
        Boundary::Reflect => {
            for i in 0..PACK {
                let heading = pack.heading[i];
                if pack.x[i] < x0 || pack.x[i] > x1 {
                    pack.x[i] = reflect_coordinate(pack.x[i], x0, x1);
                    pack.heading[i] = F::from_f64(std::f64::consts::PI) - pack.heading[i];
                }
                if pack.y[i] < y0 || pack.y[i] > y1 {
                    pack.y[i] = reflect_coordinate(pack.y[i], y0, y1);
                    pack.heading[i] = -pack.heading[i];
                }
                // A reflecting wall turns the vehicle: its cached trigonometry follows.
                if pack.heading[i] != heading {
                    (pack.sin[i], pack.cos[i]) = F::sin_cos(pack.heading[i]);
                }
            }
        }
        Boundary::Open => {}
    }
}

/// One whole tick of one pack.
#[inline(always)]
pub fn step_pack<F: Real>(model: &PackedModel<F>, pack: &mut VehiclePack<F>) {
    let readings = sense_pack(model, pack);
    let wheels = drive_pack(model, pack.kind, &readings);
    integrate_pack(model, pack, &wheels);
    wrap_pack(model, pack);
}

/// [`step_pack`] compiled for `path`.
pub fn step_pack_on<F: Real>(path: SimdPath, model: &PackedModel<F>, pack: &mut VehiclePack<F>) {
    dispatch!(path, || step_pack(model, pack))
}

/// Steps every pack one tick: sense, act, integrate and wrap, pack by pack.
pub fn step_packs<F: Real>(
    model: Res<PackedModel<F>>,
    simd: Res<SimdChoice>,
    par: Res<Parallelism>,
    mut query: Query<&mut VehiclePack<F>>,
) {
    let (model, path) = (&*model, simd.0);
    if par.enabled {
        query
            .par_iter_mut()
            .batching_strategy(bevy_ecs::batching::BatchingStrategy::fixed(
                (par.batch_size / PACK).max(1),
            ))
            .for_each(|mut pack| step_pack_on(path, model, &mut pack));
    } else {
        for mut pack in &mut query {
            step_pack_on(path, model, &mut pack);
        }
    }
}

/// Groups vehicles (id, kind, pose), in id order, into packs per kind, lazily.
///
/// The iterator knows exactly how many packs it yields, so `World::spawn_batch` reserves its
/// table once and the packs are built straight into it.
pub struct PackIter<F: Real, I> {
    vehicles: I,
    open: Vec<Option<VehiclePack<F>>>,
    remaining: usize,
}

impl<F: Real, I: Iterator<Item = (u32, u16, Pose)>> PackIter<F, I> {
    /// Packs `vehicles`, of which there are `per_kind[k]` of kind `k`.
    pub fn new(vehicles: I, per_kind: &[usize]) -> Self {
        PackIter {
            vehicles,
            open: vec![None; per_kind.len()],
            remaining: per_kind.iter().map(|n| n.div_ceil(PACK)).sum(),
        }
    }
}

impl<F: Real, I: Iterator<Item = (u32, u16, Pose)>> Iterator for PackIter<F, I> {
    type Item = VehiclePack<F>;

    fn next(&mut self) -> Option<VehiclePack<F>> {
        for (id, kind, pose) in self.vehicles.by_ref() {
            let slot = &mut self.open[usize::from(kind)];
            let pack = slot.get_or_insert_with(|| VehiclePack::new(kind));
            pack.push(id, &pose);
            if pack.is_full() {
                self.remaining -= 1;
                return slot.take();
            }
        }
        let last = self.open.iter_mut().find_map(Option::take)?;
        self.remaining -= 1;
        Some(last)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.remaining, Some(self.remaining))
    }
}

impl<F: Real, I: Iterator<Item = (u32, u16, Pose)>> ExactSizeIterator for PackIter<F, I> {}
