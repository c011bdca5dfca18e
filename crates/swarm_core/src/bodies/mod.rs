//! Bodies: vehicles as discs that collide, static obstacles, the neighbour index, proximity
//! (infrared) sensing and shadows.
//!
//! - [`NeighbourIndex`] bins every vehicle body into a uniform grid in O(N). The
//!   [`crate::SimSystems::Neighbours`] set builds it from the tick's poses before sensing,
//!   when proximity sensors (or a caller, [`crate::Simulation::keep_index`]) need it.
//! - [`crate::SimSystems::Contacts`], after the boundary rule, resolves overlaps: first
//!   between vehicles (when [`BodySettings::contacts`] is set), then against obstacles and
//!   walls, which always hold.
//! - Every obstacle is an entity with [`ObstacleId`] and [`Obstacle`]; [`BodyModel`] is their
//!   compiled form, rebuilt when one changes.
//!
//! # The contact rule
//!
//! Each of `iterations` rounds moves every vehicle by half of each overlap it has with
//! another, along the line of centres (the minimum image on a torus), all computed from the
//! positions before the round: `p_i += Σ_j ½ (R_i + R_j − |p_i − p_j|) (p_i − p_j)/|p_i − p_j|`
//! over the `j` it overlaps. The terms are summed in eight partial sums by the other body's
//! place in the neighbour index (whose order is cells, then ids) modulo eight, each in the
//! index's order, and the eight are added in a fixed tree, so the result does not depend on
//! threads, storage or SIMD path. Two centres exactly
//! on top of each other part along x, the lower id to −x. Every pair that overlaps at the
//! start of a round is found: a vehicle's candidates (a list kept from the index build, or a
//! query in each round; see `rounds.rs`) hold every body it can have come to overlap since the
//! index was built, and the index is built again from the moved centres once any body has
//! moved a quarter of a cell.
//!
//! After each round, and once more at the end (or alone, without contacts), each vehicle
//! touching an obstacle (its disc closer to it than its radius, or its centre inside it)
//! moves to the obstacle's surface along the line to the nearest surface point, with its
//! heading unchanged, so that a vehicle driving into a wall slides along it. Obstacles are
//! taken in id order, twice over, so a vehicle wedged between two ends clears both. Under
//! [`crate::Boundary::Walls`] the world's edges hold the same way: every centre stays at
//! least its radius inside. Holding in every round lets bodies pressed against a wall push
//! back on the crowd behind them. The hold at the end leaves out a vehicle that the last
//! round to compute it found without a push and did not move: its hold would start from the
//! bits that round's did, and so leave it where it is. On a torus, positions pushed over an
//! edge wrap.
//!
//! [`ContactCounts`] counts the pairs in contact when the rounds begin and the vehicles the
//! first hold moves.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod index;
mod overlap;
mod rounds;

use bevy_ecs::prelude::*;

pub use index::NeighbourIndex;
pub use overlap::{Overlaps, measure as measure_overlaps};

pub(crate) use index::{Bodies, IndexWorld};

use crate::bounds::{Boundary, WorldBounds, wrap_coordinate};
use crate::components::{AgentId, HeadingTrig, KindIndex, Position};
use crate::config::{BodySettings, ContactSettings, VehicleKinds};
use crate::lanes::{LANES, Real, SimdChoice};
use crate::obstacles::{ObstacleShape, Prim};
use crate::parallel::Parallelism;
use bevy_ecs::change_detection::ContiguousMut;
use std::sync::atomic::{AtomicU64, Ordering};

/// A static obstacle's place in scenario order.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ObstacleId(pub u32);

/// A static obstacle's shape. Changing it (or despawning the entity) rebuilds
/// [`BodyModel`] before the next tick's sensing.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Obstacle(pub ObstacleShape);

/// Contacts counted in the last step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ContactCounts {
    /// Pairs of vehicles overlapping when contact resolution began.
    pub vehicle_pairs: u64,
    /// Vehicles touching an obstacle or a wall before being pushed back.
    pub obstacle: u64,
    /// Pairs (i, j ≠ i) that the contact rounds examined, summed over bodies and rounds:
    /// every other body in the index cells a body's query (or the build of its candidate
    /// list) covers, and every entry of its list a round reads, near or not. Bodies that a
    /// round skips (at rest among bodies at rest) examine none.
    pub examined: u64,
    /// Of those, the pairs within contact distance, which move their bodies; each contact
    /// counts once for each of its two bodies.
    pub touching: u64,
}

/// The most entries the obstacle grid's cell lists hold, unless the obstacles themselves are
/// more.
const MAX_GRID_ENTRIES: usize = 4_000_000;

/// A uniform grid over the obstacles: each cell lists the obstacles within `margin` of it,
/// so a query at a point lists every obstacle within `margin` of that point.
#[derive(Debug, Default)]
struct ObstacleGrid {
    origin: [f64; 2],
    inverse: f64,
    dims: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl ObstacleGrid {
    fn new<F: Real>(prims: &[Prim<F>], margin: f64) -> Self {
        if prims.is_empty() {
            return ObstacleGrid::default();
        }
        let boxes: Vec<([f64; 2], [f64; 2])> = prims
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds();
                (
                    [lo[0].to_f64() - margin, lo[1].to_f64() - margin],
                    [hi[0].to_f64() + margin, hi[1].to_f64() + margin],
                )
            })
            .collect();
        let lo = boxes.iter().fold([f64::INFINITY; 2], |m, b| {
            [m[0].min(b.0[0]), m[1].min(b.0[1])]
        });
        let hi = boxes.iter().fold([f64::NEG_INFINITY; 2], |m, b| {
            [m[0].max(b.1[0]), m[1].max(b.1[1])]
        });
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let dims_for = |cell: f64| {
            [
                ((hi[0] - lo[0]) / cell).floor() as usize + 1,
                ((hi[1] - lo[1]) / cell).floor() as usize + 1,
            ]
        };
        let cell_at = |cell: f64, dims: [usize; 2]| {
            move |v: f64, k: usize| {
                (((v - lo[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1)
            }
        };
        // Cells no finer than the margin, at most 128 a side, and coarser while the lists
        // would hold more than a few million entries (many large obstacles).
        let mut cell = margin.max(extent / 128.0).max(1e-9);
        loop {
            let dims = dims_for(cell);
            let at = cell_at(cell, dims);
            let entries: usize = boxes
                .iter()
                .map(|(a, b)| (at(b[0], 0) - at(a[0], 0) + 1) * (at(b[1], 1) - at(a[1], 1) + 1))
                .sum();
            if entries <= MAX_GRID_ENTRIES.max(4 * prims.len()) || dims == [1, 1] {
                break;
            }
            cell *= 2.0;
        }
        let dims = dims_for(cell);
        let at = cell_at(cell, dims);
        let mut lists = vec![Vec::new(); dims[0] * dims[1]];
        for (i, (a, b)) in boxes.iter().enumerate() {
            for cy in at(a[1], 1)..=at(b[1], 1) {
                for cx in at(a[0], 0)..=at(b[0], 0) {
                    lists[cy * dims[0] + cx].push(i as u32);
                }
            }
        }
        let mut start = vec![0u32];
        let mut items = Vec::new();
        for list in lists {
            items.extend(list);
            start.push(items.len() as u32);
        }
        ObstacleGrid {
            origin: lo,
            inverse: 1.0 / cell,
            dims,
            start,
            items,
        }
    }

    /// The obstacles within the grid's margin of `p`, in id order.
    #[inline]
    fn near(&self, p: [f64; 2]) -> &[u32] {
        if self.items.is_empty() {
            return &[];
        }
        // Outside the grid (or NaN) lists nothing; inside, truncation is the floor.
        let cx = (p[0] - self.origin[0]) * self.inverse;
        let cy = (p[1] - self.origin[1]) * self.inverse;
        if !(cx >= 0.0 && cy >= 0.0 && cx < self.dims[0] as f64 && cy < self.dims[1] as f64) {
            return &[];
        }
        let c = cy as usize * self.dims[0] + cx as usize;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// The bodies' model in the working precision: obstacles compiled for queries, each kind's
/// radius, the contact and shadow settings.
#[derive(Resource, Debug)]
pub struct BodyModel<F: Real> {
    pub(crate) contacts: Option<ContactSettings>,
    pub(crate) occlusion: bool,
    pub(crate) prims: Vec<Prim<F>>,
    /// Each obstacle's bounding box, widened for rounding, in f64: a disc clear of it by its
    /// radius cannot touch the obstacle.
    boxes: Vec<([f64; 2], [f64; 2])>,
    grid: ObstacleGrid,
    /// The world's corners when its edges are walls.
    pub(crate) walls: Option<([F; 2], [F; 2])>,
    pub(crate) world: IndexWorld<F>,
    /// The narrowest cell of the index that sensing reads: twice the farthest a proximity
    /// query reaches (a sensor's sight plus the largest body radius), so that a vehicle's
    /// query looks at 2 × 2 cells; 0 without proximity sensors.
    sense_cell: f64,
    /// Each kind's body radius.
    pub(crate) radius: Vec<F>,
    /// Whether any kind has a proximity sensor.
    pub(crate) proximity: bool,
    /// The obstacles this model was compiled from, to notice changes.
    shapes: Vec<ObstacleShape>,
}

impl<F: Real> BodyModel<F> {
    pub(crate) fn new(settings: &BodySettings, kinds: &VehicleKinds, bounds: &WorldBounds) -> Self {
        let f = F::from_f64;
        let radius: Vec<F> = kinds.0.iter().map(|k| f(k.body_radius())).collect();
        // Everything a vehicle's disc or rays can reach from its centre.
        let margin = kinds
            .0
            .iter()
            .map(|k| {
                let reach = k
                    .sensors
                    .iter()
                    .filter_map(|s| s.proximity.map(|p| s.position.length() + p.range))
                    .fold(0.0f64, f64::max);
                k.body_radius().max(reach)
            })
            .fold(0.0f64, f64::max)
            * 1.001
            + 1e-9;
        let prims: Vec<Prim<F>> = settings.obstacles.iter().map(Prim::compile).collect();
        let size = bounds.size();
        let proximity = kinds.any_proximity();
        BodyModel {
            contacts: settings.contacts,
            occlusion: settings.occlusion,
            grid: ObstacleGrid::new(&prims, margin),
            boxes: prims
                .iter()
                .map(|p| {
                    let (lo, hi) = p.bounds();
                    let (lo, hi) = (lo.map(|v| v.to_f64()), hi.map(|v| v.to_f64()));
                    let big = lo.iter().chain(&hi).fold(1.0f64, |m, v| m.max(v.abs()));
                    let slack = 1e-5 * big;
                    (lo.map(|v| v - slack), hi.map(|v| v + slack))
                })
                .collect(),
            prims,
            walls: (bounds.boundary == Boundary::Walls).then(|| {
                (
                    [f(bounds.min.x), f(bounds.min.y)],
                    [f(bounds.max.x), f(bounds.max.y)],
                )
            }),
            world: IndexWorld {
                min: [f(bounds.min.x), f(bounds.min.y)],
                size: [f(size.x), f(size.y)],
                torus: bounds.boundary == Boundary::Torus,
                cell: 0.0,
            },
            sense_cell: if proximity {
                2.0 * (margin + radius.iter().fold(0.0f64, |m, r| m.max(r.to_f64())))
            } else {
                0.0
            },
            radius,
            proximity,
            shapes: settings.obstacles.clone(),
        }
    }

    /// Whether the contacts set has work: vehicle contacts, obstacles or walls.
    pub(crate) fn resolves(&self) -> bool {
        self.contacts.is_some() || self.holds()
    }

    /// Whether there is anything to hold a body against: obstacles or walls. Without them,
    /// [`BodyModel::hold`] moves nothing.
    pub(crate) fn holds(&self) -> bool {
        !self.prims.is_empty() || self.walls.is_some()
    }

    /// Whether a neighbour index of the vehicles is built each tick: for proximity sensors,
    /// or for contacts between vehicles.
    pub(crate) fn indexed(&self) -> bool {
        self.proximity || self.contacts.is_some()
    }

    /// Whether sensing reads bodies: proximity sensors, or shadows cast by obstacles.
    pub(crate) fn sensed(&self) -> bool {
        self.proximity || (self.occlusion && !self.prims.is_empty())
    }

    /// The ids of the obstacles within the model's margin of `p` (every obstacle a disc or a
    /// proximity ray of a vehicle centred at `p` can reach), in id order.
    #[inline]
    pub(crate) fn near_ids(&self, p: [F; 2]) -> &[u32] {
        self.grid.near([p[0].to_f64(), p[1].to_f64()])
    }

    /// Whether an obstacle cuts the segment from `o` to `o + d`.
    #[inline]
    pub(crate) fn blocked(&self, o: [F; 2], d: [F; 2]) -> bool {
        self.prims.iter().any(|p| p.ray(o, d).is_some())
    }

    /// Moves the disc at `p` of `radius` out of every obstacle and inside the walls; returns
    /// the new centre and whether it touched any.
    #[inline]
    fn hold(&self, mut p: [F; 2], radius: F) -> ([F; 2], bool) {
        let mut touched = false;
        // Room for the rounding of a disc's distance far from the origin.
        let reach = |p: [F; 2]| {
            let r = radius.to_f64();
            r + 1e-3 * r + 1e-5 * (1.0 + p[0].to_f64().abs().max(p[1].to_f64().abs()))
        };
        for _ in 0..2 {
            let mut moved = false;
            for &k in self.near_ids(p) {
                // A disc that clears the obstacle's box is not moved by it: skip the exact
                // test, which would leave it where it is.
                let (lo, hi) = self.boxes[k as usize];
                let (px, py, r) = (p[0].to_f64(), p[1].to_f64(), reach(p));
                if px + r < lo[0] || px - r > hi[0] || py + r < lo[1] || py - r > hi[1] {
                    continue;
                }
                if let Some(q) = self.prims[k as usize].push_out(p, radius) {
                    p = q;
                    moved = true;
                }
            }
            // A second pass from where the first began would move nothing.
            if !moved {
                break;
            }
            touched = true;
        }
        if let Some((lo, hi)) = self.walls {
            for k in 0..2 {
                let (a, b) = (lo[k] + radius, hi[k] - radius);
                let v = if a > b {
                    F::from_f64(0.5) * (lo[k] + hi[k])
                } else if p[k] < a {
                    a
                } else if p[k] > b {
                    b
                } else {
                    p[k]
                };
                touched |= v != p[k];
                p[k] = v;
            }
        }
        (p, touched)
    }

    /// The distance fraction in `[0, 1]` along `o + t·d` of the first wall, for each lane
    /// of rays from `o` along `d`; 1 when none is nearer, 0 when `o` is outside the walls.
    /// Without branches, so that the lanes vectorise.
    #[inline(always)]
    fn wall_rays(&self, o: [&[F; LANES]; 2], d: [&[F; LANES]; 2]) -> [F; LANES] {
        let mut t = [F::ONE; LANES];
        let Some((lo, hi)) = self.walls else {
            return t;
        };
        let mut outside = [false; LANES];
        for k in 0..2 {
            for i in 0..LANES {
                let (o, d) = (o[k][i], d[k][i]);
                outside[i] |= o < lo[k] || o > hi[k];
                let to = if d > F::ZERO { hi[k] - o } else { lo[k] - o };
                let edge = if d != F::ZERO { to / d } else { F::ONE };
                t[i] = if edge < t[i] { edge } else { t[i] };
            }
        }
        for i in 0..LANES {
            t[i] = if outside[i] { F::ZERO } else { t[i] };
        }
        t
    }
}

/// The rays of one vehicle's proximity sensors, one per lane: from `o` along `d` (of length
/// the range, whose square is `a`), for the lanes `live` marks.
pub(crate) struct Rays<F, const S: usize> {
    pub(crate) o: [[F; S]; 2],
    pub(crate) d: [[F; S]; 2],
    pub(crate) a: [F; S],
    pub(crate) live: [bool; S],
}

/// What sensing reads of the bodies: the obstacles, and the index of the other vehicles.
pub(crate) struct BodyView<'a, F: Real> {
    pub(crate) model: &'a BodyModel<F>,
    pub(crate) index: &'a NeighbourIndex<F>,
}

impl<F: Real> BodyView<'_, F> {
    /// How far around a vehicle's centre its proximity sensors can see another body's
    /// centre: the kind's `sight` (its farthest sensor's distance plus that sensor's range)
    /// plus the largest body radius.
    pub(crate) fn reach(&self, sight: F) -> F {
        sight + self.index.max_radius()
    }

    /// Appends to `out` every other vehicle's body that a proximity sensor of the vehicle
    /// `own` at `c` may see, `reach` being [`BodyView::reach`]; the candidates of
    /// [`BodyView::nearest`].
    pub(crate) fn candidates(&self, own: u32, c: [F; 2], reach: F, out: &mut Vec<u32>) {
        self.index.collect_near(c, reach, own, out);
    }

    /// The obstacles a proximity sensor of a vehicle centred at `c` may see: the ids for
    /// [`BodyView::nearest`].
    #[inline]
    pub(crate) fn obstacles(&self, c: [F; 2]) -> &[u32] {
        self.model.near_ids(c)
    }

    /// Proximity sensors' readings, one per lane: the sensor of lane `i` looks from `o[.][i]`
    /// along `d[.][i]` (its whole ray) and sees the walls and, at fraction `seen[i]` of its
    /// ray, the first obstacle or body ([`BodyView::nearest`]), for the first `live` lanes.
    /// The reading is 1 less the nearer fraction.
    #[inline(always)]
    pub(crate) fn proximity(
        &self,
        seen: &[F; LANES],
        live: usize,
        o: [&[F; LANES]; 2],
        d: [&[F; LANES]; 2],
        out: &mut [F; LANES],
    ) {
        let t = self.model.wall_rays(o, d);
        for i in 0..LANES {
            let t = if seen[i] < t[i] { seen[i] } else { t[i] };
            out[i] = if i < live { F::ONE - t } else { F::ZERO };
        }
    }

    /// Lowers `t[k]`, for each live ray `k` of `rays`, to the distance fraction along it of
    /// the first of the obstacles `obstacles` and of the bodies in sorted places
    /// `candidates` (those of [`BodyView::obstacles`] and [`BodyView::candidates`], which
    /// hold every obstacle and body the rays can reach). Every fraction is at least 0 and the
    /// least is kept, so neither the order nor extra candidates change a bit.
    #[inline(always)]
    pub(crate) fn nearest<const S: usize>(
        &self,
        candidates: &[u32],
        obstacles: &[u32],
        rays: &Rays<F, S>,
        t: &mut [F; S],
    ) {
        let Rays { o, d, a, live } = rays;
        for &k in obstacles {
            let prim = &self.model.prims[k as usize];
            for r in 0..S {
                if live[r]
                    && let Some(h) = prim.ray([o[0][r], o[1][r]], [d[0][r], d[1][r]])
                    && h < t[r]
                {
                    t[r] = h;
                }
            }
        }
        let (radii, _) = self.index.radii_ids();
        for &j in candidates {
            let j = j as usize;
            let r = radii[j];
            // The ray-disc test of every ray at once, with selects for its branches: a ray
            // starting inside the body reads 0; one whose line misses it, or that points
            // away, keeps its fraction.
            for k in 0..S {
                // The body's centre is at (cx, cy) from the sensor.
                let (cx, cy) = self.index.offset(j, [o[0][k], o[1][k]]);
                let cc = cx * cx + cy * cy - r * r;
                let b = -(cx * d[0][k] + cy * d[1][k]);
                let disc = b * b - a[k] * cc;
                let h = (-b - disc.sqrt()) / a[k];
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                let hits = !(b >= F::ZERO) & !(disc < F::ZERO) & (h < t[k]);
                let v = if cc <= F::ZERO {
                    F::ZERO
                } else if hits {
                    h
                } else {
                    t[k]
                };
                t[k] = if live[k] { v } else { t[k] };
            }
        }
    }

    /// Whether an obstacle hides a source at offset `d` from the sensor at `o`.
    #[inline]
    pub(crate) fn shadowed(&self, o: [F; 2], d: [F; 2]) -> bool {
        self.model.blocked(o, d)
    }
}

/// Rebuilds [`BodyModel`] when an obstacle entity was added, changed or removed, or the
/// kinds changed, in [`crate::SimSystems::Stimuli`].
pub(crate) fn refresh_bodies<F: Real>(
    mut model: ResMut<BodyModel<F>>,
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    obstacles: Query<(&ObstacleId, Ref<Obstacle>)>,
) {
    let changed = obstacles.iter().any(|(_, o)| o.is_changed())
        || obstacles.iter().len() != model.shapes.len()
        || kinds.is_changed()
        || bounds.is_changed();
    if !changed {
        return;
    }
    let mut list: Vec<(ObstacleId, ObstacleShape)> =
        obstacles.iter().map(|(id, o)| (*id, o.0.clone())).collect();
    list.sort_by_key(|(id, _)| *id);
    let settings = BodySettings {
        contacts: model.contacts,
        obstacles: list.into_iter().map(|(_, s)| s).collect(),
        occlusion: model.occlusion,
    };
    *model = BodyModel::new(&settings, &kinds, &bounds);
}

/// Whether the neighbour index is built before sensing: proximity sensors read it, or a
/// caller asked for it ([`crate::Simulation::keep_index`]).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IndexWanted(pub bool);

pub(crate) fn index_wanted<F: Real>(wanted: Res<IndexWanted>, model: Res<BodyModel<F>>) -> bool {
    wanted.0 || model.proximity
}

pub(crate) fn contacts_wanted<F: Real>(model: Res<BodyModel<F>>) -> bool {
    model.resolves()
}

/// Reusable memory of the index build and contact resolution.
#[derive(Resource)]
pub(crate) struct BodyScratch<F: Real> {
    bodies: Bodies<F>,
    index: NeighbourIndex<F>,
    /// The centres of the contact rounds, in the index's sorted order.
    x: Vec<F>,
    y: Vec<F>,
    /// The centres a round moves the bodies to, swapped with `x` and `y` after it; they
    /// differ from `x` and `y` by the bodies the last round moved.
    xn: Vec<F>,
    yn: Vec<F>,
    /// The index's sorted place of each body of the contact query, by its place there.
    slot: Vec<u32>,
    /// The contact rounds' candidate lists, by part.
    lists: Vec<rounds::PartList<F>>,
    /// One bit for each body, in the index's sorted order: whether a round computes it,
    /// set by the round before; rounds read one and set the other in turn.
    wake: [Vec<AtomicU64>; 2],
    /// Whether rounds skip the bodies at rest among bodies at rest; always, but for the
    /// tests that hold skipping to computing every body.
    skip_resting: bool,
}

impl<F: Real> Default for BodyScratch<F> {
    fn default() -> Self {
        BodyScratch {
            bodies: Bodies::default(),
            index: NeighbourIndex::default(),
            x: Vec::new(),
            y: Vec::new(),
            xn: Vec::new(),
            yn: Vec::new(),
            slot: Vec::new(),
            lists: Vec::new(),
            wake: [Vec::new(), Vec::new()],
            skip_resting: true,
        }
    }
}

type VehicleBodies<'w, 's, F> = Query<
    'w,
    's,
    (&'static AgentId, &'static KindIndex, &'static Position<F>),
    With<HeadingTrig<F>>,
>;

/// The tables of `query`, column slices at a time.
fn tables<'a, F: Real>(
    query: &'a VehicleBodies<'_, '_, F>,
) -> impl Iterator<Item = (&'a [AgentId], &'a [KindIndex], &'a [Position<F>])> {
    query
        .contiguous_iter()
        .expect("vehicle components live in tables")
}

type MovableBodies<'w, 's, F> = Query<
    'w,
    's,
    (
        &'static AgentId,
        &'static KindIndex,
        &'static mut Position<F>,
    ),
    With<HeadingTrig<F>>,
>;

/// Copies every vehicle's centre, radius and id out of the query's tables into `out`, in
/// the query's order, table by table; a large table in parts of [`rounds::PART`] on the
/// compute task pool when `parallel`. Each part copies its own rows, so the split changes
/// nothing.
fn gather<'a, F: Real>(
    model: &BodyModel<F>,
    tables: impl Iterator<Item = (&'a [AgentId], &'a [KindIndex], &'a [Position<F>])>,
    parallel: bool,
    out: &mut Bodies<F>,
) {
    out.clear();
    for (ids, kinds, pos) in tables {
        let (start, rows) = (out.x.len(), ids.len());
        let end = start + rows;
        out.x.resize(end, F::ZERO);
        out.y.resize(end, F::ZERO);
        out.radius.resize(end, F::ZERO);
        out.id.resize(end, 0);
        let copy =
            |ids: &[AgentId],
             kinds: &[KindIndex],
             pos: &[Position<F>],
             (x, y, radius, id): (&mut [F], &mut [F], &mut [F], &mut [u32])| {
                for k in 0..ids.len() {
                    x[k] = pos[k].x;
                    y[k] = pos[k].y;
                    radius[k] = model.radius[usize::from(kinds[k].0)];
                    id[k] = ids[k].0;
                }
            };
        let Bodies { x, y, radius, id } = out;
        let cols = (
            &mut x[start..end],
            &mut y[start..end],
            &mut radius[start..end],
            &mut id[start..end],
        );
        let part = rounds::PART;
        let (x, y, radius, id) = cols;
        let parts = x
            .chunks_mut(part)
            .zip(y.chunks_mut(part))
            .zip(radius.chunks_mut(part))
            .zip(id.chunks_mut(part))
            .zip(
                ids.chunks(part)
                    .zip(kinds.chunks(part))
                    .zip(pos.chunks(part)),
            );
        run_parts(
            parallel && rows > part,
            parts,
            |_, ((((x, y), radius), id), ((ids, kinds), pos))| {
                copy(ids, kinds, pos, (x, y, radius, id))
            },
        );
    }
}

/// Builds [`NeighbourIndex`] from this tick's poses, in [`crate::SimSystems::Neighbours`].
pub(crate) fn index_bodies<F: Real>(
    model: Res<BodyModel<F>>,
    mut index: ResMut<NeighbourIndex<F>>,
    par: Res<Parallelism>,
    mut scratch: ResMut<BodyScratch<F>>,
    query: VehicleBodies<F>,
) {
    let parallel = par.enabled_for(query.iter().len() / 4, true);
    gather(&model, tables(&query), parallel, &mut scratch.bodies);
    let world = IndexWorld {
        cell: model.sense_cell,
        ..model.world
    };
    index.build(&scratch.bodies, world, parallel);
}

/// Runs `f(i, &mut out[i])` for every element, on the compute task pool when `parallel`, in
/// parts of `part`; each element is computed on its own, so the split never changes a result.
fn fill<T: Send>(parallel: bool, out: &mut [T], part: usize, f: impl Fn(usize, &mut T) + Sync) {
    let parallel = parallel && out.len() > part;
    run_parts(parallel, out.chunks_mut(part), |c, chunk| {
        for (k, v) in chunk.iter_mut().enumerate() {
            f(c * part + k, v);
        }
    });
}

/// Runs `f(c, part)` for the `c`-th of `parts`, one after another or, when `parallel`, each
/// as a task on the compute task pool. Each part is computed on its own, so either way gives
/// the same result.
fn run_parts<T: Send>(parallel: bool, parts: impl Iterator<Item = T>, f: impl Fn(usize, T) + Sync) {
    if !parallel {
        for (c, part) in parts.enumerate() {
            f(c, part);
        }
        return;
    }
    let f = &f;
    bevy_tasks::ComputeTaskPool::get().scope(|scope| {
        for (c, part) in parts.enumerate() {
            scope.spawn(async move { f(c, part) });
        }
    });
}

/// Resolves overlaps between vehicles, then against obstacles and walls, in
/// [`crate::SimSystems::Contacts`] (the rule is in the module's documentation).
pub(crate) fn resolve_contacts<F: Real>(
    model: Res<BodyModel<F>>,
    par: Res<Parallelism>,
    simd: Res<SimdChoice>,
    mut scratch: ResMut<BodyScratch<F>>,
    mut counts: ResMut<ContactCounts>,
    mut query: MovableBodies<F>,
) {
    let scratch = &mut *scratch;
    let parallel = par.enabled_for(query.iter().len() / 4, true);
    gather(
        &model,
        tables(&query.as_readonly()),
        parallel,
        &mut scratch.bodies,
    );
    let mut pairs = 0u64;
    let mut first_touches = None;
    counts.examined = 0;
    counts.touching = 0;
    if let Some(contacts) = model.contacts {
        let totals = rounds::contact_rounds(
            &model,
            contacts.iterations,
            contacts.iterations > 1,
            scratch,
            parallel,
            simd.0,
        );
        pairs = totals.pairs;
        first_touches = (contacts.iterations > 0).then_some(totals.first_touches);
        counts.examined = totals.examined;
        counts.touching = totals.touching;
    }
    // Obstacles, walls and the torus, vehicle by vehicle, in the order of the query: from
    // where the rounds left each body (in the index's order) or, without them, where it is.
    let bodies = &scratch.bodies;
    let after_rounds = model.contacts.is_some();
    let (slot, x, y) = (&scratch.slot, &scratch.x, &scratch.y);
    let scratch = &*scratch;
    let holds = model.holds();
    let torus = model.world.torus;
    let (lo, size) = (model.world.min, model.world.size);
    let touched = AtomicU64::new(0);
    // The rows of one table from the `g0`-th body of the gather: each is held on its own, so
    // parts change no result.
    let place = |g0: usize, pos: &mut [Position<F>]| {
        let mut count = 0u64;
        for (k, pos) in pos.iter_mut().enumerate() {
            let g = g0 + k;
            let (at, held) = if after_rounds {
                let s = slot[g] as usize;
                ([x[s], y[s]], scratch.held_in_place(s))
            } else {
                ([pos.x, pos.y], false)
            };
            // A body the rounds held where it is stays there (with contacts, the count of
            // bodies touching comes from the first round).
            let (mut p, t) = if held || !holds {
                (at, false)
            } else {
                model.hold(at, bodies.radius[g])
            };
            if torus {
                for k in 0..2 {
                    p[k] = wrap_coordinate(p[k], lo[k], lo[k] + size[k]);
                }
            }
            (pos.x, pos.y) = (p[0], p[1]);
            count += u64::from(t);
        }
        touched.fetch_add(count, Ordering::Relaxed);
    };
    let mut g0 = 0;
    for (_, _, pos) in query
        .contiguous_iter_mut()
        .expect("vehicle bodies live in tables")
    {
        // Every vehicle's centre is rewritten every tick.
        let pos = ContiguousMut::bypass_change_detection_split(pos).0;
        let rows = pos.len();
        let part = rounds::PART;
        run_parts(parallel && rows > part, pos.chunks_mut(part), |c, rows| {
            place(g0 + c * part, rows)
        });
        g0 += rows;
    }
    counts.vehicle_pairs = pairs;
    counts.obstacle = first_touches.unwrap_or_else(|| touched.into_inner());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The walls' rays across lanes give, lane by lane, the first wall along each ray as a
    /// ray-by-ray reading finds it: axis-parallel rays (±0 components), starts outside the
    /// walls and on them, and NaN.
    #[test]
    fn wall_rays_across_lanes_match_a_ray_at_a_time() {
        fn one_ray(lo: [f64; 2], hi: [f64; 2], o: [f64; 2], d: [f64; 2]) -> f64 {
            let mut t = 1.0f64;
            for k in 0..2 {
                if o[k] < lo[k] || o[k] > hi[k] {
                    return 0.0;
                }
                let edge = if d[k] > 0.0 {
                    (hi[k] - o[k]) / d[k]
                } else if d[k] < 0.0 {
                    (lo[k] - o[k]) / d[k]
                } else {
                    1.0
                };
                if edge < t {
                    t = edge;
                }
            }
            t
        }
        let bounds = WorldBounds {
            min: glam::DVec2::ZERO,
            max: glam::DVec2::new(4.0, 3.0),
            boundary: Boundary::Walls,
        };
        let settings = BodySettings {
            contacts: None,
            obstacles: Vec::new(),
            occlusion: false,
        };
        let kinds = VehicleKinds(vec![crate::VehicleParams::seed_body("2a")]);
        let model = BodyModel::<f64>::new(&settings, &kinds, &bounds);
        let mut next = crate::testing::uniform(0x5eed_0f0a_11aa_u64);
        let (mut ox, mut oy, mut dx, mut dy) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for i in 0..LANES {
            ox[i] = next() * 4.4 - 0.2;
            oy[i] = next() * 3.3 - 0.15;
            dx[i] = [0.0, -0.0, next() - 0.5, 3.0][i % 4];
            dy[i] = [next() - 0.5, 0.7, -0.0, next() * 8.0 - 4.0][i % 4];
        }
        (ox[1], oy[1], ox[2], dy[3]) = (0.0, 3.0, 4.0, f64::NAN);
        ox[5] = f64::NAN;
        let t = model.wall_rays([&ox, &oy], [&dx, &dy]);
        let (lo, hi) = ([0.0, 0.0], [4.0, 3.0]);
        let mut hits = 0;
        for i in 0..LANES {
            let want = one_ray(lo, hi, [ox[i], oy[i]], [dx[i], dy[i]]);
            assert_eq!(t[i].to_bits(), want.to_bits(), "lane {i}");
            hits += usize::from(want > 0.0 && want < 1.0);
        }
        assert!(hits > 4, "{hits}");
    }

    /// Many large obstacles coarsen the grid instead of filling memory, and a query still
    /// lists every obstacle near a point.
    #[test]
    fn the_obstacle_grid_stays_small_for_many_large_obstacles() {
        let shape = |i: usize| ObstacleShape::Rect {
            center: glam::DVec2::new(50.0 + i as f64 * 1e-3, 50.0),
            half_size: glam::DVec2::splat(49.0),
            angle: 0.0,
        };
        let prims: Vec<Prim<f64>> = (0..2000).map(|i| Prim::compile(&shape(i))).collect();
        let grid = ObstacleGrid::new(&prims, 0.05);
        assert!(grid.items.len() <= MAX_GRID_ENTRIES, "{}", grid.items.len());
        assert!(grid.dims[0] < 128, "{:?}", grid.dims);
        assert_eq!(grid.near([50.0, 50.0]).len(), 2000);
        assert_eq!(grid.near([-10.0, 50.0]).len(), 0);
    }
}
