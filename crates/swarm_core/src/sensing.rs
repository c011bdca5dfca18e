//! Sensing: each vehicle reads the field at its sensors.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::components::{AgentId, HeadingTrig, KindIndex, Pose, SensorReadings, Vehicle};
use crate::field::Modality;
use crate::mutual::MutualField;
use crate::parallel::{Parallelism, for_each_agent};
use crate::resources::{
    ActiveSources, NoiseSettings, SimClock, Sources, VehicleKinds, WorldBounds,
};

/// The world position of a body-frame point for a vehicle at `pose`.
///
/// This is the seed's affine body transform `T` applied to `(px, py, 1)`, written in the
/// order `np.dot` sums it.
#[inline]
pub fn body_to_world(pose: &Pose, body: DVec2) -> DVec2 {
    body_to_world_with(pose, pose.heading.sin_cos(), body)
}

/// [`body_to_world`] with the heading's `(sin, cos)` already computed, so that a vehicle
/// with several sensors pays for them once. The arithmetic is the same.
#[inline]
pub fn body_to_world_with(pose: &Pose, (s, c): (f64, f64), body: DVec2) -> DVec2 {
    DVec2::new(
        c * body.x + (-s) * body.y + pose.position.x,
        s * body.x + c * body.y + pose.position.y,
    )
}

/// The summed field of all sources at `point`.
#[inline]
pub fn field_at(sources: &[crate::Source], bounds: &WorldBounds, point: DVec2) -> f64 {
    let mut total = 0.0;
    for src in sources {
        let d = bounds.offset(src.position, point);
        total += src.value_at_d2(d.x * d.x + d.y * d.y);
    }
    total
}

/// The summed field at `point` of the sources of one modality.
#[inline]
pub fn field_of(
    sources: &[crate::Source],
    bounds: &WorldBounds,
    point: DVec2,
    modality: Modality,
) -> f64 {
    let mut total = 0.0;
    for src in sources {
        if src.modality == modality {
            let d = bounds.offset(src.position, point);
            total += src.value_at_d2(d.x * d.x + d.y * d.y);
        }
    }
    total
}

/// Brings [`ActiveSources`] to this step: the sources that shine now, where they are now.
pub fn update_sources(
    clock: Res<SimClock>,
    sources: Res<Sources>,
    bounds: Res<WorldBounds>,
    mut active: ResMut<ActiveSources>,
) {
    let step = clock.step;
    active.0.clear();
    for src in &sources.0 {
        if !src.is_active(step) {
            continue;
        }
        let mut now = src.clone();
        if !src.is_static() {
            now.position = src.world_position_at(step, &bounds);
            now.motion = crate::field::Motion::Static;
        }
        active.0.push(now);
    }
}

/// Reads the field at every sensor of every vehicle, from this tick's poses: the sources of
/// the sensor's modality, the sources other vehicles carry, and sensor noise.
// A system takes each resource it reads as a parameter; bundling them would only hide that.
#[allow(clippy::too_many_arguments)]
pub fn sense_light(
    kinds: Res<VehicleKinds>,
    sources: Res<ActiveSources>,
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    mutual: Res<MutualField>,
    noise: Res<NoiseSettings>,
    clock: Res<SimClock>,
    mut query: Query<
        (
            &AgentId,
            &Pose,
            &HeadingTrig,
            &KindIndex,
            &mut SensorReadings,
        ),
        With<Vehicle>,
    >,
) {
    let (kinds, sources, bounds, noise) = (&kinds.0, &sources.0, *bounds, *noise);
    let (mutual, step) = ((!mutual.is_empty()).then_some(&*mutual), clock.step);
    // What each kind's own carried source adds at each of its sensors through the grid,
    // computed once per tick instead of once per sensor.
    let own = mutual.map_or_else(Vec::new, |m| m.own_table(kinds));
    for_each_agent!(query, *par, |(id, pose, trig, kind, mut readings)| {
        let params = &kinds[kind.0 as usize];
        let turn = (trig.sin, trig.cos);
        for (k, (slot, sensor)) in readings.0.iter_mut().zip(&params.sensors).enumerate() {
            let at = body_to_world_with(pose, turn, sensor.position);
            let mut value = field_of(sources, &bounds, at, sensor.modality);
            if let Some(mutual) = mutual {
                value +=
                    mutual.sample(&bounds, sensor.modality, at, id.0) - own[kind.0 as usize][k];
            }
            *slot = sensor.gain * value;
            if noise.sensor > 0.0 {
                *slot += noise.sensor * crate::noise::normal(noise.seed, id.0, step, k as u32);
            }
        }
    });
}
