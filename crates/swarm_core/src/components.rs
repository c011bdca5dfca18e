//! Components: the per-agent data the systems read and write.

use bevy_ecs::component::Component;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// The most sensors one vehicle kind may carry.
///
/// Readings live inline in [`SensorReadings`], so this bounds the component's size.
pub const MAX_SENSORS: usize = 4;

/// The number of motors (wheels) of a differential-drive vehicle: left, then right.
pub const N_MOTORS: usize = 2;

/// A stable agent index: its position in scenario order, starting at 0.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct AgentId(pub u32);

/// Where an agent is and where it faces.
///
/// `heading` is in radians, counter-clockwise from +x, and is never reduced to a range:
/// the seed lets it grow without bound and so do we.
#[derive(Component, Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose {
    /// Position in world units.
    pub position: DVec2,
    /// Heading in radians, counter-clockwise from +x.
    pub heading: f64,
}

/// Which entry of [`crate::VehicleKinds`] describes this vehicle's body and wiring.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct KindIndex(pub u16);

/// The latest stimulus reading of each sensor, already multiplied by the sensor's gain.
///
/// Only the first `sensors.len()` entries of the vehicle's kind are meaningful.
#[derive(Component, Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorReadings(pub [f64; MAX_SENSORS]);

/// The drive of each motor (left, right), computed from the readings through the wiring.
#[derive(Component, Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelSpeeds(pub [f64; N_MOTORS]);

/// The sine and cosine of a vehicle's heading, kept beside it so that sensing reuses the
/// values the last integration computed instead of calling `sin_cos` again. Always equal to
/// `pose.heading.sin_cos()`; it is derived state, rebuilt from the pose on restore.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct HeadingTrig {
    /// `sin(heading)`.
    pub sin: f64,
    /// `cos(heading)`.
    pub cos: f64,
}

impl HeadingTrig {
    /// The values for `heading`.
    #[inline]
    pub fn of(heading: f64) -> Self {
        let (sin, cos) = heading.sin_cos();
        HeadingTrig { sin, cos }
    }
}

/// A differential-drive Braitenberg vehicle: sensors wired to two wheels.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct Vehicle;

/// A point agent that climbs the stimulus gradient: `p' = p + step_size * grad P(p)`.
///
/// This is the seed's first program, generalised to two dimensions.
#[derive(Component, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GradientFollower {
    /// The Euler step `h` of the update.
    pub step_size: f64,
}
