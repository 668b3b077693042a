//! `pam-tent`, the parameterization-aware filter that integrates the level's own hat over the
//! surface (docs/design.md section 3).

use super::table::{moment_grid_bytes, Source, F32};
use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::Result;
use crate::fill::push_pull;
use crate::image::Image;
use crate::measure::{CellGrid, SurfaceMeasure};

/// `pam-tent`: level 0 and [`tent_levels`].
pub(crate) fn build_tent(src: &Source<'_>) -> Result<MipChain> {
    let measure = src.measure()?;
    let mut levels = vec![src.level0.clone()];
    let mut filled = vec![Vec::new()];
    for (level, f) in tent_levels(src.level0, measure, src.edges) {
        levels.push(level);
        filled.push(f);
    }
    Ok(MipChain {
        levels,
        solver: None,
        filled,
    })
}

/// Working set of `pam-tent`, mostly dense moments (calibrated by `tests/limits.rs`).
pub(crate) fn tent_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    let grid = moment_grid_bytes(w, h, channels);
    grid + grid * 3 / 4 + 2 * n * c * F32
}

/// `pam-tent` levels `1..L`: `c_lk = integral(phi_lk f rho) / integral(phi_lk rho)`, exact on
/// the coarse grids; texels whose hat never meets the surface are gutter-filled. Each level
/// with the texels its gutter filling set (see [`MipChain::filled`]).
pub(crate) fn tent_levels(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
) -> Vec<(Image, Vec<bool>)> {
    let mut out = Vec::new();
    let ch = level0.channels;
    let mut grid = CellGrid::first(measure, Some(level0));
    // Hats touching only a few ulps of surface are treated as unused (their quotient would be
    // noise).
    let floor = measure.total() * 1e-14;
    while let Some(g) = grid {
        let (den, num) = g.hat_integrals();
        let (w, h) = crate::image::level_size(level0.width, level0.height, g.level);
        let mut img = Image::new(w, h, ch);
        let mut used = vec![false; w * h];
        for (k, d) in den.iter().enumerate() {
            if *d > floor {
                used[k] = true;
                for j in 0..ch {
                    img.data[k * ch + j] = (num[k * ch + j] / d) as f32;
                }
            }
        }
        let filled = crate::fill::filled_mask(&used);
        if used.iter().any(|&u| u) {
            push_pull(&mut img, &used, edges);
        } else {
            // No hat of this level meets the surface (a mesh that carries none, or too little
            // to tell from rounding): the plain tent, as an image-space method would.
            img = crate::resample::tent_level(level0, w, h, edges);
        }
        out.push((img, filled));
        grid = g.coarser();
    }
    out
}
