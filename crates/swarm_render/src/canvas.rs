//! An RGB pixel buffer and the antialiased shapes stamped into it every frame.
//!
//! The shapes are drawn from a signed distance evaluated at each pixel centre: coverage is
//! `clamp(0.5 - d, 0, 1)` for a distance `d` in pixels. That gives one-pixel antialiasing at
//! a few operations per pixel, which is what a thousand vehicles per frame need; the static
//! layer (contours, markers) is drawn once with tiny-skia instead.

use glam::DVec2;

use crate::color::Rgb;

/// An opaque RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `color`.
    pub fn filled(width: u32, height: u32, color: Rgb) -> Self {
        let n = width as usize * height as usize;
        let mut data = Vec::with_capacity(n * 3);
        for _ in 0..n {
            data.extend_from_slice(&color.0);
        }
        Canvas {
            width,
            height,
            data,
        }
    }

    /// A canvas from raw RGB bytes.
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Self {
        assert_eq!(data.len(), width as usize * height as usize * 3);
        Canvas {
            width,
            height,
            data,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB bytes, row by row.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// The RGB bytes, consuming the canvas.
    pub fn into_raw(self) -> Vec<u8> {
        self.data
    }

    /// The colour of pixel `(i, j)`.
    pub fn pixel(&self, i: u32, j: u32) -> Rgb {
        let k = (j as usize * self.width as usize + i as usize) * 3;
        Rgb([self.data[k], self.data[k + 1], self.data[k + 2]])
    }

    /// Blends `color` over pixel `(i, j)` with opacity `alpha` in [0, 1].
    #[inline]
    pub fn blend(&mut self, i: usize, j: usize, color: Rgb, alpha: f32) {
        let k = (j * self.width as usize + i) * 3;
        let px = &mut self.data[k..k + 3];
        if alpha >= 1.0 {
            px.copy_from_slice(&color.0);
            return;
        }
        for (dst, src) in px.iter_mut().zip(color.0) {
            let v = f32::from(*dst) + (f32::from(src) - f32::from(*dst)) * alpha;
            *dst = (v + 0.5) as u8;
        }
    }

    /// Blends a uniform colour through a per-pixel coverage mask of the same size.
    pub fn blend_mask(&mut self, mask: &[u8], color: Rgb) {
        // Trails cover little of a frame: 16 pixels at a time, runs of no coverage are
        // skipped whole.
        const RUN: usize = 16;
        for (pixels, coverage) in self.data.chunks_mut(3 * RUN).zip(mask.chunks(RUN)) {
            if coverage.iter().all(|&m| m == 0) {
                continue;
            }
            for (px, &m) in pixels.chunks_exact_mut(3).zip(coverage) {
                blend_pixel(px, color, m);
            }
        }
    }

    /// Pixel index range `[lo, hi)` covering `[centre - reach, centre + reach]` on one axis.
    #[inline]
    fn span(centre: f64, reach: f64, limit: u32) -> (usize, usize) {
        let lo = (centre - reach - 1.0).floor().max(0.0);
        let hi = (centre + reach + 1.0).ceil().min(f64::from(limit));
        if lo >= hi || lo.is_nan() || hi.is_nan() {
            return (0, 0);
        }
        (lo as usize, hi as usize)
    }

    /// Draws the segment from `a` to `b` (pixels), `width` pixels wide with round ends,
    /// antialiased by each pixel centre's distance to it.
    pub fn line(&mut self, a: DVec2, b: DVec2, width: f64, color: Rgb, opacity: f32) {
        let half = 0.5 * width;
        let (i0, i1) = Self::span(
            0.5 * (a.x + b.x),
            0.5 * (a.x - b.x).abs() + half,
            self.width,
        );
        let (j0, j1) = Self::span(
            0.5 * (a.y + b.y),
            0.5 * (a.y - b.y).abs() + half,
            self.height,
        );
        let e = b - a;
        let len2 = e.length_squared();
        for j in j0..j1 {
            for i in i0..i1 {
                let p = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
                let t = if len2 > 0.0 {
                    ((p - a).dot(e) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (p - (a + t * e)).length();
                let cover = (half + 0.5 - d).clamp(0.0, 1.0) as f32;
                if cover > 0.0 {
                    self.blend(i, j, color, cover * opacity);
                }
            }
        }
    }

    /// Stamps an axis-aligned ellipse with semi-axes `radii` (pixels) at `centre`: filled when
    /// `ring` is `None`, or only a ring of the given width along its edge.
    pub fn ellipse(
        &mut self,
        centre: DVec2,
        radii: DVec2,
        ring: Option<f64>,
        color: Rgb,
        opacity: f32,
    ) {
        match ring {
            None => self.disc(centre, radii, Some(color), None, opacity),
            Some(width) => self.disc(centre, radii, None, Some((width, color)), opacity),
        }
    }

    /// Stamps an ellipse with an optional fill and an optional ring along its edge, in one
    /// pass. Rows are clipped to the ellipse's extent, pixels well inside the edge take the
    /// fill directly, and only pixels near the edge evaluate the distance.
    pub fn disc(
        &mut self,
        centre: DVec2,
        radii: DVec2,
        fill: Option<Rgb>,
        ring: Option<(f64, Rgb)>,
        opacity: f32,
    ) {
        if !(centre.is_finite() && radii.is_finite() && radii.min_element() > 0.0) {
            return;
        }
        let half = ring.map_or(0.0, |(w, _)| 0.5 * w);
        let outer = radii + DVec2::splat(half + 1.0);
        let inner = radii - DVec2::splat(half + 1.0);
        let (j0, j1) = Self::span(centre.y, outer.y, self.height);
        let inv = DVec2::new(1.0 / radii.x, 1.0 / radii.y);
        let inv2 = inv * inv;
        let min_radius = radii.min_element();
        for j in j0..j1 {
            let dy = j as f64 + 0.5 - centre.y;
            let ty = dy / outer.y;
            if ty.abs() >= 1.0 {
                continue;
            }
            let reach = outer.x * (1.0 - ty * ty).sqrt();
            let inside = if inner.min_element() > 0.0 && (dy / inner.y).abs() < 1.0 {
                inner.x * (1.0 - (dy / inner.y).powi(2)).sqrt()
            } else {
                -1.0
            };
            let (i0, i1) = Self::span(centre.x, reach, self.width);
            for i in i0..i1 {
                let dx = i as f64 + 0.5 - centre.x;
                if dx.abs() < inside {
                    if let Some(color) = fill {
                        self.blend(i, j, color, opacity);
                    }
                    continue;
                }
                let d = ellipse_distance(dx, dy, inv, inv2, min_radius);
                if let Some(color) = fill {
                    let coverage = (0.5 - d).clamp(0.0, 1.0) as f32;
                    if coverage > 0.0 {
                        self.blend(i, j, color, coverage * opacity);
                    }
                }
                if let Some((_, color)) = ring {
                    let coverage = (0.5 - (d.abs() - half)).clamp(0.0, 1.0) as f32;
                    if coverage > 0.0 {
                        self.blend(i, j, color, coverage * opacity);
                    }
                }
            }
        }
    }

    /// Stamps a pre-rasterised disc at `centre`: its fill in `fill`, its ring in `ring`.
    pub fn stamp(&mut self, sprite: &DiscSprite, centre: DVec2, fill: Rgb, ring: Rgb) {
        if !centre.is_finite() {
            return;
        }
        if let Some((radii, ring_width)) = sprite.direct {
            self.disc(
                centre,
                radii,
                Some(fill),
                ring_width.map(|w| (w, ring)),
                1.0,
            );
            return;
        }
        // Far outside the image nothing is drawn, and pixel indices stay far from overflow.
        let margin = sprite.reach as f64 + 2.0;
        if !(centre.x > -margin
            && centre.y > -margin
            && centre.x < f64::from(self.width) + margin
            && centre.y < f64::from(self.height) + margin)
        {
            return;
        }
        let sub = DiscSprite::SUBPIXELS as f64;
        let (ix, iy) = (centre.x.floor(), centre.y.floor());
        let fx = (((centre.x - ix) * sub) as usize).min(DiscSprite::SUBPIXELS - 1);
        let fy = (((centre.y - iy) * sub) as usize).min(DiscSprite::SUBPIXELS - 1);
        let (fill_mask, ring_mask) = &sprite.bytes[fy * DiscSprite::SUBPIXELS + fx];
        let spans = &sprite.spans[fy * DiscSprite::SUBPIXELS + fx];
        let side = sprite.side as i64;
        // The two colours repeated along a row of the sprite, byte by byte.
        let (mut fills, mut rings) = (
            [0u8; 3 * DiscSprite::MAX_SIDE],
            [0u8; 3 * DiscSprite::MAX_SIDE],
        );
        for (f, r) in fills[..3 * sprite.side]
            .chunks_exact_mut(3)
            .zip(rings[..3 * sprite.side].chunks_exact_mut(3))
        {
            f.copy_from_slice(&fill.0);
            r.copy_from_slice(&ring.0);
        }
        let (x0, y0) = (ix as i64 - sprite.reach, iy as i64 - sprite.reach);
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        if x0 >= w || y0 >= h || x0 + side <= 0 || y0 + side <= 0 {
            return;
        }
        for sy in 0..side {
            let y = y0 + sy;
            if y < 0 || y >= h {
                continue;
            }
            let span = spans[sy as usize];
            let sx0 = (-x0).max(span.start as i64);
            let sx1 = (w - x0).min(span.end as i64);
            if sx0 >= sx1 {
                continue;
            }
            // The row in three parts, as slices so the loops need no bounds checks: blended
            // edges, and between them the solid run, which takes the fill as it is (what a
            // blend at full coverage with no ring gives).
            let (a, b) = (span.solid.0 as i64, span.solid.1 as i64);
            let (a, b) = (a.clamp(sx0, sx1), b.clamp(sx0, sx1).max(a.clamp(sx0, sx1)));
            // Pixel and mask indices of columns, from the row's origin (which may lie left
            // of the image; every column used is inside it).
            let pixel = |c: i64| (y * w + x0 + c) as usize;
            let mask = |c: i64| (sy * side + c) as usize;
            for (p, q) in [(sx0, a), (b, sx1)] {
                if p >= q {
                    continue;
                }
                // Byte by byte over the run, each channel with its pixel's coverage, which
                // the compiler vectorises; fill first, then ring, as pixel by pixel.
                let bytes = &mut self.data[3 * pixel(p)..3 * pixel(q)];
                let n = bytes.len();
                blend_bytes(bytes, &fills[..n], &fill_mask[3 * mask(p)..3 * mask(q)]);
                if !ring_mask.is_empty() {
                    blend_bytes(bytes, &rings[..n], &ring_mask[3 * mask(p)..3 * mask(q)]);
                }
            }
            for px in self.data[3 * pixel(a)..3 * pixel(b)].chunks_exact_mut(3) {
                px.copy_from_slice(&fill.0);
            }
        }
    }

    /// Stamps a filled triangle with antialiased edges (vertices in pixels, either winding).
    pub fn triangle(&mut self, p: [DVec2; 3], color: Rgb, opacity: f32) {
        let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        if !area.is_finite() || area.abs() < 1e-12 {
            return;
        }
        let sign = area.signum();
        // Outward unit normals and offsets of the three edges.
        let edges: [(DVec2, f64); 3] = std::array::from_fn(|k| {
            let (a, b) = (p[k], p[(k + 1) % 3]);
            let n = DVec2::new(b.y - a.y, a.x - b.x) * sign;
            let n = n / n.length();
            (n, n.dot(a))
        });
        let lo = p[0].min(p[1]).min(p[2]);
        let hi = p[0].max(p[1]).max(p[2]);
        let (i0, i1) = Self::span(0.5 * (lo.x + hi.x), 0.5 * (hi.x - lo.x), self.width);
        let (j0, j1) = Self::span(0.5 * (lo.y + hi.y), 0.5 * (hi.y - lo.y), self.height);
        for j in j0..j1 {
            for i in i0..i1 {
                let q = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
                let d = edges
                    .iter()
                    .map(|(n, off)| n.dot(q) - off)
                    .fold(f64::MIN, f64::max);
                let coverage = (0.5 - d).clamp(0.0, 1.0) as f32;
                if coverage > 0.0 {
                    self.blend(i, j, color, coverage * opacity);
                }
            }
        }
    }
}

/// A disc with a ring along its edge, rasterised once for each of a grid of sub-pixel
/// centre offsets, so that stamping it costs two table lookups per pixel. A disc too large to
/// rasterise ahead (more than [`DiscSprite::MAX_REACH`] pixels across its radius) is drawn
/// directly instead, clipped to the image, so that its cost is bounded by the image and not
/// by the disc.
#[derive(Clone, Debug)]
pub struct DiscSprite {
    /// The radii and ring width of a disc drawn directly.
    direct: Option<(DVec2, Option<f64>)>,
    side: usize,
    reach: i64,
    /// Per sub-pixel offset: fill coverage and ring coverage, `side × side` pixels each, each
    /// pixel's byte repeated for its three channels (the ring empty when there is none).
    bytes: Vec<(Vec<u8>, Vec<u8>)>,
    /// Per sub-pixel offset and row: the columns holding any coverage.
    spans: Vec<Vec<RowSpan>>,
}

/// The columns of one row of a sprite: `[start, end)` hold any coverage, and `solid` is a
/// run within them of fill alone at full coverage.
#[derive(Clone, Copy, Debug)]
struct RowSpan {
    start: usize,
    solid: (usize, usize),
    end: usize,
}

impl DiscSprite {
    /// Sub-pixel positions per axis: the centre is placed to within 1/8 pixel.
    pub const SUBPIXELS: usize = 4;

    /// The largest reach in pixels rasterised ahead: 16 tables of 2 × 258² pixels, three
    /// bytes each, 6.4 MB.
    pub const MAX_REACH: i64 = 128;

    /// The largest side of a sprite rasterised ahead.
    const MAX_SIDE: usize = 2 * Self::MAX_REACH as usize + 2;

    /// Rasterises an ellipse with semi-axes `radii` and, when `ring_width` is given, a ring
    /// of that many pixels along its edge.
    pub fn new(radii: DVec2, ring_width: Option<f64>) -> Self {
        let radii = radii.max(DVec2::splat(0.5));
        let half = 0.5 * ring_width.unwrap_or(0.0);
        let reach = radii.max_element() + half + 2.0;
        if reach.is_nan() || reach > Self::MAX_REACH as f64 {
            return DiscSprite {
                direct: Some((radii, ring_width)),
                side: 0,
                reach: 0,
                bytes: Vec::new(),
                spans: Vec::new(),
            };
        }
        let reach = reach.ceil() as i64;
        let side = (2 * reach + 2) as usize;
        let inv = DVec2::new(1.0 / radii.x, 1.0 / radii.y);
        let inv2 = inv * inv;
        let sub = Self::SUBPIXELS;
        let mut masks = Vec::with_capacity(sub * sub);
        let mut spans = Vec::with_capacity(sub * sub);
        for fy in 0..sub {
            for fx in 0..sub {
                let cx = reach as f64 + (fx as f64 + 0.5) / sub as f64;
                let cy = reach as f64 + (fy as f64 + 0.5) / sub as f64;
                let mut fill = vec![0u8; side * side];
                let mut ring = vec![0u8; side * side];
                for j in 0..side {
                    for i in 0..side {
                        let (dx, dy) = (i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
                        let d = ellipse_distance(dx, dy, inv, inv2, radii.min_element());
                        let to_u8 = |c: f64| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                        fill[j * side + i] = to_u8(0.5 - d);
                        ring[j * side + i] = to_u8(0.5 - (d.abs() - half));
                    }
                }
                if ring_width.is_none() {
                    ring.clear();
                }
                let rows = (0..side)
                    .map(|j| {
                        let covered = |i: &usize| {
                            fill[j * side + i] > 0 || ring.get(j * side + i).is_some_and(|&c| c > 0)
                        };
                        let start = (0..side).find(covered).unwrap_or(0);
                        let end = (0..side)
                            .rev()
                            .find(covered)
                            .map_or(0, |i| i + 1)
                            .max(start);
                        // The longest run that is fill alone at full coverage, which a
                        // stamp writes without blending.
                        let solid = |i: usize| {
                            fill[j * side + i] == 255
                                && ring.get(j * side + i).is_none_or(|&c| c == 0)
                        };
                        let (mut best, mut run) = ((start, start), start);
                        for i in start..end {
                            if !solid(i) {
                                run = i + 1;
                            } else if i + 1 - run > best.1 - best.0 {
                                best = (run, i + 1);
                            }
                        }
                        RowSpan {
                            start,
                            solid: best,
                            end,
                        }
                    })
                    .collect();
                masks.push((fill, ring));
                spans.push(rows);
            }
        }
        let triple = |m: &Vec<u8>| m.iter().flat_map(|&c| [c; 3]).collect::<Vec<u8>>();
        let bytes = masks.iter().map(|(f, r)| (triple(f), triple(r))).collect();
        DiscSprite {
            direct: None,
            side,
            reach,
            bytes,
            spans,
        }
    }
}

/// The approximate signed distance in pixels from offset `(dx, dy)` to the edge of an
/// ellipse, negative inside: the implicit function divided by its gradient's length.
#[inline]
fn ellipse_distance(dx: f64, dy: f64, inv: DVec2, inv2: DVec2, min_radius: f64) -> f64 {
    let f = ((dx * inv.x).powi(2) + (dy * inv.y).powi(2)).sqrt();
    let g = ((dx * inv2.x).powi(2) + (dy * inv2.y).powi(2)).sqrt();
    if g < 1e-12 {
        return -min_radius;
    }
    (f - 1.0) * f / g
}

/// A single-channel coverage layer, combined by maximum so the order in which marks are
/// added does not matter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Mask {
    /// An empty mask.
    pub fn new(width: u32, height: u32) -> Self {
        Mask {
            width,
            height,
            data: vec![0; width as usize * height as usize],
        }
    }

    /// The coverage bytes, row by row.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// Replaces the coverage with `bytes`; false, changing nothing, when the size differs.
    pub fn restore(&mut self, bytes: &[u8]) -> bool {
        if bytes.len() != self.data.len() {
            return false;
        }
        self.data.copy_from_slice(bytes);
        true
    }

    /// Adds a round dot of `radius` pixels at `centre` with peak coverage `opacity`.
    pub fn dot(&mut self, centre: DVec2, radius: f64, opacity: f32) {
        self.dot_with(centre, radius, opacity, |_, _| {});
    }

    /// [`Mask::dot`], calling `raised(k, coverage)` for every pixel `k` (row-major) whose
    /// coverage it raised.
    fn dot_with(
        &mut self,
        centre: DVec2,
        radius: f64,
        opacity: f32,
        mut raised: impl FnMut(usize, u8),
    ) {
        if !(centre.is_finite() && radius.is_finite()) {
            return;
        }
        let (i0, i1) = Canvas::span(centre.x, radius, self.width);
        let (j0, j1) = Canvas::span(centre.y, radius, self.height);
        for j in j0..j1 {
            let dy = j as f64 + 0.5 - centre.y;
            for i in i0..i1 {
                let dx = i as f64 + 0.5 - centre.x;
                let d = (dx * dx + dy * dy).sqrt() - radius;
                let coverage = (0.5 - d).clamp(0.0, 1.0) as f32 * opacity;
                let v = (coverage * 255.0 + 0.5) as u8;
                let k = j * self.width as usize + i;
                if v > self.data[k] {
                    self.data[k] = v;
                    raised(k, v);
                }
            }
        }
    }

    /// [`Mask::dot`], keeping `layer` equal to `base` blended with `color` through this mask
    /// (what [`Canvas::blend_mask`] of `base` gives): only the pixels the dot raised are
    /// blended again, each from its `base` pixel.
    pub fn dot_onto(
        &mut self,
        layer: &mut Canvas,
        base: &Canvas,
        color: Rgb,
        centre: DVec2,
        radius: f64,
        opacity: f32,
    ) {
        self.dot_with(centre, radius, opacity, |k, v| {
            let px = &mut layer.data[3 * k..3 * k + 3];
            px.copy_from_slice(&base.data[3 * k..3 * k + 3]);
            blend_pixel(px, color, v);
        });
    }
}

/// Blends `colors` over `bytes` with the coverage `cover` of each, byte for byte: what
/// [`blend_pixel`] gives, since its formula leaves a byte as it is at coverage 0 and makes it
/// the colour at 255 without the two special cases, which keeps the loop free of branches.
#[inline(always)]
fn blend_bytes(bytes: &mut [u8], colors: &[u8], cover: &[u8]) {
    for ((d, &c), &m) in bytes.iter_mut().zip(colors).zip(cover) {
        // At most 255 · 255 + 127, within 16 bits.
        let (a, d16, c16) = (u16::from(m), u16::from(*d), u16::from(c));
        *d = ((d16 * (255 - a) + c16 * a + 127) / 255) as u8;
    }
}

/// Blends `color` over the RGB pixel `px` with an 8-bit coverage (none at 0, all at 255).
#[inline(always)]
fn blend_pixel(px: &mut [u8], color: Rgb, coverage: u8) {
    match coverage {
        0 => {}
        255 => px.copy_from_slice(&color.0),
        _ => blend_bytes(px, &color.0, &[coverage; 3]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stamp written the plain way: every pixel of the sprite's square, fill then ring.
    fn stamp_plainly(c: &mut Canvas, sprite: &DiscSprite, centre: DVec2, fill: Rgb, ring: Rgb) {
        let sub = DiscSprite::SUBPIXELS as f64;
        let (ix, iy) = (centre.x.floor(), centre.y.floor());
        let fx = (((centre.x - ix) * sub) as usize).min(DiscSprite::SUBPIXELS - 1);
        let fy = (((centre.y - iy) * sub) as usize).min(DiscSprite::SUBPIXELS - 1);
        let (fills, rings) = &sprite.bytes[fy * DiscSprite::SUBPIXELS + fx];
        let side = sprite.side as i64;
        let (x0, y0) = (ix as i64 - sprite.reach, iy as i64 - sprite.reach);
        for sy in 0..side {
            for sx in 0..side {
                let (x, y) = (x0 + sx, y0 + sy);
                if x < 0 || y < 0 || x >= i64::from(c.width) || y >= i64::from(c.height) {
                    continue;
                }
                let k = (y * i64::from(c.width) + x) as usize;
                // Each pixel's coverage, from the first of its three channel bytes.
                let m = 3 * (sy * side + sx) as usize;
                blend_pixel(&mut c.data[3 * k..3 * k + 3], fill, fills[m]);
                if let Some(&r) = rings.get(m) {
                    blend_pixel(&mut c.data[3 * k..3 * k + 3], ring, r);
                }
            }
        }
    }

    #[test]
    fn stamps_by_runs_equal_stamps_pixel_by_pixel() {
        let mut next = crate::canvas::tests::uniform(7);
        let sprites = [
            DiscSprite::new(DVec2::splat(12.8), Some(1.5)),
            DiscSprite::new(DVec2::new(6.0, 3.0), None),
            DiscSprite::new(DVec2::splat(2.2), Some(0.8)),
            DiscSprite::new(DVec2::splat(0.7), None),
        ];
        let (fill, ring) = (Rgb([200, 120, 30]), Rgb([10, 60, 200]));
        for sprite in &sprites {
            let mut fast = Canvas::filled(61, 47, Rgb([250, 250, 245]));
            let mut plain = fast.clone();
            for _ in 0..200 {
                // Centres in and around the image, so that clipping on every side is met.
                let centre = DVec2::new(next() * 90.0 - 15.0, next() * 76.0 - 15.0);
                fast.stamp(sprite, centre, fill, ring);
                stamp_plainly(&mut plain, sprite, centre, fill, ring);
            }
            assert!(fast == plain, "a sprite of reach {}", sprite.reach);
            assert_ne!(fast, Canvas::filled(61, 47, Rgb([250, 250, 245])));
        }
    }

    /// Uniform numbers in [0, 1) from a xorshift stream.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// How much black ink a white canvas holds, in pixels' worth.
    fn ink(c: &Canvas) -> f64 {
        c.as_raw()
            .chunks(3)
            .map(|p| 1.0 - f64::from(p[0]) / 255.0)
            .sum()
    }

    #[test]
    fn a_filled_circle_covers_its_area() {
        let mut c = Canvas::filled(40, 40, Rgb([255, 255, 255]));
        c.ellipse(
            DVec2::new(20.0, 20.0),
            DVec2::splat(10.0),
            None,
            Rgb([0, 0, 0]),
            1.0,
        );
        let ink = ink(&c);
        let area = std::f64::consts::PI * 100.0;
        assert!((ink - area).abs() < 0.01 * area, "{ink} vs {area}");
        assert_eq!(c.pixel(20, 20), Rgb([0, 0, 0]));
        assert_eq!(c.pixel(20, 5), Rgb([255, 255, 255]));
    }

    #[test]
    fn shapes_off_the_canvas_are_clipped() {
        let mut c = Canvas::filled(8, 8, Rgb([255, 255, 255]));
        c.ellipse(
            DVec2::new(-50.0, 3.0),
            DVec2::splat(2.0),
            None,
            Rgb([0, 0, 0]),
            1.0,
        );
        c.ellipse(
            DVec2::new(1e300, -1e300),
            DVec2::splat(2.0),
            Some(1.0),
            Rgb([0, 0, 0]),
            1.0,
        );
        c.triangle(
            [
                DVec2::new(-9.0, -9.0),
                DVec2::new(-8.0, -9.0),
                DVec2::new(-9.0, -8.0),
            ],
            Rgb([0, 0, 0]),
            1.0,
        );
        assert!(c.as_raw().iter().all(|&v| v == 255));
        c.ellipse(
            DVec2::new(0.0, 0.0),
            DVec2::splat(3.0),
            None,
            Rgb([0, 0, 0]),
            1.0,
        );
        assert_eq!(c.pixel(0, 0), Rgb([0, 0, 0]));
    }

    #[test]
    fn a_stamped_sprite_matches_the_direct_disc() {
        let (fill, ring) = (Rgb([100, 150, 200]), Rgb([0, 0, 0]));
        let centre = DVec2::new(20.375, 19.125);
        let mut direct = Canvas::filled(40, 40, Rgb([255, 255, 255]));
        direct.disc(
            centre,
            DVec2::new(9.0, 6.0),
            Some(fill),
            Some((1.5, ring)),
            1.0,
        );
        let mut stamped = Canvas::filled(40, 40, Rgb([255, 255, 255]));
        stamped.stamp(
            &DiscSprite::new(DVec2::new(9.0, 6.0), Some(1.5)),
            centre,
            fill,
            ring,
        );
        let worst = direct
            .as_raw()
            .iter()
            .zip(stamped.as_raw())
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .max()
            .unwrap();
        assert!(worst <= 3, "largest channel difference {worst}");
        // Off the canvas and at non-finite positions nothing is drawn and nothing panics.
        let mut c = Canvas::filled(8, 8, Rgb([255, 255, 255]));
        let sprite = DiscSprite::new(DVec2::splat(3.0), Some(1.0));
        for p in [
            DVec2::new(-40.0, 3.0),
            DVec2::new(3.0, 1e12),
            DVec2::new(f64::NAN, 0.0),
        ] {
            c.stamp(&sprite, p, fill, ring);
        }
        assert!(c.as_raw().iter().all(|&v| v == 255));
        c.stamp(&sprite, DVec2::new(0.2, 7.9), fill, ring);
        assert_ne!(c.pixel(0, 7), Rgb([255, 255, 255]));
    }

    #[test]
    fn triangle_covers_half_its_bounding_square() {
        let mut c = Canvas::filled(20, 20, Rgb([255, 255, 255]));
        c.triangle(
            [
                DVec2::new(0.0, 0.0),
                DVec2::new(20.0, 0.0),
                DVec2::new(0.0, 20.0),
            ],
            Rgb([0, 0, 0]),
            1.0,
        );
        let ink = ink(&c);
        assert!((ink - 200.0).abs() < 4.0, "{ink}");
    }

    /// Trails kept up to date dot by dot give the layer that blending the whole mask over
    /// the background gives, byte for byte, after dots that overlap, repeat and leave the
    /// image.
    #[test]
    fn dots_onto_a_layer_equal_blending_the_whole_mask() {
        let (w, h) = (97, 61);
        let mut base = Canvas::filled(w, h, Rgb([240, 235, 220]));
        base.disc(
            DVec2::new(40.0, 30.0),
            DVec2::splat(20.0),
            Some(Rgb([20, 90, 160])),
            None,
            0.7,
        );
        let (mut a, mut b) = (Mask::new(w, h), Mask::new(w, h));
        let mut layer = base.clone();
        let trail = Rgb([60, 60, 60]);
        for k in 0..400u32 {
            let t = f64::from(k);
            let c = DVec2::new(
                48.0 + 55.0 * (0.11 * t).cos(),
                30.0 + 36.0 * (0.07 * t).sin(),
            );
            let (radius, opacity) = (
                0.7 + 0.4 * (t * 0.3).sin().abs(),
                0.2 + 0.6 * ((k % 7) as f32 / 7.0),
            );
            a.dot(c, radius, opacity);
            b.dot_onto(&mut layer, &base, trail, c, radius, opacity);
        }
        assert_eq!(a.as_raw(), b.as_raw());
        let mut whole = base.clone();
        whole.blend_mask(a.as_raw(), trail);
        assert!(whole.as_raw() == layer.as_raw(), "the layers differ");
        assert!(whole.as_raw() != base.as_raw(), "the dots drew nothing");
    }
}
