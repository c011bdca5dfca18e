//! PNG encoding.

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use crate::canvas::Canvas;

/// Encodes a canvas as an 8-bit RGB PNG with fast compression and the `Sub` filter.
///
/// `CompressionType::Default` costs about 13 times as long for files a few percent smaller;
/// the adaptive filter choice costs about 40% more than `Sub` (2.1 ms against 1.5 ms for a
/// 512×512 frame of a thousand vehicles here) for files about 7% smaller.
pub fn encode_png(canvas: &Canvas) -> Result<Vec<u8>, image::ImageError> {
    let mut out = Vec::with_capacity(canvas.as_raw().len() / 4);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub).write_image(
        canvas.as_raw(),
        canvas.width(),
        canvas.height(),
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}
