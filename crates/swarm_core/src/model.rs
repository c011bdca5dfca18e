//! The configuration in the working precision: what the kernels read.
//!
//! [`Model`] is derived from [`VehicleKinds`], [`WorldBounds`] and [`NoiseSettings`] and rebuilt
//! whenever one of them changes; [`ActiveField`] is derived each tick from the source entities.
//! Neither holds state of its own.

use bevy_ecs::prelude::*;

use crate::bounds::{Boundary, WorldBounds};
use crate::components::{ActiveWindow, N_MOTORS, SourceField, SourceId};
use crate::config::{
    Integrator, MotorLimits, NoiseDistribution, NoiseSettings, Response, SimClock, TurnLaw,
    VehicleKinds, VehicleParams,
};
use crate::field::{Modality, Motion, Shape};
use crate::lanes::Real;

/// How a reading becomes drive along one connection, in the working precision.
#[derive(Clone, Copy, Debug)]
pub(crate) enum ResponseModel<F> {
    /// `s`.
    Linear,
    /// `max(level − s, 0)`.
    Inhibitory { level: F },
    /// `1 / (1 + exp(neg_slope · (s − threshold)))`.
    Sigmoid { threshold: F, neg_slope: F },
    /// `exp(−((s − center) / width)²)`.
    Peaked { center: F, width: F },
    /// `height` if `s ≥ threshold`, else 0.
    Step { threshold: F, height: F },
}

impl<F: Real> ResponseModel<F> {
    fn new(response: Response) -> Self {
        let f = F::from_f64;
        match response {
            Response::Linear => ResponseModel::Linear,
            Response::Inhibitory { level } => ResponseModel::Inhibitory { level: f(level) },
            Response::Sigmoid { threshold, slope } => ResponseModel::Sigmoid {
                threshold: f(threshold),
                neg_slope: f(-slope),
            },
            Response::Peaked { center, width } => ResponseModel::Peaked {
                center: f(center),
                width: f(width),
            },
            Response::Step { threshold, height } => ResponseModel::Step {
                threshold: f(threshold),
                height: f(height),
            },
        }
    }
}

/// `max(level − s, 0)`. Lane loops call the response functions once the response is known,
/// so that the loop has no branch and vectorises.
#[inline(always)]
pub(crate) fn inhibitory<F: Real>(level: F, s: F) -> F {
    let v = level - s;
    if v > F::ZERO { v } else { F::ZERO }
}

/// `1 / (1 + exp(neg_slope · (s − threshold)))`.
#[inline(always)]
pub(crate) fn sigmoid<F: Real>(threshold: F, neg_slope: F, s: F) -> F {
    F::ONE / (F::ONE + F::exp(neg_slope * (s - threshold)))
}

/// `exp(−((s − center) / width)²)`.
#[inline(always)]
pub(crate) fn peaked<F: Real>(center: F, width: F, s: F) -> F {
    let z = (s - center) / width;
    F::exp(-(z * z))
}

/// `height` if `s ≥ threshold`, else 0 (and 0 for a NaN reading).
#[inline(always)]
pub(crate) fn step_response<F: Real>(threshold: F, height: F, s: F) -> F {
    if s >= threshold { height } else { F::ZERO }
}

/// `v` clamped to `[lo, hi]`; a NaN stays NaN.
#[inline(always)]
pub(crate) fn clamp<F: Real>(v: F, lo: F, hi: F) -> F {
    if v < lo {
        lo
    } else if v > hi {
        hi
    } else {
        v
    }
}

/// One sensor of a kind: its body-frame position, gain and modality.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SensorModel<F> {
    pub(crate) x: F,
    pub(crate) y: F,
    pub(crate) gain: F,
    pub(crate) modality: Modality,
    /// An infrared sensor's ray, in the body frame.
    pub(crate) proximity: Option<ProximityModel<F>>,
}

/// A proximity sensor's direction (cosine and sine in the body frame) and range.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ProximityModel<F> {
    pub(crate) cos: F,
    pub(crate) sin: F,
    pub(crate) range: F,
}

/// One sensor-to-motor connection.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ConnectionModel<F> {
    pub(crate) sensor: usize,
    pub(crate) motor: usize,
    pub(crate) weight: F,
    pub(crate) response: ResponseModel<F>,
}

/// A vehicle kind in the working precision.
#[derive(Clone, Debug)]
pub(crate) struct KindModel<F> {
    pub(crate) sensors: Vec<SensorModel<F>>,
    pub(crate) connections: Vec<ConnectionModel<F>>,
    pub(crate) bias: [F; N_MOTORS],
    /// `r / D`.
    pub(crate) ratio: F,
    pub(crate) position_step: F,
    pub(crate) heading_step: F,
    /// The motor limits as `(min, max)`, infinite where absent; `None` when there are none.
    pub(crate) limits: Option<(F, F)>,
    pub(crate) integrator: Integrator,
    pub(crate) turn: TurnLaw,
    /// Whether the wheels are driven from outside ([`crate::Controller::External`]): act is
    /// skipped and the stored [`crate::WheelSpeeds`] drive the vehicle.
    pub(crate) external: bool,
    /// How far from the centre the kind's proximity sensors see: the farthest sensor's
    /// distance plus its range; `None` without proximity sensors.
    pub(crate) sight: Option<F>,
}

impl<F: Real> KindModel<F> {
    fn new(k: &VehicleParams) -> Self {
        let f = F::from_f64;
        KindModel {
            sensors: k
                .sensors
                .iter()
                .map(|s| SensorModel {
                    x: f(s.position.x),
                    y: f(s.position.y),
                    gain: f(s.gain),
                    modality: s.modality,
                    proximity: s.proximity.map(|p| {
                        let (sin, cos) = p.direction.sin_cos();
                        ProximityModel {
                            cos: f(cos),
                            sin: f(sin),
                            range: f(p.range),
                        }
                    }),
                })
                .collect(),
            connections: k
                .connections
                .iter()
                .map(|c| ConnectionModel {
                    sensor: c.sensor,
                    motor: c.motor,
                    weight: f(c.weight),
                    response: ResponseModel::new(c.response),
                })
                .collect(),
            bias: k.bias.map(f),
            ratio: f(k.wheel_radius / k.body_diameter),
            position_step: f(k.position_step),
            heading_step: f(k.heading_step),
            limits: match k.motor_limits {
                MotorLimits {
                    min: None,
                    max: None,
                } => None,
                MotorLimits { min, max } => Some((
                    f(min.unwrap_or(f64::NEG_INFINITY)),
                    f(max.unwrap_or(f64::INFINITY)),
                )),
            },
            integrator: k.integrator,
            turn: k.turn,
            external: k.controller == crate::Controller::External,
            sight: k
                .sensors
                .iter()
                .filter_map(|s| {
                    let p = s.proximity?;
                    let (x, y) = (f(s.position.x), f(s.position.y));
                    Some((x * x + y * y).sqrt() + f(p.range))
                })
                .reduce(|a, b| if b > a { b } else { a }),
        }
    }
}

/// The world rectangle in the working precision.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoundsModel<F> {
    pub(crate) min: [F; 2],
    pub(crate) max: [F; 2],
    pub(crate) size: [F; 2],
    pub(crate) half: [F; 2],
    pub(crate) boundary: Boundary,
}

impl<F: Real> BoundsModel<F> {
    fn new(b: &WorldBounds) -> Self {
        let f = F::from_f64;
        let size = [f(b.size().x), f(b.size().y)];
        BoundsModel {
            min: [f(b.min.x), f(b.min.y)],
            max: [f(b.max.x), f(b.max.y)],
            size,
            half: size.map(|s| F::from_f64(0.5) * s),
            boundary: b.boundary,
        }
    }
}

/// Noise settings in the working precision.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NoiseModel<F> {
    pub(crate) seed: u64,
    pub(crate) sensor: F,
    pub(crate) motor: F,
    pub(crate) heading: F,
    pub(crate) uniform: bool,
}

/// The kinds, the world and the noise in the working precision `F`: derived from
/// [`VehicleKinds`], [`WorldBounds`] and [`NoiseSettings`], and rebuilt in
/// [`crate::SimSystems::Stimuli`] whenever one of them changes.
#[derive(Resource, Clone, Debug)]
pub struct Model<F: Real> {
    pub(crate) kinds: Vec<KindModel<F>>,
    pub(crate) bounds: BoundsModel<F>,
    pub(crate) noise: NoiseModel<F>,
    /// Whether any kind carries a source.
    pub(crate) carriers: bool,
}

impl<F: Real> Model<F> {
    /// The model of `kinds` in `bounds` with `noise`.
    pub fn new(kinds: &VehicleKinds, bounds: &WorldBounds, noise: &NoiseSettings) -> Self {
        Model {
            kinds: kinds.0.iter().map(KindModel::new).collect(),
            bounds: BoundsModel::new(bounds),
            noise: NoiseModel {
                seed: noise.seed,
                sensor: F::from_f64(noise.sensor),
                motor: F::from_f64(noise.motor),
                heading: F::from_f64(noise.heading),
                uniform: noise.distribution == NoiseDistribution::Uniform,
            },
            carriers: kinds.0.iter().any(|k| k.carries.is_some()),
        }
    }
}

/// Rebuilds [`Model`] when the kinds, the world or the noise settings have changed.
pub(crate) fn refresh_model<F: Real>(
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    noise: Res<NoiseSettings>,
    mut model: ResMut<Model<F>>,
) {
    if kinds.is_changed() || bounds.is_changed() || noise.is_changed() {
        *model = Model::new(&kinds, &bounds, &noise);
    }
}

/// One active source as sensing reads it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FieldTerm<F> {
    pub(crate) x: F,
    pub(crate) y: F,
    pub(crate) amplitude: F,
    pub(crate) shape: Shape<F>,
}

/// The sources that shine during this step, where they are now, per modality, in
/// [`SourceId`] order: rebuilt by [`crate::SimSystems::Stimuli`] every tick from the source
/// entities, so sources that move or switch need no state of their own.
#[derive(Resource, Clone, Debug)]
pub struct ActiveField<F: Real> {
    pub(crate) by_modality: [Vec<FieldTerm<F>>; 4],
    /// Every active source, in id order, for point agents (which climb the whole field).
    pub(crate) all: Vec<FieldTerm<F>>,
}

impl<F: Real> Default for ActiveField<F> {
    fn default() -> Self {
        ActiveField {
            by_modality: Default::default(),
            all: Vec::new(),
        }
    }
}

impl<F: Real> ActiveField<F> {
    /// The active sources of `modality`.
    #[inline]
    pub(crate) fn terms(&self, modality: Modality) -> &[FieldTerm<F>] {
        &self.by_modality[modality.index()]
    }
}

/// The scratch list [`update_field`] sorts sources in, kept between ticks.
#[derive(Resource, Default)]
pub(crate) struct SourceScratch(Vec<(SourceId, Modality, FieldTerm<f64>)>);

/// Derives this step's [`ActiveField`] from the source entities: the sources that shine now
/// (their [`ActiveWindow`], if any, holds the step), where they are now (their [`Motion`], and
/// on a torus wrapped into the world, as vehicles are).
pub(crate) fn update_field<F: Real>(
    clock: Res<SimClock>,
    bounds: Res<WorldBounds>,
    sources: Query<(
        &SourceId,
        &SourceField,
        &Modality,
        &Motion,
        Option<&ActiveWindow>,
    )>,
    mut scratch: ResMut<SourceScratch>,
    mut field: ResMut<ActiveField<F>>,
) {
    let step = clock.step;
    let scratch = &mut scratch.0;
    scratch.clear();
    for (id, src, modality, motion, window) in &sources {
        if window.is_some_and(|w| !(w.from <= step && step < w.until)) {
            continue;
        }
        let at = match motion {
            Motion::Static => src.position,
            moving => moving.position_at(src.position, step),
        };
        let at = bounds.wrap_point(at);
        let term = FieldTerm {
            x: at.x,
            y: at.y,
            amplitude: src.amplitude,
            shape: src.shape.in_precision::<f64>(),
        };
        scratch.push((*id, *modality, term));
    }
    scratch.sort_by_key(|(id, _, _)| *id);
    let field = &mut *field;
    for terms in &mut field.by_modality {
        terms.clear();
    }
    field.all.clear();
    let f = F::from_f64;
    for (_, modality, t) in scratch.iter() {
        let term = FieldTerm {
            x: f(t.x),
            y: f(t.y),
            amplitude: f(t.amplitude),
            shape: t.shape.convert::<F>(),
        };
        field.by_modality[modality.index()].push(term);
        field.all.push(term);
    }
}
