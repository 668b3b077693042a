//! Specular anti-aliasing (docs/design.md section 11): roughness levels that absorb the normal
//! variance a normal map's mip levels average away.
//!
//! When a normal map is mip-mapped, the unit normals under a texel's footprint are averaged into
//! one direction and the bumps they described vanish: a rough, bumpy surface turns glossy at a
//! distance and sparkles. The roughness texture's levels can carry what was lost: each texel of
//! level `l >= 1` of the roughness chain gets the GGX roughness that also spreads the normals of
//! its footprint.
//!
//! Everything here is over the **surface**, as the surface methods weigh colour (docs/design.md
//! section 3, `pam-box`): the statistics of a texel's footprint are the surface-weighted means of
//! the normals of the level-0 normal texels under it (`sum a_k n_k / sum a_k`, `a_k` the surface
//! area the texel carries); empty space never contributes. The normal map and the roughness
//! texture may differ in size: both are paired through the surface on the finer of their grids
//! ([`pairing_grid`], [`NormalField::paired`]).
//!
//! ```text
//! normal map (decoded, unit)  --NormalField::paired-->  per roughness texel: mean n, mean slope, surface
//!   --FootprintStats::new-->  per texel of every level 1..L: |mean n|, slope variance (gutters filled)
//!   --FootprintStats::absorb-->  roughness channel of levels 1..L widened by the variance model
//! ```
//!
//! glTF's roughness is perceptual: `alpha = r^2` (glTF 2.0 appendix B). Every variance model
//! ([`VarianceModel`]) widens `alpha^2` by the spread of the footprint's normals. For a small
//! spread of per-axis slope variance `sigma^2`, the mean unit normal has length
//! `r ~ 1 - sigma^2` (a von Mises-Fisher lobe of concentration `kappa`: `r = coth kappa -
//! 1 / kappa ~ 1 - 1 / kappa`, `sigma^2 = 1 / kappa`), and a Beckmann-like lobe has
//! `alpha^2 = 2 sigma^2` (Olano and Baker, *LEAN mapping*, 2010). So:
//!
//! * `vmf` (the default, chosen by the shaded evaluation, docs/design.md section 11):
//!   `alpha'^2 = alpha^2 + 1 / kappa` with Banerjee et al.'s `kappa = (3 r - r^3) / (1 - r^2)`
//!   (used by Han et al., *Frequency Domain Normal Map Filtering*, 2007): about `sigma^2`, half
//!   the `2 sigma^2` form.
//! * `vmf-half`: `alpha'^2 = alpha^2 + 1 / (2 kappa)` (Neubelt and Pettineo, *The Order: 1886*,
//!   2013).
//! * `toksvig`: Toksvig's factor (*Mipmapping Normal Maps*, 2005) on the Blinn-Phong exponent
//!   `s = 2 / alpha^2 - 2` equivalent to GGX's `alpha`: `s' = s r / (r + s (1 - r))`, `alpha'^2
//!   = 2 / (s' + 2)`. For small spreads it adds `2 (1 - r) = 2 sigma^2`: the engines' `alpha'^2
//!   = alpha^2 + 2 sigma^2`, with the variance read from the mean normal's length.
//! * `slope`: the `2 sigma^2` form with the variance measured, not fitted: the surface-weighted
//!   variance of the normals' slopes `(n_x / n_z, n_y / n_z)` over the footprint (LEAN mapping's
//!   second moments, isotropic: `2 sigma^2 = var(s_x) + var(s_y)`).
//!
//! Every result is clamped to `alpha' <= 1`, and a footprint without variance leaves the texel
//! bit for bit as it was (flat normal maps change nothing).

use rayon::prelude::*;

use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::{level_count, level_size, Image};

/// The variance model of the roughness a footprint's normals add (see the module docs).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum VarianceModel {
    /// `alpha'^2 = alpha^2 + 1 / kappa` (vMF fit, about `sigma^2`).
    #[default]
    Vmf,
    /// `alpha'^2 = alpha^2 + 1 / (2 kappa)`.
    VmfHalf,
    /// Toksvig's factor on the equivalent Blinn-Phong exponent (about `2 sigma^2`).
    Toksvig,
    /// `alpha'^2 = alpha^2 + var(s_x) + var(s_y)`, the slopes' measured variance.
    Slope,
}

impl VarianceModel {
    /// `alpha'^2` for a texel of GGX `alpha^2 = a2` whose footprint's mean unit normal has
    /// length `r` and whose slopes have variance `v` (`var(s_x) + var(s_y)`), clamped to
    /// `[a2, 1]`. Returns `a2` itself where the footprint has no variance.
    pub fn widen(self, a2: f64, r: f64, v: f64) -> f64 {
        let a2 = a2.clamp(0.0, 1.0);
        let lost = 1.0 - r;
        if lost.is_nan() || lost <= FLAT {
            return a2;
        }
        let r = r.clamp(0.0, 1.0);
        let out = match self {
            VarianceModel::Vmf | VarianceModel::VmfHalf => {
                // kappa = (3r - r^3) / (1 - r^2); 1 / kappa, with r = 0 an infinite variance.
                let inv_kappa = if r <= 0.0 {
                    f64::INFINITY
                } else {
                    (1.0 - r * r) / (3.0 * r - r * r * r)
                };
                let k = if self == VarianceModel::Vmf { 1.0 } else { 0.5 };
                a2 + k * inv_kappa
            }
            VarianceModel::Toksvig => {
                if a2 >= 1.0 || r <= 0.0 {
                    1.0
                } else {
                    // 1/s' = 1/s + (1 - r)/r with 1/s = a2 / (2 (1 - a2)); alpha'^2 = 2/(s'+2).
                    let inv_s = a2 / (2.0 * (1.0 - a2)) + lost / r;
                    2.0 * inv_s / (1.0 + 2.0 * inv_s)
                }
            }
            VarianceModel::Slope => {
                if v.is_nan() || v <= FLAT {
                    return a2;
                }
                a2 + v
            }
        };
        out.clamp(a2, 1.0)
    }
}

/// A footprint whose mean normal is shorter than 1 by at most this (or whose slope variance is at
/// most this) has no variance. The statistics are kept in `f32` between levels, so the mean of
/// identical unit normals (a flat normal map, of any stored value) may read up to about `1e-7`
/// short of 1; `1e-6` is ten times that, and a spread of `sqrt(2e-6)` rad (0.08 degrees) that it
/// ignores is far below any roughness an 8-bit texture stores.
const FLAT: f64 = 1e-6;

crate::named_values!(
    VarianceModel,
    "variance model",
    OneOf,
    [
        Vmf = "vmf",
        VmfHalf = "vmf-half",
        Toksvig = "toksvig",
        Slope = "slope"
    ]
);

/// The smallest `n_z` a slope is taken at (84 degrees from the surface normal): normals at or
/// below the tangent plane (broken data) would give unbounded slopes.
const MIN_NZ: f64 = 0.1;

/// Decodes a normal map's working values (`c = (n + 1) / 2` in R, G, B; two channels: X and Y,
/// with Z rebuilt) to unit normals, with glTF's `normalTexture.scale` applied as the shader
/// applies it (`normalize((2c - 1) * (scale, scale, 1))`). A vector that decodes to (almost)
/// nothing becomes `+Z`. Returns a three-channel image of `n` itself (not `(n + 1) / 2`).
pub fn decode_normals(map: &Image, scale: f32) -> Result<Image> {
    let ch = map.channels;
    if ch < 2 {
        return Err(Error::Usage(
            "a normal map needs two (X, Y) or more channels; this texture has one".into(),
        ));
    }
    let mut out = Image::new(map.width, map.height, 3);
    out.data
        .par_chunks_mut(3)
        .zip(map.data.par_chunks(ch))
        .for_each(|(o, t)| {
            let (x, y) = (2.0 * t[0] as f64 - 1.0, 2.0 * t[1] as f64 - 1.0);
            let z = if ch >= 3 {
                2.0 * t[2] as f64 - 1.0
            } else {
                (1.0 - x * x - y * y).max(0.0).sqrt()
            };
            let s = scale as f64;
            let n = [x * s, y * s, z];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = if len > 1e-6 && len.is_finite() {
                n.map(|c| c / len)
            } else {
                [0.0, 0.0, 1.0]
            };
            for (o, n) in o.iter_mut().zip(n) {
                *o = n as f32;
            }
        });
    Ok(out)
}

/// The grid both textures are paired on: per axis, the finer of the normal map's and the
/// roughness texture's (docs/design.md section 11). When the normal map is at least as fine on
/// both axes (the common case: a 2048 normal map, a 1024 roughness texture) it is the normal
/// map's own grid, and for sizes that divide each other every cell of it lies in exactly one
/// roughness texel.
pub fn pairing_grid(normal: (usize, usize), roughness: (usize, usize)) -> (usize, usize) {
    (normal.0.max(roughness.0), normal.1.max(roughness.1))
}

/// Channels of a [`NormalField`] texel: the mean normal (3), the mean slope (2) and the mean
/// squared slope length (1).
const FIELD: usize = 6;

/// Per texel of a roughness texture's level 0: the surface-weighted means, over the surface the
/// texel carries, of the unit normals, of their slopes `(n_x / n_z, n_y / n_z)` and of the
/// squared slope length, with that surface's area. Its box reductions ([`FootprintStats::new`])
/// give the same means over every footprint of every level.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalField {
    /// `width x height` texels of six channels: `n_x, n_y, n_z, s_x, s_y, |s|^2` (means).
    pub means: Image,
    /// The surface area each texel carries (zero: no surface, no statistics).
    pub areas: Vec<f64>,
}

impl NormalField {
    /// Pairs unit `normals` (from [`decode_normals`], any size) with a `target` (`width,
    /// height`) roughness texture through the surface: `grid_areas` is the surface area each
    /// texel of the [`pairing_grid`] carries (a measurement of the same triangles, through the
    /// same texture coordinates and edge modes as the roughness texture's).
    ///
    /// Each grid cell takes the normal texels that overlap it (weighted by the overlap; one
    /// texel whenever the normal map is the finer, as the grid is then its own), and gives its
    /// surface to the roughness texels it overlaps (one whenever the sizes divide each other;
    /// else shared by the overlap, as if the surface were uniform within the cell).
    pub fn paired(normals: &Image, grid_areas: &[f64], target: (usize, usize)) -> NormalField {
        let (nw, nh) = (normals.width, normals.height);
        let (gw, gh) = pairing_grid((nw, nh), target);
        assert_eq!(grid_areas.len(), gw * gh, "one area per pairing-grid cell");
        assert!(normals.channels == 3, "decoded unit normals");
        // Moments of each normal texel.
        let moments: Vec<[f64; FIELD]> = normals
            .data
            .par_chunks(3)
            .map(|n| texel_moments([n[0] as f64, n[1] as f64, n[2] as f64]))
            .collect();
        let gx = overlaps(gw, nw);
        let gy = overlaps(gh, nh);
        let tx = overlaps(gw, target.0);
        let ty = overlaps(gh, target.1);
        let (tw, th) = target;
        // Accumulate per target row (parallel over target rows: each grid row feeds the target
        // rows its cells overlap).
        let mut rows_of: Vec<Vec<(usize, f64)>> = vec![Vec::new(); th];
        for (y, list) in ty.iter().enumerate() {
            for &(t, f) in list {
                rows_of[t].push((y, f));
            }
        }
        let mut sums = vec![[0.0f64; FIELD + 1]; tw * th];
        sums.par_chunks_mut(tw)
            .zip(rows_of.par_iter())
            .for_each(|(out, grid_rows)| {
                for &(y, fy) in grid_rows {
                    for x in 0..gw {
                        let a = grid_areas[y * gw + x] * fy;
                        if a.is_nan() || a <= 0.0 {
                            continue;
                        }
                        // The cell's moments: the overlap-weighted mean of its normal texels.
                        let mut m = [0.0f64; FIELD];
                        for &(j, wy) in &gy[y] {
                            for &(i, wx) in &gx[x] {
                                let w = wx * wy;
                                let src = &moments[j * nw + i];
                                for c in 0..FIELD {
                                    m[c] += w * src[c];
                                }
                            }
                        }
                        for &(t, fx) in &tx[x] {
                            let w = a * fx;
                            let o = &mut out[t];
                            for c in 0..FIELD {
                                o[c] += w * m[c];
                            }
                            o[FIELD] += w;
                        }
                    }
                }
            });
        let mut means = Image::new(tw, th, FIELD);
        let mut areas = vec![0.0; tw * th];
        for (k, s) in sums.iter().enumerate() {
            let a = s[FIELD];
            areas[k] = a;
            if a > 0.0 {
                for c in 0..FIELD {
                    means.data[k * FIELD + c] = (s[c] / a) as f32;
                }
            }
        }
        NormalField { means, areas }
    }

    pub fn width(&self) -> usize {
        self.means.width
    }

    pub fn height(&self) -> usize {
        self.means.height
    }
}

/// The moments one unit normal adds: itself, its slope and the slope's squared length.
fn texel_moments(n: [f64; 3]) -> [f64; FIELD] {
    let z = n[2].max(MIN_NZ);
    let (sx, sy) = (n[0] / z, n[1] / z);
    [n[0], n[1], n[2], sx, sy, sx * sx + sy * sy]
}

/// For each of `from` equal cells of `[0, 1]`, the cells of a division into `to` equal cells
/// that it overlaps, each with the fraction of the `from` cell inside it (exact rationals in
/// `f64`; one entry of weight 1 whenever `to` divides `from` or equals it).
fn overlaps(from: usize, to: usize) -> Vec<Vec<(usize, f64)>> {
    (0..from)
        .map(|i| {
            // Cell i is [i / from, (i + 1) / from]; in `to` units [i to / from, (i + 1) to / from].
            let (lo, hi) = (i * to, (i + 1) * to); // in units of 1 / (from * to)
            let first = lo / from;
            let last = (hi - 1) / from;
            (first..=last.min(to - 1))
                .map(|j| {
                    let a = lo.max(j * from);
                    let b = hi.min((j + 1) * from);
                    (j, (b - a) as f64 / to as f64)
                })
                .filter(|&(_, f)| f > 0.0)
                .collect()
        })
        .collect()
}

/// Per texel of every level `1..L` of a roughness chain: the length `r` of the surface-weighted
/// mean unit normal over its footprint and the variance `v = var(s_x) + var(s_y)` of the slopes;
/// texels whose footprint carries no surface take their neighbours' (push-pull, as the chain's
/// own gutters), so that taps past a chart's border see the chart's roughness.
#[derive(Clone, Debug, PartialEq)]
pub struct FootprintStats {
    /// Level 0's size.
    pub width: usize,
    pub height: usize,
    /// `levels[l - 1]` is level `l`: two channels, `r` and `v`.
    pub levels: Vec<Image>,
    /// Whether each texel's footprint carries surface (`used[l - 1]` for level `l`).
    pub used: Vec<Vec<bool>>,
}

impl FootprintStats {
    /// The statistics of every level of a chain over `field`'s texture, by the weighted box
    /// reductions of `pam-box` (2x2 means, exact area-overlap footprints for odd sizes): each
    /// level's means are those of the level-0 surface under the texel.
    pub fn new(field: &NormalField, edges: Edges) -> FootprintStats {
        let (w, h) = (field.width(), field.height());
        let mut levels = Vec::new();
        let mut used = Vec::new();
        let mut img = field.means.clone();
        let mut wts = field.areas.clone();
        for _ in 1..level_count(w, h) {
            let (next, nw) = crate::resample::box_reduce(&img, &wts);
            let mut stats = Image::new(next.width, next.height, 2);
            let mask: Vec<bool> = nw.iter().map(|&a| a > 0.0).collect();
            stats
                .data
                .par_chunks_mut(2)
                .zip(next.data.par_chunks(FIELD))
                .zip(mask.par_iter())
                .for_each(|((o, m), &u)| {
                    if !u {
                        return;
                    }
                    let m: Vec<f64> = m.iter().map(|&x| x as f64).collect();
                    let r = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                    let v = m[5] - (m[3] * m[3] + m[4] * m[4]);
                    o[0] = r.min(1.0) as f32;
                    o[1] = v.max(0.0) as f32;
                });
            if mask.iter().any(|&u| u) {
                crate::fill::push_pull(&mut stats, &mask, edges);
            } else {
                // No surface at all: no variance anywhere.
                stats.data.chunks_exact_mut(2).for_each(|t| t[0] = 1.0);
            }
            levels.push(stats);
            used.push(mask);
            img = next;
            wts = nw;
        }
        FootprintStats {
            width: w,
            height: h,
            levels,
            used,
        }
    }

    /// Widens the roughness channel `channel` (perceptual roughness, working values in `[0,
    /// 1]`) of levels `1..L` of `levels` by `model`; level 0 and every other channel are left
    /// as they are, and so is every texel whose footprint has no variance.
    pub fn absorb(&self, levels: &mut [Image], channel: usize, model: VarianceModel) -> Result<()> {
        let w0 = levels.first().map(|l| (l.width, l.height));
        if w0 != Some((self.width, self.height)) || levels.len() != self.levels.len() + 1 {
            return Err(Error::Internal(format!(
                "specular anti-aliasing: statistics for a {}x{} chain of {} levels, given {:?} with {} levels",
                self.width,
                self.height,
                self.levels.len() + 1,
                w0,
                levels.len()
            )));
        }
        for (l, (level, stats)) in levels.iter_mut().skip(1).zip(&self.levels).enumerate() {
            let ch = level.channels;
            if channel >= ch {
                return Err(Error::Usage(format!(
                    "the roughness channel {channel} is not in a {ch}-channel texture"
                )));
            }
            debug_assert_eq!(
                (level.width, level.height),
                level_size(self.width, self.height, l + 1)
            );
            level
                .data
                .par_chunks_mut(ch)
                .zip(stats.data.par_chunks(2))
                .for_each(|(t, s)| {
                    let rough = t[channel];
                    let p = (rough as f64).clamp(0.0, 1.0);
                    let a2 = p * p * p * p;
                    let a2w = model.widen(a2, s[0] as f64, s[1] as f64);
                    if a2w > a2 {
                        t[channel] = a2w.sqrt().sqrt() as f32;
                    }
                });
        }
        Ok(())
    }
}

/// What the chain stage applies to a roughness texture's chains: the statistics of its
/// footprints, the channel that holds perceptual roughness and the variance model
/// ([`FootprintStats::absorb`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Absorb {
    pub stats: FootprintStats,
    /// The roughness channel: 1 (G) for glTF's metallic-roughness textures.
    pub channel: usize,
    pub model: VarianceModel,
}

impl Absorb {
    /// Widens the roughness of levels `1..L` of `levels` ([`FootprintStats::absorb`]).
    pub fn apply(&self, levels: &mut [Image]) -> Result<()> {
        self.stats.absorb(levels, self.channel, self.model)
    }
}

/// Working set of [`NormalField::paired`] and [`FootprintStats::new`] for a normal map of
/// `normal` texels paired with a roughness texture of `roughness` texels (bytes): the decoded
/// normals and their moments, the grid's areas, the field and its reductions.
pub fn working_bytes(normal: (usize, usize), roughness: (usize, usize)) -> u64 {
    let n = (normal.0 * normal.1) as u64;
    let (gw, gh) = pairing_grid(normal, roughness);
    let g = (gw * gh) as u64;
    let r = (roughness.0 * roughness.1) as u64;
    n * (12 + 8 * FIELD as u64) + 8 * g + r * (8 * (FIELD as u64 + 1) + 4 * FIELD as u64 + 8) * 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;

    /// A deterministic hash in `[0, 1)`.
    fn hash(k: u64) -> f64 {
        let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        x ^= x >> 31;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 29;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A normal map's working values: `flat` gives one tilted normal everywhere, else bumps
    /// (random slopes up to about 35 degrees).
    fn normal_map(w: usize, h: usize, flat: bool) -> Image {
        let mut img = Image::new(w, h, 3);
        for k in 0..w * h {
            let (sx, sy) = if flat {
                (0.3, -0.2)
            } else {
                (
                    1.4 * hash(2 * k as u64) - 0.7,
                    1.4 * hash(2 * k as u64 + 1) - 0.7,
                )
            };
            let l = (sx * sx + sy * sy + 1.0f64).sqrt();
            let n = [-sx / l, -sy / l, 1.0 / l];
            for c in 0..3 {
                img.data[3 * k + c] = (0.5 * (n[c] + 1.0)) as f32;
            }
        }
        img
    }

    /// An ORM chain (R occlusion, G roughness, B metallic): level 0 random, the levels below
    /// plain box means.
    fn orm_chain(w: usize, h: usize) -> Vec<Image> {
        let mut l0 = Image::new(w, h, 3);
        for (i, v) in l0.data.iter_mut().enumerate() {
            *v = (0.1 + 0.8 * hash(1000 + i as u64)) as f32;
        }
        let mut levels = vec![l0];
        while levels.len() < level_count(w, h) {
            let last = levels.last().unwrap();
            let (next, _) = crate::resample::box_reduce(last, &vec![1.0; last.texels()]);
            levels.push(next);
        }
        levels
    }

    /// Surface areas per texel: varying, with an empty band (no surface) in the middle rows.
    fn areas(w: usize, h: usize) -> Vec<f64> {
        (0..w * h)
            .map(|k| {
                let y = k / w;
                if y >= h / 3 && y < h / 2 {
                    0.0
                } else {
                    0.2 + hash(5000 + k as u64)
                }
            })
            .collect()
    }

    fn absorbed(
        normal: &Image,
        areas: &[f64],
        chain: &[Image],
        model: VarianceModel,
    ) -> Vec<Image> {
        let (w, h) = (chain[0].width, chain[0].height);
        let n = decode_normals(normal, 1.0).unwrap();
        let field = NormalField::paired(&n, areas, (w, h));
        let stats = FootprintStats::new(&field, Edges::both(EdgeMode::Repeat));
        let mut out = chain.to_vec();
        stats.absorb(&mut out, 1, model).unwrap();
        out
    }

    #[test]
    fn overlaps_are_exact_and_sum_to_one() {
        assert_eq!(
            overlaps(4, 2),
            vec![
                vec![(0, 1.0)],
                vec![(0, 1.0)],
                vec![(1, 1.0)],
                vec![(1, 1.0)]
            ]
        );
        assert_eq!(
            overlaps(2, 4),
            vec![vec![(0, 0.5), (1, 0.5)], vec![(2, 0.5), (3, 0.5)]]
        );
        for (a, b) in [(3, 5), (5, 3), (7, 7), (1, 4), (6, 4)] {
            for list in overlaps(a, b) {
                let s: f64 = list.iter().map(|x| x.1).sum();
                assert!((s - 1.0).abs() < 1e-12, "{a} {b} {list:?}");
            }
        }
    }

    #[test]
    fn models_agree_for_small_variance_up_to_their_constants() {
        let a2 = 0.01;
        let r = 1.0 - 1e-4;
        let d = |m: VarianceModel| m.widen(a2, r, 2e-4) - a2;
        assert!((d(VarianceModel::Vmf) / 1e-4 - 1.0).abs() < 1e-3);
        assert!((d(VarianceModel::VmfHalf) / 0.5e-4 - 1.0).abs() < 1e-3);
        assert!((d(VarianceModel::Toksvig) / 2e-4 - 1.0).abs() < 0.05);
        assert!((d(VarianceModel::Slope) / 2e-4 - 1.0).abs() < 1e-9);
        for m in VarianceModel::ALL {
            assert_eq!(m.widen(a2, 1.0, 0.0), a2);
            assert_eq!(m.widen(0.3, 0.0, 10.0), 1.0);
            assert_eq!(m.name().parse::<VarianceModel>(), Ok(m));
        }
    }

    #[test]
    fn a_flat_normal_map_changes_nothing_at_any_level() {
        for (w, h) in [(32, 32), (24, 10), (7, 5)] {
            let chain = orm_chain(w, h);
            for model in VarianceModel::ALL {
                let out = absorbed(
                    &normal_map(2 * w, 2 * h, true),
                    &areas(2 * w, 2 * h),
                    &chain,
                    model,
                );
                assert_eq!(out, chain, "{w}x{h} {model}");
                let out = absorbed(&normal_map(w, h, true), &areas(w, h), &chain, model);
                assert_eq!(out, chain, "{w}x{h} {model}, same size");
            }
        }
    }

    #[test]
    fn bumps_raise_roughness_with_level_and_touch_only_g_of_levels_1_and_up() {
        let (w, h) = (64, 48);
        let mut chain = orm_chain(w, h);
        // One glossy roughness everywhere, so the means are comparable across levels.
        for l in &mut chain {
            l.data.chunks_exact_mut(3).for_each(|t| t[1] = 0.25);
        }
        for model in VarianceModel::ALL {
            let out = absorbed(&normal_map(w, h, false), &areas(w, h), &chain, model);
            assert_eq!(out[0], chain[0], "{model}: level 0 unchanged");
            let mut last = 0.25f64;
            for (l, (a, b)) in out.iter().zip(&chain).enumerate().skip(1) {
                for (ta, tb) in a.data.chunks_exact(3).zip(b.data.chunks_exact(3)) {
                    assert_eq!((ta[0], ta[2]), (tb[0], tb[2]), "{model}: R and B unchanged");
                    assert!(ta[1] >= tb[1], "{model}: roughness only grows");
                }
                let mean =
                    a.data.chunks_exact(3).map(|t| t[1] as f64).sum::<f64>() / a.texels() as f64;
                // Random bumps: the footprint's variance grows fast over the first levels, then
                // saturates (it never falls).
                let step = if l <= 3 { 1e-3 } else { -1e-6 };
                assert!(
                    mean > last + step,
                    "{model}: level {l} mean {mean} after {last}"
                );
                assert!(mean <= 1.0);
                last = mean;
            }
        }
    }

    #[test]
    fn empty_space_never_contributes() {
        // Normals of texels without surface changed wildly: the used footprints' statistics
        // (and so their roughness) stay as they were.
        let (w, h) = (32, 32);
        let a = areas(w, h);
        let smooth = normal_map(w, h, true);
        let mut mixed = smooth.clone();
        let wild = normal_map(w, h, false);
        for k in 0..w * h {
            if a[k] == 0.0 {
                mixed.data[3 * k..3 * k + 3].copy_from_slice(&wild.data[3 * k..3 * k + 3]);
            }
        }
        let chain = orm_chain(w, h);
        assert_eq!(absorbed(&mixed, &a, &chain, VarianceModel::Vmf), chain);
    }

    #[test]
    fn sizes_are_paired_through_the_surface() {
        // A normal map at twice the roughness texture's size whose 2x2 blocks are one normal:
        // the same statistics as that normal map at the roughness texture's size.
        let (w, h) = (16, 12);
        let small = normal_map(w, h, false);
        let mut big = Image::new(2 * w, 2 * h, 3);
        let mut big_areas = vec![0.0; 4 * w * h];
        let small_areas = areas(w, h);
        for y in 0..2 * h {
            for x in 0..2 * w {
                big.texel_mut(x, y)
                    .copy_from_slice(small.texel(x / 2, y / 2));
                big_areas[y * 2 * w + x] = small_areas[(y / 2) * w + x / 2] / 4.0;
            }
        }
        let e = Edges::both(EdgeMode::Clamp);
        let f_small =
            NormalField::paired(&decode_normals(&small, 1.0).unwrap(), &small_areas, (w, h));
        let f_big = NormalField::paired(&decode_normals(&big, 1.0).unwrap(), &big_areas, (w, h));
        for (a, b) in f_small.areas.iter().zip(&f_big.areas) {
            assert!((a - b).abs() < 1e-12);
        }
        let (s, b) = (
            FootprintStats::new(&f_small, e),
            FootprintStats::new(&f_big, e),
        );
        for (ls, lb) in s.levels.iter().zip(&b.levels) {
            for (x, y) in ls.data.iter().zip(&lb.data) {
                assert!((x - y).abs() < 1e-5, "{x} {y}");
            }
        }
        // A finer roughness texture than the normal map pairs too (each normal texel spread
        // over the roughness texels it covers).
        let f = NormalField::paired(
            &decode_normals(&small, 1.0).unwrap(),
            &big_areas,
            (2 * w, 2 * h),
        );
        assert_eq!((f.width(), f.height()), (2 * w, 2 * h));
    }

    #[test]
    fn byte_identical_for_any_thread_count() {
        let (w, h) = (40, 28);
        let chain = orm_chain(w, h);
        let nm = normal_map(2 * w + 3, 2 * h - 1, false);
        let a = areas(2 * w + 3, 2 * h - 1);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| absorbed(&nm, &a, &chain, VarianceModel::Vmf))
        };
        let one = run(1);
        assert_ne!(one, chain);
        for t in [2, 3, 5] {
            let other = run(t);
            let bits = |v: &Vec<Image>| {
                v.iter()
                    .flat_map(|l| l.data.iter().map(|x| x.to_bits()))
                    .collect::<Vec<u32>>()
            };
            assert_eq!(bits(&one), bits(&other), "{t} threads");
        }
    }
}
