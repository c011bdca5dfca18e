//! Stimulus sources and the field they make.

use glam::DVec2;
use serde::{Deserialize, Serialize};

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
}

/// What a stimulus is; each sensor responds to one modality only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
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

/// How a source moves; its position at step `t` is a pure function of `t`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
        let mut pose = crate::Pose {
            position: self.position_at(step),
            heading: 0.0,
        };
        if bounds.boundary == crate::Boundary::Torus {
            crate::wrap::apply_boundary(bounds, &mut pose);
        }
        pose.position
    }

    /// Its position at step `step`.
    pub fn position_at(&self, step: u64) -> DVec2 {
        let t = step as f64;
        match &self.motion {
            Motion::Static => self.position,
            Motion::Linear { velocity } => self.position + *velocity * t,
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
                path.push(self.position);
                path.extend_from_slice(points);
                if *looped {
                    path.push(self.position);
                }
                let lengths: Vec<f64> = path.windows(2).map(|w| w[0].distance(w[1])).collect();
                let total: f64 = lengths.iter().sum();
                if total <= 0.0 || *speed <= 0.0 {
                    return self.position;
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

    /// The field value at squared distance `d2` from the source.
    #[inline]
    pub fn value_at_d2(&self, d2: f64) -> f64 {
        match self.shape {
            // Written as the seed writes it: exp(-sigma*(dx**2 + dy**2)).
            FieldShape::Gaussian { sigma } => self.amplitude * (-sigma * d2).exp(),
            FieldShape::InverseSquare { core } => self.amplitude / (1.0 + d2 / (core * core)),
        }
    }

    /// The gradient of the field at offset `delta = p - position`.
    #[inline]
    pub fn gradient_at(&self, delta: DVec2) -> DVec2 {
        let d2 = delta.x * delta.x + delta.y * delta.y;
        match self.shape {
            FieldShape::Gaussian { sigma } => {
                // The seed's f = -2*sigma*(x - m)*exp(-sigma*(x - m)**2), component by component.
                let e = self.amplitude * (-sigma * d2).exp();
                DVec2::new(-2.0 * sigma * delta.x * e, -2.0 * sigma * delta.y * e)
            }
            FieldShape::InverseSquare { core } => {
                let c2 = core * core;
                let q = 1.0 + d2 / c2;
                let k = -2.0 * self.amplitude / (c2 * q * q);
                DVec2::new(k * delta.x, k * delta.y)
            }
        }
    }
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
    fn gradient_matches_finite_differences() {
        let shapes = [
            FieldShape::Gaussian { sigma: 0.7 },
            FieldShape::InverseSquare { core: 0.3 },
        ];
        for shape in shapes {
            let src = Source::light(DVec2::new(0.2, -0.1), 1.5, shape);
            let p = DVec2::new(0.9, 0.4);
            let h = 1e-6;
            let f = |q: DVec2| src.value_at_d2((q - src.position).length_squared());
            let fd = DVec2::new(
                (f(p + DVec2::X * h) - f(p - DVec2::X * h)) / (2.0 * h),
                (f(p + DVec2::Y * h) - f(p - DVec2::Y * h)) / (2.0 * h),
            );
            let g = src.gradient_at(p - src.position);
            assert!((g - fd).length() < 1e-8, "{shape:?}: {g} vs {fd}");
        }
    }
}
