//! The least-squares methods (DESIGN.md sections 3 and 5): `pam-bilinear`, `pam-trilinear` and
//! their range-constrained forms.
//!
//! * **Systems.** [`system::assemble`] builds, exactly, `M_ll`, `M_l,l+1` and `b_l` for every
//!   level. `pam-bilinear` solves `M_ll c_l = b_l` per level; `pam-trilinear` solves the
//!   block-tridiagonal normal equations of `E` for all levels at once, with rows
//!   `same_l M_ll c_l + (1/6) (M_l,l-1 c_(l-1) + M_l,l+1 c_(l+1)) = w_l b_l`, where
//!   `same_l = 2/3` (`1/3` at the coarsest level `L`) and
//!   `w_l = same_l + 1/6 [l > 1] + 1/6 [l < L]`: the level-0 coupling `(1/6) M_1,0 c_0 =
//!   (1/6) b_1` has moved to the right-hand side, which gives `w_1 = 5/6` (or `1/3` when
//!   `L = 1`), `w_L = 1/2` and `w_l = 1` between.
//! * **Unused texels** (`integral phi rho` at most `1e-14` of the surface, as for `pam-tent`)
//!   are left out of every system and gutter-filled by push-pull.
//! * **Regularisation.** Every used texel gets the Tikhonov term `tau_j (c_j - t_j)^2`, `t` the
//!   `pam-tent` value, with `tau_j = eps * max { A_kk : k = j or a stencil neighbour of j, used }`
//!   and `eps = 1e-6` ([`SolveOptions::regularization`]). It bounds the Jacobi-scaled
//!   eigenvalues of texels that meet the surface in a sliver (or of charts smaller than a
//!   texel) away from zero, and pulls such texels to the tent value. The scale is the largest
//!   diagonal nearby, not the mean diagonal: densities differ by orders of magnitude between
//!   charts, and a mean-diagonal term would weigh 100 times more, relatively, in a chart 100
//!   times sparser than the mean. The constant was measured (`tests/least_squares.rs` checks
//!   the result): on an atlas of charts whose densities differ 100-fold, a noise texture,
//!   texels whose hat support is covered move by at most `4e-4` next to a chart border
//!   (`1e-5` two texels in; `eps = 1e-4` moved them by up to `1.3e-2`, three 8-bit steps)
//!   while the iteration counts of real assets do not change (a mesh of scattered
//!   sub-texel triangles needs about twice the iterations of `eps = 1e-4`).
//! * **Solving** ([`SolveOptions`]): conjugate gradients preconditioned by additive Schwarz over
//!   2 x 2 texel patches ([`precond`]; in uniform regions it halves Jacobi's iterations, and at
//!   charts a few texels wide it needs 6 times fewer), all channels of a group at once (the
//!   matrix is shared), warm-started from `pam-tent`, stopping when the relative residual
//!   `||b - A c||_W / ||b||_W <= tolerance` in every channel, where
//!   `||v||_W^2 = sum_j v_j^2 / A_jj`: each texel's residual weighted by the inverse of its
//!   diagonal, which weights texels by the surface they carry, every level alike, instead of
//!   letting the coarse levels' large entries dominate. The reported residual is recomputed
//!   from scratch at the end.
//! * **Bounds** (the constrained methods): MPRGP (Dostál, *Optimal Quadratic Programming
//!   Algorithms*, 2009: conjugate gradients on the free set, expansion steps by a fixed-step
//!   projected gradient when a bound is hit, proportioning steps that release bound
//!   coefficients), applied to the Jacobi-scaled problem, which converges R-linearly for any
//!   strictly convex QP. It stops when the projected gradient (the KKT residual) is below the
//!   tolerance in the same norm.
//!
//! Vectors take `4 x 8` bytes per texel and channel; channels are solved in groups so that
//! these stay under [`VECTOR_BUDGET`] (all channels at once up to 4096^2). Every reduction is a
//! sum of fixed chunks in a fixed order: results are identical for any number of threads.

// The numerical kernels index several arrays (taps, slots, channels) by one index: index
// loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod operator;
mod precond;
pub(crate) mod system;

use rayon::prelude::*;

use crate::chain::SolverReport;
use crate::edge::Edges;
use crate::gutter::push_pull;
use crate::image::Image;
use crate::measure::SurfaceMeasure;
use operator::{chunks, reduce, split_mut, Block, Coefs};
use system::Assembly;

/// How the least-squares methods solve their systems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Stop at this relative residual (see the module docs for the norm). Default `1e-6`.
    pub tolerance: f64,
    /// Give up after this many iterations per solve (the report says what was reached).
    pub max_iterations: usize,
    /// The storable range `(lo, hi)` of working values for the constrained methods; `None`
    /// means `(0, 1)`, the range of normalised formats. Unused by the unconstrained ones.
    pub bounds: Option<(f64, f64)>,
    /// The Tikhonov constant `eps` (see the module docs). Default `1e-6`.
    pub regularization: f64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: 1e-6,
            max_iterations: 2000,
            bounds: None,
            regularization: 1e-6,
        }
    }
}

/// Bytes of solver vectors (4 per channel, `f64`) above which channels are solved in groups:
/// three channels of a 8192^2 chain (22.4 million texels over its levels) still fit.
pub const VECTOR_BUDGET: usize = 9 << 28;

/// Which objective a system minimises.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// One level `li` on its own.
    Bilinear(usize),
    /// All levels together.
    Trilinear,
}

/// A symmetric positive definite system over some levels, with its regularisation.
struct System<'a> {
    asm: &'a Assembly,
    first: usize,
    coefs: Vec<Coefs>,
    /// Right-hand side weight of `b_l`.
    weight: Vec<f64>,
    used: Vec<Vec<bool>>,
    /// Tikhonov weights and the inverse diagonal, in `f32` (a weight needs no more, and the
    /// same values are used everywhere, so the system solved is exactly this one).
    tau: Vec<Vec<f32>>,
    inv_diag: Vec<Vec<f32>>,
    /// The patch preconditioner, per level.
    pre: Vec<precond::LevelPrecond>,
}

impl<'a> System<'a> {
    fn new(asm: &'a Assembly, kind: Kind, eps: f64) -> System<'a> {
        let n = asm.levels.len();
        let (first, count) = match kind {
            Kind::Bilinear(li) => (li, 1),
            Kind::Trilinear => (0, n),
        };
        let mut sys = System {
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
                Kind::Bilinear(_) => Coefs {
                    same: 1.0,
                    up: 0.0,
                    down: 0.0,
                },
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
    fn precondition<const G: usize>(&self, r: &[Vec<f64>], z: &mut [Vec<f64>]) -> [f64; G] {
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
    fn update_precondition<const G: usize>(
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

    fn texels(&self) -> Vec<usize> {
        self.used.iter().map(Vec::len).collect()
    }

    /// `y = A x` (or `y += A x`); returns `x' A x` per channel (meaningful when not
    /// accumulating).
    fn apply<const G: usize>(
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
    fn tent(&self, pos: usize, j: usize, k: usize) -> f64 {
        let s = &self.asm.levels[self.first + pos];
        let (w, ch) = (s.width(), self.asm.channels);
        let row = &s.rows[j / w];
        row.b[(j % w) * ch + k] / row.den[j % w]
    }

    /// The right-hand side `w_l b_j + tau_j t_j` (0 on unused texels).
    fn rhs(&self, pos: usize, j: usize, k: usize) -> f64 {
        if !self.used[pos][j] {
            return 0.0;
        }
        let s = &self.asm.levels[self.first + pos];
        let (w, ch) = (s.width(), self.asm.channels);
        let b = s.rows[j / w].b[(j % w) * ch + k];
        self.weight[pos] * b + f64::from(self.tau[pos][j]) * self.tent(pos, j, k)
    }
}

/// One solve's outcome: iterations and the largest relative residual over its channels.
struct Outcome {
    iterations: usize,
    residual: f64,
}

/// Warm start: `pam-tent` on used texels (clamped to `bounds`), 0 elsewhere.
fn warm_start<const G: usize>(
    sys: &System,
    c0: usize,
    bounds: Option<(f64, f64)>,
) -> Vec<Vec<f64>> {
    (0..sys.used.len())
        .map(|pos| {
            let n = sys.used[pos].len();
            let mut v = vec![0.0; n * G];
            v.par_chunks_mut(G).enumerate().for_each(|(j, t)| {
                if sys.used[pos][j] {
                    for (k, t) in t.iter_mut().enumerate() {
                        let x = sys.tent(pos, j, c0 + k);
                        *t = bounds.map_or(x, |(lo, hi)| x.clamp(lo, hi));
                    }
                }
            });
            v
        })
        .collect()
}

fn zeros<const G: usize>(sys: &System) -> Vec<Vec<f64>> {
    sys.texels().iter().map(|&n| vec![0.0; n * G]).collect()
}

/// `r = rhs - A x` (in `ax` holding `A x` on entry); returns per channel `||r||_W^2` and
/// `||rhs||_W^2` as `[r0.., b0..]`.
fn residual<const G: usize>(sys: &System, c0: usize, ax: &mut [Vec<f64>]) -> [f64; 8] {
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

fn relative(r2: f64, b2: f64) -> f64 {
    if b2 > 0.0 {
        (r2 / b2).sqrt()
    } else {
        r2.sqrt()
    }
}

/// Preconditioned conjugate gradients on the channels `c0..c0 + G`.
fn pcg<const G: usize>(
    sys: &System,
    c0: usize,
    x: &mut [Vec<f64>],
    tol: f64,
    max_it: usize,
) -> Outcome {
    let mut r = zeros::<G>(sys);
    sys.apply::<G>(x, &mut r, false);
    let s = residual::<G>(sys, c0, &mut r);
    let b2: [f64; G] = std::array::from_fn(|k| s[4 + k]);
    let mut active: [bool; G] = std::array::from_fn(|k| relative(s[k], b2[k]) > tol);
    let mut p = zeros::<G>(sys);
    let mut rz = sys.precondition::<G>(&r, &mut p);
    for k in 0..G {
        if !active[k] {
            for l in p.iter_mut() {
                l.iter_mut().skip(k).step_by(G).for_each(|v| *v = 0.0);
            }
        }
    }
    let mut q = zeros::<G>(sys);
    let mut it = 0;
    while active.iter().any(|&a| a) && it < max_it {
        let pq = sys.apply::<G>(&p, &mut q, false);
        let alpha: [f64; G] = std::array::from_fn(|k| {
            if active[k] && pq[k] > 0.0 {
                rz[k] / pq[k]
            } else {
                0.0
            }
        });
        for k in 0..G {
            if active[k] && pq[k] <= 0.0 {
                active[k] = false; // breakdown: only at an exact solution
            }
        }
        // x += alpha p, r -= alpha q, ||r||_W^2 for the stopping test, z = P^-1 r (in q).
        let (rw, rz_new) = sys.update_precondition::<G>(alpha, x, &mut r, &p, &mut q);
        it += 1;
        for k in 0..G {
            if active[k] && relative(rw[k], b2[k]) <= tol {
                active[k] = false;
            }
        }
        if !active.iter().any(|&a| a) {
            break;
        }
        let beta: [f64; G] = std::array::from_fn(|k| {
            if active[k] && rz[k] > 0.0 {
                rz_new[k] / rz[k]
            } else {
                0.0
            }
        });
        rz = rz_new;
        let mut ps = split_mut(&mut p, G);
        let zs = split_ref(&q, G);
        ps.par_iter_mut().zip(zs.par_iter()).for_each(|(p, z)| {
            for (p, z) in p.chunks_exact_mut(G).zip(z.chunks_exact(G)) {
                for k in 0..G {
                    p[k] = if active[k] {
                        z[k] + beta[k] * p[k]
                    } else {
                        0.0
                    };
                }
            }
        });
    }
    // The residual reached, from scratch.
    sys.apply::<G>(x, &mut r, false);
    let s = residual::<G>(sys, c0, &mut r);
    let residual = (0..G).map(|k| relative(s[k], s[4 + k])).fold(0.0, f64::max);
    Outcome {
        iterations: it,
        residual,
    }
}

fn split_ref(v: &[Vec<f64>], g: usize) -> Vec<&[f64]> {
    v.iter()
        .flat_map(|l| l.chunks(operator::CHUNK * g))
        .collect()
}

/// What an MPRGP iteration does in one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Done,
    /// Conjugate gradient step on the free set (`fresh`: restart from the free gradient).
    Cg {
        fresh: bool,
    },
    /// Release coefficients that the chopped gradient pulls off their bounds.
    Proportion,
}

/// The expansion step length `abar ||D^-1/2 A D^-1/2||` of MPRGP, inside its convergence range
/// `(0, 2]` and close to its end as Dostál recommends (against 1, it halves the iterations of
/// the spot asset: 43 -> 24 at level 1 of `pam-bilinear-constrained`, 80 -> 49 for
/// `pam-trilinear-constrained`).
const EXPANSION: f64 = 1.95;

/// MPRGP (Dostál) for `min 1/2 c'Ac - rhs'c`, `lo <= c <= hi`, on the channels `c0..c0 + G`.
///
/// The metric of the proportioning test, the expansion step and the stopping test is the
/// Jacobi one (`D = diag A`): in the scaled variables `y = D^(1/2) c` every quantity is the
/// textbook one, and written back in `c` the directions are `D^-1` times gradients. The
/// conjugate gradient steps on the free set `F` are preconditioned in the face by
/// `R_F P^-1 R_F` (`P` the patch preconditioner, SPD on the face): they run only while the
/// free set stays the same (a bound hit is an expansion step, which restarts them), so
/// `beta` takes the Fletcher-Reeves form of preconditioned CG.
fn mprgp<const G: usize>(
    sys: &System,
    c0: usize,
    x: &mut [Vec<f64>],
    (lo, hi): (f64, f64),
    tol: f64,
    max_it: usize,
) -> Outcome {
    const GAMMA: f64 = 1.0;
    let tex = sys.texels();
    let ch = chunks(&tex);
    let snap = 1e-13 * (hi - lo);
    let clampx = |v: f64| {
        if v <= lo + snap {
            lo
        } else if v >= hi - snap {
            hi
        } else {
            v
        }
    };
    // abar = 1 / ||D^-1/2 A D^-1/2|| by Gershgorin (the entries are non-negative).
    let abar = {
        let s: Vec<Vec<f64>> = sys
            .inv_diag
            .iter()
            .map(|l| l.iter().map(|&v| f64::from(v).sqrt()).collect())
            .collect();
        let mut as_ = zeros::<1>(sys);
        sys.apply::<1>(&s, &mut as_, false);
        let mut m: f64 = 0.0;
        for (s, a) in s.iter().zip(&as_) {
            for (s, a) in s.iter().zip(a) {
                m = m.max(s * a);
            }
        }
        EXPANSION / (1.01 * m.max(1e-300))
    };
    // g = A x - rhs.
    let mut g = zeros::<G>(sys);
    sys.apply::<G>(x, &mut g, false);
    let s = residual::<G>(sys, c0, &mut g);
    let b2: [f64; G] = std::array::from_fn(|k| s[4 + k]);
    for l in g.iter_mut() {
        l.par_iter_mut().for_each(|v| *v = -*v);
    }
    let mut p = zeros::<G>(sys);
    let mut q = zeros::<G>(sys);
    let mut t = zeros::<G>(sys);
    let mut step = [Step::Cg { fresh: true }; G];
    let mut rz = [0.0; G];
    let mut it = 0;
    // Free gradient phi, chopped gradient beta of one coefficient.
    let split = |x: f64, g: f64| -> (f64, f64) {
        if x > lo && x < hi {
            (g, 0.0)
        } else if x <= lo {
            (0.0, g.min(0.0))
        } else {
            (0.0, g.max(0.0))
        }
    };
    // t = R_F P^-1 R_F phi on the lanes in `lanes` (0 elsewhere); returns phi' t per lane.
    let face = |x: &[Vec<f64>],
                g: &[Vec<f64>],
                q: &mut [Vec<f64>],
                t: &mut [Vec<f64>],
                lanes: [bool; G]| {
        for pos in 0..q.len() {
            q[pos]
                .par_chunks_mut(G)
                .zip(x[pos].par_chunks(G).zip(g[pos].par_chunks(G)))
                .with_min_len(operator::CHUNK)
                .for_each(|(q, (x, g))| {
                    for k in 0..G {
                        q[k] = if lanes[k] { split(x[k], g[k]).0 } else { 0.0 };
                    }
                });
        }
        sys.precondition::<G>(q, t);
        let mut d = [0.0; G];
        for pos in 0..t.len() {
            let part = t[pos]
                .par_chunks_mut(G)
                .zip(x[pos].par_chunks(G).zip(g[pos].par_chunks(G)))
                .with_min_len(operator::CHUNK)
                .fold(
                    || [0.0; G],
                    |mut acc, (t, (x, g))| {
                        for k in 0..G {
                            let (phi, _) = split(x[k], g[k]);
                            if !(x[k] > lo && x[k] < hi) {
                                t[k] = 0.0;
                            }
                            acc[k] += phi * t[k];
                        }
                        acc
                    },
                )
                .collect::<Vec<_>>();
            for a in part {
                for k in 0..G {
                    d[k] += a[k];
                }
            }
        }
        d
    };
    loop {
        // Norms: ||beta||^2, phi~'phi, ||g^P||^2, all in the W norm.
        let norms = {
            let (xs, gs) = (split_ref(x, G), split_ref(&g, G));
            let parts: Vec<[f64; 12]> = xs
                .par_iter()
                .zip(gs.par_iter())
                .zip(ch.par_iter())
                .map(|((x, g), &(pos, a, b))| {
                    let inv = &sys.inv_diag[pos];
                    let mut s = [0.0; 12];
                    for j in a..b {
                        if inv[j] == 0.0 {
                            continue;
                        }
                        let w = f64::from(inv[j]);
                        let d = 1.0 / w;
                        for k in 0..G {
                            let i = (j - a) * G + k;
                            let (phi, beta) = split(x[i], g[i]);
                            let red = if phi > 0.0 {
                                (d * (x[i] - lo) / abar).min(phi)
                            } else {
                                (d * (x[i] - hi) / abar).max(phi)
                            };
                            s[k] += beta * beta * w;
                            s[4 + k] += red * phi * w;
                            s[8 + k] += (phi + beta) * (phi + beta) * w;
                        }
                    }
                    s
                })
                .collect();
            let mut t = [0.0; 12];
            for p in parts {
                for (t, v) in t.iter_mut().zip(p) {
                    *t += v;
                }
            }
            t
        };
        for k in 0..G {
            if relative(norms[8 + k], b2[k]) <= tol || it >= max_it {
                step[k] = Step::Done;
            } else if norms[k] > GAMMA * GAMMA * norms[4 + k] {
                step[k] = Step::Proportion;
            } else if step[k] == Step::Proportion || step[k] == Step::Done {
                step[k] = Step::Cg { fresh: true };
            }
        }
        if step.iter().all(|s| *s == Step::Done) {
            break;
        }
        // Directions that restart: R_F P^-1 R_F phi, D^-1 beta, or 0.
        let fresh: [bool; G] = std::array::from_fn(|k| step[k] == Step::Cg { fresh: true });
        if fresh.iter().any(|&f| f) {
            let d = face(x, &g, &mut q, &mut t, fresh);
            for k in 0..G {
                if fresh[k] {
                    rz[k] = d[k];
                }
            }
        }
        let restart: [bool; G] = std::array::from_fn(|k| {
            matches!(
                step[k],
                Step::Done | Step::Proportion | Step::Cg { fresh: true }
            )
        });
        {
            let (xs, gs, ts) = (split_ref(x, G), split_ref(&g, G), split_ref(&t, G));
            let mut ps = split_mut(&mut p, G);
            ps.par_iter_mut()
                .zip(xs.par_iter().zip(gs.par_iter().zip(ts.par_iter())))
                .zip(ch.par_iter())
                .for_each(|((p, (x, (g, t))), &(pos, a, b))| {
                    let inv = &sys.inv_diag[pos];
                    for j in a..b {
                        for k in 0..G {
                            if !restart[k] {
                                continue;
                            }
                            let i = (j - a) * G + k;
                            p[i] = match step[k] {
                                Step::Done => 0.0,
                                Step::Proportion => split(x[i], g[i]).1 * f64::from(inv[j]),
                                Step::Cg { .. } => t[i],
                            };
                        }
                    }
                });
        }
        it += 1;
        sys.apply::<G>(&p, &mut q, false);
        // p'Ap, g'p and the largest feasible step along -p.
        let r = {
            let (xs, ps, qs, gs) = (
                split_ref(x, G),
                split_ref(&p, G),
                split_ref(&q, G),
                split_ref(&g, G),
            );
            let parts: Vec<[f64; 12]> = (0..ch.len())
                .into_par_iter()
                .map(|c| {
                    let (x, p, q, g) = (xs[c], ps[c], qs[c], gs[c]);
                    let mut s = [0.0; 12];
                    for k in 0..G {
                        s[8 + k] = f64::INFINITY;
                    }
                    for t in 0..p.len() / G {
                        for k in 0..G {
                            let i = t * G + k;
                            s[k] += p[i] * q[i];
                            s[4 + k] += g[i] * p[i];
                            let f = if p[i] > 0.0 {
                                (x[i] - lo) / p[i]
                            } else if p[i] < 0.0 {
                                (x[i] - hi) / p[i]
                            } else {
                                f64::INFINITY
                            };
                            s[8 + k] = s[8 + k].min(f);
                        }
                    }
                    s
                })
                .collect();
            let mut t = [0.0; 12];
            for k in 0..G {
                t[8 + k] = f64::INFINITY;
            }
            for p in parts {
                for k in 0..G {
                    t[k] += p[k];
                    t[4 + k] += p[4 + k];
                    t[8 + k] = t[8 + k].min(p[8 + k]);
                }
            }
            t
        };
        // Per channel: the step length and whether it expands the active set.
        let mut alpha = [0.0; G];
        let mut expand = [false; G];
        for k in 0..G {
            let (pq, gp, af) = (r[k], r[4 + k], r[8 + k].max(0.0));
            if step[k] == Step::Done || pq <= 0.0 {
                step[k] = Step::Done;
                continue;
            }
            let acg = gp / pq;
            match step[k] {
                Step::Cg { .. } if acg <= af => alpha[k] = acg,
                Step::Cg { .. } => {
                    alpha[k] = af;
                    expand[k] = true;
                }
                _ => alpha[k] = acg.min(af),
            }
        }
        // x -= alpha p, g -= alpha q; the expanding channels' projected gradient step goes
        // to q for a second product.
        {
            let mut xs = split_mut(x, G);
            let mut gs = split_mut(&mut g, G);
            let mut qs = split_mut(&mut q, G);
            let ps = split_ref(&p, G);
            xs.par_iter_mut()
                .zip(gs.par_iter_mut())
                .zip(qs.par_iter_mut().zip(ps.par_iter()))
                .zip(ch.par_iter())
                .for_each(|(((x, g), (q, p)), &(pos, a, b))| {
                    let inv = &sys.inv_diag[pos];
                    for j in a..b {
                        for k in 0..G {
                            let i = (j - a) * G + k;
                            if inv[j] == 0.0 || step[k] == Step::Done {
                                q[i] = 0.0;
                                continue;
                            }
                            x[i] = clampx(x[i] - alpha[k] * p[i]);
                            g[i] -= alpha[k] * q[i];
                            if expand[k] {
                                let (phi, _) = split(x[i], g[i]);
                                let w = f64::from(inv[j]);
                                let next = clampx((x[i] - abar * phi * w).clamp(lo, hi));
                                q[i] = next - x[i];
                                x[i] = next;
                            } else {
                                q[i] = 0.0;
                            }
                        }
                    }
                });
        }
        if expand.iter().any(|&e| e) {
            // g += A (x_new - x_half).
            sys.apply::<G>(&q, &mut g, true);
        }
        // New CG directions p = R_F P^-1 R_F phi + beta p (Fletcher-Reeves).
        let cont: [bool; G] =
            std::array::from_fn(|k| matches!(step[k], Step::Cg { .. }) && !expand[k]);
        if cont.iter().any(|&c| c) {
            let d = face(x, &g, &mut q, &mut t, cont);
            let beta: [f64; G] = std::array::from_fn(|k| {
                if cont[k] && rz[k] > 0.0 {
                    d[k] / rz[k]
                } else {
                    0.0
                }
            });
            for k in 0..G {
                if cont[k] {
                    rz[k] = d[k];
                }
            }
            let ts = split_ref(&t, G);
            let mut ps = split_mut(&mut p, G);
            ps.par_iter_mut().zip(ts.par_iter()).for_each(|(p, t)| {
                for (p, t) in p.chunks_exact_mut(G).zip(t.chunks_exact(G)) {
                    for k in 0..G {
                        if cont[k] {
                            p[k] = t[k] + beta[k] * p[k];
                        }
                    }
                }
            });
        }
        for k in 0..G {
            step[k] = match step[k] {
                Step::Done => Step::Done,
                Step::Cg { .. } if cont[k] => Step::Cg { fresh: false },
                _ => Step::Cg { fresh: true },
            };
        }
    }
    // The KKT residual reached, from scratch.
    sys.apply::<G>(x, &mut g, false);
    residual::<G>(sys, c0, &mut g);
    let kkt = kkt_residual::<G>(sys, x, &g, (lo, hi));
    let residual = (0..G).map(|k| relative(kkt[k], b2[k])).fold(0.0, f64::max);
    Outcome {
        iterations: it,
        residual,
    }
}

/// `||g^P||_W^2` per channel for the residual `r = rhs - A x` (so `g = -r`).
fn kkt_residual<const G: usize>(
    sys: &System,
    x: &[Vec<f64>],
    r: &[Vec<f64>],
    (lo, hi): (f64, f64),
) -> [f64; G] {
    let tex = sys.texels();
    let ch = chunks(&tex);
    reduce::<G>(&ch, |pos, a, b| {
        let inv = &sys.inv_diag[pos];
        let mut s = [0.0; G];
        for j in a..b {
            for k in 0..G {
                let i = j * G + k;
                let (x, g) = (x[pos][i], -r[pos][i]);
                let gp = if x > lo && x < hi {
                    g
                } else if x <= lo {
                    g.min(0.0)
                } else {
                    g.max(0.0)
                };
                s[k] += gp * gp * f64::from(inv[j]);
            }
        }
        s
    })
}

/// Channels solved together: as many as fit [`VECTOR_BUDGET`], at most 4 (`vectors` per
/// channel: 4 for conjugate gradients, 5 for MPRGP).
fn group_size(channels: usize, texels: usize, vectors: usize) -> usize {
    let per_channel = vectors * 8 * texels.max(1);
    (VECTOR_BUDGET / per_channel)
        .clamp(1, 4)
        .min(channels.max(1))
}

/// Solves `sys` for every channel, writing the used texels of `out` (images of its levels).
fn solve_all(
    sys: &System,
    opts: &SolveOptions,
    bounds: Option<(f64, f64)>,
    out: &mut [Image],
) -> Vec<Outcome> {
    let ch = sys.asm.channels;
    let vectors = if bounds.is_some() { 5 } else { 4 };
    let g = group_size(ch, sys.texels().iter().sum(), vectors);
    let mut outcomes = Vec::new();
    let mut c0 = 0;
    while c0 < ch {
        let gs = g.min(ch - c0);
        let o = match gs {
            1 => solve_group::<1>(sys, c0, opts, bounds, out),
            2 => solve_group::<2>(sys, c0, opts, bounds, out),
            3 => solve_group::<3>(sys, c0, opts, bounds, out),
            _ => solve_group::<4>(sys, c0, opts, bounds, out),
        };
        outcomes.push(o);
        c0 += gs;
    }
    outcomes
}

fn solve_group<const G: usize>(
    sys: &System,
    c0: usize,
    opts: &SolveOptions,
    bounds: Option<(f64, f64)>,
    out: &mut [Image],
) -> Outcome {
    let mut x = warm_start::<G>(sys, c0, bounds);
    let o = match bounds {
        None => pcg::<G>(sys, c0, &mut x, opts.tolerance, opts.max_iterations),
        Some(b) => mprgp::<G>(sys, c0, &mut x, b, opts.tolerance, opts.max_iterations),
    };
    for (pos, (img, x)) in out.iter_mut().zip(&x).enumerate() {
        let ch = img.channels;
        let used = &sys.used[pos];
        img.data.par_chunks_mut(ch).enumerate().for_each(|(j, t)| {
            if used[j] {
                for k in 0..G {
                    t[c0 + k] = x[j * G + k] as f32;
                }
            }
        });
    }
    o
}

/// Which least-squares method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LsMethod {
    pub trilinear: bool,
    pub constrained: bool,
}

/// Levels `1..L` of a least-squares method, and what the solver reached.
pub(crate) fn levels(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
    method: LsMethod,
    opts: &SolveOptions,
) -> (Vec<Image>, SolverReport) {
    let asm = system::assemble_with(measure, level0, method.trilinear);
    solve_assembly(&asm, level0.channels, edges, method, opts)
}

fn solve_assembly(
    asm: &Assembly,
    channels: usize,
    edges: Edges,
    method: LsMethod,
    opts: &SolveOptions,
) -> (Vec<Image>, SolverReport) {
    let mut out: Vec<Image> = asm
        .levels
        .iter()
        .map(|s| Image::new(s.width(), s.height(), channels))
        .collect();
    let bounds = method
        .constrained
        .then(|| opts.bounds.unwrap_or((0.0, 1.0)));
    let eps = opts.regularization;
    let mut report = SolverReport {
        iterations: Vec::new(),
        relative_residual: 0.0,
    };
    let mut used: Vec<Vec<bool>> = Vec::new();
    if method.trilinear {
        if !asm.levels.is_empty() {
            let sys = System::new(asm, Kind::Trilinear, eps);
            for o in solve_all(&sys, opts, bounds, &mut out) {
                report.iterations.push(o.iterations);
                report.relative_residual = report.relative_residual.max(o.residual);
            }
            used = sys.used;
        }
    } else {
        // The levels' systems are independent: solved concurrently, the small levels fill the
        // gaps the large one's parallel loops leave (each solve is deterministic on its own).
        let solved: Vec<(Vec<Outcome>, Vec<bool>)> = out
            .par_iter_mut()
            .enumerate()
            .map(|(li, img)| {
                let mut sys = System::new(asm, Kind::Bilinear(li), eps);
                let outcomes = solve_all(&sys, opts, bounds, std::slice::from_mut(img));
                (outcomes, sys.used.pop().unwrap_or_default())
            })
            .collect();
        for (outcomes, u) in solved {
            report
                .iterations
                .push(outcomes.iter().map(|o| o.iterations).max().unwrap_or(0));
            for o in &outcomes {
                report.relative_residual = report.relative_residual.max(o.residual);
            }
            used.push(u);
        }
    }
    for (img, used) in out.iter_mut().zip(&used) {
        push_pull(img, used, edges);
    }
    (out, report)
}

/// The quadratic forms `Q_l = c_l' M_ll c_l`, `X_l = c_l' M_l,l+1 c_(l+1)` and `B_l = b_l' c_l`
/// of the levels `1..L` given, summed over channels (see [`super::objective`]).
pub(crate) fn objective_terms(asm: &Assembly, levels: &[Image]) -> super::objective::Terms {
    assert_eq!(levels.len(), asm.levels.len(), "wrong number of levels");
    for (img, s) in levels.iter().zip(&asm.levels) {
        assert_eq!(
            (img.width, img.height),
            (s.width(), s.height()),
            "level size"
        );
    }
    match asm.channels {
        1 => terms::<1>(asm, levels),
        2 => terms::<2>(asm, levels),
        3 => terms::<3>(asm, levels),
        4 => terms::<4>(asm, levels),
        n => panic!("{n} channels: at most 4 are supported"),
    }
}

fn terms<const G: usize>(asm: &Assembly, levels: &[Image]) -> super::objective::Terms {
    let c: Vec<Vec<f64>> = levels
        .iter()
        .map(|img| img.data.iter().map(|&v| v as f64).collect())
        .collect();
    let block = Block {
        levels: &asm.levels,
        first: 0,
    };
    let n = asm.levels.len();
    let dot = |a: &[f64], b: &[f64]| -> f64 {
        let parts: Vec<f64> = a
            .par_chunks(operator::CHUNK * G)
            .zip(b.par_chunks(operator::CHUNK * G))
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum())
            .collect();
        parts.iter().sum()
    };
    let mut t = super::objective::Terms {
        q: vec![0.0; n],
        x: vec![0.0; n],
        b: vec![0.0; n],
    };
    for li in 0..n {
        let mut y = vec![0.0; c[li].len()];
        let same = Coefs {
            same: 1.0,
            up: 0.0,
            down: 0.0,
        };
        block.apply_level::<G>(li, same, &c, None, None, &mut y, false);
        t.q[li] = dot(&c[li], &y);
        if li + 1 < n {
            let up = Coefs {
                same: 0.0,
                up: 1.0,
                down: 0.0,
            };
            block.apply_level::<G>(li, up, &c, None, None, &mut y, false);
            t.x[li] = dot(&c[li], &y);
        }
        let b: Vec<f64> = asm.levels[li]
            .rows
            .iter()
            .flat_map(|r| r.b.iter().copied())
            .collect();
        t.b[li] = dot(&b, &c[li]);
    }
    for v in t.q.iter_mut().chain(t.x.iter_mut()).chain(t.b.iter_mut()) {
        *v *= asm.scale;
    }
    t
}

#[cfg(test)]
mod tests;
