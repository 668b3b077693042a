//! The problem one solve works on (docs/design.md sections 3 and 5): the assembled matrices of some
//! levels ([`super::system`]) combined into one symmetric positive definite system, with its
//! Tikhonov regularisation, its Jacobi weights and its preconditioner.
//!
//! For `pam-bilinear` a problem is one level, `M_ll c_l = b_l`; for `pam-trilinear` it is every
//! level, with the block-tridiagonal rows of section 3 (coefficients in [`Coefs`], right-hand
//! side weights `w_l`; see the module docs of [`super`]). Each used texel `j` gets the term
//! `tau_j (c_j - t_j)^2` toward its `pam-tent` value `t_j`. The problem offers what both solvers
//! ([`super::pcg`], [`super::mprgp`]) need: `A x`, `P^-1 r`, the right-hand side, the residual
//! in the `W` norm and the warm start.

use rayon::prelude::*;

use super::operator::{chunks, split_mut, Block, Coefs};
use super::precond;
use super::system::Assembly;

/// Which objective a system minimises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Kind {
    /// One level `li` on its own.
    Bilinear(usize),
    /// All levels together.
    Trilinear,
}

/// A symmetric positive definite system over some levels, with its regularisation.
pub(super) struct Problem<'a> {
    pub asm: &'a Assembly,
    /// Level index of the first level solved.
    pub first: usize,
    pub coefs: Vec<Coefs>,
    /// Right-hand side weight of `b_l`.
    pub weight: Vec<f64>,
    /// Per level, the texels in the system (the others are gutter-filled).
    pub used: Vec<Vec<bool>>,
    /// Tikhonov weights and the inverse diagonal, in `f32` (a weight needs no more, and the
    /// same values are used everywhere, so the system solved is exactly this one).
    pub tau: Vec<Vec<f32>>,
    pub inv_diag: Vec<Vec<f32>>,
    /// The patch preconditioner, per level.
    pub pre: Vec<precond::LevelPrecond>,
}

impl<'a> Problem<'a> {
    pub(super) fn new(asm: &'a Assembly, kind: Kind, eps: f64) -> Problem<'a> {
        let n = asm.levels.len();
        let (first, count) = match kind {
            Kind::Bilinear(li) => (li, 1),
            Kind::Trilinear => (0, n),
        };
        let mut sys = Problem {
            asm,
            first,
            coefs: Vec::new(),
            weight: Vec::new(),
            used: Vec::new(),
            tau: Vec::new(),
            inv_diag: Vec::new(),
            pre: Vec::new(),
        };
        for li in first..first + count {
            let c = match kind {
                Kind::Bilinear(_) => Coefs::SAME,
                Kind::Trilinear => {
                    let coarsest = li + 1 == n;
                    Coefs {
                        same: if coarsest { 1.0 / 3.0 } else { 2.0 / 3.0 },
                        up: if coarsest { 0.0 } else { 1.0 / 6.0 },
                        down: if li > 0 { 1.0 / 6.0 } else { 0.0 },
                    }
                }
            };
            let s = &asm.levels[li];
            let (w, h) = (s.width(), s.height());
            let used: Vec<bool> = s
                .rows
                .iter()
                .flat_map(|r| r.den.iter().map(|&d| d > asm.floor))
                .collect();
            let diag: Vec<f64> = (0..w * h)
                .into_par_iter()
                .map(|j| c.same * s.diag(j % w, j / w))
                .collect();
            let tau: Vec<f32> = (0..w * h)
                .into_par_iter()
                .map(|j| {
                    if !used[j] {
                        return 0.0;
                    }
                    let (jx, jy) = (j % w, j / w);
                    let mut m: f64 = 0.0;
                    for &py in &s.y.part[jy] {
                        for &px in &s.x.part[jx] {
                            let k = py as usize * w + px as usize;
                            if used[k] {
                                m = m.max(diag[k]);
                            }
                        }
                    }
                    (eps * m) as f32
                })
                .collect();
            let inv_diag = (0..w * h)
                .into_par_iter()
                .map(|j| {
                    if used[j] {
                        (1.0 / (diag[j] + f64::from(tau[j]))) as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            sys.coefs.push(c);
            sys.weight.push(c.same + c.up + c.down);
            sys.used.push(used);
            sys.tau.push(tau);
            sys.inv_diag.push(inv_diag);
        }
        sys.pre = (0..count)
            .map(|pos| {
                let s = &asm.levels[first + pos];
                let c = sys.coefs[pos].same;
                precond::LevelPrecond::new(s, c, &sys.tau[pos], &sys.used[pos])
            })
            .collect();
        sys
    }

    /// `z = P^-1 r`; returns `r' z` per channel.
    pub(super) fn precondition<const G: usize>(
        &self,
        r: &[Vec<f64>],
        z: &mut [Vec<f64>],
    ) -> [f64; G] {
        let mut rz = [0.0; G];
        for (pos, (z, r)) in z.iter_mut().zip(r).enumerate() {
            let w = self.asm.levels[self.first + pos].width();
            let d = self.pre[pos].apply::<G>(w, r, z);
            for k in 0..G {
                rz[k] += d[k];
            }
        }
        rz
    }

    /// `x += alpha p`, `r -= alpha q`, then `q = P^-1 r`; returns per channel
    /// `(||r||_W^2, r' z)`.
    pub(super) fn update_precondition<const G: usize>(
        &self,
        alpha: [f64; G],
        x: &mut [Vec<f64>],
        r: &mut [Vec<f64>],
        p: &[Vec<f64>],
        q: &mut [Vec<f64>],
    ) -> ([f64; G], [f64; G]) {
        let (mut rw, mut rz) = ([0.0; G], [0.0; G]);
        for pos in 0..q.len() {
            let w = self.asm.levels[self.first + pos].width();
            let inv = &self.inv_diag[pos];
            let (a, b) = self.pre[pos].update_apply::<G>(
                w,
                inv,
                alpha,
                &mut x[pos],
                &mut r[pos],
                &p[pos],
                &mut q[pos],
            );
            for k in 0..G {
                rw[k] += a[k];
                rz[k] += b[k];
            }
        }
        (rw, rz)
    }

    pub(super) fn texels(&self) -> Vec<usize> {
        self.used.iter().map(Vec::len).collect()
    }

    /// `y = A x` (or `y += A x`); returns `x' A x` per channel (meaningful when not
    /// accumulating).
    pub(super) fn apply<const G: usize>(
        &self,
        x: &[Vec<f64>],
        y: &mut [Vec<f64>],
        accumulate: bool,
    ) -> [f64; G] {
        let block = Block {
            levels: &self.asm.levels,
            first: self.first,
        };
        let mut total = [0.0; G];
        for (pos, y) in y.iter_mut().enumerate() {
            let d = block.apply_level::<G>(
                self.first + pos,
                self.coefs[pos],
                x,
                Some(&self.tau[pos]),
                Some(&self.used[pos]),
                y,
                accumulate,
            );
            for k in 0..G {
                total[k] += d[k];
            }
        }
        total
    }

    /// The `pam-tent` value of texel `j` of level position `pos`, channel `k`.
    pub(super) fn tent(&self, pos: usize, j: usize, k: usize) -> f64 {
        let s = &self.asm.levels[self.first + pos];
        let (w, ch) = (s.width(), self.asm.channels);
        let row = &s.rows[j / w];
        row.b[(j % w) * ch + k] / row.den[j % w]
    }

    /// The right-hand side `w_l b_j + tau_j t_j` (0 on unused texels).
    pub(super) fn rhs(&self, pos: usize, j: usize, k: usize) -> f64 {
        if !self.used[pos][j] {
            return 0.0;
        }
        let s = &self.asm.levels[self.first + pos];
        let (w, ch) = (s.width(), self.asm.channels);
        let b = s.rows[j / w].b[(j % w) * ch + k];
        self.weight[pos] * b + f64::from(self.tau[pos][j]) * self.tent(pos, j, k)
    }
}

/// Per texel bounds of one level: the local range of level 0 under each texel's hat
/// ([`crate::measure::local_range`]) within the storable range, channels interleaved.
pub(crate) struct LevelBounds {
    pub lo: Vec<f32>,
    pub hi: Vec<f32>,
}

/// The box a constrained solve keeps every coefficient in: the storable range `[lo, hi]`, and
/// within it, when `local` is given, a range per texel and channel (one [`LevelBounds`] per
/// level of the problem, in its order).
#[derive(Clone, Copy)]
pub(crate) struct Bounds<'a> {
    pub lo: f64,
    pub hi: f64,
    pub local: Option<&'a [LevelBounds]>,
    /// Channels of the per-texel bounds, and the first channel of the group solved.
    pub channels: usize,
    pub c0: usize,
}

impl Bounds<'_> {
    /// The range of texel `j` of the problem's level `pos`, channel `c0 + k`.
    #[inline(always)]
    pub fn at(&self, pos: usize, j: usize, k: usize) -> (f64, f64) {
        match self.local {
            None => (self.lo, self.hi),
            Some(l) => {
                let i = j * self.channels + self.c0 + k;
                (f64::from(l[pos].lo[i]), f64::from(l[pos].hi[i]))
            }
        }
    }

    /// The width of the storable range.
    pub fn span(&self) -> f64 {
        self.hi - self.lo
    }
}

/// One solve's outcome: iterations and the largest relative residual over its channels.
pub(super) struct Outcome {
    pub iterations: usize,
    pub residual: f64,
}

/// Warm start: `pam-tent` on used texels (clamped to `bounds`), 0 elsewhere.
pub(super) fn warm_start<const G: usize>(
    sys: &Problem,
    c0: usize,
    bounds: Option<Bounds<'_>>,
) -> Vec<Vec<f64>> {
    (0..sys.used.len())
        .map(|pos| {
            let n = sys.used[pos].len();
            let mut v = vec![0.0; n * G];
            v.par_chunks_mut(G).enumerate().for_each(|(j, t)| {
                if sys.used[pos][j] {
                    for (k, t) in t.iter_mut().enumerate() {
                        let x = sys.tent(pos, j, c0 + k);
                        *t = bounds.map_or(x, |b| {
                            let (lo, hi) = b.at(pos, j, k);
                            x.clamp(lo, hi)
                        });
                    }
                }
            });
            v
        })
        .collect()
}

pub(super) fn zeros<const G: usize>(sys: &Problem) -> Vec<Vec<f64>> {
    sys.texels().iter().map(|&n| vec![0.0; n * G]).collect()
}

/// `r = rhs - A x` (in `ax` holding `A x` on entry); returns per channel `||r||_W^2` and
/// `||rhs||_W^2` as `[r0.., b0..]`.
pub(super) fn residual<const G: usize>(sys: &Problem, c0: usize, ax: &mut [Vec<f64>]) -> [f64; 8] {
    let tex = sys.texels();
    let ch = chunks(&tex);
    let mut parts = split_mut(ax, G);
    let sums: Vec<[f64; 8]> = parts
        .par_iter_mut()
        .zip(ch.par_iter())
        .map(|(r, &(pos, a, b))| {
            let mut s = [0.0; 8];
            let inv = &sys.inv_diag[pos];
            for j in a..b {
                for k in 0..G {
                    let rhs = sys.rhs(pos, j, c0 + k);
                    let v = rhs - r[(j - a) * G + k];
                    r[(j - a) * G + k] = v;
                    s[k] += v * v * f64::from(inv[j]);
                    s[4 + k] += rhs * rhs * f64::from(inv[j]);
                }
            }
            s
        })
        .collect();
    sum_parts(&sums)
}

fn sum_parts(parts: &[[f64; 8]]) -> [f64; 8] {
    let mut t = [0.0; 8];
    for p in parts {
        for (t, v) in t.iter_mut().zip(p) {
            *t += v;
        }
    }
    t
}

/// Per channel `num / den` where `on` and `den > 0`, else 0: the step length or direction
/// update of a CG iteration, which a finished or broken-down channel does not take.
pub(super) fn ratio<const G: usize>(on: [bool; G], num: [f64; G], den: [f64; G]) -> [f64; G] {
    std::array::from_fn(|k| {
        if on[k] && den[k] > 0.0 {
            num[k] / den[k]
        } else {
            0.0
        }
    })
}

pub(super) fn relative(r2: f64, b2: f64) -> f64 {
    if b2 > 0.0 {
        (r2 / b2).sqrt()
    } else {
        r2.sqrt()
    }
}
