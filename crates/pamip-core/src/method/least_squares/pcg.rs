//! Preconditioned conjugate gradients for the unconstrained methods (docs/design.md section 5):
//! `pam-bilinear` and `pam-trilinear`.
//!
//! All channels of a group iterate together (the matrix is shared; each channel has its own
//! step lengths and stops on its own), preconditioned by the patch preconditioner
//! ([`super::precond`]), warm-started from `pam-tent`, until the relative residual in the `W`
//! norm is at most the tolerance. The update of `x` and `r` is fused with the preconditioner
//! ([`Problem::update_precondition`]). The reported residual is recomputed from scratch.

use rayon::prelude::*;

use super::operator::{split_mut, split_ref};
use super::problem::{ratio, relative, residual, zeros, Outcome, Problem};
use super::SolveOptions;

/// Preconditioned conjugate gradients on the channels `c0..c0 + G`.
pub(super) fn pcg<const G: usize>(
    sys: &Problem,
    c0: usize,
    x: &mut [Vec<f64>],
    opts: &SolveOptions,
) -> Outcome {
    let (tol, max_it, cancel) = (opts.tolerance, opts.max_iterations, opts.cancel);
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
    while active.iter().any(|&a| a) && it < max_it && !cancel.is_cancelled() {
        let pq = sys.apply::<G>(&p, &mut q, false);
        let alpha = ratio(active, rz, pq);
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
        let beta = ratio(active, rz_new, rz);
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
