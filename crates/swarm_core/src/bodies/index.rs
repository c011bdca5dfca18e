//! The neighbour index: every vehicle body binned into a uniform grid of cells, rebuilt
//! from the poses in O(N), and the queries contacts and proximity sensors make of it.

use bevy_ecs::resource::Resource;

use super::rounds::PART;
use super::{fill, run_parts};
use crate::bounds::near_image;
use crate::lanes::Real;

/// Every vehicle body of one moment, sorted into a uniform grid of square-ish cells.
///
/// Bodies are ordered by cell (rows of cells from the lowest y, each from the lowest x) and,
/// within a cell, by [`crate::AgentId`], so the order, and every sum a query feeds, depends
/// on the poses and ids alone: not on storage order, threads or SIMD width.
///
/// On a torus the grid covers the world and wraps, and offsets are minimum images; on a
/// bounded or open world it covers the bodies' bounding box. A cell is at least as wide as
/// the widest body, and the grid holds at most about four cells per body (cells grow for a
/// sparse open world), so building costs O(N) and a query near a point looks at the bodies
/// of the cells it overlaps.
#[derive(Resource, Debug)]
pub struct NeighbourIndex<F: Real> {
    origin: [F; 2],
    cell: [F; 2],
    inverse: [f64; 2],
    dims: [usize; 2],
    /// `(size, half size)` of the world on a torus.
    torus: Option<([F; 2], [F; 2])>,
    /// On a torus, whether every indexed centre lies within half a cell of the period, so
    /// that the bodies in cells clear of the grid's edge cells were indexed in those cells'
    /// own period: see [`NeighbourIndex::image_for`].
    inside: bool,
    /// Where each cell's bodies start in the sorted arrays; one more entry than cells.
    start: Vec<u32>,
    x: Vec<F>,
    y: Vec<F>,
    radius: Vec<F>,
    id: Vec<u32>,
    /// The sorted place of each body given to [`NeighbourIndex::build`], by its place there.
    slot_of: Vec<u32>,
    max_radius: F,
    keys: Vec<u32>,
    /// While sorting, the place given to the build of each sorted body, by sorted place; a
    /// reused buffer once `slot_of` and `hint` are set from it.
    order: Vec<u32>,
    /// `order` of the last [`NeighbourIndex::build`], and the bodies given to this one
    /// gathered in it: bodies keep their cells from one build to the next, so sorting them
    /// from that order reads and writes memory nearly in sequence.
    hint: Vec<u32>,
    hinted: Bodies<F>,
}

impl<F: Real> Default for NeighbourIndex<F> {
    fn default() -> Self {
        NeighbourIndex {
            origin: [F::ZERO; 2],
            cell: [F::ONE; 2],
            inverse: [1.0; 2],
            dims: [1, 1],
            torus: None,
            inside: false,
            start: vec![0, 0],
            x: Vec::new(),
            y: Vec::new(),
            radius: Vec::new(),
            id: Vec::new(),
            slot_of: Vec::new(),
            max_radius: F::ZERO,
            keys: Vec::new(),
            order: Vec::new(),
            hint: Vec::new(),
            hinted: Bodies::default(),
        }
    }
}

/// The bodies to index, in any order: centre, radius and id of each.
#[derive(Debug)]
pub(crate) struct Bodies<F> {
    pub(crate) x: Vec<F>,
    pub(crate) y: Vec<F>,
    pub(crate) radius: Vec<F>,
    pub(crate) id: Vec<u32>,
}

impl<F> Default for Bodies<F> {
    fn default() -> Self {
        Bodies {
            x: Vec::new(),
            y: Vec::new(),
            radius: Vec::new(),
            id: Vec::new(),
        }
    }
}

impl<F> Bodies<F> {
    fn slices(&self) -> BodySlices<'_, F> {
        BodySlices {
            x: &self.x,
            y: &self.y,
            radius: &self.radius,
            id: &self.id,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.radius.clear();
        self.id.clear();
    }
}

/// Borrowed columns of bodies to index.
#[derive(Clone, Copy)]
struct BodySlices<'a, F> {
    x: &'a [F],
    y: &'a [F],
    radius: &'a [F],
    id: &'a [u32],
}

/// Fills `columns` (centres' x and y, radii) and `id` with the bodies of `from` in `order`,
/// in one pass over parts of [`PART`] places, in parallel when `parallel`.
fn permute<F: Real>(
    parallel: bool,
    from: BodySlices<'_, F>,
    order: &[u32],
    columns: [&mut Vec<F>; 3],
    id: &mut Vec<u32>,
) {
    let n = order.len();
    let [x, y, radius] = columns;
    // Every place is written below: resizing keeps what is there rather than clearing.
    for v in [&mut *x, &mut *y, &mut *radius] {
        v.resize(n, F::ZERO);
    }
    id.resize(n, 0);
    let copy = |first: usize, (x, y, radius, id): (&mut [F], &mut [F], &mut [F], &mut [u32])| {
        let order = &order[first..first + x.len()];
        for (k, &o) in order.iter().enumerate() {
            let o = o as usize;
            x[k] = from.x[o];
            y[k] = from.y[o];
            radius[k] = from.radius[o];
            id[k] = from.id[o];
        }
    };
    let parts = x
        .chunks_mut(PART)
        .zip(y.chunks_mut(PART))
        .zip(radius.chunks_mut(PART))
        .zip(id.chunks_mut(PART))
        .map(|(((x, y), r), i)| (x, y, r, i));
    run_parts(parallel && n > PART, parts, |c, part| copy(c * PART, part));
}

/// Sorts each cell's run of `order` (the places of the cell's bodies, from `start[c]` to
/// `start[c + 1]`) by the bodies' `id`; parts of about [`PART`] bodies, whole cells each, on
/// the compute task pool when `parallel`. Ids are distinct, so the result is the one order.
fn sort_cells(parallel: bool, start: &[u32], order: &mut [u32], id: &[u32]) {
    let sort = |cells: &[u32], run: &mut [u32], keyed: &mut Vec<u64>| {
        let base = cells[0];
        for w in cells.windows(2) {
            let run = &mut run[(w[0] - base) as usize..(w[1] - base) as usize];
            if run.len() < 2
                || run
                    .windows(2)
                    .all(|p| id[p[0] as usize] < id[p[1] as usize])
            {
                continue;
            }
            // The id in the high half, so that the keys sort by id alone.
            keyed.clear();
            keyed.extend(
                run.iter()
                    .map(|&i| (u64::from(id[i as usize]) << 32) | u64::from(i)),
            );
            keyed.sort_unstable();
            for (o, &k) in run.iter_mut().zip(keyed.iter()) {
                *o = k as u32;
            }
        }
    };
    let n = order.len();
    let parallel = parallel && n > PART;
    // Parts split at the first cell starting at or past each multiple of PART bodies.
    let mut bounds = vec![0usize];
    if parallel {
        for p in (PART..n).step_by(PART) {
            let c = start.partition_point(|&s| (s as usize) < p);
            if c > bounds[bounds.len() - 1] && c + 1 < start.len() {
                bounds.push(c);
            }
        }
    }
    bounds.push(start.len() - 1);
    let mut rest = order;
    let mut parts = Vec::with_capacity(bounds.len() - 1);
    for w in bounds.windows(2) {
        let cells = &start[w[0]..=w[1]];
        let (run, tail) = rest.split_at_mut((cells[cells.len() - 1] - cells[0]) as usize);
        rest = tail;
        parts.push((cells, run));
    }
    run_parts(parallel, parts.into_iter(), |_, (cells, run)| {
        sort(cells, run, &mut Vec::new())
    });
}

/// `c.rem_euclid(d)` for `d > 0`, without the division where `c` is within a period of
/// `[0, d)`, as cell coordinates nearly always are.
#[inline(always)]
fn wrap_cell(c: i64, d: i64) -> usize {
    let w = if c < 0 {
        c + d
    } else if c >= d {
        c - d
    } else {
        c
    };
    if 0 <= w && w < d {
        w as usize
    } else {
        c.rem_euclid(d) as usize
    }
}

/// The world as the index sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct IndexWorld<F> {
    /// The world's lower corner and size, and whether it wraps.
    pub(crate) min: [F; 2],
    pub(crate) size: [F; 2],
    pub(crate) torus: bool,
    /// The narrowest cell wanted, besides the widest body: queries reaching `cell / 2` look
    /// at 2 × 2 cells.
    pub(crate) cell: f64,
}

impl<F: Real> NeighbourIndex<F> {
    /// The number of bodies indexed.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether no body is indexed.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The cells' width and height.
    pub fn cell_size(&self) -> [F; 2] {
        self.cell
    }

    /// The number of cells along x and y.
    pub fn dims(&self) -> [usize; 2] {
        self.dims
    }

    /// The centre of the body in sorted place `slot`.
    pub fn position(&self, slot: usize) -> [F; 2] {
        [self.x[slot], self.y[slot]]
    }

    /// The radius of the body in sorted place `slot`.
    pub fn radius(&self, slot: usize) -> F {
        self.radius[slot]
    }

    /// The id of the body in sorted place `slot`.
    pub fn id(&self, slot: usize) -> u32 {
        self.id[slot]
    }

    /// The largest radius indexed.
    pub fn max_radius(&self) -> F {
        self.max_radius
    }

    /// The sorted place of the `i`-th body given to the build.
    pub(crate) fn slot_of(&self, i: usize) -> usize {
        self.slot_of[i] as usize
    }

    /// Rebuilds the index from `bodies` (the list is kept, sorted, in the index).
    /// Parts of the work run on the compute task pool when `parallel`; the index is the same
    /// either way.
    pub(crate) fn build(&mut self, bodies: &Bodies<F>, world: IndexWorld<F>, parallel: bool) {
        let b = bodies;
        let n = b.x.len();
        let mut hint = std::mem::take(&mut self.hint);
        if hint.len() != n {
            // The first build, or other bodies: any order sorts to the same index.
            hint.clear();
            hint.extend(0..n as u32);
        }
        // The bodies in the last build's order: the one pass that reads them at random.
        let mut g = std::mem::take(&mut self.hinted);
        let Bodies { x, y, radius, id } = &mut g;
        permute(parallel, b.slices(), &hint, [x, y, radius], id);
        self.build_from(g.slices(), world, parallel);
        self.hinted = g;
        // From places in the hinted order back to places in the order given.
        for o in &mut self.order {
            *o = hint[*o as usize];
        }
        self.set_slots();
        // This build's order is the next one's hint; the old hint's buffer becomes `order`'s.
        std::mem::swap(&mut self.order, &mut hint);
        self.hint = hint;
    }

    /// Rebuilds the index from the same bodies at new centres `x` and `y`, given in the
    /// index's sorted order; the `i`-th of them is then at [`NeighbourIndex::slot_of`]`(i)`.
    pub(crate) fn rebuild_moved(&mut self, x: &[F], y: &[F], world: IndexWorld<F>, parallel: bool) {
        let radius = std::mem::take(&mut self.radius);
        let id = std::mem::take(&mut self.id);
        self.build_from(
            BodySlices {
                x,
                y,
                radius: &radius,
                id: &id,
            },
            world,
            parallel,
        );
        self.set_slots();
    }

    /// Fills `slot_of` from `order`.
    fn set_slots(&mut self) {
        // Every place is written below, `order` being a permutation.
        self.slot_of.resize(self.order.len(), 0);
        for (slot, &i) in self.order.iter().enumerate() {
            self.slot_of[i as usize] = slot as u32;
        }
    }

    /// Sorts `bodies` into the index, leaving in `order` the place in `bodies` of each
    /// sorted body.
    fn build_from(&mut self, bodies: BodySlices<'_, F>, world: IndexWorld<F>, parallel: bool) {
        let n = bodies.x.len();
        let max_radius = bodies
            .radius
            .iter()
            .fold(F::ZERO, |m, &r| if r > m { r } else { m });
        self.max_radius = max_radius;
        // Cells at least a body wide, and at most about four per body.
        let mut cell = (max_radius + max_radius).to_f64().max(world.cell).max(1e-9);
        let (origin, extent) = if world.torus || n == 0 {
            (world.min, world.size)
        } else {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for i in 0..n {
                let p = [bodies.x[i].to_f64(), bodies.y[i].to_f64()];
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let lo = lo.map(F::from_f64);
            (lo, [F::from_f64(hi[0]) - lo[0], F::from_f64(hi[1]) - lo[1]])
        };
        let extent64 = extent.map(|e| e.to_f64().max(0.0));
        let budget = (4 * n + 64) as f64;
        let area = extent64[0].max(cell) * extent64[1].max(cell);
        if area / (cell * cell) > budget {
            cell = (area / budget).sqrt();
        }
        let mut dims = [1usize; 2];
        let mut cells = [F::from_f64(cell); 2];
        for k in 0..2 {
            if world.torus {
                // Whole cells that tile the period exactly.
                dims[k] = ((extent64[k] / cell).floor() as usize).max(1);
                cells[k] = F::from_f64(extent64[k] / dims[k] as f64);
            } else {
                dims[k] = (extent64[k] / cell).floor() as usize + 1;
            }
        }
        self.origin = origin;
        self.cell = cells;
        self.inverse = cells.map(|c| 1.0 / c.to_f64());
        self.dims = dims;
        self.torus = world.torus.then(|| {
            let half = F::from_f64(0.5);
            (world.size, [half * world.size[0], half * world.size[1]])
        });
        self.inside = world.torus && {
            let margin = cells.map(|c| F::from_f64(0.5) * c);
            let lo = [origin[0] - margin[0], origin[1] - margin[1]];
            let hi = [
                origin[0] + extent[0] + margin[0],
                origin[1] + extent[1] + margin[1],
            ];
            let mut parts = vec![false; n.div_ceil(PART)];
            fill(parallel, &mut parts, 1, |c, within| {
                let range = c * PART..((c + 1) * PART).min(n);
                let (x, y) = (&bodies.x[range.clone()], &bodies.y[range]);
                // NaN is outside.
                *within = x.iter().zip(y).fold(true, |all, (&x, &y)| {
                    all & (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
                });
            });
            parts.iter().all(|&within| within)
        };
        // Counting sort by cell, in the order given.
        let n_cells = dims[0] * dims[1];
        self.start.clear();
        self.start.resize(n_cells + 1, 0);
        let mut keys = std::mem::take(&mut self.keys);
        // Every key is written below.
        keys.resize(n, 0);
        fill(parallel, &mut keys, PART, |i, key| {
            *key = self.cell_of(bodies.x[i], bodies.y[i]) as u32;
        });
        for &key in &keys {
            self.start[key as usize + 1] += 1;
        }
        self.keys = keys;
        for c in 0..n_cells {
            self.start[c + 1] += self.start[c];
        }
        let mut order = std::mem::take(&mut self.order);
        // Every place is written below, once each.
        order.resize(n, 0);
        {
            let mut cursor: Vec<u32> = self.start[..n_cells].to_vec();
            for i in 0..n {
                let key = self.keys[i] as usize;
                order[cursor[key] as usize] = i as u32;
                cursor[key] += 1;
            }
        }
        // Within a cell, by id.
        sort_cells(parallel, &self.start, &mut order, bodies.id);
        // The columns in sorted order.
        permute(
            parallel,
            bodies,
            &order,
            [&mut self.x, &mut self.y, &mut self.radius],
            &mut self.id,
        );
        self.order = order;
    }

    /// The cell coordinate of `v` along axis `k`, unclamped.
    #[inline(always)]
    fn coordinate(&self, v: F, k: usize) -> i64 {
        // Far outside any grid (or NaN): clamp before the cast.
        let c = ((v - self.origin[k]).to_f64() * self.inverse[k]).clamp(-1e15, 1e15);
        // The floor, without a call: truncate, then step down for negative fractions.
        let t = c as i64;
        if (t as f64) > c { t - 1 } else { t }
    }

    /// The cells along axis `k` that `[lo, hi]` overlaps, in order: the first (wrapped on a
    /// torus) and how many, the others following it and wrapping past the last cell.
    #[inline(always)]
    fn axis_span(&self, lo: F, hi: F, k: usize) -> (usize, usize) {
        let d = self.dims[k] as i64;
        let (mut a, mut b) = (self.coordinate(lo, k), self.coordinate(hi, k));
        if self.torus.is_some() {
            if b - a + 1 >= d {
                (a, b) = (0, d - 1);
            }
        } else {
            (a, b) = (a.max(0), b.min(d - 1));
        }
        if b < a {
            return (0, 0);
        }
        (wrap_cell(a, d), (b - a + 1) as usize)
    }

    /// The cell holding a centre: wrapped on a torus, as queries wrap, so that a centre
    /// outside the period (moved there by contact rounds) is still found near itself;
    /// clamped to the grid otherwise, as queries clamp.
    #[inline(always)]
    fn cell_of(&self, x: F, y: F) -> usize {
        self.cell_along(y, 1) * self.dims[0] + self.cell_along(x, 0)
    }

    /// The cell's coordinate along axis `k` of a centre at `v` there, as [`Self::cell_of`]
    /// takes it.
    #[inline(always)]
    fn cell_along(&self, v: F, k: usize) -> usize {
        let (c, d) = (self.coordinate(v, k), self.dims[k] as i64);
        if self.torus.is_some() {
            wrap_cell(c, d)
        } else {
            c.clamp(0, d - 1) as usize
        }
    }

    /// Calls `f(slot, dx, dy)` for every body in the cells within `reach` of `p`, where
    /// `(dx, dy)` is the offset from `p` to the body's centre (the minimum image on a torus),
    /// in the index's order. Bodies farther than `reach` may be among them; none nearer is
    /// left out.
    #[inline]
    pub fn for_each_near(&self, p: [F; 2], reach: F, mut f: impl FnMut(usize, F, F)) {
        self.for_each_near_in(&self.x, &self.y, p, reach, &mut f);
    }

    /// [`NeighbourIndex::for_each_near`] with the bodies' centres read from `x` and `y` (in
    /// sorted order) instead of where they were indexed.
    #[inline]
    pub(crate) fn for_each_near_in(
        &self,
        x: &[F],
        y: &[F],
        p: [F; 2],
        reach: F,
        f: &mut impl FnMut(usize, F, F),
    ) {
        self.for_each_range(
            p,
            reach,
            #[inline(always)]
            |lo, hi| {
                for j in lo..hi {
                    let (dx, dy) = self.offset_in(x, y, j, p);
                    f(j, dx, dy);
                }
            },
        );
    }

    /// Calls `f(lo, hi)` for runs of sorted places `lo..hi` that together hold every body in
    /// the cells within `reach` of `p`, in the index's order: neighbouring cells of a row are
    /// contiguous in the sorted arrays, so a query of 3 × 3 cells is 3 runs.
    #[inline(always)]
    pub(crate) fn for_each_range(&self, p: [F; 2], reach: F, mut f: impl FnMut(usize, usize)) {
        let (x0, nx) = self.axis_span(p[0] - reach, p[0] + reach, 0);
        let (y0, ny) = self.axis_span(p[1] - reach, p[1] + reach, 1);
        if nx == 0 {
            return;
        }
        let (dx, dy) = (self.dims[0], self.dims[1]);
        let start = &self.start;
        // Each row's cells are one run, or two where they wrap past the last column.
        let (first, wrapped) = ((x0 + nx).min(dx) - x0, (x0 + nx).saturating_sub(dx));
        for r in 0..ny {
            let cy = if y0 + r >= dy { y0 + r - dy } else { y0 + r };
            let row = cy * dx;
            f(start[row + x0] as usize, start[row + x0 + first] as usize);
            if wrapped > 0 {
                f(start[row] as usize, start[row + wrapped] as usize);
            }
        }
    }

    /// The offset from `p` to `(x[j], y[j])`, at its nearest image on a torus.
    #[inline(always)]
    pub(crate) fn offset_in(&self, x: &[F], y: &[F], j: usize, p: [F; 2]) -> (F, F) {
        image_offset(x[j] - p[0], y[j] - p[1], self.torus)
    }

    /// What a query from `p` within `reach` needs for the minimum images of its offsets:
    /// the world's size and half size, or `None` where every offset is its own minimum
    /// image, so that [`image_offset`] with it gives [`NeighbourIndex::offset_in`]'s bits.
    ///
    /// `None` off a torus, and on one where the query's cells lie clear of the grid's edge
    /// rows and columns, once every centre was indexed within half a cell of the period. A
    /// body in such a cell was then indexed in it (a centre that wrapped into a cell lies in
    /// an edge cell), less than half a period less half a cell from `p` along each axis: it
    /// is within a cell of `p ± reach`, and the query's cells span at most the period less
    /// two cells. So while bodies stay within a quarter of a cell of where they were indexed
    /// (as the contact rounds keep them between rebuilds), every offset is less than half a
    /// period, where the minimum image adds or subtracts nothing.
    #[inline(always)]
    pub(crate) fn image_for(&self, p: [F; 2], reach: F) -> Option<([F; 2], [F; 2])> {
        let torus = self.torus?;
        if !self.inside {
            return Some(torus);
        }
        let clear = |k: usize| {
            let (a, b) = (
                self.coordinate(p[k] - reach, k),
                self.coordinate(p[k] + reach, k),
            );
            a >= 1 && b <= self.dims[k] as i64 - 2
        };
        if clear(0) && clear(1) {
            None
        } else {
            Some(torus)
        }
    }

    /// Appends to `out`, in query order, the sorted place of every body whose centre is
    /// within `reach` of `p` and whose id is not `own`, and perhaps a few more just beyond
    /// (the test leaves room for rounding).
    #[inline(always)]
    pub(crate) fn collect_near(&self, p: [F; 2], reach: F, own: u32, out: &mut Vec<u32>) {
        let within = reach * F::from_f64(1.0 + 1e-4) + F::from_f64(1e-12);
        let within2 = within * within;
        let image = self.image_for(p, within);
        self.for_each_range(
            p,
            within,
            #[inline(always)]
            |lo, hi| {
                for (k, &id) in self.id[lo..hi].iter().enumerate() {
                    let j = lo + k;
                    let (dx, dy) = image_offset(self.x[j] - p[0], self.y[j] - p[1], image);
                    if dx * dx + dy * dy <= within2 && id != own {
                        out.push(j as u32);
                    }
                }
            },
        );
    }

    /// The offset from `p` to the centre of the body in sorted place `j`, at its nearest image
    /// on a torus: what [`NeighbourIndex::for_each_near`] passes for it, bit for bit.
    #[inline]
    pub(crate) fn offset(&self, j: usize, p: [F; 2]) -> (F, F) {
        self.offset_in(&self.x, &self.y, j, p)
    }

    /// The sorted centres, x and y.
    pub(crate) fn centres(&self) -> (&[F], &[F]) {
        (&self.x, &self.y)
    }

    /// The sorted radii and ids.
    pub(crate) fn radii_ids(&self) -> (&[F], &[u32]) {
        (&self.radius, &self.id)
    }
}

/// The offset `(dx, dy)` at its nearest image on a torus of `(size, half size)` `image`.
#[inline(always)]
pub(crate) fn image_offset<F: Real>(dx: F, dy: F, image: Option<([F; 2], [F; 2])>) -> (F, F) {
    match image {
        Some((size, half)) => (
            near_image(dx, size[0], half[0]),
            near_image(dy, size[1], half[1]),
        ),
        None => (dx, dy),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bodies(points: &[(f64, f64)]) -> Bodies<f64> {
        Bodies {
            x: points.iter().map(|p| p.0).collect(),
            y: points.iter().map(|p| p.1).collect(),
            radius: vec![0.05; points.len()],
            id: (0..points.len() as u32).rev().collect(),
        }
    }

    /// The bodies of `b` in places `order`.
    fn reordered(b: &Bodies<f64>, order: impl IntoIterator<Item = usize>) -> Bodies<f64> {
        let mut out = Bodies::default();
        for i in order {
            out.x.push(b.x[i]);
            out.y.push(b.y[i]);
            out.radius.push(b.radius[i]);
            out.id.push(b.id[i]);
        }
        out
    }

    /// Where [`NeighbourIndex::image_for`] says a query needs no minimum image, every body
    /// of its runs, moved up to a quarter of a cell from where it was indexed, is its own
    /// minimum image, bit for bit; near the edges, and once a centre was indexed far outside
    /// the period, it asks for images.
    #[test]
    fn queries_clear_of_the_edges_need_no_minimum_image() {
        let mut next = crate::testing::uniform(0x0bad_cafe_f00d_1234u64);
        // Some centres a little outside the period, as contact rounds leave them.
        let mut points: Vec<(f64, f64)> = (0..2000)
            .map(|_| (next() * 2.1 - 0.05, next() * 2.1 - 0.05))
            .collect();
        let world = IndexWorld {
            min: [0.0, 0.0],
            size: [2.0, 2.0],
            torus: true,
            cell: 0.0,
        };
        let mut index = NeighbourIndex::<f64>::default();
        index.build(&bodies(&points), world, false);
        let quarter = 0.25 * index.cell_size()[0];
        let (x, y) = index.centres();
        let moved: Vec<(f64, f64)> = x
            .iter()
            .zip(y)
            .map(|(&x, &y)| {
                let (a, b) = (next() * 2.0 - 1.0, next() * 2.0 - 1.0);
                (x + quarter * a, y + quarter * b)
            })
            .collect();
        let (size, half) = ([2.0, 2.0], [1.0, 1.0]);
        let (mut plain, mut imaged) = (0, 0);
        for i in 0..points.len() {
            let p = [moved[i].0, moved[i].1];
            let reach = [0.05, 0.15, 0.4, 0.75][i % 4];
            match index.image_for(p, reach) {
                Some(image) => {
                    assert_eq!(image, (size, half));
                    imaged += 1;
                }
                None => {
                    plain += 1;
                    index.for_each_range(p, reach, |lo, hi| {
                        for &(qx, qy) in &moved[lo..hi] {
                            for (d, k) in [(qx - p[0], 0), (qy - p[1], 1)] {
                                let image = near_image(d, size[k], half[k]);
                                assert_eq!(image.to_bits(), d.to_bits(), "{p:?} {d}");
                            }
                        }
                    });
                }
            }
        }
        assert!(
            plain > 600 && imaged > 100,
            "{plain} plain, {imaged} imaged"
        );
        // One centre indexed a period away: any cell may hold a wrapped centre.
        points[7] = (3.5, 1.0);
        index.build(&bodies(&points), world, false);
        assert!((0..100).all(|i| index.image_for(index.position(i), 0.05).is_some()));
    }

    /// Every pair within `reach` is found, on a torus and in the open, whatever the order,
    /// for queries of a few cells, of many (wrapping past the last column on a torus), and
    /// of more than the whole torus.
    #[test]
    fn queries_find_every_body_in_reach() {
        let mut next = crate::testing::uniform(0x1234_5678_9abc_def0u64);
        let points: Vec<(f64, f64)> = (0..600).map(|_| (next() * 2.0, next() * 2.0)).collect();
        let b = bodies(&points);
        for torus in [false, true] {
            let mut index = NeighbourIndex::<f64>::default();
            let world = IndexWorld {
                min: [0.0, 0.0],
                size: [2.0, 2.0],
                torus,
                cell: 0.0,
            };
            index.build(&b, world, false);
            assert_eq!(index.len(), points.len());
            for (i, &(px, py)) in points.iter().enumerate() {
                let reach = [0.13, 0.75, 1.5][i % 3];
                let mut found = Vec::new();
                index.for_each_near([px, py], reach, |j, dx, dy| {
                    if dx * dx + dy * dy <= reach * reach {
                        found.push(index.id(j));
                    }
                });
                let mut want: Vec<u32> = Vec::new();
                for (j, &(qx, qy)) in points.iter().enumerate() {
                    let (mut dx, mut dy) = (qx - px, qy - py);
                    if torus {
                        dx -= 2.0 * (dx / 2.0).round();
                        dy -= 2.0 * (dy / 2.0).round();
                    }
                    if dx * dx + dy * dy <= reach * reach {
                        want.push(b.id[j]);
                    }
                }
                found.sort_unstable();
                want.sort_unstable();
                assert_eq!(found, want, "body {i}, torus {torus}");
                assert_eq!(index.id(index.slot_of(i)), b.id[i]);
            }
        }
    }

    /// The sorted order depends on the poses and ids, not on the order given.
    #[test]
    fn the_order_is_the_same_for_any_input_order() {
        let points = [
            (0.1, 0.1),
            (0.11, 0.1),
            (1.5, 1.5),
            (0.12, 0.09),
            (1.52, 1.49),
        ];
        let world = IndexWorld {
            min: [0.0, 0.0],
            size: [2.0, 2.0],
            torus: false,
            cell: 0.0,
        };
        let a = bodies(&points);
        let reversed = reordered(&a, (0..points.len()).rev());
        let (mut one, mut two) = (NeighbourIndex::default(), NeighbourIndex::default());
        one.build(&a, world, false);
        two.build(&reversed, world, false);
        assert_eq!(one.id, two.id);
        assert_eq!(one.x, two.x);
    }

    /// Crowded cells, sorted in parallel parts, come out as a serial build sorts them: each
    /// cell's bodies in increasing id, every body in the cell of its centre, for bodies
    /// given in falling id order (every run sorted afresh) and in a shuffled one.
    #[test]
    fn cells_sorted_in_parallel_parts_are_sorted_by_id() {
        bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
        let mut next = crate::testing::uniform(0x5017_ce11_u64);
        let n = 5 * PART + 123;
        let points: Vec<(f64, f64)> = (0..n).map(|_| (next(), next())).collect();
        let world = IndexWorld {
            min: [0.0, 0.0],
            size: [1.0, 1.0],
            torus: true,
            cell: 0.0,
        };
        let falling = bodies(&points);
        let shuffled = reordered(&falling, (0..n).map(|k| (k * 7919) % n));
        for b in [&falling, &shuffled] {
            let (mut serial, mut parallel) = (NeighbourIndex::default(), NeighbourIndex::default());
            serial.build(b, world, false);
            parallel.build(b, world, true);
            assert_eq!(parallel.id, serial.id);
            assert_eq!(parallel.x, serial.x);
            assert_eq!(parallel.slot_of, serial.slot_of);
            let cells = parallel.dims[0] * parallel.dims[1];
            assert!(cells < n / 100, "cells hold many bodies each: {cells}");
            for c in 0..cells {
                let run = parallel.start[c] as usize..parallel.start[c + 1] as usize;
                for j in run.clone() {
                    assert_eq!(parallel.cell_of(parallel.x[j], parallel.y[j]), c);
                }
                let ids = &parallel.id[run];
                assert!(ids.windows(2).all(|w| w[0] < w[1]), "cell {c}: {ids:?}");
            }
        }
    }

    /// An index built again, sorting from the order of its last build, is the index built
    /// afresh: after bodies moved and were given in another order, and after their number
    /// changed.
    #[test]
    fn a_build_from_the_last_order_is_a_fresh_build() {
        let mut next = crate::testing::uniform(0x0dd_ba11_u64);
        let points: Vec<(f64, f64)> = (0..3000).map(|_| (next() * 3.0, next() * 3.0)).collect();
        let world = IndexWorld {
            min: [0.0, 0.0],
            size: [3.0, 3.0],
            torus: true,
            cell: 0.0,
        };
        let mut kept = NeighbourIndex::default();
        kept.build(&bodies(&points), world, false);
        // Moved a little, and given in a shuffled order.
        let first = bodies(&points);
        let mut moved = Bodies::default();
        for k in 0..points.len() {
            let i = (k * 1777) % points.len();
            moved
                .x
                .push((first.x[i] + 0.03 * (next() - 0.5)).rem_euclid(3.0));
            moved
                .y
                .push((first.y[i] + 0.03 * (next() - 0.5)).rem_euclid(3.0));
            moved.radius.push(first.radius[i]);
            moved.id.push(first.id[i]);
        }
        let mut fewer = bodies(&points[..2000]);
        fewer.x.reverse();
        for b in [&moved, &moved, &fewer] {
            kept.build(b, world, true);
            let mut fresh = NeighbourIndex::default();
            fresh.build(b, world, true);
            assert_eq!(kept.id, fresh.id);
            assert_eq!(kept.x, fresh.x);
            assert_eq!(kept.y, fresh.y);
            assert_eq!(kept.start, fresh.start);
            assert_eq!(kept.slot_of, fresh.slot_of);
            for i in 0..b.x.len() {
                assert_eq!(kept.id(kept.slot_of(i)), b.id[i]);
            }
        }
    }
}
