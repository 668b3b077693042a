//! The parameterization-aware filters that integrate over the surface (DESIGN.md section 3).

use crate::edge::Edges;
use crate::gutter::push_pull;
use crate::image::Image;
use crate::measure::{CellGrid, SurfaceMeasure};

/// `pam-tent` levels `1..L`: `c_lk = integral(phi_lk f rho) / integral(phi_lk rho)`, exact on
/// the coarse grids; texels whose hat never meets the surface are gutter-filled.
pub(crate) fn tent_levels(level0: &Image, measure: &SurfaceMeasure, edges: Edges) -> Vec<Image> {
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
        if used.iter().any(|&u| u) {
            push_pull(&mut img, &used, edges);
        } else {
            // No hat of this level meets the surface (a mesh that carries none, or too little
            // to tell from rounding): the plain tent, as an image-space method would.
            img = crate::method::image_space::tent_level(level0, w, h, edges);
        }
        out.push(img);
        grid = g.coarser();
    }
    out
}
