//! The seed's Figure 1 kind of picture for a finished run: each vehicle's path over the
//! field, its coordinates over time, and its distance to the nearest source.

use glam::DVec2;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use swarm_core::{ObstacleShape, Source, WorldBounds, field_at, nearest_source_distance};

use crate::canvas::Canvas;
use crate::color::{self, Rgb};

/// At most this many agents get their own line; a larger run shows an evenly spaced sample
/// of them plus the mean distance over all agents.
pub const MAX_PLOTTED_AGENTS: usize = 24;

/// A plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There is nothing to plot.
    #[error("the trajectory holds no rows")]
    Empty,
    /// The plotting backend failed.
    #[error("cannot draw the plot: {0}")]
    Draw(String),
}

/// What `plot_run` needs: the world and sources, and each agent's recorded path.
pub struct PlotInput<'a> {
    /// The world rectangle and edge rule.
    pub bounds: WorldBounds,
    /// The sources.
    pub sources: &'a [Source],
    /// The obstacles, drawn in grey under the paths.
    pub obstacles: &'a [ObstacleShape],
    /// Per agent: its colour index (its kind) and its path as `(step, position)`.
    pub paths: &'a [(usize, Vec<(u64, DVec2)>)],
    /// The kind names, by colour index, for the legend.
    pub kind_names: &'a [String],
    /// The title.
    pub title: &'a str,
}

/// Plotters draws text with a registered font; the bundled one is registered once.
fn register_font() {
    static REGISTER: std::sync::Once = std::sync::Once::new();
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            crate::text::FONT_BYTES,
        );
    });
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0[0], c.0[1], c.0[2])
}

fn err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The legend key of a line series: a short stroke in `style`.
fn line_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style)
}

/// Draws the legend of `chart`'s labelled series, boxed over the data.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// A polyline as separate two-point segments. A `LineSeries` wider than one pixel joins its
/// segments with miters that plotters does not clip, and at sharp turns (a vehicle reversing)
/// they shoot far outside the chart (plotters issue #549); separate segments have no joins.
fn segments<C: Clone>(
    points: impl IntoIterator<Item = C>,
    style: ShapeStyle,
) -> Vec<PathElement<C>> {
    let points: Vec<C> = points.into_iter().collect();
    points
        .windows(2)
        .map(|w| PathElement::new(w.to_vec(), style))
        .collect()
}

/// The pieces of a path between jumps across the world (edge rules that teleport).
fn unbroken(path: &[(u64, DVec2)], size: DVec2) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = vec![Vec::new()];
    for (k, (_, p)) in path.iter().enumerate() {
        if k > 0 {
            let d = (*p - path[k - 1].1).abs();
            if d.x > 0.5 * size.x || d.y > 0.5 * size.y {
                pieces.push(Vec::new());
            }
        }
        if let Some(last) = pieces.last_mut() {
            last.push((p.x, p.y));
        }
    }
    pieces
}

/// Draws the plot into a `width × height` canvas.
pub fn plot_run(input: &PlotInput<'_>, width: u32, height: u32) -> Result<Canvas, PlotError> {
    let paths = input.paths;
    if paths.iter().all(|(_, p)| p.is_empty()) {
        return Err(PlotError::Empty);
    }
    register_font();
    let chosen: Vec<usize> = if paths.len() <= MAX_PLOTTED_AGENTS {
        (0..paths.len()).collect()
    } else {
        (0..MAX_PLOTTED_AGENTS)
            .map(|k| k * paths.len() / MAX_PLOTTED_AGENTS)
            .collect()
    };
    let last_step = paths
        .iter()
        .filter_map(|(_, p)| p.last().map(|r| r.0))
        .max()
        .unwrap_or(0)
        .max(1);
    let plot = RunPlot {
        input,
        chosen,
        last_step,
    };
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(input.title, ("sans-serif", 22)).map_err(err)?;
        let (left, right) = root.split_horizontally(width * 11 / 20);
        let panels = right.split_evenly((2, 1));
        plot.paths_over_the_field(&left)?;
        plot.coordinates(&panels[0])?;
        if !input.sources.is_empty() {
            plot.distances(&panels[1])?;
        }
        root.present().map_err(err)?;
    }
    Ok(Canvas::from_raw(width, height, buffer))
}

/// The obstacles in grey with a darker edge: circles as 96-gons, segments as thick lines.
fn draw_obstacles<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    obstacles: &[ObstacleShape],
) -> Result<(), PlotError> {
    let (fill, edge) = (rgb(color::OBSTACLE), rgb(color::OBSTACLE_EDGE));
    for o in obstacles {
        let corners: Vec<(f64, f64)> = match o {
            ObstacleShape::Circle { center, radius } => (0..96)
                .map(|k| {
                    let (s, c) = (k as f64 * std::f64::consts::TAU / 96.0).sin_cos();
                    (center.x + radius * c, center.y + radius * s)
                })
                .collect(),
            ObstacleShape::Segment { a, b } => {
                chart
                    .draw_series(LineSeries::new(
                        [(a.x, a.y), (b.x, b.y)],
                        edge.stroke_width(3),
                    ))
                    .map_err(err)?;
                continue;
            }
            _ => o
                .outline()
                .unwrap_or_default()
                .iter()
                .map(|p| (p.x, p.y))
                .collect(),
        };
        chart
            .draw_series(std::iter::once(Polygon::new(
                corners.clone(),
                fill.filled(),
            )))
            .map_err(err)?;
        let mut ring = corners;
        ring.push(ring[0]);
        chart
            .draw_series(LineSeries::new(ring, edge.stroke_width(1)))
            .map_err(err)?;
    }
    Ok(())
}

/// One panel of [`plot_run`].
type Panel<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

/// What the panels of [`plot_run`] share: the input, the agents drawn (at most
/// [`MAX_PLOTTED_AGENTS`], evenly spread) and the last recorded step.
struct RunPlot<'a, 'i> {
    input: &'a PlotInput<'i>,
    chosen: Vec<usize>,
    last_step: u64,
}

impl RunPlot<'_, '_> {
    /// Distance to the nearest source shining at `step`, where it is then.
    fn nearest(&self, step: u64, p: DVec2) -> f64 {
        nearest_source_distance(self.input.sources, &self.input.bounds, step, p)
    }

    /// The paths over the field of the fixed sources; sources that move or switch are drawn
    /// as their track over the run instead, ending in a marker where they are at the last
    /// step.
    fn paths_over_the_field(&self, left: &Panel<'_>) -> Result<(), PlotError> {
        let (input, bounds, paths, last_step) = (
            self.input,
            self.input.bounds,
            self.input.paths,
            self.last_step,
        );
        let (fixed, moving): (Vec<Source>, Vec<Source>) =
            input.sources.iter().cloned().partition(Source::is_static);
        let (min, max) = (bounds.min, bounds.max);
        let mut chart = ChartBuilder::on(left)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(min.x..max.x, min.y..max.y)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("y")
            .disable_mesh()
            .draw()
            .map_err(err)?;
        if !fixed.is_empty() {
            let n = 80;
            let cell = (max - min) / n as f64;
            let values: Vec<f64> = (0..n * n)
                .map(|k| {
                    let c = min + cell * DVec2::new((k % n) as f64 + 0.5, (k / n) as f64 + 0.5);
                    field_at(&fixed, &bounds, c)
                })
                .collect();
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let span = if hi > lo { hi - lo } else { 1.0 };
            chart
                .draw_series(values.iter().enumerate().map(|(k, v)| {
                    let c0 = min + cell * DVec2::new((k % n) as f64, (k / n) as f64);
                    let c1 = c0 + cell;
                    let shade = color::field_color((v - lo) / span).mix(color::BACKGROUND, 0.6);
                    Rectangle::new([(c0.x, c0.y), (c1.x, c1.y)], rgb(shade).filled())
                }))
                .map_err(err)?;
            chart
                .draw_series(fixed.iter().map(|s| {
                    Circle::new(
                        (s.position.x, s.position.y),
                        6,
                        rgb(color::SOURCE_FILL).filled(),
                    )
                }))
                .map_err(err)?;
        }
        draw_obstacles(&mut chart, input.obstacles)?;
        let mut labelled = vec![false; input.kind_names.len() + 1];
        for &i in &self.chosen {
            let (kind, path) = &paths[i];
            let c = rgb(color::kind_color(*kind));
            for piece in unbroken(path, max - min) {
                let series = chart
                    .draw_series(segments(piece, c.stroke_width(2)))
                    .map_err(err)?;
                if let Some(seen) = labelled.get_mut(*kind)
                    && !*seen
                {
                    *seen = true;
                    let name = input.kind_names.get(*kind).cloned().unwrap_or_default();
                    series.label(name).legend(line_key(c.stroke_width(2)));
                }
            }
            if let Some((_, p)) = path.first() {
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (p.x, p.y),
                        5,
                        rgb(color::INK).stroke_width(2),
                    )))
                    .map_err(err)?;
            }
        }
        // Moving and switching sources over the paths, so that their tracks stay visible.
        for s in &moving {
            let samples = last_step.min(2000);
            let track: Vec<(u64, DVec2)> = (0..=samples)
                .map(|k| k * last_step / samples)
                .map(|step| (step, s.world_position_at(step, &bounds)))
                .collect();
            for piece in unbroken(&track, max - min) {
                chart
                    .draw_series(DashedLineSeries::new(
                        piece,
                        5,
                        4,
                        rgb(color::SOURCE_FILL).stroke_width(2),
                    ))
                    .map_err(err)?;
            }
            let end = s.world_position_at(last_step, &bounds);
            let style = match s.is_active(last_step) {
                true => rgb(color::SOURCE_FILL).filled(),
                false => rgb(color::SOURCE_FILL).stroke_width(2),
            };
            chart
                .draw_series(std::iter::once(Circle::new((end.x, end.y), 6, style)))
                .map_err(err)?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    }

    /// x(t) and y(t) of the agents drawn.
    fn coordinates(&self, panel: &Panel<'_>) -> Result<(), PlotError> {
        let (bounds, paths, last_step) = (self.input.bounds, self.input.paths, self.last_step);
        let (min, max) = (bounds.min, bounds.max);
        let (lo, hi) = (min.x.min(min.y), max.x.max(max.y));
        let mut coords = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..last_step as f64, lo..hi)
            .map_err(err)?;
        coords
            .configure_mesh()
            .x_desc("step")
            .y_desc("x, y")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(err)?;
        for (n, &i) in self.chosen.iter().enumerate() {
            let (kind, path) = &paths[i];
            let c = rgb(color::kind_color(*kind));
            let xs = path.iter().map(|(t, p)| (*t as f64, p.x));
            let ys = path.iter().map(|(t, p)| (*t as f64, p.y));
            let sx = coords
                .draw_series(segments(xs, c.stroke_width(2)))
                .map_err(err)?;
            if n == 0 {
                sx.label("x").legend(line_key(c.stroke_width(2)));
            }
            let sy = coords
                .draw_series(DashedLineSeries::new(ys, 6, 4, c.stroke_width(2)))
                .map_err(err)?;
            if n == 0 {
                sy.label("y (dashed)").legend(line_key(c.stroke_width(1)));
            }
        }
        draw_legend(&mut coords)?;
        Ok(())
    }

    /// The distance to the nearest shining source, and its mean over every agent when not
    /// all are drawn.
    fn distances(&self, panel: &Panel<'_>) -> Result<(), PlotError> {
        let (paths, last_step) = (self.input.paths, self.last_step);
        let nearest = |step: u64, p: DVec2| self.nearest(step, p);
        let dmax = paths
            .iter()
            .flat_map(|(_, p)| p.iter().map(|(t, q)| nearest(*t, *q)))
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max)
            .max(1e-9);
        let mut dist = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..last_step as f64, 0.0..dmax * 1.05)
            .map_err(err)?;
        dist.configure_mesh()
            .x_desc("step")
            .y_desc("distance to nearest source")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(err)?;
        for &i in &self.chosen {
            let (kind, path) = &paths[i];
            let c = rgb(color::kind_color(*kind));
            let line = path
                .iter()
                .map(|(t, p)| (*t as f64, nearest(*t, *p)))
                .filter(|(_, d)| d.is_finite());
            dist.draw_series(segments(line, c.stroke_width(2)))
                .map_err(err)?;
        }
        if paths.len() > self.chosen.len() {
            // The mean over every agent, for large runs.
            let steps: Vec<u64> = paths[0].1.iter().map(|r| r.0).collect();
            // Steps when no source shines have no distance and no point.
            let mean = steps.iter().enumerate().filter_map(|(k, t)| {
                let (sum, n) = paths
                    .iter()
                    .filter_map(|(_, p)| p.get(k).map(|r| nearest(r.0, r.1)))
                    .filter(|d| d.is_finite())
                    .fold((0.0, 0usize), |(s, n), d| (s + d, n + 1));
                (n > 0).then(|| (*t as f64, sum / n as f64))
            });
            dist.draw_series(segments(mean, BLACK.stroke_width(3)))
                .map_err(err)?
                .label("mean over all agents")
                .legend(line_key(BLACK.stroke_width(3)));
            draw_legend(&mut dist)?;
        }
        Ok(())
    }
}

/// A metric against a parameter: every run as a point, and the mean of the runs at each
/// parameter value with bars of ± one standard deviation across them.
///
/// `labels`, when given, names the x positions 0, 1, 2, … (for parameters that are not
/// numbers).
pub fn plot_metric(
    points: &[(f64, f64)],
    labels: Option<&[String]>,
    x_name: &str,
    y_name: &str,
    title: &str,
    width: u32,
    height: u32,
) -> Result<Canvas, PlotError> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if finite.is_empty() {
        return Err(PlotError::Empty);
    }
    register_font();
    // Group by x value, in order.
    let mut groups: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut sorted = finite.clone();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (x, y) in sorted {
        match groups.last_mut() {
            Some((gx, ys)) if *gx == x => ys.push(y),
            _ => groups.push((x, vec![y])),
        }
    }
    let stats: Vec<(f64, f64, f64)> = groups
        .iter()
        .map(|(x, ys)| {
            let n = ys.len() as f64;
            let mean = ys.iter().sum::<f64>() / n;
            let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / n;
            (*x, mean, var.sqrt())
        })
        .collect();
    let (x0, x1) = (groups[0].0, groups[groups.len() - 1].0);
    let pad = if x1 > x0 { 0.05 * (x1 - x0) } else { 0.5 };
    let y_lo = finite
        .iter()
        .map(|p| p.1)
        .chain(stats.iter().map(|s| s.1 - s.2))
        .fold(f64::INFINITY, f64::min);
    let y_hi = finite
        .iter()
        .map(|p| p.1)
        .chain(stats.iter().map(|s| s.1 + s.2))
        .fold(f64::NEG_INFINITY, f64::max);
    let ypad = if y_hi > y_lo {
        0.08 * (y_hi - y_lo)
    } else {
        0.5
    };

    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), (y_lo - ypad)..(y_hi + ypad))
            .map_err(err)?;
        let label_of = |v: &f64| match labels {
            Some(names) => {
                let k = v.round();
                if (v - k).abs() < 1e-9 && k >= 0.0 {
                    names.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            }
            None => format!("{v}"),
        };
        chart
            .configure_mesh()
            .x_desc(x_name)
            .y_desc(y_name)
            .x_label_formatter(&label_of)
            .draw()
            .map_err(err)?;
        let blue = rgb(color::kind_color(0));
        chart
            .draw_series(
                finite
                    .iter()
                    .map(|(x, y)| Circle::new((*x, *y), 3, blue.mix(0.5).filled())),
            )
            .map_err(err)?
            .label("each run")
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, blue.mix(0.5).filled()));
        chart
            .draw_series(stats.iter().map(|(x, m, s)| {
                ErrorBar::new_vertical(*x, m - s, *m, m + s, BLACK.stroke_width(2), 8)
            }))
            .map_err(err)?;
        chart
            .draw_series(segments(
                stats.iter().map(|(x, m, _)| (*x, *m)),
                BLACK.stroke_width(2),
            ))
            .map_err(err)?
            .label("mean ± 1 sd over replicates")
            .legend(line_key(BLACK.stroke_width(2)));
        draw_legend(&mut chart)?;
        root.present().map_err(err)?;
    }
    Ok(Canvas::from_raw(width, height, buffer))
}

/// Throughput against agent count, log-log, one line per named series of `(agents, rate)`.
pub fn plot_throughput(
    series: &[(String, Vec<(f64, f64)>)],
    width: u32,
    height: u32,
) -> Result<Canvas, PlotError> {
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|(_, p)| p.iter().copied())
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && y.is_finite())
        .collect();
    if all.is_empty() {
        return Err(PlotError::Empty);
    }
    register_font();
    let (x0, x1) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (y0, y1) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("swarm bench: agent-steps per second", ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0 / 1.5..x1 * 1.5).log_scale(),
                (y0 / 2.0..y1 * 2.0).log_scale(),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("agents")
            .y_desc("agent-steps / s")
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(err)?;
        for (k, (name, points)) in series.iter().enumerate() {
            let c = rgb(color::kind_color(k));
            chart
                .draw_series(segments(points.iter().copied(), c.stroke_width(2)))
                .map_err(err)?
                .label(name.clone())
                .legend(line_key(c.stroke_width(2)));
            chart
                .draw_series(points.iter().map(|p| Circle::new(*p, 4, c.filled())))
                .map_err(err)?;
        }
        draw_legend(&mut chart)?;
        root.present().map_err(err)?;
    }
    Ok(Canvas::from_raw(width, height, buffer))
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm_core::Boundary;

    /// A vehicle that reverses sharply, again and again, must not draw outside its chart:
    /// no pixel of its colour in the title band above the charts.
    #[test]
    fn sharp_turns_stay_inside_the_chart() {
        // Nearly reversing turns of many angles, as a vehicle bouncing near a light makes,
        // and a vehicle at rest repeating its position.
        let mut path = Vec::new();
        for k in 0..200u64 {
            let t = k as f64;
            let far = DVec2::new(1.0 + 0.7 * (0.37 * t).cos(), 1.0 + 0.7 * (0.37 * t).sin());
            let near = DVec2::new(1.0 + 0.02 * (1.3 * t).cos(), 1.0 + 0.02 * (1.3 * t).sin());
            path.push((3 * k, far));
            path.push((3 * k + 1, near));
            path.push((3 * k + 2, near));
        }
        let paths = vec![(0usize, path)];
        let input = PlotInput {
            bounds: WorldBounds {
                min: DVec2::ZERO,
                max: DVec2::splat(2.0),
                boundary: Boundary::SeedJump,
            },
            sources: &[],
            obstacles: &[],
            paths: &paths,
            kind_names: &["2b".to_string()],
            title: "t",
        };
        let canvas = plot_run(&input, 800, 500).unwrap();
        let ink = color::kind_color(0);
        let stray = (0..800)
            .flat_map(|i| (0..28).map(move |j| (i, j)))
            .filter(|&(i, j)| canvas.pixel(i, j) == ink)
            .count();
        let drawn = (0..800)
            .flat_map(|i| (28..500).map(move |j| (i, j)))
            .filter(|&(i, j)| canvas.pixel(i, j) == ink)
            .count();
        assert!(drawn > 1000, "the path is drawn: {drawn} pixels");
        assert_eq!(stray, 0, "{stray} pixels of the path above the charts");
    }

    /// Obstacles are drawn in grey on the paths panel, in proportion to their area: a box of
    /// a quarter of the world covers about a quarter of the panel's plotting area, a disc and
    /// a segment add more, and without obstacles there is no obstacle fill at all.
    #[test]
    fn obstacles_are_drawn_grey_on_the_paths_panel() {
        let paths = vec![(
            0usize,
            vec![(0, DVec2::new(0.2, 0.2)), (1, DVec2::new(0.3, 0.2))],
        )];
        let quarter = ObstacleShape::Rect {
            center: DVec2::splat(1.5),
            half_size: DVec2::splat(0.5),
            angle: 0.0,
        };
        let more = [
            quarter.clone(),
            ObstacleShape::Circle {
                center: DVec2::new(0.5, 1.5),
                radius: 0.3,
            },
            ObstacleShape::Segment {
                a: DVec2::new(0.2, 0.6),
                b: DVec2::new(0.8, 0.6),
            },
        ];
        let grey = |obstacles: &[ObstacleShape]| {
            let input = PlotInput {
                bounds: WorldBounds {
                    min: DVec2::ZERO,
                    max: DVec2::splat(2.0),
                    boundary: Boundary::Walls,
                },
                sources: &[],
                obstacles,
                paths: &paths,
                kind_names: &["2b".to_string()],
                title: "t",
            };
            let canvas = plot_run(&input, 800, 500).unwrap();
            let fill = (0..800)
                .flat_map(|i| (0..500).map(move |j| (i, j)))
                .filter(|&(i, j)| canvas.pixel(i, j) == color::OBSTACLE)
                .count();
            let edge = (0..800)
                .flat_map(|i| (0..500).map(move |j| (i, j)))
                .filter(|&(i, j)| canvas.pixel(i, j) == color::OBSTACLE_EDGE)
                .count();
            (fill, edge)
        };
        // The edge's grey also appears in antialiased text; the fill's does not.
        let (none_fill, none_edge) = grey(&[]);
        assert_eq!(none_fill, 0);
        // The paths panel is 440 px wide and about 470 high, its plotting area some 370 × 380.
        let (box_fill, box_edge) = grey(std::slice::from_ref(&quarter));
        assert!((25_000..45_000).contains(&box_fill), "{box_fill}");
        assert!(box_edge > none_edge + 400, "{box_edge}");
        let (all_fill, all_edge) = grey(&more);
        let disc = all_fill - box_fill;
        // π 0.3² / 4 of the area is about 7% of it: some 9,000 pixels.
        assert!((6_000..13_000).contains(&disc), "{disc}");
        assert!(all_edge > box_edge + 300, "{all_edge}");
    }
}
