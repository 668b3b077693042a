//! The least-squares methods (docs/design.md sections 3 and 5): `pam-bilinear`, `pam-trilinear` and
//! their range-constrained forms, and `pam-render` (docs/design.md section 9, [`render`]): the
//! constrained per-level fit with a footprint-filtered target instead of level 0.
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
//!
//! The parts, one job each:
//!
//! | file | job |
//! | --- | --- |
//! | [`system`] | exact assembly of `M_ll`, `M_l,l+1` and `b_l` (docs/design.md section 4) |
//! | [`operator`] | products of the assembled matrices with multi-level vectors |
//! | [`precond`] | the additive Schwarz preconditioner over 2 x 2 texel patches |
//! | [`problem`] | one solve's SPD system: levels, regularisation, Jacobi weights, warm start |
//! | [`pcg`] | preconditioned conjugate gradients (the unconstrained methods) |
//! | [`mprgp`] | MPRGP (the constrained methods) |
//! | [`footprint`] | `pam-render`'s footprint target `T_l` (summed-area boxes over the surface) |
//! | [`render`] | `pam-render`: the targets' right-hand sides, then the constrained solves |
//! | this file | the methods: which problems, which solver, channel groups, gutter filling |
//!
//! The objectives these methods minimise are evaluated in [`super::objective`].

// The numerical kernels index several arrays (taps, slots, channels) by one index: index
// loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod footprint;
mod mprgp;
pub(crate) mod operator;
mod pcg;
mod precond;
mod problem;
pub mod profile;
mod render;
pub(crate) mod system;

pub(crate) use render::{build_render, render_bytes};

use rayon::prelude::*;

use super::table::{moment_grid_bytes, Source, F32};
use crate::cancel::Cancel;
use crate::chain::{MipChain, SolverReport};
use crate::edge::Edges;
use crate::error::Result;
use crate::fill::push_pull;
use crate::image::Image;
use crate::measure::SurfaceMeasure;
use problem::{warm_start, Bounds, Kind, LevelBounds, Outcome, Problem};
use system::Assembly;

/// The sampler `pam-render` fits a chain for (`--fit-for`; `docs/pam-render.md`).
///
/// * `Trilinear`: trilinear filtering (no anisotropy; three.js's default), whose level of
///   detail follows the footprint's major axis: the targets are the footprint means at that
///   level of detail, weighted by the pixels that sample each level.
/// * `Anisotropic`: 16x anisotropic filtering (what engines commonly force), whose probes
///   take their level of detail from the minor axis (or a sixteenth of the major one): the
///   targets are the means over each probe's own square, weighted likewise.
/// * `Both`: half the views with each sampler: each texel's target is the mix of the two,
///   weighted by the pixels each sampler shows it in.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum FitFor {
    Trilinear,
    Anisotropic,
    #[default]
    Both,
}

impl FitFor {
    pub const NAMES: [&'static str; 3] = ["trilinear", "anisotropic", "both"];

    pub fn name(self) -> &'static str {
        match self {
            FitFor::Trilinear => "trilinear",
            FitFor::Anisotropic => "anisotropic",
            FitFor::Both => "both",
        }
    }
}

impl std::fmt::Display for FitFor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FitFor {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "trilinear" => Ok(FitFor::Trilinear),
            "anisotropic" => Ok(FitFor::Anisotropic),
            "both" => Ok(FitFor::Both),
            _ => Err(format!(
                "unknown sampler '{s}' (expected one of: {})",
                FitFor::NAMES.join(", ")
            )),
        }
    }
}

/// How the least-squares methods solve their systems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Stop at this relative residual (see the module docs for the norm). Default
    /// [`SolveOptions::DEFAULT_TOLERANCE`].
    pub tolerance: f64,
    /// Give up after this many iterations per solve (the report says what was reached).
    pub max_iterations: usize,
    /// The storable range `(lo, hi)` of working values for the constrained methods; `None`
    /// means `(0, 1)`, the range of normalised formats. Unused by the unconstrained ones.
    pub bounds: Option<(f64, f64)>,
    /// The Tikhonov constant `eps` (see the module docs). Default `1e-6`.
    pub regularization: f64,
    /// Checked at every iteration and between solves: a cancelled build stops with
    /// [`crate::Error::Cancelled`]. Default: never cancelled.
    pub cancel: Cancel,
    /// The sampler `pam-render` fits its chain for (the other methods ignore it).
    pub fit_for: FitFor,
}

impl SolveOptions {
    /// The relative residual at which the least-squares methods stop unless told
    /// (`--tolerance`; docs/design.md section 5).
    pub const DEFAULT_TOLERANCE: f64 = 1e-6;

    /// Refuses a tolerance outside `(0, 1)` ([`crate::Error::Usage`]): the one check of
    /// `--tolerance` and of every binding's `tolerance`.
    pub fn check_tolerance(tolerance: f64) -> crate::Result<()> {
        if tolerance > 0.0 && tolerance < 1.0 {
            Ok(())
        } else {
            Err(crate::Error::Usage(format!(
                "tolerance {tolerance} is not between 0 and 1 (such as {:e})",
                Self::DEFAULT_TOLERANCE
            )))
        }
    }

    /// Refuses settings out of range ([`crate::Error::Usage`] naming the option).
    pub fn check(&self) -> crate::Result<()> {
        Self::check_tolerance(self.tolerance)
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: Self::DEFAULT_TOLERANCE,
            max_iterations: 2000,
            bounds: None,
            regularization: 1e-6,
            cancel: Cancel::NEVER,
            fit_for: FitFor::default(),
        }
    }
}

/// Bytes of solver vectors (4 per channel, `f64`) above which channels are solved in groups:
/// three channels of a 8192^2 chain (22.4 million texels over its levels) still fit.
pub const VECTOR_BUDGET: usize = 9 << 28;

/// Channels solved together: as many as fit [`VECTOR_BUDGET`], at most 4 (`vectors` per
/// channel: 4 for conjugate gradients, 5 for MPRGP).
fn group_size(channels: usize, texels: usize, vectors: usize) -> usize {
    let per_channel = vectors * 8 * texels.max(1);
    (VECTOR_BUDGET / per_channel)
        .clamp(1, 4)
        .min(channels.max(1))
}

/// Solves `sys` for every channel, writing the used texels of `out` (images of its levels);
/// `local` (the constrained methods only): per-texel bounds of the problem's levels, within
/// `bounds`.
fn solve_all(
    sys: &Problem,
    opts: &SolveOptions,
    bounds: Option<(f64, f64)>,
    local: Option<&[LevelBounds]>,
    out: &mut [Image],
) -> Vec<Outcome> {
    let ch = sys.asm.channels;
    let vectors = if bounds.is_some() { 5 } else { 4 };
    let g = group_size(ch, sys.texels().iter().sum(), vectors);
    let mut outcomes = Vec::new();
    let mut c0 = 0;
    while c0 < ch && !opts.cancel.is_cancelled() {
        let gs = g.min(ch - c0);
        let bounds = bounds.map(|(lo, hi)| Bounds {
            lo,
            hi,
            local,
            channels: ch,
            c0,
        });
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
    sys: &Problem,
    c0: usize,
    opts: &SolveOptions,
    bounds: Option<Bounds<'_>>,
    out: &mut [Image],
) -> Outcome {
    let mut x = warm_start::<G>(sys, c0, bounds);
    let o = match bounds {
        None => pcg::pcg::<G>(sys, c0, &mut x, opts),
        Some(b) => mprgp::mprgp::<G>(sys, c0, &mut x, b, opts),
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

/// `pam-bilinear`.
pub(crate) fn build_bilinear(src: &Source<'_>) -> Result<MipChain> {
    build(src, false, false)
}

/// `pam-bilinear-constrained`.
pub(crate) fn build_bilinear_constrained(src: &Source<'_>) -> Result<MipChain> {
    build(src, false, true)
}

/// `pam-trilinear`.
pub(crate) fn build_trilinear(src: &Source<'_>) -> Result<MipChain> {
    build(src, true, false)
}

/// `pam-trilinear-constrained`.
pub(crate) fn build_trilinear_constrained(src: &Source<'_>) -> Result<MipChain> {
    build(src, true, true)
}

fn build(src: &Source<'_>, trilinear: bool, constrained: bool) -> Result<MipChain> {
    let measure = src.measure()?;
    let method = LsMethod {
        trilinear,
        constrained,
    };
    // The solver's peak is the chain's: hold no copy of level 0 meanwhile.
    let solved = levels(src.level0, measure, src.edges, method, src.options);
    // A cancelled solve stopped early: its levels are not a result.
    src.options.cancel.check()?;
    Ok(solved.chain(src.level0))
}

/// Working set of the least-squares methods beside the assembly's dense moments (calibrated
/// by `tests/limits.rs`).
pub(crate) fn working_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    moment_grid_bytes(w, h, channels) + 24 * n + 2 * n * c * F32
}

/// Levels `1..L` of a least-squares method, what the solver reached, and the texels its gutter
/// filling set.
pub(crate) struct Solved {
    pub levels: Vec<Image>,
    pub report: SolverReport,
    /// Per level `1..L` (`filled[l - 1]`), see [`MipChain::filled`].
    pub filled: Vec<Vec<bool>>,
}

impl Solved {
    /// The chain: `level0` and the solved levels.
    pub fn chain(self, level0: &Image) -> MipChain {
        let mut levels = vec![level0.clone()];
        levels.extend(self.levels);
        let mut filled = vec![Vec::new()];
        filled.extend(self.filled);
        MipChain {
            levels,
            solver: Some(self.report),
            filled,
        }
    }
}

/// Levels `1..L` of a least-squares method.
fn levels(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
    method: LsMethod,
    opts: &SolveOptions,
) -> Solved {
    let asm = system::assemble_with(measure, level0, method.trilinear);
    solve_assembly(&asm, level0.channels, edges, method, opts, None)
}

/// Solves `asm` for `method`; `local` (constrained methods): per-texel bounds of every level.
fn solve_assembly(
    asm: &Assembly,
    channels: usize,
    edges: Edges,
    method: LsMethod,
    opts: &SolveOptions,
    local: Option<&[LevelBounds]>,
) -> Solved {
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
            let sys = Problem::new(asm, Kind::Trilinear, eps);
            for o in solve_all(&sys, opts, bounds, local, &mut out) {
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
                let mut sys = Problem::new(asm, Kind::Bilinear(li), eps);
                let local = local.map(|l| &l[li..li + 1]);
                let outcomes = solve_all(&sys, opts, bounds, local, std::slice::from_mut(img));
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
    let mut filled = Vec::with_capacity(out.len());
    for (img, used) in out.iter_mut().zip(&used) {
        push_pull(img, used, edges);
        filled.push(crate::fill::filled_mask(used));
    }
    Solved {
        levels: out,
        report,
        filled,
    }
}

#[cfg(test)]
mod tests;
