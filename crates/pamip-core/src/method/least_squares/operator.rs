//! Products of the assembled matrices with multi-channel, multi-level vectors.
//!
//! A vector holds, per level, `texels x G` values, channel-interleaved (`G` channels solved
//! together share every stencil read). Each output texel is one fixed sequence of operations,
//! and reductions are made of fixed chunks summed in order, so results are bit-identical for
//! any number of threads.

use rayon::prelude::*;

use super::system::{LevelSystem, UNIFORM};

/// Texels per chunk of the parallel vector operations (fixed: it sets the reduction order).
pub(crate) const CHUNK: usize = 4096;

/// Rows below which a level is processed serially (the threads would only wait on each other).
const PAR_MIN_TEXELS: usize = 16384;

/// Coefficients of one level's row of a block system:
/// `y_l = same M_ll x_l + up M_l,l+1 x_(l+1) + down M_l,l-1 x_(l-1) + tau x_l`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Coefs {
    pub same: f64,
    pub up: f64,
    pub down: f64,
}

impl Coefs {
    /// `M_ll x_l` alone.
    pub const SAME: Coefs = Coefs {
        same: 1.0,
        up: 0.0,
        down: 0.0,
    };
    /// `M_l,l+1 x_(l+1)` alone.
    pub const UP: Coefs = Coefs {
        same: 0.0,
        up: 1.0,
        down: 0.0,
    };
}

/// Where a level's neighbours in the block system are: `x[li - first]` is level index `li`.
pub(crate) struct Block<'a> {
    pub levels: &'a [LevelSystem],
    /// Level index (0-based, level `l = li + 1`) of `x[0]`.
    pub first: usize,
}

impl Block<'_> {
    /// One level's output `y` (overwritten, or added to when `accumulate`): the coefficients
    /// applied to the neighbouring levels of `x`, plus `tau * x_l`, zero where `mask` is false.
    /// Returns, per channel, `x_l' v` for the values `v` computed (summed row by row in order).
    #[allow(clippy::too_many_arguments)]
    pub fn apply_level<const G: usize>(
        &self,
        li: usize,
        c: Coefs,
        x: &[Vec<f64>],
        tau: Option<&[f32]>,
        mask: Option<&[bool]>,
        y: &mut [f64],
        accumulate: bool,
    ) -> [f64; G] {
        let s = &self.levels[li];
        let w = s.width();
        let at = |l: usize| &x[l - self.first][..];
        let xl = at(li);
        let xu = (c.up != 0.0).then(|| at(li + 1));
        let xd = (c.down != 0.0).then(|| at(li - 1));
        let row = |ty: usize, yr: &mut [f64], buf: &mut Vec<f64>| {
            buf.clear();
            buf.resize(w * G, 0.0);
            if c.same != 0.0 {
                same_row::<G>(s, ty, xl, c.same, buf);
            }
            if let Some(xu) = xu {
                up_row::<G>(s, &self.levels[li + 1], ty, xu, c.up, buf);
            }
            if let Some(xd) = xd {
                down_row::<G>(&self.levels[li - 1], w, ty, xd, c.down, buf);
            }
            let base = ty * w;
            let mut dot = [0.0; G];
            for jx in 0..w {
                let j = base + jx;
                let keep = mask.is_none_or(|m| m[j]);
                let t = tau.map_or(0.0, |t| f64::from(t[j]));
                for k in 0..G {
                    let i = jx * G + k;
                    let v = if keep {
                        buf[i] + t * xl[j * G + k]
                    } else {
                        0.0
                    };
                    dot[k] += xl[j * G + k] * v;
                    if accumulate {
                        yr[i] += v;
                    } else {
                        yr[i] = v;
                    }
                }
            }
            dot
        };
        let parts: Vec<[f64; G]> = if s.texels() >= PAR_MIN_TEXELS {
            y.par_chunks_mut(w * G)
                .enumerate()
                .map_init(Vec::new, |buf, (ty, yr)| row(ty, yr, buf))
                .collect()
        } else {
            let mut buf = Vec::new();
            y.chunks_mut(w * G)
                .enumerate()
                .map(|(ty, yr)| row(ty, yr, &mut buf))
                .collect()
        };
        let mut total = [0.0; G];
        for p in parts {
            for k in 0..G {
                total[k] += p[k];
            }
        }
        total
    }
}

/// `out += a M_ll x` on texel row `ty`.
fn same_row<const G: usize>(s: &LevelSystem, ty: usize, x: &[f64], a: f64, out: &mut [f64]) {
    let row = &s.rows[ty];
    let explicit = |rec: usize, sy: usize| &row.explicit[rec][3 * sy..3 * sy + 3];
    stencil_row::<G>(s, ty, &Stencil::of(s, ty, None), explicit, x, a, out);
}

/// `out += a M_l,l+1 x_(l+1)` on texel row `ty` of level `l` (`s`); `u` is level `l + 1`.
fn up_row<const G: usize>(
    s: &LevelSystem,
    u: &LevelSystem,
    ty: usize,
    x: &[f64],
    a: f64,
    out: &mut [f64],
) {
    let row = &s.rows[ty];
    let explicit = |rec: usize, sy: usize| &row.coupling[sy][rec][..];
    stencil_row::<G>(s, ty, &Stencil::of(s, ty, Some(u)), explicit, x, a, out);
}

/// Where a product's 3 x 3 stencils read: the partner rows of texel row `ty` and their 1-D
/// integrals, the partner columns of each texel and theirs, and the width of `x`'s level.
struct Stencil<'a> {
    rows: [u32; 3],
    ky: &'a [f64; 3],
    cols: &'a [[u32; 3]],
    kx: &'a [[f64; 3]],
    width: usize,
}

impl<'a> Stencil<'a> {
    /// The stencils of texel row `ty` of `s` in `M_ll` (`up`: `None`) or in `M_l,l+1` (`up`:
    /// level `l + 1`).
    fn of(s: &'a LevelSystem, ty: usize, up: Option<&LevelSystem>) -> Self {
        let (x, y) = (&s.x, &s.y);
        match up {
            None => Stencil {
                rows: y.part[ty],
                ky: &y.k[ty],
                cols: &x.part,
                kx: &x.k,
                width: s.width(),
            },
            Some(u) => Stencil {
                rows: y.up[ty],
                ky: &y.kc[ty],
                cols: &x.up,
                kx: &x.kc,
                width: u.width(),
            },
        }
    }
}

/// `out += a M x` on texel row `ty` of `s` for the stencils `t` (`M_ll` or `M_l,l+1`): a compact
/// texel's entries are `rho ky[sy] kx[sx]`, an explicit one's are `explicit(rec, sy)[sx]`.
#[inline(always)]
fn stencil_row<'a, const G: usize>(
    s: &LevelSystem,
    ty: usize,
    t: &Stencil<'_>,
    explicit: impl Fn(usize, usize) -> &'a [f64],
    x: &[f64],
    a: f64,
    out: &mut [f64],
) {
    let row = &s.rows[ty];
    let wx = t.width;
    let xr: [&[f64]; 3] = t
        .rows
        .map(|r| &x[r as usize * wx * G..(r as usize + 1) * wx * G]);
    for jx in 0..s.width() {
        let px = &t.cols[jx];
        let (p0, p1, p2) = (px[0] as usize * G, px[1] as usize * G, px[2] as usize * G);
        let mut acc = [0.0; G];
        match row.rec[jx] {
            UNIFORM => {
                let r = row.rho[jx];
                if r == 0.0 {
                    continue;
                }
                let kx = &t.kx[jx];
                for sy in 0..3 {
                    let xr = xr[sy];
                    let kk = t.ky[sy];
                    for (k, acc) in acc.iter_mut().enumerate() {
                        *acc += kk * (kx[0] * xr[p0 + k] + kx[1] * xr[p1 + k] + kx[2] * xr[p2 + k]);
                    }
                }
                let f = a * r;
                for (k, acc) in acc.iter().enumerate() {
                    out[jx * G + k] += f * acc;
                }
            }
            rec => {
                for sy in 0..3 {
                    let xr = xr[sy];
                    let e = explicit(rec as usize, sy);
                    for (k, acc) in acc.iter_mut().enumerate() {
                        *acc += e[0] * xr[p0 + k] + e[1] * xr[p1 + k] + e[2] * xr[p2 + k];
                    }
                }
                for (k, acc) in acc.iter().enumerate() {
                    out[jx * G + k] += a * acc;
                }
            }
        }
    }
}

/// `out += a M_l,l-1 x_(l-1)` on texel row `ty` of level `l`: the transpose of the finer
/// level `f`'s coupling. Each fine row that couples to `ty` is streamed once, in order, and
/// scattered into the (at most three) coarse texels of each fine texel.
fn down_row<const G: usize>(
    f: &LevelSystem,
    _w: usize,
    ty: usize,
    x: &[f64],
    a: f64,
    out: &mut [f64],
) {
    let wf = f.width();
    for &(jy, sy) in f.y.down(ty) {
        let (jy, sy) = (jy as usize, sy as usize);
        let row = &f.rows[jy];
        let ky = a * f.y.kc[jy][sy];
        let xr = &x[jy * wf * G..(jy + 1) * wf * G];
        for jx in 0..wf {
            let xv = &xr[jx * G..jx * G + G];
            let ux = &f.x.up[jx];
            let c: [f64; 3] = match row.rec[jx] {
                UNIFORM => {
                    let r = row.rho[jx] * ky;
                    if r == 0.0 {
                        continue;
                    }
                    let kx = &f.x.kc[jx];
                    [r * kx[0], r * kx[1], r * kx[2]]
                }
                rec => {
                    let e = &row.coupling[sy][rec as usize];
                    [a * e[0], a * e[1], a * e[2]]
                }
            };
            for sx in 0..3 {
                let o = &mut out[ux[sx] as usize * G..ux[sx] as usize * G + G];
                for k in 0..G {
                    o[k] += c[sx] * xv[k];
                }
            }
        }
    }
}

/// The fixed chunks of a multi-level vector: `(level position, first texel, end texel)`.
pub(crate) fn chunks(texels: &[usize]) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    for (l, &n) in texels.iter().enumerate() {
        let mut a = 0;
        while a < n {
            let b = (a + CHUNK).min(n);
            out.push((l, a, b));
            a = b;
        }
    }
    out
}

/// Runs `body` on every chunk in parallel and adds up its `N` per-chunk results in chunk order.
pub(crate) fn reduce<const N: usize>(
    chunks: &[(usize, usize, usize)],
    body: impl Fn(usize, usize, usize) -> [f64; N] + Sync,
) -> [f64; N] {
    let parts: Vec<[f64; N]> = chunks
        .par_iter()
        .with_min_len(4)
        .map(|&(l, a, b)| body(l, a, b))
        .collect();
    let mut total = [0.0; N];
    for p in parts {
        for (t, v) in total.iter_mut().zip(p) {
            *t += v;
        }
    }
    total
}

/// Splits every level of `v` (`G` values per texel) at the chunk boundaries.
pub(crate) fn split_mut(v: &mut [Vec<f64>], g: usize) -> Vec<&mut [f64]> {
    v.iter_mut().flat_map(|l| l.chunks_mut(CHUNK * g)).collect()
}

/// Splits every level of `v` (`G` values per texel) at the chunk boundaries, read-only.
pub(crate) fn split_ref(v: &[Vec<f64>], g: usize) -> Vec<&[f64]> {
    v.iter().flat_map(|l| l.chunks(CHUNK * g)).collect()
}
