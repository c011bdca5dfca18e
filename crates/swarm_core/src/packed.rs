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
//! [`SimdPath`] and give the same bits on each. It covers every scenario without noise,
//! moving or scheduled sources and gradient followers ([`unsupported`]); the others run on
//! the general systems.
//!
//! Carried sources are sensed through the same [`MutualField`] as on the general systems:
//! [`gather_packs`] collects the carriers from the packs in id order and builds the field
//! each tick, and [`sense_pack`] samples it at each live lane's sensors (a gather from the
//! grid, scalar per lane; the rest of the tick stays vectorised).

// The kernels index several arrays of one length with one counter: that is the form the
// vectoriser handles best and the clearest to read next to the scalar systems.
#![allow(clippy::needless_range_loop)]

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{MAX_SENSORS, Pose};
use crate::field::{FieldShape, Modality, Source};
use crate::lanes::{Real, SimdPath, dispatch, exp_lanes, sin_cos_lanes};
use crate::mutual::{Emitter, MutualField, sort_by_id};
use crate::parallel::Parallelism;
use crate::resources::{Response, VehicleKinds, VehicleParams, WorldBounds, min_image};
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
    modality: Modality,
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
                    modality: s.modality,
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

/// The field of carried sources as one tick's sensing reads it.
#[derive(Clone, Copy, Debug)]
pub struct MutualView<'a> {
    /// The field, gathered from this tick's poses.
    pub field: &'a MutualField,
    /// The world, for the exact sum's offsets.
    pub bounds: &'a WorldBounds,
    /// [`MutualField::own_table`]: what each kind's own source adds through the grid.
    pub own: &'a [[f64; MAX_SENSORS]],
}

/// Sense: the field at every sensor of every lane, from the cached trigonometry, plus the
/// sources other vehicles carry when `mutual` is given.
#[inline(always)]
pub fn sense_pack<F: Real>(
    model: &PackedModel<F>,
    pack: &VehiclePack<F>,
    mutual: Option<&MutualView>,
) -> PackReadings<F> {
    let kind = &model.kinds[usize::from(pack.kind)];
    let b = &model.bounds;
    let torus = b.boundary == Boundary::Torus;
    let mut readings = [[F::ZERO; PACK]; MAX_SENSORS];
    let (mut wx, mut wy, mut t) = ([F::ZERO; PACK], [F::ZERO; PACK], [F::ZERO; PACK]);
    for (k, (acc, sensor)) in readings.iter_mut().zip(&kind.sensors).enumerate() {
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
        if let Some(m) = mutual {
            // As `sense_light` adds it: the field at the sensor less the vehicle's own
            // emission, in f64.
            let own = m.own[usize::from(pack.kind)][k];
            let live = usize::from(pack.len);
            let at = |i: usize| glam::DVec2::new(wx[i].to_f64(), wy[i].to_f64());
            match m.field.only_grid(sensor.modality) {
                Some(grid) => {
                    let (mut px, mut py, mut v) = ([0.0; PACK], [0.0; PACK], [0.0; PACK]);
                    for i in 0..PACK {
                        (px[i], py[i]) = (wx[i].to_f64(), wy[i].to_f64());
                    }
                    grid.sample_lanes(&px, &py, live, &mut v);
                    for i in 0..live {
                        acc[i] += F::from_f64((0.0 + v[i]) - own);
                    }
                }
                None => {
                    for i in 0..live {
                        let v = m.field.sample(m.bounds, sensor.modality, at(i), pack.id[i]);
                        acc[i] += F::from_f64(v - own);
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
pub fn step_pack<F: Real>(
    model: &PackedModel<F>,
    mutual: Option<&MutualView>,
    pack: &mut VehiclePack<F>,
) {
    let readings = sense_pack(model, pack, mutual);
    let wheels = drive_pack(model, pack.kind, &readings);
    integrate_pack(model, pack, &wheels);
    wrap_pack(model, pack);
}

/// [`step_pack`] compiled for `path`.
pub fn step_pack_on<F: Real>(
    path: SimdPath,
    model: &PackedModel<F>,
    mutual: Option<&MutualView>,
    pack: &mut VehiclePack<F>,
) {
    // Two copies of the kernel, so that the common one without carried sources carries no
    // trace of the mutual field's code.
    match mutual {
        None => dispatch!(path, || step_pack(model, None, pack)),
        Some(m) => dispatch!(path, || step_pack(model, Some(m), pack)),
    }
}

/// [`sense_pack`] compiled for `path`.
pub fn sense_pack_on<F: Real>(
    path: SimdPath,
    model: &PackedModel<F>,
    mutual: Option<&MutualView>,
    pack: &VehiclePack<F>,
) -> PackReadings<F> {
    dispatch!(path, || sense_pack(model, pack, mutual))
}

/// Builds [`MutualField`] from the carriers in the packs: the packed engine's half of
/// `SimSystems::Stimuli`. A group read from a grid is splatted straight from the packs, in
/// table order and in a fixed number of chunks of packs, in parallel; a group summed exactly
/// is gathered into id order, as on the general engine.
pub fn gather_packs<F: Real>(
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    simd: Res<SimdChoice>,
    mut field: ResMut<MutualField>,
    query: Query<&VehiclePack<F>>,
) {
    let (kinds, path) = (&kinds.0, simd.0);
    let Some(group_of_kind) = field.prepare(kinds) else {
        return;
    };
    let packs: Vec<&VehiclePack<F>> = query.iter().collect();
    for g in 0..field.groups.len() {
        let members: Vec<&VehiclePack<F>> = packs
            .iter()
            .copied()
            .filter(|p| group_of_kind[usize::from(p.kind)] == Some(g))
            .collect();
        let count = members.iter().map(|p| usize::from(p.len)).sum();
        let amplitude = |p: &VehiclePack<F>| {
            kinds[usize::from(p.kind)]
                .carries
                .map_or(0.0, |e| e.amplitude)
        };
        let mut emitters = std::mem::take(&mut field.groups[g].emitters);
        emitters.clear();
        match field.grid_for(g, &bounds, count) {
            Some(grid) => {
                let chunks = crate::mutual::splat_chunks(count).min(members.len());
                let per_chunk = members.len().div_ceil(chunks.max(1)).max(1);
                grid.build_from(chunks, par.enabled, |c, splat| {
                    dispatch!(path, || {
                        let (mut x, mut y) = ([0.0; PACK], [0.0; PACK]);
                        for pack in members.iter().skip(c * per_chunk).take(per_chunk) {
                            for i in 0..PACK {
                                (x[i], y[i]) = (pack.x[i].to_f64(), pack.y[i].to_f64());
                            }
                            splat.add_lanes(&x, &y, usize::from(pack.len), amplitude(pack));
                        }
                    })
                });
            }
            None => {
                for pack in &members {
                    let a = amplitude(pack);
                    emitters.extend((0..usize::from(pack.len)).map(|i| Emitter {
                        id: pack.id[i],
                        position: glam::DVec2::new(pack.x[i].to_f64(), pack.y[i].to_f64()),
                        amplitude: a,
                    }));
                }
                sort_by_id(&mut emitters);
            }
        }
        field.groups[g].emitters = emitters;
    }
}

/// Steps every pack one tick: sense, act, integrate and wrap, pack by pack.
// A system takes each resource it reads as a parameter; bundling them would only hide that.
#[allow(clippy::too_many_arguments)]
pub fn step_packs<F: Real>(
    model: Res<PackedModel<F>>,
    simd: Res<SimdChoice>,
    par: Res<Parallelism>,
    field: Res<MutualField>,
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    mut query: Query<&mut VehiclePack<F>>,
) {
    let (model, path) = (&*model, simd.0);
    let own = match field.is_empty() {
        true => Vec::new(),
        false => field.own_table(&kinds.0),
    };
    let view = MutualView {
        field: &field,
        bounds: &bounds,
        own: &own,
    };
    let mutual = (!field.is_empty()).then_some(&view);
    if par.enabled {
        query
            .par_iter_mut()
            .batching_strategy(bevy_ecs::batching::BatchingStrategy::fixed(
                (par.batch_size / PACK).max(1),
            ))
            .for_each(|mut pack| step_pack_on(path, model, mutual, &mut pack));
    } else {
        for mut pack in &mut query {
            step_pack_on(path, model, mutual, &mut pack);
        }
    }
}

/// Groups vehicles (id, kind, pose), in id order, into packs per kind, lazily. A pack is
/// emitted when it is full or holds its kind's last vehicle.
///
/// The iterator knows exactly how many packs it yields, so `World::spawn_batch` reserves its
/// table once and the packs are built straight into it.
pub struct PackIter<F: Real, I> {
    vehicles: I,
    open: Vec<Option<VehiclePack<F>>>,
    /// Vehicles of each kind not yet packed.
    left: Vec<usize>,
    remaining: usize,
}

impl<F: Real, I: Iterator<Item = (u32, u16, Pose)>> PackIter<F, I> {
    /// Packs `vehicles`, of which there are `per_kind[k]` of kind `k`.
    pub fn new(vehicles: I, per_kind: &[usize]) -> Self {
        PackIter {
            vehicles,
            open: vec![None; per_kind.len()],
            left: per_kind.to_vec(),
            remaining: per_kind.iter().map(|n| n.div_ceil(PACK)).sum(),
        }
    }
}

impl<F: Real, I: Iterator<Item = (u32, u16, Pose)>> Iterator for PackIter<F, I> {
    type Item = VehiclePack<F>;

    fn next(&mut self) -> Option<VehiclePack<F>> {
        for (id, kind, pose) in self.vehicles.by_ref() {
            let k = usize::from(kind);
            let slot = &mut self.open[k];
            let pack = slot.get_or_insert_with(|| VehiclePack::new(kind));
            pack.push(id, &pose);
            self.left[k] = self.left[k].saturating_sub(1);
            // A kind's last pack goes out as soon as it is complete, so that packs of kinds
            // listed one after another come out in id order (carriers are then gathered
            // already sorted).
            if pack.is_full() || self.left[k] == 0 {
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
