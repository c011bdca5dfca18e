//! How far bodies overlap each other, the obstacles and the walls, measured from the poses:
//! what the contact rule bounds, checked from outside it.

use glam::DVec2;

use crate::bounds::{Boundary, WorldBounds};
use crate::obstacles::{ObstacleShape, Prim};

/// The deepest overlaps of a moment, in f64 from the poses ([`crate::Simulation::overlaps`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overlaps {
    /// The deepest overlap of two vehicles' discs, as a fraction of the sum of their radii
    /// (of D, for two bodies of one size); 0 when no two overlap.
    pub vehicles: f64,
    /// The deepest a vehicle's disc reaches into an obstacle or past a wall, as a fraction of
    /// its diameter; 0 when none does.
    pub obstacles: f64,
    /// The vehicles whose centre is inside an obstacle or outside the walls.
    pub centres_inside: usize,
}

impl Overlaps {
    /// The deeper of each measure, and the more centres inside: the worst over moments.
    pub fn max(self, other: Overlaps) -> Overlaps {
        Overlaps {
            vehicles: self.vehicles.max(other.vehicles),
            obstacles: self.obstacles.max(other.obstacles),
            centres_inside: self.centres_inside.max(other.centres_inside),
        }
    }
}

/// Measures the overlaps of discs centred at `centres` with radii `radii` in `bounds`, among
/// `obstacles`. Pairs are found through a grid of cells two radii wide, so the cost is about
/// linear in the bodies; obstacles are tested by their boxes first. A disc with a non-finite
/// centre is left out.
pub fn measure(
    centres: &[DVec2],
    radii: &[f64],
    bounds: &WorldBounds,
    obstacles: &[ObstacleShape],
) -> Overlaps {
    let mut out = Overlaps {
        vehicles: largest_pair(centres, radii, bounds),
        ..Overlaps::default()
    };
    let prims: Vec<(Prim<f64>, (DVec2, DVec2))> = obstacles
        .iter()
        .map(|s| (Prim::compile(s), s.bounding_box()))
        .collect();
    let walls = bounds.boundary == Boundary::Walls;
    for (&p, &r) in centres.iter().zip(radii) {
        if !p.is_finite() {
            continue;
        }
        let mut deepest: f64 = 0.0;
        let mut inside = false;
        for (prim, (lo, hi)) in &prims {
            if p.x + r < lo.x || p.x - r > hi.x || p.y + r < lo.y || p.y - r > hi.y {
                continue;
            }
            let (q, within) = prim.closest([p.x, p.y]);
            let gap = DVec2::new(q[0] - p.x, q[1] - p.y).length();
            // Into the obstacle by the radius less the gap, or more when the centre is in.
            deepest = deepest.max(if within { r + gap } else { r - gap });
            inside |= within;
        }
        if walls {
            for k in 0..2 {
                let (lo, hi, v) = (bounds.min[k], bounds.max[k], p[k]);
                deepest = deepest.max(r - (v - lo)).max(r - (hi - v));
                inside |= !(lo..=hi).contains(&v);
            }
        }
        if r > 0.0 {
            out.obstacles = out.obstacles.max(deepest / (2.0 * r));
        }
        out.centres_inside += usize::from(inside);
    }
    out
}

/// The deepest overlap of two discs, as a fraction of their radii's sum.
fn largest_pair(centres: &[DVec2], radii: &[f64], bounds: &WorldBounds) -> f64 {
    let n = centres.len();
    let widest = radii.iter().fold(0.0f64, |m, &r| m.max(r));
    if n < 2 || widest <= 0.0 {
        return 0.0;
    }
    let torus = bounds.boundary == Boundary::Torus;
    let (origin, extent) = if torus {
        (bounds.min, bounds.size())
    } else {
        let finite = centres.iter().filter(|c| c.is_finite());
        let lo = finite.clone().fold(DVec2::INFINITY, |m, c| m.min(*c));
        let hi = finite.fold(DVec2::NEG_INFINITY, |m, c| m.max(*c));
        if !lo.is_finite() {
            return 0.0;
        }
        (lo, hi - lo)
    };
    // Cells two radii wide, so that touching discs are in neighbouring cells, and at most
    // about four per body.
    let mut cell = 2.0 * widest;
    let budget = (4 * n + 64) as f64;
    if extent.x.max(cell) * extent.y.max(cell) / (cell * cell) > budget {
        cell = (extent.x.max(cell) * extent.y.max(cell) / budget).sqrt();
    }
    let dims = [0, 1].map(|k| {
        if torus {
            ((extent[k] / cell).floor() as usize).max(1)
        } else {
            (extent[k] / cell).floor() as usize + 1
        }
    });
    let width = [0, 1].map(|k| {
        if torus {
            extent[k] / dims[k] as f64
        } else {
            cell
        }
    });
    let along = |v: f64, k: usize| -> usize {
        let c = ((v - origin[k]) / width[k]).floor() as i64;
        if torus {
            c.rem_euclid(dims[k] as i64) as usize
        } else {
            c.clamp(0, dims[k] as i64 - 1) as usize
        }
    };
    // A counting sort of the bodies by cell.
    let keys: Vec<usize> = centres
        .iter()
        .map(|c| along(c.y, 1) * dims[0] + along(c.x, 0))
        .collect();
    let mut start = vec![0usize; dims[0] * dims[1] + 1];
    for &k in &keys {
        start[k + 1] += 1;
    }
    for c in 0..dims[0] * dims[1] {
        start[c + 1] += start[c];
    }
    let mut cursor = start.clone();
    let mut sorted = vec![0usize; n];
    for (i, &k) in keys.iter().enumerate() {
        sorted[cursor[k]] = i;
        cursor[k] += 1;
    }
    let mut worst: f64 = 0.0;
    let mut near = Vec::with_capacity(9);
    for (i, &key) in keys.iter().enumerate() {
        let (cx, cy) = ((key % dims[0]) as i64, (key / dims[0]) as i64);
        near.clear();
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (mut x, mut y) = (cx + dx, cy + dy);
                if torus {
                    (x, y) = (x.rem_euclid(dims[0] as i64), y.rem_euclid(dims[1] as i64));
                } else if x < 0 || y < 0 || x >= dims[0] as i64 || y >= dims[1] as i64 {
                    continue;
                }
                let cell = (y * dims[0] as i64 + x) as usize;
                // A narrow torus wraps several neighbours onto one cell: visit it once.
                if !near.contains(&cell) {
                    near.push(cell);
                }
            }
        }
        for &c in &near {
            for &j in &sorted[start[c]..start[c + 1]] {
                if j <= i {
                    continue;
                }
                let sum = radii[i] + radii[j];
                let d = bounds.offset(centres[i], centres[j]).length();
                if sum > 0.0 {
                    worst = worst.max((sum - d) / sum);
                }
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(boundary: Boundary) -> WorldBounds {
        WorldBounds {
            min: DVec2::new(-1.0, 0.5),
            max: DVec2::new(2.0, 3.0),
            boundary,
        }
    }

    /// The grid finds the deepest pair that a test of every pair finds, on a torus (across
    /// its edges too), with walls and in an open world, for bodies of two sizes.
    #[test]
    fn the_deepest_pair_is_that_of_every_pair() {
        let mut next = crate::testing::uniform(0x0bad_cafe_1234_5678u64);
        for boundary in [Boundary::Torus, Boundary::Walls, Boundary::SeedJump] {
            let b = bounds(boundary);
            for trial in 0..20 {
                let n = 50 + 10 * trial;
                let centres: Vec<DVec2> = (0..n)
                    .map(|_| DVec2::new(-1.0 + 3.0 * next(), 0.5 + 2.5 * next()))
                    .collect();
                let radii: Vec<f64> = (0..n)
                    .map(|i| if i % 3 == 0 { 0.08 } else { 0.03 })
                    .collect();
                let mut every: f64 = 0.0;
                for i in 0..n {
                    for j in i + 1..n {
                        let sum = radii[i] + radii[j];
                        let d = b.offset(centres[i], centres[j]).length();
                        every = every.max((sum - d) / sum);
                    }
                }
                let found = measure(&centres, &radii, &b, &[]).vehicles;
                assert_eq!(found, every, "{boundary:?}, {n} bodies");
            }
        }
    }

    /// A disc across a circle's edge, one with its centre inside a box, and one past a wall:
    /// each depth as a fraction of the diameter, and the centres inside counted.
    #[test]
    fn obstacle_and_wall_depths_are_measured() {
        let b = bounds(Boundary::Walls);
        let circle = ObstacleShape::Circle {
            center: DVec2::new(0.0, 1.0),
            radius: 0.25,
        };
        let square = ObstacleShape::Rect {
            center: DVec2::new(1.0, 2.0),
            half_size: DVec2::splat(0.2),
            angle: 0.0,
        };
        let one = |p: DVec2| measure(&[p], &[0.1], &b, &[circle.clone(), square.clone()]);
        // 0.05 into the circle.
        let m = one(DVec2::new(0.3, 1.0));
        assert!((m.obstacles - 0.25).abs() < 1e-12, "{m:?}");
        assert_eq!(m.centres_inside, 0);
        // Centre 0.05 inside the square's edge: 0.15 deep.
        let m = one(DVec2::new(1.15, 2.0));
        assert!((m.obstacles - 0.75).abs() < 1e-12, "{m:?}");
        assert_eq!(m.centres_inside, 1);
        // 0.04 past the lower wall, centre outside.
        let m = one(DVec2::new(0.5, 0.46));
        assert!((m.obstacles - 0.7).abs() < 1e-12, "{m:?}");
        assert_eq!(m.centres_inside, 1);
        // Clear of everything.
        let m = one(DVec2::new(0.5, 1.5));
        assert_eq!((m.obstacles, m.centres_inside), (0.0, 0));
        assert_eq!(m.vehicles, 0.0);
    }

    /// A disc with a non-finite centre is left out: the others measure as they would alone,
    /// in an open world (whose grid spans the finite centres) and between walls.
    #[test]
    fn a_non_finite_centre_is_left_out() {
        let centres = [
            DVec2::new(0.0, 1.0),
            DVec2::new(0.15, 1.0),
            DVec2::new(1.0, 0.52),
        ];
        for boundary in [Boundary::SeedJump, Boundary::Walls] {
            let b = bounds(boundary);
            let alone = measure(&centres, &[0.1; 3], &b, &[]);
            assert!((alone.vehicles - 0.25).abs() < 1e-12, "{alone:?}");
            for bad in [f64::NAN, f64::INFINITY] {
                let mut with = centres.to_vec();
                with.insert(1, DVec2::new(bad, 1.0));
                assert_eq!(
                    measure(&with, &[0.1; 4], &b, &[]),
                    alone,
                    "{boundary:?} {bad}"
                );
            }
        }
    }
}
