//! One axis of the integration grid (docs/design.md section 4).
//!
//! The grid is a tensor product of two axes. An axis holds the lines, in normalised texture
//! coordinates, between which every basis function that a computation needs is a polynomial:
//! the base grid `G_0` has the level-0 texel edges and the texel centres of every level (for a
//! power-of-two size: the half-texel grid of level 0); the coarse grid `G_l` (`l >= 1`) has only
//! the centres of the levels `>= l`, so each of its cells is a union of `G_(l-1)` cells. Line sets
//! are symmetric under `u -> 1 - u`, which the mirror edge mode relies on.

use crate::edge::EdgeMode;

/// How a cell of the unbounded (tiled) plane lands on a cell of the unit square.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Fold {
    /// Same local coordinate (inside, or a repeat tile).
    Keep,
    /// Local coordinate `s -> 1 - s` (an odd mirror tile).
    Flip,
    /// Collapsed onto a border (clamp to edge): `s -> s0`.
    Collapse(f64),
}

/// A texel's share of a level's bilinear reconstruction on one cell: `weight(s) = a + b s` for
/// the cell's local coordinate `s` in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tap {
    pub texel: usize,
    pub a: f64,
    pub b: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Axis {
    /// Level-0 texels along this axis.
    pub n: usize,
    pub mode: EdgeMode,
    /// Lines in normalised coordinates, from exactly 0 to exactly 1.
    pub lines: Vec<f64>,
    /// Lines at exactly `k / cells` (power-of-two sizes): cells are found without a search.
    uniform: bool,
}

/// Texel count of level `l` along an axis of `n` level-0 texels.
pub(crate) fn level_len(n: usize, l: usize) -> usize {
    (n >> l).max(1)
}

impl Axis {
    /// The base grid `G_0` for a chain of `levels` levels.
    pub fn base(n: usize, levels: usize, mode: EdgeMode) -> Axis {
        let mut lines: Vec<f64> = (0..=n).map(|k| k as f64 / n as f64).collect();
        for l in 0..levels {
            push_centres(&mut lines, level_len(n, l));
        }
        Axis::from_lines(n, mode, lines)
    }

    /// The level-0 texel grid alone: enough for per-texel areas (`box-ignore`, `pam-box`).
    pub fn texels(n: usize, mode: EdgeMode) -> Axis {
        Axis::from_lines(n, mode, (0..=n).map(|k| k as f64 / n as f64).collect())
    }

    /// The coarse grid `G_l`: borders and the centres of levels `from..levels`.
    pub fn coarse(n: usize, from: usize, levels: usize, mode: EdgeMode) -> Axis {
        let mut lines = vec![0.0, 1.0];
        for l in from..levels {
            push_centres(&mut lines, level_len(n, l));
        }
        Axis::from_lines(n, mode, lines)
    }

    fn from_lines(n: usize, mode: EdgeMode, mut lines: Vec<f64>) -> Axis {
        lines.sort_by(f64::total_cmp);
        // Centres of different levels coincide exactly for power-of-two sizes; elsewhere they
        // are distinct rationals, far more than 1e-12 apart for any supported size.
        lines.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let c = (lines.len() - 1) as f64;
        let uniform = lines.iter().enumerate().all(|(k, &x)| x == k as f64 / c);
        Axis {
            n,
            mode,
            lines,
            uniform,
        }
    }

    pub fn cells(&self) -> usize {
        self.lines.len() - 1
    }

    pub fn width(&self, p: usize) -> f64 {
        self.lines[p + 1] - self.lines[p]
    }

    /// The cell of `[0, 1)` that contains `u` (the last cell for `u = 1`).
    pub fn cell_of(&self, u: f64) -> usize {
        if self.uniform {
            let c = self.cells();
            let mut p = ((u * c as f64).max(0.0) as usize).min(c - 1);
            // Guard the rounding of u * c against the lines themselves.
            if p > 0 && self.lines[p] > u {
                p -= 1;
            } else if p + 1 < c && self.lines[p + 1] <= u {
                p += 1;
            }
            return p;
        }
        let p = self.lines.partition_point(|&x| x <= u);
        p.clamp(1, self.cells()) - 1
    }

    /// The cell of the tiled plane containing `u`: `k * cells + p` in tile `k = floor(u)`.
    pub fn ext_cell(&self, u: f64) -> i64 {
        let k = u.floor();
        k as i64 * self.cells() as i64 + self.cell_of(u - k) as i64
    }

    /// The left line of tiled cell `e`.
    pub fn ext_line(&self, e: i64) -> f64 {
        let c = self.cells() as i64;
        e.div_euclid(c) as f64 + self.lines[e.rem_euclid(c) as usize]
    }

    /// Where tiled cell `e` lands in the unit square under the edge mode.
    pub fn fold(&self, e: i64) -> (usize, Fold) {
        let c = self.cells() as i64;
        self.fold_tile(e.div_euclid(c), e.rem_euclid(c) as usize)
    }

    /// [`Axis::fold`] for cell `p` of tile `k`.
    pub fn fold_tile(&self, k: i64, p: usize) -> (usize, Fold) {
        match self.mode {
            EdgeMode::Repeat => (p, Fold::Keep),
            EdgeMode::Mirror if k.rem_euclid(2) == 0 => (p, Fold::Keep),
            EdgeMode::Mirror => (self.cells() - 1 - p, Fold::Flip),
            EdgeMode::Clamp if k < 0 => (0, Fold::Collapse(0.0)),
            EdgeMode::Clamp if k > 0 => (self.cells() - 1, Fold::Collapse(1.0)),
            EdgeMode::Clamp => (p, Fold::Keep),
        }
    }

    /// The two taps of level `l`'s bilinear reconstruction on cell `p` (docs/design.md section 2).
    /// Both taps may name the same texel (clamped borders, one-texel levels); callers add.
    pub fn taps(&self, l: usize, p: usize) -> [Tap; 2] {
        let nl = level_len(self.n, l);
        let (x0, dx) = (self.lines[p], self.width(p));
        // Position relative to texel centres, in level-l texels, at the cell's middle.
        let mid = (x0 + 0.5 * dx) * nl as f64 - 0.5;
        let i0 = mid.floor();
        let alpha = x0 * nl as f64 - 0.5 - i0;
        let beta = dx * nl as f64;
        let index = |i: i64| match self.mode {
            EdgeMode::Repeat => i.rem_euclid(nl as i64) as usize,
            // Inside [0, 1] mirrored repeat reconstructs exactly as clamp to edge.
            EdgeMode::Clamp | EdgeMode::Mirror => i.clamp(0, nl as i64 - 1) as usize,
        };
        let i0 = i0 as i64;
        [
            Tap {
                texel: index(i0),
                a: 1.0 - alpha,
                b: -beta,
            },
            Tap {
                texel: index(i0 + 1),
                a: alpha,
                b: beta,
            },
        ]
    }

    /// For each cell of `self`, the cell of `coarse` that contains it and the affine map of
    /// local coordinates `s_coarse = a + b s`.
    pub fn nest_in(&self, coarse: &Axis) -> Vec<(usize, f64, f64)> {
        (0..self.cells())
            .map(|p| {
                let mid = 0.5 * (self.lines[p] + self.lines[p + 1]);
                let q = coarse.cell_of(mid);
                let w = coarse.width(q);
                (q, (self.lines[p] - coarse.lines[q]) / w, self.width(p) / w)
            })
            .collect()
    }
}

fn push_centres(lines: &mut Vec<f64>, nl: usize) {
    lines.extend((0..nl).map(|i| (2 * i + 1) as f64 / (2 * nl) as f64));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_of_two_base_is_half_texel_grid() {
        let a = Axis::base(8, 4, EdgeMode::Repeat);
        assert_eq!(a.cells(), 16);
        for (k, x) in a.lines.iter().enumerate() {
            assert_eq!(*x, k as f64 / 16.0);
        }
        // G_1 of a power of two: the level-0 texel edges; G_2: level-1 edges.
        assert_eq!(Axis::coarse(8, 1, 4, EdgeMode::Repeat).cells(), 8);
        assert_eq!(Axis::coarse(8, 2, 4, EdgeMode::Repeat).cells(), 4);
    }

    #[test]
    fn lines_are_symmetric_for_odd_sizes() {
        let a = Axis::base(7, 3, EdgeMode::Mirror);
        let n = a.lines.len();
        for k in 0..n {
            assert!((a.lines[k] + a.lines[n - 1 - k] - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn taps_partition_unity() {
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp] {
            let a = Axis::base(6, 3, mode);
            for l in 0..3 {
                for p in 0..a.cells() {
                    let t = a.taps(l, p);
                    for s in [0.0, 0.3, 1.0] {
                        let sum: f64 = t.iter().map(|t| t.a + t.b * s).sum();
                        assert!((sum - 1.0).abs() < 1e-12);
                        assert!(t.iter().all(|t| t.a + t.b * s > -1e-12));
                    }
                }
            }
        }
    }

    #[test]
    fn folding() {
        let a = Axis::base(4, 3, EdgeMode::Mirror);
        let c = a.cells() as i64;
        assert_eq!(a.fold(c), (c as usize - 1, Fold::Flip));
        assert_eq!(a.fold(-1), (0, Fold::Flip));
        assert_eq!(a.fold(2 * c + 3), (3, Fold::Keep));
        let a = Axis::base(4, 3, EdgeMode::Clamp);
        assert_eq!(a.fold(-5), (0, Fold::Collapse(0.0)));
        assert_eq!(a.fold(c + 2), (c as usize - 1, Fold::Collapse(1.0)));
        assert_eq!(a.ext_cell(-0.01), -1);
        assert_eq!(a.ext_line(-1), -1.0 / 8.0);
    }
}
