//! Scenarios for swarm: RON text to a validated [`Scenario`] that builds a simulation.
//!
//! Loading happens in two layers. [`parse_scenario`] reads the text exactly as written into a
//! [`RawScenario`], rejecting unknown fields and reporting line, column and field path.
//! [`validate`] then checks values (finite numbers, positive sizes, counts within limits and
//! memory) and resolves kind names into [`swarm_core::VehicleParams`].
//!
//! ```
//! use std::path::Path;
//! use swarm_scenario::{Limits, parse_scenario, validate};
//!
//! let text = r#"(
//!     steps: 10,
//!     seed: 1,
//!     sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 0.1))],
//!     vehicles: [(kind: "2b", pose: (x: 0.5, y: 0.5, theta: 0.0))],
//! )"#;
//! let raw = parse_scenario(Path::new("inline.ron"), text.as_bytes()).unwrap();
//! let scenario = validate(Path::new("inline.ron"), raw, Limits::default()).unwrap();
//! let mut sim = swarm_core::Simulation::new(scenario.config.clone(), scenario.initial_state());
//! sim.run(scenario.steps());
//! assert_eq!(sim.step(), 10);
//! ```

#![forbid(unsafe_code)]

mod error;
mod kinds;
mod load;
mod locate;
mod overrides;
pub mod population;
mod raw;
mod spacing;
mod sweep;
mod validate;

pub use error::{ScenarioError, SlurmWordError, ValueError};
pub use kinds::{KIND_NAMES, KindPreset, preset};
pub use load::{
    MAX_NESTING, MAX_SCENARIO_BYTES, parse_ron, parse_scenario, read_scenario_file, to_ron,
};
pub use overrides::{Override, apply_overrides};
pub use raw::{
    RawPoint, RawPose, RawRect, RawRender, RawScenario, RawSource, RawVehicles, RawWorld,
    RenderStyle,
};
pub use sweep::{
    MAX_SWEEP_RUNS, RawParameter, RawRange, RawSlurm, RawSweep, Sweep, SweepBase, SweepOverride,
    SweepRun, SweepValue, check_slurm_word, load_sweep, parse_sweep, run_scenario,
};
pub use validate::{
    DEFAULT_MAX_VEHICLES, ESTIMATED_BYTES_PER_VEHICLE, Limits, MAX_PLACEMENT_DRAWS,
    MAX_START_AREA_FRACTION, MAX_STEPS, MAX_VEHICLE_ENTRIES, PlacementReport, Scenario, agent_rng,
    derive_seed, human_bytes, load, load_text, validate,
};
