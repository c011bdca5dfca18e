//! Text from the bundled DejaVu Sans font, for titles, tick labels and the step counter.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

use crate::canvas::Canvas;
use crate::color::Rgb;

/// The bundled font (DejaVu Sans; its licence is beside it in `assets/fonts/`).
pub const FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The bundled font, parsed.
pub fn font() -> FontRef<'static> {
    // The bytes are compiled in and checked by a test, so parsing cannot fail at run time.
    FontRef::try_from_slice(FONT_BYTES).expect("the bundled font parses")
}

/// Horizontal placement of a text relative to its anchor point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    /// The anchor is the left end.
    Left,
    /// The anchor is the middle.
    Centre,
    /// The anchor is the right end.
    Right,
}

/// The width in pixels of `text` at `size`.
pub fn text_width(text: &str, size: f32) -> f32 {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(size));
    text.chars()
        .map(|c| scaled.h_advance(font.glyph_id(c)))
        .sum()
}

/// Draws `text` with its vertical middle at `y` and its horizontal anchor at `x`.
pub fn draw_text(
    canvas: &mut Canvas,
    text: &str,
    x: f32,
    y: f32,
    size: f32,
    align: Align,
    color: Rgb,
) {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(size));
    let width = text_width(text, size);
    let mut pen = match align {
        Align::Left => x,
        Align::Centre => x - 0.5 * width,
        Align::Right => x - width,
    };
    // Centre the cap height on y.
    let baseline = y + 0.5 * 0.72 * size;
    let (w, h) = (canvas.width() as i64, canvas.height() as i64);
    for c in text.chars() {
        let id = font.glyph_id(c);
        let glyph = id.with_scale_and_position(PxScale::from(size), point(pen, baseline));
        pen += scaled.h_advance(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue;
        };
        let bounds = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let i = bounds.min.x as i64 + i64::from(gx);
            let j = bounds.min.y as i64 + i64::from(gy);
            if (0..w).contains(&i) && (0..h).contains(&j) && coverage > 0.0 {
                canvas.blend(i as usize, j as usize, color, coverage.min(1.0));
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_font_draws_ink() {
        assert!(FontRef::try_from_slice(FONT_BYTES).is_ok());
        let mut c = Canvas::filled(60, 20, Rgb([255, 255, 255]));
        draw_text(
            &mut c,
            "x 1.5",
            2.0,
            10.0,
            12.0,
            Align::Left,
            Rgb([0, 0, 0]),
        );
        let dark = c.as_raw().chunks(3).filter(|p| p[0] < 128).count();
        assert!(dark > 10, "{dark} dark pixels");
        assert!(text_width("1.5", 12.0) > 10.0);
    }
}
