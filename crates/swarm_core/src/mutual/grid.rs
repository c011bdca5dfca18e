//! The Gaussian grid: emitters splatted bilinearly onto a regular grid, blurred with the
//! kernel in two separable passes, and read back by bilinear interpolation.

use glam::DVec2;

use crate::bounds::{Boundary, WorldBounds};
use crate::lanes::{SimdPath, dispatch};
use crate::mutual::Emitter;

/// Groups larger than this are splatted in [`SPLAT_CHUNKS`] chunks.
const SPLAT_CHUNK_THRESHOLD: usize = 8192;

/// The number of chunks a large group is splatted in (fixed, so results do not depend on
/// the thread count).
const SPLAT_CHUNKS: usize = 8;

/// The most grid nodes along one axis.
const MAX_GRID_SIDE: usize = 4096;

/// Kernel taps stop where the kernel falls below this fraction of its peak.
const KERNEL_CUTOFF: f64 = 1e-7;

/// The shape of a grid, as [`GaussianGrid::new`] lays it out.
struct Layout {
    n: [usize; 2],
    h: [f64; 2],
    pad: [usize; 2],
    taps: [usize; 2],
    std2: f64,
    periodic: bool,
}

/// What a grid costs, from [`GaussianGrid::cost`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridCost {
    /// Nodes along x.
    pub nodes_x: usize,
    /// Nodes along y.
    pub nodes_y: usize,
    /// Bytes its arrays take at most (the values, a scratch copy and the splat chunks).
    pub bytes: u64,
    /// Kernel taps one blur takes: every node, along both axes.
    pub taps_per_blur: u64,
}

/// A regular grid holding the blurred field of splatted Gaussian emitters.
#[derive(Clone, Debug)]
pub struct GaussianGrid {
    nx: usize,
    ny: usize,
    /// The inverse of the node spacing.
    inv_h: DVec2,
    /// The position of node (0, 0).
    origin: DVec2,
    periodic: bool,
    kernel_x: Vec<f64>,
    kernel_y: Vec<f64>,
    values: Vec<f64>,
    scratch: Vec<f64>,
    /// One grid per splat chunk, kept between ticks.
    partial: Vec<f64>,
}

impl GaussianGrid {
    /// The layout of the grid [`GaussianGrid::new`] makes: nodes and spacing per axis, the
    /// padding a bounded world needs, and the kernel's taps.
    fn layout(bounds: &WorldBounds, sigma: f64, cell: Option<f64>) -> Layout {
        let std2 = 1.0 / (2.0 * sigma);
        let size = bounds.size();
        let cell = cell.unwrap_or(std2.sqrt() / 6.0);
        let periodic = bounds.boundary == Boundary::Torus;
        // The kernel's reach in world units, and the padding a bounded world needs.
        let reach = ((1.0 / KERNEL_CUTOFF).ln() / sigma).sqrt();
        let axis = |len: f64| -> (usize, f64, usize, usize) {
            let cells = ((len / cell).ceil() as usize).clamp(2, MAX_GRID_SIDE);
            let h = len / cells as f64;
            let pad = if periodic {
                0
            } else {
                ((reach / h).ceil() as usize + 1).min(MAX_GRID_SIDE)
            };
            let n = cells + 2 * pad;
            let taps = ((reach / h).ceil() as usize).min(if periodic { n / 2 } else { n });
            (n, h, pad, taps)
        };
        let (nx, hx, padx, taps_x) = axis(size.x);
        let (ny, hy, pady, taps_y) = axis(size.y);
        Layout {
            n: [nx, ny],
            h: [hx, hy],
            pad: [padx, pady],
            taps: [taps_x, taps_y],
            std2,
            periodic,
        }
    }

    /// What a grid for kernel `exp(-sigma d²)` over `bounds` with cell `cell` costs, without
    /// building it: its nodes, and the kernel taps one blur of it takes.
    pub fn cost(bounds: &WorldBounds, sigma: f64, cell: Option<f64>) -> GridCost {
        let l = Self::layout(bounds, sigma, cell);
        let nodes = (l.n[0] as u64) * (l.n[1] as u64);
        GridCost {
            nodes_x: l.n[0],
            nodes_y: l.n[1],
            bytes: nodes.saturating_mul(8 * (2 + SPLAT_CHUNKS as u64)),
            taps_per_blur: nodes.saturating_mul((2 * l.taps[0] + 1 + 2 * l.taps[1] + 1) as u64),
        }
    }

    /// A grid for kernel `exp(-sigma d²)` over `bounds`, with cell `cell` (default: a sixth
    /// of the kernel's standard deviation).
    pub fn new(bounds: &WorldBounds, sigma: f64, cell: Option<f64>) -> Self {
        let l = Self::layout(bounds, sigma, cell);
        let ([nx, ny], [hx, hy], [padx, pady]) = (l.n, l.h, l.pad);
        let std2 = l.std2;
        // Narrow the kernel by the variance the two tents add, and keep its peak.
        let kernel = |h: f64, taps: usize| -> Vec<f64> {
            let s2 = (std2 - h * h / 3.0).max(0.25 * std2);
            let peak = (std2 / s2).sqrt();
            (0..=taps)
                .map(|j| peak * (-(j as f64 * h).powi(2) / (2.0 * s2)).exp())
                .collect()
        };
        GaussianGrid {
            nx,
            ny,
            inv_h: DVec2::ONE / DVec2::new(hx, hy),
            origin: bounds.min - DVec2::new(padx as f64 * hx, pady as f64 * hy),
            periodic: l.periodic,
            kernel_x: kernel(hx, l.taps[0]),
            kernel_y: kernel(hy, l.taps[1]),
            values: vec![0.0; nx * ny],
            scratch: vec![0.0; nx * ny],
            partial: Vec::new(),
        }
    }

    /// Nodes along x and y.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The grid's shape, which the stencils need.
    fn geometry(&self) -> Geometry {
        Geometry {
            nx: self.nx,
            ny: self.ny,
            inv_h: self.inv_h,
            origin: self.origin,
            periodic: self.periodic,
        }
    }

    #[inline(always)]
    fn stencil(&self, p: DVec2) -> Option<[(usize, f64); 4]> {
        self.geometry().stencil(p)
    }

    /// Splats `emitters` in order and blurs, rows and then columns in parallel.
    ///
    /// The stencils are computed 64 emitters at a time across lanes, compiled for `path`.
    pub fn build(&mut self, emitters: &[Emitter], parallel: bool, path: SimdPath) {
        // Large groups are splatted in a fixed number of id-ordered chunks.
        let per_chunk = emitters.len().div_ceil(splat_chunks(emitters.len())).max(1);
        let parts: Vec<&[Emitter]> = emitters.chunks(per_chunk).collect();
        self.build_from(parts.len(), parallel, |c, splat| {
            dispatch!(path, || splat_emitters(splat, parts[c]))
        });
    }

    /// Splats `chunks` chunks, `fill(c, splat)` adding the emitters of chunk `c` in a fixed
    /// order, each into its own grid; sums the grids in chunk order; and blurs, rows and then
    /// columns. Chunks run in parallel when `parallel`, and the result does not depend on how
    /// many threads ran them.
    pub fn build_from(
        &mut self,
        chunks: usize,
        parallel: bool,
        fill: impl Fn(usize, &mut Splat) + Sync,
    ) {
        let geometry = self.geometry();
        let n = self.values.len();
        if chunks <= 1 {
            self.values.iter_mut().for_each(|v| *v = 0.0);
            if chunks == 1 {
                fill(
                    0,
                    &mut Splat {
                        geometry,
                        grid: &mut self.values,
                    },
                );
            }
        } else {
            self.partial.resize(n * chunks, 0.0);
            let fill = &fill;
            for_rows(&mut self.partial[..n * chunks], n, parallel, |c, grid| {
                grid.iter_mut().for_each(|v| *v = 0.0);
                fill(c, &mut Splat { geometry, grid });
            });
            // Row by row, each row summing the chunks in chunk order.
            let (partial, nx) = (&self.partial, self.nx);
            for_rows(&mut self.values, nx, parallel, |j, row| {
                row.iter_mut().for_each(|v| *v = 0.0);
                for c in 0..chunks {
                    let part = &partial[c * n + j * nx..c * n + (j + 1) * nx];
                    for (v, p) in row.iter_mut().zip(part) {
                        *v += p;
                    }
                }
            });
        }
        let (nx, ny, periodic) = (self.nx, self.ny, self.periodic);
        // Rows: values -> scratch, each row through a padded copy so the taps are a plain
        // dot product.
        let kx = &self.kernel_x;
        let src = &self.values;
        let row = |j: usize, out: &mut [f64]| {
            convolve(&src[j * nx..(j + 1) * nx], kx, periodic, out);
        };
        for_rows(&mut self.scratch, nx, parallel, row);
        // Columns: scratch -> values, one output row at a time as a weighted sum of whole
        // input rows, which keeps memory access sequential.
        let ky = &self.kernel_y;
        let src = &self.scratch;
        let taps = ky.len() as i64 - 1;
        let column = |j: usize, out: &mut [f64]| {
            let row_of = |k: i64| -> Option<&[f64]> {
                let r = j as i64 + k;
                let r = if periodic {
                    r.rem_euclid(ny as i64)
                } else if (0..ny as i64).contains(&r) {
                    r
                } else {
                    return None;
                };
                Some(&src[r as usize * nx..(r as usize + 1) * nx])
            };
            out.copy_from_slice(row_of(0).unwrap_or(&[]));
            out.iter_mut().for_each(|v| *v *= ky[0]);
            for k in 1..=taps {
                let w = ky[k as usize];
                match (row_of(-k), row_of(k)) {
                    (Some(a), Some(b)) => {
                        for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
                            *o += w * (x + y);
                        }
                    }
                    (Some(a), None) | (None, Some(a)) => {
                        for (o, x) in out.iter_mut().zip(a) {
                            *o += w * x;
                        }
                    }
                    (None, None) => {}
                }
            }
        };
        let mut values = std::mem::take(&mut self.values);
        for_rows(&mut values, nx, parallel, column);
        self.values = values;
    }

    /// The blurred field at `p`, interpolated bilinearly (0 off the grid).
    #[inline]
    pub fn sample(&self, p: DVec2) -> f64 {
        match self.stencil(p) {
            Some([(k0, w0), (k1, w1), (k2, w2), (k3, w3)]) => {
                let v = &self.values;
                w0 * v[k0] + w1 * v[k1] + w2 * v[k2] + w3 * v[k3]
            }
            None => 0.0,
        }
    }

    /// [`GaussianGrid::sample`] at the first `live` of `L` points, into `out`, with the same
    /// bits. The stencils are computed across the lanes in plain float arithmetic (a floor
    /// from the round-to-nearest of adding and taking off 1.5·2⁵²), so they vectorise; only
    /// the four loads of each point are scalar. Points whose stencil would leave the grid or
    /// wrap take the scalar path.
    #[inline(always)]
    pub fn sample_lanes<const L: usize>(
        &self,
        x: &[f64; L],
        y: &[f64; L],
        live: usize,
        out: &mut [f64; L],
    ) {
        let g = self.geometry();
        let lanes = g.stencil_lanes(x, y);
        let (v, row) = (&self.values, g.nx);
        for i in 0..live {
            out[i] = if lanes.inside[i] == 1 {
                let k = lanes.base[i] as usize;
                let (tx, ty) = (lanes.tx[i], lanes.ty[i]);
                (1.0 - tx) * (1.0 - ty) * v[k]
                    + tx * (1.0 - ty) * v[k + 1]
                    + (1.0 - tx) * ty * v[k + row]
                    + tx * ty * v[k + row + 1]
            } else {
                self.sample(DVec2::new(x[i], y[i]))
            }
        }
    }
}

/// The shape of a [`GaussianGrid`].
#[derive(Clone, Copy, Debug)]
struct Geometry {
    nx: usize,
    ny: usize,
    /// `1 / h`: positions are scaled by a product, not a quotient.
    inv_h: DVec2,
    origin: DVec2,
    periodic: bool,
}

/// The bilinear stencils of `L` points at once ([`Geometry::stencil_lanes`]).
struct LaneStencils<const L: usize> {
    /// The index of each point's lower-left node, as an exact float.
    base: [f64; L],
    /// The fractional offsets within the cell.
    tx: [f64; L],
    ty: [f64; L],
    /// 1 where the stencil is within the grid without wrapping.
    inside: [u8; L],
}

impl Geometry {
    /// The stencils of `L` points in plain float arithmetic, so that they vectorise: the
    /// floor comes from the round-to-nearest of adding and taking off 1.5·2⁵². Where
    /// `inside` is 1, the stencil is [`Geometry::stencil`]'s, bit for bit, with nodes
    /// `base`, `base + 1`, `base + nx` and `base + nx + 1`; elsewhere (off the grid, wrapping,
    /// NaN) the caller takes the scalar path.
    #[inline(always)]
    fn stencil_lanes<const L: usize>(&self, x: &[f64; L], y: &[f64; L]) -> LaneStencils<L> {
        // Adding and subtracting 1.5·2⁵² rounds any |u| < 2⁵¹ to the nearest integer.
        const ROUND: f64 = 6_755_399_441_055_744.0;
        let (nx, ny) = (self.nx as f64, self.ny as f64);
        let mut s = LaneStencils {
            base: [0.0; L],
            tx: [0.0; L],
            ty: [0.0; L],
            inside: [0; L],
        };
        for i in 0..L {
            let ux = (x[i] - self.origin.x) * self.inv_h.x;
            let uy = (y[i] - self.origin.y) * self.inv_h.y;
            let (rx, ry) = ((ux + ROUND) - ROUND, (uy + ROUND) - ROUND);
            let fx = if rx > ux { rx - 1.0 } else { rx };
            let fy = if ry > uy { ry - 1.0 } else { ry };
            s.tx[i] = ux - fx;
            s.ty[i] = uy - fy;
            // False for NaN, for points off the grid and for those that would wrap; a point
            // that passes is within the grid, where the rounding above is exact.
            let ok = fx >= 0.0 && fx + 1.0 < nx && fy >= 0.0 && fy + 1.0 < ny;
            s.inside[i] = u8::from(ok);
            s.base[i] = if ok { fy * nx + fx } else { 0.0 };
        }
        s
    }

    /// The node index and weight pairs of a bilinear stencil at `p`, or `None` off the grid.
    #[inline(always)]
    fn stencil(&self, p: DVec2) -> Option<[(usize, f64); 4]> {
        let u = (p - self.origin) * self.inv_h;
        // Also false for NaN and infinities. Far beyond the grid the cast below would
        // saturate; such points are off any grid this small.
        if !(u.x.abs() <= 1e15 && u.y.abs() <= 1e15) {
            return None;
        }
        // `floor` without the libm call that baseline x86-64 makes of it; the same value for
        // every finite input in range.
        let floor = |v: f64| {
            let t = v as i64 as f64;
            if t > v { t - 1.0 } else { t }
        };
        let (fx, fy) = (floor(u.x), floor(u.y));
        let (tx, ty) = (u.x - fx, u.y - fy);
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let (i0, j0) = (fx as i64, fy as i64);
        let (i0, i1, j0, j1) = if i0 >= 0 && i0 + 1 < nx && j0 >= 0 && j0 + 1 < ny {
            // Inside: the common case, without wrapping.
            (i0, i0 + 1, j0, j0 + 1)
        } else if self.periodic {
            // Positions are wrapped into the world, so an index is at most one period out
            // but for points far off; those take the division.
            let wrap = |i: i64, n: i64| {
                if (0..n).contains(&i) {
                    i
                } else if (-n..0).contains(&i) {
                    i + n
                } else if (n..2 * n).contains(&i) {
                    i - n
                } else {
                    i.rem_euclid(n)
                }
            };
            (
                wrap(i0, nx),
                wrap(i0 + 1, nx),
                wrap(j0, ny),
                wrap(j0 + 1, ny),
            )
        } else {
            return None;
        };
        let at = |i: i64, j: i64| (j * nx + i) as usize;
        Some([
            (at(i0, j0), (1.0 - tx) * (1.0 - ty)),
            (at(i1, j0), tx * (1.0 - ty)),
            (at(i0, j1), (1.0 - tx) * ty),
            (at(i1, j1), tx * ty),
        ])
    }
}

/// Adds emitters to the grid of one splat chunk ([`GaussianGrid::build_from`]).
pub struct Splat<'a> {
    geometry: Geometry,
    grid: &'a mut [f64],
}

impl Splat<'_> {
    /// Spreads an emission of `amplitude` at `position` over the four nearest nodes.
    #[inline(always)]
    pub fn add(&mut self, position: DVec2, amplitude: f64) {
        if let Some(stencil) = self.geometry.stencil(position) {
            for (k, w) in stencil {
                self.grid[k] += w * amplitude;
            }
        }
    }
}

impl Splat<'_> {
    /// [`Splat::add`] for the first `live` of `L` points, in order, of emissions
    /// `amplitudes`, with the same bits; the stencils are computed across the lanes.
    #[inline(always)]
    pub fn add_lanes<const L: usize>(
        &mut self,
        x: &[f64; L],
        y: &[f64; L],
        amplitudes: &[f64; L],
        live: usize,
    ) {
        let lanes = self.geometry.stencil_lanes(x, y);
        let row = self.geometry.nx;
        for i in 0..live {
            let amplitude = amplitudes[i];
            if lanes.inside[i] == 1 {
                let k = lanes.base[i] as usize;
                let (tx, ty) = (lanes.tx[i], lanes.ty[i]);
                self.grid[k] += (1.0 - tx) * (1.0 - ty) * amplitude;
                self.grid[k + 1] += tx * (1.0 - ty) * amplitude;
                self.grid[k + row] += (1.0 - tx) * ty * amplitude;
                self.grid[k + row + 1] += tx * ty * amplitude;
            } else {
                self.add(DVec2::new(x[i], y[i]), amplitude);
            }
        }
    }
}

/// Splats `emitters` in order, 64 at a time.
#[inline(always)]
fn splat_emitters(splat: &mut Splat<'_>, emitters: &[Emitter]) {
    const L: usize = 64;
    for lanes in emitters.chunks(L) {
        let (mut x, mut y, mut a) = ([0.0; L], [0.0; L], [0.0; L]);
        for (i, e) in lanes.iter().enumerate() {
            (x[i], y[i], a[i]) = (e.position.x, e.position.y, e.amplitude);
        }
        splat.add_lanes(&x, &y, &a, lanes.len());
    }
}

/// The number of chunks `count` emitters are splatted in: a constant, so that the sums do
/// not depend on the thread count.
pub fn splat_chunks(count: usize) -> usize {
    if count > SPLAT_CHUNK_THRESHOLD {
        SPLAT_CHUNKS
    } else {
        1
    }
}

/// `out[i] = Σ_j k[|j|] · line[i + j]`, wrapping when `periodic` (zero beyond the ends
/// otherwise).
fn convolve(line: &[f64], kernel: &[f64], periodic: bool, out: &mut [f64]) {
    let n = line.len();
    let taps = kernel.len() - 1;
    let mut padded = vec![0.0; n + 2 * taps];
    for (k, slot) in padded.iter_mut().enumerate() {
        let i = k as i64 - taps as i64;
        *slot = if periodic {
            line[i.rem_euclid(n as i64) as usize]
        } else if (0..n as i64).contains(&i) {
            line[i as usize]
        } else {
            0.0
        };
    }
    // Tap by tap over the whole line, so the loop vectorises across outputs; each output
    // still sums its taps in the order k[0], k[1], …, so the bits are those of a per-output
    // loop.
    for (slot, v) in out.iter_mut().zip(&padded[taps..taps + n]) {
        *slot = kernel[0] * v;
    }
    for (j, w) in kernel.iter().enumerate().skip(1) {
        let left = &padded[taps - j..taps - j + n];
        let right = &padded[taps + j..taps + j + n];
        for ((slot, a), b) in out.iter_mut().zip(left).zip(right) {
            *slot += w * (a + b);
        }
    }
}

/// Fills `out`, `len` values per line, line by line, on the compute pool when `parallel`.
/// Each line is computed on its own, so the result does not depend on the split.
fn for_rows(out: &mut [f64], len: usize, parallel: bool, f: impl Fn(usize, &mut [f64]) + Sync) {
    if !parallel || crate::parallel::pool_threads() <= 1 {
        for (j, line) in out.chunks_mut(len).enumerate() {
            f(j, line);
        }
        return;
    }
    let pool = bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
    let lines_per_task = (out.len() / len / (4 * pool.thread_num().max(1))).max(1);
    let f = &f;
    pool.scope(|scope| {
        for (t, block) in out.chunks_mut(len * lines_per_task).enumerate() {
            scope.spawn(async move {
                for (k, line) in block.chunks_mut(len).enumerate() {
                    f(t * lines_per_task + k, line);
                }
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::bounds::Boundary;
    use crate::testing::world as bounds;

    #[test]
    fn one_emitter_on_the_grid_matches_the_kernel() {
        for boundary in [Boundary::Torus, Boundary::Reflect] {
            let b = bounds(boundary);
            let sigma = 100.0;
            let mut grid = GaussianGrid::new(&b, sigma, None);
            let e = Emitter {
                id: 0,
                position: DVec2::new(1.013, 0.977),
                amplitude: 2.0,
            };
            grid.build(&[e], false, SimdPath::detect());
            let mut worst: f64 = 0.0;
            for k in 0..400 {
                let p = DVec2::new(0.7 + 0.0015 * k as f64, 0.8 + 0.001 * (k % 37) as f64);
                let exact = 2.0 * (-sigma * (p - e.position).length_squared()).exp();
                worst = worst.max((grid.sample(p) - exact).abs());
            }
            assert!(worst < 6e-3 * 2.0, "{boundary:?}: worst error {worst}");
        }
    }

    #[test]
    fn the_torus_grid_wraps() {
        let b = bounds(Boundary::Torus);
        let mut grid = GaussianGrid::new(&b, 100.0, None);
        let e = Emitter {
            id: 0,
            position: DVec2::new(0.01, 1.0),
            amplitude: 1.0,
        };
        grid.build(&[e], false, SimdPath::detect());
        let across = grid.sample(DVec2::new(1.99, 1.0));
        let exact = (-100.0f64 * 0.02 * 0.02).exp();
        // Near its peak a single kernel is reproduced to about half a percent.
        assert!((across - exact).abs() < 6e-3, "{across} vs {exact}");
    }

    #[test]
    fn lane_sampling_gives_the_bits_of_point_sampling() {
        let mut next = crate::testing::uniform(0x9e37_79b9_7f4a_7c15u64);
        for boundary in [Boundary::Torus, Boundary::Reflect] {
            let b = bounds(boundary);
            let mut grid = GaussianGrid::new(&b, 100.0, None);
            let emitters: Vec<Emitter> = (0..300)
                .map(|id| Emitter {
                    id,
                    position: DVec2::new(2.0 * next(), 2.0 * next()),
                    amplitude: 1.0 + next(),
                })
                .collect();
            grid.build(&emitters, false, SimdPath::detect());
            let (nx, _) = grid.dims();
            let h = 2.0 / nx as f64;
            // Points inside, on nodes, on the last cell, just outside, far outside, NaN.
            let mut points: Vec<DVec2> = (0..4000)
                .map(|_| DVec2::new(2.4 * next() - 0.2, 2.4 * next() - 0.2))
                .collect();
            for k in 0..=nx {
                points.push(DVec2::new(k as f64 * h, 1.0));
                points.push(DVec2::new(1.0, k as f64 * h));
            }
            points.extend([
                DVec2::new(2.0, 2.0),
                DVec2::new(2.0f64.next_down(), 0.0),
                DVec2::new(-1e-300, 0.5),
                DVec2::new(1e300, 0.5),
                DVec2::new(f64::NAN, 0.5),
                DVec2::new(0.5, f64::INFINITY),
            ]);
            for chunk in points.chunks(64) {
                let (mut x, mut y, mut out) = ([0.0; 64], [0.0; 64], [0.0; 64]);
                for (i, p) in chunk.iter().enumerate() {
                    (x[i], y[i]) = (p.x, p.y);
                }
                grid.sample_lanes(&x, &y, chunk.len(), &mut out);
                for (i, p) in chunk.iter().enumerate() {
                    let want = grid.sample(*p);
                    assert_eq!(out[i].to_bits(), want.to_bits(), "{boundary:?} at {p}");
                }
            }
        }
    }

    #[test]
    fn lane_splatting_gives_the_bits_of_point_splatting() {
        for boundary in [Boundary::Torus, Boundary::Reflect] {
            let b = bounds(boundary);
            let grid = GaussianGrid::new(&b, 100.0, None);
            let (mut one, mut lanes) = (grid.values.clone(), grid.values.clone());
            let (mut x, mut y) = ([0.0; 64], [0.0; 64]);
            for round in 0..40 {
                for i in 0..64 {
                    // Inside, on the edges, outside and across the wrap.
                    let k = (round * 64 + i) as f64;
                    x[i] = (k * 0.618_033_988_7) % 2.6 - 0.3;
                    y[i] = (k * 0.414_213_562_3) % 2.6 - 0.3;
                }
                if round == 0 {
                    (x[0], y[0], x[1], y[1]) = (0.0, 0.0, 2.0, 2.0f64.next_down());
                }
                let live = 64 - round % 7;
                let amplitude = 1.0 + round as f64 / 8.0;
                let mut a = Splat {
                    geometry: grid.geometry(),
                    grid: &mut one,
                };
                for i in 0..live {
                    a.add(DVec2::new(x[i], y[i]), amplitude);
                }
                let mut c = Splat {
                    geometry: grid.geometry(),
                    grid: &mut lanes,
                };
                c.add_lanes(&x, &y, &[amplitude; 64], live);
            }
            assert!(one.iter().any(|v| *v != 0.0));
            assert!(
                one.iter()
                    .zip(&lanes)
                    .all(|(p, q)| p.to_bits() == q.to_bits()),
                "{boundary:?}"
            );
        }
    }

    #[test]
    fn the_row_pass_sums_each_output_in_tap_order() {
        // The row pass runs tap by tap over the line; it must give the bits of the plain
        // per-output sum k0·x[i] + k1·(x[i-1] + x[i+1]) + …, wrapped or zero-padded.
        let line: Vec<f64> = (0..37).map(|i| ((i * 7919) % 101) as f64 / 13.0).collect();
        let kernel: Vec<f64> = (0..9).map(|j| (-0.3 * (j * j) as f64).exp()).collect();
        for periodic in [true, false] {
            let mut out = vec![0.0; line.len()];
            convolve(&line, &kernel, periodic, &mut out);
            let n = line.len() as i64;
            let at = |i: i64| {
                if periodic {
                    line[i.rem_euclid(n) as usize]
                } else if (0..n).contains(&i) {
                    line[i as usize]
                } else {
                    0.0
                }
            };
            for (i, got) in out.iter().enumerate() {
                let i = i as i64;
                let mut acc = kernel[0] * at(i);
                for (j, w) in kernel.iter().enumerate().skip(1) {
                    acc += w * (at(i - j as i64) + at(i + j as i64));
                }
                assert_eq!(
                    got.to_bits(),
                    acc.to_bits(),
                    "periodic {periodic}, output {i}"
                );
            }
        }
    }

    #[test]
    fn parallel_and_serial_builds_are_identical() {
        let b = bounds(Boundary::Torus);
        let emitters: Vec<Emitter> = (0..500)
            .map(|i| Emitter {
                id: i,
                position: DVec2::new((i as f64 * 0.618) % 2.0, (i as f64 * 0.377) % 2.0),
                amplitude: 1.0,
            })
            .collect();
        let emitters: Vec<Emitter> = emitters
            .iter()
            .cycle()
            .take(20_000)
            .enumerate()
            .map(|(i, e)| Emitter { id: i as u32, ..*e })
            .collect();
        let mut a = GaussianGrid::new(&b, 50.0, None);
        let mut c = a.clone();
        a.build(&emitters, false, SimdPath::baseline());
        c.build(&emitters, true, SimdPath::detect());
        assert!(
            a.values
                .iter()
                .zip(&c.values)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}
