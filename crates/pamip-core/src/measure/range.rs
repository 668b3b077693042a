//! The local range of level 0 under a texel's hat: what "no overshoot" means (issue 19).
//!
//! Texel `j` of level `l` is shown through its bilinear hat, whose support is the `2 x 2`
//! texels of level `l` around its centre: `[j - 1/2, j + 3/2)` in level-`l` texel units along
//! each axis, `[(j - 1/2) s, (j + 3/2) s)` in level-0 texels with `s = W / W_l` (for
//! power-of-two sizes the `2^(l+1)` level-0 texels from `j 2^l - 2^(l-1)`). Its **local range**
//! is the minimum and maximum, per channel, of the level-0 texels that overlap that support
//! and carry surface (`a_k > 0`, as `pam-box` weighs them), indices wrapped, mirrored or
//! clamped by the edge modes. A texel whose support holds no such texel has no range: the
//! surface never reaches it through level 0.
//!
//! This is the anti-ringing clamp of image resamplers (libplacebo's and mpv's "antiring"), as a
//! property of a level: any filter with non-negative weights over the surface under the hat
//! (`box`, `pam-box`, `pam-tent`, footprint means) stays inside it, and `pam-render` keeps it
//! as the bounds of its solve (`crate::method::least_squares`). The evaluation measures how
//! far each method's levels leave it (`pamip eval`, the corpus's overshoot table).

use rayon::prelude::*;

use crate::edge::{EdgeMode, Edges};
use crate::image::{level_size, Image};

/// Per texel of one level: the local range of level 0 (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalRange {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// Per texel and channel (interleaved): the minimum and maximum. Texels without a range
    /// hold `+inf` and `-inf`.
    pub lo: Vec<f32>,
    pub hi: Vec<f32>,
    /// Per texel: whether some level-0 texel with surface lies under its hat.
    pub used: Vec<bool>,
}

/// The level-0 index interval `[a, b)` (before the edge mode) under the hat of each of `nl`
/// texels along an axis of `n0` level-0 texels.
fn intervals(n0: usize, nl: usize) -> Vec<(i64, i64)> {
    let s = n0 as f64 / nl as f64;
    (0..nl)
        .map(|j| {
            let a = ((j as f64 - 0.5) * s).floor() as i64;
            let b = ((j as f64 + 1.5) * s).ceil() as i64;
            // A window longer than the axis (or one period of a mirror) holds every texel.
            let b = b.min(a + 2 * n0 as i64);
            (a, b)
        })
        .collect()
}

/// The indices of `[a, b)` under `mode`, each level-0 texel once at most when the window
/// covers the axis (min and max do not care about repeats, only the cost does).
fn indices(mode: EdgeMode, (a, b): (i64, i64), n0: usize) -> Vec<usize> {
    // A repeat window of a whole period, or a mirror window of a whole (doubled) period.
    let period = match mode {
        EdgeMode::Repeat => n0 as i64,
        EdgeMode::Mirror => 2 * n0 as i64,
        EdgeMode::Clamp => i64::MAX,
    };
    if b - a >= period {
        return (0..n0).collect();
    }
    let mut v: Vec<usize> = (a..b).map(|i| mode.index(i, n0)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The local range of every texel of level `l` of `level0`'s chain (`areas`: the surface each
/// level-0 texel carries, row-major; `edges`: the texture's edge modes).
pub fn local_range(level0: &Image, areas: &[f64], edges: Edges, l: usize) -> LocalRange {
    let (w, h, ch) = (level0.width, level0.height, level0.channels);
    let (lw, lh) = level_size(w, h, l);
    let xs: Vec<Vec<usize>> = intervals(w, lw)
        .into_iter()
        .map(|iv| indices(edges.u, iv, w))
        .collect();
    let ys: Vec<Vec<usize>> = intervals(h, lh)
        .into_iter()
        .map(|iv| indices(edges.v, iv, h))
        .collect();
    // Rows first: per level-0 row and level-l column, the range of the used texels.
    let mut rlo = vec![f32::INFINITY; h * lw * ch];
    let mut rhi = vec![f32::NEG_INFINITY; h * lw * ch];
    rlo.par_chunks_mut(lw * ch)
        .zip(rhi.par_chunks_mut(lw * ch))
        .enumerate()
        .for_each(|(y, (lo, hi))| {
            for (j, xs) in xs.iter().enumerate() {
                let (lo, hi) = (&mut lo[j * ch..(j + 1) * ch], &mut hi[j * ch..(j + 1) * ch]);
                for &x in xs {
                    if areas[y * w + x] > 0.0 {
                        for (k, &v) in level0.texel(x, y).iter().enumerate() {
                            lo[k] = lo[k].min(v);
                            hi[k] = hi[k].max(v);
                        }
                    }
                }
            }
        });
    // Then the columns.
    let mut lo = vec![f32::INFINITY; lw * lh * ch];
    let mut hi = vec![f32::NEG_INFINITY; lw * lh * ch];
    lo.par_chunks_mut(lw * ch)
        .zip(hi.par_chunks_mut(lw * ch))
        .enumerate()
        .for_each(|(i, (lo, hi))| {
            for &y in &ys[i] {
                let (rl, rh) = (
                    &rlo[y * lw * ch..(y + 1) * lw * ch],
                    &rhi[y * lw * ch..(y + 1) * lw * ch],
                );
                for t in 0..lw * ch {
                    lo[t] = lo[t].min(rl[t]);
                    hi[t] = hi[t].max(rh[t]);
                }
            }
        });
    let used = lo.chunks(ch).map(|t| t[0].is_finite()).collect();
    LocalRange {
        width: lw,
        height: lh,
        channels: ch,
        lo,
        hi,
        used,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> Image {
        let mut img = Image::new(w, h, 2);
        for y in 0..h {
            for x in 0..w {
                let t = img.texel_mut(x, y);
                t[0] = ((x * 7 + y * 13) % 17) as f32;
                t[1] = -(((x * 3 + y * 5) % 11) as f32);
            }
        }
        img
    }

    /// The range equals the brute-force min and max over the used level-0 texels whose squares
    /// meet the hat's support, in every edge mode, power-of-two and odd sizes.
    #[test]
    fn matches_brute_force() {
        for (w, h) in [(16, 8), (13, 7), (5, 9)] {
            let img = ramp(w, h);
            let areas: Vec<f64> = (0..w * h)
                .map(|k| if k % 5 == 2 { 0.0 } else { 1.0 })
                .collect();
            for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
                let edges = Edges::both(mode);
                for l in 1..crate::image::level_count(w, h) {
                    let r = local_range(&img, &areas, edges, l);
                    let (lw, lh) = level_size(w, h, l);
                    let (sx, sy) = (w as f64 / lw as f64, h as f64 / lh as f64);
                    for j in 0..lh {
                        for i in 0..lw {
                            let mut lo = [f32::INFINITY; 2];
                            let mut hi = [f32::NEG_INFINITY; 2];
                            // Level-0 texels whose square meets the open support.
                            let (x0, x1) = ((i as f64 - 0.5) * sx, (i as f64 + 1.5) * sx);
                            let (y0, y1) = ((j as f64 - 0.5) * sy, (j as f64 + 1.5) * sy);
                            for y in (y0.floor() as i64)..(y1.ceil() as i64) {
                                for x in (x0.floor() as i64)..(x1.ceil() as i64) {
                                    let (px, py) = (mode.index(x, w), mode.index(y, h));
                                    if areas[py * w + px] > 0.0 {
                                        for k in 0..2 {
                                            let v = img.texel(px, py)[k];
                                            lo[k] = lo[k].min(v);
                                            hi[k] = hi[k].max(v);
                                        }
                                    }
                                }
                            }
                            let t = (j * lw + i) * 2;
                            assert_eq!(&r.lo[t..t + 2], &lo, "{w}x{h} {mode:?} l{l} ({i},{j})");
                            assert_eq!(&r.hi[t..t + 2], &hi, "{w}x{h} {mode:?} l{l} ({i},{j})");
                            assert_eq!(r.used[j * lw + i], lo[0].is_finite());
                        }
                    }
                }
            }
        }
    }
}
