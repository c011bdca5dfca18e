//! Colours: the field's colour map and one colour per vehicle kind, none of them near the
//! pure red that belongs to the sensors alone.

/// An opaque 8-bit RGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub [u8; 3]);

impl Rgb {
    /// Linear interpolation from `self` (t = 0) to `other` (t = 1).
    pub fn mix(self, other: Rgb, t: f64) -> Rgb {
        let t = t.clamp(0.0, 1.0);
        let ch = |i: usize| {
            (f64::from(self.0[i]) + (f64::from(other.0[i]) - f64::from(self.0[i])) * t).round()
                as u8
        };
        Rgb([ch(0), ch(1), ch(2)])
    }
}

/// The sensors' colour, as in the seed's `color = 'red'`.
pub const SENSOR_RED: Rgb = Rgb([255, 0, 0]);
/// The wheels' colour.
pub const WHEEL_BLACK: Rgb = Rgb([0, 0, 0]);
/// The background.
pub const BACKGROUND: Rgb = Rgb([255, 255, 255]);
/// Trails of past positions, the seed's black dots.
pub const TRAIL: Rgb = Rgb([40, 40, 40]);
/// Text, axes and outlines.
pub const INK: Rgb = Rgb([30, 30, 30]);
/// Source markers.
pub const SOURCE_FILL: Rgb = Rgb([255, 200, 40]);
/// A proximity sensor's ray.
pub const RAY: Rgb = Rgb([235, 125, 20]);
/// The fill of obstacles.
pub const OBSTACLE: Rgb = Rgb([150, 150, 150]);
/// The outline of obstacles, and thin walls.
pub const OBSTACLE_EDGE: Rgb = Rgb([90, 90, 90]);

/// Ten evenly spaced stops of a perceptually uniform blue–green–yellow map (viridis), which
/// contains no red.
const FIELD_STOPS: [Rgb; 10] = [
    Rgb([0x44, 0x01, 0x54]),
    Rgb([0x48, 0x28, 0x78]),
    Rgb([0x3e, 0x49, 0x89]),
    Rgb([0x31, 0x68, 0x8e]),
    Rgb([0x26, 0x82, 0x8e]),
    Rgb([0x1f, 0x9e, 0x89]),
    Rgb([0x35, 0xb7, 0x79]),
    Rgb([0x6e, 0xce, 0x58]),
    Rgb([0xb5, 0xde, 0x2b]),
    Rgb([0xfd, 0xe7, 0x25]),
];

/// The field colour map at `t` in [0, 1].
pub fn field_color(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (FIELD_STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(FIELD_STOPS.len() - 2);
    FIELD_STOPS[i].mix(FIELD_STOPS[i + 1], x - i as f64)
}

/// Kind colours, assigned in the order kinds first appear in the scenario.
const KIND_COLORS: [Rgb; 8] = [
    Rgb([31, 119, 180]),  // blue
    Rgb([235, 165, 30]),  // amber
    Rgb([44, 160, 44]),   // green
    Rgb([148, 103, 189]), // purple
    Rgb([23, 190, 207]),  // cyan
    Rgb([140, 86, 75]),   // brown
    Rgb([227, 119, 194]), // pink
    Rgb([127, 127, 127]), // grey
];

/// The colour of the `index`-th vehicle kind.
pub fn kind_color(index: usize) -> Rgb {
    KIND_COLORS[index % KIND_COLORS.len()]
}

/// How far a colour is from pure red, as a Euclidean distance in 8-bit RGB.
pub fn distance_to_red(c: Rgb) -> f64 {
    let [r, g, b] = c.0.map(f64::from);
    ((255.0 - r).powi(2) + g * g + b * b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_map_or_kind_colour_is_near_red() {
        for i in 0..=100 {
            let c = field_color(f64::from(i) / 100.0);
            assert!(distance_to_red(c) > 150.0, "{c:?}");
        }
        for i in 0..KIND_COLORS.len() {
            assert!(
                distance_to_red(kind_color(i)) > 150.0,
                "{:?}",
                kind_color(i)
            );
        }
        for c in [TRAIL, INK, SOURCE_FILL, WHEEL_BLACK] {
            assert!(distance_to_red(c) > 150.0, "{c:?}");
        }
    }
}
