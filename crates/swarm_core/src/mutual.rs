//! Swarms that sense themselves: the field of the sources vehicles carry.
//!
//! Each tick, [`rebuild_mutual_field`] gathers every emitting vehicle, in id order, into
//! groups of equal shape and modality. A sensor then reads a group either exactly (the sum
//! over every emitter but its own vehicle: O(N) per sensor) or from a grid: emitters are
//! splatted bilinearly onto a grid, the grid is blurred with the Gaussian kernel (separable,
//! so two 1-D passes), and the sensor interpolates bilinearly and subtracts its own vehicle's
//! exact contribution.
//!
//! Splatting and interpolating each blur by a tent, which adds a variance of `h²/6` per axis
//! each; the grid kernel is narrowed by that much (and rescaled to keep its peak), which
//! cancels the second-order error and leaves one of order `(h/s)⁴` for a kernel of standard
//! deviation `s`. With the default cell `h = s/6` the error of a reading is below 1e-3 of
//! the largest reading (tested against the exact sum at 10,000 vehicles).

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::components::{AgentId, KindIndex, Pose, Vehicle};
use crate::field::{FieldShape, Modality};
use crate::resources::{MutualMethod, MutualSettings, VehicleKinds, WorldBounds};
use crate::wrap::Boundary;

/// Above this many emitters in a group, `Auto` uses the grid (when it can).
pub const GRID_THRESHOLD: usize = 2000;

/// Groups larger than this are splatted in [`SPLAT_CHUNKS`] chunks.
const SPLAT_CHUNK_THRESHOLD: usize = 8192;

/// The number of chunks a large group is splatted in (fixed, so results do not depend on
/// the thread count).
const SPLAT_CHUNKS: usize = 8;

/// The most grid nodes along one axis.
const MAX_GRID_SIDE: usize = 4096;

/// Kernel taps stop where the kernel falls below this fraction of its peak.
const KERNEL_CUTOFF: f64 = 1e-7;

/// One emitting vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitter {
    /// The vehicle's id.
    pub id: u32,
    /// Where it is.
    pub position: DVec2,
    /// Its emission's amplitude.
    pub amplitude: f64,
}

/// Emitters of one shape and modality, and how they are read.
#[derive(Clone, Debug)]
pub struct EmissionGroup {
    /// What the group emits.
    pub modality: Modality,
    /// How each emission falls off.
    pub shape: FieldShape,
    /// The emitters, in id order.
    pub emitters: Vec<Emitter>,
    /// The blurred grid, when the group is read from one.
    pub grid: Option<GaussianGrid>,
}

/// The field of carried sources, rebuilt every tick.
#[derive(Resource, Clone, Debug, Default)]
pub struct MutualField {
    /// The settings it was built with.
    pub settings: MutualSettings,
    /// One group per (shape, modality).
    pub groups: Vec<EmissionGroup>,
}

impl MutualField {
    /// A field with these settings and no emitters yet.
    pub fn new(settings: MutualSettings) -> Self {
        MutualField {
            settings,
            groups: Vec::new(),
        }
    }

    /// What a vehicle carrying `emission` contributes to its own sensor at body-frame
    /// `offset` of modality `modality` through the groups read from a grid, which include
    /// every emitter; the exact sum leaves the vehicle out by itself.
    pub fn own_contribution(
        &self,
        emission: Option<crate::resources::Emission>,
        modality: Modality,
        offset: DVec2,
    ) -> f64 {
        let Some(e) = emission else { return 0.0 };
        self.groups
            .iter()
            .filter(|g| g.grid.is_some() && g.modality == modality)
            .filter(|g| e.modality == modality && g.shape == e.shape)
            .map(|g| e.amplitude * shape_value(g.shape, offset.length_squared()))
            .sum()
    }

    /// Whether any vehicle carries a source.
    pub fn is_empty(&self) -> bool {
        self.groups.iter().all(|g| g.emitters.is_empty())
    }

    /// What a sensor of modality `modality` at `at`, on vehicle `own`, reads from every
    /// group but its own vehicle's emission.
    #[inline]
    pub fn sample(&self, bounds: &WorldBounds, modality: Modality, at: DVec2, own: u32) -> f64 {
        let mut total = 0.0;
        for group in &self.groups {
            if group.modality != modality {
                continue;
            }
            let value_at = |e: &Emitter| {
                let d = bounds.offset(e.position, at);
                e.amplitude * shape_value(group.shape, d.x * d.x + d.y * d.y)
            };
            match &group.grid {
                // The vehicle's own contribution is taken off by the caller, from
                // [`MutualField::own_contribution`].
                Some(grid) => total += grid.sample(at),
                None => {
                    for e in &group.emitters {
                        if e.id != own {
                            total += value_at(e);
                        }
                    }
                }
            }
        }
        total
    }
}

#[inline]
fn shape_value(shape: FieldShape, d2: f64) -> f64 {
    match shape {
        FieldShape::Gaussian { sigma } => (-sigma * d2).exp(),
        FieldShape::InverseSquare { core } => 1.0 / (1.0 + d2 / (core * core)),
    }
}

/// A regular grid holding the blurred field of splatted Gaussian emitters.
#[derive(Clone, Debug)]
pub struct GaussianGrid {
    nx: usize,
    ny: usize,
    /// Node spacing.
    h: DVec2,
    /// The position of node (0, 0).
    origin: DVec2,
    periodic: bool,
    kernel_x: Vec<f64>,
    kernel_y: Vec<f64>,
    values: Vec<f64>,
    scratch: Vec<f64>,
}

impl GaussianGrid {
    /// A grid for kernel `exp(-sigma d²)` over `bounds`, with cell `cell` (default: a sixth
    /// of the kernel's standard deviation).
    pub fn new(bounds: &WorldBounds, sigma: f64, cell: Option<f64>) -> Self {
        let std2 = 1.0 / (2.0 * sigma);
        let size = bounds.size();
        let cell = cell.unwrap_or(std2.sqrt() / 6.0);
        let periodic = bounds.boundary == Boundary::Torus;
        // The kernel's reach in world units, and the padding a bounded world needs.
        let reach = ((1.0 / KERNEL_CUTOFF).ln() / sigma).sqrt();
        let axis = |len: f64| -> (usize, f64, usize) {
            let cells = ((len / cell).ceil() as usize).clamp(2, MAX_GRID_SIDE);
            let h = len / cells as f64;
            let pad = if periodic {
                0
            } else {
                ((reach / h).ceil() as usize + 1).min(MAX_GRID_SIDE)
            };
            (cells + 2 * pad, h, pad)
        };
        let (nx, hx, padx) = axis(size.x);
        let (ny, hy, pady) = axis(size.y);
        // Narrow the kernel by the variance the two tents add, and keep its peak.
        let kernel = |h: f64, n: usize| -> Vec<f64> {
            let s2 = (std2 - h * h / 3.0).max(0.25 * std2);
            let peak = (std2 / s2).sqrt();
            let taps = ((reach / h).ceil() as usize).min(if periodic { n / 2 } else { n });
            (0..=taps)
                .map(|j| peak * (-(j as f64 * h).powi(2) / (2.0 * s2)).exp())
                .collect()
        };
        GaussianGrid {
            nx,
            ny,
            h: DVec2::new(hx, hy),
            origin: bounds.min - DVec2::new(padx as f64 * hx, pady as f64 * hy),
            periodic,
            kernel_x: kernel(hx, nx),
            kernel_y: kernel(hy, ny),
            values: vec![0.0; nx * ny],
            scratch: vec![0.0; nx * ny],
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
            h: self.h,
            origin: self.origin,
            periodic: self.periodic,
        }
    }

    #[inline]
    fn stencil(&self, p: DVec2) -> Option<[(usize, f64); 4]> {
        self.geometry().stencil(p)
    }

    /// Splats `emitters` in order and blurs, rows and then columns in parallel.
    pub fn build(&mut self, emitters: &[Emitter], parallel: bool) {
        // Large groups are splatted in a fixed number of id-ordered chunks, each into its own
        // grid, summed in chunk order: the sums do not depend on how many threads ran them.
        let chunks = if emitters.len() > SPLAT_CHUNK_THRESHOLD {
            SPLAT_CHUNKS
        } else {
            1
        };
        let per_chunk = emitters.len().div_ceil(chunks).max(1);
        let geometry = self.geometry();
        let splat = |part: &[Emitter], grid: &mut [f64]| {
            grid.iter_mut().for_each(|v| *v = 0.0);
            for e in part {
                if let Some(stencil) = geometry.stencil(e.position) {
                    for (k, w) in stencil {
                        grid[k] += w * e.amplitude;
                    }
                }
            }
        };
        if chunks == 1 {
            let mut values = std::mem::take(&mut self.values);
            splat(emitters, &mut values);
            self.values = values;
        } else {
            let n = self.values.len();
            let mut partial = vec![0.0; n * chunks];
            let parts: Vec<&[Emitter]> = emitters.chunks(per_chunk).collect();
            let splat = &splat;
            for_rows(&mut partial[..n * parts.len()], n, parallel, |c, grid| {
                splat(parts[c], grid)
            });
            let values = &mut self.values;
            values.iter_mut().for_each(|v| *v = 0.0);
            for grid in partial.chunks(n).take(parts.len()) {
                for (v, p) in values.iter_mut().zip(grid) {
                    *v += p;
                }
            }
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
            Some(stencil) => stencil.iter().map(|&(k, w)| w * self.values[k]).sum(),
            None => 0.0,
        }
    }
}

/// The shape of a [`GaussianGrid`].
#[derive(Clone, Copy, Debug)]
struct Geometry {
    nx: usize,
    ny: usize,
    h: DVec2,
    origin: DVec2,
    periodic: bool,
}

impl Geometry {
    /// The node index and weight pairs of a bilinear stencil at `p`, or `None` off the grid.
    #[inline]
    fn stencil(&self, p: DVec2) -> Option<[(usize, f64); 4]> {
        let u = (p - self.origin) / self.h;
        if !u.is_finite() {
            return None;
        }
        // `floor` without the libm call that baseline x86-64 makes of it; the same value for
        // every finite input in range.
        if u.x.abs() > 1e15 || u.y.abs() > 1e15 {
            return None;
        }
        let floor = |v: f64| {
            let t = v as i64 as f64;
            if t > v { t - 1.0 } else { t }
        };
        let (fx, fy) = (floor(u.x), floor(u.y));
        let (tx, ty) = (u.x - fx, u.y - fy);
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let (mut i0, mut j0) = (fx as i64, fy as i64);
        let (mut i1, mut j1) = (i0 + 1, j0 + 1);
        if self.periodic {
            // Positions are wrapped into the world, so an index is at most one period out;
            // `wrap` avoids an integer division in this hot path.
            let wrap = |i: i64, n: i64| {
                if (0..n).contains(&i) {
                    i
                } else {
                    i.rem_euclid(n)
                }
            };
            i0 = wrap(i0, nx);
            i1 = wrap(i1, nx);
            j0 = wrap(j0, ny);
            j1 = wrap(j1, ny);
        } else if i0 < 0 || j0 < 0 || i1 >= nx || j1 >= ny {
            return None;
        }
        let at = |i: i64, j: i64| (j * nx + i) as usize;
        Some([
            (at(i0, j0), (1.0 - tx) * (1.0 - ty)),
            (at(i1, j0), tx * (1.0 - ty)),
            (at(i0, j1), (1.0 - tx) * ty),
            (at(i1, j1), tx * ty),
        ])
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
    for (i, slot) in out.iter_mut().enumerate() {
        let centre = i + taps;
        let mut acc = kernel[0] * padded[centre];
        for (j, w) in kernel.iter().enumerate().skip(1) {
            acc += w * (padded[centre - j] + padded[centre + j]);
        }
        *slot = acc;
    }
}

/// Fills `out`, `len` values per line, line by line, on the compute pool when `parallel`.
/// Each line is computed on its own, so the result does not depend on the split.
fn for_rows(out: &mut [f64], len: usize, parallel: bool, f: impl Fn(usize, &mut [f64]) + Sync) {
    if !parallel {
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

/// Gathers emitters and rebuilds each group's grid.
pub fn rebuild_mutual_field(
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    par: Res<crate::parallel::Parallelism>,
    mut field: ResMut<MutualField>,
    query: Query<(&AgentId, &Pose, &KindIndex), With<Vehicle>>,
) {
    let kinds = &kinds.0;
    if kinds.iter().all(|k| k.carries.is_none()) {
        return;
    }
    let field = &mut *field;
    // Groups by (shape, modality), in the order kinds list them.
    let mut group_of_kind = Vec::with_capacity(kinds.len());
    let mut keys: Vec<(FieldShape, Modality)> = Vec::new();
    for k in kinds {
        group_of_kind.push(k.carries.map(|e| {
            let key = (e.shape, e.modality);
            match keys.iter().position(|q| *q == key) {
                Some(g) => g,
                None => {
                    keys.push(key);
                    keys.len() - 1
                }
            }
        }));
    }
    if field.groups.len() != keys.len() {
        field.groups = keys
            .iter()
            .map(|&(shape, modality)| EmissionGroup {
                modality,
                shape,
                emitters: Vec::new(),
                grid: None,
            })
            .collect();
    }
    // Emitters in id order into their groups, so the order of the sums is fixed. Vehicles
    // are spawned in id order and share one table, so the query already yields them in id
    // order; should it not, they are sorted.
    for group in &mut field.groups {
        group.emitters.clear();
    }
    for (id, pose, kind) in &query {
        let k = kind.0 as usize;
        if let (Some(g), Some(e)) = (group_of_kind[k], kinds[k].carries) {
            field.groups[g].emitters.push(Emitter {
                id: id.0,
                position: pose.position,
                amplitude: e.amplitude,
            });
        }
    }
    for group in &mut field.groups {
        if !group.emitters.windows(2).all(|w| w[0].id < w[1].id) {
            group.emitters.sort_unstable_by_key(|e| e.id);
        }
    }
    let settings = field.settings;
    for group in &mut field.groups {
        let gaussian = match group.shape {
            FieldShape::Gaussian { sigma } => Some(sigma),
            FieldShape::InverseSquare { .. } => None,
        };
        let use_grid = match (settings.method, gaussian) {
            (_, None) | (MutualMethod::Exact, _) => false,
            (_, Some(_)) if bounds.boundary == Boundary::Open => false,
            (MutualMethod::Grid, Some(_)) => true,
            (MutualMethod::Auto, Some(_)) => group.emitters.len() > GRID_THRESHOLD,
        };
        match (use_grid, gaussian) {
            (true, Some(sigma)) => {
                let grid = group
                    .grid
                    .get_or_insert_with(|| GaussianGrid::new(&bounds, sigma, settings.cell));
                grid.build(&group.emitters, par.enabled);
            }
            _ => group.grid = None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(boundary: Boundary) -> WorldBounds {
        WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(2.0),
            boundary,
        }
    }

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
            grid.build(&[e], false);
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
        grid.build(&[e], false);
        let across = grid.sample(DVec2::new(1.99, 1.0));
        let exact = (-100.0f64 * 0.02 * 0.02).exp();
        // Near its peak a single kernel is reproduced to about half a percent.
        assert!((across - exact).abs() < 6e-3, "{across} vs {exact}");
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
        a.build(&emitters, false);
        c.build(&emitters, true);
        assert!(
            a.values
                .iter()
                .zip(&c.values)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}
