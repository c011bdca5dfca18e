//! The vehicle phases as systems, over bevy's table columns.
//!
//! Each phase is one function in [`kernels`] over a chunk of [`LANES`] vehicles of one kind.
//! The systems here hand those functions the columns of every table of vehicles, one batch of
//! rows at a time (a batch per task when the system runs in parallel), split into runs of one
//! kind ([`KindRuns`]) and chunks of [`LANES`] ([`for_chunks!`]).
//!
//! When nothing is scheduled between the phases, [`step_vehicles`] runs sense → act →
//! integrate → boundary over each chunk while it is in cache, calling the same four
//! functions; otherwise [`sense_vehicles`], [`drive_wheels`], [`integrate_vehicles`] and
//! [`bound_vehicles`] each run one phase over every vehicle in its own set ([`PhaseMode`]).
//! The poses after a tick are the same either way, bit for bit, and so are readings and
//! wheel speeds whenever they are kept ([`KeepSignals`]).

mod kernels;

use std::ops::{Deref, DerefMut, Range};

use bevy_ecs::prelude::*;
use bevy_ecs::system::SystemParam;

pub(crate) use crate::lanes::LANES;
pub(crate) use kernels::{body_to_world, bound_positions};

use crate::bodies::{BodyModel, BodyView, NeighbourIndex};
use crate::bounds::{Boundary, WorldBounds, near_image};
use crate::components::{
    AgentId, GradientFollower, Heading, HeadingTrig, KindIndex, MAX_SENSORS, Position,
    SensorReadings, WheelSpeeds,
};
use crate::config::{SimClock, VehicleKinds};
use crate::lanes::{Real, SimdChoice, SimdPath, dispatch};
use crate::model::{ActiveField, Model};
use crate::mutual::{MutualField, MutualView};
use crate::noise::step_key;
use crate::parallel::Parallelism;
use kernels::{ActContext, SenseContext};

/// Whether the four vehicle phases run fused, in one system, or split, one system per set.
///
/// [`crate::Simulation::add_systems`] switches to `Split` when a system is added to a set
/// between the first phase and the last, so that it sees the state between the phases; both
/// modes give the same bits.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PhaseMode {
    /// One system runs all four phases chunk by chunk.
    #[default]
    Fused,
    /// One system per phase, each over every vehicle.
    Split,
}

/// Whether the fused phases write [`SensorReadings`] and [`WheelSpeeds`] to their
/// components. They do whenever something can read them: a system of the caller's is
/// scheduled, or the caller asked ([`crate::Simulation::keep_signals`]); otherwise nothing can
/// see them, and the fused kernel passes them from phase to phase in registers, which spares
/// a quarter of its memory traffic. The split phases always write them (the next phase reads
/// them there).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KeepSignals(pub bool);

/// Run condition: the phases run fused.
pub(crate) fn phases_fused(mode: Res<PhaseMode>) -> bool {
    *mode == PhaseMode::Fused
}

/// Run condition: the phases run split.
pub(crate) fn phases_split(mode: Res<PhaseMode>) -> bool {
    *mode == PhaseMode::Split
}

/// The runs of equal kind in a batch: `(kind, rows)`. Vehicles are spawned kind by kind, so a
/// table holds a few long runs; a run of any length is handled, only the speed suffers.
struct KindRuns<'a> {
    kinds: &'a [KindIndex],
    start: usize,
}

impl<'a> KindRuns<'a> {
    #[inline(always)]
    fn new(kinds: &'a [KindIndex]) -> Self {
        KindRuns { kinds, start: 0 }
    }
}

impl Iterator for KindRuns<'_> {
    type Item = (usize, Range<usize>);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        let start = self.start;
        let kind = *self.kinds.get(start)?;
        let mut end = start + 1;
        // Whole chunks of one kind first, compared without early exit so that the comparison
        // vectorises; then one by one to the run's end.
        while let Some(chunk) = self.kinds.get(end..end + LANES)
            && chunk.iter().fold(0, |differ, k| differ | (k.0 ^ kind.0)) == 0
        {
            end += LANES;
        }
        while end < self.kinds.len() && self.kinds[end] == kind {
            end += 1;
        }
        self.start = end;
        Some((usize::from(kind.0), start..end))
    }
}

/// A short last chunk copied into a full array, padded with defaults (a vehicle at the origin
/// facing +x), read only.
pub(crate) struct PadRef<T, const L: usize>([T; L]);

impl<T: Copy + Default, const L: usize> PadRef<T, L> {
    #[inline(always)]
    pub(crate) fn new(src: &[T]) -> Self {
        let mut lanes = [T::default(); L];
        lanes[..src.len()].copy_from_slice(src);
        PadRef(lanes)
    }
}

impl<T, const L: usize> Deref for PadRef<T, L> {
    type Target = [T; L];
    #[inline(always)]
    fn deref(&self) -> &[T; L] {
        &self.0
    }
}

/// [`PadRef`] whose live lanes are written back when it is dropped.
pub(crate) struct PadMut<'a, T: Copy, const L: usize> {
    lanes: [T; L],
    dest: &'a mut [T],
}

impl<'a, T: Copy + Default, const L: usize> PadMut<'a, T, L> {
    #[inline(always)]
    pub(crate) fn new(dest: &'a mut [T]) -> Self {
        let mut lanes = [T::default(); L];
        lanes[..dest.len()].copy_from_slice(dest);
        PadMut { lanes, dest }
    }
}

impl<T: Copy, const L: usize> Deref for PadMut<'_, T, L> {
    type Target = [T; L];
    #[inline(always)]
    fn deref(&self) -> &[T; L] {
        &self.lanes
    }
}

impl<T: Copy, const L: usize> DerefMut for PadMut<'_, T, L> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [T; L] {
        &mut self.lanes
    }
}

impl<T: Copy, const L: usize> Drop for PadMut<'_, T, L> {
    #[inline(always)]
    fn drop(&mut self) {
        let n = self.dest.len();
        self.dest.copy_from_slice(&self.lanes[..n]);
    }
}

/// Runs `$body` over the rows `$range` of the column slices, [`LANES`] at a time: each
/// column name is rebound to a reference to an array of [`LANES`] components (`&[T; L]` for
/// `ref` columns, `&mut [T; L]` for `mut` ones), straight into the column for full chunks and
/// into a padded copy for a short last one, and `$live` is the number of real vehicles in the
/// chunk.
macro_rules! for_chunks {
    ($range:expr; $($col:ident: $mode:ident),+; |$live:ident| $body:block) => {{
        let range: std::ops::Range<usize> = $range;
        let mut start = range.start;
        while start < range.end {
            let n = (range.end - start).min($crate::phases::LANES);
            if n == $crate::phases::LANES {
                $( let $col = $crate::phases::for_chunks!(@full $mode $col start); )+
                let $live = n;
                $body
            } else {
                $( #[allow(unused_mut)] let mut $col = $crate::phases::for_chunks!(@pad $mode $col start n); )+
                $( let $col = $crate::phases::for_chunks!(@lend $mode $col); )+
                let $live = n;
                $body
            }
            start += n;
        }
    }};
    (@full ref $col:ident $start:ident) => {
        <&[_; $crate::phases::LANES]>::try_from(&$col[$start..$start + $crate::phases::LANES])
            .expect("a full chunk")
    };
    (@full mut $col:ident $start:ident) => {
        <&mut [_; $crate::phases::LANES]>::try_from(&mut $col[$start..$start + $crate::phases::LANES])
            .expect("a full chunk")
    };
    (@pad ref $col:ident $start:ident $n:ident) => {
        $crate::phases::PadRef::<_, { $crate::phases::LANES }>::new(&$col[$start..$start + $n])
    };
    (@lend ref $col:ident) => { &*$col };
    (@lend mut $col:ident) => { &mut *$col };
    (@pad mut $col:ident $start:ident $n:ident) => {
        $crate::phases::PadMut::<_, { $crate::phases::LANES }>::new(&mut $col[$start..$start + $n])
    };
}
pub(crate) use for_chunks;

/// The resources every vehicle phase reads.
#[derive(SystemParam)]
pub(crate) struct Tick<'w, F: Real> {
    model: Res<'w, Model<F>>,
    field: Res<'w, ActiveField<F>>,
    mutual: Res<'w, MutualField>,
    kinds: Res<'w, VehicleKinds>,
    bounds: Res<'w, WorldBounds>,
    clock: Res<'w, SimClock>,
    simd: Res<'w, SimdChoice>,
    par: Res<'w, Parallelism>,
    keep: Res<'w, KeepSignals>,
    bodies: Res<'w, BodyModel<F>>,
    index: Res<'w, NeighbourIndex<F>>,
}

impl<F: Real> Tick<'_, F> {
    /// What each kind's own carried source adds at each of its sensors through the grid,
    /// computed once per tick; empty without carried sources.
    fn own_table(&self) -> Vec<[f64; MAX_SENSORS]> {
        match self.mutual.is_empty() {
            true => Vec::new(),
            false => self.mutual.own_table(&self.kinds.0),
        }
    }

    fn sense<'a>(&'a self, own: &'a [[f64; MAX_SENSORS]]) -> SenseContext<'a, F> {
        SenseContext {
            field: &self.field,
            bounds: self.model.bounds,
            mutual: (!self.mutual.is_empty()).then_some(MutualView {
                field: &self.mutual,
                bounds: &self.bounds,
                own,
            }),
            bodies: self.bodies.sensed().then_some(BodyView {
                model: &self.bodies,
                index: &self.index,
            }),
            noise: self.model.noise,
            key: step_key(self.model.noise.seed, self.clock.step),
        }
    }

    fn act(&self) -> ActContext<F> {
        ActContext {
            noise: self.model.noise,
            key: step_key(self.model.noise.seed, self.clock.step),
        }
    }

    /// Whether a phase over a table of `n` vehicles runs on the task pool.
    fn parallel(&self, n: usize) -> bool {
        self.par
            .enabled_for(n, !self.mutual.is_empty() || self.bodies.sensed())
    }

    fn path(&self) -> SimdPath {
        self.simd.0
    }
}

/// The rows of one parallel part of a table of `rows` vehicles on `threads` threads: whole
/// chunks, about sixteen parts per thread (so that a thread that falls behind is caught up by
/// the others), at least 16 chunks.
fn part_rows(rows: usize, threads: usize) -> usize {
    let target = rows.div_ceil(16 * threads.max(1)).max(16 * LANES);
    target.div_ceil(LANES) * LANES
}

/// Runs `$body` over every table `$query` matches, with each column bound to a slice (`ref`
/// columns as `&[T]`, `mut` ones as `&mut [T]`, their change detection bypassed: every
/// vehicle's state changes every tick): the whole table at once, or, when `$parallel(rows)`,
/// in parts of whole chunks ([`part_rows`]) on the compute task pool. Part boundaries never
/// change a result: every lane is computed on its own.
macro_rules! for_each_table {
    ($query:expr, $parallel:expr, ($($col:ident: $mode:ident),+) => $body:expr) => {{
        const DENSE: &str = "vehicle components live in tables";
        let body = |$($col),+| $body;
        for item in $query.contiguous_iter_mut().expect(DENSE) {
            let ($($col),+) = item;
            $( let $col = $crate::phases::for_each_table!(@prep $mode $col); )+
            let rows = [$($col.len()),+][0];
            if !$parallel(rows) {
                body($($col),+);
                continue;
            }
            let pool = bevy_tasks::ComputeTaskPool::get();
            let part = part_rows(rows, pool.thread_num());
            $( let mut $col = $crate::phases::for_each_table!(@parts $mode $col part); )+
            pool.scope(|scope| {
                let body = &body;
                loop {
                    $( let Some($col) = $col.next() else { break }; )+
                    scope.spawn(async move { body($($col),+) });
                }
            });
        }
    }};
    (@prep ref $col:ident) => { $col };
    (@prep mut $col:ident) => {
        bevy_ecs::change_detection::ContiguousMut::bypass_change_detection_split($col).0
    };
    (@parts ref $col:ident $part:ident) => { $col.chunks($part) };
    (@parts mut $col:ident $part:ident) => { $col.chunks_mut($part) };
}
pub(crate) use for_each_table;

/// All four phases, chunk by chunk: [`PhaseMode::Fused`], in [`crate::SimSystems::Sense`].
#[expect(clippy::type_complexity, reason = "the query names every column")]
pub(crate) fn step_vehicles<F: Real, const S: usize>(
    tick: Tick<F>,
    mut query: Query<(
        &AgentId,
        &KindIndex,
        &mut Position<F>,
        &mut Heading<F>,
        &mut HeadingTrig<F>,
        &mut SensorReadings<F, S>,
        &mut WheelSpeeds<F>,
    )>,
) {
    let own = tick.own_table();
    let (sense, act) = (tick.sense(&own), tick.act());
    let (model, path, keep) = (&tick.model, tick.path(), tick.keep.0);
    for_each_table!(
        query,
        |rows| tick.parallel(rows),
        (ids: ref, kinds: ref, pos: mut, heading: mut, trig: mut, readings: mut, wheels: mut) => {
            dispatch!(path, || fused::<F, S>(
                keep, model, &sense, &act, ids, kinds, pos, heading, trig, readings, wheels
            ))
        }
    );
}

#[inline(always)]
#[expect(clippy::too_many_arguments, reason = "one argument per column")]
fn fused<F: Real, const S: usize>(
    keep: bool,
    model: &Model<F>,
    sense: &SenseContext<'_, F>,
    act: &ActContext<F>,
    ids: &[AgentId],
    kinds: &[KindIndex],
    pos: &mut [Position<F>],
    heading: &mut [Heading<F>],
    trig: &mut [HeadingTrig<F>],
    readings: &mut [SensorReadings<F, S>],
    wheels: &mut [WheelSpeeds<F>],
) {
    // The bodies a chunk's proximity sensors may see, in one buffer for the part's chunks.
    let mut near = Vec::new();
    for (k, range) in KindRuns::new(kinds) {
        let kind = &model.kinds[k];
        for_chunks!(range; ids: ref, pos: mut, heading: mut, trig: mut, readings: mut, wheels: mut; |live| {
            let by_sensor = kernels::sense::<F, S>(sense, kind, k, ids, live, pos, trig, &mut near);
            let by_motor = if kind.external {
                kernels::load_wheels(wheels)
            } else {
                kernels::act::<F, S>(act, kind, ids, &by_sensor)
            };
            if keep {
                kernels::store_readings(&by_sensor, readings);
                kernels::store_wheels(&by_motor, wheels);
            }
            kernels::integrate(act, kind, ids, &by_motor, pos, heading, trig);
            kernels::boundary(&model.bounds, pos, heading, trig);
        });
    }
}

/// Sense, on its own: [`PhaseMode::Split`], in [`crate::SimSystems::Sense`].
#[expect(clippy::type_complexity, reason = "the query names every column")]
pub(crate) fn sense_vehicles<F: Real, const S: usize>(
    tick: Tick<F>,
    mut query: Query<(
        &AgentId,
        &KindIndex,
        &Position<F>,
        &HeadingTrig<F>,
        &mut SensorReadings<F, S>,
    )>,
) {
    let own = tick.own_table();
    let sense = tick.sense(&own);
    let (model, path) = (&*tick.model, tick.path());
    for_each_table!(
        query,
        |rows| tick.parallel(rows),
        (ids: ref, kinds: ref, pos: ref, trig: ref, readings: mut) => {
            dispatch!(path, || sense_slices::<F, S>(model, &sense, ids, kinds, pos, trig, readings))
        }
    );
}

#[inline(always)]
fn sense_slices<F: Real, const S: usize>(
    model: &Model<F>,
    sense: &SenseContext<'_, F>,
    ids: &[AgentId],
    kinds: &[KindIndex],
    pos: &[Position<F>],
    trig: &[HeadingTrig<F>],
    readings: &mut [SensorReadings<F, S>],
) {
    // The bodies a chunk's proximity sensors may see, in one buffer for the part's chunks.
    let mut near = Vec::new();
    for (k, range) in KindRuns::new(kinds) {
        let kind = &model.kinds[k];
        for_chunks!(range; ids: ref, pos: ref, trig: ref, readings: mut; |live| {
            let by_sensor = kernels::sense::<F, S>(sense, kind, k, ids, live, pos, trig, &mut near);
            kernels::store_readings(&by_sensor, readings);
        });
    }
}

/// Act, on its own: [`PhaseMode::Split`], in [`crate::SimSystems::Act`].
pub(crate) fn drive_wheels<F: Real, const S: usize>(
    tick: Tick<F>,
    mut query: Query<(
        &AgentId,
        &KindIndex,
        &SensorReadings<F, S>,
        &mut WheelSpeeds<F>,
    )>,
) {
    let act = tick.act();
    let (model, path) = (&*tick.model, tick.path());
    for_each_table!(
        query,
        |rows| tick.parallel(rows),
        (ids: ref, kinds: ref, readings: ref, wheels: mut) => {
            dispatch!(path, || drive_slices::<F, S>(model, &act, ids, kinds, readings, wheels))
        }
    );
}

#[inline(always)]
fn drive_slices<F: Real, const S: usize>(
    model: &Model<F>,
    act: &ActContext<F>,
    ids: &[AgentId],
    kinds: &[KindIndex],
    readings: &[SensorReadings<F, S>],
    wheels: &mut [WheelSpeeds<F>],
) {
    for (k, range) in KindRuns::new(kinds) {
        let kind = &model.kinds[k];
        if kind.external {
            // The drives set from outside stay in the components.
            continue;
        }
        for_chunks!(range; ids: ref, readings: ref, wheels: mut; |_live| {
            let by_sensor = kernels::load_readings(readings);
            let by_motor = kernels::act::<F, S>(act, kind, ids, &by_sensor);
            kernels::store_wheels(&by_motor, wheels);
        });
    }
}

/// Integrate, on its own: [`PhaseMode::Split`], in [`crate::SimSystems::Integrate`].
#[expect(clippy::type_complexity, reason = "the query names every column")]
pub(crate) fn integrate_vehicles<F: Real>(
    tick: Tick<F>,
    mut query: Query<(
        &AgentId,
        &KindIndex,
        &WheelSpeeds<F>,
        &mut Position<F>,
        &mut Heading<F>,
        &mut HeadingTrig<F>,
    )>,
) {
    let (model, path, act) = (&*tick.model, tick.path(), tick.act());
    for_each_table!(
        query,
        |rows| tick.parallel(rows),
        (ids: ref, kinds: ref, wheels: ref, pos: mut, heading: mut, trig: mut) => {
            dispatch!(path, || integrate_slices::<F>(
                model, &act, ids, kinds, wheels, pos, heading, trig
            ))
        }
    );
}

#[inline(always)]
#[expect(clippy::too_many_arguments, reason = "one argument per column")]
fn integrate_slices<F: Real>(
    model: &Model<F>,
    act: &ActContext<F>,
    ids: &[AgentId],
    kinds: &[KindIndex],
    wheels: &[WheelSpeeds<F>],
    pos: &mut [Position<F>],
    heading: &mut [Heading<F>],
    trig: &mut [HeadingTrig<F>],
) {
    for (k, range) in KindRuns::new(kinds) {
        let kind = &model.kinds[k];
        for_chunks!(range; ids: ref, wheels: ref, pos: mut, heading: mut, trig: mut; |_live| {
            let by_motor = kernels::load_wheels(wheels);
            kernels::integrate(act, kind, ids, &by_motor, pos, heading, trig);
        });
    }
}

/// Boundary, on its own: [`PhaseMode::Split`], in [`crate::SimSystems::Boundary`].
pub(crate) fn bound_vehicles<F: Real>(
    tick: Tick<F>,
    mut query: Query<(&mut Position<F>, &mut Heading<F>, &mut HeadingTrig<F>)>,
) {
    let (model, path) = (&*tick.model, tick.path());
    for_each_table!(
        query,
        |rows| tick.parallel(rows),
        (pos: mut, heading: mut, trig: mut) => {
            dispatch!(path, || bound_slices::<F>(model, pos, heading, trig))
        }
    );
}

#[inline(always)]
fn bound_slices<F: Real>(
    model: &Model<F>,
    pos: &mut [Position<F>],
    heading: &mut [Heading<F>],
    trig: &mut [HeadingTrig<F>],
) {
    for_chunks!(0..pos.len(); pos: mut, heading: mut, trig: mut; |_live| {
        kernels::boundary(&model.bounds, pos, heading, trig);
    });
}

/// Moves every point agent one Euler step up the gradient of this step's field (every active
/// source, whatever its modality, where it is now), in [`crate::SimSystems::Integrate`].
pub(crate) fn follow_gradient<F: Real>(
    model: Res<Model<F>>,
    field: Res<ActiveField<F>>,
    mut query: Query<(&GradientFollower, &mut Position<F>)>,
) {
    let b = &model.bounds;
    let torus = b.boundary == Boundary::Torus;
    for (follower, mut p) in &mut query {
        let (mut gx, mut gy) = (F::ZERO, F::ZERO);
        for term in &field.all {
            let (mut dx, mut dy) = (p.x - term.x, p.y - term.y);
            if torus {
                dx = near_image(dx, b.size[0], b.half[0]);
                dy = near_image(dy, b.size[1], b.half[1]);
            }
            let (x, y) = term.shape.gradient(term.amplitude, dx, dy);
            gx += x;
            gy += y;
        }
        let h = F::from_f64(follower.step_size);
        p.x += h * gx;
        p.y += h * gy;
    }
}

/// The edge rule for point agents, which have positions only, in
/// [`crate::SimSystems::Boundary`].
pub(crate) fn bound_followers<F: Real>(
    model: Res<Model<F>>,
    mut query: Query<&mut Position<F>, With<GradientFollower>>,
) {
    for mut p in &mut query {
        let mut one = [*p];
        bound_positions(&model.bounds, &mut one);
        *p = one[0];
    }
}
