//! BC4, BC5 and BC7 block compression with Intel's ISPC texture compressor (`intel_tex_2`).
//!
//! A level is padded to whole 4x4 blocks by repeating its edge texels, and compressed in strips
//! of block rows on all cores (blocks are independent, so the result does not depend on the
//! number of threads). BC7 uses the compressor's `basic` profile (its `alpha_` variant when the
//! level has alpha below 1); BC5 takes a normal map's X and Y from R and G, BC4 the first
//! channel.

use intel_tex_2 as itex;
use rayon::prelude::*;

use super::{pad_to_blocks, to_rgba8, BlockFormat};
use crate::image::Image;

/// Block rows compressed per task.
const STRIP_BLOCK_ROWS: usize = 8;

/// Compresses one level (stored values, any channel count) to `format`'s blocks, row-major.
///
/// ```
/// use pamip_io::encode::{bc, BlockFormat};
/// use pamip_io::Image;
/// let level = Image::filled(8, 4, &[0.5]);
/// assert_eq!(bc::compress(&level, BlockFormat::Bc4).len(), 2 * 8);
/// ```
pub fn compress(level: &Image, format: BlockFormat) -> Vec<u8> {
    let (w, h) = (level.width, level.height);
    let rgba = to_rgba8(level);
    let comps = match format {
        BlockFormat::Bc7 { .. } => 4,
        BlockFormat::Bc5 => 2,
        BlockFormat::Bc4 => 1,
    };
    let texels: Vec<u8> = match comps {
        4 => rgba,
        2 => rgba.chunks_exact(4).flat_map(|t| [t[0], t[1]]).collect(),
        _ => rgba.chunks_exact(4).map(|t| t[0]).collect(),
    };
    let (padded, pw, ph) = pad_to_blocks(&texels, w, h, comps);
    let alpha = comps == 4 && padded.chunks_exact(4).any(|t| t[3] < 255);
    let settings = if alpha {
        itex::bc7::alpha_basic_settings()
    } else {
        itex::bc7::opaque_basic_settings()
    };
    let row_bytes = pw * comps;
    let block_row_out = pw / 4 * format.block_bytes();
    let strip_rows = 4 * STRIP_BLOCK_ROWS;
    let mut out = vec![0u8; format.level_bytes(w, h)];
    out.par_chunks_mut(block_row_out * STRIP_BLOCK_ROWS)
        .zip(padded.par_chunks(row_bytes * strip_rows))
        .for_each(|(dst, src)| {
            let rows = src.len() / row_bytes;
            debug_assert_eq!(rows % 4, 0);
            // The strip as each encoder's surface: the same rows, 4, 2 or 1 bytes a texel.
            macro_rules! surface {
                ($kind:ident) => {
                    itex::$kind {
                        data: src,
                        width: pw as u32,
                        height: rows as u32,
                        stride: row_bytes as u32,
                    }
                };
            }
            match format {
                BlockFormat::Bc7 { .. } => {
                    itex::bc7::compress_blocks_into(&settings, &surface!(RgbaSurface), dst)
                }
                BlockFormat::Bc5 => itex::bc5::compress_blocks_into(&surface!(RgSurface), dst),
                BlockFormat::Bc4 => itex::bc4::compress_blocks_into(&surface!(RSurface), dst),
            }
        });
    debug_assert_eq!(ph % 4, 0);
    out
}

/// Compresses every level of a chain (stored values), level 0 first.
pub fn compress_chain(levels: &[Image], format: BlockFormat) -> Vec<Vec<u8>> {
    levels.iter().map(|l| compress(l, format)).collect()
}

/// Decodes one level of `format`'s blocks (as [`compress`] makes them) back to RGBA8,
/// `width * height * 4` bytes: BC7 as it is, BC5 into R and G (B 0, A 255), BC4 into R, G and
/// B alike (A 255). The decoder is `bcdec_rs`, independent of the encoder.
pub fn decompress(blocks: &[u8], width: usize, height: usize, format: BlockFormat) -> Vec<u8> {
    let (bw, bh) = (width.div_ceil(4), height.div_ceil(4));
    let bytes = format.block_bytes();
    assert_eq!(
        blocks.len(),
        bw * bh * bytes,
        "bc::decompress: whole blocks"
    );
    let mut out = vec![0u8; width * height * 4];
    for by in 0..bh {
        for bx in 0..bw {
            let b = &blocks[(by * bw + bx) * bytes..][..bytes];
            let mut rgba = [255u8; 64];
            match format {
                BlockFormat::Bc7 { .. } => bcdec_rs::bc7(b, &mut rgba, 16),
                BlockFormat::Bc5 => {
                    let mut rg = [0u8; 32];
                    bcdec_rs::bc5(b, &mut rg, 8, false);
                    for i in 0..16 {
                        rgba[4 * i..4 * i + 3].copy_from_slice(&[rg[2 * i], rg[2 * i + 1], 0]);
                    }
                }
                BlockFormat::Bc4 => {
                    let mut r = [0u8; 16];
                    bcdec_rs::bc4(b, &mut r, 4, false);
                    for i in 0..16 {
                        rgba[4 * i..4 * i + 3].fill(r[i]);
                    }
                }
            }
            for y in 0..4 {
                for x in 0..4 {
                    let (px, py) = (bx * 4 + x, by * 4 + y);
                    if px < width && py < height {
                        out[(py * width + px) * 4..][..4]
                            .copy_from_slice(&rgba[(y * 4 + x) * 4..][..4]);
                    }
                }
            }
        }
    }
    out
}
