//! The surface measure: the mesh's surface seen from texture space, integrated exactly.
//!
//! Every triangle `T` with 3-D area `A_T` and UV area `a_T` spreads its surface over its UV
//! polygon with density `rho_T = A_T / a_T` (DESIGN.md section 2). [`SurfaceMeasure`] clips every
//! triangle against the base grid `G_0` (the half-texel grid of level 0, plus every level's
//! texel centres for sizes that are not powers of two) and keeps, per cell, the moments
//! `m[3a + b] = integral over the cell of s^a t^b rho dt` (`a, b in {0, 1, 2}`, `s, t` the cell's
//! local coordinates in `[0, 1]`, `dt` in UV area) in closed form (DESIGN.md section 4).
//!
//! Storage: cells wholly inside triangles (the common case) keep only their summed density;
//! cells cut by a triangle edge keep their nine exact moments in a sorted sparse list.

mod clip;
pub(crate) mod grid;
mod pyramid;

pub(crate) use pyramid::CellGrid;

use rayon::prelude::*;

use crate::edge::Edges;
use crate::image::level_count;
use crate::mesh::Mesh;
use clip::{local_moments, Poly, FULL};
use grid::{Axis, Fold};

/// What the measurement saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeasureStats {
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Triangles with zero (or non-finite) UV or 3-D area: they carry no surface.
    pub degenerate: usize,
    /// Sum of `A_T` over the triangles that carry surface.
    pub surface_area: f64,
}

/// Per-cell surface moments of a mesh over a `width x height` texture (see the module docs).
#[derive(Clone, Debug)]
pub struct SurfaceMeasure {
    width: usize,
    height: usize,
    edges: Edges,
    pub(crate) xa: Axis,
    pub(crate) ya: Axis,
    /// Summed `rho` of the triangles that cover each cell whole.
    full: Vec<f64>,
    /// Cells cut by triangle edges, ascending, with their exact moments (UV-area units).
    partial_cells: Vec<usize>,
    partial: Vec<[f64; 9]>,
    stats: MeasureStats,
}

/// Rows of cells per parallel band; the result does not depend on it.
const BAND_ROWS: usize = 16;

#[derive(Clone, Copy)]
struct Prepared {
    poly: Poly,
    rho: f64,
    rows: (i64, i64),
}

impl SurfaceMeasure {
    /// Measures `mesh` over a `width x height` texture with the given edge modes.
    ///
    /// Panics only if `width` or `height` is zero (callers validate texture sizes).
    pub fn new(mesh: &Mesh, width: usize, height: usize, edges: Edges) -> SurfaceMeasure {
        assert!(width > 0 && height > 0, "texture size must be positive");
        let levels = level_count(width, height);
        let xa = Axis::base(width, levels, edges.u);
        let ya = Axis::base(height, levels, edges.v);
        let (nx, ny) = (xa.cells(), ya.cells());

        let mut stats = MeasureStats {
            triangles: mesh.triangles.len(),
            ..MeasureStats::default()
        };
        let mut prepared = Vec::with_capacity(mesh.triangles.len());
        for t in &mesh.triangles {
            let (area, uv_area) = (t.area(), t.uv_signed_area());
            let finite = t.uv.iter().all(|p| p.is_finite()) && area.is_finite();
            if !finite || area <= 0.0 || uv_area == 0.0 || !uv_area.is_finite() {
                stats.degenerate += 1;
                continue;
            }
            stats.surface_area += area;
            let v = |i: usize| [t.uv[i].x, t.uv[i].y];
            let poly = Poly::triangle(v(0), v(1), v(2));
            let (lo, hi) = poly.range(1);
            prepared.push(Prepared {
                poly,
                rho: area / uv_area.abs(),
                rows: (ya.ext_cell(lo), ya.ext_cell(hi)),
            });
        }

        // Bin triangles by the bands of real rows they reach (after folding).
        let bands = ny.div_ceil(BAND_ROWS);
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
        for (i, t) in prepared.iter().enumerate() {
            let span = t.rows.1 - t.rows.0 + 1;
            if span >= ny as i64 {
                bins.iter_mut().for_each(|b| b.push(i as u32));
                continue;
            }
            for e in t.rows.0..=t.rows.1 {
                let band = ya.fold(e).0 / BAND_ROWS;
                if bins[band].last() != Some(&(i as u32)) {
                    bins[band].push(i as u32);
                }
            }
        }

        let mut full = vec![0.0; nx * ny];
        let parts: Vec<Vec<(usize, [f64; 9])>> = full
            .par_chunks_mut(BAND_ROWS * nx)
            .zip(bins.par_iter())
            .enumerate()
            .map(|(b, (full, bin))| {
                let rows = (b * BAND_ROWS, (b * BAND_ROWS + BAND_ROWS).min(ny));
                measure_band(&prepared, bin, &xa, &ya, rows, full)
            })
            .collect();

        let n_partial = parts.iter().map(Vec::len).sum();
        let mut partial_cells = Vec::with_capacity(n_partial);
        let mut partial = Vec::with_capacity(n_partial);
        for (c, m) in parts.into_iter().flatten() {
            partial_cells.push(c);
            partial.push(m);
        }
        SurfaceMeasure {
            width,
            height,
            edges,
            xa,
            ya,
            full,
            partial_cells,
            partial,
            stats,
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn edges(&self) -> Edges {
        self.edges
    }

    pub fn stats(&self) -> MeasureStats {
        self.stats
    }

    /// Total measured surface, `sum of m_00` over all cells; equals the mesh's area when every
    /// triangle lies inside the texture (or for any mesh in `repeat` and `mirror` modes).
    pub fn total(&self) -> f64 {
        self.texel_areas().iter().sum()
    }

    /// The surface area each level-0 texel carries, `a_k = integral over square_k of rho`
    /// (DESIGN.md section 3, `pam-box`), row-major.
    pub fn texel_areas(&self) -> Vec<f64> {
        let (w, nx) = (self.width, self.xa.cells());
        let tx: Vec<usize> = (0..nx).map(|p| texel_of(&self.xa, p)).collect();
        let ty: Vec<usize> = (0..self.ya.cells())
            .map(|q| texel_of(&self.ya, q))
            .collect();
        let mut areas = vec![0.0; w * self.height];
        for (q, row) in self.full.chunks(nx).enumerate() {
            let dy = self.ya.width(q);
            let out = &mut areas[ty[q] * w..(ty[q] + 1) * w];
            for (p, r) in row.iter().enumerate() {
                out[tx[p]] += r * self.xa.width(p) * dy;
            }
        }
        for (c, m) in self.partial_cells.iter().zip(&self.partial) {
            areas[ty[c / nx] * w + tx[c % nx]] += m[0];
        }
        areas
    }

    /// The moments of every cell of base-grid row `q`, written into `out` (length = cells
    /// per row).
    pub(crate) fn row_moments(&self, q: usize, out: &mut [[f64; 9]]) {
        let nx = self.xa.cells();
        let dy = self.ya.width(q);
        for (p, (o, r)) in out
            .iter_mut()
            .zip(&self.full[q * nx..(q + 1) * nx])
            .enumerate()
        {
            let s = r * self.xa.width(p) * dy;
            *o = FULL.map(|f| f * s);
        }
        let lo = self.partial_cells.partition_point(|&c| c < q * nx);
        let hi = self.partial_cells.partition_point(|&c| c < (q + 1) * nx);
        for k in lo..hi {
            let o = &mut out[self.partial_cells[k] - q * nx];
            for (o, m) in o.iter_mut().zip(&self.partial[k]) {
                *o += m;
            }
        }
    }
}

/// The level-0 texel that base-grid cell `p` lies in.
fn texel_of(axis: &Axis, p: usize) -> usize {
    let mid = 0.5 * (axis.lines[p] + axis.lines[p + 1]);
    ((mid * axis.n as f64) as usize).min(axis.n - 1)
}

/// Clips the binned triangles against the rows `rows.0..rows.1` of the base grid.
fn measure_band(
    tris: &[Prepared],
    bin: &[u32],
    xa: &Axis,
    ya: &Axis,
    rows: (usize, usize),
    full: &mut [f64],
) -> Vec<(usize, [f64; 9])> {
    let nx = xa.cells();
    let mut partial: Vec<(usize, [f64; 9])> = Vec::new();
    for &i in bin {
        let t = &tris[i as usize];
        for e in t.rows.0..=t.rows.1 {
            let (q, fv) = ya.fold(e);
            if q < rows.0 || q >= rows.1 {
                continue;
            }
            let (y0, y1) = (ya.ext_line(e), ya.ext_line(e + 1));
            let strip = t.poly.clip(1, y0, y1);
            if strip.n == 0 {
                continue;
            }
            // Columns on which the strip covers the full height: the chords at both lines
            // intersect (the strip is convex).
            let (fa, fb) = match (strip.chord_at(y0), strip.chord_at(y1)) {
                (Some(c0), Some(c1)) => (c0.0.max(c1.0), c0.1.min(c1.1)),
                _ => (f64::INFINITY, f64::NEG_INFINITY),
            };
            let (u0, u1) = strip.range(0);
            let dy = y1 - y0;
            for ec in xa.ext_cell(u0)..=xa.ext_cell(u1) {
                let (x0, x1) = (xa.ext_line(ec), xa.ext_line(ec + 1));
                let (p, fu) = xa.fold(ec);
                let cell = q * nx + p;
                let whole = x0 >= fa && x1 <= fb;
                let collapsed = matches!(fu, Fold::Collapse(_)) || matches!(fv, Fold::Collapse(_));
                if whole && !collapsed {
                    full[cell - rows.0 * nx] += t.rho;
                    continue;
                }
                let local = if whole {
                    FULL
                } else {
                    let piece = strip.clip(0, x0, x1);
                    if piece.n == 0 {
                        continue;
                    }
                    local_moments(&piece, x0, y0, x1 - x0, dy)
                };
                if local[0] <= 0.0 {
                    continue;
                }
                let scale = t.rho * (x1 - x0) * dy;
                let m = fold_moments(local.map(|m| m * scale), fu, fv);
                partial.push((cell, m));
            }
        }
    }
    // Sum the pieces of each cell; a stable sort keeps triangle order, so sums are the same for
    // any thread count.
    partial.sort_by_key(|e| e.0);
    let mut merged: Vec<(usize, [f64; 9])> = Vec::with_capacity(partial.len() / 2 + 1);
    for (c, m) in partial {
        match merged.last_mut() {
            Some((lc, lm)) if *lc == c => lm.iter_mut().zip(&m).for_each(|(a, b)| *a += b),
            _ => merged.push((c, m)),
        }
    }
    merged
}

/// Moments of a piece after the edge mode moved it: `s -> 1 - s` or `s -> s0`, per axis.
fn fold_moments(m: [f64; 9], fu: Fold, fv: Fold) -> [f64; 9] {
    // Axis 0 (s) is the first index of m[3a + b]; transform it, then t.
    let mut out = m;
    for (axis, fold) in [(0usize, fu), (1usize, fv)] {
        let at = |m: &[f64; 9], a: usize, b: usize| {
            if axis == 0 {
                m[3 * a + b]
            } else {
                m[3 * b + a]
            }
        };
        let mut r = [0.0; 9];
        for other in 0..3 {
            let (m0, m1, m2) = (at(&out, 0, other), at(&out, 1, other), at(&out, 2, other));
            let v = match fold {
                Fold::Keep => [m0, m1, m2],
                Fold::Flip => [m0, m0 - m1, m0 - 2.0 * m1 + m2],
                Fold::Collapse(s0) => [m0, s0 * m0, s0 * s0 * m0],
            };
            for (a, x) in v.into_iter().enumerate() {
                if axis == 0 {
                    r[3 * a + other] = x;
                } else {
                    r[3 * other + a] = x;
                }
            }
        }
        out = r;
    }
    out
}

#[cfg(test)]
mod tests;
