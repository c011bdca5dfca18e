//! The tick schedule and its ordered system sets.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::kinematics::{follow_gradient, integrate_kinematics};
use crate::motors::drive_motors;
use crate::mutual::rebuild_mutual_field;
use crate::sensing::{sense_light, update_sources};
use crate::wrap::wrap_positions;

/// The phases of one tick, in the order they run.
///
/// 0. [`SimSystems::Stimuli`]: sources move and switch; carried sources are gathered.
/// 1. [`SimSystems::Sense`]: sensors read the field from the poses of this tick.
/// 2. [`SimSystems::Act`]: readings drive the motors through the wiring.
/// 3. [`SimSystems::Integrate`]: wheel speeds move the bodies; point agents climb the gradient.
/// 4. [`SimSystems::Wrap`]: the boundary rule brings agents back into the world.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// The stimuli of this step: [`update_sources`] and [`rebuild_mutual_field`].
    Stimuli,
    /// Sensors read the field: [`sense_light`].
    Sense,
    /// Motors are driven from the readings: [`drive_motors`].
    Act,
    /// Poses advance: [`integrate_kinematics`] and [`follow_gradient`].
    Integrate,
    /// The boundary rule runs: [`wrap_positions`].
    Wrap,
}

/// Builds the schedule of one tick.
///
/// The systems form a chain, so the schedule runs on the single-threaded executor: the
/// parallelism lives inside each system, over agents. That also avoids the multi-threaded
/// executor's fixed cost, which dominates a tick of a small swarm.
pub fn build_schedule() -> Schedule {
    let mut schedule = Schedule::default();
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.configure_sets(
        (
            SimSystems::Stimuli,
            SimSystems::Sense,
            SimSystems::Act,
            SimSystems::Integrate,
            SimSystems::Wrap,
        )
            .chain(),
    );
    schedule.add_systems((
        (update_sources, rebuild_mutual_field).in_set(SimSystems::Stimuli),
        sense_light.in_set(SimSystems::Sense),
        drive_motors.in_set(SimSystems::Act),
        (integrate_kinematics, follow_gradient).in_set(SimSystems::Integrate),
        wrap_positions.in_set(SimSystems::Wrap),
    ));
    schedule
}
