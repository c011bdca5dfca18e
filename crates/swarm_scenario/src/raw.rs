//! The scenario exactly as written in RON, before validation.
//!
//! Every struct rejects unknown fields. Optional fields may be written without `Some(…)`.

use serde::{Deserialize, Serialize};
use swarm_core::{
    Boundary, Controller, FieldShape, Integrator, Modality, MutualMethod, NoiseDistribution,
    Precision, Response, TurnLaw,
};

/// A scenario file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// The number of updates to run.
    pub steps: u64,
    /// The seed from which all randomness derives.
    pub seed: u64,
    /// The world rectangle and its edge rule; the seed's 2 × 2 world by default.
    #[serde(default)]
    pub world: RawWorld,
    /// The stimulus sources.
    #[serde(default)]
    pub sources: Vec<RawSource>,
    /// Vehicle kinds spelled out in full, usable by name beside the presets.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kinds: Vec<RawKind>,
    /// The agents: single vehicles with a pose, or groups with a count.
    pub vehicles: Vec<RawVehicles>,
    /// How vehicles sense the sources other vehicles carry.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mutual: Option<RawMutual>,
    /// Sensor and motor noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<RawNoise>,
    /// How frames of this scenario are drawn, unless command-line flags say otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub render: Option<RawRender>,
    /// `F64` (the default, seed-exact) or `F32`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<Precision>,
    /// Vehicle–vehicle contacts, `contacts: (iterations: 4)`; without it vehicles pass
    /// through each other, as in the seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<RawContacts>,
    /// Static obstacles, which no vehicle enters.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<RawObstacle>,
    /// Whether obstacles cast shadows: a field sensor senses a source only when no obstacle
    /// cuts the segment between them.
    #[serde(default, skip_serializing_if = "is_false")]
    pub occlusion: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Vehicle–vehicle contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawContacts {
    /// Rounds of overlap resolution per step (4 by default, 1 to 64).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Whether bodies may start overlapping. By default (`false`) a group draws each vehicle's
    /// position again, up to [`crate::MAX_PLACEMENT_DRAWS`] times, while its body would
    /// overlap one placed before it (or, under `Walls`, cross a wall); a vehicle that finds no
    /// such spot starts overlapping at its first draw clear of the obstacles, and `swarm run`
    /// counts them in a warning. Single vehicles whose bodies overlap are refused, and so are
    /// groups whose bodies would cover more than [`crate::MAX_START_AREA_FRACTION`] of their
    /// region. `true` places them as without contacts, for workloads that start packed on
    /// purpose.
    #[serde(default, skip_serializing_if = "is_false")]
    pub overlapping_start: bool,
}

/// A static obstacle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawObstacle {
    /// A disc: `Circle(center: (x: 1, y: 1), radius: 0.2)`.
    Circle {
        /// Its centre.
        center: RawPoint,
        /// Its radius.
        radius: f64,
    },
    /// An axis-aligned box by its corners: `Box(min: (x: 0, y: 0), max: (x: 1, y: 0.5))`.
    Box {
        /// The lower-left corner.
        min: RawPoint,
        /// The upper-right corner.
        max: RawPoint,
    },
    /// A rectangle by its centre and full size, turned by `angle` radians counter-clockwise
    /// (0 by default).
    Rect {
        /// Its centre.
        center: RawPoint,
        /// Its width (x) and height (y).
        size: RawPoint,
        /// Its rotation.
        #[serde(default)]
        angle: f64,
    },
    /// A thin wall between two points.
    Segment {
        /// One end.
        a: RawPoint,
        /// The other end.
        b: RawPoint,
    },
    /// A closed simple polygon through its corners in order.
    Polygon {
        /// The corners.
        points: Vec<RawPoint>,
    },
}

/// A point in world units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPoint {
    /// The x coordinate.
    pub x: f64,
    /// The y coordinate.
    pub y: f64,
}

/// A pose: position and heading in radians, counter-clockwise from +x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPose {
    /// The x coordinate.
    pub x: f64,
    /// The y coordinate.
    pub y: f64,
    /// The heading in radians.
    pub theta: f64,
}

/// The world rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWorld {
    /// The lower-left corner.
    pub min: RawPoint,
    /// The upper-right corner.
    pub max: RawPoint,
    /// The edge rule.
    #[serde(default)]
    pub boundary: Boundary,
}

impl Default for RawWorld {
    fn default() -> Self {
        RawWorld {
            min: RawPoint { x: 0.0, y: 0.0 },
            max: RawPoint { x: 2.0, y: 2.0 },
            boundary: Boundary::SeedJump,
        }
    }
}

/// A stimulus source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSource {
    /// Where the source sits.
    pub position: RawPoint,
    /// The field's value at the source; 1 by default.
    #[serde(default = "one")]
    pub amplitude: f64,
    /// The field's shape.
    pub field: FieldShape,
    /// The stimulus; light by default.
    #[serde(default, skip_serializing_if = "is_light")]
    pub modality: Modality,
    /// How the source moves; it stays put by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<RawMotion>,
    /// The steps during which it shines; always by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active: Option<RawWindow>,
}

fn is_light(m: &Modality) -> bool {
    *m == Modality::Light
}

/// How a source moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawMotion {
    /// Straight on, `velocity` world units per step.
    Linear {
        /// The velocity.
        velocity: RawPoint,
    },
    /// Round `centre` at `radius`, once every `period` steps, from angle `phase`.
    Orbit {
        /// The centre.
        centre: RawPoint,
        /// The radius.
        radius: f64,
        /// Steps per revolution.
        period: f64,
        /// The angle at step 0, in radians.
        #[serde(default)]
        phase: f64,
    },
    /// Through `points` in turn at `speed` units per step; round again when `looped`.
    Waypoints {
        /// The points.
        points: Vec<RawPoint>,
        /// Distance per step.
        speed: f64,
        /// Go back to the start and round again.
        #[serde(default)]
        looped: bool,
    },
}

/// Steps `[from, until)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWindow {
    /// The first step it shines (0 by default).
    #[serde(default)]
    pub from: u64,
    /// The first step it no longer shines (never by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<u64>,
}

/// A sensor of a kind spelled out in full.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    /// Position in the body frame: +x forward, +y left.
    pub position: RawPoint,
    /// The gain: required (presets use the seed's 10); `Option` only so that leaving it out
    /// is reported with the field's path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// The stimulus it responds to (light by default), or `Proximity(range: r)` for an
    /// infrared distance sensor.
    #[serde(default, skip_serializing_if = "RawSensorModality::is_light")]
    pub modality: RawSensorModality,
    /// A proximity sensor's direction in the body frame, radians counter-clockwise from
    /// forward (0 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<f64>,
}

/// What a sensor responds to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum RawSensorModality {
    /// Light.
    #[default]
    Light,
    /// Heat.
    Heat,
    /// Smell.
    Odour,
    /// Sound.
    Sound,
    /// Obstacles, walls and other vehicles' bodies along a ray, within `range`.
    Proximity {
        /// How far the sensor sees.
        range: f64,
    },
}

impl RawSensorModality {
    fn is_light(&self) -> bool {
        *self == RawSensorModality::Light
    }

    /// The field modality, or `None` for a proximity sensor.
    pub fn field(self) -> Option<Modality> {
        match self {
            RawSensorModality::Light => Some(Modality::Light),
            RawSensorModality::Heat => Some(Modality::Heat),
            RawSensorModality::Odour => Some(Modality::Odour),
            RawSensorModality::Sound => Some(Modality::Sound),
            RawSensorModality::Proximity { .. } => None,
        }
    }
}

/// A vehicle kind spelled out in full.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawKind {
    /// Its name, used by `vehicles[i].kind`.
    pub name: String,
    /// The sensors.
    pub sensors: Vec<RawSensor>,
    /// The sensors × motors matrix of signed weights: one row per sensor, one column per
    /// motor (left, right).
    pub wiring: Vec<Vec<f64>>,
    /// One response for every connection (linear by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<Response>,
    /// A response per connection, shaped like `wiring`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub responses: Option<Vec<Vec<Response>>>,
    /// A constant drive per motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias: Option<Vec<f64>>,
    /// The body diameter D (0.1, the seed's, by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_diameter: Option<f64>,
    /// The wheel radius r (0.05 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_radius: Option<f64>,
    /// Position change per unit of forward drive (0.005 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_step: Option<f64>,
    /// Heading change per unit of turning drive (4.0 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_step: Option<f64>,
    /// Bounds on each motor's summed drive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_limits: Option<RawMotorLimits>,
    /// How the pose advances (`TurnThenMove`, the seed's, by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<Integrator>,
    /// How the wheels' difference turns the vehicle (`Linear` by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<TurnLaw>,
    /// The motors act on the readings of this many steps earlier (0 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<u32>,
    /// `Wiring` (the default) or `External`: the wheel drives are set from outside, between
    /// steps (from Python, say), and the wiring is skipped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<Controller>,
}

/// `kinds[i].motor_limits`: either bound may be left out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMotorLimits {
    /// The least drive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// The greatest drive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// A source a vehicle carries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEmission {
    /// The field's value at the vehicle (1 by default).
    #[serde(default = "one")]
    pub amplitude: f64,
    /// The field's shape.
    pub field: FieldShape,
    /// The stimulus (light by default).
    #[serde(default, skip_serializing_if = "is_light")]
    pub modality: Modality,
}

/// Mutual sensing settings.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMutual {
    /// `Auto` (the default), `Exact` or `Grid`.
    #[serde(default)]
    pub method: MutualMethod,
    /// The grid's cell size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<f64>,
}

/// Noise settings.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNoise {
    /// Standard deviation added to each sensor reading.
    #[serde(default)]
    pub sensor: f64,
    /// Standard deviation added to each wheel speed.
    #[serde(default)]
    pub motor: f64,
    /// Standard deviation added to each heading change.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub heading: f64,
    /// `Gaussian` (the default) or `Uniform`, which draws U(−σ, σ) on every channel.
    #[serde(default, skip_serializing_if = "is_gaussian")]
    pub distribution: NoiseDistribution,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_gaussian(d: &NoiseDistribution) -> bool {
    *d == NoiseDistribution::Gaussian
}

fn one() -> f64 {
    1.0
}

/// One vehicle with an explicit pose, or a group placed at random.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicles {
    /// The kind: a preset (`"1"`, `"2a"`, `"2b"`, `"3a"`, `"3b"`, `"4a"`, `"4b"`,
    /// `"gradient"`) or the name of an entry of `kinds`.
    pub kind: String,
    /// The pose of a single vehicle. Exactly one of `pose` and `count` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<RawPose>,
    /// The size of a group placed uniformly at random from the scenario's seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Where a group is placed; the whole world by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<RawRect>,
    /// A group's common heading; uniform in [0, 2π) by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// The sensor gain `k` of these vehicles; the kind's own (10, the seed's) by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// A source these vehicles carry, which the other vehicles sense.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub carries: Option<RawEmission>,
    /// Where these vehicles' wheel drives come from; their kind's by default. `External`
    /// skips the wiring and takes drives set from outside, between steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<Controller>,
}

/// An axis-aligned rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRect {
    /// The lower-left corner.
    pub min: RawPoint,
    /// The upper-right corner.
    pub max: RawPoint,
}

/// Render settings a scenario may carry.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRender {
    /// Frame width in pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u32>,
    /// Frame height in pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u32>,
    /// Write a frame every this many steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_every: Option<u64>,
    /// Draw a heat map of the field under the contour lines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heatmap: Option<bool>,
    /// Draw each vehicle's trail of past positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trails: Option<bool>,
    /// Draw the title and axes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decorations: Option<bool>,
    /// How vehicles are drawn: the seed's full look, small glyphs, or a density image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<RenderStyle>,
    /// Draw each proximity sensor's ray, to what it senses or to its range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rays: Option<bool>,
}

/// How vehicles are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RenderStyle {
    /// The full look up to 2,000 vehicles, glyphs beyond.
    Auto,
    /// The seed's look: body circle, wheels and sensors.
    Full,
    /// A small oriented triangle per vehicle.
    Glyph,
    /// A density image of vehicle positions.
    Density,
}
