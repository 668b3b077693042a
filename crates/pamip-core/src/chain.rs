//! A mip chain: level 0 (the input) and the levels a method computed from it.

use crate::image::Image;

#[derive(Clone, Debug)]
pub struct MipChain {
    /// `levels[0]` is the input; `levels[l]` has the size of docs/design.md section 2.
    pub levels: Vec<Image>,
    /// What the solver reached, for the least-squares methods.
    pub solver: Option<SolverReport>,
    /// Per level, the texels the method's gutter filling set, `filled[l][k]`: no objective
    /// constrains them (docs/design.md section 3, "Unused texels"). An empty mask (or none past
    /// the end) means none: level 0, a level whose every texel is used, the image-space
    /// methods. These are the texels the gutter policy may replace ([`crate::gutter`]).
    pub filled: Vec<Vec<bool>>,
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
