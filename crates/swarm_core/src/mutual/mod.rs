//! Swarms that sense themselves: the field of the sources vehicles carry.
//!
//! Each tick, [`gather_carriers`] gathers every emitting vehicle, in id order, into groups of
//! equal shape and modality. A sensor then reads a group either exactly (the sum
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

mod grid;

use bevy_ecs::prelude::*;
use glam::DVec2;

pub use grid::{GaussianGrid, GridCost};

use crate::bounds::{Boundary, WorldBounds};
use crate::components::{AgentId, KindIndex, MAX_SENSORS, Position};
use crate::config::{Emission, MutualMethod, MutualSettings, VehicleKinds, VehicleParams};
use crate::field::{FieldShape, Modality};
use crate::lanes::{LANES, SimdChoice};
use crate::lanes::{Real, SimdPath};
use crate::parallel::Parallelism;

/// Above this many emitters in a group, `Auto` uses the grid (when it can).
pub const GRID_THRESHOLD: usize = 2000;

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
    /// How many vehicles emit.
    pub count: usize,
    /// The emitters, in id order (a grid is splatted from them in that order too).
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
        emission: Option<Emission>,
        modality: Modality,
        offset: DVec2,
    ) -> f64 {
        let Some(e) = emission else { return 0.0 };
        self.groups
            .iter()
            .filter(|g| g.grid.is_some() && g.modality == modality)
            .filter(|g| e.modality == modality && g.shape == e.shape)
            .map(|g| shape_value(g.shape, e.amplitude, offset.length_squared()))
            .sum()
    }

    /// Whether any vehicle carries a source.
    pub fn is_empty(&self) -> bool {
        self.groups.iter().all(|g| g.count == 0)
    }

    /// The grid, when the one group of modality `modality` is read from a grid: then
    /// [`MutualField::sample`] is `0.0 + grid.sample(at)`, which a caller can inline.
    pub fn only_grid(&self, modality: Modality) -> Option<&GaussianGrid> {
        let mut groups = self.groups.iter().filter(|g| g.modality == modality);
        match (groups.next(), groups.next()) {
            (Some(g), None) => g.grid.as_ref(),
            _ => None,
        }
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
            let shape = group.shape.in_precision::<f64>();
            let value_at = |e: &Emitter| {
                let d = bounds.offset(e.position, at);
                shape.value(e.amplitude, d.x * d.x + d.y * d.y)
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

/// The field of an emission of `amplitude` and `shape` at squared distance `d2`, by the
/// engine's arithmetic ([`crate::field`]) in f64.
#[inline]
fn shape_value(shape: FieldShape, amplitude: f64, d2: f64) -> f64 {
    shape.in_precision::<f64>().value(amplitude, d2)
}

impl MutualField {
    /// Sets up one group per (shape, modality) that the kinds carry, in the order kinds list
    /// them, and returns each kind's group; `None` when no kind carries a source.
    pub fn prepare(&mut self, kinds: &[VehicleParams]) -> Option<Vec<Option<usize>>> {
        if kinds.iter().all(|k| k.carries.is_none()) {
            return None;
        }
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
        if self.groups.len() != keys.len() {
            self.groups = keys
                .iter()
                .map(|&(shape, modality)| EmissionGroup {
                    modality,
                    shape,
                    count: 0,
                    emitters: Vec::new(),
                    grid: None,
                })
                .collect();
        }
        Some(group_of_kind)
    }

    /// The grid group `g` of `count` emitters is read from, set up for this world, or `None`
    /// (and the group's grid dropped) when it is summed exactly.
    pub fn grid_for(
        &mut self,
        g: usize,
        bounds: &WorldBounds,
        count: usize,
    ) -> Option<&mut GaussianGrid> {
        let settings = self.settings;
        let group = &mut self.groups[g];
        group.count = count;
        let sigma = match group.shape {
            FieldShape::Gaussian { sigma } => sigma,
            FieldShape::InverseSquare { .. }
            | FieldShape::Power { .. }
            | FieldShape::Lamp { .. } => {
                group.grid = None;
                return None;
            }
        };
        let use_grid = match settings.method {
            _ if bounds.boundary == Boundary::Open => false,
            MutualMethod::Exact => false,
            MutualMethod::Grid => true,
            MutualMethod::Auto => count > GRID_THRESHOLD,
        };
        if !use_grid {
            group.grid = None;
            return None;
        }
        Some(
            group
                .grid
                .get_or_insert_with(|| GaussianGrid::new(bounds, sigma, settings.cell)),
        )
    }

    /// Gathers the emitters among `vehicles` (id, kind, position), in any order, into their
    /// groups in id order, and builds each group's grid where the settings call for one, its
    /// stencils compiled for `path`.
    pub fn rebuild(
        &mut self,
        kinds: &[VehicleParams],
        bounds: &WorldBounds,
        parallel: bool,
        path: SimdPath,
        vehicles: impl Iterator<Item = (u32, u16, DVec2)>,
    ) {
        let Some(group_of_kind) = self.prepare(kinds) else {
            return;
        };
        // Emitters in id order into their groups, so the order of the sums is fixed. They
        // usually arrive as a few runs of increasing ids, which the stable sort merges in
        // linear time.
        for group in &mut self.groups {
            group.emitters.clear();
        }
        for (id, kind, position) in vehicles {
            let k = usize::from(kind);
            if let (Some(g), Some(e)) = (group_of_kind[k], kinds[k].carries) {
                self.groups[g].emitters.push(Emitter {
                    id,
                    position,
                    amplitude: e.amplitude,
                });
            }
        }
        for g in 0..self.groups.len() {
            let mut emitters = std::mem::take(&mut self.groups[g].emitters);
            sort_by_id(&mut emitters);
            if let Some(grid) = self.grid_for(g, bounds, emitters.len()) {
                grid.build(&emitters, parallel, path);
            }
            self.groups[g].emitters = emitters;
        }
    }

    /// For each kind, what its own carried source adds at each of its sensors through the
    /// groups read from a grid ([`MutualField::own_contribution`]): computed once per tick,
    /// and taken off every reading.
    pub fn own_table(&self, kinds: &[VehicleParams]) -> Vec<[f64; MAX_SENSORS]> {
        kinds
            .iter()
            .map(|k| {
                let mut row = [0.0; MAX_SENSORS];
                for (slot, s) in row.iter_mut().zip(&k.sensors) {
                    *slot = self.own_contribution(k.carries, s.modality, s.position);
                }
                row
            })
            .collect()
    }
}

/// Puts emitters in id order; a no-op for emitters already in order.
pub fn sort_by_id(emitters: &mut [Emitter]) {
    if !emitters.windows(2).all(|w| w[0].id < w[1].id) {
        emitters.sort_by_key(|e| e.id);
    }
}

/// The field of carried sources as one tick's sensing reads it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MutualView<'a> {
    /// The field, gathered from this tick's poses.
    pub(crate) field: &'a MutualField,
    /// The world, for the exact sum's offsets.
    pub(crate) bounds: &'a WorldBounds,
    /// [`MutualField::own_table`]: what each kind's own source adds through the grid.
    pub(crate) own: &'a [[f64; MAX_SENSORS]],
}

impl MutualView<'_> {
    /// Adds to `acc` what sensor `sensor` of kind `kind`, of modality `modality`, at
    /// `(wx, wy)` on each of the first `live` lanes reads from the sources other vehicles
    /// carry: the grid or the exact sum in f64, less the vehicle's own emission.
    #[inline(always)]
    #[expect(clippy::too_many_arguments, reason = "one argument per column")]
    pub(crate) fn add_lanes<F: Real>(
        &self,
        kind: usize,
        sensor: usize,
        modality: Modality,
        wx: &[F; LANES],
        wy: &[F; LANES],
        ids: &[AgentId; LANES],
        live: usize,
        acc: &mut [F; LANES],
    ) {
        let own = self.own[kind][sensor];
        let (mut px, mut py) = ([0.0; LANES], [0.0; LANES]);
        for i in 0..LANES {
            (px[i], py[i]) = (wx[i].to_f64(), wy[i].to_f64());
        }
        match self.field.only_grid(modality) {
            Some(grid) => {
                let mut v = [0.0; LANES];
                grid.sample_lanes(&px, &py, live, &mut v);
                for i in 0..live {
                    acc[i] += F::from_f64((0.0 + v[i]) - own);
                }
            }
            None => {
                for i in 0..live {
                    let at = DVec2::new(px[i], py[i]);
                    let v = self.field.sample(self.bounds, modality, at, ids[i].0);
                    acc[i] += F::from_f64(v - own);
                }
            }
        }
    }
}

/// Gathers the vehicles that carry sources into [`MutualField`] and builds the grids, from
/// this tick's poses: the first system of [`crate::SimSystems::Stimuli`] after the field.
pub(crate) fn gather_carriers<F: Real>(
    kinds: Res<VehicleKinds>,
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    simd: Res<SimdChoice>,
    mut field: ResMut<MutualField>,
    query: Query<(&AgentId, &KindIndex, &Position<F>)>,
) {
    let carriers = &kinds.0;
    let parallel = par.enabled_for(query.iter().len(), true);
    // Table by table, column slices at a time: this runs over every vehicle each tick.
    let tables = query
        .contiguous_iter()
        .expect("vehicle components live in tables");
    let vehicles = tables.flat_map(|(ids, kinds, pos)| {
        ids.iter()
            .zip(kinds)
            .zip(pos)
            .filter(|((_, kind), _)| carriers[usize::from(kind.0)].carries.is_some())
            .map(|((id, kind), p)| (id.0, kind.0, DVec2::new(p.x.to_f64(), p.y.to_f64())))
    });
    field.rebuild(carriers, &bounds, parallel, simd.0, vehicles);
}
