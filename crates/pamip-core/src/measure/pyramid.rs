//! Moments on the coarse grids `G_l` (docs/design.md section 4), built level by level.
//!
//! `G_1` gathers the base grid's cells; `G_(l+1)` gathers `G_l`'s. On `G_l` the hats of levels
//! `>= l` are polynomial, so the integrals that level `l`'s methods need are exact linear
//! combinations of a cell's moments: `rho` moments up to degree 2 per axis (products of two
//! hats) and `f rho` moments up to degree 1 per axis (one hat times the original texture `f`).
//! A cell's moments are moved to its parent's local frame `S = a + b s` by the binomial formula.

// The numerical kernels index several arrays (taps, slots, channels) by one index: index
// loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use super::grid::{Axis, Tap};
use super::SurfaceMeasure;
use crate::image::{level_count, Image};

pub(crate) struct CellGrid {
    /// This is `G_level`; its hats of levels `>= level` are polynomial on every cell.
    pub level: usize,
    /// The first row held: 0 for a whole grid, else the grid is a band of rows
    /// `q0..q0 + rho.len() / xa.cells()` (see [`CellGrid::stream`]).
    pub q0: usize,
    pub levels: usize,
    pub xa: Axis,
    pub ya: Axis,
    /// `rho[c][3a + b] = integral over cell c of S^a T^b rho dt`.
    pub rho: Vec<[f64; 9]>,
    pub channels: usize,
    /// `f[(4c + 2a + b) * channels + k] = integral over cell c of S^a T^b f_k rho dt`.
    pub f: Vec<f64>,
}

/// `S^a = sum_i T[a][i] s^i` for `S = alpha + beta s`, `a, i <= 2`.
fn power_map(alpha: f64, beta: f64) -> [[f64; 3]; 3] {
    [
        [1.0, 0.0, 0.0],
        [alpha, beta, 0.0],
        [alpha * alpha, 2.0 * alpha * beta, beta * beta],
    ]
}

fn move_rho(m: &[f64; 9], tx: &[[f64; 3]; 3], ty: &[[f64; 3]; 3], out: &mut [f64; 9]) {
    // First along t (second index), then along s.
    let mut h = [0.0; 9];
    for i in 0..3 {
        for b in 0..3 {
            let mut s = 0.0;
            for j in 0..=b {
                s += ty[b][j] * m[3 * i + j];
            }
            h[3 * i + b] = s;
        }
    }
    for a in 0..3 {
        for b in 0..3 {
            let mut s = 0.0;
            for i in 0..=a {
                s += tx[a][i] * h[3 * i + b];
            }
            out[3 * a + b] += s;
        }
    }
}

impl CellGrid {
    /// `G_1` from the base grid, with `f rho` moments of `level0` when given. `None` for a
    /// one-level chain.
    pub fn first(measure: &SurfaceMeasure, level0: Option<&Image>) -> Option<CellGrid> {
        let fb = FirstBands::new(measure, level0)?;
        let rows = fb.rows(0..fb.ya.cells());
        Some(CellGrid {
            level: 1,
            q0: 0,
            levels: fb.levels,
            xa: fb.xa.clone(),
            ya: fb.ya.clone(),
            rho: rows.rho,
            channels: rows.channels,
            f: rows.f,
        })
    }

    /// `G_(level+1)`, or `None` past the coarsest level.
    pub fn coarser(&self) -> Option<CellGrid> {
        let l = self.level + 1;
        if l >= self.levels {
            return None;
        }
        let xa = Axis::coarse(self.xa.n, l, self.levels, self.xa.mode);
        let ya = Axis::coarse(self.ya.n, l, self.levels, self.ya.mode);
        let c = Coarsen::new(&self.xa, &self.ya, &xa, &ya);
        let fine = RowsRef {
            q0: self.q0,
            nx: self.xa.cells(),
            channels: self.channels,
            rho: &self.rho,
            f: &self.f,
        };
        let rows = c.rows_in(fine, 0..ya.cells(), &mut Pool::default());
        Some(CellGrid {
            level: l,
            q0: 0,
            levels: self.levels,
            xa,
            ya,
            rho: rows.rho,
            channels: self.channels,
            f: rows.f,
        })
    }

    /// For this grid's own level `l`: per texel `integral phi_lk rho` and, per texel and
    /// channel, `integral phi_lk f rho` (the numerator and denominator of `pam-tent`).
    pub fn hat_integrals(&self) -> (Vec<f64>, Vec<f64>) {
        let l = self.level;
        let (wl, hl) = (grid_len(&self.xa, l), grid_len(&self.ya, l));
        let ch = self.channels;
        let mut den = vec![0.0; wl * hl];
        let mut num = vec![0.0; wl * hl * ch];
        let nx = self.xa.cells();
        let taps_x: Vec<[Tap; 2]> = (0..nx).map(|p| self.xa.taps(l, p)).collect();
        for q in 0..self.ya.cells() {
            let taps_y = self.ya.taps(l, q);
            for p in 0..nx {
                let c = q * nx + p;
                let m = &self.rho[c];
                if m[0] == 0.0 {
                    continue;
                }
                let f = &self.f[c * 4 * ch..(c + 1) * 4 * ch];
                for ty in &taps_y {
                    for tx in &taps_x[p] {
                        let k = ty.texel * wl + tx.texel;
                        let w = [tx.a * ty.a, tx.a * ty.b, tx.b * ty.a, tx.b * ty.b];
                        den[k] += w[0] * m[0] + w[1] * m[1] + w[2] * m[3] + w[3] * m[4];
                        for j in 0..ch {
                            num[k * ch + j] += w[0] * f[j]
                                + w[1] * f[ch + j]
                                + w[2] * f[2 * ch + j]
                                + w[3] * f[3 * ch + j];
                        }
                    }
                }
            }
        }
        (den, num)
    }
}

fn grid_len(axis: &Axis, l: usize) -> usize {
    super::grid::level_len(axis.n, l)
}

/// Adds `integral S^A T^B f rho` (`A, B <= 1`) of one base cell to its parent's moments.
/// On the base cell `f` is bilinear: `sum over taps c(ix, iy) wx(s) wy(t)`.
fn add_f_moments(
    m: &[f64; 9],
    img: &Image,
    taps_x: &[Tap; 2],
    taps_y: &[Tap; 2],
    nx: (usize, f64, f64),
    ny: (usize, f64, f64),
    out: &mut [f64],
) {
    let ch = img.channels;
    // Coefficients in s of S^A * wx(s), per A and tap; likewise in t.
    let poly = |t: &Tap, alpha: f64, beta: f64| {
        [
            [t.a, t.b, 0.0],
            [alpha * t.a, alpha * t.b + beta * t.a, beta * t.b],
        ]
    };
    let px = [poly(&taps_x[0], nx.1, nx.2), poly(&taps_x[1], nx.1, nx.2)];
    let py = [poly(&taps_y[0], ny.1, ny.2), poly(&taps_y[1], ny.1, ny.2)];
    for (ty, pyt) in taps_y.iter().zip(&py) {
        // q[k][B] = sum_m py[B][m] m[k][m]
        let mut q = [[0.0; 2]; 3];
        for (k, qk) in q.iter_mut().enumerate() {
            for (b, qkb) in qk.iter_mut().enumerate() {
                *qkb = pyt[b][0] * m[3 * k] + pyt[b][1] * m[3 * k + 1] + pyt[b][2] * m[3 * k + 2];
            }
        }
        for (tx, pxt) in taps_x.iter().zip(&px) {
            let texel = img.texel(tx.texel, ty.texel);
            for a in 0..2 {
                for b in 0..2 {
                    let r = pxt[a][0] * q[0][b] + pxt[a][1] * q[1][b] + pxt[a][2] * q[2][b];
                    if r == 0.0 {
                        continue;
                    }
                    let o = &mut out[(2 * a + b) * ch..(2 * a + b + 1) * ch];
                    for (o, v) in o.iter_mut().zip(texel) {
                        *o += r * *v as f64;
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Streaming in row bands, for methods that cannot hold a whole `G_1` (at 8192^2 it would take
// 21 f64 per level-0 texel). A band of `G_(l+1)` is made from the band of `G_l` nested in it, so
// one pass over the bands of a coarse grid streams every finer grid with bounded memory.
// ---------------------------------------------------------------------------------------------

/// `G_1` cells per band (about 50 MB of moments for RGBA), and the fewest bands wanted.
const BAND_CELLS: usize = 1 << 18;
const MIN_BANDS: usize = 16;

impl CellGrid {
    /// Streams the grids `G_1 ..= G_(levels - 1)` of `measure`, with the `f rho` moments of
    /// `level0`, as bands of rows: `visit` runs once per band (a `CellGrid` whose `q0` is its
    /// first row; the bands of one grid are disjoint and cover it), and `sink(level, result)`
    /// receives the results of each level in row order. Fine grids are cut into bands that are
    /// independent (each is made from the base rows under it) and processed in parallel, a
    /// bounded number at a time; the coarse grids, once small, are visited whole. The band
    /// layout depends only on the sizes, so results are the same for any thread count.
    pub fn stream<T: Send>(
        measure: &SurfaceMeasure,
        level0: &Image,
        visit: impl Fn(&CellGrid) -> T + Sync,
        mut sink: impl FnMut(usize, T),
    ) {
        let Some(fb) = FirstBands::new(measure, Some(level0)) else {
            return;
        };
        let levels = fb.levels;
        let (w, h, edges) = (measure.width(), measure.height(), measure.edges());
        // axes[l - 1] is G_l.
        let mut axes = vec![(fb.xa.clone(), fb.ya.clone())];
        for l in 2..levels {
            axes.push((
                Axis::coarse(w, l, levels, edges.u),
                Axis::coarse(h, l, levels, edges.v),
            ));
        }
        // coarsen[l - 1]: G_l -> G_(l+1).
        let coarsen: Vec<Coarsen> = (1..levels - 1)
            .map(|l| {
                let (f, c) = (&axes[l - 1], &axes[l]);
                Coarsen::new(&f.0, &f.1, &c.0, &c.1)
            })
            .collect();
        let (nx1, ny1) = (axes[0].0.cells(), axes[0].1.cells());
        let per_band = (BAND_CELLS / nx1).clamp(1, (ny1 / MIN_BANDS).max(1));
        // The band grid G_kb: the coarsest whose rows each hold at most `per_band` G_1 rows.
        let mut spans: Vec<std::ops::Range<usize>> = (0..ny1).map(|q| q..q + 1).collect();
        let mut kb = 1;
        for l in 2..levels {
            let next: Vec<std::ops::Range<usize>> = (0..axes[l - 1].1.cells())
                .map(|qc| {
                    let r = coarsen[l - 2].fine_rows(qc..qc + 1);
                    spans[r.start].start..spans[r.end - 1].end
                })
                .collect();
            if next.iter().any(|r| r.len() > per_band) {
                break;
            }
            spans = next;
            kb = l;
        }
        let grid = |level: usize, rows: Rows| CellGrid {
            level,
            q0: rows.q0,
            levels,
            xa: axes[level - 1].0.clone(),
            ya: axes[level - 1].1.clone(),
            rho: rows.rho,
            channels: level0.channels,
            f: rows.f,
        };
        let back = |g: CellGrid| Rows {
            q0: g.q0,
            nx: g.xa.cells(),
            channels: g.channels,
            rho: g.rho,
            f: g.f,
        };
        let mut full = if kb == 1 {
            grid(1, fb.rows(0..ny1))
        } else {
            let n_bands = axes[kb - 1].1.cells();
            // Bands in flight: a few per thread (the sink then merges as it goes).
            let in_flight = 4 * rayon::current_num_threads().max(1);
            // Buffers shared by the bands of this stream (a band's are tens of megabytes:
            // fresh ones per band would be paid in page faults and zeroing).
            let pools = std::sync::Mutex::new(Vec::<Pool>::new());
            let (mut rho, mut f) = (Vec::new(), Vec::new());
            let mut start = 0;
            while start < n_bands {
                let end = (start + in_flight).min(n_bands);
                let bands: Vec<(Vec<T>, Rows)> = (start..end)
                    .into_par_iter()
                    .map(|b| {
                        let mut pool = pools.lock().unwrap().pop().unwrap_or_default();
                        let pool = &mut pool;
                        // Rows of G_l inside G_kb row b, finest first.
                        let mut ranges = Vec::with_capacity(kb);
                        ranges.push(b..b + 1);
                        for l in (1..kb).rev() {
                            let r = coarsen[l - 1].fine_rows(ranges.last().unwrap().clone());
                            ranges.push(r);
                        }
                        ranges.reverse();
                        let mut rows = fb.rows_in(ranges[0].clone(), pool);
                        let mut out = Vec::with_capacity(kb - 1);
                        for l in 1..kb {
                            let g = grid(l, rows);
                            out.push(visit(&g));
                            let fine = back(g);
                            rows = if l + 1 < kb {
                                coarsen[l - 1].rows_in(fine.view(), ranges[l].clone(), pool)
                            } else {
                                coarsen[l - 1].rows(&fine, ranges[l].clone())
                            };
                            pool.give(fine);
                        }
                        pools.lock().unwrap().push(std::mem::take(pool));
                        (out, rows)
                    })
                    .collect();
                for (out, rows) in bands {
                    for (l, t) in out.into_iter().enumerate() {
                        sink(l + 1, t);
                    }
                    rho.extend(rows.rho);
                    f.extend(rows.f);
                }
                start = end;
            }
            grid(
                kb,
                Rows {
                    q0: 0,
                    nx: axes[kb - 1].0.cells(),
                    channels: level0.channels,
                    rho,
                    f,
                },
            )
        };
        for l in kb..levels {
            sink(l, visit(&full));
            if l + 1 < levels {
                let r = coarsen[l - 1].rows(&back(full), 0..axes[l].1.cells());
                full = grid(l + 1, r);
            }
        }
    }

    /// `integral f_k^2 rho` per channel over the whole surface, `f = g_0` (bilinear on every
    /// base cell: products of level-0 taps, degree <= 2 per axis). Rows summed in order.
    pub fn f_squared(measure: &SurfaceMeasure, level0: &Image) -> Vec<f64> {
        f_squared(measure, level0)
    }
}

/// Buffers kept by one worker between bands, so that a band does not pay page faults for
/// fresh memory.
#[derive(Default)]
struct Pool {
    rho: Vec<Vec<[f64; 9]>>,
    f: Vec<Vec<f64>>,
}

impl Pool {
    /// Buffers of the given lengths; their contents are stale (callers clear them).
    fn take(&mut self, n_rho: usize, n_f: usize) -> (Vec<[f64; 9]>, Vec<f64>) {
        let mut rho = self.rho.pop().unwrap_or_default();
        let mut f = self.f.pop().unwrap_or_default();
        rho.resize(n_rho, [0.0; 9]);
        rho.truncate(n_rho);
        f.resize(n_f, 0.0);
        f.truncate(n_f);
        (rho, f)
    }

    fn give(&mut self, rows: Rows) {
        self.rho.push(rows.rho);
        self.f.push(rows.f);
    }
}

/// Rows `q0..q0 + rows()` of a grid, every column, with [`CellGrid`]'s moments.
struct Rows {
    q0: usize,
    nx: usize,
    channels: usize,
    rho: Vec<[f64; 9]>,
    f: Vec<f64>,
}

impl Rows {
    fn view(&self) -> RowsRef<'_> {
        RowsRef {
            q0: self.q0,
            nx: self.nx,
            channels: self.channels,
            rho: &self.rho,
            f: &self.f,
        }
    }
}

/// [`Rows`] borrowed.
#[derive(Clone, Copy)]
struct RowsRef<'a> {
    q0: usize,
    nx: usize,
    channels: usize,
    rho: &'a [[f64; 9]],
    f: &'a [f64],
}

/// `integral_0^1 (alpha + beta s)^a ds`, `a <= 2`.
fn interval_moments(alpha: f64, beta: f64) -> [f64; 3] {
    [
        1.0,
        alpha + 0.5 * beta,
        alpha * alpha + alpha * beta + beta * beta / 3.0,
    ]
}

/// `integral_0^1 (alpha + beta s)^A (t.a + t.b s) ds`, `A <= 1`, per tap.
fn tap_moments(taps: &[Tap; 2], alpha: f64, beta: f64) -> [[f64; 2]; 2] {
    taps.map(|t| {
        [
            t.a + 0.5 * t.b,
            alpha * t.a + 0.5 * (alpha * t.b + beta * t.a) + beta * t.b / 3.0,
        ]
    })
}

/// Makes bands of `G_1` straight from the base grid. Cells covered whole by triangles (runs in
/// the measure) take a closed form: their moments in the parent's frame are
/// `rho * area * X_a * Y_b`, and their `f rho` moments are separable sums over the four taps.
struct FirstBands<'a> {
    measure: &'a SurfaceMeasure,
    level0: Option<&'a Image>,
    xa: Axis,
    ya: Axis,
    levels: usize,
    nest_x: Vec<(usize, f64, f64)>,
    nest_y: Vec<(usize, f64, f64)>,
    tx: Vec<[[f64; 3]; 3]>,
    taps_x: Vec<[Tap; 2]>,
    /// Per base column: `width * X_a` and `width * integral S^A w_tap`.
    xm: Vec<[f64; 3]>,
    xf: Vec<[[f64; 2]; 2]>,
}

impl<'a> FirstBands<'a> {
    /// `None` for a one-level chain.
    fn new(measure: &'a SurfaceMeasure, level0: Option<&'a Image>) -> Option<Self> {
        let (w, h) = (measure.width(), measure.height());
        let levels = level_count(w, h);
        if levels < 2 {
            return None;
        }
        let xa = Axis::coarse(w, 1, levels, measure.edges().u);
        let ya = Axis::coarse(h, 1, levels, measure.edges().v);
        let fx = &measure.xa;
        let nest_x = fx.nest_in(&xa);
        let nest_y = measure.ya.nest_in(&ya);
        let tx = nest_x.iter().map(|n| power_map(n.1, n.2)).collect();
        let taps_x: Vec<[Tap; 2]> = (0..fx.cells()).map(|p| fx.taps(0, p)).collect();
        let xm = (0..fx.cells())
            .map(|p| interval_moments(nest_x[p].1, nest_x[p].2).map(|v| v * fx.width(p)))
            .collect();
        let xf = (0..fx.cells())
            .map(|p| {
                let t = tap_moments(&taps_x[p], nest_x[p].1, nest_x[p].2);
                t.map(|t| t.map(|v| v * fx.width(p)))
            })
            .collect();
        Some(FirstBands {
            measure,
            level0,
            xa,
            ya,
            levels,
            nest_x,
            nest_y,
            tx,
            taps_x,
            xm,
            xf,
        })
    }

    /// The rows `range` of `G_1`, computed in parallel over rows.
    fn rows(&self, range: std::ops::Range<usize>) -> Rows {
        self.rows_in(range, &mut Pool::default())
    }

    /// [`FirstBands::rows`] in buffers from `pool`; every row is cleared just before it is
    /// filled (while it is in cache).
    fn rows_in(&self, range: std::ops::Range<usize>, pool: &mut Pool) -> Rows {
        let q0 = range.start;
        let ch = self.level0.map_or(0, |i| i.channels);
        let nxc = self.xa.cells();
        let (mut rho, mut f) = pool.take(nxc * range.len(), nxc * 4 * ch * range.len());
        rho.par_chunks_mut(nxc)
            .zip(f.par_chunks_mut((nxc * 4 * ch).max(1)))
            .enumerate()
            .for_each(|(i, (rho, f))| {
                rho.fill([0.0; 9]);
                f.fill(0.0);
                self.row(q0 + i, rho, f)
            });
        Rows {
            q0,
            nx: nxc,
            channels: ch,
            rho,
            f,
        }
    }

    fn row(&self, qc: usize, rho: &mut [[f64; 9]], f: &mut [f64]) {
        match self.level0.map_or(0, |i| i.channels) {
            0 => self.row_ch::<0>(qc, rho, f),
            1 => self.row_ch::<1>(qc, rho, f),
            2 => self.row_ch::<2>(qc, rho, f),
            3 => self.row_ch::<3>(qc, rho, f),
            4 => self.row_ch::<4>(qc, rho, f),
            _ => self.row_ch::<0>(qc, rho, f),
        }
    }

    /// [`FirstBands::row`] for `CH` channels (`CH == 0` without `level0`, or as the generic
    /// fallback for more than four channels).
    fn row_ch<const CH: usize>(&self, qc: usize, rho: &mut [[f64; 9]], f: &mut [f64]) {
        let m = self.measure;
        let fy = &m.ya;
        let ch = self.level0.map_or(0, |i| i.channels);
        let q0 = self.nest_y.partition_point(|n| n.0 < qc);
        let q1 = self.nest_y.partition_point(|n| n.0 <= qc);
        if CH != ch {
            // More than four channels: the simple path over the row's merged moments.
            let mut fine = vec![[0.0; 9]; m.xa.cells()];
            for q in q0..q1 {
                m.row_moments(q, &mut fine);
                let ty = power_map(self.nest_y[q].1, self.nest_y[q].2);
                let taps_y = fy.taps(0, q);
                for (p, mm) in fine.iter().enumerate() {
                    self.add_cell((p, q), mm, (&ty, &taps_y), rho, f);
                }
            }
            return;
        }
        for q in q0..q1 {
            let (_, ay, by) = self.nest_y[q];
            let dy = fy.width(q);
            let ym = interval_moments(ay, by);
            let taps_y = fy.taps(0, q);
            let yf = tap_moments(&taps_y, ay, by);
            let (runs, cut_cells, cut) = m.row_parts(q);
            // The two image rows under this base row.
            let rows = self.level0.map(|img| {
                let rl = img.width * ch;
                (
                    &img.data[taps_y[0].texel * rl..(taps_y[0].texel + 1) * rl],
                    &img.data[taps_y[1].texel * rl..(taps_y[1].texel + 1) * rl],
                )
            });
            for r in runs {
                let s0 = r.rho * dy;
                let sy = ym.map(|v| s0 * v);
                // Weights of the four texels for the four moments S^A T^B.
                let wy = [
                    [yf[0][0] * s0, yf[0][1] * s0],
                    [yf[1][0] * s0, yf[1][1] * s0],
                ];
                for p in r.first as usize..=r.last as usize {
                    let pc = self.nest_x[p].0;
                    let xm = &self.xm[p];
                    let o = &mut rho[pc];
                    for a in 0..3 {
                        for b in 0..3 {
                            o[3 * a + b] += xm[a] * sy[b];
                        }
                    }
                    let Some((r0, r1)) = rows else { continue };
                    let xf = &self.xf[p];
                    let tx = &self.taps_x[p];
                    let (i0, i1) = (tx[0].texel * CH, tx[1].texel * CH);
                    let fo = &mut f[pc * 4 * CH..(pc + 1) * 4 * CH];
                    for k in 0..CH {
                        let (c00, c01) = (r0[i0 + k] as f64, r0[i1 + k] as f64);
                        let (c10, c11) = (r1[i0 + k] as f64, r1[i1 + k] as f64);
                        // u[x tap][B]
                        let u0 = [
                            c00 * wy[0][0] + c10 * wy[1][0],
                            c00 * wy[0][1] + c10 * wy[1][1],
                        ];
                        let u1 = [
                            c01 * wy[0][0] + c11 * wy[1][0],
                            c01 * wy[0][1] + c11 * wy[1][1],
                        ];
                        fo[k] += xf[0][0] * u0[0] + xf[1][0] * u1[0];
                        fo[CH + k] += xf[0][0] * u0[1] + xf[1][0] * u1[1];
                        fo[2 * CH + k] += xf[0][1] * u0[0] + xf[1][1] * u1[0];
                        fo[3 * CH + k] += xf[0][1] * u0[1] + xf[1][1] * u1[1];
                    }
                }
            }
            let ty = power_map(ay, by);
            let nxb = m.xa.cells();
            for (cell, mm) in cut_cells.iter().zip(cut) {
                self.add_cell((cell - q * nxb, q), mm, (&ty, &taps_y), rho, f);
            }
        }
    }

    /// Adds the moments `mm` of base cell `(p, q)` to its coarse cell's in `rho` and, with
    /// `level0`, in `f`; `(ty, taps_y)`: row `q`'s power map in its coarse row and its taps.
    fn add_cell(
        &self,
        (p, q): (usize, usize),
        mm: &[f64; 9],
        (ty, taps_y): (&[[f64; 3]; 3], &[Tap; 2]),
        rho: &mut [[f64; 9]],
        f: &mut [f64],
    ) {
        if mm[0] == 0.0 {
            return;
        }
        let pc = self.nest_x[p].0;
        move_rho(mm, &self.tx[p], ty, &mut rho[pc]);
        if let Some(img) = self.level0 {
            let ch = img.channels;
            let fo = &mut f[pc * 4 * ch..(pc + 1) * 4 * ch];
            let (tx, nx, ny) = (&self.taps_x[p], self.nest_x[p], self.nest_y[q]);
            add_f_moments(mm, img, tx, taps_y, nx, ny, fo);
        }
    }
}

/// Makes bands of `G_(l+1)` from bands of `G_l`.
struct Coarsen {
    nest_x: Vec<(usize, f64, f64)>,
    nest_y: Vec<(usize, f64, f64)>,
    tx: Vec<[[f64; 3]; 3]>,
    nxc: usize,
}

impl Coarsen {
    fn new(fine_x: &Axis, fine_y: &Axis, coarse_x: &Axis, coarse_y: &Axis) -> Coarsen {
        let nest_x = fine_x.nest_in(coarse_x);
        let tx = nest_x.iter().map(|n| power_map(n.1, n.2)).collect();
        Coarsen {
            nest_x,
            nest_y: fine_y.nest_in(coarse_y),
            tx,
            nxc: coarse_x.cells(),
        }
    }

    /// The fine rows that make up the coarse rows `coarse`.
    fn fine_rows(&self, coarse: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let a = self.nest_y.partition_point(|n| n.0 < coarse.start);
        let b = self.nest_y.partition_point(|n| n.0 < coarse.end);
        a..b
    }

    /// The coarse rows `coarse` from `fine`, which must hold [`Coarsen::fine_rows`] of them.
    fn rows(&self, fine: &Rows, coarse: std::ops::Range<usize>) -> Rows {
        self.rows_in(fine.view(), coarse, &mut Pool::default())
    }

    /// [`Coarsen::rows`] in buffers from `pool`.
    fn rows_in(&self, fine: RowsRef, coarse: std::ops::Range<usize>, pool: &mut Pool) -> Rows {
        let fr = self.fine_rows(coarse.clone());
        assert!(fine.q0 <= fr.start && fr.end <= fine.q0 + fine.rho.len() / fine.nx.max(1));
        let (nxf, nxc, ch) = (fine.nx, self.nxc, fine.channels);
        let (mut rho_all, mut f_all) = pool.take(nxc * coarse.len(), nxc * 4 * ch * coarse.len());
        rho_all
            .par_chunks_mut(nxc)
            .zip(f_all.par_chunks_mut((nxc * 4 * ch).max(1)))
            .enumerate()
            .for_each(|(i, (rho, f))| {
                rho.fill([0.0; 9]);
                f.fill(0.0);
                let qc = coarse.start + i;
                for q in self.fine_rows(qc..qc + 1) {
                    let ty = power_map(self.nest_y[q].1, self.nest_y[q].2);
                    let (ay, by) = (ty[1][0], ty[1][1]);
                    for p in 0..nxf {
                        let c = (q - fine.q0) * nxf + p;
                        let m = &fine.rho[c];
                        if m[0] == 0.0 {
                            continue;
                        }
                        let pc = self.nest_x[p].0;
                        move_rho(m, &self.tx[p], &ty, &mut rho[pc]);
                        let (ax, bx) = (self.tx[p][1][0], self.tx[p][1][1]);
                        let src = &fine.f[c * 4 * ch..(c + 1) * 4 * ch];
                        let dst = &mut f[pc * 4 * ch..(pc + 1) * 4 * ch];
                        for k in 0..ch {
                            let g = |a: usize, b: usize| src[(2 * a + b) * ch + k];
                            dst[k] += g(0, 0);
                            dst[ch + k] += ay * g(0, 0) + by * g(0, 1);
                            dst[2 * ch + k] += ax * g(0, 0) + bx * g(1, 0);
                            dst[3 * ch + k] += ax * ay * g(0, 0)
                                + ax * by * g(0, 1)
                                + bx * ay * g(1, 0)
                                + bx * by * g(1, 1);
                        }
                    }
                }
            });
        Rows {
            q0: coarse.start,
            nx: nxc,
            channels: ch,
            rho: rho_all,
            f: f_all,
        }
    }
}

fn f_squared(measure: &SurfaceMeasure, level0: &Image) -> Vec<f64> {
    let ch = level0.channels;
    let (fx, fy) = (&measure.xa, &measure.ya);
    let nx = fx.cells();
    let taps_x: Vec<[Tap; 2]> = (0..nx).map(|p| fx.taps(0, p)).collect();
    let w = level0.width;
    let rows: Vec<Vec<f64>> = (0..fy.cells())
        .into_par_iter()
        .map(|q| {
            let mut out = vec![0.0; ch];
            let taps_y = fy.taps(0, q);
            let dy = fy.width(q);
            // f = sum over a, b <= 1 of c[a][b] s^a t^b on cell p, channel k.
            let coef = |p: usize, k: usize| {
                let mut c = [[0.0; 2]; 2];
                for ty in &taps_y {
                    for t in &taps_x[p] {
                        let v = level0.data[(ty.texel * w + t.texel) * ch + k] as f64;
                        c[0][0] += v * t.a * ty.a;
                        c[0][1] += v * t.a * ty.b;
                        c[1][0] += v * t.b * ty.a;
                        c[1][1] += v * t.b * ty.b;
                    }
                }
                c
            };
            let square = |c: [[f64; 2]; 2], m: &[f64; 9]| {
                let mut s = 0.0;
                for a in 0..2 {
                    for b in 0..2 {
                        for a2 in 0..2 {
                            for b2 in 0..2 {
                                s += c[a][b] * c[a2][b2] * m[3 * (a + a2) + b + b2];
                            }
                        }
                    }
                }
                s
            };
            let (runs, cut_cells, cut) = measure.row_parts(q);
            for r in runs {
                for p in r.first as usize..=r.last as usize {
                    let s = r.rho * fx.width(p) * dy;
                    let m = super::clip::FULL.map(|v| v * s);
                    for (k, o) in out.iter_mut().enumerate() {
                        *o += square(coef(p, k), &m);
                    }
                }
            }
            for (cell, m) in cut_cells.iter().zip(cut) {
                let p = cell - q * nx;
                for (k, o) in out.iter_mut().enumerate() {
                    *o += square(coef(p, k), m);
                }
            }
            out
        })
        .collect();
    let mut total = vec![0.0; ch];
    for r in rows {
        for (t, v) in total.iter_mut().zip(r) {
            *t += v;
        }
    }
    total
}
