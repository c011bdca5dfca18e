//! The tick's ordered system sets and the schedules built from them.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{ScheduleConfigs, ScheduleLabel, SingleThreadedExecutor};
use bevy_ecs::system::ScheduleSystem;

use crate::bodies::{
    contacts_wanted, index_bodies, index_wanted, refresh_bodies, resolve_contacts,
};
use crate::components::MAX_SENSORS;
use crate::config::SimClock;
use crate::delay::delay_readings;
use crate::extract::extract_agents;
use crate::lanes::Real;
use crate::model::{Model, refresh_model, update_field};
use crate::mutual::gather_carriers;
use crate::phases::{
    bound_followers, bound_vehicles, drive_wheels, follow_gradient, integrate_vehicles,
    phases_fused, phases_split, sense_vehicles, step_vehicles,
};

/// The phases of one tick, in the order they run, and the extraction after it.
///
/// 1. [`SimSystems::Stimuli`]: the model follows changed settings, sources move and switch
///    into this step's field, and the sources vehicles carry are gathered.
/// 2. [`SimSystems::Neighbours`]: the neighbour index ([`crate::NeighbourIndex`]) is built
///    from this tick's poses, when proximity sensors or a caller read it.
/// 3. [`SimSystems::Sense`]: every sensor reads the field at this tick's poses into
///    [`crate::SensorReadings`].
/// 4. [`SimSystems::Act`]: readings drive the wheels through the wiring into
///    [`crate::WheelSpeeds`].
/// 5. [`SimSystems::Integrate`]: wheel speeds move and turn the bodies; point agents climb
///    the gradient.
/// 6. [`SimSystems::Boundary`]: the edge rule brings agents back into the world.
/// 7. [`SimSystems::Contacts`]: overlapping bodies are pushed apart, and out of obstacles and
///    walls; then the clock ([`SimClock`]) advances.
/// 8. [`SimSystems::Extract`]: in its own schedule, run after a tick when outputs are wanted
///    ([`crate::Simulation::extract`]): copies what renderers and writers read out of the
///    world, so that they never touch it.
///
/// A system added to a set with [`crate::Simulation::add_systems`] runs after the set's own
/// systems and before the next set: one in `Sense` sees and may change this tick's readings
/// before `Act` reads them, one in `Act` may set the wheels before `Integrate` moves the
/// bodies.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SimSystems {
    /// This step's stimuli.
    Stimuli,
    /// The neighbour index is built.
    Neighbours,
    /// Sensors read the field.
    Sense,
    /// Readings drive the wheels.
    Act,
    /// Bodies move.
    Integrate,
    /// The edge rule.
    Boundary,
    /// Overlaps are resolved.
    Contacts,
    /// Copies for outputs, in the extract schedule.
    Extract,
}

impl SimSystems {
    /// Whether the set lies between the first vehicle phase and the last, so that a system in
    /// it needs the phases split.
    pub(crate) fn splits_phases(self) -> bool {
        matches!(
            self,
            SimSystems::Sense | SimSystems::Act | SimSystems::Integrate
        )
    }
}

/// The core systems of each set; systems added later run after them.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Core(pub(crate) SimSystems);

/// The clock's set, last in a tick.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Clock;

/// The label of the tick schedule.
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TickSchedule;

/// The label of the extract schedule.
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ExtractSchedule;

/// Advances the step counter: the last system of a tick.
fn advance_clock(mut clock: ResMut<SimClock>) {
    clock.step += 1;
}

/// Calls `$body` with `$S` a `const usize` equal to `$count` (0 to [`MAX_SENSORS`]).
macro_rules! with_sensor_count {
    ($count:expr, $S:ident => $body:expr) => {
        match $count {
            0 => {
                const $S: usize = 0;
                $body
            }
            1 => {
                const $S: usize = 1;
                $body
            }
            2 => {
                const $S: usize = 2;
                $body
            }
            3 => {
                const $S: usize = 3;
                $body
            }
            4 => {
                const $S: usize = 4;
                $body
            }
            5 => {
                const $S: usize = 5;
                $body
            }
            6 => {
                const $S: usize = 6;
                $body
            }
            7 => {
                const $S: usize = 7;
                $body
            }
            _ => {
                const $S: usize = 8;
                $body
            }
        }
    };
}
pub(crate) use with_sensor_count;

const _: () = assert!(MAX_SENSORS == 8, "with_sensor_count! lists 0 to 8 sensors");

fn carriers<F: Real>(model: Res<Model<F>>) -> bool {
    model.carriers
}

/// The core systems of [`SimSystems::Stimuli`], in order.
fn stimuli_systems<F: Real>() -> ScheduleConfigs<ScheduleSystem> {
    (
        refresh_model::<F>,
        refresh_bodies::<F>,
        update_field::<F>,
        gather_carriers::<F>.run_if(carriers::<F>),
    )
        .chain()
        .into_configs()
}

/// The tick schedule of precision `F` for kinds with the sensor counts `sensor_counts`: the
/// sets in order, the core systems in each, and the clock.
///
/// The systems form a chain, so the schedule runs on the single-threaded executor: the
/// parallelism lives inside each system, over vehicles. That also avoids the multi-threaded
/// executor's fixed cost, which dominates a tick of a small swarm.
pub(crate) fn tick_schedule<F: Real>(sensor_counts: &[usize]) -> Schedule {
    let mut schedule = Schedule::new(TickSchedule);
    schedule.set_executor(SingleThreadedExecutor::new());
    use SimSystems::*;
    schedule.configure_sets(
        (
            Stimuli, Neighbours, Sense, Act, Integrate, Boundary, Contacts, Clock,
        )
            .chain(),
    );
    for set in [
        Stimuli, Neighbours, Sense, Act, Integrate, Boundary, Contacts,
    ] {
        schedule.configure_sets(Core(set).in_set(set));
    }
    schedule.add_systems(stimuli_systems::<F>().in_set(Core(Stimuli)));
    schedule.add_systems(
        index_bodies::<F>
            .run_if(index_wanted::<F>)
            .in_set(Core(Neighbours)),
    );
    schedule.add_systems(
        resolve_contacts::<F>
            .run_if(contacts_wanted::<F>)
            .in_set(Core(Contacts)),
    );
    for &count in sensor_counts {
        with_sensor_count!(count, S => {
            schedule.add_systems((
                (
                    step_vehicles::<F, S>.run_if(phases_fused),
                    (sense_vehicles::<F, S>, delay_readings::<F, S>)
                        .chain()
                        .run_if(phases_split),
                )
                    .in_set(Core(Sense)),
                drive_wheels::<F, S>.run_if(phases_split).in_set(Core(Act)),
            ));
        });
    }
    schedule.add_systems((
        (
            integrate_vehicles::<F>.run_if(phases_split),
            follow_gradient::<F>,
        )
            .in_set(Core(Integrate)),
        (
            bound_vehicles::<F>.run_if(phases_split),
            bound_followers::<F>,
        )
            .in_set(Core(Boundary)),
        advance_clock.in_set(Clock),
    ));
    schedule
}

/// The extract schedule of precision `F`.
pub(crate) fn extract_schedule<F: Real>() -> Schedule {
    let mut schedule = Schedule::new(ExtractSchedule);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.configure_sets(Core(SimSystems::Extract).in_set(SimSystems::Extract));
    schedule.add_systems(extract_agents::<F>.in_set(Core(SimSystems::Extract)));
    schedule
}

/// Stimuli and sensing alone, for [`crate::Simulation::readings`]: what the sensors read in
/// the current state, the readings the next tick acts on.
pub(crate) fn sense_schedule<F: Real>(sensor_counts: &[usize]) -> Schedule {
    let mut schedule = Schedule::default();
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.add_systems(stimuli_systems::<F>().in_set(Core(SimSystems::Stimuli)));
    schedule.add_systems(
        index_bodies::<F>
            .run_if(index_wanted::<F>)
            .in_set(Core(SimSystems::Neighbours))
            .after(Core(SimSystems::Stimuli)),
    );
    for &count in sensor_counts {
        with_sensor_count!(count, S => {
            schedule.add_systems(sense_vehicles::<F, S>.after(Core(SimSystems::Neighbours)));
        });
    }
    schedule
}

/// The core systems of one set alone, split, for [`crate::Simulation::run_set`].
pub(crate) fn set_schedule<F: Real>(set: SimSystems, sensor_counts: &[usize]) -> Schedule {
    let mut schedule = Schedule::default();
    schedule.set_executor(SingleThreadedExecutor::new());
    match set {
        SimSystems::Stimuli => {
            schedule.add_systems(stimuli_systems::<F>());
        }
        SimSystems::Sense | SimSystems::Act => {
            for &count in sensor_counts {
                with_sensor_count!(count, S => match set {
                    SimSystems::Sense => schedule.add_systems(sense_vehicles::<F, S>),
                    _ => schedule.add_systems(drive_wheels::<F, S>),
                });
            }
        }
        SimSystems::Integrate => {
            schedule.add_systems((integrate_vehicles::<F>, follow_gradient::<F>));
        }
        SimSystems::Boundary => {
            schedule.add_systems((bound_vehicles::<F>, bound_followers::<F>));
        }
        SimSystems::Neighbours => {
            schedule.add_systems(index_bodies::<F>);
        }
        SimSystems::Contacts => {
            schedule.add_systems(resolve_contacts::<F>.run_if(contacts_wanted::<F>));
        }
        SimSystems::Extract => {
            schedule.add_systems(extract_agents::<F>);
        }
    }
    schedule
}
