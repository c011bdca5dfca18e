//! The static layer, drawn once per image size: background, heat map, contour lines of the
//! field, obstacles, source markers, start markers and axes.

use glam::DVec2;
use swarm_core::{ObstacleShape, Source, WorldBounds, field_at};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::canvas::Canvas;
use crate::color::{self, Rgb};
use crate::text::{Align, draw_text};
use crate::view::Viewport;

/// The number of contour levels, as the seed's `plt.contour(X, Y, Z, 40)`.
pub const CONTOUR_LEVELS: usize = 40;

/// Samples of the field on a regular pixel grid over the plot rectangle.
struct FieldGrid {
    nx: usize,
    ny: usize,
    /// Pixel spacing of the samples.
    spacing: f64,
    origin: DVec2,
    values: Vec<f64>,
}

impl FieldGrid {
    fn sample(view: &Viewport, bounds: &WorldBounds, sources: &[Source], spacing: f64) -> Self {
        let [left, top, right, bottom] = view.plot;
        let nx = ((right - left) / spacing).ceil() as usize + 1;
        let ny = ((bottom - top) / spacing).ceil() as usize + 1;
        let [a, _, c, _, e, f] = view.world_to_pixel();
        let mut values = Vec::with_capacity(nx * ny);
        for gy in 0..ny {
            for gx in 0..nx {
                let px = DVec2::new(left + gx as f64 * spacing, top + gy as f64 * spacing);
                let world = DVec2::new((px.x - c) / a, (px.y - f) / e);
                values.push(field_at(sources, bounds, world));
            }
        }
        FieldGrid {
            nx,
            ny,
            spacing,
            origin: DVec2::new(left, top),
            values,
        }
    }

    fn range(&self) -> (f64, f64) {
        let lo = self.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }

    fn at(&self, gx: usize, gy: usize) -> f64 {
        self.values[gy * self.nx + gx]
    }

    fn point(&self, gx: f64, gy: f64) -> (f32, f32) {
        (
            (self.origin.x + gx * self.spacing) as f32,
            (self.origin.y + gy * self.spacing) as f32,
        )
    }

    /// The contour segments at `level`, by marching squares, appended to `path`.
    fn contour(&self, level: f64, path: &mut PathBuilder) {
        for gy in 0..self.ny - 1 {
            for gx in 0..self.nx - 1 {
                let v = [
                    self.at(gx, gy),
                    self.at(gx + 1, gy),
                    self.at(gx + 1, gy + 1),
                    self.at(gx, gy + 1),
                ];
                let case = v
                    .iter()
                    .enumerate()
                    .fold(0u8, |acc, (k, &x)| acc | (u8::from(x > level) << k));
                if case == 0 || case == 15 {
                    continue;
                }
                // Corners in grid units, counter-clockwise in image space.
                let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
                let cross = |k: usize| {
                    let (a, b) = (k, (k + 1) % 4);
                    let t = (level - v[a]) / (v[b] - v[a]);
                    let (xa, ya) = corners[a];
                    let (xb, yb) = corners[b];
                    self.point(
                        gx as f64 + xa + t * (xb - xa),
                        gy as f64 + ya + t * (yb - ya),
                    )
                };
                let mut seg = |e0: usize, e1: usize| {
                    let (p, q) = (cross(e0), cross(e1));
                    path.move_to(p.0, p.1);
                    path.line_to(q.0, q.1);
                };
                // Edge k joins corner k and corner k+1.
                match case {
                    1 | 14 => seg(3, 0),
                    2 | 13 => seg(0, 1),
                    3 | 12 => seg(3, 1),
                    4 | 11 => seg(1, 2),
                    6 | 9 => seg(0, 2),
                    7 | 8 => seg(2, 3),
                    5 | 10 => {
                        // A saddle: the cell's mean decides which corners connect.
                        let centre_above = v.iter().sum::<f64>() / 4.0 > level;
                        if (case == 5) == centre_above {
                            seg(0, 1);
                            seg(2, 3);
                        } else {
                            seg(3, 0);
                            seg(1, 2);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
}

/// Obstacles in grey: closed shapes filled with a darker outline, segments as lines at least
/// two pixels wide.
fn draw_obstacles(pixmap: &mut Pixmap, view: &Viewport, obstacles: &[ObstacleShape]) {
    let outline = Stroke {
        width: 1.2,
        ..Stroke::default()
    };
    for o in obstacles {
        let mut path = PathBuilder::new();
        let closed = match o {
            ObstacleShape::Circle { center, radius } => {
                let p = view.to_pixel(*center);
                let r = (*radius * view.scale().abs()).max(DVec2::splat(0.5));
                if let Some(oval) = tiny_skia::Rect::from_ltrb(
                    (p.x - r.x) as f32,
                    (p.y - r.y) as f32,
                    (p.x + r.x) as f32,
                    (p.y + r.y) as f32,
                ) {
                    path.push_oval(oval);
                }
                true
            }
            _ => {
                let points = o.outline().unwrap_or_default();
                for (i, q) in points.iter().enumerate() {
                    let p = view.to_pixel(*q);
                    if i == 0 {
                        path.move_to(p.x as f32, p.y as f32);
                    } else {
                        path.line_to(p.x as f32, p.y as f32);
                    }
                }
                let closed = !matches!(o, ObstacleShape::Segment { .. });
                if closed {
                    path.close();
                }
                closed
            }
        };
        let Some(path) = path.finish() else { continue };
        if closed {
            pixmap.fill_path(
                &path,
                &paint(color::OBSTACLE, 255),
                FillRule::EvenOdd,
                Transform::identity(),
                None,
            );
            pixmap.stroke_path(
                &path,
                &paint(color::OBSTACLE_EDGE, 255),
                &outline,
                Transform::identity(),
                None,
            );
        } else {
            let wall = Stroke {
                width: 2.0,
                ..Stroke::default()
            };
            pixmap.stroke_path(
                &path,
                &paint(color::OBSTACLE_EDGE, 255),
                &wall,
                Transform::identity(),
                None,
            );
        }
    }
}

fn paint(c: Rgb, alpha: u8) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color_rgba8(c.0[0], c.0[1], c.0[2], alpha);
    paint.anti_alias = true;
    paint
}

/// What the static layer shows.
#[derive(Clone, Debug)]
pub struct StaticLayerSpec<'a> {
    /// The viewport.
    pub view: Viewport,
    /// The world bounds (for minimum-image distances on a torus).
    pub bounds: WorldBounds,
    /// The sources.
    pub sources: &'a [Source],
    /// The obstacles, drawn in grey over the field and under everything else.
    pub obstacles: &'a [ObstacleShape],
    /// A heat map of the field under the contours.
    pub heatmap: bool,
    /// Start positions to mark, in world units.
    pub starts: &'a [DVec2],
    /// A title and axes, when decorations are on.
    pub title: Option<&'a str>,
    /// The font size for decorations.
    pub font_size: f32,
}

/// Draws the static layer.
pub fn static_layer(spec: &StaticLayerSpec<'_>) -> Canvas {
    let view = &spec.view;
    let (w, h) = (view.width, view.height);
    let mut canvas = Canvas::filled(w, h, color::BACKGROUND);
    let [left, top, right, bottom] = view.plot;
    let grid = (!spec.sources.is_empty())
        .then(|| FieldGrid::sample(view, &spec.bounds, spec.sources, 2.0));

    if spec.heatmap
        && let Some(grid) = &grid
    {
        let (lo, hi) = grid.range();
        let span = if hi > lo { hi - lo } else { 1.0 };
        for j in (top.max(0.0) as u32)..(bottom.min(f64::from(h)) as u32) {
            for i in (left.max(0.0) as u32)..(right.min(f64::from(w)) as u32) {
                let p = view.pixel_centre_to_world(i, j);
                let t = (field_at(spec.sources, &spec.bounds, p) - lo) / span;
                canvas.blend(i as usize, j as usize, color::field_color(t), 0.45);
            }
        }
    }

    // Vector parts through tiny-skia, on a transparent pixmap composited over the canvas.
    if let Some(mut pixmap) = Pixmap::new(w, h) {
        pixmap.fill(Color::TRANSPARENT);
        if let Some(grid) = &grid {
            let (lo, hi) = grid.range();
            if hi > lo {
                let stroke = Stroke {
                    width: 1.0,
                    ..Stroke::default()
                };
                for k in 0..CONTOUR_LEVELS {
                    let level = lo + (hi - lo) * (k + 1) as f64 / (CONTOUR_LEVELS + 1) as f64;
                    let mut path = PathBuilder::new();
                    grid.contour(level, &mut path);
                    if let Some(path) = path.finish() {
                        let c = color::field_color(k as f64 / (CONTOUR_LEVELS - 1) as f64);
                        pixmap.stroke_path(
                            &path,
                            &paint(c, 128),
                            &stroke,
                            Transform::identity(),
                            None,
                        );
                    }
                }
            }
        }
        draw_obstacles(&mut pixmap, view, spec.obstacles);
        let marker = (f64::from(w.min(h)) / 90.0).clamp(2.5, 8.0) as f32;
        for src in spec.sources {
            let p = view.to_pixel(src.position);
            if let Some(circle) = PathBuilder::from_circle(p.x as f32, p.y as f32, marker) {
                pixmap.fill_path(
                    &circle,
                    &paint(color::SOURCE_FILL, 255),
                    FillRule::Winding,
                    Transform::identity(),
                    None,
                );
                let stroke = Stroke {
                    width: 1.2,
                    ..Stroke::default()
                };
                pixmap.stroke_path(
                    &circle,
                    &paint(color::INK, 255),
                    &stroke,
                    Transform::identity(),
                    None,
                );
            }
        }
        for start in spec.starts {
            let p = view.to_pixel(*start);
            let s = 0.8 * marker;
            let mut cross = PathBuilder::new();
            cross.move_to(p.x as f32 - s, p.y as f32 - s);
            cross.line_to(p.x as f32 + s, p.y as f32 + s);
            cross.move_to(p.x as f32 - s, p.y as f32 + s);
            cross.line_to(p.x as f32 + s, p.y as f32 - s);
            if let Some(path) = cross.finish() {
                let stroke = Stroke {
                    width: 1.5,
                    ..Stroke::default()
                };
                pixmap.stroke_path(
                    &path,
                    &paint(color::INK, 220),
                    &stroke,
                    Transform::identity(),
                    None,
                );
            }
        }
        if spec.title.is_some() {
            let mut frame = PathBuilder::new();
            frame.push_rect(
                tiny_skia::Rect::from_ltrb(left as f32, top as f32, right as f32, bottom as f32)
                    .unwrap_or(tiny_skia::Rect::from_xywh(0.0, 0.0, 1.0, 1.0).unwrap()),
            );
            if let Some(path) = frame.finish() {
                let stroke = Stroke {
                    width: 1.0,
                    ..Stroke::default()
                };
                pixmap.stroke_path(
                    &path,
                    &paint(color::INK, 255),
                    &stroke,
                    Transform::identity(),
                    None,
                );
            }
        }
        composite(&mut canvas, &pixmap);
    }

    if let Some(title) = spec.title {
        decorate(&mut canvas, view, title, spec.font_size);
    }
    canvas
}

/// Blends a premultiplied RGBA pixmap over the canvas.
fn composite(canvas: &mut Canvas, pixmap: &Pixmap) {
    let w = canvas.width() as usize;
    for (k, px) in pixmap.pixels().iter().enumerate() {
        let a = px.alpha();
        if a == 0 {
            continue;
        }
        let c = px.demultiply();
        canvas.blend(
            k % w,
            k / w,
            Rgb([c.red(), c.green(), c.blue()]),
            f32::from(a) / 255.0,
        );
    }
}

/// Tick positions: a "nice" step giving about five ticks over `[lo, hi]`.
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return Vec::new();
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64) -> String {
    let s = format!("{:.2}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

fn decorate(canvas: &mut Canvas, view: &Viewport, title: &str, size: f32) {
    let [left, top, right, bottom] = view.plot;
    let ink = color::INK;
    draw_text(
        canvas,
        title,
        (0.5 * (left + right)) as f32,
        (0.5 * top) as f32,
        size * 1.1,
        Align::Centre,
        ink,
    );
    let tick_len = 0.35 * f64::from(size);
    for x in ticks(view.world_min.x, view.world_max.x) {
        let p = view.to_pixel(DVec2::new(x, view.world_min.y));
        for t in 0..tick_len as usize {
            canvas.blend(
                p.x.clamp(0.0, f64::from(canvas.width() - 1)) as usize,
                (bottom as usize + t).min(canvas.height() as usize - 1),
                ink,
                1.0,
            );
        }
        draw_text(
            canvas,
            &tick_label(x),
            p.x as f32,
            (bottom + tick_len) as f32 + 0.7 * size,
            size,
            Align::Centre,
            ink,
        );
    }
    for y in ticks(view.world_min.y, view.world_max.y) {
        let p = view.to_pixel(DVec2::new(view.world_min.x, y));
        for t in 0..tick_len as usize {
            canvas.blend(
                (left as usize).saturating_sub(t + 1),
                p.y.clamp(0.0, f64::from(canvas.height() - 1)) as usize,
                ink,
                1.0,
            );
        }
        draw_text(
            canvas,
            &tick_label(y),
            (left - tick_len) as f32 - 0.3 * size,
            p.y as f32,
            size,
            Align::Right,
            ink,
        );
    }
    let mid_y = (0.5 * (top + bottom)) as f32;
    draw_text(
        canvas,
        "x",
        (0.5 * (left + right)) as f32,
        (bottom as f32) + 2.1 * size,
        size,
        Align::Centre,
        ink,
    );
    draw_text(canvas, "y", 0.6 * size, mid_y, size, Align::Centre, ink);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(ticks(0.0, 2.0), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(ticks(-1.5, 2.0), vec![-1.0, 0.0, 1.0, 2.0]);
        assert!(ticks(1.0, 1.0).is_empty());
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(2.0), "2");
    }
}
