//! The per-frame renderer: a static layer made once, a trail layer grown as the run goes,
//! and the vehicles stamped on top.

use std::sync::Arc;

use glam::DVec2;
use swarm_core::{AgentBody, MAX_SENSORS, Pose, SimConfig, VehicleParams, body_to_world_with};

use crate::canvas::{Canvas, DiscSprite, Mask};
use crate::color::{self, Rgb};
use crate::layers::{StaticLayerSpec, static_layer};
use crate::text::{Align, draw_text};
use crate::view::Viewport;

/// Up to this many vehicles are drawn in the seed's full look when the style is automatic.
pub const FULL_LOOK_LIMIT: usize = 2000;

/// Start positions are marked for runs of at most this many agents.
pub const START_MARKER_LIMIT: usize = 50;

/// How vehicles are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Style {
    /// The seed's look: body circle, two black wheels, two red sensors.
    Full,
    /// A small oriented triangle per vehicle.
    Glyph,
    /// A density image of positions.
    Density,
}

impl Style {
    /// The automatic choice for `n_agents`: the full look up to [`FULL_LOOK_LIMIT`], glyphs
    /// beyond.
    pub fn auto(n_agents: usize) -> Style {
        if n_agents <= FULL_LOOK_LIMIT {
            Style::Full
        } else {
            Style::Glyph
        }
    }
}

/// What a frame shows and how large it is.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderSettings {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// A heat map of the field under the contour lines.
    pub heatmap: bool,
    /// Trails of past positions.
    pub trails: bool,
    /// Title, axes, ticks and a step counter.
    pub decorations: bool,
    /// How vehicles are drawn.
    pub style: Style,
    /// The title, when decorations are on.
    pub title: String,
    /// Each proximity sensor's ray, from the sensor to what it senses or to its range; the
    /// frame needs the sensors' readings for it ([`FrameJob::with_readings`]).
    pub rays: bool,
}

/// How one agent is drawn.
#[derive(Clone, Debug)]
enum Look {
    /// A vehicle of kind `kind`, coloured `color`.
    Vehicle { kind: usize, color: Rgb },
    /// A point agent.
    Point { color: Rgb },
}

/// The vehicle body geometry in pixels, per kind.
#[derive(Clone, Debug)]
struct BodyShape {
    /// Wheel centres in the body frame (world units).
    wheels: [DVec2; 2],
    /// Sensor centres in the body frame.
    sensors: Vec<DVec2>,
    body: DiscSprite,
    wheel: DiscSprite,
    sensor: DiscSprite,
}

impl BodyShape {
    fn new(params: &VehicleParams, scale: DVec2) -> Self {
        // The seed draws the body with radius D/2, wheels with radius 0.2*s and sensors with
        // radius 0.1*s, where s = D/2 is its `scale`.
        let r = params.body_radius();
        let radius = scale * r;
        BodyShape {
            wheels: [DVec2::new(0.0, r), DVec2::new(0.0, -r)],
            sensors: params.sensors.iter().map(|s| s.position).collect(),
            body: DiscSprite::new(radius, Some((0.08 * radius.min_element()).clamp(1.0, 3.0))),
            wheel: DiscSprite::new((scale * 0.2 * r).max(DVec2::splat(0.9)), None),
            sensor: DiscSprite::new((scale * 0.1 * r).max(DVec2::splat(0.8)), None),
        }
    }
}

/// A proximity sensor as its ray is drawn: sensor `sensor` of its kind.
#[derive(Clone, Copy, Debug)]
struct Ray {
    sensor: usize,
    position: DVec2,
    direction: f64,
    range: f64,
    gain: f64,
}

/// Everything frames share, immutable once built.
struct Shared {
    view: Viewport,
    style: Style,
    decorations: bool,
    font_size: f32,
    background: Canvas,
    looks: Vec<Look>,
    shapes: Vec<BodyShape>,
    moving: Vec<swarm_core::Source>,
    bounds: swarm_core::WorldBounds,
    /// Per kind, its proximity sensors' rays; empty when rays are not drawn.
    rays: Vec<Vec<Ray>>,
}

/// Draws frames of one run. It never touches the simulation: it is given poses.
pub struct Renderer {
    shared: Arc<Shared>,
    /// The trails' coverage, and the static layer with the trails blended through it, kept
    /// up to date dot by dot so that a frame need not blend the whole mask again.
    trails: Option<(Mask, Canvas)>,
    trail_dot: (f64, f32),
}

/// The decorations' font size and margins (left, top, right, bottom) for an image size.
fn layout(width: u32, height: u32, decorations: bool) -> (f32, [f64; 4]) {
    if !decorations {
        return (0.0, [0.0; 4]);
    }
    let size = (f64::from(width.min(height)) / 34.0).clamp(7.0, 15.0);
    (
        size as f32,
        [4.2 * size, 2.4 * size, 1.2 * size, 3.4 * size],
    )
}

impl Renderer {
    /// Prepares the static layer for `config` and the agents `bodies` starting at `start`.
    pub fn new(
        settings: &RenderSettings,
        config: &SimConfig,
        bodies: &[AgentBody],
        start: &[Pose],
    ) -> Self {
        let decorations = settings.decorations && settings.width >= 120 && settings.height >= 120;
        let (font_size, margins) = layout(settings.width, settings.height, decorations);
        let view = Viewport::new(
            settings.width,
            settings.height,
            config.bounds.min,
            config.bounds.max,
            margins,
        );
        let n_kinds = config.kinds.0.len();
        let looks: Vec<Look> = bodies
            .iter()
            .map(|b| match b {
                AgentBody::Vehicle(k) => {
                    let kind = usize::from(k.0);
                    Look::Vehicle {
                        kind,
                        color: color::kind_color(kind),
                    }
                }
                AgentBody::Gradient(_) => Look::Point {
                    color: color::kind_color(n_kinds),
                },
            })
            .collect();
        let scale = view.scale();
        let shapes = config
            .kinds
            .0
            .iter()
            .map(|p| BodyShape::new(p, scale))
            .collect();
        let starts: Vec<DVec2> =
            if settings.style == Style::Full && bodies.len() <= START_MARKER_LIMIT {
                start.iter().map(|p| p.position).collect()
            } else {
                Vec::new()
            };
        // Sources that move or switch are drawn frame by frame; the rest are part of the
        // static layer, contours and all.
        let (fixed, moving): (Vec<_>, Vec<_>) = config
            .sources
            .0
            .iter()
            .cloned()
            .partition(|s| s.is_static());
        let background = static_layer(&StaticLayerSpec {
            view,
            bounds: config.bounds,
            sources: &fixed,
            obstacles: &config.bodies.obstacles,
            heatmap: settings.heatmap,
            starts: &starts,
            title: decorations.then_some(settings.title.as_str()),
            font_size,
        });
        // Trails fade as the swarm grows, so that a thousand of them stay readable.
        let n = bodies.len().max(1) as f64;
        let trail_dot = (
            if n > FULL_LOOK_LIMIT as f64 { 0.7 } else { 1.2 },
            (0.85 * (10.0 / n).sqrt()).clamp(0.05, 0.85) as f32,
        );
        let rays = config
            .kinds
            .0
            .iter()
            .map(|k| {
                k.sensors
                    .iter()
                    .enumerate()
                    .filter(|_| settings.rays)
                    .filter_map(|(i, s)| {
                        s.proximity.map(|p| Ray {
                            sensor: i,
                            position: s.position,
                            direction: p.direction,
                            range: p.range,
                            gain: s.gain,
                        })
                    })
                    .collect()
            })
            .collect();
        let trails = settings.trails.then(|| {
            (
                Mask::new(settings.width, settings.height),
                background.clone(),
            )
        });
        let mut renderer = Renderer {
            shared: Arc::new(Shared {
                view,
                style: settings.style,
                decorations,
                font_size,
                background,
                looks,
                shapes,
                moving,
                bounds: config.bounds,
                rays,
            }),
            trails,
            trail_dot,
        };
        renderer.add_trail(start);
        renderer
    }

    /// The viewport.
    pub fn viewport(&self) -> Viewport {
        self.shared.view
    }

    /// Adds the current positions to the trails (call once per step).
    pub fn add_trail(&mut self, poses: &[Pose]) {
        let Some((mask, layer)) = &mut self.trails else {
            return;
        };
        let (radius, opacity) = self.trail_dot;
        let s = &*self.shared;
        for pose in poses {
            let p = s.view.to_pixel(pose.position);
            mask.dot_onto(layer, &s.background, color::TRAIL, p, radius, opacity);
        }
    }

    /// The trail layer's coverage bytes, row by row, when trails are drawn.
    pub fn trail_bytes(&self) -> Option<&[u8]> {
        self.trails.as_ref().map(|(mask, _)| mask.as_raw())
    }

    /// Replaces the trail layer, as saved by [`Renderer::trail_bytes`]. Returns false, and
    /// changes nothing, when the bytes do not fit this renderer.
    pub fn restore_trails(&mut self, bytes: &[u8]) -> bool {
        match &mut self.trails {
            Some((mask, layer)) => {
                if !mask.restore(bytes) {
                    return false;
                }
                *layer = self.shared.background.clone();
                layer.blend_mask(mask.as_raw(), color::TRAIL);
                true
            }
            None => false,
        }
    }

    /// Whether frames draw rays, and so want the sensors' readings.
    pub fn draws_rays(&self) -> bool {
        self.shared.rays.iter().any(|r| !r.is_empty())
    }

    /// Captures what frame `step` needs; the returned job draws it on any thread.
    pub fn frame(&self, step: u64, poses: Vec<Pose>) -> FrameJob {
        FrameJob {
            shared: Arc::clone(&self.shared),
            base: self.trails.as_ref().map(|(_, layer)| layer.clone()),
            step,
            poses,
            readings: Vec::new(),
        }
    }
}

/// One frame, ready to be drawn independently of the renderer and the simulation.
pub struct FrameJob {
    shared: Arc<Shared>,
    /// The static layer with this frame's trails, when trails are drawn.
    base: Option<Canvas>,
    step: u64,
    poses: Vec<Pose>,
    readings: Vec<[f64; MAX_SENSORS]>,
}

impl FrameJob {
    /// The frame with the sensors' readings in the state it shows, a row per pose
    /// (`Simulation::readings`), from which each ray's length follows: a proximity sensor
    /// reads `gain · (1 − t/range)` for a body at distance t. Without them rays are drawn
    /// to their full range.
    pub fn with_readings(mut self, readings: Vec<[f64; MAX_SENSORS]>) -> Self {
        self.readings = readings;
        self
    }

    /// The step this frame shows.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Draws the frame.
    pub fn render(&self) -> Canvas {
        let s = &*self.shared;
        let mut canvas = match &self.base {
            Some(layer) => layer.clone(),
            None => s.background.clone(),
        };
        let marker = (f64::from(s.view.width.min(s.view.height)) / 90.0).clamp(2.5, 8.0);
        for src in s.moving.iter().filter(|src| src.is_active(self.step)) {
            let p = s.view.to_pixel(src.world_position_at(self.step, &s.bounds));
            canvas.disc(
                p,
                DVec2::splat(marker),
                Some(color::SOURCE_FILL),
                Some((1.2, color::INK)),
                1.0,
            );
        }
        match s.style {
            Style::Full => self.draw_full(&mut canvas),
            Style::Glyph => self.draw_glyphs(&mut canvas),
            Style::Density => self.draw_density(&mut canvas),
        }
        self.draw_rays(&mut canvas);
        if s.decorations {
            let top = s.view.plot[1];
            let label = format!("step {}", self.step);
            let left = s.view.plot[0];
            draw_text(
                &mut canvas,
                &label,
                left as f32,
                (0.5 * top) as f32,
                0.85 * s.font_size,
                Align::Left,
                color::INK,
            );
        }
        canvas
    }

    fn draw_full(&self, canvas: &mut Canvas) {
        let s = &*self.shared;
        for (pose, look) in self.poses.iter().zip(&s.looks) {
            let centre = s.view.to_pixel(pose.position);
            match look {
                Look::Vehicle { kind, color } => {
                    let shape = &s.shapes[*kind];
                    let turn = pose.heading.sin_cos();
                    let tint = color.mix(color::BACKGROUND, 0.7);
                    canvas.stamp(&shape.body, centre, tint, *color);
                    for wheel in shape.wheels {
                        let p = s.view.to_pixel(body_to_world_with(pose, turn, wheel));
                        canvas.stamp(&shape.wheel, p, color::WHEEL_BLACK, color::WHEEL_BLACK);
                    }
                    for sensor in &shape.sensors {
                        let p = s.view.to_pixel(body_to_world_with(pose, turn, *sensor));
                        canvas.stamp(&shape.sensor, p, color::SENSOR_RED, color::SENSOR_RED);
                    }
                }
                Look::Point { color } => {
                    canvas.ellipse(centre, DVec2::splat(4.0), None, *color, 1.0);
                    canvas.ellipse(centre, DVec2::splat(4.0), Some(1.0), color::INK, 1.0);
                }
            }
        }
    }

    /// Each proximity sensor's ray, to the body it senses (ending in a dot) or to its range.
    fn draw_rays(&self, canvas: &mut Canvas) {
        let s = &*self.shared;
        if s.rays.iter().all(Vec::is_empty) {
            return;
        }
        for (i, (pose, look)) in self.poses.iter().zip(&s.looks).enumerate() {
            let Look::Vehicle { kind, .. } = look else {
                continue;
            };
            let turn = pose.heading.sin_cos();
            for ray in &s.rays[*kind] {
                let reading = self.readings.get(i).map_or(0.0, |r| r[ray.sensor]);
                let seen = ray.gain != 0.0 && reading / ray.gain > 0.0;
                let t = if seen {
                    ray.range * (1.0 - reading / ray.gain).clamp(0.0, 1.0)
                } else {
                    ray.range
                };
                let from = body_to_world_with(pose, turn, ray.position);
                let (sin, cos) = (pose.heading + ray.direction).sin_cos();
                let to = from + t * DVec2::new(cos, sin);
                let (a, b) = (s.view.to_pixel(from), s.view.to_pixel(to));
                canvas.line(a, b, 1.0, color::RAY, if seen { 0.95 } else { 0.45 });
                if seen {
                    canvas.disc(b, DVec2::splat(1.6), Some(color::RAY), None, 1.0);
                }
            }
        }
    }

    fn draw_glyphs(&self, canvas: &mut Canvas) {
        let s = &*self.shared;
        let scale = s.view.scale();
        let size = (f64::from(s.view.width.min(s.view.height)) / 170.0).clamp(2.0, 6.0);
        for (pose, look) in self.poses.iter().zip(&s.looks) {
            let centre = s.view.to_pixel(pose.position);
            match look {
                Look::Vehicle { color, .. } => {
                    let (sin, cos) = pose.heading.sin_cos();
                    let dir = DVec2::new(cos * scale.x, -sin * scale.y).normalize_or(DVec2::X);
                    let side = dir.perp();
                    let tip = centre + dir * size;
                    let back = centre - dir * (0.6 * size);
                    canvas.triangle(
                        [tip, back + side * (0.6 * size), back - side * (0.6 * size)],
                        *color,
                        1.0,
                    );
                }
                Look::Point { color } => {
                    canvas.ellipse(centre, DVec2::splat(0.5 * size), None, *color, 1.0)
                }
            }
        }
    }

    fn draw_density(&self, canvas: &mut Canvas) {
        let (w, h) = (canvas.width() as usize, canvas.height() as usize);
        let mut counts = vec![0u32; w * h];
        for pose in &self.poses {
            let p = self.shared.view.to_pixel(pose.position);
            if p.x >= 0.0 && p.y >= 0.0 && p.x < w as f64 && p.y < h as f64 {
                counts[p.y as usize * w + p.x as usize] += 1;
            }
        }
        let max = counts.iter().copied().max().unwrap_or(0);
        if max == 0 {
            return;
        }
        let norm = f64::from(max).ln_1p();
        let (light, dark) = (Rgb([190, 215, 250]), Rgb([8, 29, 88]));
        for (k, &c) in counts.iter().enumerate() {
            if c > 0 {
                let t = f64::from(c).ln_1p() / norm;
                canvas.blend(k % w, k / w, light.mix(dark, t), 0.9);
            }
        }
    }
}
