//! The least-squares methods phase by phase, for profiling (`pamip bench --phases`): the
//! stream of the base grid's cells, the assembly of the normal equations (docs/design.md
//! section 4), the system of one solve, and each solver on a finished assembly (section 5).

use std::time::Instant;

use super::problem::{Kind, Problem};
use super::system::{assemble, assemble_with};
use super::{solve_assembly, LsMethod, SolveOptions};
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::measure::{CellGrid, SurfaceMeasure};

/// One phase of the least-squares methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Every cell of the base grid streamed through the pyramid, nothing computed on it.
    Stream,
    /// The normal equations of every level (matrices, couplings and right-hand sides).
    Assemble,
    /// The trilinear system of one solve from a finished assembly (masks, diagonals).
    System,
    /// `pam-bilinear`'s solves on a finished assembly.
    Bilinear,
    /// `pam-bilinear-constrained`'s.
    BilinearConstrained,
    /// `pam-trilinear`'s.
    Trilinear,
    /// `pam-trilinear-constrained`'s.
    TrilinearConstrained,
}

crate::named_values!(
    Phase,
    "phase",
    OneOf,
    [
        Stream = "stream",
        Assemble = "assemble",
        System = "system",
        Bilinear = "bilinear",
        BilinearConstrained = "bilinear-c",
        Trilinear = "trilinear",
        TrilinearConstrained = "trilinear-c",
    ]
);

/// Runs `phase` on `level0` over `measure` (which must hold the moments) and returns its
/// seconds. The solver phases assemble first, outside the time.
pub fn time_phase(
    measure: &SurfaceMeasure,
    level0: &Image,
    edges: Edges,
    phase: Phase,
    opts: &SolveOptions,
) -> Result<f64> {
    if !measure.has_moments() {
        return Err(Error::Internal(format!(
            "phase {phase} needs a surface measure with moments"
        )));
    }
    let solver = |trilinear, constrained| LsMethod {
        trilinear,
        constrained,
    };
    let method = match phase {
        Phase::Stream => {
            let t = Instant::now();
            let mut n = 0usize;
            CellGrid::stream(measure, level0, |b| b.rho.len(), |_, k| n += k);
            std::hint::black_box(n);
            return Ok(t.elapsed().as_secs_f64());
        }
        Phase::Assemble => {
            let t = Instant::now();
            std::hint::black_box(assemble(measure, level0));
            return Ok(t.elapsed().as_secs_f64());
        }
        Phase::System => {
            let asm = assemble(measure, level0);
            let t = Instant::now();
            std::hint::black_box(Problem::new(&asm, Kind::Trilinear, opts.regularization));
            return Ok(t.elapsed().as_secs_f64());
        }
        Phase::Bilinear => solver(false, false),
        Phase::BilinearConstrained => solver(false, true),
        Phase::Trilinear => solver(true, false),
        Phase::TrilinearConstrained => solver(true, true),
    };
    // As the method builds it: the couplings only for the trilinear forms.
    let asm = assemble_with(measure, level0, method.trilinear);
    let t = Instant::now();
    std::hint::black_box(solve_assembly(
        &asm,
        level0.channels,
        edges,
        method,
        opts,
        None,
    ));
    Ok(t.elapsed().as_secs_f64())
}
