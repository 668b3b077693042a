//! A mip chain: level 0 (the input) and the levels a method computed from it.

use crate::image::Image;

#[derive(Clone, Debug)]
pub struct MipChain {
    /// `levels[0]` is the input; `levels[l]` has the size of docs/design.md section 2.
    pub levels: Vec<Image>,
    /// What the solver reached, for the least-squares methods.
    pub solver: Option<SolverReport>,
}

/// What a least-squares method's solver reached (docs/design.md section 5).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SolverReport {
    /// Iterations per level `1..L` (`pam-bilinear`) or per solve (`pam-trilinear`: one solve
    /// per group of channels solved together).
    pub iterations: Vec<usize>,
    /// The largest relative residual over its solves (for the constrained methods: of the KKT
    /// conditions, the projected gradient), recomputed from scratch.
    pub relative_residual: f64,
}
