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
    mut query: Query<(&SensorReadings, &KindIndex, &mut WheelSpeeds), With<Vehicle>>,
) {
    let kinds = &kinds.0;
    for_each_agent!(query, *par, |(readings, kind, mut wheels)| {
        *wheels = motor_drive(&kinds[kind.0 as usize], readings);
    });
}
