//! The world rectangle, its edge rule, and the coordinate arithmetic of each rule.

use bevy_ecs::resource::Resource;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::lanes::Real;

/// The edge rule of the world rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Boundary {
    /// The seed's rule: a coordinate below the minimum jumps to exactly the maximum, and one
    /// above the maximum jumps to exactly the minimum. A jump, not a modular wrap.
    #[default]
    SeedJump,
    /// A true torus: coordinates wrap modulo the size, and sensing uses minimum-image offsets.
    Torus,
    /// Reflecting walls: the position is mirrored back inside and the heading mirrored.
    Reflect,
    /// An open plane: nothing happens at the rectangle's edges.
    Open,
    /// Solid walls: a vehicle's body stays inside, its centre at least its radius from every
    /// edge, pushed back and sliding along a wall it drives into with its heading unchanged
    /// (by the contacts set, [`crate::SimSystems::Contacts`]); a point agent stays within the
    /// rectangle.
    Walls,
}

/// The world rectangle and what happens at its edges.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldBounds {
    /// The lower-left corner.
    pub min: DVec2,
    /// The upper-right corner.
    pub max: DVec2,
    /// The edge rule.
    pub boundary: Boundary,
}

impl WorldBounds {
    /// The rectangle's width and height.
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }

    /// The offset from `from` to `to`, as the boundary sees it: on a torus the minimum image,
    /// elsewhere the plain difference. For analyses (distances in plots and sweep metrics);
    /// sensing uses the lane form of the same rule.
    #[inline]
    pub fn offset(&self, from: DVec2, to: DVec2) -> DVec2 {
        let d = to - from;
        match self.boundary {
            Boundary::Torus => {
                let size = self.size();
                DVec2::new(min_image(d.x, size.x), min_image(d.y, size.y))
            }
            _ => d,
        }
    }

    /// `p` brought into the world as the torus brings vehicles (a source that moves round a
    /// torus comes back in); unchanged under the other rules.
    pub fn wrap_point(&self, p: DVec2) -> DVec2 {
        match self.boundary {
            Boundary::Torus => DVec2::new(
                wrap_coordinate(p.x, self.min.x, self.max.x),
                wrap_coordinate(p.y, self.min.y, self.max.y),
            ),
            _ => p,
        }
    }
}

/// The offset `d` folded to the nearest periodic image: the torus's minimum-image convention.
///
/// Ties round to even; they cannot occur for points inside the world, where |d| < period.
#[inline(always)]
pub(crate) fn min_image<F: Real>(d: F, period: F) -> F {
    let folded = d - period * (d / period).round_even();
    if d.abs() <= F::from_f64(0.5) * period {
        d
    } else {
        folded
    }
}

/// The minimum image of offsets below 1.5 periods, which is every offset from a sensor to a
/// source when both are within a body length of the world (sources are wrapped into it and
/// vehicles stay in it): one period off or on, and no division. It gives [`min_image`]'s bits
/// except within an ulp of half a period, where the two images are equally near and
/// [`min_image`]'s rounded quotient may pick the other.
///
/// Written as selects, so that loops over lanes vectorise: `d − 0` and `d + (−0)` are `d`
/// whatever its sign, so the image not taken changes nothing, and the bits are those of
/// subtracting or adding a period only where `d` is past half of one.
#[inline(always)]
pub(crate) fn near_image<F: Real>(d: F, period: F, half: F) -> F {
    let down = if d > half { period } else { F::ZERO };
    let up = if d < -half { period } else { -F::ZERO };
    (d - down) + up
}

/// Wraps `x` into `[min, max)`.
#[inline]
pub(crate) fn wrap_coordinate<F: Real>(x: F, min: F, max: F) -> F {
    if x >= min && x < max {
        return x;
    }
    let size = max - min;
    let a = x - min;
    // Within one period of the world, `rem_euclid` is `a + size` or `a - size` (its `%` is
    // then exact), computed here without the slow `fmod` call; the bits are the same.
    let r = if a < F::ZERO && a > -size {
        a + size
    } else if a >= size && a < size + size {
        a - size
    } else {
        a.rem_euclid(size)
    };
    // rem_euclid may round up to exactly `size` for tiny negative inputs.
    if r >= size { min } else { min + r }
}

/// Mirrors `x` back into `[min, max]`, folding repeatedly for far excursions.
#[inline]
pub(crate) fn reflect_coordinate<F: Real>(x: F, min: F, max: F) -> F {
    let size = max - min;
    let period = size + size;
    let r = (x - min).rem_euclid(period);
    let folded = if r > size { period - r } else { r };
    let y = min + folded;
    if y < min {
        min
    } else if y > max {
        max
    } else {
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testing::world as bounds;

    /// The minimum image as selects gives the bits of one period off or on where `d` is past
    /// half of one, and of `d` itself elsewhere: signed zeros and both edges included.
    #[test]
    fn near_image_subtracts_or_adds_a_period_only_past_half_of_one() {
        fn branches<F: Real>(d: F, period: F, half: F) -> F {
            if d > half {
                d - period
            } else if d < -half {
                d + period
            } else {
                d
            }
        }
        for d in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1.5,
            -1.5,
            1.500_000_1,
            -1.500_000_1,
            2.9,
            -2.9,
            1e-300,
        ] {
            let (a, b): (f64, f64) = (near_image(d, 3.0, 1.5), branches(d, 3.0, 1.5));
            assert_eq!(a.to_bits(), b.to_bits(), "{d}");
            let d = d as f32;
            let (a, b): (f32, f32) = (near_image(d, 3.0, 1.5), branches(d, 3.0, 1.5));
            assert_eq!(a.to_bits(), b.to_bits(), "{d} f32");
        }
    }

    #[test]
    fn the_fast_torus_wrap_gives_the_bits_of_rem_euclid() {
        let reference = |x: f64, min: f64, max: f64| {
            if x >= min && x < max {
                return x;
            }
            let size = max - min;
            let r = (x - min).rem_euclid(size);
            if r >= size { min } else { min + r }
        };
        let mut next = crate::testing::uniform(0x2545_f491_4f6c_dd1du64);
        for (min, max) in [(0.0, 2.0), (-0.0, 1.0), (-3.5, 7.25), (1e-3, 1e-3 + 1e-9)] {
            let size: f64 = max - min;
            let mut edges = vec![min, max, min - size, max + size, min + 2.0 * size];
            edges.extend([-0.0, 1e-300, -1e-300].map(|e| min + e));
            for _ in 0..20_000 {
                edges.push(min + (next() * 6.0 - 3.0) * size);
            }
            for x in edges {
                for x in [x, x.next_up(), x.next_down()] {
                    let (got, want) = (wrap_coordinate(x, min, max), reference(x, min, max));
                    assert_eq!(got.to_bits(), want.to_bits(), "{x} in [{min}, {max})");
                }
            }
        }
    }

    #[test]
    fn the_near_image_is_the_minimum_image_within_one_and_a_half_periods() {
        let mut next = crate::testing::uniform(0x9e37_79b9_7f4a_7c15u64);
        for period in [2.0, 0.37, 1e3] {
            for _ in 0..100_000 {
                let d: f64 = (next() * 3.0 - 1.5) * period;
                let (a, b) = (near_image(d, period, 0.5 * period), min_image(d, period));
                assert_eq!(a.to_bits(), b.to_bits(), "{d} of {period}");
            }
        }
    }

    #[test]
    fn torus_wraps_into_half_open_range_and_is_idempotent() {
        let b = bounds(Boundary::Torus);
        for &(x, y) in &[(-0.5, 2.5), (4.25, -3.75), (-1e-18, 2.0), (1.0, 1.0)] {
            let p = b.wrap_point(DVec2::new(x, y));
            assert!((0.0..2.0).contains(&p.x), "{x} -> {}", p.x);
            assert!((0.0..2.0).contains(&p.y), "{y} -> {}", p.y);
            assert_eq!(b.wrap_point(p), p);
        }
        let p = b.wrap_point(DVec2::new(-0.5, 2.5));
        assert!((p - DVec2::new(1.5, 0.5)).length() < 1e-15);
    }

    #[test]
    fn reflection_folds_far_excursions_back_inside() {
        for x in [2.25, -0.5, 9.1, -7.3, 2.0, 0.0] {
            let y = reflect_coordinate(x, 0.0, 2.0);
            assert!((0.0..=2.0).contains(&y), "{x} -> {y}");
        }
        assert!((reflect_coordinate(2.25, 0.0, 2.0) - 1.75f64).abs() < 1e-15);
        assert!((reflect_coordinate(-0.5, 0.0, 2.0) - 0.5f64).abs() < 1e-15);
    }

    #[test]
    fn torus_offset_is_minimum_image() {
        let b = bounds(Boundary::Torus);
        let d = b.offset(DVec2::new(0.1, 1.9), DVec2::new(1.9, 0.1));
        assert!((d - DVec2::new(-0.2, 0.2)).length() < 1e-12, "{d}");
        let s = bounds(Boundary::SeedJump).offset(DVec2::new(0.1, 1.9), DVec2::new(1.9, 0.1));
        assert!((s - DVec2::new(1.8, -1.8)).length() < 1e-12);
    }
}
