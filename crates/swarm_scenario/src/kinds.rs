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
pub const KIND_NAMES: &[&str] = &["1", "2a", "2b", "3a", "3b", "4a", "4b", "gradient"];

/// The reading at which an inhibited wheel stops: a sensor of gain 10 at a source of
/// amplitude 1, so 3a comes to rest at such a source.
pub const INHIBITION_LEVEL: f64 = 10.0;

/// The preferred reading of 4a, and its width: the reading 0.72 from a seed source.
pub const PEAK_READING: f64 = 9.5;
/// The width of 4a's preference.
pub const PEAK_WIDTH: f64 = 1.0;
/// The threshold of 4b: it ignores readings below it.
pub const THRESHOLD_READING: f64 = 9.5;
/// How sharp 4b's threshold is.
pub const THRESHOLD_SLOPE: f64 = 20.0;
/// 4b's constant forward drive, so it moves when it ignores the stimulus.
pub const THRESHOLD_BIAS: f64 = 0.5;

/// The preset for `name`, or `None` for an unknown name.
///
/// - `"2a"` (fear): each sensor excites the wheel on its own side, so the vehicle turns away
///   from the stimulus and flees it.
/// - `"2b"` (aggression): each sensor excites the opposite wheel, so the vehicle turns toward
///   the stimulus and charges it.
/// - `"1"` (getting around): one sensor on the nose drives both wheels, so the vehicle goes
///   straight on, faster where the stimulus is stronger.
/// - `"3a"` (love): ipsilateral and inhibitory, `φ = max(10 − s, 0)`: it turns toward the
///   stimulus and slows, coming to rest at the source, facing it.
/// - `"3b"` (explorer): crossed and inhibitory: it turns away and heads out, speeding up.
/// - `"4a"`: crossed with a peaked response `exp(−((s − 9.5)/1)²)`: drawn in from weak
///   stimulus and pushed out from strong, it circles the source where `s = 9.5`.
/// - `"4b"`: crossed with a threshold `1/(1 + exp(−20 (s − 9.5)))` and a bias of 0.5: below
///   the threshold it ignores the stimulus and goes straight; above it, it charges.
/// - `"gradient"`: the seed's point agent, `p' = p + 0.01 * grad P(p)`.
pub fn preset(name: &str) -> Option<KindPreset> {
    let linear = |sensor, motor| Connection {
        sensor,
        motor,
        weight: 1.0,
        response: Response::Linear,
    };
    let with = |sensor, motor, response| Connection {
        sensor,
        motor,
        weight: 1.0,
        response,
    };
    let inhibit = Response::Inhibitory {
        level: INHIBITION_LEVEL,
    };
    let peaked = Response::Peaked {
        center: PEAK_READING,
        width: PEAK_WIDTH,
    };
    let threshold = Response::Sigmoid {
        threshold: THRESHOLD_READING,
        slope: THRESHOLD_SLOPE,
    };
    let vehicle = |name: &str, connections: Vec<Connection>| {
        let mut params = VehicleParams::seed_body(name);
        params.connections = connections;
        Some(KindPreset::Vehicle(params))
    };
    match name {
        "1" => {
            let mut params = VehicleParams::seed_body("1");
            params.sensors.truncate(1);
            params.sensors[0].position = glam::DVec2::new(params.wheel_radius, 0.0);
            params.connections = vec![linear(0, 0), linear(0, 1)];
            Some(KindPreset::Vehicle(params))
        }
        "3a" => vehicle("3a", vec![with(0, 0, inhibit), with(1, 1, inhibit)]),
        "3b" => vehicle("3b", vec![with(1, 0, inhibit), with(0, 1, inhibit)]),
        "4a" => vehicle("4a", vec![with(1, 0, peaked), with(0, 1, peaked)]),
        "4b" => {
            let mut params = VehicleParams::seed_body("4b");
            params.connections = vec![with(1, 0, threshold), with(0, 1, threshold)];
            params.bias = [THRESHOLD_BIAS; 2];
            Some(KindPreset::Vehicle(params))
        }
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
