//! The surface measure: the mesh's surface seen from texture space, integrated exactly.
//!
//! Every triangle `T` with 3-D area `A_T` and UV area `a_T` spreads its surface over its UV
//! polygon with density `rho_T = A_T / a_T` (docs/design.md section 2). [`SurfaceMeasure`] clips every
//! triangle against the base grid `G_0` (the half-texel grid of level 0, plus every level's
//! texel centres for sizes that are not powers of two) and keeps, per cell, the moments
//! `m[3a + b] = integral over the cell of s^a t^b rho dt` (`a, b in {0, 1, 2}`, `s, t` the cell's
//! local coordinates in `[0, 1]`, `dt` in UV area) in closed form (docs/design.md section 4).
//!
//! Storage grows with the mesh, not with the texel count: the cells wholly inside a triangle
//! (the common case, whose moments are `rho * FULL * cell area`) are kept as runs along a row
//! with the triangle's density; the cells cut by a triangle edge keep their nine exact moments.
//! Both lists are sorted by row with a row index.

mod clip;
pub(crate) mod grid;
mod plan;
mod pyramid;
pub mod range;
pub mod stretch;

pub use plan::{max_cell_visits, MeasurePlan, MAX_UV};

pub(crate) use pyramid::CellGrid;
pub use range::{local_range, LocalRange};
pub use stretch::Stretch;

/// Cells of the coarse grid `G_1` (dense per-cell moments of the surface methods that
/// integrate hats) of a `w x h` texture: what the memory estimate of those methods counts.
pub fn coarse_cells(w: usize, h: usize) -> u64 {
    let levels = level_count(w, h);
    if levels < 2 {
        return 0;
    }
    let mode = crate::edge::EdgeMode::Repeat;
    let nx = grid::Axis::coarse(w, 1, levels, mode).cells() as u64;
    let ny = grid::Axis::coarse(h, 1, levels, mode).cells() as u64;
    nx * ny
}

use rayon::prelude::*;

use crate::edge::Edges;
use crate::error::Result;
use crate::image::level_count;
use crate::mesh::Mesh;
use clip::{column_moments, Poly, FULL};
use grid::{Axis, Fold};

/// What the measurement saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeasureStats {
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Triangles with zero (or non-finite) UV or 3-D area, or a UV area below what their
    /// coordinates resolve (see `MeasurePlan`): they carry no surface.
    pub degenerate: usize,
    /// Sum of `A_T` over the triangles that carry surface.
    pub surface_area: f64,
}

/// What a method reads besides level 0, and so what the surface measurement of a run must
/// hold ([`SurfaceMeasure::measure`]): the union over the run's methods
/// ([`crate::method::needs_of`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Needs {
    /// The surface area each level-0 texel carries ([`SurfaceMeasure::texel_areas`]).
    pub areas: bool,
    /// Every cell's nine moments on the base grid (docs/design.md section 4), which also give the
    /// areas.
    pub moments: bool,
    /// The parameterization's stretch per block ([`Stretch`]): the footprint
    /// shape of `pam-render`'s targets.
    pub stretch: bool,
}

impl Needs {
    /// Nothing: an image-space method, which ignores the mesh.
    pub const NOTHING: Needs = Needs {
        areas: false,
        moments: false,
        stretch: false,
    };
    /// Per-texel areas only (`box-ignore`, `pam-box`): the texel grid, a quarter of the cells.
    pub const AREAS: Needs = Needs {
        areas: true,
        ..Needs::NOTHING
    };
    /// The moments (`pam-tent`, the least-squares methods, the trilinear objective).
    pub const MOMENTS: Needs = Needs {
        moments: true,
        ..Needs::AREAS
    };
    /// The moments and the stretch (`pam-render`).
    pub const FOOTPRINT: Needs = Needs {
        stretch: true,
        ..Needs::MOMENTS
    };

    /// What either needs.
    pub const fn union(self, other: Needs) -> Needs {
        Needs {
            areas: self.areas || other.areas,
            moments: self.moments || other.moments,
            stretch: self.stretch || other.stretch,
        }
    }

    /// Whether anything of the surface is read.
    pub const fn surface(self) -> bool {
        self.areas || self.moments || self.stretch
    }

    /// Whether `have` (what a measurement holds) covers these needs.
    pub const fn met_by(self, have: Needs) -> bool {
        (!self.areas || have.areas)
            && (!self.moments || have.moments)
            && (!self.stretch || have.stretch)
    }
}

/// Per-cell surface moments of a mesh over a `width x height` texture (see the module docs).
#[derive(Clone, Debug)]
pub struct SurfaceMeasure {
    width: usize,
    height: usize,
    edges: Edges,
    pub(crate) xa: Axis,
    pub(crate) ya: Axis,
    /// Whether cut cells keep all nine moments (else only their area, on the texel grid).
    moments: bool,
    /// The storage of rows `b * BAND_ROWS..`, as the parallel bands made it (no copy).
    bands: Vec<Band>,
    stats: MeasureStats,
    /// The footprint shape per block ([`Stretch`]), kept with the moments.
    stretch: Option<Stretch>,
    /// The triangles measured (kept with the moments), for [`SurfaceMeasure::reweighted`].
    mesh: Option<std::sync::Arc<Mesh>>,
}

/// One band of rows: runs of whole cells and cut cells, sorted by row, with row indexes.
#[derive(Clone, Debug, Default)]
struct Band {
    /// Runs of cells covered whole by one triangle; row `r` of the band is
    /// `run_start[r]..run_start[r + 1]`.
    runs: Vec<Run>,
    run_start: Vec<usize>,
    /// Cells cut by triangle edges (global index), ascending, with their exact moments
    /// (UV-area units); row `r` is `cut_start[r]..cut_start[r + 1]`.
    cut_cells: Vec<usize>,
    cut: Vec<[f64; 9]>,
    /// The cut cells' areas when only areas are kept (then `cut` is empty).
    cut_area: Vec<f64>,
    cut_start: Vec<usize>,
}

/// Cells `first..=last` of row `row`, each covered whole by a triangle of density `rho`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Run {
    pub row: u32,
    pub first: u32,
    pub last: u32,
    pub rho: f64,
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
    /// Measures `mesh` over a `width x height` texture with the given edge modes: every cell's
    /// nine moments on the base grid, which every method can use.
    ///
    /// Panics if `width` or `height` is zero (callers validate texture sizes) or if the mesh
    /// exceeds a limit of [`SurfaceMeasure::try_new`].
    pub fn new(mesh: &Mesh, width: usize, height: usize, edges: Edges) -> SurfaceMeasure {
        Self::try_new(mesh, width, height, edges).unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`SurfaceMeasure::new`], or [`Error::Limit`](crate::Error::Limit) when a UV lies beyond
    /// [`MAX_UV`] or the measurement would visit more than [`max_cell_visits`] grid cells
    /// (checked before any work is done; see [`MeasurePlan`]).
    pub fn try_new(mesh: &Mesh, width: usize, height: usize, edges: Edges) -> Result<Self> {
        Self::measure(mesh, width, height, edges, Needs::FOOTPRINT)
    }

    /// Measures what `needs` says and no more: per-texel areas on the texel grid, or the nine
    /// moments of every cell of the base grid, and the stretch when asked for (the one
    /// measurement of a run, for the union of its methods' [`Needs`]; with the stretch it keeps
    /// its triangles too, for [`SurfaceMeasure::reweighted`]). Errors as
    /// [`SurfaceMeasure::try_new`].
    pub fn measure(
        mesh: &Mesh,
        width: usize,
        height: usize,
        edges: Edges,
        needs: Needs,
    ) -> Result<Self> {
        let mut m = Self::build(mesh, width, height, edges, needs.moments, None)?;
        if needs.stretch {
            m.stretch = Some(Stretch::new(mesh, width, height, edges));
            if needs.moments {
                m.mesh = Some(std::sync::Arc::new(mesh.clone()));
            }
        }
        Ok(m)
    }

    /// What this measurement holds, as [`Needs`] (which methods it can serve).
    pub fn holds(&self) -> Needs {
        Needs {
            areas: true,
            moments: self.moments,
            stretch: self.stretch.is_some(),
        }
    }

    /// The same measurement with each triangle's density multiplied by `weight(triangle)`
    /// (`rho_T w_T`; triangles of weight 0 or below, or not finite, carry nothing): the
    /// weighted surface measure of a fit that counts some of the surface more than the rest
    /// (`pam-render`'s view weights). The grids and the stretch are this measure's. `None`
    /// for a measure that keeps no triangles (one without the moments and the stretch).
    pub fn reweighted(
        &self,
        weight: impl Fn(&crate::mesh::Triangle) -> f64,
    ) -> Option<Result<SurfaceMeasure>> {
        let mesh = self.mesh.as_ref()?;
        let weights: Vec<f64> = mesh.triangles.iter().map(weight).collect();
        let (w, h, e) = (self.width, self.height, self.edges);
        Some(
            Self::build(mesh, w, h, e, true, Some(&weights)).map(|mut m| {
                m.stretch = self.stretch.clone();
                m
            }),
        )
    }

    /// What a measurement (with all moments, or areas only) would cost, and whether it is
    /// within the limits, without doing it.
    pub fn plan(
        mesh: &Mesh,
        width: usize,
        height: usize,
        edges: Edges,
        needs: Needs,
    ) -> Result<MeasurePlan> {
        let (xa, ya) = Self::axes(width, height, edges, needs.moments);
        plan::prepare(mesh, &xa, &ya, needs.moments, None).map(|p| p.2)
    }

    /// The grid's axes: the base grid's with `moments`, else the texel grid's.
    fn axes(width: usize, height: usize, edges: Edges, moments: bool) -> (Axis, Axis) {
        assert!(width > 0 && height > 0, "texture size must be positive");
        if moments {
            let levels = level_count(width, height);
            (
                Axis::base(width, levels, edges.u),
                Axis::base(height, levels, edges.v),
            )
        } else {
            (Axis::texels(width, edges.u), Axis::texels(height, edges.v))
        }
    }

    /// Whether every cell's moments are kept ([`SurfaceMeasure::new`]) or only per-texel areas
    /// ([`Needs::AREAS`]).
    pub fn has_moments(&self) -> bool {
        self.moments
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        mesh: &Mesh,
        width: usize,
        height: usize,
        edges: Edges,
        moments: bool,
        weights: Option<&[f64]>,
    ) -> Result<SurfaceMeasure> {
        let (xa, ya) = Self::axes(width, height, edges, moments);
        let ny = ya.cells();
        let (prepared, stats, _) = plan::prepare(mesh, &xa, &ya, moments, weights)?;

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

        let bands: Vec<Band> = bins
            .par_iter()
            .enumerate()
            .map(|(b, bin)| {
                let rows = (b * BAND_ROWS, (b * BAND_ROWS + BAND_ROWS).min(ny));
                // Scratch buffers live per thread: allocating them per band would map and
                // unmap pages all the time, and the TLB shootdowns serialise the threads.
                SCRATCH.with_borrow_mut(|scratch| {
                    if moments {
                        measure_band::<true>(&prepared, bin, &xa, &ya, rows, scratch)
                    } else {
                        measure_band::<false>(&prepared, bin, &xa, &ya, rows, scratch)
                    }
                })
            })
            .collect();
        Ok(SurfaceMeasure {
            width,
            height,
            edges,
            xa,
            ya,
            moments,
            bands,
            stats,
            // Set by `measure` (a reweighted measure takes the stretch of the one it reweights).
            stretch: None,
            mesh: None,
        })
    }

    /// The parameterization's stretch (measured when [`Needs::stretch`] asks for it, as by
    /// [`SurfaceMeasure::new`]).
    pub fn stretch(&self) -> Option<&Stretch> {
        self.stretch.as_ref()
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

    /// Number of cells cut by triangle edges (the sparse part of the storage).
    pub fn cut_cells(&self) -> usize {
        self.bands.iter().map(|b| b.cut_cells.len()).sum()
    }

    /// Row `q` of the base grid: its runs of whole cells, and its cut cells (global indices)
    /// with their moments.
    pub(crate) fn row_parts(&self, q: usize) -> (&[Run], &[usize], &[[f64; 9]]) {
        assert!(self.moments, "this surface measure keeps areas only");
        let (b, r) = (&self.bands[q / BAND_ROWS], q % BAND_ROWS);
        let cut = b.cut_start[r]..b.cut_start[r + 1];
        (
            &b.runs[b.run_start[r]..b.run_start[r + 1]],
            &b.cut_cells[cut.clone()],
            &b.cut[cut],
        )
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
    /// (docs/design.md section 3, `pam-box`), row-major.
    pub fn texel_areas(&self) -> Vec<f64> {
        let (w, nx) = (self.width, self.xa.cells());
        let tx: Vec<usize> = (0..nx).map(|p| texel_of(&self.xa, p)).collect();
        let dx: Vec<f64> = (0..nx).map(|p| self.xa.width(p)).collect();
        let ty: Vec<usize> = (0..self.ya.cells())
            .map(|q| texel_of(&self.ya, q))
            .collect();
        let mut areas = vec![0.0; w * self.height];
        areas.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let q0 = ty.partition_point(|&t| t < y);
            let q1 = ty.partition_point(|&t| t <= y);
            for q in q0..q1 {
                let dy = self.ya.width(q);
                let (b, r) = (&self.bands[q / BAND_ROWS], q % BAND_ROWS);
                for r in &b.runs[b.run_start[r]..b.run_start[r + 1]] {
                    for p in r.first as usize..=r.last as usize {
                        out[tx[p]] += r.rho * dx[p] * dy;
                    }
                }
                for k in b.cut_start[r]..b.cut_start[r + 1] {
                    let a = if self.moments {
                        b.cut[k][0]
                    } else {
                        b.cut_area[k]
                    };
                    out[tx[b.cut_cells[k] - q * nx]] += a;
                }
            }
        });
        areas
    }

    /// The moments of every cell of base-grid row `q`, written into `out` (length = cells
    /// per row).
    pub(crate) fn row_moments(&self, q: usize, out: &mut [[f64; 9]]) {
        let nx = self.xa.cells();
        let dy = self.ya.width(q);
        out.iter_mut().for_each(|o| *o = [0.0; 9]);
        let (runs, cells, cut) = self.row_parts(q);
        for r in runs {
            let cells = r.first as usize..=r.last as usize;
            for (p, o) in cells.clone().zip(&mut out[cells]) {
                let s = r.rho * self.xa.width(p) * dy;
                for (o, f) in o.iter_mut().zip(&FULL) {
                    *o += f * s;
                }
            }
        }
        for (c, m) in cells.iter().zip(cut) {
            for (o, m) in out[c - q * nx].iter_mut().zip(m) {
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

/// Clips the binned triangles against the rows `rows.0..rows.1` of the base grid. Returns the
/// band's cut cells in ascending order with their summed moments; every cell's sum runs in
/// triangle order, so results are the same for any thread count.
fn measure_band<const ALL: bool>(
    tris: &[Prepared],
    bin: &[u32],
    xa: &Axis,
    ya: &Axis,
    rows: (usize, usize),
    scratch: &mut BandScratch,
) -> Band {
    let nx = xa.cells();
    // Band-local cell -> index into `pieces`, so pieces of one cell add up in place.
    let BandScratch { slot, pieces, runs } = scratch;
    slot.resize((rows.1 - rows.0) * nx, u32::MAX);
    pieces.clear();
    runs.clear();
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
            // Walk the columns by tile and cell, without a division per cell.
            let (e0, e1) = (xa.ext_cell(u0), xa.ext_cell(u1));
            let cells = nx as i64;
            let (mut k, mut pc) = (e0.div_euclid(cells), e0.rem_euclid(cells) as usize);
            let mut run: Option<Run> = None;
            for _ in e0..=e1 {
                let tile = k as f64;
                let (x0, x1) = (tile + xa.lines[pc], tile + xa.lines[pc + 1]);
                let (p, fu) = xa.fold_tile(k, pc);
                pc += 1;
                if pc == nx {
                    pc = 0;
                    k += 1;
                }
                let local_cell = (q - rows.0) * nx + p;
                let whole = x0 >= fa && x1 <= fb;
                let collapsed = matches!(fu, Fold::Collapse(_)) || matches!(fv, Fold::Collapse(_));
                if whole && !collapsed {
                    // Extend the current run (either direction: mirror tiles run backwards).
                    let p = p as u32;
                    match &mut run {
                        Some(r) if p == r.last + 1 => r.last = p,
                        Some(r) if p + 1 == r.first => r.first = p,
                        _ => {
                            runs.extend(run.take());
                            run = Some(Run {
                                row: q as u32,
                                first: p,
                                last: p,
                                rho: t.rho,
                            });
                        }
                    }
                    continue;
                }
                let local = if whole {
                    FULL
                } else {
                    column_moments::<ALL>(&strip, x0, x1, y0, dy)
                };
                if local[0] <= 0.0 {
                    continue;
                }
                let scale = t.rho * (x1 - x0) * dy;
                let m = fold_moments(local.map(|m| m * scale), fu, fv);
                match slot[local_cell] {
                    u32::MAX => {
                        slot[local_cell] = pieces.len() as u32;
                        pieces.push(m);
                    }
                    k => {
                        let acc = &mut pieces[k as usize];
                        acc.iter_mut().zip(&m).for_each(|(a, b)| *a += b);
                    }
                }
            }
            runs.extend(run);
        }
    }
    // Rows in order; within a row, triangle order (a stable sort).
    runs.sort_by_key(|r| r.row);
    let n_rows = rows.1 - rows.0;
    let mut band = Band {
        runs: runs.clone(),
        run_start: (0..=n_rows)
            .map(|r| runs.partition_point(|run| (run.row as usize) < rows.0 + r))
            .collect(),
        cut_cells: Vec::with_capacity(pieces.len()),
        cut: Vec::with_capacity(if ALL { pieces.len() } else { 0 }),
        cut_area: Vec::with_capacity(if ALL { 0 } else { pieces.len() }),
        cut_start: Vec::with_capacity(n_rows + 1),
    };
    for (r, row) in slot.chunks_mut(nx).enumerate() {
        band.cut_start.push(band.cut_cells.len());
        for (p, k) in row.iter_mut().enumerate() {
            if *k != u32::MAX {
                band.cut_cells.push((rows.0 + r) * nx + p);
                if ALL {
                    band.cut.push(pieces[*k as usize]);
                } else {
                    band.cut_area.push(pieces[*k as usize][0]);
                }
                *k = u32::MAX;
            }
        }
    }
    band.cut_start.push(band.cut_cells.len());
    band
}

thread_local! {
    static SCRATCH: std::cell::RefCell<BandScratch> = std::cell::RefCell::default();
}

/// Per-thread buffers of [`measure_band`]; `slot` is all `u32::MAX` between bands.
#[derive(Default)]
struct BandScratch {
    slot: Vec<u32>,
    pieces: Vec<[f64; 9]>,
    runs: Vec<Run>,
}

/// Moments of a piece after the edge mode moved it: `s -> 1 - s` or `s -> s0`, per axis.
fn fold_moments(m: [f64; 9], fu: Fold, fv: Fold) -> [f64; 9] {
    // Axis 0 (s) is the first index of m[3a + b]; transform it, then t.
    let mut out = m;
    for (axis, fold) in [(0usize, fu), (1usize, fv)] {
        if fold == Fold::Keep {
            continue;
        }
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
