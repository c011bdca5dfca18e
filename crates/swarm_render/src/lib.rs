//! Headless rendering for swarm: frames, the seed's look, and plots of finished runs.
//!
//! Nothing here mutates a simulation: a [`Renderer`] is built from the configuration and
//! the initial poses, is given the poses of each step, and hands out [`FrameJob`]s that draw
//! a frame on any thread. The output of a job depends only on its inputs, so frames are the
//! same whatever the thread count.
//!
//! ```
//! use glam::DVec2;
//! use swarm_core::prelude::*;
//! use swarm_render::{RenderSettings, Renderer, Style, encode_png};
//!
//! let mut params = VehicleParams::seed_body("2b");
//! params.connections = vec![
//!     Connection { sensor: 1, motor: 0, weight: 1.0, response: Response::Linear },
//!     Connection { sensor: 0, motor: 1, weight: 1.0, response: Response::Linear },
//! ];
//! let config = SimConfig {
//!     bounds: WorldBounds { min: DVec2::ZERO, max: DVec2::splat(2.0), boundary: Boundary::SeedJump },
//!     sources: Sources(vec![Source::light(DVec2::ONE, 1.0, FieldShape::Gaussian { sigma: 0.1 })]),
//!     kinds: VehicleKinds(vec![params]),
//!     mutual: MutualSettings::default(),
//!     noise: NoiseSettings::default(),
//!     precision: Precision::F64,
//!     bodies: Default::default(),
//! };
//! let body = AgentBody::Vehicle(KindIndex(0));
//! let start = [Pose { position: DVec2::splat(0.5), heading: 0.0 }];
//! let settings = RenderSettings {
//!     width: 64, height: 64, heatmap: false, trails: true, decorations: false,
//!     style: Style::Full, title: String::new(), rays: false,
//! };
//! let renderer = Renderer::new(&settings, &config, &[body], &start);
//! let canvas = renderer.frame(0, start.to_vec()).render();
//! assert_eq!((canvas.width(), canvas.height()), (64, 64));
//! assert!(encode_png(&canvas).unwrap().starts_with(b"\x89PNG"));
//! ```

#![forbid(unsafe_code)]

mod canvas;
mod color;
mod encode;
mod frame;
mod layers;
mod plot;
mod text;
mod view;

pub use canvas::{Canvas, Mask};
pub use color::{Rgb, SENSOR_RED, distance_to_red, field_color, kind_color};
pub use encode::encode_png;
pub use frame::{FULL_LOOK_LIMIT, FrameJob, RenderSettings, Renderer, Style};
pub use layers::{CONTOUR_LEVELS, ticks};
pub use plot::{PlotError, PlotInput, plot_metric, plot_run, plot_throughput};
pub use text::FONT_BYTES;
pub use view::Viewport;
