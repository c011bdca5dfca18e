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

/// A stimulus source.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// Where the source sits, in world units.
    pub position: DVec2,
    /// The field's value at the source itself.
    pub amplitude: f64,
    /// How the field falls off with distance.
    pub shape: FieldShape,
}

impl Source {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let shapes = [
            FieldShape::Gaussian { sigma: 0.7 },
            FieldShape::InverseSquare { core: 0.3 },
        ];
        for shape in shapes {
            let src = Source {
                position: DVec2::new(0.2, -0.1),
                amplitude: 1.5,
                shape,
            };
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
