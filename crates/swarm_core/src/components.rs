//! Components: the per-entity data the systems read and write.
//!
//! Every vehicle is an entity with [`AgentId`], [`KindIndex`], [`Position`], [`Heading`],
//! [`HeadingTrig`], [`SensorReadings`] and [`WheelSpeeds`]; a point agent has [`AgentId`],
//! [`Position`] and [`GradientFollower`]; every stimulus source is an entity with
//! [`SourceId`], [`SourceField`], [`crate::Modality`], [`crate::Motion`] and, when it is
//! switched, [`ActiveWindow`].
//!
//! State is generic over the working precision `F` ([`Real`]: `f64` or `f32`), and each
//! component is at most two numbers, so that bevy's table columns hand the kernels slices they
//! can vectorise (a column of one five-field struct runs about half as fast).

use bevy_ecs::component::Component;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::field::FieldShape;
use crate::lanes::Real;

/// The most sensors one vehicle kind may carry.
pub const MAX_SENSORS: usize = 8;

/// The number of motors (wheels) of a differential-drive vehicle: left, then right.
pub const N_MOTORS: usize = 2;

/// A stable agent identifier: for the agents a scenario places, their index in scenario order
/// (groups expanded in order); agents spawned later get the next unused number. Never reused.
#[derive(
    Component,
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
)]
pub struct AgentId(pub u32);

/// Which entry of [`crate::VehicleKinds`] describes this vehicle's body and wiring.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct KindIndex(pub u16);

/// Where an agent is, in world units.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Position<F: Real> {
    /// x, world units, +x to the right.
    pub x: F,
    /// y, world units, +y up.
    pub y: F,
}

impl<F: Real> Default for Position<F> {
    fn default() -> Self {
        Position {
            x: F::ZERO,
            y: F::ZERO,
        }
    }
}

/// Where a vehicle faces: radians, counter-clockwise from +x, never reduced to a range (the
/// seed lets it grow without bound and so do we).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Heading<F: Real>(pub F);

impl<F: Real> Default for Heading<F> {
    fn default() -> Self {
        Heading(F::ZERO)
    }
}

/// The sine and cosine of a vehicle's [`Heading`], kept beside it so that sensing reuses the
/// values the last integration computed instead of calling `sin_cos` again. Always
/// `F::sin_cos(heading)`; derived state, rebuilt from the heading on restore.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct HeadingTrig<F: Real> {
    /// `sin(heading)`.
    pub sin: F,
    /// `cos(heading)`.
    pub cos: F,
}

impl<F: Real> HeadingTrig<F> {
    /// The values for `heading`, by the same function the integration uses.
    #[inline]
    pub fn of(heading: F) -> Self {
        let (sin, cos) = F::sin_cos(heading);
        HeadingTrig { sin, cos }
    }
}

impl<F: Real> Default for HeadingTrig<F> {
    fn default() -> Self {
        HeadingTrig {
            sin: F::ZERO,
            cos: F::ONE,
        }
    }
}

/// What each of a vehicle's `S` sensors read this tick, gains applied and sensor noise added,
/// written by [`crate::SimSystems::Sense`] and read by [`crate::SimSystems::Act`].
///
/// The length is the kind's sensor count, so a two-sensor vehicle stores two numbers: a system
/// of your own that reads or changes readings names `S` (most kinds have 2). The component is
/// written every tick whenever something can read it ([`crate::KeepSignals`]: a system of
/// yours is scheduled, or [`crate::Simulation::keep_signals`]).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SensorReadings<F: Real, const S: usize>(pub [F; S]);

impl<F: Real, const S: usize> Default for SensorReadings<F, S> {
    fn default() -> Self {
        SensorReadings([F::ZERO; S])
    }
}

/// The drive of each motor (left, right) this tick, from the readings through the wiring plus
/// motor noise, written by [`crate::SimSystems::Act`] and read by
/// [`crate::SimSystems::Integrate`] (kept as [`SensorReadings`] are).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct WheelSpeeds<F: Real>(pub [F; N_MOTORS]);

impl<F: Real> Default for WheelSpeeds<F> {
    fn default() -> Self {
        WheelSpeeds([F::ZERO; N_MOTORS])
    }
}

/// A point agent that climbs the stimulus gradient: `p' = p + step_size * grad P(p)`.
///
/// This is the seed's first program, generalised to two dimensions.
#[derive(Component, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GradientFollower {
    /// The Euler step `h` of the update.
    pub step_size: f64,
}

/// A source's place in scenario order, which fixes the order in which the field sums it.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SourceId(pub u32);

/// A source's field: where it sits at step 0, its value there and how it falls off.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SourceField {
    /// Where the source sits at step 0 (it may move, see [`crate::Motion`]).
    pub position: DVec2,
    /// The field's value at the source.
    pub amplitude: f64,
    /// How the field falls off with distance.
    pub shape: FieldShape,
}

/// The steps `[from, until)` during which a source shines; a source without one always does.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActiveWindow {
    /// The first step it shines.
    pub from: u64,
    /// The first step it no longer shines.
    pub until: u64,
}

/// Where an agent is and where it faces, as plain `f64` data: what snapshots, outputs and
/// renderers see, whatever the working precision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose {
    /// Position in world units.
    pub position: DVec2,
    /// Heading in radians, counter-clockwise from +x (0 for point agents).
    pub heading: f64,
}

/// What an agent is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum AgentBody {
    /// A differential-drive vehicle of the given kind.
    Vehicle(KindIndex),
    /// A point agent climbing the gradient.
    Gradient(GradientFollower),
}

/// The id the next spawned agent gets.
#[derive(bevy_ecs::resource::Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NextAgentId(pub u32);
