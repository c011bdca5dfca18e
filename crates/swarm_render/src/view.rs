//! Where the world lands on the image.

use glam::DVec2;
use serde::Serialize;

/// The mapping from world coordinates to continuous pixel coordinates.
///
/// A world point `(x, y)` lands at column `a*x + b*y + c` and row `d*x + e*y + f`; pixel
/// `(i, j)` covers `[i, i+1) × [j, j+1)`. World +y points up and image rows grow downwards,
/// so `e < 0`. The world rectangle exactly fills the plot rectangle, as the seed's
/// `plt.axis([0, 2, 0, 2])` does, so the two axes may have different scales.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Viewport {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The plot rectangle in pixels: left, top, right, bottom.
    pub plot: [f64; 4],
    /// The world rectangle's lower-left corner.
    pub world_min: DVec2,
    /// The world rectangle's upper-right corner.
    pub world_max: DVec2,
}

impl Viewport {
    /// A viewport whose plot rectangle is the image minus `margins` (left, top, right, bottom).
    pub fn new(
        width: u32,
        height: u32,
        world_min: DVec2,
        world_max: DVec2,
        margins: [f64; 4],
    ) -> Self {
        let plot = [
            margins[0],
            margins[1],
            f64::from(width) - margins[2],
            f64::from(height) - margins[3],
        ];
        Viewport {
            width,
            height,
            plot,
            world_min,
            world_max,
        }
    }

    /// The coefficients `[a, b, c, d, e, f]` of the world-to-pixel map.
    pub fn world_to_pixel(&self) -> [f64; 6] {
        let [left, top, right, bottom] = self.plot;
        let a = (right - left) / (self.world_max.x - self.world_min.x);
        let e = -(bottom - top) / (self.world_max.y - self.world_min.y);
        let c = left - a * self.world_min.x;
        let f = bottom - e * self.world_min.y;
        [a, 0.0, c, 0.0, e, f]
    }

    /// Pixels per world unit along x and along y (both positive).
    pub fn scale(&self) -> DVec2 {
        let [a, _, _, _, e, _] = self.world_to_pixel();
        DVec2::new(a, -e)
    }

    /// The continuous pixel position of world point `p`.
    #[inline]
    pub fn to_pixel(&self, p: DVec2) -> DVec2 {
        let [a, b, c, d, e, f] = self.world_to_pixel();
        DVec2::new(a * p.x + b * p.y + c, d * p.x + e * p.y + f)
    }

    /// The world point at the centre of pixel `(i, j)`.
    pub fn pixel_centre_to_world(&self, i: u32, j: u32) -> DVec2 {
        let [a, _, c, _, e, f] = self.world_to_pixel();
        DVec2::new((f64::from(i) + 0.5 - c) / a, (f64::from(j) + 0.5 - f) / e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_map_to_the_plot_rectangle() {
        let v = Viewport::new(
            640,
            480,
            DVec2::ZERO,
            DVec2::splat(2.0),
            [50.0, 30.0, 10.0, 40.0],
        );
        assert_eq!(v.to_pixel(DVec2::new(0.0, 0.0)), DVec2::new(50.0, 440.0));
        assert_eq!(v.to_pixel(DVec2::new(2.0, 2.0)), DVec2::new(630.0, 30.0));
        let [_, _, _, _, e, _] = v.world_to_pixel();
        assert!(e < 0.0);
        let w = v.pixel_centre_to_world(100, 200);
        let p = v.to_pixel(w);
        assert!((p.x - 100.5).abs() < 1e-9 && (p.y - 200.5).abs() < 1e-9);
    }
}
