//! `tent` and `lanczos3` (docs/design.md section 3): separable kernels evaluated from level 0
//! directly for every level, scaled to the destination texel size
//! ([`resample::tent_level`], [`resample::lanczos3_level`]); and `kaiser`, the Basis
//! Universal encoder's default mip filter, level by level ([`resample::kaiser_level`]).

use super::table::{Source, F32};
use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::Result;
use crate::image::{level_count, level_size, Image};
use crate::resample;

/// `tent`: radius one destination texel.
pub(crate) fn build_tent(src: &Source<'_>) -> Result<MipChain> {
    Ok(from_level0(src, resample::tent_level))
}

/// `lanczos3`: `a = 3` destination texels.
pub(crate) fn build_lanczos3(src: &Source<'_>) -> Result<MipChain> {
    Ok(from_level0(src, resample::lanczos3_level))
}

/// `kaiser`: what `basisu -mipmap` makes with its defaults (basisu 1.16,
/// `basisu_comp.cpp` `generate_mipmaps`, `basisu_resample_filters.cpp` `kaiser_filter`):
///
/// * filter `kaiser` (`-mip_filter`): a windowed sinc, `sinc(d) I0(alpha sqrt(1 - (d/3)^2)) /
///   I0(alpha)`, `alpha` about 4.1226 ([`resample::kaiser_alpha`]), radius 3 destination
///   texels (`-mip_scale 1`), weights normalised to sum to 1;
/// * `-mip_fast` (the default): each level from the previous one, not from level 0;
/// * `-mip_srgb` (its default for sRGB input): filtered in linear light, which is what pamip's
///   working values are;
/// * each level clamped to the storable range (the builder's bounds; basisu's resampler clamps
///   to `[0, 1]`) before the next is made from it;
/// * edges by the texture's edge mode (basisu wraps by default, `-mip_clamp` clamps; its
///   reflect mode is not GL's mirror, pamip mirrors as the GPU does);
/// * no renormalisation (`-mip_renorm` is off by default; pamip's normal-map handling
///   renormalises after any method).
///
/// basisu stores each level as 8 bits before filtering the next; pamip keeps its working
/// values, as for every other method (`scripts/check-kaiser-basisu` measures the difference).
pub(crate) fn build_kaiser(src: &Source<'_>) -> Result<MipChain> {
    let img = src.level0;
    let mut out = vec![img.clone()];
    for l in 1..level_count(img.width, img.height) {
        let (w, h) = level_size(img.width, img.height, l);
        let prev = out.last().expect("level 0 is there");
        let mut next = resample::kaiser_level(prev, w, h, src.edges);
        if let Some((lo, hi)) = src.options.bounds {
            let (lo, hi) = (lo as f32, hi as f32);
            next.data.iter_mut().for_each(|x| *x = x.max(lo).min(hi));
        }
        out.push(next);
    }
    Ok(MipChain {
        levels: out,
        solver: None,
        filled: Vec::new(),
    })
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
        filled: Vec::new(),
    }
}

/// Working set of `tent`, `lanczos3` and `kaiser` (calibrated by `tests/limits.rs`).
pub(crate) fn kernel_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    4 * n * c * F32
}
