//! Texel density: how finely a texture resolves the surface it is mapped onto
//! (docs/design.md section 2, "Texel density").
//!
//! On triangle `T` (3-D area `A_T`, UV area `a_T`) a `W x H` texture puts `W H a_T` texels on
//! `A_T` of surface, so its density is `d_T = sqrt(W H a_T / A_T)` texels per unit of length
//! (texels per metre in glTF, whose unit is the metre): the same everywhere on `T`, because
//! the UV map is affine there. It is the inverse square root of the surface density
//! `rho_T = A_T / a_T` of the measure, in texels. Over a mesh the densities are a
//! distribution weighted by area: [`TexelDensity`] holds its median and percentiles, each the
//! smallest `d_T` below which at least that fraction of the surface lies
//! ([`weighted_quantile`]).
//!
//! ```
//! use glam::{DVec2, DVec3};
//! use pamip_core::measure::density::TexelDensity;
//! use pamip_core::{Mesh, Triangle};
//!
//! // A 2 x 2 square mapped onto the whole of a 256 x 256 texture: 128 texels per unit.
//! let p = |x: f64, y: f64| DVec3::new(2.0 * x, 2.0 * y, 0.0);
//! let t = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| Triangle {
//!     pos: [p(a[0], a[1]), p(b[0], b[1]), p(c[0], c[1])],
//!     uv: [DVec2::from(a), DVec2::from(b), DVec2::from(c)],
//! };
//! let mesh = Mesh {
//!     triangles: vec![t([0., 0.], [1., 0.], [1., 1.]), t([0., 0.], [1., 1.], [0., 1.])],
//! };
//! let d = TexelDensity::of(&mesh, 256, 256);
//! assert!((d.median - 128.0).abs() < 1e-9);
//! assert_eq!(d.charts, 1);
//! ```

use std::collections::HashMap;

use crate::image::{level_count, level_size};
use crate::mesh::{Mesh, Triangle};

/// The texel density of a texture over a mesh: its area-weighted distribution and the number
/// of charts (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TexelDensity {
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Triangles without a 3-D or a UV area (or with a non-finite one): no density; left out.
    pub degenerate: usize,
    /// Sum of `A_T` over the other triangles (the weights).
    pub surface_area: f64,
    /// Sum of `|a_T|` over them: the UV area, in units of the whole texture (overlaps and
    /// tiles counted as often as they are mapped).
    pub uv_area: f64,
    /// The area-weighted median of `d_T`, and its 5th and 95th percentiles (texels per unit
    /// of length); 0 when no triangle has a density.
    pub median: f64,
    pub p5: f64,
    pub p95: f64,
    pub min: f64,
    pub max: f64,
    /// UV charts: sets of triangles joined by edges whose two UV corners are the same
    /// (triangles without UV area left out).
    pub charts: usize,
}

impl TexelDensity {
    /// The density of a `width x height` texture over `mesh`.
    pub fn of(mesh: &Mesh, width: usize, height: usize) -> TexelDensity {
        let texels = width as f64 * height as f64;
        let mut samples = Vec::with_capacity(mesh.triangles.len());
        let (mut surface_area, mut uv_area) = (0.0, 0.0);
        for t in &mesh.triangles {
            let (area, uv) = (t.area(), t.uv_signed_area().abs());
            if area > 0.0 && uv > 0.0 && area.is_finite() && uv.is_finite() {
                samples.push(((texels * uv / area).sqrt(), area));
                surface_area += area;
                uv_area += uv;
            }
        }
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        let q = |p: f64| weighted_quantile(&samples, p);
        TexelDensity {
            triangles: mesh.triangles.len(),
            degenerate: mesh.triangles.len() - samples.len(),
            surface_area,
            uv_area,
            median: q(0.5),
            p5: q(0.05),
            p95: q(0.95),
            min: samples.first().map_or(0.0, |s| s.0),
            max: samples.last().map_or(0.0, |s| s.0),
            charts: uv_charts(&mesh.triangles),
        }
    }
}

/// The smallest value whose samples, with all smaller ones, hold at least the fraction `p` of
/// the total weight, less `1e-12` of it (so that a tie, such as half of a symmetric mesh's
/// surface at one density, does not hang on rounding). `samples` are `(value, weight)` sorted
/// by value; 0 when there are none.
pub fn weighted_quantile(samples: &[(f64, f64)], p: f64) -> f64 {
    let total: f64 = samples.iter().map(|s| s.1).sum();
    let target = (p - 1e-12) * total;
    let mut sum = 0.0;
    for &(value, weight) in samples {
        sum += weight;
        if sum >= target {
            return value;
        }
    }
    samples.last().map_or(0.0, |s| s.0)
}

/// Refuses a texel density target (`pamip inspect --texel-density`, `pamip gltf
/// --max-texel-density`, the manifest's and Python's `max_texel_density`) that is not a finite
/// positive number, with one message wherever it is given ([`crate::Error::Usage`]).
pub fn check_texel_density(t: f64) -> crate::Result<()> {
    if t.is_finite() && t > 0.0 {
        Ok(())
    } else {
        Err(crate::Error::Usage(format!(
            "texel density {t} is not a positive number of texels per metre (such as 1024)"
        )))
    }
}

/// How many top levels of a `width x height` chain to drop (level `k` becoming level 0) so
/// that a median density of `density` at level 0 is at most `max_density` at the new level
/// 0: the least such `k`, at most the chain's last level (its `1 x 1` stays). At level `k`
/// the density is `density * sqrt(W_k H_k / (W H))`.
pub fn levels_to_drop(density: f64, width: usize, height: usize, max_density: f64) -> usize {
    let last = level_count(width, height) - 1;
    (0..last)
        .find(|&k| density_at_level(density, width, height, k) <= max_density)
        .unwrap_or(last)
}

/// The density `density` (at level 0 of a `width x height` texture) at level `k`.
pub fn density_at_level(density: f64, width: usize, height: usize, k: usize) -> f64 {
    let (w, h) = level_size(width, height, k);
    density * ((w as f64 * h as f64) / (width as f64 * height as f64)).sqrt()
}

/// The texture size at which a median density of `density` at `width x height` would be
/// `target`: both sides scaled by `target / density`, rounded, at least 1.
pub fn size_for_density(density: f64, width: usize, height: usize, target: f64) -> [usize; 2] {
    let s = if density > 0.0 { target / density } else { 1.0 };
    [width, height].map(|n| ((n as f64 * s).round() as usize).max(1))
}

/// The number of UV charts of `triangles`: connected sets of triangles with a UV area, two
/// triangles joined when they share an edge with the same two UV corners (bit for bit).
pub fn uv_charts(triangles: &[Triangle]) -> usize {
    let key = |p: glam::DVec2| ((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits());
    let mut parent: Vec<usize> = (0..triangles.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    type Corner = (u64, u64);
    let mut edges: HashMap<(Corner, Corner), usize> = HashMap::new();
    let mut with_area = 0;
    for (i, t) in triangles.iter().enumerate() {
        let a = t.uv_signed_area();
        if !(a != 0.0 && a.is_finite()) {
            continue;
        }
        with_area += 1;
        for k in 0..3 {
            let (p, q) = (key(t.uv[k]), key(t.uv[(k + 1) % 3]));
            let e = if p <= q { (p, q) } else { (q, p) };
            match edges.get(&e) {
                Some(&j) => {
                    let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                    if ri != rj {
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
                None => {
                    edges.insert(e, i);
                }
            }
        }
    }
    let roots = (0..triangles.len())
        .filter(|&i| {
            let a = triangles[i].uv_signed_area();
            a != 0.0 && a.is_finite() && root(&mut parent, i) == i
        })
        .count();
    debug_assert!(roots <= with_area);
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_the_smallest_values_holding_the_fraction() {
        let s = [(1.0, 1.0), (2.0, 1.0), (3.0, 2.0)];
        assert_eq!(weighted_quantile(&s, 0.25), 1.0);
        assert_eq!(weighted_quantile(&s, 0.26), 2.0);
        assert_eq!(weighted_quantile(&s, 0.5), 2.0);
        assert_eq!(weighted_quantile(&s, 0.51), 3.0);
        assert_eq!(weighted_quantile(&[], 0.5), 0.0);
    }

    #[test]
    fn levels_to_drop_stops_at_the_last_level() {
        assert_eq!(levels_to_drop(100.0, 256, 256, 100.0), 0);
        assert_eq!(levels_to_drop(100.0, 256, 256, 99.0), 1);
        assert_eq!(levels_to_drop(100.0, 256, 256, 25.0), 2);
        assert_eq!(levels_to_drop(100.0, 256, 256, 1e-9), 8);
        // 256 x 64: level 7 is 2 x 1, level 8 is 1 x 1.
        assert_eq!(level_count(256, 64), 9);
        assert_eq!(size_for_density(100.0, 256, 64, 50.0), [128, 32]);
    }
}
