//! Static obstacles: their shapes as plain data, and the compiled form the systems query
//! (closest points, ray casts, segment tests) in the working precision.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::lanes::Real;

/// The shape of one static obstacle, in world coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ObstacleShape {
    /// A disc.
    Circle {
        /// Its centre.
        center: DVec2,
        /// Its radius, positive.
        radius: f64,
    },
    /// A rectangle, turned by `angle` radians counter-clockwise about its centre (0 for one
    /// aligned with the axes).
    Rect {
        /// Its centre.
        center: DVec2,
        /// Half its width and half its height, both positive.
        half_size: DVec2,
        /// Its rotation.
        angle: f64,
    },
    /// A thin wall from `a` to `b`.
    Segment {
        /// One end.
        a: DVec2,
        /// The other end, not `a`.
        b: DVec2,
    },
    /// A closed simple polygon: at least three corners, in either winding, no two edges
    /// crossing, a nonzero area.
    Polygon {
        /// Its corners in order; the last joins the first.
        points: Vec<DVec2>,
    },
}

/// Why [`ObstacleShape::check`] refused a shape.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ObstacleError {
    /// A coordinate, radius, size or angle is NaN or infinite.
    NotFinite,
    /// A circle's radius or a rectangle's half size is not positive.
    NotPositive,
    /// A segment's ends are the same point.
    ZeroLength,
    /// A polygon has fewer than three corners.
    TooFewPoints(usize),
    /// A polygon's area is zero (its corners lie on one line, or repeat).
    ZeroArea,
    /// Two edges of a polygon cross, or a corner repeats: edges `first` and `second`.
    SelfIntersecting {
        /// The first edge (from corner `first` to the next).
        first: usize,
        /// The second edge.
        second: usize,
    },
}

impl std::fmt::Display for ObstacleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ObstacleError::NotFinite => write!(f, "every coordinate and size must be finite"),
            ObstacleError::NotPositive => write!(f, "radius and half sizes must be positive"),
            ObstacleError::ZeroLength => write!(f, "a segment's two ends must differ"),
            ObstacleError::TooFewPoints(n) => {
                write!(f, "a polygon needs at least 3 points, {n} given")
            }
            ObstacleError::ZeroArea => write!(f, "the polygon has zero area"),
            ObstacleError::SelfIntersecting { first, second } => write!(
                f,
                "the polygon is not simple: edges {first} and {second} cross or touch"
            ),
        }
    }
}

impl std::error::Error for ObstacleError {}

impl ObstacleShape {
    /// Checks that the shape is well formed.
    pub fn check(&self) -> Result<(), ObstacleError> {
        let finite = |p: &DVec2| p.is_finite();
        match self {
            ObstacleShape::Circle { center, radius } => {
                if !finite(center) || !radius.is_finite() {
                    return Err(ObstacleError::NotFinite);
                }
                if *radius <= 0.0 {
                    return Err(ObstacleError::NotPositive);
                }
            }
            ObstacleShape::Rect {
                center,
                half_size,
                angle,
            } => {
                if !finite(center) || !finite(half_size) || !angle.is_finite() {
                    return Err(ObstacleError::NotFinite);
                }
                if half_size.x <= 0.0 || half_size.y <= 0.0 {
                    return Err(ObstacleError::NotPositive);
                }
            }
            ObstacleShape::Segment { a, b } => {
                if !finite(a) || !finite(b) {
                    return Err(ObstacleError::NotFinite);
                }
                if a == b {
                    return Err(ObstacleError::ZeroLength);
                }
            }
            ObstacleShape::Polygon { points } => {
                if !points.iter().all(finite) {
                    return Err(ObstacleError::NotFinite);
                }
                if points.len() < 3 {
                    return Err(ObstacleError::TooFewPoints(points.len()));
                }
                let n = points.len();
                let scale = points
                    .iter()
                    .fold(0.0f64, |m, p| m.max(p.abs().max_element()));
                if signed_area(points).abs() <= 1e-12 * scale * scale {
                    return Err(ObstacleError::ZeroArea);
                }
                for i in 0..n {
                    for j in i + 1..n {
                        // Neighbouring edges share a corner and nothing else.
                        let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                        let (a, b) = (points[i], points[(i + 1) % n]);
                        let (c, d) = (points[j], points[(j + 1) % n]);
                        if a == b || c == d {
                            return Err(ObstacleError::ZeroArea);
                        }
                        let meet = if adjacent {
                            folds_back(a, b, c, d, i, j)
                        } else {
                            segments_meet(a, b, c, d)
                        };
                        if meet {
                            return Err(ObstacleError::SelfIntersecting {
                                first: i,
                                second: j,
                            });
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The closed outline of a rectangle or polygon (corners in order), the two ends of a
    /// segment, or `None` for a circle.
    pub fn outline(&self) -> Option<Vec<DVec2>> {
        match self {
            ObstacleShape::Circle { .. } => None,
            ObstacleShape::Rect {
                center,
                half_size,
                angle,
            } => {
                let (s, c) = angle.sin_cos();
                let corner = |u: f64, v: f64| {
                    let (x, y) = (u * half_size.x, v * half_size.y);
                    *center + DVec2::new(c * x - s * y, s * x + c * y)
                };
                Some(vec![
                    corner(-1.0, -1.0),
                    corner(1.0, -1.0),
                    corner(1.0, 1.0),
                    corner(-1.0, 1.0),
                ])
            }
            ObstacleShape::Segment { a, b } => Some(vec![*a, *b]),
            ObstacleShape::Polygon { points } => Some(points.clone()),
        }
    }

    /// The distance from `p` to the shape: 0 inside a closed shape (and on it).
    pub fn distance(&self, p: DVec2) -> f64 {
        let prim = Prim::<f64>::compile(self);
        let (q, inside) = prim.closest([p.x, p.y]);
        if inside {
            0.0
        } else {
            DVec2::new(q[0] - p.x, q[1] - p.y).length()
        }
    }

    /// The axis-aligned box `(min, max)` that holds the shape.
    pub fn bounding_box(&self) -> (DVec2, DVec2) {
        match self {
            ObstacleShape::Circle { center, radius } => (
                *center - DVec2::splat(*radius),
                *center + DVec2::splat(*radius),
            ),
            _ => {
                let points = self.outline().unwrap_or_default();
                let min = points.iter().fold(DVec2::INFINITY, |m, p| m.min(*p));
                let max = points.iter().fold(DVec2::NEG_INFINITY, |m, p| m.max(*p));
                (min, max)
            }
        }
    }
}

fn signed_area(points: &[DVec2]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f64>()
        / 2.0
}

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

fn on_segment(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Whether the closed segments `ab` and `cd` share a point.
fn segments_meet(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    if ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
    {
        return true;
    }
    (o1 == 0.0 && on_segment(a, b, c))
        || (o2 == 0.0 && on_segment(a, b, d))
        || (o3 == 0.0 && on_segment(c, d, a))
        || (o4 == 0.0 && on_segment(c, d, b))
}

/// Whether two neighbouring edges overlap beyond their shared corner (one folds back along
/// the other).
fn folds_back(a: DVec2, b: DVec2, c: DVec2, d: DVec2, i: usize, j: usize) -> bool {
    // Edge i is a→b, edge j is c→d; they share b == c (j = i + 1) or a == d (wrap).
    let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
    orient(p, shared, q) == 0.0 && (p - shared).dot(q - shared) > 0.0
}

/// One obstacle in the working precision.
#[derive(Clone, Debug)]
pub(crate) enum Prim<F> {
    Circle {
        c: [F; 2],
        r: F,
    },
    /// A closed polygon (rectangles become four corners).
    Closed {
        corners: Vec<[F; 2]>,
    },
    Segment {
        a: [F; 2],
        b: [F; 2],
    },
}

#[inline(always)]
fn sub<F: Real>(a: [F; 2], b: [F; 2]) -> [F; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
fn dot<F: Real>(a: [F; 2], b: [F; 2]) -> F {
    a[0] * b[0] + a[1] * b[1]
}

#[inline(always)]
fn cross<F: Real>(a: [F; 2], b: [F; 2]) -> F {
    a[0] * b[1] - a[1] * b[0]
}

/// The point of segment `ab` nearest `p`.
#[inline]
fn closest_on_segment<F: Real>(a: [F; 2], b: [F; 2], p: [F; 2]) -> [F; 2] {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = dot(sub(p, a), ab) / len2;
    let t = if t < F::ZERO {
        F::ZERO
    } else if t > F::ONE {
        F::ONE
    } else {
        t
    };
    [a[0] + t * ab[0], a[1] + t * ab[1]]
}

/// The least `t` in `[0, 1]` at which `o + t·d` lies on segment `ab`.
#[inline]
fn ray_segment<F: Real>(o: [F; 2], d: [F; 2], a: [F; 2], b: [F; 2]) -> Option<F> {
    let e = sub(b, a);
    let denom = cross(d, e);
    let ao = sub(a, o);
    if denom == F::ZERO {
        return None;
    }
    let t = cross(ao, e) / denom;
    let u = cross(ao, d) / denom;
    (t >= F::ZERO && t <= F::ONE && u >= F::ZERO && u <= F::ONE).then_some(t)
}

impl<F: Real> Prim<F> {
    pub(crate) fn compile(shape: &ObstacleShape) -> Self {
        let f = |p: DVec2| [F::from_f64(p.x), F::from_f64(p.y)];
        match shape {
            ObstacleShape::Circle { center, radius } => Prim::Circle {
                c: f(*center),
                r: F::from_f64(*radius),
            },
            ObstacleShape::Segment { a, b } => Prim::Segment { a: f(*a), b: f(*b) },
            _ => Prim::Closed {
                corners: shape
                    .outline()
                    .unwrap_or_default()
                    .into_iter()
                    .map(f)
                    .collect(),
            },
        }
    }

    /// The point of the obstacle's boundary nearest `p`, and whether `p` is inside it (a
    /// segment has no inside).
    pub(crate) fn closest(&self, p: [F; 2]) -> ([F; 2], bool) {
        match self {
            Prim::Circle { c, r } => {
                let d = sub(p, *c);
                let len = dot(d, d).sqrt();
                if len == F::ZERO {
                    return ([c[0] + *r, c[1]], true);
                }
                let s = *r / len;
                ([c[0] + d[0] * s, c[1] + d[1] * s], len < *r)
            }
            Prim::Segment { a, b } => (closest_on_segment(*a, *b, p), false),
            Prim::Closed { corners } => {
                let n = corners.len();
                let mut best = corners[0];
                let mut best2 = F::from_f64(f64::INFINITY);
                let mut inside = false;
                for i in 0..n {
                    let (a, b) = (corners[i], corners[(i + 1) % n]);
                    let q = closest_on_segment(a, b, p);
                    let d = sub(p, q);
                    let d2 = dot(d, d);
                    if d2 < best2 {
                        best2 = d2;
                        best = q;
                    }
                    // Even-odd rule: a ray from p towards +x crosses edge ab.
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                (best, inside)
            }
        }
    }

    /// Where `p`, the centre of a disc of `radius`, must move so that the disc no longer
    /// enters the obstacle: onto the surface along the line to the nearest boundary point (out
    /// through it when the centre is inside). `None` when the disc does not touch it.
    pub(crate) fn push_out(&self, p: [F; 2], radius: F) -> Option<[F; 2]> {
        let (q, inside) = self.closest(p);
        let d = sub(p, q);
        let len = dot(d, d).sqrt();
        if !inside && len >= radius {
            return None;
        }
        let (nx, ny) = if len > F::ZERO {
            let sign = if inside { -F::ONE } else { F::ONE };
            (sign * d[0] / len, sign * d[1] / len)
        } else {
            self.normal_at(q)
        };
        Some([q[0] + nx * radius, q[1] + ny * radius])
    }

    /// An outward direction at boundary point `q`, for a centre exactly on the boundary.
    fn normal_at(&self, q: [F; 2]) -> (F, F) {
        let unit = |v: [F; 2]| {
            let len = dot(v, v).sqrt();
            if len > F::ZERO {
                (v[0] / len, v[1] / len)
            } else {
                (F::ONE, F::ZERO)
            }
        };
        match self {
            Prim::Circle { c, .. } => unit(sub(q, *c)),
            Prim::Segment { a, b } => {
                let e = sub(*b, *a);
                unit([-e[1], e[0]])
            }
            Prim::Closed { corners } => {
                // Away from the corners' mean, which lies inside a convex outline and serves
                // as a deterministic choice for any other.
                let n = F::from_f64(corners.len() as f64);
                let (mut mx, mut my) = (F::ZERO, F::ZERO);
                for c in corners {
                    mx += c[0];
                    my += c[1];
                }
                unit([q[0] - mx / n, q[1] - my / n])
            }
        }
    }

    /// The least `t` in `[0, 1]` at which `o + t·d` meets the obstacle: 0 when `o` is inside
    /// it.
    pub(crate) fn ray(&self, o: [F; 2], d: [F; 2]) -> Option<F> {
        match self {
            Prim::Circle { c, r } => {
                let oc = sub(o, *c);
                let cc = dot(oc, oc) - *r * *r;
                if cc <= F::ZERO {
                    return Some(F::ZERO);
                }
                let a = dot(d, d);
                let b = dot(oc, d);
                if b >= F::ZERO {
                    return None;
                }
                let disc = b * b - a * cc;
                if disc < F::ZERO {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                (t <= F::ONE).then_some(t)
            }
            Prim::Segment { a, b } => ray_segment(o, d, *a, *b),
            Prim::Closed { corners } => {
                if self.closest(o).1 {
                    return Some(F::ZERO);
                }
                let n = corners.len();
                let mut best: Option<F> = None;
                for i in 0..n {
                    if let Some(t) = ray_segment(o, d, corners[i], corners[(i + 1) % n])
                        && best.is_none_or(|b| t < b)
                    {
                        best = Some(t);
                    }
                }
                best
            }
        }
    }

    /// The box `(min, max)` that holds the obstacle.
    pub(crate) fn bounds(&self) -> ([F; 2], [F; 2]) {
        let mut lo = [F::from_f64(f64::INFINITY); 2];
        let mut hi = [F::from_f64(f64::NEG_INFINITY); 2];
        let mut take = |p: [F; 2]| {
            for k in 0..2 {
                if p[k] < lo[k] {
                    lo[k] = p[k];
                }
                if p[k] > hi[k] {
                    hi[k] = p[k];
                }
            }
        };
        match self {
            Prim::Circle { c, r } => {
                take([c[0] - *r, c[1] - *r]);
                take([c[0] + *r, c[1] + *r]);
            }
            Prim::Segment { a, b } => {
                take(*a);
                take(*b);
            }
            Prim::Closed { corners } => corners.iter().copied().for_each(take),
        }
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> ObstacleShape {
        ObstacleShape::Rect {
            center: DVec2::new(1.0, 1.0),
            half_size: DVec2::new(0.5, 0.25),
            angle: 0.0,
        }
    }

    #[test]
    fn malformed_shapes_are_refused() {
        let p = |x: f64, y: f64| DVec2::new(x, y);
        let bad = [
            (
                ObstacleShape::Circle {
                    center: p(f64::NAN, 0.0),
                    radius: 1.0,
                },
                ObstacleError::NotFinite,
            ),
            (
                ObstacleShape::Circle {
                    center: p(0.0, 0.0),
                    radius: 0.0,
                },
                ObstacleError::NotPositive,
            ),
            (
                ObstacleShape::Segment {
                    a: p(1.0, 1.0),
                    b: p(1.0, 1.0),
                },
                ObstacleError::ZeroLength,
            ),
            (
                ObstacleShape::Polygon {
                    points: vec![p(0.0, 0.0), p(1.0, 0.0)],
                },
                ObstacleError::TooFewPoints(2),
            ),
            (
                ObstacleShape::Polygon {
                    points: vec![p(0.0, 0.0), p(1.0, 1.0), p(2.0, 2.0)],
                },
                ObstacleError::ZeroArea,
            ),
            (
                ObstacleShape::Polygon {
                    points: vec![p(0.0, 0.0), p(2.0, 2.0), p(2.0, 0.0), p(0.0, 1.0)],
                },
                ObstacleError::SelfIntersecting {
                    first: 0,
                    second: 2,
                },
            ),
        ];
        for (shape, want) in bad {
            assert_eq!(shape.check(), Err(want), "{shape:?}");
        }
        assert_eq!(square().check(), Ok(()));
        let l = ObstacleShape::Polygon {
            points: vec![
                p(0.0, 0.0),
                p(2.0, 0.0),
                p(2.0, 1.0),
                p(1.0, 1.0),
                p(1.0, 2.0),
                p(0.0, 2.0),
            ],
        };
        assert_eq!(l.check(), Ok(()));
    }

    #[test]
    fn inside_and_closest_points_of_a_rectangle() {
        let prim = Prim::<f64>::compile(&square());
        let (q, inside) = prim.closest([1.1, 1.1]);
        assert!(inside);
        assert_eq!(q, [1.1, 1.25]);
        let (q, inside) = prim.closest([2.0, 1.0]);
        assert!(!inside);
        assert_eq!(q, [1.5, 1.0]);
        assert_eq!(square().distance(DVec2::new(2.0, 1.0)), 0.5);
        assert_eq!(square().distance(DVec2::new(1.0, 1.0)), 0.0);
    }

    #[test]
    fn a_disc_is_pushed_onto_the_surface_from_outside_and_inside() {
        for shape in [
            square(),
            ObstacleShape::Circle {
                center: DVec2::new(1.0, 1.0),
                radius: 0.3,
            },
        ] {
            let prim = Prim::<f64>::compile(&shape);
            for p in [[1.58, 1.02], [1.45, 1.01], [1.0, 1.2], [0.6, 0.5]] {
                let moved = prim.push_out(p, 0.1).unwrap_or(p);
                let d = shape.distance(DVec2::new(moved[0], moved[1]));
                assert!(d >= 0.1 - 1e-12, "{shape:?} {p:?} -> {moved:?} at {d}");
            }
            assert_eq!(prim.push_out([3.0, 3.0], 0.1), None);
        }
    }

    #[test]
    fn rays_hit_the_nearest_surface() {
        let prim = Prim::<f64>::compile(&square());
        let t = prim.ray([0.0, 1.0], [1.0, 0.0]).unwrap();
        assert!((t - 0.5).abs() < 1e-15);
        assert_eq!(prim.ray([0.0, 1.0], [-1.0, 0.0]), None);
        assert_eq!(prim.ray([1.0, 1.0], [1.0, 0.0]), Some(0.0));
        let disc = Prim::<f64>::Circle {
            c: [1.0, 0.0],
            r: 0.5,
        };
        let t = disc.ray([0.0, 0.0], [2.0, 0.0]).unwrap();
        assert!((t - 0.25).abs() < 1e-15);
        assert_eq!(disc.ray([0.0, 0.0], [0.4, 0.0]), None);
        let wall = Prim::<f64>::Segment {
            a: [1.0, -1.0],
            b: [1.0, 1.0],
        };
        assert_eq!(wall.ray([0.0, 0.0], [2.0, 0.0]), Some(0.5));
        assert_eq!(wall.ray([0.0, 0.0], [0.0, 2.0]), None);
    }
}
