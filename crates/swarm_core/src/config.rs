//! The fixed description of a simulation, as plain data: the world, the sources, the vehicle
//! kinds and the settings. [`SimConfig`] is what a scenario validates into; the simulation
//! holds its parts as resources ([`crate::WorldBounds`], [`VehicleKinds`], …) and sources as
//! entities, and derives the working-precision model from them.

use bevy_ecs::resource::Resource;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::bounds::WorldBounds;
use crate::components::{MAX_SENSORS, N_MOTORS};
use crate::field::{FieldShape, Modality, Source};
use crate::lanes::Real;
use crate::obstacles::ObstacleShape;

/// Everything that does not change while the simulation runs (unless a system of yours
/// changes it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The world rectangle and its edge rule.
    pub bounds: WorldBounds,
    /// The stimulus sources, in scenario order.
    pub sources: Sources,
    /// The vehicle kinds that [`crate::KindIndex`] points into.
    pub kinds: VehicleKinds,
    /// How carried sources are sensed.
    pub mutual: MutualSettings,
    /// Sensor and motor noise.
    pub noise: NoiseSettings,
    /// The floating-point type of the state and its arithmetic.
    #[serde(default)]
    pub precision: Precision,
    /// Vehicle contacts, obstacles and shadows.
    #[serde(default)]
    pub bodies: BodySettings,
}

impl SimConfig {
    /// Whether the `Contacts` set has work, so that a tick moves bodies after the boundary
    /// rule and counts contacts: vehicle contacts, obstacles or walls.
    pub fn resolves_bodies(&self) -> bool {
        self.bodies.contacts.is_some()
            || !self.bodies.obstacles.is_empty()
            || self.bounds.boundary == crate::Boundary::Walls
    }

    /// Whether anything of bodies is in play: [`SimConfig::resolves_bodies`], shadows, or a
    /// kind with a proximity sensor.
    pub fn has_bodies(&self) -> bool {
        self.resolves_bodies() || self.bodies.occlusion || self.kinds.any_proximity()
    }
}

/// The floating-point type the simulation state and arithmetic use.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Precision {
    /// Double precision, the seed-exact default.
    #[default]
    F64,
    /// Single precision: half the memory and twice the lanes; see the README for its error.
    F32,
}

impl Precision {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => f64::NAME,
            Precision::F32 => f32::NAME,
        }
    }
}

/// The stimulus sources, summed in this order to make the field.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sources(pub Vec<Source>);

/// The step counter: how many updates have run. The last system of a tick advances it
/// ([`crate::SimSystems::Boundary`] is followed by the clock), so systems of a tick see the
/// number of the step they compute, counted from 0.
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
    /// `height` if `s >= threshold`, else 0: a hard threshold.
    Step {
        /// The reading from which the drive is `height`.
        threshold: f64,
        /// The drive at and above the threshold.
        height: f64,
    },
}

/// How a kind's pose advances in one step, from its forward drive and its heading change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Integrator {
    /// Turn, then move along the new heading: the seed's rule.
    #[default]
    TurnThenMove,
    /// Move along the old heading, then turn: explicit Euler.
    MoveThenTurn,
    /// Along the exact circular arc of constant wheel speeds over the step: the chord of the
    /// arc, at the heading halfway through the turn; a straight line when the turn is zero.
    Arc,
}

/// How the difference of the wheel drives becomes a heading change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TurnLaw {
    /// `heading_step · (r/D) · (right − left)`, the seed's.
    #[default]
    Linear,
    /// `atan(heading_step · (r/D) · (right − left))`.
    Atan,
}

/// Bounds on each motor's drive, applied after the bias, the weighted responses and motor
/// noise are summed, and before integration. Either may be absent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorLimits {
    /// The least drive.
    pub min: Option<f64>,
    /// The greatest drive.
    pub max: Option<f64>,
}

/// One sensor on a vehicle's body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorSpec {
    /// Position in the body frame: +x forward, +y to the left.
    pub position: DVec2,
    /// The factor applied to the field value (the seed's `k1`, `k2`).
    pub gain: f64,
    /// The stimulus it responds to; unused by a proximity sensor.
    pub modality: Modality,
    /// `Some` for an infrared distance sensor, which reads bodies and obstacles instead of
    /// a field.
    #[serde(default)]
    pub proximity: Option<Proximity>,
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
    /// Bounds on each motor's drive.
    #[serde(default)]
    pub motor_limits: MotorLimits,
    /// How the pose advances.
    #[serde(default)]
    pub integrator: Integrator,
    /// How the wheels' difference turns the vehicle.
    #[serde(default)]
    pub turn: TurnLaw,
    /// The motors act on the readings of this many steps earlier (zeros before the first).
    #[serde(default)]
    pub delay: u32,
    /// Where the wheel drives come from: the wiring, or outside the simulation.
    #[serde(default)]
    pub controller: Controller,
}

/// Where a kind's wheel drives come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Controller {
    /// The kind's wiring: readings through the connections and responses, plus the bias and
    /// motor noise, within the motor limits (the default).
    #[default]
    Wiring,
    /// A controller outside the simulation: each vehicle's [`crate::WheelSpeeds`] are the
    /// drives last given to [`crate::Simulation::set_drives`] (zero until then), used as they
    /// are. The wiring, bias, motor noise and motor limits are skipped; sensing, the
    /// integrator, the turn law and heading noise are not.
    External,
}

impl VehicleParams {
    /// The radius of the vehicle's disc, `D/2`: what contacts, proximity rays and overlap
    /// measures take as its body.
    #[inline]
    pub fn body_radius(&self) -> f64 {
        0.5 * self.body_diameter
    }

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
            proximity: None,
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
            motor_limits: MotorLimits::default(),
            integrator: Integrator::TurnThenMove,
            turn: TurnLaw::Linear,
            delay: 0,
            controller: Controller::Wiring,
        }
    }

    /// Checks the structural invariants the systems rely on; [`crate::Simulation::new`]
    /// refuses kinds that fail it.
    pub fn check(&self) -> Result<(), VehicleKindError> {
        if self.sensors.len() > MAX_SENSORS {
            return Err(VehicleKindError::TooManySensors(self.sensors.len()));
        }
        for (i, c) in self.connections.iter().enumerate() {
            if c.sensor >= self.sensors.len() {
                return Err(VehicleKindError::NoSuchSensor {
                    connection: i,
                    sensor: c.sensor,
                    sensors: self.sensors.len(),
                });
            }
            if c.motor >= N_MOTORS {
                return Err(VehicleKindError::NoSuchMotor {
                    connection: i,
                    motor: c.motor,
                });
            }
        }
        Ok(())
    }
}

/// Why [`VehicleParams::check`] refused a kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VehicleKindError {
    /// More than [`MAX_SENSORS`] sensors.
    TooManySensors(usize),
    /// A connection names a sensor the kind lacks.
    NoSuchSensor {
        /// The connection's index.
        connection: usize,
        /// The sensor it names.
        sensor: usize,
        /// How many sensors the kind has.
        sensors: usize,
    },
    /// A connection names a motor other than 0 (left) and 1 (right).
    NoSuchMotor {
        /// The connection's index.
        connection: usize,
        /// The motor it names.
        motor: usize,
    },
}

impl std::fmt::Display for VehicleKindError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            VehicleKindError::TooManySensors(n) => {
                write!(f, "{n} sensors given, at most {MAX_SENSORS} are supported")
            }
            VehicleKindError::NoSuchSensor {
                connection,
                sensor,
                sensors,
            } => write!(
                f,
                "connection {connection} uses sensor {sensor} but the kind has {sensors} sensors"
            ),
            VehicleKindError::NoSuchMotor { connection, motor } => write!(
                f,
                "connection {connection} uses motor {motor} but a vehicle has {N_MOTORS} motors"
            ),
        }
    }
}

impl std::error::Error for VehicleKindError {}

/// Every vehicle kind of the simulation, indexed by [`crate::KindIndex`].
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleKinds(pub Vec<VehicleParams>);

impl VehicleKinds {
    /// Whether any kind has a proximity sensor, which reads the other vehicles' bodies.
    pub fn any_proximity(&self) -> bool {
        self.0
            .iter()
            .any(|k| k.sensors.iter().any(|s| s.proximity.is_some()))
    }
}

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

/// Sensor, motor and heading noise, drawn from per-vehicle streams keyed by the seed, the
/// vehicle's id and the step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NoiseSettings {
    /// The seed of the streams.
    pub seed: u64,
    /// The scale of the noise added to every sensor reading: the standard deviation of
    /// Gaussian noise, the half-width of uniform noise.
    pub sensor: f64,
    /// The scale of the noise added to every wheel's drive.
    pub motor: f64,
    /// The scale of the noise added to every vehicle's heading change.
    #[serde(default)]
    pub heading: f64,
    /// How the deviates are distributed.
    #[serde(default)]
    pub distribution: NoiseDistribution,
}

/// The distribution of noise deviates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NoiseDistribution {
    /// Normal, with the scale as standard deviation.
    #[default]
    Gaussian,
    /// Uniform on [−scale, scale).
    Uniform,
}

/// How vehicle bodies interact, and the obstacles of the world.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodySettings {
    /// Vehicle–vehicle contacts; `None` lets vehicles pass through each other (the seed's
    /// world).
    #[serde(default)]
    pub contacts: Option<ContactSettings>,
    /// The static obstacles, in id order.
    #[serde(default)]
    pub obstacles: Vec<ObstacleShape>,
    /// Whether obstacles cast shadows: a sensor of a field only senses a source when no
    /// obstacle cuts the segment from the sensor to the source.
    #[serde(default)]
    pub occlusion: bool,
}

/// Settings of vehicle–vehicle contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContactSettings {
    /// Rounds of overlap resolution per step.
    pub iterations: u32,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings { iterations: 4 }
    }
}

/// An infrared distance sensor: it reads how near the first obstacle, wall or other
/// vehicle's body is along a ray from the sensor.
///
/// The reading is `1 − t / range` for a hit at distance `t` along the ray (1 at contact),
/// and 0 when nothing is within `range`; the sensor's gain multiplies it, as for any sensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Proximity {
    /// The ray's direction in the body frame, radians counter-clockwise from forward.
    pub direction: f64,
    /// How far the sensor sees, positive.
    pub range: f64,
}
