//! The vehicle kinds a scenario can name, as presets of the general description.

use swarm_core::{Connection, GradientFollower, Response, VehicleParams};

/// What a kind name stands for.
#[derive(Clone, Debug, PartialEq)]
pub enum KindPreset {
    /// A differential-drive vehicle.
    Vehicle(VehicleParams),
    /// A point agent climbing the gradient.
    Gradient(GradientFollower),
}

/// The kind names scenarios may use.
pub const KIND_NAMES: &[&str] = &["2a", "2b", "gradient"];

/// The preset for `name`, or `None` for an unknown name.
///
/// - `"2a"` (fear): each sensor excites the wheel on its own side, so the vehicle turns away
///   from the stimulus and flees it.
/// - `"2b"` (aggression): each sensor excites the opposite wheel, so the vehicle turns toward
///   the stimulus and charges it.
/// - `"gradient"`: the seed's point agent, `p' = p + 0.01 * grad P(p)`.
pub fn preset(name: &str) -> Option<KindPreset> {
    let linear = |sensor, motor| Connection {
        sensor,
        motor,
        weight: 1.0,
        response: Response::Linear,
    };
    match name {
        "2a" => {
            let mut params = VehicleParams::seed_body("2a");
            params.connections = vec![linear(0, 0), linear(1, 1)];
            Some(KindPreset::Vehicle(params))
        }
        "2b" => {
            let mut params = VehicleParams::seed_body("2b");
            params.connections = vec![linear(1, 0), linear(0, 1)];
            Some(KindPreset::Vehicle(params))
        }
        "gradient" => Some(KindPreset::Gradient(GradientFollower { step_size: 0.01 })),
        _ => None,
    }
}
