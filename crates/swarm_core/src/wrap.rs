//! Boundary handling: what happens when an agent leaves the world rectangle.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::Pose;
use crate::lanes::Real;
use crate::parallel::{Parallelism, for_each_agent};
use crate::resources::WorldBounds;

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
}

/// Applies the boundary rule to one pose.
#[inline]
pub fn apply_boundary(bounds: &WorldBounds, pose: &mut Pose) {
    let (min, max) = (bounds.min, bounds.max);
    let p = &mut pose.position;
    match bounds.boundary {
        Boundary::SeedJump => {
            if p.x < min.x {
                p.x = max.x;
            } else if p.x > max.x {
                p.x = min.x;
            }
            if p.y < min.y {
                p.y = max.y;
            } else if p.y > max.y {
                p.y = min.y;
            }
        }
        Boundary::Torus => {
            p.x = wrap_coordinate(p.x, min.x, max.x);
            p.y = wrap_coordinate(p.y, min.y, max.y);
        }
        Boundary::Reflect => {
            if p.x < min.x || p.x > max.x {
                p.x = reflect_coordinate(p.x, min.x, max.x);
                pose.heading = std::f64::consts::PI - pose.heading;
            }
            if p.y < min.y || p.y > max.y {
                p.y = reflect_coordinate(p.y, min.y, max.y);
                pose.heading = -pose.heading;
            }
        }
        Boundary::Open => {}
    }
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

/// Applies the boundary rule to every agent.
pub fn wrap_positions(
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    mut query: Query<(&mut Pose, Option<&mut crate::components::HeadingTrig>)>,
) {
    let bounds = *bounds;
    for_each_agent!(query, *par, |(mut pose, trig)| {
        let heading = pose.heading;
        apply_boundary(&bounds, &mut pose);
        // A reflecting wall turns the vehicle: its cached trigonometry follows.
        if let Some(mut trig) = trig
            && pose.heading.to_bits() != heading.to_bits()
        {
            *trig = crate::components::HeadingTrig::of(pose.heading);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    use crate::testing::world as bounds;

    fn pose(x: f64, y: f64) -> Pose {
        Pose {
            position: DVec2::new(x, y),
            heading: 0.3,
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
    fn seed_jump_is_a_jump_not_a_wrap() {
        let b = bounds(Boundary::SeedJump);
        let mut p = pose(-0.01, 2.3);
        apply_boundary(&b, &mut p);
        assert_eq!(p.position, DVec2::new(2.0, 0.0));
        let mut q = pose(2.0, 0.0);
        apply_boundary(&b, &mut q);
        assert_eq!(
            q.position,
            DVec2::new(2.0, 0.0),
            "the edges themselves stay"
        );
    }

    #[test]
    fn torus_wraps_into_half_open_range_and_is_idempotent() {
        let b = bounds(Boundary::Torus);
        for &(x, y) in &[(-0.5, 2.5), (4.25, -3.75), (-1e-18, 2.0), (1.0, 1.0)] {
            let mut p = pose(x, y);
            apply_boundary(&b, &mut p);
            assert!(
                (0.0..2.0).contains(&p.position.x),
                "{x} -> {}",
                p.position.x
            );
            assert!(
                (0.0..2.0).contains(&p.position.y),
                "{y} -> {}",
                p.position.y
            );
            let once = p;
            apply_boundary(&b, &mut p);
            assert_eq!(p, once);
        }
        let mut p = pose(-0.5, 2.5);
        apply_boundary(&b, &mut p);
        assert!((p.position - DVec2::new(1.5, 0.5)).length() < 1e-15);
    }

    #[test]
    fn reflect_mirrors_position_and_heading() {
        let b = bounds(Boundary::Reflect);
        let mut p = pose(2.25, 1.0);
        apply_boundary(&b, &mut p);
        assert!((p.position.x - 1.75).abs() < 1e-15);
        assert!((p.heading - (std::f64::consts::PI - 0.3)).abs() < 1e-15);
        let mut q = pose(1.0, -0.5);
        apply_boundary(&b, &mut q);
        assert!((q.position.y - 0.5).abs() < 1e-15);
        assert_eq!(q.heading, -0.3);
        let mut far = pose(9.1, 1.0);
        apply_boundary(&b, &mut far);
        assert!((0.0..=2.0).contains(&far.position.x));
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
