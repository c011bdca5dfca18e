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
//! Both keep the candidates in the index's order. A body's terms are summed in
//! [`SUM_LANES`] partial sums, the candidate in sorted place `j` going to lane
//! `j % SUM_LANES`, each lane in candidate order, and the lanes are added in a fixed tree at
//! the end. A list adds its entries one by one to their lanes; a query's pass computes a
//! chunk of `SUM_LANES` consecutive sorted places side by side (two chunks at a time where
//! the run is long enough) and adds each lane's term to its own sum, a zero where there is
//! no contact, which changes no bit. So the same terms go to the same sums in the same order
//! whichever is used, at any SIMD width: the choice changes no bit. The partial sums keep
//! eight independent chains of additions per body, where one sum in candidate order made
//! every addition wait for the last. In `f32` on the AVX2 and AVX-512 paths, a query's terms
//! come from the kernel of [`super::avx2`], written with intrinsics, which gives the same
//! bits and hands back to the portable kernel any body with a candidate on its centre.
//!
//! The first round after a build computes every body, each from the list entries it has
//! just built (a body's push takes only the entries that touch it: the others would add
//! zeros). Later rounds compute only the bodies the round before woke: each body it moved
//! wakes itself and every body in its list, or without lists every body in the cells of a
//! query around it reaching `R_j + R_max + skin`. A body whose push a move can change
//! touches the moved body where it was or where it is, so it is among those woken; any
//! other body would compute the same terms from the same bits as in the last round and
//! stay where it is, so skipping it changes no bit either, and a round that moves no body
//! ends the rounds. The flags are one bit a body, one set read and cleared by a round while
//! it sets the other. Nothing else a round does is done for every body: the two buffers of
//! centres differ only by the bodies the last round moved, which a part copies across
//! before its pass, and a part's farthest drift from where its bodies were indexed (which
//! decides the rebuilds) is recounted over the part only when the body that was farthest
//! moves. So the work of a later round follows the bodies it wakes, not the crowd.

#[cfg(target_arch = "x86_64")]
use super::avx2::{self, Avx2};
use super::index::{IndexWorld, NeighbourIndex, image_offset};
use super::{BodyModel, BodyScratch, fill};
use crate::lanes::{Real, SimdPath, dispatch};
use std::sync::atomic::{AtomicU64, Ordering};

/// Bodies per part of a round's parallel pass, and of the candidate lists.
pub(super) const PART: usize = 4096;

/// The most list entries a part keeps per body on average; a part of denser crowds queries
/// the index each round instead, so lists never take more than this many `u32` a body.
const MAX_LISTED: usize = 32;

/// The candidate lists of one part of the bodies, and what the rounds keep of the part.
#[derive(Debug)]
pub(super) struct PartList<F> {
    /// Where each body's candidates start in `items`; one more entry than bodies.
    start: Vec<u32>,
    /// Sorted places of the candidates, each body's in the index's order.
    items: Vec<u32>,
    /// Whether the lists are in use for the index as last built.
    used: bool,
    /// The places in the part of the bodies a round computes.
    active: Vec<u32>,
    /// The places in the part of the bodies the last round moved.
    moves: Vec<u32>,
    /// The largest squared distance a body of the part is from where it was indexed.
    far: F,
    /// By place in the part, whether the last round to compute the body found no push on
    /// it and the obstacles and walls holding it where it is: where it is, holding it again
    /// would leave it there, bit for bit.
    held: Vec<bool>,
}

impl<F: Real> Default for PartList<F> {
    fn default() -> Self {
        PartList {
            start: Vec::new(),
            items: Vec::new(),
            used: false,
            active: Vec::new(),
            moves: Vec::new(),
            far: F::ZERO,
            held: Vec::new(),
        }
    }
}

impl<F: Real> PartList<F> {
    /// The candidates of the body in place `k` of the part, where the part keeps lists.
    #[inline(always)]
    fn of(&self, k: usize) -> Option<&[u32]> {
        self.used
            .then(|| &self.items[self.start[k] as usize..self.start[k + 1] as usize])
    }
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
    /// Bodies the round moved.
    moved: u64,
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

/// Lanes of a body's partial sums: the term of the candidate in sorted place `j` goes to
/// lane `j % SUM_LANES`, and the lanes are added in a fixed tree at the end. The same for
/// every SIMD path (a path narrower than this computes a chunk in two or more registers),
/// so the sums do not depend on it.
const SUM_LANES: usize = 8;

/// One body's sums over its contacts in a round, in [`SUM_LANES`] partial sums, and its
/// counts of contacts in as many lanes.
#[derive(Clone, Copy)]
struct Push<F> {
    sx: [F; SUM_LANES],
    sy: [F; SUM_LANES],
    /// Candidates touching the body.
    near: [u32; SUM_LANES],
    /// Those of them after it in the index.
    later: [u32; SUM_LANES],
}

impl<F: Real> Push<F> {
    fn new() -> Self {
        Push {
            sx: [F::ZERO; SUM_LANES],
            sy: [F::ZERO; SUM_LANES],
            near: [0; SUM_LANES],
            later: [0; SUM_LANES],
        }
    }

    /// The push: the lanes' sums added in a fixed tree.
    #[inline(always)]
    fn total(&self) -> (F, F) {
        let tree =
            |v: &[F; SUM_LANES]| ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
        (tree(&self.sx), tree(&self.sy))
    }

    /// Candidates touching the body, and those of them after it in the index.
    #[inline(always)]
    fn counts(&self) -> (u32, u32) {
        (self.near.iter().sum(), self.later.iter().sum())
    }

    /// Adds the terms of the bodies in sorted places `run`, centred at `x` and `y`, on the
    /// body in sorted place `i` at `p`, in order, skipping the body itself.
    ///
    /// In chunks of [`SUM_LANES`] sorted places aligned to multiples of it, without a branch,
    /// so that the compiler vectorises a chunk at the width of the calling
    /// [`crate::SimdPath`]: every lane computes its candidate's term exactly as
    /// [`Push::add_listed`] does, and zero where there is none (outside the run, the body
    /// itself, no contact), and adds it to its own lane's sum. A zero added to a sum that
    /// began at +0 changes no bit of it, so each lane holds the sum of its contacts in order,
    /// as a list gives it.
    #[inline(always)]
    #[expect(clippy::too_many_arguments, reason = "the columns of the index")]
    fn add_run(
        &mut self,
        image: Option<([F; 2], [F; 2])>,
        x: &[F],
        y: &[F],
        radii: &[F],
        ids: &[u32],
        i: usize,
        p: [F; 2],
        run: std::ops::Range<usize>,
    ) {
        let body = Body {
            p,
            r: radii[i],
            id: ids[i],
            // Sorted places fit in u32 (the index numbers bodies so), and u32 lanes are as
            // narrow as f32 ones.
            slot: i as u32,
            run: (run.start as u32, run.end as u32),
            image,
        };
        let n = x.len();
        let mut a = run.start - run.start % SUM_LANES;
        while a < run.end {
            if a + 2 * SUM_LANES <= n && a + SUM_LANES < run.end {
                // Two chunks at once, whose terms are computed side by side.
                const TWO: usize = 2 * SUM_LANES;
                let chunk = Chunk::<F, TWO> {
                    x: cut(x, a),
                    y: cut(y, a),
                    r: cut(radii, a),
                    id: cut(ids, a),
                };
                self.add_chunks(&chunk, a as u32, &body);
                a += TWO;
            } else {
                // One chunk; the last of the arrays is padded with bodies infinitely far away.
                let far = F::from_f64(f64::INFINITY);
                let chunk = Chunk::<F, SUM_LANES> {
                    x: lanes(x, a, far),
                    y: lanes(y, a, far),
                    r: lanes(radii, a, F::ZERO),
                    id: lanes(ids, a, 0),
                };
                self.add_chunks(&chunk, a as u32, &body);
                a += SUM_LANES;
            }
        }
    }

    /// Adds to each lane the terms on `body` of the candidates in sorted places
    /// `first + k · SUM_LANES + lane` (`W / SUM_LANES` chunks, in order), those of `chunk`,
    /// of those in the body's run that are not the body.
    /// Every lane is computed alike, with selects for branches, so the loops vectorise.
    #[inline(always)]
    fn add_chunks<const W: usize>(&mut self, chunk: &Chunk<F, W>, first: u32, body: &Body<F>) {
        let (lo, hi) = body.run;
        let (a, b) = (first, first + W as u32);
        // Most chunks of a run lie inside it and leave the body out: they need no masks.
        if a >= lo && b <= hi && !(a <= body.slot && body.slot < b) {
            self.add_lanes::<W, false>(chunk, first, body);
        } else {
            self.add_lanes::<W, true>(chunk, first, body);
        }
    }

    /// [`Push::add_chunks`] for a chunk that may reach outside the body's run or hold the
    /// body (`MASKED`), or lies inside the run and leaves the body out.
    #[inline(always)]
    fn add_lanes<const W: usize, const MASKED: bool>(
        &mut self,
        chunk: &Chunk<F, W>,
        first: u32,
        body: &Body<F>,
    ) {
        let Chunk {
            x: xs,
            y: ys,
            r: rs,
            id: is,
        } = chunk;
        let (mut dx, mut dy) = ([F::ZERO; W], [F::ZERO; W]);
        for l in 0..W {
            dx[l] = xs[l] - body.p[0];
            dy[l] = ys[l] - body.p[1];
        }
        // Outside the loop above, so that the lanes are computed without images where the
        // query needs none.
        if body.image.is_some() {
            for l in 0..W {
                (dx[l], dy[l]) = image_offset(dx[l], dy[l], body.image);
            }
        }
        let (lo, hi) = body.run;
        let (mut tx, mut ty) = ([F::ZERO; W], [F::ZERO; W]);
        let (mut near, mut later) = ([0u32; W], [0u32; W]);
        for l in 0..W {
            let rr = body.r + rs[l];
            let (px, py, touch, apart) = term(dx[l], dy[l], rr);
            let j = first + l as u32;
            let touch = if MASKED {
                touch & (j >= lo) & (j < hi) & (j != body.slot)
            } else {
                touch
            };
            let coincident = parting(body.id < is[l], rr);
            tx[l] = if touch & apart {
                px
            } else if touch {
                coincident
            } else {
                F::ZERO
            };
            ty[l] = if touch & apart { py } else { F::ZERO };
            near[l] = u32::from(touch);
            later[l] = u32::from(touch & (j > body.slot));
        }
        for c in 0..W / SUM_LANES {
            for l in 0..SUM_LANES {
                let k = c * SUM_LANES + l;
                self.sx[l] += tx[k];
                self.sy[l] += ty[k];
                self.near[l] += near[k];
                self.later[l] += later[k];
            }
        }
    }

    /// Adds the term of one listed candidate in sorted place `j`, at offset `(dx, dy)`,
    /// whose radii sum to `rr` (not the body itself), as [`Push::add_run`] adds it. `later`
    /// says whether it comes after the body in the index, `lower` whether the body's id is
    /// the lower (asked only for centres exactly on top of each other, so the candidate's id
    /// is rarely read).
    #[inline(always)]
    fn add_listed(
        &mut self,
        j: usize,
        dx: F,
        dy: F,
        rr: F,
        later: bool,
        lower: impl FnOnce() -> bool,
    ) {
        let (tx, ty, near, apart) = term(dx, dy, rr);
        let l = j % SUM_LANES;
        self.near[l] += u32::from(near);
        self.later[l] += u32::from(near & later);
        self.sx[l] += if apart { tx } else { F::ZERO };
        self.sy[l] += if apart { ty } else { F::ZERO };
        if near & !apart {
            self.sx[l] += parting(lower(), rr);
        }
    }
}

/// The push on the body in sorted place `i` at `p` of every other body within `reach` of
/// it in the index, centred at `x` and `y`, by the AVX2 kernel ([`avx2`]), and how many
/// bodies the query examined; `None` where the bodies are not `f32` or the kernel leaves the
/// body to the portable one. The same bits as [`Push::add_run`] over the same runs.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn query_avx2<F: Real>(
    kernel: Avx2,
    index: &NeighbourIndex<F>,
    image: Option<([F; 2], [F; 2])>,
    (x, y, radii): (&[F], &[F], &[F]),
    i: usize,
    p: [F; 2],
    reach: F,
) -> Option<(Push<F>, u64)> {
    let (xs, ys, rs) = (F::as_f32s(x)?, F::as_f32s(y)?, F::as_f32s(radii)?);
    // Exact: `F` is `f32` here.
    let narrow = |v: F| v.to_f64() as f32;
    let query = avx2::Query {
        x: xs,
        y: ys,
        radius: rs,
        p: p.map(narrow),
        r: rs[i],
        slot: i,
        image: image.map(|(size, half)| (size.map(narrow), half.map(narrow))),
    };
    // A query's runs, a row of cells each (two where a row wraps), for one call of the
    // kernel, which keeps the sums in registers across them.
    const RUNS: usize = 16;
    let mut runs = [(0u32, 0u32); RUNS];
    let (mut count, mut seen) = (0, 0);
    let mut sums = avx2::Sums::default();
    let mut done = true;
    index.for_each_range(p, reach, |lo, hi| {
        if count == RUNS {
            done = done && kernel.add_runs(&mut sums, &query, &runs);
            count = 0;
        }
        // Sorted places fit in u32 (the index numbers bodies so).
        runs[count] = (lo as u32, hi as u32);
        count += 1;
        seen += others_in(lo, hi, i);
    });
    done = done && kernel.add_runs(&mut sums, &query, &runs[..count]);
    let widen = |v: [f32; SUM_LANES]| v.map(|v| F::from_f64(f64::from(v)));
    done.then(|| {
        let push = Push {
            sx: widen(sums.sx),
            sy: widen(sums.sy),
            near: sums.near,
            later: sums.later,
        };
        (push, seen)
    })
}

/// The bodies of the run of sorted places `lo..hi` other than the one in place `i`: those a
/// query of that body examines in the run.
#[inline(always)]
fn others_in(lo: usize, hi: usize, i: usize) -> u64 {
    (hi - lo) as u64 - u64::from((lo..hi).contains(&i))
}

/// `W` values of `v` from place `a`.
#[inline(always)]
fn cut<const W: usize, T: Copy>(v: &[T], a: usize) -> [T; W] {
    v[a..a + W].try_into().unwrap()
}

/// `W` values of `v` from place `a`, those past its end being `pad`.
#[inline(always)]
fn lanes<const W: usize, T: Copy>(v: &[T], a: usize, pad: T) -> [T; W] {
    if a + W <= v.len() {
        return cut(v, a);
    }
    let mut out = [pad; W];
    out[..v.len() - a].copy_from_slice(&v[a..]);
    out
}

/// The centres, radii and ids of `W` consecutive sorted places.
struct Chunk<F, const W: usize> {
    x: [F; W],
    y: [F; W],
    r: [F; W],
    id: [u32; W],
}

/// The body a query's terms act on.
struct Body<F> {
    /// Centre, radius, id and sorted place.
    p: [F; 2],
    r: F,
    id: u32,
    slot: u32,
    /// The sorted places of the run of candidates being added.
    run: (u32, u32),
    /// The world's size and half size where the query's offsets need minimum images
    /// ([`NeighbourIndex::image_for`]).
    image: Option<([F; 2], [F; 2])>,
}

/// The push on a body from another at offset `(dx, dy)` whose radii sum to `rr`, computed
/// whether or not they touch; whether they touch (overlap), and whether their centres are
/// apart. The push holds only when both: it moves the body by half the overlap, away along
/// the line of centres. A NaN distance (an overflowed centre) counts as touching.
#[inline(always)]
fn term<F: Real>(dx: F, dy: F, rr: F) -> (F, F, bool, bool) {
    let d2 = dx * dx + dy * dy;
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let near = !(d2 >= rr * rr);
    let apart = near & (d2 > F::ZERO);
    let d = d2.sqrt();
    let s = F::from_f64(0.5) * (rr - d) / d;
    (-dx * s, -dy * s, near, apart)
}

/// The push along x on a body whose centre coincides with another's, their radii summing to
/// `rr`: the two part along x, the one with the `lower` id towards -x.
#[inline(always)]
fn parting<F: Real>(lower: bool, rr: F) -> F {
    let half = F::from_f64(0.5);
    (if lower { -half } else { half }) * rr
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
    simd: SimdPath,
) -> RoundTotals {
    let n = scratch.bodies.x.len();
    scratch.index.build(&scratch.bodies, model.world, parallel);
    // Where each body of the query sits in the index, which a rebuild renumbers.
    scratch.slot.clear();
    scratch
        .slot
        .extend((0..n).map(|g| scratch.index.slot_of(g) as u32));
    let parts = n.div_ceil(PART);
    scratch.lists.resize_with(parts, PartList::default);
    for list in &mut scratch.lists {
        list.used = false;
    }
    scratch.start_rounds();
    let mut totals = RoundTotals {
        pairs: 0,
        first_touches: 0,
        examined: 0,
        touching: 0,
    };
    let holds = model.holds();
    #[cfg(target_arch = "x86_64")]
    let kernel = Avx2::on(simd);
    // The farthest any body has moved since the index was built.
    let mut drift = F::ZERO;
    let mut fresh = true;
    // Whether every body is computed this round: the first, and the first after a rebuild
    // (which renumbers the bodies, and with them the bodies the last round woke).
    let mut all = true;
    for round in 0..iterations {
        let cell = scratch.index.cell_size();
        let quarter = F::from_f64(0.25) * if cell[0] < cell[1] { cell[0] } else { cell[1] };
        if drift > quarter {
            scratch.rebuild(model.world, parallel);
            drift = F::ZERO;
            fresh = true;
            all = true;
        }
        // Lists hold pairs that close by up to twice a quarter cell, with room for rounding.
        let skin = F::from_f64(2.125) * quarter;
        let build_lists = listed && fresh;
        fresh = false;
        let last = round + 1 == iterations;
        let BodyScratch {
            index,
            x,
            y,
            xn,
            yn,
            lists,
            wake,
            ..
        } = &mut *scratch;
        let (even, odd) = wake.split_at_mut(1);
        let (woken, waking) = if round % 2 == 0 {
            (&even[0][..], &odd[0][..])
        } else {
            (&odd[0][..], &even[0][..])
        };
        let (index, x, y) = (&*index, &x[..], &y[..]);
        let mut work: Vec<_> = xn
            .chunks_mut(PART)
            .zip(yn.chunks_mut(PART))
            .zip(lists.iter_mut())
            .map(|((xn, yn), list)| (xn, yn, list, PartTotals::default()))
            .collect();
        fill(parallel, &mut work, 1, |c, (xn, yn, list, sums)| {
            dispatch!(simd, || {
                let first = c * PART;
                let len = xn.len();
                let reach = index.max_radius() + drift;
                let (bx, by) = index.centres();
                let (radii, ids) = index.radii_ids();
                // `xn` holds the centres before the last round (the buffers swap after each):
                // bring the bodies it moved up to date, and this buffer is `x` again.
                let mut moves = std::mem::take(&mut list.moves);
                for &k in &moves {
                    let k = k as usize;
                    xn[k] = x[first + k];
                    yn[k] = y[first + k];
                }
                moves.clear();
                // A body at rest among bodies at rest since the last round would be computed
                // from the same bits as in it, and so stay where it is: only the bodies the
                // last round woke are computed.
                let mut active = std::mem::take(&mut list.active);
                choose_active(woken, first, len, all, &mut active);
                let farthest = list.far;
                let (mut far, mut recount) = (farthest, false);
                let mut held = std::mem::take(&mut list.held);
                // Moves the body in place `k` of the part from `p` by its push, holds it
                // against obstacles and walls (in every round, so that bodies pressed
                // against them push back on the others), and notes it if it moved.
                let mut settle = |k: usize, p: [F; 2], push: &Push<F>| {
                    let i = first + k;
                    let (near, later) = push.counts();
                    sums.near += u64::from(near);
                    sums.overlaps += u64::from(later);
                    let (sx, sy) = push.total();
                    let q = [p[0] + sx, p[1] + sy];
                    let unpushed = q[0].same_bits(p[0]) & q[1].same_bits(p[1]);
                    let (q, touched) = if holds {
                        model.hold(q, radii[i])
                    } else {
                        (q, false)
                    };
                    sums.touched += u64::from(touched);
                    let stays = q[0].same_bits(p[0]) & q[1].same_bits(p[1]);
                    // Held where it is from where it is.
                    held[k] = unpushed & stays;
                    if stays {
                        return;
                    }
                    xn[k] = q[0];
                    yn[k] = q[1];
                    moves.push(k as u32);
                    let b = [bx[i], by[i]];
                    // The part's farthest drift, exactly: recounted only when a body that was
                    // as far as the farthest moves (a NaN centre never drifts).
                    recount |= distance2(p, b) >= farthest;
                    let d2 = distance2(q, b);
                    if d2 > far {
                        far = d2;
                    }
                };
                // A fresh round computes every body, each from the list entries it has just
                // built, where lists are kept; from the first body past the cap, or without
                // lists, by queries.
                let mut from = 0;
                if build_lists {
                    let (used, built, seen) = build_part(
                        index,
                        first,
                        len,
                        skin,
                        (&mut list.start, &mut list.items),
                        |k, p, push| settle(k, p, push),
                    );
                    (list.used, from) = (used, built);
                    sums.seen += seen;
                }
                // Places in `active` rise; those before `from` were settled by the build.
                let rest = active.partition_point(|&k| (k as usize) < from);
                for &k in &active[rest..] {
                    let k = k as usize;
                    let i = first + k;
                    let p = p_of(x, y, i);
                    let ri = radii[i];
                    let mut push = Push::new();
                    if let Some(mine) = list.of(k) {
                        for &j in mine {
                            let j = j as usize;
                            let (dx, dy) = index.offset_in(x, y, j, p);
                            push.add_listed(j, dx, dy, ri + radii[j], j > i, || ids[i] < ids[j]);
                        }
                        sums.seen += mine.len() as u64;
                    } else {
                        let image = index.image_for(p, ri + reach);
                        #[cfg(target_arch = "x86_64")]
                        let fast = kernel.and_then(|kernel| {
                            query_avx2(kernel, index, image, (x, y, radii), i, p, ri + reach)
                        });
                        #[cfg(not(target_arch = "x86_64"))]
                        let fast = None;
                        if let Some((pushed, seen)) = fast {
                            push = pushed;
                            sums.seen += seen;
                        } else {
                            // Inlined, so that it is compiled for the dispatched width.
                            index.for_each_range(
                                p,
                                ri + reach,
                                #[inline(always)]
                                |lo, hi| {
                                    // The sums in registers for the run; the closure's
                                    // captures are not.
                                    let mut run = push;
                                    run.add_run(image, x, y, radii, ids, i, p, lo..hi);
                                    push = run;
                                    // Every other body of the run (a body that has left its
                                    // cell may not be in any run of its own query).
                                    sums.seen += others_in(lo, hi, i);
                                },
                            );
                        }
                    }
                    settle(k, p, &push);
                }
                list.active = active;
                list.moves = moves;
                list.held = held;
                // The last round wakes none.
                let wakes = if last { &[][..] } else { &list.moves[..] };
                for &k in wakes {
                    let k = k as usize;
                    wake_around(waking, index, first + k, list.of(k), skin);
                }
                let (bx, by) = (&bx[first..first + len], &by[first..first + len]);
                if recount {
                    far = farthest_drift(xn, yn, bx, by);
                }
                debug_assert!(
                    farthest_drift(xn, yn, bx, by).same_bits(far),
                    "a part's drift kept by its moves is its drift counted afresh"
                );
                list.far = far;
                sums.far = far;
                sums.moved = list.moves.len() as u64;
            })
        });
        let mut far = F::ZERO;
        let mut moved_bodies = 0;
        for (_, _, _, sums) in &work {
            if sums.far > far {
                far = sums.far;
            }
            moved_bodies += sums.moved;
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
        all = !scratch.skip_resting;
        if moved_bodies == 0 {
            // Every later round would start from the bits this one did.
            break;
        }
    }
    totals
}

/// The largest squared distance from a centre `(x, y)` to the one `(bx, by)` in the same
/// place (a NaN distance, from an overflowed centre, never counts).
#[inline(always)]
fn farthest_drift<F: Real>(x: &[F], y: &[F], bx: &[F], by: &[F]) -> F {
    let mut far = F::ZERO;
    for k in 0..x.len() {
        let d2 = distance2([x[k], y[k]], [bx[k], by[k]]);
        if d2 > far {
            far = d2;
        }
    }
    far
}

/// The squared distance from `p` to `b`.
#[inline(always)]
fn distance2<F: Real>(p: [F; 2], b: [F; 2]) -> F {
    let (dx, dy) = (p[0] - b[0], p[1] - b[1]);
    dx * dx + dy * dy
}

/// Lists in `active` the places in the part from sorted place `first` (`len` bodies) of the
/// bodies a round computes: every body when `all`, else those the last round woke. Clears
/// the part's flags in `woken` either way.
#[inline(always)]
fn choose_active(woken: &[AtomicU64], first: usize, len: usize, all: bool, active: &mut Vec<u32>) {
    active.clear();
    // Parts start on a word: PART is a multiple of 64.
    let words = &woken[first / 64..(first + len).div_ceil(64)];
    for (w, word) in words.iter().enumerate() {
        let mut bits = word.swap(0, Ordering::Relaxed);
        while !all && bits != 0 {
            active.push((w * 64) as u32 + bits.trailing_zeros());
            bits &= bits - 1;
        }
    }
    if all {
        active.extend(0..len as u32);
    }
}

/// Wakes, for the next round, the moved body in sorted place `i` and every body whose push
/// it can change: those it touches, where it was or now is. Each of them is within
/// `R_i + R_j` of it, and so, no body having moved farther than a quarter cell since the
/// build (or the next round rebuilds and computes every body), within `R_i + R_j + skin` of
/// it where they were indexed: in its list `mine`, or without one in the cells its query
/// with that reach covers. Waking more bodies changes no bit, only the work.
#[inline(always)]
fn wake_around<F: Real>(
    waking: &[AtomicU64],
    index: &NeighbourIndex<F>,
    i: usize,
    mine: Option<&[u32]>,
    skin: F,
) {
    let wake = |j: usize| {
        waking[j / 64].fetch_or(1 << (j % 64), Ordering::Relaxed);
    };
    wake(i);
    if let Some(mine) = mine {
        for &j in mine {
            wake(j as usize);
        }
    } else {
        let reach = index.radius(i) + index.max_radius() + skin;
        index.for_each_range(index.position(i), reach, |lo, hi| (lo..hi).for_each(wake));
    }
}

/// The centre of the body in sorted place `i`.
#[inline(always)]
fn p_of<F: Real>(x: &[F], y: &[F], i: usize) -> [F; 2] {
    [x[i], y[i]]
}

/// Builds the candidate lists `(start, items)` of the `len` bodies from sorted place
/// `first`, from where they were indexed, and hands each body's push from its entries to
/// `settle` as soon as they are built (`settle(place in the part, centre, push)`): the
/// rounds' centres are where the bodies were indexed in the round after a build. Stops
/// after the body whose entries pass [`MAX_LISTED`] a body on average, leaving the lists
/// empty. Returns whether the lists were built, how many bodies were settled, and how many
/// bodies the queries looked at.
fn build_part<F: Real>(
    index: &NeighbourIndex<F>,
    first: usize,
    len: usize,
    skin: F,
    (start, items): (&mut Vec<u32>, &mut Vec<u32>),
    mut settle: impl FnMut(usize, [F; 2], &Push<F>),
) -> (bool, usize, u64) {
    start.clear();
    items.clear();
    start.push(0);
    let (radii, ids) = index.radii_ids();
    let (x, y) = index.centres();
    let reach = index.max_radius() + skin;
    let cap = MAX_LISTED * len;
    let mut seen = 0;
    for i in first..first + len {
        let p = index.position(i);
        let ri = radii[i];
        let image = index.image_for(p, ri + reach);
        let mut push = Push::new();
        index.for_each_range(
            p,
            ri + reach,
            #[inline(always)]
            |lo, hi| {
                seen += others_in(lo, hi, i);
                for (k, &rj) in radii[lo..hi].iter().enumerate() {
                    let j = lo + k;
                    let (dx, dy) = image_offset(x[j] - p[0], y[j] - p[1], image);
                    let d2 = dx * dx + dy * dy;
                    let (rr, listed) = (ri + rj, ri + rj + skin);
                    if d2 < listed * listed && j != i {
                        items.push(j as u32);
                        // An entry that does not touch would add a zero.
                        if d2 < rr * rr {
                            push.add_listed(j, dx, dy, rr, j > i, || ids[i] < ids[j]);
                        }
                    }
                }
            },
        );
        settle(i - first, p, &push);
        if items.len() > cap {
            items.clear();
            start.clear();
            return (false, i - first + 1, seen);
        }
        start.push(items.len() as u32);
    }
    (true, len, seen)
}

impl<F: Real> BodyScratch<F> {
    /// Whether the body in sorted place `slot` is where the rounds last held it from where
    /// it is ([`PartList::held`]), so that holding it again would not move it.
    pub(super) fn held_in_place(&self, slot: usize) -> bool {
        self.lists
            .get(slot / PART)
            .is_some_and(|list| list.held[slot % PART])
    }

    /// Builds the index again from the contact rounds' centres, renumbers `slot` into its
    /// new order, and starts the rounds afresh from it.
    fn rebuild(&mut self, world: IndexWorld<F>, parallel: bool) {
        self.index.rebuild_moved(&self.x, &self.y, world, parallel);
        for s in &mut self.slot {
            *s = self.index.slot_of(*s as usize) as u32;
        }
        self.start_rounds();
    }

    /// Readies the rounds for the index as built: both buffers of centres where the index
    /// holds them, no body moved or woken, every part where it was indexed.
    fn start_rounds(&mut self) {
        let (x, y) = self.index.centres();
        self.x.clear();
        self.x.extend_from_slice(x);
        self.y.clear();
        self.y.extend_from_slice(y);
        self.xn.clone_from(&self.x);
        self.yn.clone_from(&self.y);
        for list in &mut self.lists {
            list.moves.clear();
            list.far = F::ZERO;
            list.held.clear();
            list.held.resize(PART, false);
        }
        let words = self.x.len().div_ceil(64);
        for wake in &mut self.wake {
            wake.clear();
            wake.resize_with(words, AtomicU64::default);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bodies::Bodies;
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

    /// A body the rounds mark as held in place is one that holding again leaves where it is,
    /// bit for bit, so the final hold may skip it: in a walled 3 × 3 box with a disc and a
    /// turned bar, bodies crowded against the walls, onto the obstacles and into each other,
    /// over 1 to 5 rounds, with and without lists. Bodies pressed against a wall or an
    /// obstacle by a push are not marked.
    #[test]
    fn bodies_held_in_place_stay_where_a_hold_leaves_them() {
        let bounds = WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(3.0),
            boundary: Boundary::Walls,
        };
        let settings = BodySettings {
            contacts: Some(ContactSettings { iterations: 5 }),
            obstacles: vec![
                crate::ObstacleShape::Circle {
                    center: DVec2::new(1.0, 1.0),
                    radius: 0.4,
                },
                crate::ObstacleShape::Rect {
                    center: DVec2::new(2.0, 2.0),
                    half_size: DVec2::new(0.6, 0.05),
                    angle: 0.7,
                },
            ],
            occlusion: false,
        };
        let kinds = VehicleKinds(vec![VehicleParams::seed_body("2a")]);
        let model = BodyModel::<f64>::new(&settings, &kinds, &bounds);
        let r = model.radius[0];
        let mut next = crate::testing::uniform(0x4e1d_u64);
        let mut base = Bodies::default();
        let n = 400u32;
        for i in 0..n {
            // Most anywhere in the box (many inside the obstacles), some packed along the
            // left wall and past it.
            let (x, y) = if i % 5 == 0 {
                (0.15 * next() - 0.05, 3.0 * next())
            } else {
                (3.0 * next(), 3.0 * next())
            };
            base.x.push(x);
            base.y.push(y);
            base.radius.push(r);
            base.id.push((i * 7919) % n);
        }
        for iterations in 1..=5 {
            for listed in [true, false] {
                let mut run = scratch_of(&base);
                contact_rounds(
                    &model,
                    iterations,
                    listed,
                    &mut run,
                    false,
                    SimdPath::detect(),
                );
                let (mut marked, mut pressed) = (0, 0);
                for s in 0..n as usize {
                    let p = [run.x[s], run.y[s]];
                    let (q, touched) = model.hold(p, r);
                    if run.held_in_place(s) {
                        marked += 1;
                        assert!(
                            q[0].same_bits(p[0]) && q[1].same_bits(p[1]),
                            "{iterations} {listed}: body {s} at {p:?} held to {q:?}"
                        );
                    } else if touched {
                        pressed += 1;
                    }
                }
                assert!(marked > n as usize / 10, "{iterations} {listed}: {marked}");
                assert!(pressed > 0, "{iterations} {listed}: none pressed");
            }
        }
    }

    /// A fresh scratch holding a copy of `bodies`.
    fn scratch_of(bodies: &Bodies<f64>) -> BodyScratch<f64> {
        let mut s = BodyScratch::default();
        s.bodies.x.clone_from(&bodies.x);
        s.bodies.y.clone_from(&bodies.y);
        s.bodies.radius.clone_from(&bodies.radius);
        s.bodies.id.clone_from(&bodies.id);
        s
    }

    /// Runs the rounds with and without lists; checks that they give the same bits, and
    /// returns the scratch of the run with lists.
    fn same_with_and_without_lists(band: bool) -> BodyScratch<f64> {
        let (model, mut listed) = crowd(band);
        let (_, mut queried) = crowd(band);
        let a = contact_rounds(&model, 6, true, &mut listed, false, SimdPath::detect());
        let b = contact_rounds(&model, 6, false, &mut queried, false, SimdPath::baseline());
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
        // Queries vectorised at every width the CPU runs give the same bits too.
        for simd in SimdPath::supported() {
            let (_, mut wide) = crowd(band);
            let c = contact_rounds(&model, 6, false, &mut wide, false, simd);
            for g in 0..n {
                let (s, t) = (queried.slot[g] as usize, wide.slot[g] as usize);
                assert_eq!(queried.x[s].to_bits(), wide.x[t].to_bits(), "{simd:?}, {g}");
                assert_eq!(queried.y[s].to_bits(), wide.y[t].to_bits(), "{simd:?}, {g}");
            }
            assert_eq!((c.pairs, c.touching), (b.pairs, b.touching));
        }
        listed
    }

    /// The AVX2 kernel gives the portable kernel's sums, lane by lane and bit for bit, for
    /// every body of a crowd of mixed radii in a box and on a torus longer than it is high
    /// (where many queries need minimum images), at the contact reach and farther (for every
    /// 37th body, as far as more rows than one call takes), the last chunk of the columns
    /// included; it leaves to the portable kernel exactly the bodies with a candidate
    /// centred on their own centre or at a NaN distance.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_kernel_gives_the_portable_kernels_bits() {
        let Some(kernel) = SimdPath::supported().into_iter().find_map(Avx2::on) else {
            // A CPU without AVX2 has nothing to compare.
            return;
        };
        let mut next = crate::testing::uniform(0xa5a5_u64);
        let n = 4_000 + 5;
        let mut b = Bodies::<f32>::default();
        for i in 0..n as u32 {
            let (x, y) = if i % 100 == 1 {
                // On top of the body before it.
                (b.x[i as usize - 1], b.y[i as usize - 1])
            } else if i == 2 {
                // An overflowed centre: at a NaN distance from every body.
                (f32::NAN, 1.0)
            } else {
                (3.0 * next() as f32, 2.5 * next() as f32)
            };
            b.x.push(x);
            b.y.push(y);
            b.radius.push(0.03 + 0.04 * next() as f32);
            b.id.push((i * 7919) % n as u32);
        }
        for torus in [false, true] {
            let world = IndexWorld {
                min: [0.0, 0.0],
                size: [3.0, 2.5],
                torus,
                cell: 0.0,
            };
            let mut index = NeighbourIndex::<f32>::default();
            index.build(&b, world, false);
            let (x, y) = index.centres();
            let (radii, ids) = index.radii_ids();
            let (mut fast, mut imaged, mut left, mut many) = (0, 0, 0, 0);
            // The widest reach spans more rows than the kernel takes in one call.
            for extra in [0.0, 0.05, 1.2] {
                for i in (0..n).step_by(if extra > 1.0 { 37 } else { 1 }) {
                    let p = index.position(i);
                    let reach = radii[i] + index.max_radius() + extra;
                    let image = index.image_for(p, reach);
                    let mut want = Push::<f32>::new();
                    let mut seen = 0;
                    let (mut on_top, mut runs) = (false, 0);
                    index.for_each_range(p, reach, |lo, hi| {
                        runs += 1;
                        want.add_run(image, x, y, radii, ids, i, p, lo..hi);
                        seen += (hi - lo) as u64 - u64::from((lo..hi).contains(&i));
                        on_top |= (lo..hi).any(|j| {
                            let d = [x[j] - p[0], y[j] - p[1]];
                            j != i && (d == [0.0, 0.0] || d[0].is_nan() || d[1].is_nan())
                        });
                    });
                    let got = query_avx2(kernel, &index, image, (x, y, radii), i, p, reach);
                    let Some((got, got_seen)) = got else {
                        left += 1;
                        assert!(on_top, "body {i} left to the portable kernel");
                        continue;
                    };
                    assert!(!on_top, "body {i} has a candidate on top of it");
                    fast += 1;
                    imaged += usize::from(image.is_some());
                    many += usize::from(runs > 16);
                    let bits = |v: [f32; SUM_LANES]| v.map(f32::to_bits);
                    assert_eq!(bits(got.sx), bits(want.sx), "{torus} {extra} body {i}");
                    assert_eq!(bits(got.sy), bits(want.sy), "{torus} {extra} body {i}");
                    assert_eq!(got.near, want.near, "{torus} {extra} body {i}");
                    assert_eq!(got.later, want.later, "{torus} {extra} body {i}");
                    assert_eq!(got_seen, seen);
                }
            }
            // Every body but those with a body on top, and those near the NaN centre.
            assert!(left > 2 * 2 * (n / 100), "{left}");
            assert_eq!(fast + left, 2 * n + n.div_ceil(37));
            assert!(many > 0, "{many}");
            assert_eq!(imaged > 0, torus, "{imaged}");
        }
    }

    /// Two centres exactly on top of each other part along x, the lower id to −x, each by
    /// half the sum of the radii, with lists and with queries on every SIMD path.
    #[test]
    fn centres_on_top_of_each_other_part_along_x_by_id() {
        let ways = SimdPath::supported().into_iter().map(|simd| (false, simd));
        for (listed, simd) in std::iter::once((true, SimdPath::detect())).chain(ways) {
            let (model, mut scratch) = crowd(false);
            let r = model.radius[0];
            let b = &mut scratch.bodies;
            b.clear();
            for (x, y, id) in [(5.0, 5.0, 9), (5.0, 5.0, 4), (1.0, 1.0, 0)] {
                b.x.push(x);
                b.y.push(y);
                b.radius.push(r);
                b.id.push(id);
            }
            let totals = contact_rounds(&model, 6, listed, &mut scratch, false, simd);
            let at = |g: usize| {
                let s = scratch.slot[g] as usize;
                (scratch.x[s], scratch.y[s])
            };
            assert_eq!(at(1), (5.0 - r, 5.0), "{listed} {simd:?}");
            assert_eq!(at(0), (5.0 + r, 5.0), "{listed} {simd:?}");
            assert_eq!(at(2), (1.0, 1.0), "{listed} {simd:?}");
            assert_eq!(totals.pairs, 1);
        }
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

    /// Bodies at rest among bodies at rest are skipped, with lists and with queries, and
    /// the rounds give the bits of computing every body.
    #[test]
    fn skipping_bodies_at_rest_changes_no_bit() {
        let (model, mut base) = crowd(false);
        let d = 2.0 * model.radius[0];
        let b = &mut base.bodies;
        b.clear();
        let mut next = crate::testing::uniform(0x7e57_u64);
        let mut id = 0;
        let mut add = |b: &mut Bodies<f64>, x: f64, y: f64| {
            b.x.push(x);
            b.y.push(y);
            b.radius.push(model.radius[0]);
            b.id.push((id * 7919) % 20_000);
            id += 1;
        };
        // Below, clusters of two or three overlapping bodies, which part over a few rounds
        // and then rest; above, bodies apart.
        let (mut x, mut y) = (0.0, 0.0);
        while y < 10.0 - 3.0 * d {
            let cluster = if y < 5.0 {
                2 + usize::from(next() < 0.5)
            } else {
                1
            };
            for _ in 0..cluster {
                add(b, x + 0.6 * d * next(), y + 0.6 * d * next());
            }
            x += 3.0 * d;
            if x > 10.0 - 3.0 * d {
                (x, y) = (0.0, y + 3.0 * d);
            }
        }
        let n = base.bodies.x.len();
        for listed in [true, false] {
            let mut skipping = scratch_of(&base.bodies);
            let mut every = scratch_of(&base.bodies);
            every.skip_resting = false;
            let a = contact_rounds(&model, 8, listed, &mut skipping, false, SimdPath::detect());
            let c = contact_rounds(&model, 8, listed, &mut every, false, SimdPath::detect());
            let mut moved = 0;
            for g in 0..n {
                let (s, t) = (skipping.slot[g] as usize, every.slot[g] as usize);
                assert_eq!(
                    skipping.x[s].to_bits(),
                    every.x[t].to_bits(),
                    "{listed} {g}"
                );
                assert_eq!(
                    skipping.y[s].to_bits(),
                    every.y[t].to_bits(),
                    "{listed} {g}"
                );
                moved += usize::from(skipping.x[s] != base.bodies.x[g]);
            }
            assert!(moved > n / 3 && moved < n, "{moved} of {n}");
            assert_eq!(a.pairs, c.pairs);
            // At least a third of the evaluations skipped.
            assert!(
                3 * a.examined < 2 * c.examined,
                "{} {}",
                a.examined,
                c.examined
            );
            assert_eq!(skipping.lists.iter().any(|l| l.used), listed);
        }
    }
}
