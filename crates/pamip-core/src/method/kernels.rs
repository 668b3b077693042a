//! `tent` and `lanczos3` (DESIGN.md section 3): separable kernels evaluated from level 0
//! directly for every level, scaled to the destination texel size
//! ([`image_space::tent_level`], [`image_space::lanczos3_level`]).

use super::image_space;
use super::table::{Source, F32};
use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::Result;
use crate::image::{level_count, level_size, Image};

/// `tent`: radius one destination texel.
pub(crate) fn build_tent(src: &Source<'_>) -> Result<MipChain> {
    Ok(from_level0(src, image_space::tent_level))
}

/// `lanczos3`: `a = 3` destination texels.
pub(crate) fn build_lanczos3(src: &Source<'_>) -> Result<MipChain> {
    Ok(from_level0(src, image_space::lanczos3_level))
}

/// Every level resampled from level 0 by `level(level0, w, h, edges)`.
fn from_level0(src: &Source<'_>, level: fn(&Image, usize, usize, Edges) -> Image) -> MipChain {
    let img = src.level0;
    let mut out = vec![img.clone()];
    for l in 1..level_count(img.width, img.height) {
        let (w, h) = level_size(img.width, img.height, l);
        out.push(level(img, w, h, src.edges));
    }
    MipChain {
        levels: out,
        solver: None,
    }
}

/// Working set of `tent` and `lanczos3` (calibrated by `tests/limits.rs`).
pub(crate) fn kernel_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    4 * n * c * F32
}
