//! Resources: world-wide data shared by all agents.

use bevy_ecs::resource::Resource;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::components::{MAX_SENSORS, N_MOTORS};
use crate::field::{FieldShape, Modality, Source};
use crate::wrap::Boundary;

/// The world rectangle and what happens at its edges.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldBounds {
    /// The lower-left corner.
    pub min: DVec2,
    /// The upper-right corner.
    pub max: DVec2,
    /// The edge rule.
    pub boundary: Boundary,
}

impl WorldBounds {
    /// The rectangle's width and height.
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }

    /// The offset from `from` to `to`, as the boundary sees it.
    ///
    /// On a torus this is the minimum image; elsewhere it is the plain difference.
    #[inline]
    pub fn offset(&self, from: DVec2, to: DVec2) -> DVec2 {
        let d = to - from;
        match self.boundary {
            Boundary::Torus => {
                let size = self.size();
                DVec2::new(min_image(d.x, size.x), min_image(d.y, size.y))
            }
            _ => d,
        }
    }
}

/// The offset `d` folded to the nearest periodic image: the torus's minimum-image convention.
///
/// Ties round to even; they cannot occur for points inside the world, where |d| < period.
#[inline(always)]
pub(crate) fn min_image<F: crate::lanes::Real>(d: F, period: F) -> F {
    let folded = d - period * (d / period).round_even();
    if d.abs() <= F::from_f64(0.5) * period {
        d
    } else {
        folded
    }
}

/// The stimulus sources, summed to make the field.
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sources(pub Vec<Source>);

/// The step counter: how many updates have run.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimClock {
    /// Updates completed so far.
    pub step: u64,
}

/// How a sensor's reading is turned into motor drive along one connection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Response {
    /// `s`: the drive follows the reading (excitatory).
    Linear,
    /// `max(level - s, 0)`: the stronger the reading, the weaker the drive.
    Inhibitory {
        /// The drive at zero stimulus.
        level: f64,
    },
    /// `1 / (1 + exp(-slope * (s - threshold)))`: a soft threshold.
    Sigmoid {
        /// The reading at which the drive is half of its maximum.
        threshold: f64,
        /// How sharp the threshold is.
        slope: f64,
    },
    /// `exp(-((s - center) / width)^2)`: strongest at a preferred reading.
    Peaked {
        /// The preferred reading.
        center: f64,
        /// How wide the preference is.
        width: f64,
    },
}

impl Response {
    /// Applies the response to reading `s`.
    #[inline]
    pub fn apply(&self, s: f64) -> f64 {
        match *self {
            Response::Linear => s,
            Response::Inhibitory { level } => (level - s).max(0.0),
            Response::Sigmoid { threshold, slope } => {
                1.0 / (1.0 + (-slope * (s - threshold)).exp())
            }
            Response::Peaked { center, width } => {
                let z = (s - center) / width;
                (-(z * z)).exp()
            }
        }
    }
}

/// One sensor on a vehicle's body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorSpec {
    /// Position in the body frame: +x forward, +y to the left.
    pub position: DVec2,
    /// The factor applied to the field value (the seed's `k1`, `k2`).
    pub gain: f64,
    /// The stimulus it responds to.
    pub modality: Modality,
}

/// A source a vehicle carries, centred on its body, which every other vehicle senses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Emission {
    /// The field's value at the vehicle.
    pub amplitude: f64,
    /// How it falls off.
    pub shape: FieldShape,
    /// What it is.
    pub modality: Modality,
}

/// One sensor-to-motor connection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Connection {
    /// The sensor's index in [`VehicleParams::sensors`].
    pub sensor: usize,
    /// The motor: 0 is the left wheel, 1 the right.
    pub motor: usize,
    /// The signed gain of the connection.
    pub weight: f64,
    /// The response applied to the reading before the weight.
    pub response: Response,
}

/// The body and wiring of one vehicle kind, shared by every vehicle of that kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// The kind's name, as scenarios spell it (`"2a"`, `"2b"`, …).
    pub name: String,
    /// The sensors, at most [`MAX_SENSORS`].
    pub sensors: Vec<SensorSpec>,
    /// The connections from sensors to motors.
    pub connections: Vec<Connection>,
    /// A constant drive added to each motor.
    pub bias: [f64; N_MOTORS],
    /// The wheel radius `r`.
    pub wheel_radius: f64,
    /// The body diameter `D`, which is also the axle length.
    pub body_diameter: f64,
    /// The seed's `pstep`: position change per unit of forward speed.
    pub position_step: f64,
    /// The seed's `ostep`: heading change per unit of turning rate.
    pub heading_step: f64,
    /// A source the vehicle carries, if any.
    pub carries: Option<Emission>,
}

impl VehicleParams {
    /// A vehicle with the seed's body: `r = 0.05`, `D = 0.1`, `pstep = 0.005`, `ostep = 4`,
    /// two sensors of gain 10 at `r·(cos ±π/4, sin ±π/4)`, and no connections yet.
    pub fn seed_body(name: &str) -> Self {
        let scale = 0.05;
        let r = 1.0 * scale;
        let quarter = std::f64::consts::PI / 4.0;
        let sensor = |angle: f64| SensorSpec {
            position: DVec2::new(r * angle.cos(), r * angle.sin()),
            gain: 10.0,
            modality: Modality::Light,
        };
        VehicleParams {
            name: name.to_string(),
            sensors: vec![sensor(quarter), sensor(-quarter)],
            connections: Vec::new(),
            bias: [0.0; N_MOTORS],
            wheel_radius: r,
            body_diameter: 2.0 * scale,
            position_step: 0.005,
            heading_step: 4.0,
            carries: None,
        }
    }

    /// Checks the structural invariants the systems rely on.
    pub fn check(&self) -> Result<(), String> {
        if self.sensors.len() > MAX_SENSORS {
            return Err(format!(
                "{} sensors given, at most {MAX_SENSORS} are supported",
                self.sensors.len()
            ));
        }
        for (i, c) in self.connections.iter().enumerate() {
            if c.sensor >= self.sensors.len() {
                return Err(format!(
                    "connection {i} uses sensor {} but the kind has {} sensors",
                    c.sensor,
                    self.sensors.len()
                ));
            }
            if c.motor >= N_MOTORS {
                return Err(format!(
                    "connection {i} uses motor {} but a vehicle has {N_MOTORS} motors",
                    c.motor
                ));
            }
        }
        Ok(())
    }
}

/// Every vehicle kind of the simulation, indexed by [`crate::KindIndex`].
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleKinds(pub Vec<VehicleParams>);

/// The sources as they are during the current step: only the active ones, at their current
/// positions. Rebuilt from [`Sources`] at the start of every tick.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct ActiveSources(pub Vec<Source>);

/// How vehicles sense the sources other vehicles carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MutualMethod {
    /// The grid for Gaussian emissions on a bounded world with more than
    /// [`crate::GRID_THRESHOLD`] emitters, the exact sum otherwise.
    #[default]
    Auto,
    /// The exact sum over every emitter: O(N²).
    Exact,
    /// Splat onto a grid, blur with the kernel, interpolate: O(N) plus the grid.
    Grid,
}

/// Settings of mutual sensing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MutualSettings {
    /// The method.
    pub method: MutualMethod,
    /// The grid's cell size; a sixth of the kernel's standard deviation by default.
    pub cell: Option<f64>,
}

/// Sensor and motor noise: Gaussian, with these standard deviations, drawn from per-vehicle
/// streams keyed by the seed, the vehicle's id and the step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NoiseSettings {
    /// The seed of the streams.
    pub seed: u64,
    /// Standard deviation added to every sensor reading.
    pub sensor: f64,
    /// Standard deviation added to every wheel speed.
    pub motor: f64,
}
