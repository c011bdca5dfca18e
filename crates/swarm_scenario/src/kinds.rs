//! The vehicle kinds a scenario can name, as presets of the general description.

use swarm_core::{
    Connection, GradientFollower, Modality, Proximity, Response, SensorSpec, VehicleParams,
};

/// What a kind name stands for.
#[derive(Clone, Debug, PartialEq)]
pub enum KindPreset {
    /// A differential-drive vehicle.
    Vehicle(VehicleParams),
    /// A point agent climbing the gradient.
    Gradient(GradientFollower),
}

/// The kind names scenarios may use.
pub const KIND_NAMES: &[&str] = &[
    "1", "2a", "2b", "3a", "3b", "4a", "4b", "avoider", "gradient",
];

/// The directions of the avoider's eight infrared sensors, radians from forward: two ahead,
/// two at the front corners, two at the sides and two behind, in the layout of an e-puck's.
pub const AVOIDER_DIRECTIONS: [f64; 8] = [0.3, 0.8, 1.57, 2.64, -2.64, -1.57, -0.8, -0.3];

/// How far the avoider's sensors see: one body diameter.
pub const AVOIDER_RANGE: f64 = 0.1;

/// The avoider's forward drive on each wheel.
pub const AVOIDER_BIAS: f64 = 1.0;

/// How strongly each of the avoider's sensors, in [`AVOIDER_DIRECTIONS`] order, speeds the
/// wheel on its own side (and slows the other by as much): a near body ahead on the left
/// speeds the left wheel and turns the vehicle right, away from it.
pub const AVOIDER_WEIGHTS: [f64; 8] = [1.0, 0.8, 0.6, 0.0, 0.0, 0.6, 0.8, 1.0];

/// How much a body straight ahead slows both wheels, from the two front sensors.
pub const AVOIDER_BRAKE: f64 = 0.5;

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
/// - `"avoider"`: an obstacle avoider in the manner of the e-puck's Braitenberg controller:
///   eight infrared sensors round the seed's body (`AVOIDER_DIRECTIONS`, range
///   `AVOIDER_RANGE`), each weighted straight onto the wheels (`AVOIDER_WEIGHTS`,
///   `AVOIDER_BRAKE`) over a forward bias (`AVOIDER_BIAS`): it drives straight on and turns
///   away from whatever comes near.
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
        "avoider" => Some(KindPreset::Vehicle(avoider())),
        "gradient" => Some(KindPreset::Gradient(GradientFollower { step_size: 0.01 })),
        _ => None,
    }
}

/// The `"avoider"` preset.
fn avoider() -> VehicleParams {
    let mut params = VehicleParams::seed_body("avoider");
    let r = params.body_radius();
    params.sensors = AVOIDER_DIRECTIONS
        .iter()
        .map(|&direction| SensorSpec {
            position: glam::DVec2::new(r * direction.cos(), r * direction.sin()),
            gain: 1.0,
            modality: Modality::Light,
            proximity: Some(Proximity {
                direction,
                range: AVOIDER_RANGE,
            }),
        })
        .collect();
    let weight = |sensor, motor, weight| Connection {
        sensor,
        motor,
        weight,
        response: Response::Linear,
    };
    params.connections.clear();
    for (i, (&direction, &w)) in AVOIDER_DIRECTIONS.iter().zip(&AVOIDER_WEIGHTS).enumerate() {
        if w == 0.0 {
            continue;
        }
        // A sensor on the left (direction > 0) speeds the left wheel (0), slows the right.
        let (own, other) = if direction > 0.0 { (0, 1) } else { (1, 0) };
        params.connections.push(weight(i, own, w));
        params.connections.push(weight(i, other, -w));
    }
    for front in [0, 7] {
        params.connections.push(weight(front, 0, -AVOIDER_BRAKE));
        params.connections.push(weight(front, 1, -AVOIDER_BRAKE));
    }
    params.bias = [AVOIDER_BIAS; 2];
    params
}
