//! Sensing: each vehicle reads the field at its sensors.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::components::{KindIndex, Pose, SensorReadings, Vehicle};
use crate::parallel::{Parallelism, for_each_agent};
use crate::resources::{Sources, VehicleKinds, WorldBounds};

/// The world position of a body-frame point for a vehicle at `pose`.
///
/// This is the seed's affine body transform `T` applied to `(px, py, 1)`, written in the
/// order `np.dot` sums it.
#[inline]
pub fn body_to_world(pose: &Pose, body: DVec2) -> DVec2 {
    let (s, c) = pose.heading.sin_cos();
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

/// Reads the field at every sensor of every vehicle, from this tick's poses.
pub fn sense_light(
    kinds: Res<VehicleKinds>,
    sources: Res<Sources>,
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    mut query: Query<(&Pose, &KindIndex, &mut SensorReadings), With<Vehicle>>,
) {
    let (kinds, sources, bounds) = (&kinds.0, &sources.0, *bounds);
    for_each_agent!(query, *par, |(pose, kind, mut readings)| {
        let params = &kinds[kind.0 as usize];
        for (slot, sensor) in readings.0.iter_mut().zip(&params.sensors) {
            let at = body_to_world(pose, sensor.position);
            *slot = sensor.gain * field_at(sources, &bounds, at);
        }
    });
}
