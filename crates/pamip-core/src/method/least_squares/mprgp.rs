//! MPRGP for the range-constrained methods (docs/design.md section 5): `pam-bilinear-constrained`
//! and `pam-trilinear-constrained` minimise the objectives of section 3 with every coefficient
//! in the storable range `[lo, hi]`.
//!
//! MPRGP (Dostál, *Optimal Quadratic Programming Algorithms*, 2009) alternates conjugate
//! gradient steps on the free set, expansion steps (a fixed-step projected gradient when a step
//! would cross a bound) and proportioning steps (which release bound coefficients that the
//! gradient pulls inward). Applied to the Jacobi-scaled problem it converges R-linearly for
//! any strictly convex QP; it stops when the projected gradient (the KKT residual) is at most
//! the tolerance in the `W` norm, which is how section 5 asks the constrained variants to be
//! checked.

use rayon::prelude::*;

use super::operator::{self, chunks, reduce, split_mut, split_ref};
use super::problem::{ratio, relative, residual, zeros, Bounds, Outcome, Problem};
use super::SolveOptions;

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
pub(super) fn mprgp<const G: usize>(
    sys: &Problem,
    c0: usize,
    x: &mut [Vec<f64>],
    bounds: Bounds<'_>,
    opts: &SolveOptions,
) -> Outcome {
    let (tol, max_it, cancel) = (opts.tolerance, opts.max_iterations, opts.cancel);
    const GAMMA: f64 = 1.0;
    let tex = sys.texels();
    let ch = chunks(&tex);
    let snap = 1e-13 * bounds.span();
    let clampx = |v: f64, (lo, hi): (f64, f64)| {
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
    let split = |x: f64, g: f64, (lo, hi): (f64, f64)| -> (f64, f64) {
        if x > lo && x < hi {
            (g, 0.0)
        } else if lo >= hi {
            // A coefficient fixed by its bounds: no gradient moves it.
            (0.0, 0.0)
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
                .enumerate()
                .with_min_len(operator::CHUNK)
                .for_each(|(j, (q, (x, g)))| {
                    for k in 0..G {
                        q[k] = if lanes[k] {
                            split(x[k], g[k], bounds.at(pos, j, k)).0
                        } else {
                            0.0
                        };
                    }
                });
        }
        sys.precondition::<G>(q, t);
        let mut d = [0.0; G];
        for pos in 0..t.len() {
            let part = t[pos]
                .par_chunks_mut(G)
                .zip(x[pos].par_chunks(G).zip(g[pos].par_chunks(G)))
                .enumerate()
                .with_min_len(operator::CHUNK)
                .fold(
                    || [0.0; G],
                    |mut acc, (j, (t, (x, g)))| {
                        for k in 0..G {
                            let (lo, hi) = bounds.at(pos, j, k);
                            let (phi, _) = split(x[k], g[k], (lo, hi));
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
                            let (lo, hi) = bounds.at(pos, j, k);
                            let (phi, beta) = split(x[i], g[i], (lo, hi));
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
        if step.iter().all(|s| *s == Step::Done) || cancel.is_cancelled() {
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
                                Step::Proportion => {
                                    split(x[i], g[i], bounds.at(pos, j, k)).1 * f64::from(inv[j])
                                }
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
                    let (pos, a, _) = ch[c];
                    let mut s = [0.0; 12];
                    for k in 0..G {
                        s[8 + k] = f64::INFINITY;
                    }
                    for t in 0..p.len() / G {
                        for k in 0..G {
                            let i = t * G + k;
                            let (lo, hi) = bounds.at(pos, a + t, k);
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
                            let (lo, hi) = bounds.at(pos, j, k);
                            x[i] = clampx(x[i] - alpha[k] * p[i], (lo, hi));
                            g[i] -= alpha[k] * q[i];
                            if expand[k] {
                                let (phi, _) = split(x[i], g[i], (lo, hi));
                                let w = f64::from(inv[j]);
                                let next = clampx((x[i] - abar * phi * w).clamp(lo, hi), (lo, hi));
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
            let beta = ratio(cont, d, rz);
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
    let kkt = kkt_residual::<G>(sys, x, &g, bounds);
    let residual = (0..G).map(|k| relative(kkt[k], b2[k])).fold(0.0, f64::max);
    Outcome {
        iterations: it,
        residual,
    }
}

/// `||g^P||_W^2` per channel for the residual `r = rhs - A x` (so `g = -r`).
fn kkt_residual<const G: usize>(
    sys: &Problem,
    x: &[Vec<f64>],
    r: &[Vec<f64>],
    bounds: Bounds<'_>,
) -> [f64; G] {
    let tex = sys.texels();
    let ch = chunks(&tex);
    reduce::<G>(&ch, |pos, a, b| {
        let inv = &sys.inv_diag[pos];
        let mut s = [0.0; G];
        for j in a..b {
            for k in 0..G {
                let i = j * G + k;
                let (lo, hi) = bounds.at(pos, j, k);
                let (x, g) = (x[pos][i], -r[pos][i]);
                let gp = if x > lo && x < hi {
                    g
                } else if lo >= hi {
                    0.0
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
