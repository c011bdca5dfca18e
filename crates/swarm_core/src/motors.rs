//! Motor drive: readings flow through the wiring to the wheels.

use bevy_ecs::prelude::*;

use crate::components::{KindIndex, SensorReadings, Vehicle, WheelSpeeds};
use crate::parallel::{Parallelism, for_each_agent};
use crate::resources::{VehicleKinds, VehicleParams};

/// The drive of each motor for `readings`: the bias plus each connection's weighted response.
#[inline]
pub fn motor_drive(params: &VehicleParams, readings: &SensorReadings) -> WheelSpeeds {
    let mut drive = params.bias;
    for c in &params.connections {
        drive[c.motor] += c.weight * c.response.apply(readings.0[c.sensor]);
    }
    WheelSpeeds(drive)
}

/// Computes every vehicle's wheel speeds from its readings.
pub fn drive_motors(
    kinds: Res<VehicleKinds>,
    par: Res<Parallelism>,
    noise: Res<crate::resources::NoiseSettings>,
    clock: Res<crate::resources::SimClock>,
    mut query: Query<
        (
            &crate::components::AgentId,
            &SensorReadings,
            &KindIndex,
            &mut WheelSpeeds,
        ),
        With<Vehicle>,
    >,
) {
    let (kinds, noise, step) = (&kinds.0, *noise, clock.step);
    for_each_agent!(query, *par, |(id, readings, kind, mut wheels)| {
        *wheels = motor_drive(&kinds[kind.0 as usize], readings);
        if noise.motor > 0.0 {
            for (m, w) in wheels.0.iter_mut().enumerate() {
                // Channels 0..MAX_SENSORS are the sensors'.
                *w += noise.motor
                    * crate::noise::normal(noise.seed, id.0, step, (crate::MAX_SENSORS + m) as u32);
            }
        }
    });
}
