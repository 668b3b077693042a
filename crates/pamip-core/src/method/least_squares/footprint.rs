//! The footprint target of `pam-render` (docs/design.md section 9): what a view at a level of detail
//! sees, `K_lambda f`, the surface-weighted mean of level 0 over a pixel's footprint.
//!
//! At level of detail `lambda` a pixel covers `2^lambda` level-0 texels along the most
//! stretched direction of the parameterization and `2^lambda * (|grad u|, |grad v|) / sigma_1`
//! along `u` and `v` ([`crate::measure::Stretch`]). `K_lambda f` at a point is the mean of `f`
//! over the axis-aligned box of those sides centred there, weighted by the surface each texel
//! carries (`a_k`, as `pam-box`): texels no triangle touches never enter it, so the background
//! of the atlas cannot bleed into a chart's target.
//!
//! Level `l` is seen at every `lambda` in `(l - 1, l + 1)`, with the trilinear weight
//! `1 - |lambda - l|` (only `(L - 1, L]` at the coarsest level `L`; `lambda` is clamped to
//! `[0, L]`). Its target is the weighted mean
//! `T_l = integral hat(lambda - l) K_lambda f dlambda / integral hat`, integrated by 2-point
//! Gauss-Legendre on each octave (the box sides are smooth in `lambda`; on white noise, where
//! box means change fastest with the side, the result is within `6e-3` of the texture's range
//! of 5-point Gauss-Legendre at every level: `gauss_nodes_suffice`).
//!
//! Boxes are summed with a summed-area table of `a_k` and `a_k f_k` (f64, exact for a texture
//! that is constant on each texel, fractional texels by bilinear interpolation of the table);
//! repeat and mirror extend it periodically, clamp clips the box to the texture.

use rayon::prelude::*;

use super::FitFor;
use crate::edge::{EdgeMode, Edges};
use crate::image::Image;
use crate::measure::Stretch;

/// The largest anisotropy of the anisotropic sampler modelled (EXT_texture_filter_anisotropic's
/// common maximum, and the evaluation's `--aniso 16`).
pub(crate) const MAX_ANISO: f64 = 16.0;

/// Gauss-Legendre nodes and weights on `[0, 1]`, two per octave (exact for cubics in
/// `lambda`; against five nodes `T_l` moves by at most the figure `gauss_nodes_suffice`
/// checks).
const NODES: &[(f64, f64)] = &[
    (0.211_324_865_405_187_1, 0.5),
    (0.788_675_134_594_812_9, 0.5),
];

/// Five-node Gauss-Legendre on `[0, 1]`, the reference for [`NODES`].
#[cfg(test)]
const NODES5: &[(f64, f64)] = &[
    (0.046_910_077_030_668, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// Summed-area table of the surface weights and weighted values of level 0.
pub(crate) struct Footprint<'a> {
    w: usize,
    h: usize,
    ch: usize,
    edges: Edges,
    /// The edge modes of the texture itself: the couplings of the solve wrap by these, so a
    /// grid texel's hat is measured with them (`edges` is clipped where no chart crosses).
    hat_edges: Edges,
    stretch: Option<&'a Stretch>,
    /// `(w + 1) x (h + 1)` entries of `ch + 1` values: `[sum a, sum a f_0, ...]` over
    /// `[0, x) x [0, y)`.
    sat: Vec<f64>,
    /// Surface below which a box counts as empty: a millionth of the mean texel's. The table's
    /// sums cancel to about `1e-16` of the total, `7e-9` of a mean texel at 8192^2, so a box
    /// with less surface than this would hold rounding, not a mean.
    min_mass: f64,
    /// The quadrature over levels of detail ([`NODES`]).
    nodes: &'static [(f64, f64)],
    /// Box sides relative to a pixel's footprint: `1` for the method (see docs/design.md section 9
    /// for the measurements behind it); `0` leaves `f` itself wherever a grid texel can hold it.
    pub scale: f64,
    /// The sampler whose footprints and levels of detail the targets model.
    pub fit_for: FitFor,
    /// Weigh the levels of detail under a level's hat by the pixels that show them: a view
    /// one octave farther shows a quarter of the pixels, so `4^-(lambda - l)`.
    pub pixel_weights: bool,
}

impl<'a> Footprint<'a> {
    pub fn new(
        level0: &Image,
        areas: &[f64],
        edges: Edges,
        stretch: Option<&'a Stretch>,
    ) -> Footprint<'a> {
        let (w, h, ch) = (level0.width, level0.height, level0.channels);
        let n = ch + 1;
        let stride = (w + 1) * n;
        // Rows first (in parallel), then the running sums down the columns.
        let mut sat = vec![0.0; (h + 1) * stride];
        sat[stride..]
            .par_chunks_mut(stride)
            .enumerate()
            .for_each(|(y, row)| {
                let mut acc = vec![0.0; n];
                for x in 0..w {
                    let a = areas[y * w + x];
                    let f = level0.texel(x, y);
                    acc[0] += a;
                    for k in 0..ch {
                        acc[k + 1] += a * f64::from(f[k]);
                    }
                    row[(x + 1) * n..(x + 2) * n].copy_from_slice(&acc);
                }
            });
        for y in 1..=h {
            let (above, row) = sat.split_at_mut(y * stride);
            let above = &above[(y - 1) * stride..];
            for (r, a) in row[..stride].iter_mut().zip(above) {
                *r += a;
            }
        }
        let total = sat[sat.len() - n];
        // Periodic only along an axis the surface crosses.
        let crosses = stretch.map_or([true, true], |s| s.crosses);
        let clip = |mode: EdgeMode, c: bool| if c { mode } else { EdgeMode::Clamp };
        let hat_edges = edges;
        let edges = Edges {
            u: clip(edges.u, crosses[0]),
            v: clip(edges.v, crosses[1]),
        };
        Footprint {
            hat_edges,
            min_mass: 1e-6 * total / (w * h) as f64,
            w,
            h,
            ch,
            edges,
            stretch,
            sat,
            nodes: NODES,
            scale: 1.0,
            fit_for: FitFor::default(),
            pixel_weights: true,
        }
    }

    /// Table value at integer corner `(x, y)`, channel `k`.
    #[inline]
    fn s(&self, x: usize, y: usize, k: usize) -> f64 {
        self.sat[(y * (self.w + 1) + x) * (self.ch + 1) + k]
    }

    /// `integral over [0, x] x [0, y]` of the texel-constant weights, `0 <= x <= w`,
    /// `0 <= y <= h`, added into `out` times `c`.
    fn corner(&self, x: f64, y: f64, c: f64, out: &mut [f64]) {
        let (i, fx) = split(x, self.w);
        let (j, fy) = split(y, self.h);
        let (i1, j1) = ((i + 1).min(self.w), (j + 1).min(self.h));
        let wts = [
            (1.0 - fx) * (1.0 - fy),
            fx * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * fy,
        ];
        for (k, o) in out.iter_mut().enumerate() {
            *o += c
                * (wts[0] * self.s(i, j, k)
                    + wts[1] * self.s(i1, j, k)
                    + wts[2] * self.s(i, j1, k)
                    + wts[3] * self.s(i1, j1, k));
        }
    }

    /// The extended table at `(x, y)` (any real coordinates): the edge mode's extension as a
    /// combination of at most two points per axis.
    fn extended(&self, edges: Edges, x: f64, y: f64, c: f64, out: &mut [f64]) {
        let px = terms(x, self.w as f64, edges.u);
        let py = terms(y, self.h as f64, edges.v);
        for &(cx, tx) in px.iter().flatten() {
            for &(cy, ty) in py.iter().flatten() {
                self.corner(tx, ty, c * cx * cy, out);
            }
        }
    }

    /// Sums `[a, a f_0, ...]` over the box `[x0, x1] x [y0, y1]` into `out`, extended
    /// beyond the texture by the footprints' edge modes.
    fn box_sum(&self, x0: f64, x1: f64, y0: f64, y1: f64, out: &mut [f64]) {
        self.box_sum_with(self.edges, x0, x1, y0, y1, out);
    }

    /// [`Footprint::box_sum`] with the given edge modes.
    fn box_sum_with(&self, edges: Edges, x0: f64, x1: f64, y0: f64, y1: f64, out: &mut [f64]) {
        let (w, h) = (self.w as f64, self.h as f64);
        let inside = x0 >= 0.0 && y0 >= 0.0 && x1 <= w && y1 <= h;
        if inside {
            // The common case, by `N` = channels + 1 known at compile time: the four corners'
            // bilinear reads are one 4 x 4 weighted sum of table entries.
            match out.len() {
                2 => self.inside::<2>(x0, x1, y0, y1, out),
                3 => self.inside::<3>(x0, x1, y0, y1, out),
                4 => self.inside::<4>(x0, x1, y0, y1, out),
                5 => self.inside::<5>(x0, x1, y0, y1, out),
                _ => {
                    out.fill(0.0);
                    self.corner(x1, y1, 1.0, out);
                    self.corner(x0, y1, -1.0, out);
                    self.corner(x1, y0, -1.0, out);
                    self.corner(x0, y0, 1.0, out);
                }
            }
        } else {
            out.fill(0.0);
            self.extended(edges, x1, y1, 1.0, out);
            self.extended(edges, x0, y1, -1.0, out);
            self.extended(edges, x1, y0, -1.0, out);
            self.extended(edges, x0, y0, 1.0, out);
        }
    }

    /// [`Footprint::box_sum`] of a box inside the texture, `N = channels + 1`.
    #[inline(always)]
    fn inside<const N: usize>(&self, x0: f64, x1: f64, y0: f64, y1: f64, out: &mut [f64]) {
        // Per axis: the table columns (rows) the two edges read, with the edge's sign times
        // its bilinear weight.
        let taps = |a: f64, b: f64, n: usize| {
            let (i0, f0) = split(a, n);
            let (i1, f1) = split(b, n);
            [
                (i0, -(1.0 - f0)),
                ((i0 + 1).min(n), -f0),
                (i1, 1.0 - f1),
                ((i1 + 1).min(n), f1),
            ]
        };
        let tx = taps(x0, x1, self.w);
        let ty = taps(y0, y1, self.h);
        let stride = (self.w + 1) * N;
        let mut acc = [0.0f64; N];
        for &(j, wy) in &ty {
            let row = &self.sat[j * stride..(j + 1) * stride];
            let mut r = [0.0f64; N];
            for &(i, wx) in &tx {
                let e: &[f64; N] = row[i * N..i * N + N].try_into().unwrap();
                for k in 0..N {
                    r[k] += wx * e[k];
                }
            }
            for k in 0..N {
                acc[k] += wy * r[k];
            }
        }
        out.copy_from_slice(&acc);
    }

    /// `T_l` (see the module docs) at the centres of a `tw x th` grid of texels over the
    /// texture, row-major and channel-interleaved; `levels` is the chain's level count. Box
    /// sides are at least one texel of that grid (a narrower footprint is averaged over the
    /// grid's own texel). Where no surface lies under any box, the target is the mean under
    /// the grid texel's hat when `widen`, else (or when there is none either) `fallback`'s
    /// value.
    #[allow(clippy::too_many_arguments)]
    pub fn level_target(
        &self,
        l: usize,
        levels: usize,
        tw: usize,
        th: usize,
        widen: bool,
        fallback: impl Fn(usize, usize, &mut [f64]) + Sync,
    ) -> Vec<f32> {
        let coarsest = levels - 1;
        // (lambda, weight) over the octaves that see level l: the trilinear hat, times the
        // pixels a view at that level of detail has (relative to lambda = l).
        let tilt = |d: f64| {
            if self.pixel_weights {
                (-2.0 * d).exp2()
            } else {
                1.0
            }
        };
        let mut lods: Vec<(f64, f64)> = Vec::new();
        for &(t, wt) in self.nodes {
            if l >= 1 {
                lods.push((l as f64 - 1.0 + t, wt * t * tilt(t - 1.0)));
            }
            if l < coarsest {
                lods.push((l as f64 + t, wt * (1.0 - t) * tilt(t)));
            }
        }
        let (tri, aniso) = match self.fit_for {
            FitFor::Trilinear => (true, false),
            FitFor::Anisotropic => (false, true),
            FitFor::Both => (true, true),
        };
        let (sx, sy) = (self.w as f64 / tw as f64, self.h as f64 / th as f64);
        let ch = self.ch;
        let mut out = vec![0.0f32; tw * th * ch];
        out.par_chunks_mut(tw * ch)
            .enumerate()
            .for_each(|(ty, row)| {
                let mut sum = vec![0.0; ch + 1];
                let mut acc = vec![0.0; ch];
                let mut fb = vec![0.0; ch];
                for tx in 0..tw {
                    let (cx, cy) = ((tx as f64 + 0.5) * sx, (ty as f64 + 0.5) * sy);
                    let f = self.stretch.map_or([1.0, 1.0], |s| s.at(cx, cy));
                    // The anisotropic sampler's probe count along the major axis, and its
                    // probes' box relative to the trilinear footprint's major axis.
                    let n = self
                        .stretch
                        .map_or(1.0, |s| (1.0 / s.ratio_at(cx, cy).max(1e-9)).min(MAX_ANISO));
                    let fa = [(n * f[0]).min(1.0), (n * f[1]).min(1.0)];
                    acc.fill(0.0);
                    let mut wsum = 0.0;
                    // Per sampler: box factors at its own level of detail, and its share of the
                    // pixels (a probe lod log2 n finer sees level l from 2^log2(n) farther:
                    // 1 / n^2 of the pixels).
                    let samplers = [(tri, f, 1.0), (aniso, fa, 1.0 / (n * n))];
                    for &(on, f, share) in &samplers {
                        if !on {
                            continue;
                        }
                        for &(lod, wt) in &lods {
                            let wt = wt * share;
                            let side = self.scale * lod.exp2();
                            let hx = 0.5 * (side * f[0]).max(sx);
                            let hy = 0.5 * (side * f[1]).max(sy);
                            self.box_sum(cx - hx, cx + hx, cy - hy, cy + hy, &mut sum);
                            if sum[0] > self.min_mass {
                                for k in 0..ch {
                                    acc[k] += wt * sum[k + 1] / sum[0];
                                }
                                wsum += wt;
                            }
                        }
                    }
                    let o = &mut row[tx * ch..(tx + 1) * ch];
                    if wsum > 0.0 {
                        // Boxes with no surface under them (only the smallest, beside a chart)
                        // leave the mean of the others.
                        for k in 0..ch {
                            o[k] = (acc[k] / wsum) as f32;
                        }
                    } else if widen && {
                        // No surface under any box: the grid texel's hat (twice its width)
                        // may still meet some, and the coupling reads the target there (with
                        // the texture's own edge modes, as the coupling does).
                        let e = self.hat_edges;
                        self.box_sum_with(e, cx - sx, cx + sx, cy - sy, cy + sy, &mut sum);
                        sum[0] > self.min_mass
                    } {
                        for k in 0..ch {
                            o[k] = (sum[k + 1] / sum[0]) as f32;
                        }
                    } else {
                        fallback(tx, ty, &mut fb);
                        for (o, v) in o.iter_mut().zip(&fb) {
                            *o = *v as f32;
                        }
                    }
                }
            });
        out
    }
}

/// `x` as texel index and fraction, for `0 <= x <= n`.
#[inline]
fn split(x: f64, n: usize) -> (usize, f64) {
    let x = x.clamp(0.0, n as f64);
    let i = (x.floor() as usize).min(n);
    (i, x - i as f64)
}

/// The extension of a cumulative integral along one axis of length `n` at `x`, as
/// `sum c G(t)` over at most two `(c, t)` with `0 <= t <= n`.
fn terms(x: f64, n: f64, mode: EdgeMode) -> [Option<(f64, f64)>; 2] {
    match mode {
        EdgeMode::Repeat => {
            let q = (x / n).floor();
            let r = (x - q * n).clamp(0.0, n);
            [Some((q, n)), Some((1.0, r))]
        }
        EdgeMode::Mirror => {
            // Period 2n: the second half is the first reflected.
            let q = (x / (2.0 * n)).floor();
            let r = (x - q * 2.0 * n).clamp(0.0, 2.0 * n);
            if r <= n {
                [Some((2.0 * q, n)), Some((1.0, r))]
            } else {
                [Some((2.0 * q + 2.0, n)), Some((-1.0, 2.0 * n - r))]
            }
        }
        EdgeMode::Clamp => [Some((1.0, x.clamp(0.0, n))), None],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> Image {
        Image::from_fn(w, h, 2, |x, y, t| {
            t[0] = (x * 3 + y) as f32;
            t[1] = ((x * 7 + y * 5) % 11) as f32;
        })
    }

    /// The box sum of a table equals the brute-force sum over the (edge-extended) texels, for
    /// boxes on texel boundaries inside and far outside the texture.
    #[test]
    fn box_sums_match_brute_force_in_every_edge_mode() {
        let (w, h) = (5, 3);
        let img = ramp(w, h);
        let areas: Vec<f64> = (0..w * h).map(|k| 1.0 + (k % 4) as f64).collect();
        for mode in [EdgeMode::Repeat, EdgeMode::Mirror] {
            let fp = Footprint::new(&img, &areas, Edges::both(mode), None);
            for (x0, x1, y0, y1) in [
                (1, 4, 0, 2),
                (-7, 9, -4, 5),
                (3, 17, 2, 11),
                (-12, -3, 1, 2),
            ] {
                let mut got = vec![0.0; 3];
                fp.box_sum(x0 as f64, x1 as f64, y0 as f64, y1 as f64, &mut got);
                let mut want = [0.0; 3];
                for y in y0..y1 {
                    for x in x0..x1 {
                        let (i, j) = (mode.index(x, w), mode.index(y, h));
                        let a = areas[j * w + i];
                        want[0] += a;
                        for k in 0..2 {
                            want[k + 1] += a * f64::from(img.texel(i, j)[k]);
                        }
                    }
                }
                for k in 0..3 {
                    assert!(
                        (got[k] - want[k]).abs() < 1e-9,
                        "{mode:?} {k}: {got:?} {want:?}"
                    );
                }
            }
        }
    }

    /// Two Gauss nodes per octave integrate the targets over the levels of detail to within
    /// 1% of the texture's range of five nodes, on white noise (the worst case: the box means
    /// change fastest with the side) at every level.
    #[test]
    fn gauss_nodes_suffice() {
        let (w, h) = (64, 48);
        let img = crate::test_util::noise(w, h, 1, 7);
        let areas = vec![1.0; w * h];
        let mut fp = Footprint::new(&img, &areas, Edges::both(EdgeMode::Repeat), None);
        let levels = crate::image::level_count(w, h);
        let mut worst: f64 = 0.0;
        for l in 1..levels {
            let (tw, th) = crate::image::level_size(w, h, l - 1);
            fp.nodes = NODES;
            let a = fp.level_target(l, levels, tw, th, true, |_, _, o| o.fill(0.0));
            fp.nodes = NODES5;
            let b = fp.level_target(l, levels, tw, th, true, |_, _, o| o.fill(0.0));
            for (x, y) in a.iter().zip(&b) {
                worst = worst.max((x - y).abs() as f64);
            }
        }
        assert!(worst < 0.01, "{worst}");
        eprintln!("largest change of T_l, 2 against 5 nodes: {worst:.2e}");
    }

    /// A fractional box is the area-weighted integral of the texel-constant function.
    #[test]
    fn fractional_boxes_integrate_texel_constant_values() {
        let img = ramp(4, 4);
        let areas = vec![1.0; 16];
        let fp = Footprint::new(&img, &areas, Edges::both(EdgeMode::Clamp), None);
        let mut got = vec![0.0; 3];
        fp.box_sum(0.5, 2.25, 1.0, 1.5, &mut got);
        // Row 1 over x in [0.5, 2.25]: half of texel 0, texel 1, a quarter of texel 2; height 0.5.
        let v = |x: usize| f64::from(img.texel(x, 1)[0]);
        let want = 0.5 * (0.5 * v(0) + v(1) + 0.25 * v(2));
        assert!((got[0] - 0.5 * 1.75).abs() < 1e-12);
        assert!((got[1] - want).abs() < 1e-12, "{got:?} {want}");
    }
}
