//! Kinematic integration: wheel speeds move the bodies.

use bevy_ecs::prelude::*;

use crate::components::{GradientFollower, HeadingTrig, KindIndex, Pose, Vehicle, WheelSpeeds};
use crate::parallel::{Parallelism, for_each_agent};
use crate::resources::{Sources, VehicleKinds, VehicleParams, WorldBounds};

/// One Euler step of the seed's differential drive.
///
/// The heading is updated first, and the position then moves along the new heading, as the
/// seed's `updatePosition` does.
#[inline]
pub fn integrate_pose(
    params: &VehicleParams,
    wheels: &WheelSpeeds,
    pose: &mut Pose,
) -> HeadingTrig {
    let [phi_l, phi_r] = wheels.0;
    let ratio = params.wheel_radius / params.body_diameter;
    let forward = ratio * (phi_r + phi_l);
    let turn = ratio * (phi_r - phi_l);
    pose.heading += params.heading_step * turn;
    let (s, c) = pose.heading.sin_cos();
    pose.position.x += params.position_step * forward * c;
    pose.position.y += params.position_step * forward * s;
    HeadingTrig { sin: s, cos: c }
}

/// Moves every vehicle by its wheel speeds.
pub fn integrate_kinematics(
    kinds: Res<VehicleKinds>,
    par: Res<Parallelism>,
    mut query: Query<(&WheelSpeeds, &KindIndex, &mut Pose, &mut HeadingTrig), With<Vehicle>>,
) {
    let kinds = &kinds.0;
    for_each_agent!(query, *par, |(wheels, kind, mut pose, mut trig)| {
        *trig = integrate_pose(&kinds[kind.0 as usize], wheels, &mut pose);
    });
}

/// Moves every point agent one Euler step up the field's gradient.
pub fn follow_gradient(
    sources: Res<Sources>,
    bounds: Res<WorldBounds>,
    par: Res<Parallelism>,
    mut query: Query<(&GradientFollower, &mut Pose)>,
) {
    let (sources, bounds) = (&sources.0, *bounds);
    for_each_agent!(query, *par, |(follower, mut pose)| {
        let mut grad = glam::DVec2::ZERO;
        for src in sources {
            grad += src.gradient_at(bounds.offset(src.position, pose.position));
        }
        pose.position.x += follower.step_size * grad.x;
        pose.position.y += follower.step_size * grad.y;
    });
}
