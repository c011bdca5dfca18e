//! The contact rounds between vehicles, and the candidate lists that carry them.
//!
//! Each round is one parallel pass over the bodies in the index's sorted order, in parts of
//! [`PART`]. A body's overlap terms come from its candidates:
//!
//! - **Lists.** With more than one round, each body's list holds every other body within
//!   `R_i + R_j + skin` of it when the index is built, `skin` being half a cell. While no body
//!   has moved a quarter of a cell since the build (past that the index is rebuilt), no pair
//!   closes by more than the skin, so the list holds every body it can overlap, and later
//!   rounds read only the list instead of querying the grid again.
//! - **Queries.** With one round, or for a part whose lists would be longer than
//!   [`MAX_LISTED`] a body, each body queries the index in every round, reaching as much
//!   farther as the farthest any body has moved since the build.
//!
//! Both keep the candidates in the index's order and add only the pairs in contact, so the
//! same terms are summed in the same order whichever is used: the choice changes no bit.

use super::index::{IndexWorld, NeighbourIndex};
use super::{BodyModel, BodyScratch, fill};
use crate::lanes::Real;

/// Bodies per part of a round's parallel pass, and of the candidate lists.
pub(super) const PART: usize = 4096;

/// The most list entries a part keeps per body on average; a part of denser crowds queries
/// the index each round instead, so lists never take more than this many `u32` a body.
const MAX_LISTED: usize = 32;

/// The candidate lists of one part of the bodies.
#[derive(Debug, Default)]
pub(super) struct PartList {
    /// Where each body's candidates start in `items`; one more entry than bodies.
    start: Vec<u32>,
    /// Sorted places of the candidates, each body's in the index's order.
    items: Vec<u32>,
    /// Whether the lists are in use for the index as last built.
    used: bool,
}

/// What a part's pass counted.
#[derive(Clone, Copy, Default)]
struct PartTotals<F> {
    /// The largest squared distance a body of the part now is from where it was indexed.
    far: F,
    seen: u64,
    near: u64,
    /// Pairs `(i, j > i)` in contact.
    overlaps: u64,
    /// Bodies that touched an obstacle or a wall.
    touched: u64,
}

/// What the rounds counted.
pub(super) struct RoundTotals {
    /// Pairs in contact when the rounds began.
    pub(super) pairs: u64,
    /// Vehicles that the first round's hold moved.
    pub(super) first_touches: u64,
    pub(super) examined: u64,
    pub(super) touching: u64,
}

/// One body's sums over its contacts in a round.
#[derive(Clone, Copy)]
struct Push<F> {
    sx: F,
    sy: F,
    overlaps: u32,
    near: u32,
}

impl<F: Real> Push<F> {
    /// Adds the term of the candidate at offset `(dx, dy)` whose radii sum to `rr`, if they
    /// overlap, unless it is the body itself (`own`). `later` says whether it comes after the
    /// body in the index, `lower` whether the body's id is the lower (for centres exactly on
    /// top of each other). Branches on contact: for queries, most of whose candidates are not
    /// in contact.
    #[inline(always)]
    fn add(&mut self, dx: F, dy: F, rr: F, own: bool, later: bool, lower: impl FnOnce() -> bool) {
        let d2 = dx * dx + dy * dy;
        if d2 >= rr * rr || own {
            return;
        }
        let half = F::from_f64(0.5);
        self.near += 1;
        self.overlaps += u32::from(later);
        // (dx, dy) runs from the body to the other; the body moves the other way.
        if d2 > F::ZERO {
            let d = d2.sqrt();
            let s = half * (rr - d) / d;
            self.sx += -dx * s;
            self.sy += -dy * s;
        } else {
            // Coincident centres part along x, by id.
            let away = if lower() { -half } else { half };
            self.sx += away * rr;
        }
    }

    /// [`Push::add`] for a candidate other than the body, without a branch on contact, for lists, whose candidates are near enough
    /// that a predictor guesses contact poorly: the term is computed for every candidate and
    /// added as zero where there is none. A zero added to a sum that began at +0 changes no
    /// bit of it, so both give the same sums.
    #[inline(always)]
    fn add_listed(&mut self, dx: F, dy: F, rr: F, later: bool, lower: impl FnOnce() -> bool) {
        let d2 = dx * dx + dy * dy;
        let half = F::from_f64(0.5);
        // Written so that a NaN distance (an overflowed centre) counts as near, as in `add`.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let near = !(d2 >= rr * rr);
        let apart = near & (d2 > F::ZERO);
        self.near += u32::from(near);
        self.overlaps += u32::from(near & later);
        let d = d2.sqrt();
        let s = half * (rr - d) / d;
        let (tx, ty) = (-dx * s, -dy * s);
        self.sx += if apart { tx } else { F::ZERO };
        self.sy += if apart { ty } else { F::ZERO };
        if near & !apart {
            let away = if lower() { -half } else { half };
            self.sx += away * rr;
        }
    }
}

/// Runs the vehicles' contact rounds on the bodies in `scratch.bodies`, leaving the centres
/// they end at in `scratch.x` and `scratch.y`, in the index's sorted order, and in
/// `scratch.slot` where each body of `scratch.bodies` sits in it. Candidate lists are kept
/// when `listed` (the caller asks for them with more than one round); they change no bit.
pub(super) fn contact_rounds<F: Real>(
    model: &BodyModel<F>,
    iterations: u32,
    listed: bool,
    scratch: &mut BodyScratch<F>,
    parallel: bool,
) -> RoundTotals {
    let n = scratch.bodies.x.len();
    scratch.index.build(&scratch.bodies, model.world, parallel);
    // Where each body of the query sits in the index, which a rebuild renumbers.
    scratch.slot.clear();
    scratch
        .slot
        .extend((0..n).map(|g| scratch.index.slot_of(g) as u32));
    scratch.copy_centres();
    let parts = n.div_ceil(PART);
    scratch.lists.resize_with(parts, PartList::default);
    for list in &mut scratch.lists {
        list.used = false;
    }
    let mut totals = RoundTotals {
        pairs: 0,
        first_touches: 0,
        examined: 0,
        touching: 0,
    };
    let holds = !model.prims.is_empty() || model.walls.is_some();
    // The farthest any body has moved since the index was built.
    let mut drift = F::ZERO;
    let mut fresh = true;
    for round in 0..iterations {
        let cell = scratch.index.cell_size();
        let quarter = F::from_f64(0.25) * if cell[0] < cell[1] { cell[0] } else { cell[1] };
        if drift > quarter {
            scratch.rebuild(model.world, parallel);
            drift = F::ZERO;
            fresh = true;
        }
        // Lists hold pairs that close by up to twice a quarter cell, with room for rounding.
        let skin = F::from_f64(2.125) * quarter;
        let build_lists = listed && fresh;
        fresh = false;
        let BodyScratch {
            index,
            x,
            y,
            xn,
            yn,
            lists,
            ..
        } = &mut *scratch;
        xn.resize(n, F::ZERO);
        yn.resize(n, F::ZERO);
        let (index, x, y) = (&*index, &x[..], &y[..]);
        let mut work: Vec<_> = xn
            .chunks_mut(PART)
            .zip(yn.chunks_mut(PART))
            .zip(lists.iter_mut())
            .map(|((xn, yn), list)| (xn, yn, list, PartTotals::default()))
            .collect();
        fill(parallel, &mut work, 1, |c, (xn, yn, list, sums)| {
            let first = c * PART;
            if build_lists {
                build_part(index, first, xn.len(), skin, list, sums);
            }
            let reach = index.max_radius() + drift;
            let (bx, by) = index.centres();
            let (radii, ids) = index.radii_ids();
            for k in 0..xn.len() {
                let i = first + k;
                let p = [x[i], y[i]];
                let ri = radii[i];
                let mut push = Push {
                    sx: F::ZERO,
                    sy: F::ZERO,
                    overlaps: 0,
                    near: 0,
                };
                if list.used {
                    let mine = &list.items[list.start[k] as usize..list.start[k + 1] as usize];
                    for &j in mine {
                        let j = j as usize;
                        let (dx, dy) = index.offset_in(x, y, j, p);
                        push.add_listed(dx, dy, ri + radii[j], j > i, || ids[i] < ids[j]);
                    }
                    sums.seen += mine.len() as u64;
                } else {
                    index.for_each_range(p, ri + reach, &mut |lo, hi| {
                        // The sums in registers for the run; the closure's captures are not.
                        let mut run = push;
                        for j in lo..hi {
                            let (dx, dy) = index.offset_in(x, y, j, p);
                            let rr = ri + radii[j];
                            run.add(dx, dy, rr, j == i, j > i, || ids[i] < ids[j]);
                        }
                        push = run;
                        // Every other body of the run (a body that has left its cell may not
                        // be in any run of its own query).
                        sums.seen += (hi - lo) as u64 - u64::from((lo..hi).contains(&i));
                    });
                }
                sums.near += u64::from(push.near);
                sums.overlaps += u64::from(push.overlaps);
                // Obstacles and walls hold in every round, so that bodies pressed against
                // them push back on the others.
                let p = [p[0] + push.sx, p[1] + push.sy];
                let (p, touched) = if holds { model.hold(p, ri) } else { (p, false) };
                sums.touched += u64::from(touched);
                xn[k] = p[0];
                yn[k] = p[1];
                let (dx, dy) = (p[0] - bx[i], p[1] - by[i]);
                let d2 = dx * dx + dy * dy;
                // A NaN centre (refused input aside, an overflow) never drifts.
                if d2 > sums.far {
                    sums.far = d2;
                }
            }
        });
        let mut far = F::ZERO;
        for (_, _, _, sums) in &work {
            if sums.far > far {
                far = sums.far;
            }
            totals.examined += sums.seen;
            totals.touching += sums.near;
            if round == 0 {
                totals.pairs += sums.overlaps;
                totals.first_touches += sums.touched;
            }
        }
        drop(work);
        std::mem::swap(&mut scratch.x, &mut scratch.xn);
        std::mem::swap(&mut scratch.y, &mut scratch.yn);
        drift = far.sqrt();
    }
    totals
}

/// Builds the candidate lists of the `len` bodies from sorted place `first`, from where
/// they were indexed; leaves them unused when they would be longer than [`MAX_LISTED`] a
/// body. Counts the bodies the queries looked at in `sums.seen`.
fn build_part<F: Real>(
    index: &NeighbourIndex<F>,
    first: usize,
    len: usize,
    skin: F,
    list: &mut PartList,
    sums: &mut PartTotals<F>,
) {
    list.start.clear();
    list.items.clear();
    list.used = false;
    list.start.push(0);
    let (radii, _) = index.radii_ids();
    let reach = index.max_radius() + skin;
    let cap = MAX_LISTED * len;
    for i in first..first + len {
        let p = index.position(i);
        let ri = radii[i];
        let items = &mut list.items;
        index.for_each_range(p, ri + reach, &mut |lo, hi| {
            sums.seen += (hi - lo) as u64 - u64::from((lo..hi).contains(&i));
            for (k, &rj) in radii[lo..hi].iter().enumerate() {
                let j = lo + k;
                let (dx, dy) = index.offset(j, p);
                let rr = ri + rj + skin;
                if dx * dx + dy * dy < rr * rr && j != i {
                    items.push(j as u32);
                }
            }
        });
        if list.items.len() > cap {
            list.items.clear();
            list.start.clear();
            return;
        }
        list.start.push(list.items.len() as u32);
    }
    list.used = true;
}

impl<F: Real> BodyScratch<F> {
    /// Builds the index again from the contact rounds' centres, and renumbers `x`, `y` and
    /// `slot` into its new order.
    fn rebuild(&mut self, world: IndexWorld<F>, parallel: bool) {
        self.index.rebuild_moved(&self.x, &self.y, world, parallel);
        for s in &mut self.slot {
            *s = self.index.slot_of(*s as usize) as u32;
        }
        self.copy_centres();
    }

    /// Starts the rounds' centres `x` and `y` from the index's.
    fn copy_centres(&mut self) {
        let (x, y) = self.index.centres();
        self.x.clear();
        self.x.extend_from_slice(x);
        self.y.clear();
        self.y.extend_from_slice(y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bounds::{Boundary, WorldBounds};
    use crate::config::{BodySettings, ContactSettings, VehicleKinds, VehicleParams};
    use glam::DVec2;

    /// 12,000 bodies on a 10 × 10 torus: with `band`, half in a dense band (lists longer than
    /// the cap) and half sparse above it; otherwise on a jittered lattice one diameter apart,
    /// whose rounds move bodies little, so lists outlive rounds while pushes close new pairs.
    fn crowd(band: bool) -> (BodyModel<f64>, BodyScratch<f64>) {
        let bounds = WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(10.0),
            boundary: Boundary::Torus,
        };
        let settings = BodySettings {
            contacts: Some(ContactSettings { iterations: 6 }),
            obstacles: Vec::new(),
            occlusion: false,
        };
        let kinds = VehicleKinds(vec![VehicleParams::seed_body("2a")]);
        let model = BodyModel::<f64>::new(&settings, &kinds, &bounds);
        let mut scratch = BodyScratch::default();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            // SplitMix64, to a double in [0, 1).
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            (z ^ (z >> 31)) as f64 / 2f64.powi(64)
        };
        let b = &mut scratch.bodies;
        let n = if band { 12_000u32 } else { 10_000 };
        for i in 0..n {
            let (x, y) = if !band {
                let (cx, cy) = (f64::from(i % 100), f64::from(i / 100));
                let jitter = |u: f64| 0.02 * (u - 0.5);
                (0.1 * cx + jitter(uniform()), 0.1 * cy + jitter(uniform()))
            } else if i < 6000 {
                (10.0 * uniform(), uniform())
            } else {
                (10.0 * uniform(), 1.0 + 9.0 * uniform())
            };
            b.x.push(x);
            b.y.push(y);
            b.radius.push(model.radius[0]);
            // Ids shuffled against the order given.
            b.id.push((i * 7919) % n);
        }
        (model, scratch)
    }

    /// Runs the rounds with and without lists; checks that they give the same bits, and
    /// returns the scratch of the run with lists.
    fn same_with_and_without_lists(band: bool) -> BodyScratch<f64> {
        let (model, mut listed) = crowd(band);
        let (_, mut queried) = crowd(band);
        let a = contact_rounds(&model, 6, true, &mut listed, false);
        let b = contact_rounds(&model, 6, false, &mut queried, false);
        let n = listed.bodies.x.len();
        for g in 0..n {
            let (s, t) = (listed.slot[g] as usize, queried.slot[g] as usize);
            assert_eq!(listed.x[s].to_bits(), queried.x[t].to_bits(), "body {g}");
            assert_eq!(listed.y[s].to_bits(), queried.y[t].to_bits(), "body {g}");
        }
        assert!(a.touching > 0 && a.pairs > 0);
        assert_eq!((a.pairs, a.touching), (b.pairs, b.touching));
        assert!(queried.lists.iter().all(|l| !l.used));
        // And the bodies did move.
        let moved = (0..n)
            .filter(|&g| listed.x[listed.slot[g] as usize] != listed.bodies.x[g])
            .count();
        assert!(moved > n / 2, "{moved}");
        listed
    }

    /// Lists kept over several rounds, while pushes bring new pairs into contact, give the
    /// bits of a query in every round.
    #[test]
    fn lists_kept_over_rounds_move_bodies_as_queries_do() {
        let listed = same_with_and_without_lists(false);
        assert!(listed.lists.iter().all(|l| l.used));
    }

    /// Parts with lists beside parts whose lists would pass the cap give the bits of queries.
    #[test]
    fn parts_with_and_without_lists_move_bodies_as_queries_do() {
        let listed = same_with_and_without_lists(true);
        // The band's part keeps no lists; a part of the sparse rest does.
        assert!(!listed.lists[0].used);
        assert!(listed.lists.iter().any(|l| l.used));
    }
}
