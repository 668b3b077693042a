//! The parameterization's stretch: the shape a round surface footprint takes in texture space
//! (docs/design.md section 9, "pam-render").
//!
//! A triangle's map from its surface to level-0 texels is linear, `J` (2 x 3 on the tangent
//! plane). A disk of radius `s` on the surface lands on an ellipse whose extent along `u` is
//! `s |grad u|` and along `v` is `s |grad v|`, while the GPU's level of detail follows the
//! longest axis, `s sigma_1(J)`. So a pixel at level of detail `lambda` sees about `2^lambda`
//! texels along the most stretched direction and `2^lambda |grad u| / sigma_1` along `u`
//! (likewise `v`): [`Stretch::at`] gives those two factors, both in `(0, 1]` and at least one of
//! them `>= 1 / sqrt 2`.
//!
//! They vary slowly, so they are kept per block of [`BLOCK`] x [`BLOCK`] level-0 texels: each
//! triangle adds its factors, weighted by its surface area, to the blocks its UV bounding box
//! covers (spread evenly over them); blocks that no triangle reaches take their neighbours'
//! values by push-pull. This is a model of the footprint, not an integral: it only shapes the
//! target of `pam-render`, whose integrals stay exact.

use crate::edge::Edges;
use crate::fill::push_pull;
use crate::image::Image;
use crate::mesh::Mesh;

/// Level-0 texels per block side.
pub const BLOCK: usize = 8;

/// Bounding-box blocks above which a triangle is spread over a grid of this many blocks per
/// axis at most (a huge triangle has one stretch; its spread only sets weights).
const MAX_SPREAD: usize = 64;

/// Per block: the footprint's extent along `u` and `v` relative to its longest axis.
#[derive(Clone, Debug)]
pub struct Stretch {
    /// Blocks per row and column.
    pub bw: usize,
    pub bh: usize,
    /// Texels per block side along each axis (`BLOCK`, or the whole axis when smaller).
    block: (f64, f64),
    /// `[u factor, v factor, sigma_2 / sigma_1]` per block, row-major.
    factors: Vec<[f32; 3]>,
    /// Whether some triangle crosses a texture border along `u` (`[0]`) or `v` (`[1]`): only
    /// then does the surface continue across it, through the edge mode.
    pub crosses: [bool; 2],
}

/// The singular values `(sigma_1, sigma_2)` of one triangle's map from its surface to UV
/// (UV units per unit of surface length: with UVs in level-0 texels, the texels a unit of
/// surface spans along the most and the least stretched direction), and
/// `(|grad u|, |grad v|)`; `None` when it is degenerate.
pub fn triangle_jacobian(
    pos: [glam::DVec3; 3],
    uv: [glam::DVec2; 3],
) -> Option<([f64; 2], [f64; 2])> {
    let (e1, e2) = (pos[1] - pos[0], pos[2] - pos[0]);
    let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
    // Gram matrix of the surface edges, and J J^T = D G^-1 D^T with D = [d1 d2].
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    if det.is_nan() || det <= 0.0 || !det.is_finite() {
        return None;
    }
    let (i11, i12, i22) = (g22 / det, -g12 / det, g11 / det);
    // S = D Ginv D^T (2 x 2, symmetric).
    let q = |a: glam::DVec2, b: glam::DVec2| {
        a.x * (i11 * b.x + i12 * b.y) + a.y * (i12 * b.x + i22 * b.y)
    };
    let row_u = glam::DVec2::new(d1.x, d2.x);
    let row_v = glam::DVec2::new(d1.y, d2.y);
    let (suu, suv, svv) = (q(row_u, row_u), q(row_u, row_v), q(row_v, row_v));
    let tr = suu + svv;
    let disc = ((suu - svv) * (suu - svv) + 4.0 * suv * suv).sqrt();
    let sigma1_sq = 0.5 * (tr + disc);
    if sigma1_sq.is_nan() || sigma1_sq <= 0.0 || !sigma1_sq.is_finite() {
        return None;
    }
    let sigma2_sq = (0.5 * (tr - disc)).max(0.0);
    Some((
        [sigma1_sq.sqrt(), sigma2_sq.sqrt()],
        [suu.max(0.0).sqrt(), svv.max(0.0).sqrt()],
    ))
}

/// `(|grad u| / sigma_1, |grad v| / sigma_1)` of one triangle with UVs in level-0 texels, or
/// `None` when it is degenerate.
pub fn triangle_factors(pos: [glam::DVec3; 3], uv: [glam::DVec2; 3]) -> Option<[f64; 2]> {
    let (s, g) = triangle_jacobian(pos, uv)?;
    Some([(g[0] / s[0]).min(1.0), (g[1] / s[0]).min(1.0)])
}

/// `sigma_2 / sigma_1` of one triangle (1: isotropic), or `None` when it is degenerate.
pub fn triangle_ratio(pos: [glam::DVec3; 3], uv: [glam::DVec2; 3]) -> Option<f64> {
    let (s, _) = triangle_jacobian(pos, uv)?;
    Some((s[1] / s[0]).clamp(0.0, 1.0))
}

impl Stretch {
    /// The stretch of `mesh` over a `width x height` texture.
    pub fn new(mesh: &Mesh, width: usize, height: usize, edges: Edges) -> Stretch {
        let bw = width.div_ceil(BLOCK);
        let bh = height.div_ceil(BLOCK);
        let block = (width as f64 / bw as f64, height as f64 / bh as f64);
        let mut acc = vec![[0.0f64; 4]; bw * bh];
        let mut crosses = [false, false];
        let scale = glam::DVec2::new(width as f64, height as f64);
        for t in &mesh.triangles {
            let area = t.area();
            let uv = t.uv.map(|p| p * scale);
            let Some((sv, g)) = triangle_jacobian(t.pos, uv) else {
                continue;
            };
            let f = [
                (g[0] / sv[0]).min(1.0),
                (g[1] / sv[0]).min(1.0),
                (sv[1] / sv[0]).clamp(0.0, 1.0),
            ];
            if area.is_nan()
                || area <= 0.0
                || !area.is_finite()
                || uv.iter().any(|p| !p.is_finite())
            {
                continue;
            }
            let lo = uv[0].min(uv[1]).min(uv[2]);
            let hi = uv[0].max(uv[1]).max(uv[2]);
            // A border strictly inside the triangle's range (touching one is not crossing).
            let across = |lo: f64, hi: f64, n: f64| ((lo / n).floor() + 1.0) * n < hi;
            crosses[0] |= across(lo.x, hi.x, width as f64);
            crosses[1] |= across(lo.y, hi.y, height as f64);
            let range = |lo: f64, hi: f64, b: f64, n: usize| {
                let (a, z) = ((lo / b).floor(), (hi / b).floor());
                // Beyond a few tiles the blocks are all covered anyway.
                let z = z.min(a + (2 * n) as f64);
                (a as i64, z as i64)
            };
            let (x0, x1) = range(lo.x, hi.x, block.0, bw);
            let (y0, y1) = range(lo.y, hi.y, block.1, bh);
            let (sx, sy) = (
                ((x1 - x0 + 1) as usize).div_ceil(MAX_SPREAD).max(1),
                ((y1 - y0 + 1) as usize).div_ceil(MAX_SPREAD).max(1),
            );
            let count = ((x1 - x0) as usize / sx + 1) * ((y1 - y0) as usize / sy + 1);
            let w = area / count as f64;
            let mut y = y0;
            while y <= y1 {
                let by = edges.v.index(y, bh);
                let mut x = x0;
                while x <= x1 {
                    let a = &mut acc[by * bw + edges.u.index(x, bw)];
                    a[0] += w * f[0];
                    a[1] += w * f[1];
                    a[2] += w * f[2];
                    a[3] += w;
                    x += sx as i64;
                }
                y += sy as i64;
            }
        }
        let mut img = Image::new(bw, bh, 3);
        let used: Vec<bool> = acc.iter().map(|a| a[3] > 0.0).collect();
        for (t, a) in img.data.chunks_mut(3).zip(&acc) {
            if a[3] > 0.0 {
                for k in 0..3 {
                    t[k] = (a[k] / a[3]) as f32;
                }
            } else {
                t.fill(1.0);
            }
        }
        push_pull(&mut img, &used, edges);
        Stretch {
            bw,
            bh,
            block,
            factors: img.data.chunks(3).map(|t| [t[0], t[1], t[2]]).collect(),
            crosses,
        }
    }

    /// The factors at level-0 texel position `(x, y)` (texel units, `0..width`), from the
    /// nearest block.
    pub fn at(&self, x: f64, y: f64) -> [f64; 2] {
        let f = self.block_at(x, y);
        [f64::from(f[0]), f64::from(f[1])]
    }

    /// The surface-weighted mean of `sigma_2 / sigma_1` at `(x, y)` (1: isotropic).
    pub fn ratio_at(&self, x: f64, y: f64) -> f64 {
        f64::from(self.block_at(x, y)[2])
    }

    fn block_at(&self, x: f64, y: f64) -> [f32; 3] {
        let bx = ((x / self.block.0).floor().max(0.0) as usize).min(self.bw - 1);
        let by = ((y / self.block.1).floor().max(0.0) as usize).min(self.bh - 1);
        self.factors[by * self.bw + bx]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec2, DVec3};

    /// The triangle's two footprint factors are `want`, to rounding.
    fn assert_factors(pos: [DVec3; 3], uv: [DVec2; 3], want: [f64; 2]) {
        let f = triangle_factors(pos, uv).unwrap();
        let close = (0..2).all(|k| (f[k] - want[k]).abs() < 1e-12);
        assert!(close, "{f:?}, not {want:?}");
    }

    #[test]
    fn isotropic_triangle_has_unit_factors() {
        let pos = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let uv = [DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(0.0, 4.0)];
        assert_factors(pos, uv, [1.0, 1.0]);
    }

    #[test]
    fn stretched_triangle_is_short_across_the_stretch() {
        // u carries 4 texels per unit of surface, v one: the footprint is 4 times shorter
        // along v than along u.
        let pos = [DVec3::ZERO, DVec3::X, DVec3::Z];
        let uv = [DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(0.0, 1.0)];
        assert_factors(pos, uv, [1.0, 0.25]);
        // Rotating the chart by 45 degrees in UV spreads the stretch over both axes alike.
        let r = |p: DVec2| DVec2::new(p.x - p.y, p.x + p.y) / 2f64.sqrt();
        let e = (0.5f64 * (1.0 + 1.0 / 16.0)).sqrt();
        assert_factors(pos, uv.map(r), [e, e]);
    }

    #[test]
    fn degenerate_triangles_have_none() {
        let pos = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        let uv = [DVec2::ZERO, DVec2::X, DVec2::Y];
        assert!(triangle_factors(pos, uv).is_none());
    }
}
