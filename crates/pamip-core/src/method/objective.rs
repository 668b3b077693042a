//! The least-squares objectives of DESIGN.md section 3, evaluated exactly for any chain.
//!
//! With `g_0 = f` (level 0 is the input) the trilinear objective is
//!
//! ```text
//! E = sum_(l=0..L-1) integral_0^1 integral ((1-w) g_l + w g_(l+1) - f)^2 rho dt dw
//!   = sum_(l=0..L-1) integral [ (g_l^2 + g_(l+1)^2 + g_l g_(l+1)) / 3 - f (g_l + g_(l+1)) + f^2 ] rho
//! ```
//!
//! (`integral (1-w)^2 = integral w^2 = 1/3`, `2 integral w(1-w) = 1/3`). Every integral is a
//! quadratic form of the assembled matrices: with `Q_l = c_l' M_ll c_l`, `X_l = c_l' M_l,l+1
//! c_(l+1)`, `B_l = b_l' c_l` and `F = integral f^2 rho`, the `l = 0` term is
//! `F/3 + Q_1/3 - 2 B_1/3` (since `integral g_0 g_1 rho = B_1`), and for `l >= 1` it is
//! `(Q_l + Q_(l+1) + X_l)/3 - B_l - B_(l+1) + F`. The per-level bilinear objective is
//! `integral (g_l - f)^2 rho = Q_l - 2 B_l + F`. Sums run over channels. `F` comes from the base
//! grid, where `f` is bilinear on every cell.
//!
//! [`Objective`] assembles the matrices once (the same exact assembly as the least-squares
//! methods, without their regularisation) and then evaluates any number of chains.

use crate::chain::MipChain;
use crate::image::Image;
use crate::measure::{CellGrid, SurfaceMeasure};

use super::least_squares::objective_terms;
use super::least_squares::system::{assemble, Assembly};

/// The exact objectives of chains of one level-0 image over one surface measure.
pub struct Objective {
    asm: Assembly,
    width: usize,
    height: usize,
    /// `integral f_k^2 rho`, summed over channels.
    f2: f64,
}

/// The quadratic forms of one chain: per level `1..L`, `Q_l`, `X_l` (0 at `L`) and `B_l`.
pub(crate) struct Terms {
    pub q: Vec<f64>,
    pub x: Vec<f64>,
    pub b: Vec<f64>,
}

impl Objective {
    /// Prepares the objectives of chains whose level 0 is `level0` (working values), over
    /// `measure` (of `level0`'s size).
    pub fn new(measure: &SurfaceMeasure, level0: &Image) -> Objective {
        assert_eq!(
            (measure.width(), measure.height()),
            (level0.width, level0.height),
            "surface measure and texture sizes differ"
        );
        Objective {
            asm: assemble(measure, level0),
            width: level0.width,
            height: level0.height,
            f2: CellGrid::f_squared(measure, level0).iter().sum(),
        }
    }

    /// `integral f^2 rho`, summed over channels: the objective of an all-zero level.
    pub fn f_squared(&self) -> f64 {
        self.f2
    }

    fn terms(&self, chain: &MipChain) -> Terms {
        let n = crate::image::level_count(self.width, self.height);
        assert_eq!(
            chain.levels.len(),
            n,
            "chain has the wrong number of levels"
        );
        assert_eq!(
            (chain.levels[0].width, chain.levels[0].height),
            (self.width, self.height),
            "chain is for another texture size"
        );
        assert_eq!(
            chain.levels[0].channels, self.asm.channels,
            "channel count differs"
        );
        objective_terms(&self.asm, &chain.levels[1..])
    }

    /// The trilinear objective `E` of `chain` (DESIGN.md section 3; its level 0 is taken as
    /// the input `f` the measure was prepared with).
    pub fn trilinear(&self, chain: &MipChain) -> f64 {
        let t = self.terms(chain);
        let f = self.f2;
        let mut e = 0.0;
        for l in 0..t.q.len() {
            if l == 0 {
                e += f / 3.0 + t.q[0] / 3.0 - 2.0 * t.b[0] / 3.0;
            }
            if l + 1 < t.q.len() {
                e += (t.q[l] + t.q[l + 1] + t.x[l]) / 3.0 - t.b[l] - t.b[l + 1] + f;
            }
        }
        e
    }

    /// Per level `1..L` (index 0 is level 1), the bilinear objective `integral (g_l - f)^2 rho`.
    pub fn bilinear(&self, chain: &MipChain) -> Vec<f64> {
        let t = self.terms(chain);
        (0..t.q.len())
            .map(|l| t.q[l] - 2.0 * t.b[l] + self.f2)
            .collect()
    }
}

/// The trilinear objective `E` of `chain` over `measure` (level 0 of the chain is `f`). To
/// evaluate several chains, build an [`Objective`] once.
pub fn objective(measure: &SurfaceMeasure, chain: &MipChain) -> f64 {
    Objective::new(measure, &chain.levels[0]).trilinear(chain)
}

/// The bilinear objective `integral (g_l - f)^2 rho` of level `level >= 1` of `chain`.
pub fn bilinear_objective(measure: &SurfaceMeasure, chain: &MipChain, level: usize) -> f64 {
    assert!(level >= 1, "level 0 is the input: its objective is 0");
    Objective::new(measure, &chain.levels[0]).bilinear(chain)[level - 1]
}
