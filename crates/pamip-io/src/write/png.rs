//! PNG output: one level per file, same channel count as the input, 8 or 16 bits.
//!
//! `U8` is written as 8-bit, `U16` as 16-bit, and `F32` as 16-bit too (PNG has no float
//! samples; values are clamped to `[0, 1]`). Channels: 1 = grey, 2 = grey + alpha, 3 = RGB,
//! 4 = RGBA. No colour chunks (`sRGB`, `gAMA`) are written: readers assume sRGB, which is what
//! 8-bit colour data holds.

use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

use super::{atomic_write, check_level, quantize_u16, quantize_u8};
use crate::error::{Error, Result};
use crate::image::Image;
use pamip_core::texture::{BitDepth, StoredFormat};

/// Encodes one level (stored values) as a PNG file in memory.
pub fn encode_png(level: &Image, format: StoredFormat) -> Result<Vec<u8>> {
    check_level(level, format, "PNG output")?;
    let sixteen = format.depth != BitDepth::U8;
    let color = match (format.channels, sixteen) {
        (1, false) => ExtendedColorType::L8,
        (2, false) => ExtendedColorType::La8,
        (3, false) => ExtendedColorType::Rgb8,
        (4, false) => ExtendedColorType::Rgba8,
        (1, true) => ExtendedColorType::L16,
        (2, true) => ExtendedColorType::La16,
        (3, true) => ExtendedColorType::Rgb16,
        _ => ExtendedColorType::Rgba16,
    };
    let buf: Vec<u8> = if sixteen {
        // The encoder takes native-endian 16-bit samples and swaps them itself.
        level
            .data
            .iter()
            .flat_map(|&x| quantize_u16(x).to_ne_bytes())
            .collect()
    } else {
        level.data.iter().map(|&x| quantize_u8(x)).collect()
    };
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(&buf, level.width as u32, level.height as u32, color)
        .map_err(|e| Error::encode("PNG output", e.to_string()))?;
    Ok(out)
}

/// Encodes `level` and writes it to `path` atomically.
pub fn write_png(path: &Path, level: &Image, format: StoredFormat) -> Result<()> {
    let bytes = encode_png(level, format)?;
    atomic_write(path, &bytes)
}
