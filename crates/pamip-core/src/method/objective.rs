//! The least-squares objectives of docs/design.md section 3, evaluated exactly for any chain.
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

use rayon::prelude::*;

use crate::chain::MipChain;
use crate::image::Image;
use crate::measure::{CellGrid, SurfaceMeasure};

use super::least_squares::operator::{Block, Coefs, CHUNK};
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
struct Terms {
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

    /// The trilinear objective `E` of `chain` (docs/design.md section 3; its level 0 is taken as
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

/// The quadratic forms `Q_l = c_l' M_ll c_l`, `X_l = c_l' M_l,l+1 c_(l+1)` and `B_l = b_l' c_l`
/// of the levels `1..L` given, summed over channels (see the module docs).
fn objective_terms(asm: &Assembly, levels: &[Image]) -> Terms {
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

fn terms<const G: usize>(asm: &Assembly, levels: &[Image]) -> Terms {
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
            .par_chunks(CHUNK * G)
            .zip(b.par_chunks(CHUNK * G))
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum())
            .collect();
        parts.iter().sum()
    };
    let mut t = Terms {
        q: vec![0.0; n],
        x: vec![0.0; n],
        b: vec![0.0; n],
    };
    for li in 0..n {
        let mut y = vec![0.0; c[li].len()];
        block.apply_level::<G>(li, Coefs::SAME, &c, None, None, &mut y, false);
        t.q[li] = dot(&c[li], &y);
        if li + 1 < n {
            block.apply_level::<G>(li, Coefs::UP, &c, None, None, &mut y, false);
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
