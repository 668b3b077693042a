//! What a measurement will cost, known before it runs: the triangles that carry surface, an
//! upper bound on the grid cells the measurement visits (its work) and on what it stores (its
//! memory). A measurement that would visit more than [`max_cell_visits`] cells, or whose UVs
//! lie beyond [`MAX_UV`], is refused with [`Error::Limit`] before any work is done.
//!
//! Why a bound on visits: in `repeat` and `mirror` modes a triangle whose UVs span many texture
//! tiles visits every cell of every tile it covers (and `clamp` walks every cell it covers
//! outside the square), so one hostile triangle could otherwise keep a run busy for hours.

use super::clip::Poly;
use super::grid::Axis;
use super::{MeasureStats, Prepared};
use crate::edge::EdgeMode;
use crate::error::{Error, Result};
use crate::mesh::Mesh;

/// The largest `|u|` or `|v|` accepted on a triangle that carries surface: `2^24`. Beyond it
/// an `f32` UV (what mesh files store) cannot even tell neighbouring texture tiles apart, and
/// tile indices times cells per tile would approach the range of the integers used to walk them.
pub const MAX_UV: f64 = 16_777_216.0;

/// Triangles whose bounding box covers at most this many cells are counted by their bounding
/// box; larger ones row by row (a long diagonal sliver touches far fewer cells than its box).
const SMALL_BOX: u64 = 4096;

/// The most grid cells a measurement on a grid of `grid_cells` cells may visit: the mesh may
/// cover the texture 16 times over (overlapping charts, repeated tiles), plus `2^26` visits
/// (well under a second) so that small textures may repeat many times.
pub fn max_cell_visits(grid_cells: u64) -> u64 {
    grid_cells.saturating_mul(16).saturating_add(1 << 26)
}

/// Bounds on the work and the storage of one measurement (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeasurePlan {
    /// Whether all nine moments are kept (`SurfaceMeasure::new`) or only areas
    /// (`Needs::AREAS`).
    pub moments: bool,
    /// Cells of the grid measured on (`columns x rows`).
    pub columns: u64,
    pub rows: u64,
    /// Triangles that carry surface (the others are degenerate).
    pub surface_triangles: usize,
    /// Upper bound on the cells the measurement visits, and the most it may.
    pub cell_visits: u64,
    pub max_cell_visits: u64,
    /// Upper bounds on the stored runs of whole cells and on the stored cut cells.
    pub runs: u64,
    pub cut_cells: u64,
}

impl MeasurePlan {
    pub fn grid_cells(&self) -> u64 {
        self.columns * self.rows
    }

    /// Upper bound on the bytes the finished measurement holds (runs, cut cells, row indexes).
    pub fn storage_bytes(&self) -> u64 {
        let run = 24;
        let cut = if self.moments { 8 + 72 } else { 8 + 8 };
        // A measure with moments keeps a copy of its triangles (`SurfaceMeasure::reweighted`).
        let triangles = if self.moments {
            self.surface_triangles as u64 * std::mem::size_of::<crate::mesh::Triangle>() as u64
        } else {
            0
        };
        self.runs * run + self.cut_cells * cut + self.rows * 16 + triangles
    }

    /// Upper bound on the bytes the measurement needs while it runs, on `threads` threads:
    /// the finished storage, the prepared triangles and their bins, and per-thread scratch
    /// (a band's slot map, pieces and runs, which are copied out of it).
    pub fn working_bytes(&self, threads: usize) -> u64 {
        let prepared = self.surface_triangles as u64 * (std::mem::size_of::<Prepared>() as u64 + 8);
        let slot = super::BAND_ROWS as u64 * self.columns * 4;
        let bands = self.rows.div_ceil(super::BAND_ROWS as u64).max(1);
        let band_share = self.storage_bytes() / bands;
        self.storage_bytes() + prepared + threads.max(1) as u64 * (slot + 2 * band_share)
    }
}

/// Prepares the triangles of `mesh` for a measurement on the grid `xa x ya`: drops those that
/// carry no surface (counted in the stats), orients the rest, and bounds the work.
pub(super) fn prepare(
    mesh: &Mesh,
    xa: &Axis,
    ya: &Axis,
    moments: bool,
    weights: Option<&[f64]>,
) -> Result<(Vec<Prepared>, MeasureStats, MeasurePlan)> {
    let (nx, ny) = (xa.cells() as u64, ya.cells() as u64);
    let mut plan = MeasurePlan {
        moments,
        columns: nx,
        rows: ny,
        max_cell_visits: max_cell_visits(nx * ny),
        ..MeasurePlan::default()
    };
    let mut stats = MeasureStats {
        triangles: mesh.triangles.len(),
        ..MeasureStats::default()
    };
    let mut prepared = Vec::with_capacity(mesh.triangles.len());
    let mut cut = 0u64;
    // The largest cell: a triangle meets at least `area / largest cell area` cells (every
    // tile repeats the square's cells, whatever the edge mode).
    let widest = |a: &Axis| (0..a.cells()).map(|p| a.width(p)).fold(0.0f64, f64::max);
    let largest_cell = widest(xa) * widest(ya);
    for (i, t) in mesh.triangles.iter().enumerate() {
        let (area, uv_area) = (t.area(), t.uv_signed_area());
        let finite = t.uv.iter().all(|p| p.is_finite()) && area.is_finite();
        let rho = area / uv_area.abs();
        if !finite || area <= 0.0 || uv_area == 0.0 || !uv_area.is_finite() || !rho.is_finite() {
            stats.degenerate += 1;
            continue;
        }
        let far =
            t.uv.iter()
                .flat_map(|p| [p.x, p.y])
                .find(|c| c.abs() > MAX_UV);
        if let Some(c) = far {
            return Err(Error::Limit(format!(
                "triangle {i} has the UV coordinate {c}, beyond the supported range of \
                 +-{MAX_UV} (2^24)"
            )));
        }
        if uv_area.abs() <= uv_resolution(&t.uv) {
            stats.degenerate += 1;
            continue;
        }
        stats.surface_area += area;
        let rho = match weights.map(|w| w[i]) {
            None => rho,
            Some(w) if w > 0.0 && (rho * w).is_finite() => rho * w,
            // Weighted out: it carries nothing in this measure.
            Some(_) => continue,
        };
        let v = |k: usize| [t.uv[k].x, t.uv[k].y];
        // Counter-clockwise, as the boundary integrals of `column_moments` assume.
        let poly = if uv_area > 0.0 {
            Poly::triangle(v(0), v(1), v(2))
        } else {
            Poly::triangle(v(0), v(2), v(1))
        };
        let (lo, hi) = poly.range(1);
        let rows = (ya.ext_cell(lo), ya.ext_cell(hi));
        let (ulo, uhi) = poly.range(0);
        let cols = (xa.ext_cell(ulo), xa.ext_cell(uhi));

        let nrows = (rows.1 - rows.0 + 1) as u64;
        let ncols = (cols.1 - cols.0 + 1) as u64;
        let visits = match nrows.checked_mul(ncols) {
            Some(b) if b <= SMALL_BOX => b,
            _ => {
                let budget = plan.max_cell_visits - plan.cell_visits;
                // Refused at once, not after clipping millions of row strips.
                if nrows > budget || uv_area.abs() / largest_cell > budget as f64 {
                    return Err(too_many(&plan, i));
                }
                row_visits(&poly, xa, ya, rows, budget).ok_or_else(|| too_many(&plan, i))?
            }
        };
        plan.cell_visits += visits;
        if plan.cell_visits > plan.max_cell_visits {
            return Err(too_many(&plan, i));
        }
        // At most one run of whole cells per row and texture tile.
        let tiles = (uhi.floor() - ulo.floor()) as u64 + 1;
        plan.runs += nrows.saturating_mul(tiles).min(visits);
        // A cut cell meets the triangle's boundary: an edge from cell (c, r) to (c', r')
        // meets at most |c - c'| + |r - r'| + 1 cells. Clamped cells outside the square all
        // count as cut (they collapse onto the border).
        let corner = |k: usize| (xa.ext_cell(t.uv[k].x), ya.ext_cell(t.uv[k].y));
        for k in 0..3 {
            let (a, b) = (corner(k), corner((k + 1) % 3));
            cut += (a.0 - b.0).unsigned_abs() + (a.1 - b.1).unsigned_abs() + 1;
        }
        let outside =
            |axis: &Axis, lo: f64, hi: f64| axis.mode == EdgeMode::Clamp && (lo < 0.0 || hi > 1.0);
        if outside(xa, ulo, uhi) || outside(ya, lo, hi) {
            cut += visits;
        }
        prepared.push(Prepared { poly, rho, rows });
    }
    plan.surface_triangles = prepared.len();
    plan.cut_cells = cut.min(nx * ny);
    if !stats.surface_area.is_finite() {
        return Err(Error::Limit(
            "the mesh's total surface area overflows (positions too large)".to_string(),
        ));
    }
    Ok((prepared, stats, plan))
}

/// The smallest UV area a triangle's coordinates can resolve: `2^20` times the rounding of its
/// largest coordinate (at least 1: cells are addressed from whole tiles) times its longest UV
/// edge. A sliver thinner than that is a segment up to rounding; clipped against the grid, its
/// pieces' moments would be rounding noise (scaled by a huge density), so it counts as
/// degenerate: it carries no surface.
fn uv_resolution(uv: &[glam::DVec2; 3]) -> f64 {
    let m = uv
        .iter()
        .flat_map(|p| [p.x.abs(), p.y.abs()])
        .fold(1.0f64, f64::max);
    let l = (0..3)
        .map(|k| (uv[k] - uv[(k + 1) % 3]).length())
        .fold(0.0f64, f64::max);
    (1u64 << 20) as f64 * f64::EPSILON * m * l
}

fn too_many(plan: &MeasurePlan, triangle: usize) -> Error {
    Error::Limit(format!(
        "the surface measurement would visit more than {} grid cells (16 times the {} x {} \
         grid, plus 2^26), reached at triangle {triangle}: the UVs cover the texture too many \
         times over, or span too many tiles in repeat or mirror mode",
        plan.max_cell_visits, plan.columns, plan.rows
    ))
}

/// The cells a triangle's row strips span, `None` as soon as they exceed `budget`.
fn row_visits(poly: &Poly, xa: &Axis, ya: &Axis, rows: (i64, i64), budget: u64) -> Option<u64> {
    let mut visits = 0u64;
    for e in rows.0..=rows.1 {
        let strip = poly.clip(1, ya.ext_line(e), ya.ext_line(e + 1));
        if strip.n == 0 {
            continue;
        }
        let (u0, u1) = strip.range(0);
        visits += (xa.ext_cell(u1) - xa.ext_cell(u0) + 1) as u64;
        if visits > budget {
            return None;
        }
    }
    Some(visits)
}
