//! Moments on the coarse grids `G_l` (DESIGN.md section 4), built level by level.
//!
//! `G_1` gathers the base grid's cells; `G_(l+1)` gathers `G_l`'s. On `G_l` the hats of levels
//! `>= l` are polynomial, so the integrals that level `l`'s methods need are exact linear
//! combinations of a cell's moments: `rho` moments up to degree 2 per axis (products of two
//! hats) and `f rho` moments up to degree 1 per axis (one hat times the original texture `f`).
//! A cell's moments are moved to its parent's local frame `S = a + b s` by the binomial formula.

use rayon::prelude::*;

use super::grid::{Axis, Tap};
use super::SurfaceMeasure;
use crate::image::{level_count, Image};

pub(crate) struct CellGrid {
    /// This is `G_level`; its hats of levels `>= level` are polynomial on every cell.
    pub level: usize,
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
        let (w, h) = (measure.width(), measure.height());
        let levels = level_count(w, h);
        if levels < 2 {
            return None;
        }
        let xa = Axis::coarse(w, 1, levels, measure.edges().u);
        let ya = Axis::coarse(h, 1, levels, measure.edges().v);
        let (fx, fy) = (&measure.xa, &measure.ya);
        let nest_x = fx.nest_in(&xa);
        let nest_y = fy.nest_in(&ya);
        let tx: Vec<[[f64; 3]; 3]> = nest_x.iter().map(|n| power_map(n.1, n.2)).collect();
        let taps_x: Vec<[Tap; 2]> = (0..fx.cells()).map(|p| fx.taps(0, p)).collect();
        let channels = level0.map_or(0, |i| i.channels);
        let nxc = xa.cells();

        let rows: Vec<(Vec<[f64; 9]>, Vec<f64>)> = (0..ya.cells())
            .into_par_iter()
            .map(|qc| {
                let mut rho = vec![[0.0; 9]; nxc];
                let mut f = vec![0.0; nxc * 4 * channels];
                let mut fine = vec![[0.0; 9]; fx.cells()];
                let q0 = nest_y.partition_point(|n| n.0 < qc);
                let q1 = nest_y.partition_point(|n| n.0 <= qc);
                for q in q0..q1 {
                    measure.row_moments(q, &mut fine);
                    let ty = power_map(nest_y[q].1, nest_y[q].2);
                    let taps_y = fy.taps(0, q);
                    for (p, m) in fine.iter().enumerate() {
                        if m[0] == 0.0 {
                            continue;
                        }
                        let pc = nest_x[p].0;
                        move_rho(m, &tx[p], &ty, &mut rho[pc]);
                        if let Some(img) = level0 {
                            let fo = &mut f[pc * 4 * channels..(pc + 1) * 4 * channels];
                            add_f_moments(m, img, &taps_x[p], &taps_y, nest_x[p], nest_y[q], fo);
                        }
                    }
                }
                (rho, f)
            })
            .collect();
        let (rho, f) = flatten(rows);
        Some(CellGrid {
            level: 1,
            levels,
            xa,
            ya,
            rho,
            channels,
            f,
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
        let nest_x = self.xa.nest_in(&xa);
        let nest_y = self.ya.nest_in(&ya);
        let tx: Vec<[[f64; 3]; 3]> = nest_x.iter().map(|n| power_map(n.1, n.2)).collect();
        let (nxf, nxc, ch) = (self.xa.cells(), xa.cells(), self.channels);
        let rows: Vec<(Vec<[f64; 9]>, Vec<f64>)> = (0..ya.cells())
            .into_par_iter()
            .map(|qc| {
                let mut rho = vec![[0.0; 9]; nxc];
                let mut f = vec![0.0; nxc * 4 * ch];
                let q0 = nest_y.partition_point(|n| n.0 < qc);
                let q1 = nest_y.partition_point(|n| n.0 <= qc);
                for q in q0..q1 {
                    let ty = power_map(nest_y[q].1, nest_y[q].2);
                    for p in 0..nxf {
                        let c = q * nxf + p;
                        let m = &self.rho[c];
                        if m[0] == 0.0 {
                            continue;
                        }
                        let pc = nest_x[p].0;
                        move_rho(m, &tx[p], &ty, &mut rho[pc]);
                        let (ax, bx) = (tx[p][1][0], tx[p][1][1]);
                        let (ay, by) = (ty[1][0], ty[1][1]);
                        let src = &self.f[c * 4 * ch..(c + 1) * 4 * ch];
                        let dst = &mut f[pc * 4 * ch..(pc + 1) * 4 * ch];
                        for k in 0..ch {
                            let g = |a: usize, b: usize| src[(2 * a + b) * ch + k];
                            // S = ax + bx s, T = ay + by t, degree <= 1 per axis.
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
                (rho, f)
            })
            .collect();
        let (rho, f) = flatten(rows);
        Some(CellGrid {
            level: l,
            levels: self.levels,
            xa,
            ya,
            rho,
            channels: ch,
            f,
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

fn flatten(rows: Vec<(Vec<[f64; 9]>, Vec<f64>)>) -> (Vec<[f64; 9]>, Vec<f64>) {
    let mut rho = Vec::new();
    let mut f = Vec::new();
    for (r, g) in rows {
        rho.extend(r);
        f.extend(g);
    }
    (rho, f)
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
