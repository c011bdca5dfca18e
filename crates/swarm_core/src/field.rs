//! Stimulus sources and the field they make.
//!
//! [`Source`] is a source as a scenario describes it, plain data; the simulation holds each
//! one as an entity ([`crate::SourceId`], [`crate::SourceField`], [`Modality`], [`Motion`],
//! [`crate::ActiveWindow`]). The field's arithmetic, a source's value and gradient at a squared
//! distance, is written once here ([`Shape`]) and used by the sensing kernels lane by lane, by
//! point agents, and by the renderer's picture of the field alike.

use bevy_ecs::component::Component;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::lanes::Real;

/// The shape of one source's field as a function of the distance `d` to it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum FieldShape {
    /// `amplitude * exp(-sigma * d^2)`, the seed's field.
    Gaussian {
        /// The decay rate `sigma` (not a standard deviation: the seed's convention).
        sigma: f64,
    },
    /// `amplitude / (1 + d^2 / core^2)`: inverse-square far away, finite at the source.
    InverseSquare {
        /// The core radius below which the field flattens.
        core: f64,
    },
    /// `amplitude / (d + core)^exponent`: a power law, finite at the source.
    Power {
        /// The distance added to `d`, at least 1e-30 (a zero core would be infinite at the
        /// source).
        core: f64,
        /// The power, in (0, 64].
        exponent: f64,
    },
    /// `amplitude · height / √(d^2 + height^2)`: a Lambertian lamp `height` above the plane
    /// (its intensity on the floor below it, seen straight up).
    Lamp {
        /// The lamp's height above the plane.
        height: f64,
    },
}

/// What a stimulus is; each sensor responds to one modality only.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Modality {
    /// Light, the seed's stimulus.
    #[default]
    Light,
    /// Heat.
    Heat,
    /// Smell.
    Odour,
    /// Sound.
    Sound,
}

impl Modality {
    /// Every modality, in [`Modality::index`] order.
    pub const ALL: [Modality; 4] = [
        Modality::Light,
        Modality::Heat,
        Modality::Odour,
        Modality::Sound,
    ];

    /// The modality's place in [`Modality::ALL`].
    #[inline]
    pub fn index(self) -> usize {
        match self {
            Modality::Light => 0,
            Modality::Heat => 1,
            Modality::Odour => 2,
            Modality::Sound => 3,
        }
    }
}

/// How a source moves; its position at step `t` is a pure function of `t`.
#[derive(Component, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Motion {
    /// It stays where it is.
    #[default]
    Static,
    /// Straight on at `velocity` world units per step.
    Linear {
        /// The velocity.
        velocity: DVec2,
    },
    /// Round `centre` at `radius`, once every `period` steps, counter-clockwise, starting
    /// at angle `phase`.
    Orbit {
        /// The centre of the orbit.
        centre: DVec2,
        /// The radius.
        radius: f64,
        /// Steps per revolution.
        period: f64,
        /// The angle at step 0, in radians.
        phase: f64,
    },
    /// From its position through `points` in turn at `speed` units per step, then back to
    /// the start when `looped`, or resting at the last point.
    Waypoints {
        /// The points to visit.
        points: Vec<DVec2>,
        /// Distance per step.
        speed: f64,
        /// Return to the start and go round again.
        looped: bool,
    },
}

/// A stimulus source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// Where the source sits, in world units (at step 0, for a moving source).
    pub position: DVec2,
    /// The field's value at the source itself.
    pub amplitude: f64,
    /// How the field falls off with distance.
    pub shape: FieldShape,
    /// What kind of stimulus it is.
    pub modality: Modality,
    /// How it moves.
    pub motion: Motion,
    /// The steps `[from, until)` during which it shines; always when `None`.
    pub active: Option<[u64; 2]>,
}

impl Source {
    /// A static light that is always on, as in the seed.
    pub fn light(position: DVec2, amplitude: f64, shape: FieldShape) -> Self {
        Source {
            position,
            amplitude,
            shape,
            modality: Modality::Light,
            motion: Motion::Static,
            active: None,
        }
    }

    /// Whether it never moves and never switches.
    pub fn is_static(&self) -> bool {
        self.motion == Motion::Static && self.active.is_none()
    }

    /// Whether it shines during step `step`.
    pub fn is_active(&self, step: u64) -> bool {
        self.active
            .is_none_or(|[from, until]| from <= step && step < until)
    }

    /// Where it is at step `step` in `bounds`: [`Source::position_at`], brought back into a
    /// torus world as vehicles are.
    pub fn world_position_at(&self, step: u64, bounds: &crate::WorldBounds) -> DVec2 {
        bounds.wrap_point(self.position_at(step))
    }

    /// Its position at step `step`.
    pub fn position_at(&self, step: u64) -> DVec2 {
        self.motion.position_at(self.position, step)
    }
}

impl Motion {
    /// The position at step `step` of a source that starts at `start`.
    pub fn position_at(&self, start: DVec2, step: u64) -> DVec2 {
        let t = step as f64;
        match self {
            Motion::Static => start,
            Motion::Linear { velocity } => start + *velocity * t,
            Motion::Orbit {
                centre,
                radius,
                period,
                phase,
            } => {
                let angle = phase + std::f64::consts::TAU * t / period;
                *centre + DVec2::new(angle.cos(), angle.sin()) * *radius
            }
            Motion::Waypoints {
                points,
                speed,
                looped,
            } => {
                let mut path = Vec::with_capacity(points.len() + 2);
                path.push(start);
                path.extend_from_slice(points);
                if *looped {
                    path.push(start);
                }
                let lengths: Vec<f64> = path.windows(2).map(|w| w[0].distance(w[1])).collect();
                let total: f64 = lengths.iter().sum();
                if total <= 0.0 || *speed <= 0.0 {
                    return start;
                }
                let mut travelled = speed * t;
                if *looped {
                    travelled %= total;
                } else if travelled >= total {
                    return path[path.len() - 1];
                }
                for (k, len) in lengths.iter().enumerate() {
                    if travelled <= *len && *len > 0.0 {
                        return path[k].lerp(path[k + 1], travelled / len);
                    }
                    travelled -= len;
                }
                path[path.len() - 1]
            }
        }
    }
}

/// A source's shape and amplitude in the working precision: the field's arithmetic, written
/// once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Shape<F> {
    /// `amplitude · exp(neg_sigma · d²)`.
    Gaussian {
        /// `−sigma`.
        neg_sigma: F,
    },
    /// `amplitude / (1 + d² / core²)`.
    InverseSquare {
        /// `core²`.
        core2: F,
    },
    /// `amplitude / (d + core)^exponent`.
    Power {
        /// `core`.
        core: F,
        /// `−exponent`.
        neg_exponent: F,
    },
    /// `amplitude · height / √(d² + height²)`.
    Lamp {
        /// `height`.
        height: F,
        /// `height²`.
        height2: F,
    },
}

impl FieldShape {
    /// The shape in precision `F`.
    pub(crate) fn in_precision<F: Real>(self) -> Shape<F> {
        match self {
            FieldShape::Gaussian { sigma } => Shape::Gaussian {
                neg_sigma: F::from_f64(-sigma),
            },
            FieldShape::InverseSquare { core } => Shape::InverseSquare {
                core2: F::from_f64(core * core),
            },
            FieldShape::Power { core, exponent } => Shape::Power {
                core: F::from_f64(core),
                neg_exponent: F::from_f64(-exponent),
            },
            FieldShape::Lamp { height } => Shape::Lamp {
                height: F::from_f64(height),
                height2: F::from_f64(height * height),
            },
        }
    }
}

impl<F: Real> Shape<F> {
    /// The field of a source of `amplitude` at squared distance `d2`.
    #[inline(always)]
    pub(crate) fn value(self, amplitude: F, d2: F) -> F {
        match self {
            Shape::Gaussian { neg_sigma } => gaussian(amplitude, neg_sigma, d2),
            Shape::InverseSquare { core2 } => inverse_square(amplitude, core2, d2),
            Shape::Power { core, neg_exponent } => power(amplitude, core, neg_exponent, d2),
            Shape::Lamp { height, height2 } => lamp(amplitude, height, height2, d2),
        }
    }

    /// The same shape in precision `G`.
    #[inline]
    pub(crate) fn convert<G: Real>(self) -> Shape<G> {
        let f = |v: F| G::from_f64(v.to_f64());
        match self {
            Shape::Gaussian { neg_sigma } => Shape::Gaussian {
                neg_sigma: f(neg_sigma),
            },
            Shape::InverseSquare { core2 } => Shape::InverseSquare { core2: f(core2) },
            Shape::Power { core, neg_exponent } => Shape::Power {
                core: f(core),
                neg_exponent: f(neg_exponent),
            },
            Shape::Lamp { height, height2 } => Shape::Lamp {
                height: f(height),
                height2: f(height2),
            },
        }
    }

    /// The field's gradient at offset `(dx, dy)` from the source.
    #[inline(always)]
    pub(crate) fn gradient(self, amplitude: F, dx: F, dy: F) -> (F, F) {
        let d2 = dx * dx + dy * dy;
        match self {
            Shape::Gaussian { neg_sigma } => {
                // The seed's f = -2*sigma*(x - m)*exp(-sigma*(x - m)**2), per component.
                let e = gaussian(amplitude, neg_sigma, d2);
                let k = neg_sigma + neg_sigma;
                (k * dx * e, k * dy * e)
            }
            Shape::InverseSquare { core2 } => {
                let q = F::ONE + d2 / core2;
                let k = -(amplitude + amplitude) / (core2 * q * q);
                (k * dx, k * dy)
            }
            Shape::Power { core, neg_exponent } => {
                // d/dd a (d + c)^−p = −p a (d + c)^(−p−1), along the unit offset; none at d = 0.
                let d = d2.sqrt();
                if d == F::ZERO {
                    return (F::ZERO, F::ZERO);
                }
                let v = power(amplitude, core, neg_exponent, d2);
                let k = neg_exponent * v / ((d + core) * d);
                (k * dx, k * dy)
            }
            Shape::Lamp { height, height2 } => {
                let q = d2 + height2;
                let k = -lamp(amplitude, height, height2, d2) / q;
                (k * dx, k * dy)
            }
        }
    }
}

/// `amplitude · exp(neg_sigma · d2)`, written as the seed writes it:
/// `exp(-sigma*(dx**2 + dy**2))`. Lane loops call it once the shape is known, so that the
/// loop has no branch and vectorises.
#[inline(always)]
pub(crate) fn gaussian<F: Real>(amplitude: F, neg_sigma: F, d2: F) -> F {
    amplitude * F::exp(neg_sigma * d2)
}

/// `amplitude / (1 + d2 / core2)`.
#[inline(always)]
pub(crate) fn inverse_square<F: Real>(amplitude: F, core2: F, d2: F) -> F {
    amplitude / (F::ONE + d2 / core2)
}

/// `amplitude · (√d2 + core)^neg_exponent`, as `exp(neg_exponent · ln(√d2 + core))` by the
/// lane functions (the base is at least `core`, a positive normal number).
#[inline(always)]
pub(crate) fn power<F: Real>(amplitude: F, core: F, neg_exponent: F, d2: F) -> F {
    amplitude * F::exp(neg_exponent * F::ln(d2.sqrt() + core))
}

/// `amplitude · height / √(d2 + height2)`.
#[inline(always)]
pub(crate) fn lamp<F: Real>(amplitude: F, height: F, height2: F, d2: F) -> F {
    amplitude * height / (d2 + height2).sqrt()
}

/// The summed field of all `sources` at `point`, in f64 by the engine's arithmetic: the
/// picture a renderer draws (sources where scenario order puts them at step 0).
pub fn field_at(sources: &[Source], bounds: &crate::WorldBounds, point: DVec2) -> f64 {
    let mut total = 0.0;
    for src in sources {
        let d = bounds.offset(src.position, point);
        total += src
            .shape
            .in_precision::<f64>()
            .value(src.amplitude, d.x * d.x + d.y * d.y);
    }
    total
}

/// The distance from `p` to the nearest of `sources` that shines at `step`, where it is
/// then (infinite when none shines): the measure `swarm plot` and sweep metrics report.
pub fn nearest_source_distance(
    sources: &[Source],
    bounds: &crate::WorldBounds,
    step: u64,
    p: DVec2,
) -> f64 {
    sources
        .iter()
        .filter(|s| s.is_active(step))
        .map(|s| bounds.offset(s.position_at(step), p).length())
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_to_the_sources_shining_then_where_they_are_then() {
        let bounds = crate::testing::world(crate::Boundary::Torus);
        let mut moving = Source::light(
            DVec2::new(0.5, 1.0),
            1.0,
            FieldShape::Gaussian { sigma: 1.0 },
        );
        moving.motion = Motion::Linear {
            velocity: DVec2::new(0.1, 0.0),
        };
        let mut switching = Source::light(
            DVec2::new(1.0, 0.6),
            1.0,
            FieldShape::Gaussian { sigma: 1.0 },
        );
        switching.active = Some([10, 20]);
        let sources = [moving.clone(), switching];
        let p = DVec2::new(1.0, 1.0);
        let d = |step| nearest_source_distance(&sources, &bounds, step, p);
        assert!((d(0) - 0.5).abs() < 1e-12, "{}", d(0));
        assert!((d(3) - 0.2).abs() < 1e-12, "{}", d(3));
        // The switched-on source (0.4 away) is nearer than the mover (0.7) while it shines.
        assert!((d(12) - 0.4).abs() < 1e-12, "{}", d(12));
        // Then it is off, and the mover at x = 2.5 is 0.5 away across the seam.
        assert!((d(20) - 0.5).abs() < 1e-12, "{}", d(20));
        // On the torus the mover comes round again: at step 25 it is at x = 3.0, i.e. 1.0.
        assert!(d(25).abs() < 1e-12, "{}", d(25));
        let w = moving.world_position_at(25, &bounds);
        assert!((w - DVec2::new(1.0, 1.0)).length() < 1e-12, "{w}");
        assert_eq!(nearest_source_distance(&[], &bounds, 0, p), f64::INFINITY);
    }

    #[test]
    fn sources_move_and_switch_as_told() {
        let mut s = Source::light(DVec2::ZERO, 1.0, FieldShape::Gaussian { sigma: 1.0 });
        assert!(s.is_static() && s.is_active(0));
        s.motion = Motion::Linear {
            velocity: DVec2::new(0.5, 0.0),
        };
        assert_eq!(s.position_at(4), DVec2::new(2.0, 0.0));
        s.motion = Motion::Orbit {
            centre: DVec2::ONE,
            radius: 2.0,
            period: 8.0,
            phase: 0.0,
        };
        assert!((s.position_at(2) - DVec2::new(1.0, 3.0)).length() < 1e-12);
        s.motion = Motion::Waypoints {
            points: vec![DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0)],
            speed: 0.25,
            looped: false,
        };
        assert!((s.position_at(6) - DVec2::new(1.0, 0.5)).length() < 1e-12);
        assert_eq!(s.position_at(100), DVec2::new(1.0, 1.0));
        s.motion = Motion::Waypoints {
            points: vec![DVec2::new(1.0, 0.0)],
            speed: 0.5,
            looped: true,
        };
        assert!((s.position_at(5) - DVec2::new(0.5, 0.0)).length() < 1e-12);
        s.active = Some([3, 5]);
        assert!(!s.is_active(2) && s.is_active(3) && s.is_active(4) && !s.is_active(5));
    }

    #[test]
    fn gradient_matches_finite_differences_and_values_match_the_formulas() {
        let shapes = [
            FieldShape::Gaussian { sigma: 0.7 },
            FieldShape::InverseSquare { core: 0.3 },
            FieldShape::Power {
                core: 0.1,
                exponent: 2.0,
            },
            FieldShape::Power {
                core: 1e-30,
                exponent: 1.0,
            },
            FieldShape::Lamp { height: 0.4 },
        ];
        for shape in shapes {
            let s = shape.in_precision::<f64>();
            let (a, centre) = (1.5, DVec2::new(0.2, -0.1));
            let p = DVec2::new(0.9, 0.4);
            let h = 1e-6;
            let f = |q: DVec2| s.value(a, (q - centre).length_squared());
            let fd = DVec2::new(
                (f(p + DVec2::X * h) - f(p - DVec2::X * h)) / (2.0 * h),
                (f(p + DVec2::Y * h) - f(p - DVec2::Y * h)) / (2.0 * h),
            );
            let d = p - centre;
            let (gx, gy) = s.gradient(a, d.x, d.y);
            assert!(
                (DVec2::new(gx, gy) - fd).length() < 1e-8,
                "{shape:?}: {gx} {gy} vs {fd}"
            );
            let d2 = d.length_squared();
            let formula = match shape {
                FieldShape::Gaussian { sigma } => a * (-sigma * d2).exp(),
                FieldShape::InverseSquare { core } => a / (1.0 + d2 / (core * core)),
                FieldShape::Power { core, exponent } => a / (d2.sqrt() + core).powf(exponent),
                FieldShape::Lamp { height } => a * height / (d2 + height * height).sqrt(),
            };
            assert!((f(p) - formula).abs() <= 8e-16 * formula, "{shape:?}");
        }
    }
}
