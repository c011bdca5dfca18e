//! The scenario exactly as written in RON, before validation.
//!
//! Every struct rejects unknown fields. Optional fields may be written without `Some(…)`.

use serde::{Deserialize, Serialize};
use swarm_core::{Boundary, FieldShape};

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
    /// The agents: single vehicles with a pose, or groups with a count.
    pub vehicles: Vec<RawVehicles>,
    /// How frames of this scenario are drawn, unless command-line flags say otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub render: Option<RawRender>,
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSource {
    /// Where the source sits.
    pub position: RawPoint,
    /// The field's value at the source; 1 by default.
    #[serde(default = "one")]
    pub amplitude: f64,
    /// The field's shape.
    pub field: FieldShape,
}

fn one() -> f64 {
    1.0
}

/// One vehicle with an explicit pose, or a group placed at random.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicles {
    /// The kind: `"2a"`, `"2b"` or `"gradient"`.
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
