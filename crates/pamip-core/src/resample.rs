//! Resampling, the bottom layer of the chain's image operations (resampling -> [`crate::fill`]
//! -> [`crate::gutter`]): the weighted box reduction behind `box`, `box-ignore`, `pam-box` and
//! push-pull, and the separable kernels of the `tent`, `lanczos3` and `kaiser` baselines
//! (docs/design.md section 3).
//!
//! Working values are `f32` interleaved [`Image`]s; every sum is accumulated in `f64`. Outputs with
//! at least [`PAR_ROWS`] rows are computed in parallel over rows; each output texel is always
//! computed by the same sequence of operations, so the parallel result is bit-identical to the
//! serial one.

use rayon::prelude::*;

use crate::edge::{EdgeMode, Edges};
use crate::image::{level_size, Image};

/// Outputs with at least this many rows are computed in parallel over rows.
pub const PAR_ROWS: usize = 64;

/// One tap of a 1-D filter: a source index and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tap {
    index: usize,
    weight: f64,
}

/// The taps of every destination index along one axis.
type Table = Vec<Vec<Tap>>;

/// Runs `f(row_index, row)` over the rows of `data` (each `row_len` long), in parallel when there
/// are at least [`PAR_ROWS`] rows.
pub(crate) fn for_each_row<T: Send>(
    data: &mut [T],
    row_len: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    if row_len == 0 {
        return;
    }
    let rows = data.len() / row_len;
    if rows >= PAR_ROWS {
        data.par_chunks_mut(row_len)
            .enumerate()
            .for_each(|(y, row)| f(y, row));
    } else {
        data.chunks_mut(row_len)
            .enumerate()
            .for_each(|(y, row)| f(y, row));
    }
}

/// [`for_each_row`] over two row-aligned buffers at once (a level's texels and its weights).
fn for_each_row_pair<T: Send, U: Send>(
    data: &mut [T],
    row_len: usize,
    other: &mut [U],
    other_len: usize,
    f: impl Fn(usize, &mut [T], &mut [U]) + Sync,
) {
    if row_len == 0 || other_len == 0 {
        return;
    }
    if data.len() / row_len >= PAR_ROWS {
        data.par_chunks_mut(row_len)
            .zip(other.par_chunks_mut(other_len))
            .enumerate()
            .for_each(|(y, (d, o))| f(y, d, o));
    } else {
        data.chunks_mut(row_len)
            .zip(other.chunks_mut(other_len))
            .enumerate()
            .for_each(|(y, (d, o))| f(y, d, o));
    }
}

/// Exact overlap of source texel `k` (interval `[k, k+1]`) with the footprint
/// `[K n/m, (K+1) n/m]` of destination texel `K`, for every `K < m`. Computed in integers (units
/// of `1/m` source texels) and divided once, so the weights are exact ratios.
fn box_table(n: usize, m: usize) -> Table {
    (0..m)
        .map(|big_k| {
            // Footprint in units of 1/m: [K n, (K+1) n]; source texel k is [k m, (k+1) m].
            let a = big_k * n;
            let b = (big_k + 1) * n;
            let first = a / m;
            let last = b.div_ceil(m).min(n);
            (first..last)
                .filter_map(|k| {
                    let lo = (k * m).max(a);
                    let hi = ((k + 1) * m).min(b);
                    (hi > lo).then(|| Tap {
                        index: k,
                        weight: (hi - lo) as f64 / m as f64,
                    })
                })
                .collect()
        })
        .collect()
}

/// The next level of a weighted box filter (docs/design.md section 3, `box`, `box-ignore`, `pam-box`).
///
/// The result is `level_size(w, h, 1)`. Texel `K` of the next level covers `[K w/w', (K+1) w/w']`
/// of `prev` in x (the same in y); previous texel `k` enters with weight
/// `overlap_x * overlap_y * weights[k]`, the overlaps being exact interval lengths (for even sizes
/// the plain 2x2 mean, for odd sizes fractional area weights; a dimension that is already 1 is not
/// reduced). Each texel is `sum w_k c_k / sum w_k` and the returned weight is `sum w_k`. Where that
/// sum is zero the texel takes the unweighted box value and its weight is 0 (unused: callers fill
/// it from the used ones).
///
/// `weights` holds one non-negative weight per texel of `prev`, row-major.
pub fn box_reduce(prev: &Image, weights: &[f64]) -> (Image, Vec<f64>) {
    let (w, h) = (prev.width, prev.height);
    assert_eq!(weights.len(), w * h, "box_reduce: one weight per texel");
    if w % 2 == 0 && h % 2 == 0 {
        box_reduce_even(prev, weights)
    } else {
        box_reduce_general(prev, weights)
    }
}

fn box_reduce_general(prev: &Image, weights: &[f64]) -> (Image, Vec<f64>) {
    let (w, h, ch) = (prev.width, prev.height, prev.channels);
    let (w2, h2) = level_size(w, h, 1);
    let xt = box_table(w, w2);
    let yt = box_table(h, h2);
    let mut out = Image::new(w2, h2, ch);
    let mut out_w = vec![0.0f64; w2 * h2];

    let row = |y2: usize, data: &mut [f32], wrow: &mut [f64]| {
        let mut acc = vec![0.0f64; ch];
        let mut plain = vec![0.0f64; ch];
        for x2 in 0..w2 {
            acc.iter_mut().for_each(|a| *a = 0.0);
            plain.iter_mut().for_each(|a| *a = 0.0);
            let mut wsum = 0.0f64;
            let mut osum = 0.0f64;
            for ty in &yt[y2] {
                for tx in &xt[x2] {
                    let o = tx.weight * ty.weight;
                    let k = ty.index * w + tx.index;
                    let wk = o * weights[k];
                    wsum += wk;
                    osum += o;
                    let src = &prev.data[k * ch..(k + 1) * ch];
                    for c in 0..ch {
                        let v = src[c] as f64;
                        acc[c] += wk * v;
                        plain[c] += o * v;
                    }
                }
            }
            let dst = &mut data[x2 * ch..(x2 + 1) * ch];
            if wsum > 0.0 {
                for c in 0..ch {
                    dst[c] = (acc[c] / wsum) as f32;
                }
                wrow[x2] = wsum;
            } else {
                for c in 0..ch {
                    dst[c] = (plain[c] / osum) as f32;
                }
                wrow[x2] = 0.0;
            }
        }
    };

    for_each_row_pair(&mut out.data, w2 * ch, &mut out_w, w2, row);
    (out, out_w)
}

/// [`box_reduce`] for even sizes: every texel of the next level is a 2x2 block (the common case,
/// kept free of tap tables).
fn box_reduce_even(prev: &Image, weights: &[f64]) -> (Image, Vec<f64>) {
    match prev.channels {
        1 => box_reduce_even_n::<1>(prev, weights),
        2 => box_reduce_even_n::<2>(prev, weights),
        3 => box_reduce_even_n::<3>(prev, weights),
        4 => box_reduce_even_n::<4>(prev, weights),
        _ => box_reduce_general(prev, weights),
    }
}

fn box_reduce_even_n<const CH: usize>(prev: &Image, weights: &[f64]) -> (Image, Vec<f64>) {
    let w = prev.width;
    let (w2, h2) = (w / 2, prev.height / 2);
    let mut out = Image::new(w2, h2, CH);
    let mut out_w = vec![0.0f64; w2 * h2];
    let row = |y2: usize, data: &mut [f32], wrow: &mut [f64]| {
        let (r0, r1) = (2 * y2 * w, (2 * y2 + 1) * w);
        for (x2, (dst, wo)) in data.chunks_exact_mut(CH).zip(wrow.iter_mut()).enumerate() {
            let k = [r0 + 2 * x2, r0 + 2 * x2 + 1, r1 + 2 * x2, r1 + 2 * x2 + 1];
            let mut wsum = 0.0;
            let mut acc = [0.0f64; CH];
            let mut plain = [0.0f64; CH];
            for k in k {
                let wk = weights[k];
                wsum += wk;
                let src = &prev.data[k * CH..k * CH + CH];
                for c in 0..CH {
                    let v = src[c] as f64;
                    acc[c] += wk * v;
                    plain[c] += v;
                }
            }
            // The tap weights of an even reduction are 1 each (as in the general path).
            if wsum > 0.0 {
                for c in 0..CH {
                    dst[c] = (acc[c] / wsum) as f32;
                }
                *wo = wsum;
            } else {
                for c in 0..CH {
                    dst[c] = (plain[c] / 4.0) as f32;
                }
                *wo = 0.0;
            }
        }
    };
    for_each_row_pair(&mut out.data, w2 * CH, &mut out_w, w2, row);
    (out, out_w)
}

/// `hat(d) = max(0, 1 - |d|)`.
fn tent_kernel(d: f64) -> f64 {
    (1.0 - d.abs()).max(0.0)
}

fn sinc(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        let p = std::f64::consts::PI * x;
        p.sin() / p
    }
}

/// Lanczos with `a = 3`: `sinc(d) sinc(d/3)` for `|d| < 3`.
fn lanczos3_kernel(d: f64) -> f64 {
    if d.abs() < 3.0 {
        sinc(d) * sinc(d / 3.0)
    } else {
        0.0
    }
}

/// Radius of `kaiser` in destination texels: basisu's `KAISER_SUPPORT`.
pub const KAISER_SUPPORT: f64 = 3.0;

/// The Kaiser window's `alpha` as basisu's `kaiser_filter` computes it, from a stopband
/// attenuation of 40 dB: `(0.58417 (A - 20.96))^0.4 + 0.07886 (A - 20.96)` with `A = 40`,
/// `A - 20.96` taken in `f32` and the result rounded to `f32` as there (about 4.1226).
pub fn kaiser_alpha() -> f64 {
    let d = f64::from(40.0f32 - 20.96f32);
    let alpha = ((0.58417 * d).ln() * 0.4).exp() + 0.07886 * d;
    f64::from(alpha as f32)
}

/// The modified Bessel function of the first kind, order 0: its power series, summed until a
/// term falls below `1e-16` of the sum (basisu's `bessel0`).
fn bessel0(x: f64) -> f64 {
    let (xh, mut sum, mut pow, mut k) = (0.5 * x, 1.0f64, 1.0f64, 0u32);
    loop {
        k += 1;
        pow *= xh / f64::from(k);
        let ds = pow * pow;
        sum += ds;
        if ds <= sum * 1e-16 {
            return sum;
        }
    }
}

/// basisu's `kaiser_filter`: `sinc(d) I0(alpha sqrt(1 - (d/3)^2)) / I0(alpha)` for `|d| < 3`,
/// values below `1.25e-5` in magnitude set to 0 (its `clean`).
fn kaiser_kernel(d: f64) -> f64 {
    let t = d.abs();
    if t >= KAISER_SUPPORT {
        return 0.0;
    }
    let alpha = kaiser_alpha();
    let ratio = t / KAISER_SUPPORT;
    let w = sinc(t) * bessel0(alpha * (1.0 - ratio * ratio).sqrt()) / bessel0(alpha);
    if w.abs() < 1.25e-5 {
        0.0
    } else {
        w
    }
}

/// Taps of a separable kernel from `n` source texels to `m` destination texels along one axis:
/// destination `i` is centred at `x_c = (i + 1/2) s` with `s = n/m`; source `j` (centre `j + 1/2`)
/// gets `kernel((j + 1/2 - x_c)/s)`, `radius` in destination texels. Weights are normalised to sum
/// 1; indices outside `0..n` are mapped by `mode`. Equal sizes give the identity.
fn kernel_table(n: usize, m: usize, mode: EdgeMode, kernel: fn(f64) -> f64, radius: f64) -> Table {
    if n == m {
        return (0..m)
            .map(|i| {
                vec![Tap {
                    index: i,
                    weight: 1.0,
                }]
            })
            .collect();
    }
    let s = n as f64 / m as f64;
    (0..m)
        .map(|i| {
            let xc = (i as f64 + 0.5) * s;
            let lo = (xc - radius * s - 0.5).floor() as i64;
            let hi = (xc + radius * s - 0.5).ceil() as i64;
            let mut taps: Vec<Tap> = (lo..=hi)
                .filter_map(|j| {
                    let wt = kernel((j as f64 + 0.5 - xc) / s);
                    (wt != 0.0).then(|| Tap {
                        index: mode.index(j, n),
                        weight: wt,
                    })
                })
                .collect();
            let sum: f64 = taps.iter().map(|t| t.weight).sum();
            if sum.abs() > 1e-12 {
                taps.iter_mut().for_each(|t| t.weight /= sum);
            } else {
                // Degenerate (only for magnification far below one source texel): nearest texel.
                taps = vec![Tap {
                    index: mode.index(xc.floor() as i64, n),
                    weight: 1.0,
                }];
            }
            taps
        })
        .collect()
}

/// Applies separable per-axis tables to `src`, producing a `w x h` image. Per output row: the
/// vertical taps combine whole source rows into an `f64` row, then the horizontal taps.
fn apply_separable(src: &Image, w: usize, h: usize, xt: &Table, yt: &Table) -> Image {
    let (sw, ch) = (src.width, src.channels);
    let mut out = Image::new(w, h, ch);
    for_each_row(&mut out.data, w * ch, |y, row| {
        let mut line = vec![0.0f64; sw * ch];
        for ty in &yt[y] {
            let s = &src.data[ty.index * sw * ch..(ty.index + 1) * sw * ch];
            for (l, v) in line.iter_mut().zip(s) {
                *l += ty.weight * *v as f64;
            }
        }
        let mut acc = vec![0.0f64; ch];
        for (x, dst) in row.chunks_mut(ch).enumerate() {
            acc.iter_mut().for_each(|a| *a = 0.0);
            for tx in &xt[x] {
                let l = &line[tx.index * ch..(tx.index + 1) * ch];
                for c in 0..ch {
                    acc[c] += tx.weight * l[c];
                }
            }
            for c in 0..ch {
                dst[c] = acc[c] as f32;
            }
        }
    });
    out
}

fn kernel_level(
    level0: &Image,
    w: usize,
    h: usize,
    edges: Edges,
    kernel: fn(f64) -> f64,
    radius: f64,
) -> Image {
    assert!(w > 0 && h > 0, "destination size must be positive");
    let xt = kernel_table(level0.width, w, edges.u, kernel, radius);
    let yt = kernel_table(level0.height, h, edges.v, kernel, radius);
    apply_separable(level0, w, h, &xt, &yt)
}

/// A `w x h` level computed from level 0 with the tent kernel, radius one destination texel
/// (docs/design.md section 3, `tent`). Taps outside the image follow `edges`.
pub fn tent_level(level0: &Image, w: usize, h: usize, edges: Edges) -> Image {
    kernel_level(level0, w, h, edges, tent_kernel, 1.0)
}

/// A `w x h` level computed from level 0 with Lanczos `a = 3`, radius three destination texels
/// (docs/design.md section 3, `lanczos3`). Taps outside the image follow `edges`.
pub fn lanczos3_level(level0: &Image, w: usize, h: usize, edges: Edges) -> Image {
    kernel_level(level0, w, h, edges, lanczos3_kernel, 3.0)
}

/// The next level of `kaiser` (docs/design.md section 3): `prev` resampled to `w x h` by basisu's
/// Kaiser kernel, [`KAISER_SUPPORT`] destination texels wide, weights normalised to sum to 1,
/// taps outside the image by `edges`. basisu's resampler places the taps exactly as
/// `kernel_table` does (destination centre `(i + 1/2) n/m` in source texels).
pub fn kaiser_level(prev: &Image, w: usize, h: usize, edges: Edges) -> Image {
    kernel_level(prev, w, h, edges, kaiser_kernel, KAISER_SUPPORT)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SIZES: [(usize, usize); 6] = [(7, 5), (16, 16), (1, 8), (8, 1), (13, 2), (200, 130)];

    fn hash(x: usize, y: usize, c: usize) -> f32 {
        let mut h = (x as u32).wrapping_mul(0x9E37_79B1)
            ^ (y as u32).wrapping_mul(0x85EB_CA77)
            ^ (c as u32).wrapping_mul(0xC2B2_AE3D);
        h ^= h >> 15;
        h = h.wrapping_mul(0x2C1B_3C6D);
        h ^= h >> 12;
        (h & 0xFFFF) as f32 / 65535.0
    }

    fn noise(w: usize, h: usize, ch: usize) -> Image {
        Image::from_fn(w, h, ch, |x, y, t| {
            for (c, v) in t.iter_mut().enumerate() {
                *v = hash(x, y, c);
            }
        })
    }

    fn assert_const(im: &Image, value: &[f32], tol: f32) {
        for t in im.data.chunks(im.channels) {
            for (a, b) in t.iter().zip(value) {
                assert!((a - b).abs() <= tol, "{a} vs {b}");
            }
        }
    }

    fn mirror_x(im: &Image) -> Image {
        let mut out = im.clone();
        for y in 0..im.height {
            for x in 0..im.width {
                out.texel_mut(im.width - 1 - x, y)
                    .copy_from_slice(im.texel(x, y));
            }
        }
        out
    }

    fn mirror_y(im: &Image) -> Image {
        let mut out = im.clone();
        for y in 0..im.height {
            for x in 0..im.width {
                out.texel_mut(x, im.height - 1 - y)
                    .copy_from_slice(im.texel(x, y));
            }
        }
        out
    }

    #[test]
    fn constant_stays_constant() {
        let value = [0.3f32, 0.7, 0.123_456];
        for &(w, h) in &SIZES {
            let im = Image::filled(w, h, &value);
            let (b, bw) = box_reduce(&im, &vec![1.0; w * h]);
            assert_eq!((b.width, b.height), level_size(w, h, 1));
            assert_const(&b, &value, 1e-6);
            assert!(bw.iter().all(|&x| x > 0.0));
            // Arbitrary positive weights: still constant.
            let wts: Vec<f64> = (0..w * h).map(|k| 0.1 + (k % 7) as f64).collect();
            assert_const(&box_reduce(&im, &wts).0, &value, 1e-6);
            for mode in EdgeMode::ALL {
                let e = Edges::both(mode);
                for l in 1..4 {
                    let (dw, dh) = level_size(w, h, l);
                    assert_const(&tent_level(&im, dw, dh, e), &value, 1e-6);
                    assert_const(&lanczos3_level(&im, dw, dh, e), &value, 1e-6);
                    assert_const(&kaiser_level(&im, dw, dh, e), &value, 1e-6);
                }
            }
        }
    }

    #[test]
    fn box_power_of_two_is_2x2_mean() {
        let im = noise(16, 8, 2);
        let (b, wts) = box_reduce(&im, &vec![1.0; 16 * 8]);
        assert_eq!((b.width, b.height), (8, 4));
        for y in 0..4 {
            for x in 0..8 {
                for c in 0..2 {
                    let m = (im.texel(2 * x, 2 * y)[c] as f64
                        + im.texel(2 * x + 1, 2 * y)[c] as f64
                        + im.texel(2 * x, 2 * y + 1)[c] as f64
                        + im.texel(2 * x + 1, 2 * y + 1)[c] as f64)
                        / 4.0;
                    assert_eq!(b.texel(x, y)[c], m as f32);
                }
                assert_eq!(wts[y * 8 + x], 4.0);
            }
        }
    }

    #[test]
    fn box_odd_uses_exact_overlap() {
        // 3 x 1 -> 1 x 1: footprint [0, 3], weights 1 each; 5 x 1 -> 2 x 1: [0, 2.5], [2.5, 5].
        let mut im = Image::new(5, 1, 1);
        im.data.copy_from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let (b, w) = box_reduce(&im, &[1.0; 5]);
        assert_eq!((b.width, b.height), (2, 1));
        assert!((b.data[0] - (1.0 + 2.0 + 1.5) / 2.5).abs() < 1e-6);
        assert!((b.data[1] - (1.5 + 4.0 + 5.0) / 2.5).abs() < 1e-6);
        assert_eq!(w, vec![2.5, 2.5]);
        // 1-wide dimension is not reduced.
        let col = noise(1, 6, 1);
        let (b, _) = box_reduce(&col, &[1.0; 6]);
        assert_eq!((b.width, b.height), (1, 3));
        assert!((b.data[0] - (col.data[0] + col.data[1]) / 2.0).abs() < 1e-6);
    }

    #[test]
    fn box_zero_weight_is_ignored() {
        let mut im = Image::filled(4, 4, &[0.5]);
        *im.texel_mut(1, 0).first_mut().unwrap() = 100.0;
        let mut wts = vec![1.0; 16];
        wts[1] = 0.0;
        let (b, bw) = box_reduce(&im, &wts);
        assert_eq!(b.texel(0, 0)[0], 0.5);
        assert_eq!(bw[0], 3.0);
        // All weights zero: plain box value, weight 0.
        let (b, bw) = box_reduce(&im, &[0.0; 16]);
        assert!((b.texel(0, 0)[0] - (100.0 + 1.5) / 4.0).abs() < 1e-5);
        assert!(bw.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn box_weights_are_surface_weights() {
        let mut im = Image::new(2, 2, 1);
        im.data.copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
        let (b, bw) = box_reduce(&im, &[3.0, 1.0, 0.0, 0.0]);
        assert!((b.data[0] - 0.75).abs() < 1e-7);
        assert_eq!(bw[0], 4.0);
    }

    #[test]
    fn lanczos_reproduces_linear_ramp() {
        // f(x, y) = 0.01 (x + 1/2) + 0.02 (y + 1/2); interior destination texels (taps inside the
        // image) reproduce f at their centre.
        let (w, h) = (64, 48);
        let im = Image::from_fn(w, h, 1, |x, y, t| {
            t[0] = 0.01 * (x as f32 + 0.5) + 0.02 * (y as f32 + 0.5)
        });
        for l in 1..3 {
            let (dw, dh) = level_size(w, h, l);
            let s = (w / dw) as f64;
            let out = lanczos3_level(&im, dw, dh, Edges::both(EdgeMode::Repeat));
            let margin = 3;
            for y in margin..dh - margin {
                for x in margin..dw - margin {
                    let (xc, yc) = ((x as f64 + 0.5) * s, (y as f64 + 0.5) * s);
                    let want = 0.01 * xc + 0.02 * yc;
                    let got = out.texel(x, y)[0] as f64;
                    assert!((got - want).abs() < 1e-5, "({x},{y}) {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn tent_weights_power_of_two() {
        let t = kernel_table(8, 4, EdgeMode::Clamp, tent_kernel, 1.0);
        let ws: Vec<f64> = t[1].iter().map(|t| t.weight).collect();
        assert_eq!(ws, vec![0.125, 0.375, 0.375, 0.125]);
        let idx: Vec<usize> = t[0].iter().map(|t| t.index).collect();
        assert_eq!(idx, vec![0, 0, 1, 2]);
    }

    #[test]
    fn equal_size_is_a_copy() {
        let im = noise(9, 6, 3);
        for mode in EdgeMode::ALL {
            let e = Edges::both(mode);
            assert_eq!(tent_level(&im, 9, 6, e), im);
            assert_eq!(lanczos3_level(&im, 9, 6, e), im);
            assert_eq!(kaiser_level(&im, 9, 6, e), im);
            // One dimension copied: a column of a 1 x 6 image keeps its values in x.
            let col = noise(1, 6, 1);
            let out = tent_level(&col, 1, 3, e);
            assert_eq!((out.width, out.height), (1, 3));
        }
    }

    #[test]
    fn mirror_symmetry() {
        let e = Edges::both(EdgeMode::Mirror);
        for &(w, h) in &[(7usize, 5usize), (16, 16), (1, 8), (13, 2)] {
            let im = noise(w, h, 2);
            for l in 1..3 {
                let (dw, dh) = level_size(w, h, l);
                for f in [tent_level, lanczos3_level, kaiser_level] {
                    let a = f(&im, dw, dh, e);
                    let bx = f(&mirror_x(&im), dw, dh, e);
                    let by = f(&mirror_y(&im), dw, dh, e);
                    let (ax, ay) = (mirror_x(&a), mirror_y(&a));
                    for (p, q) in ax.data.iter().zip(&bx.data) {
                        assert!((p - q).abs() < 1e-6);
                    }
                    for (p, q) in ay.data.iter().zip(&by.data) {
                        assert!((p - q).abs() < 1e-6);
                    }
                }
            }
        }
    }

    #[test]
    fn parallel_matches_serial() {
        // 256 x 200 -> 128 x 100 rows (parallel); rows computed alone must agree bit for bit.
        let im = noise(256, 200, 3);
        let e = Edges::both(EdgeMode::Repeat);
        let full = lanczos3_level(&im, 128, 100, e);
        let xt = kernel_table(256, 128, e.u, lanczos3_kernel, 3.0);
        let yt = kernel_table(200, 100, e.v, lanczos3_kernel, 3.0);
        for y in [0usize, 37, 99] {
            let one = apply_separable(&im, 128, 1, &xt, &vec![yt[y].clone()]);
            assert_eq!(&full.data[y * 128 * 3..(y + 1) * 128 * 3], &one.data[..]);
        }
        let wts: Vec<f64> = (0..256 * 200).map(|k| (k % 5) as f64).collect();
        let (b, bw) = box_reduce(&im, &wts);
        // Serial reference of one texel.
        let (x2, y2) = (17usize, 70usize);
        let mut acc = [0.0f64; 3];
        let mut ws = 0.0;
        for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let k = (2 * y2 + dy) * 256 + 2 * x2 + dx;
            ws += wts[k];
            for (c, a) in acc.iter_mut().enumerate() {
                *a += wts[k] * im.data[k * 3 + c] as f64;
            }
        }
        assert_eq!(bw[y2 * 128 + x2], ws);
        for (c, a) in acc.iter().enumerate() {
            assert_eq!(b.texel(x2, y2)[c], (a / ws) as f32);
        }
    }

    #[test]
    fn kaiser_is_basisus_kernel() {
        // I0 against its tabulated values (Abramowitz & Stegun table 9.8).
        assert!((bessel0(1.0) - 1.266_065_877_752_008_4).abs() < 1e-14);
        assert!((bessel0(4.0) - 11.301_921_952_136_33).abs() < 1e-11);
        // basisu's alpha for 40 dB: (0.58417 x 19.04)^0.4 + 0.07886 x 19.04.
        assert!((kaiser_alpha() - 4.1226).abs() < 1e-4, "{}", kaiser_alpha());
        assert_eq!(kaiser_kernel(0.0), 1.0);
        // A windowed sinc: zero at the integers, symmetric, nothing at or past the support.
        for k in [1.0, 2.0, -1.0, -2.0, 3.0, 3.5, -7.0] {
            assert_eq!(kaiser_kernel(k), 0.0, "{k}");
        }
        for d in [0.25, 0.5, 1.3, 2.9] {
            assert_eq!(kaiser_kernel(d), kaiser_kernel(-d));
        }
        assert!(kaiser_kernel(0.5) > 0.5 && kaiser_kernel(1.5) < 0.0);
        // Its value at d = 0.5 from the definition: sinc(1/2) I0(a sqrt(1 - 1/36)) / I0(a).
        let a = kaiser_alpha();
        let want = (2.0 / std::f64::consts::PI) * bessel0(a * (35.0f64 / 36.0).sqrt()) / bessel0(a);
        assert!((kaiser_kernel(0.5) - want).abs() < 1e-15);
    }

    #[test]
    fn kaiser_weights_sum_to_one_for_every_size_and_edge_mode() {
        for mode in EdgeMode::ALL {
            for (n, m) in [
                (16, 8),
                (451, 225),
                (7, 3),
                (3, 1),
                (2, 1),
                (300, 150),
                (5, 2),
            ] {
                let t = kernel_table(n, m, mode, kaiser_kernel, KAISER_SUPPORT);
                assert_eq!(t.len(), m);
                for (i, taps) in t.iter().enumerate() {
                    let sum: f64 = taps.iter().map(|t| t.weight).sum();
                    assert!((sum - 1.0).abs() < 1e-12, "{n}->{m} {mode} #{i}: {sum}");
                    assert!(taps.iter().all(|t| t.index < n));
                }
            }
            // Halving: 12 taps per texel (3 destination texels = 6 source texels each side,
            // the two at exactly 3 destination texels weigh 0 and are dropped).
            let t = kernel_table(64, 32, mode, kaiser_kernel, KAISER_SUPPORT);
            assert!(t.iter().all(|taps| taps.len() == 12), "{mode}");
        }
    }

    #[test]
    fn kaiser_edges_follow_the_mode() {
        // A 1-D ramp along x: repeat wraps the far end into the first texel, clamp does not,
        // and mirror reflects the first texels back.
        let (w, h) = (16, 2);
        let im = Image::from_fn(w, h, 1, |x, _, t| t[0] = x as f32);
        // Texel 0 of the next level from the definition: taps at source centres j + 1/2 for
        // j in -6..=6 around 1, each index mapped by the mode, weights normalised.
        for mode in EdgeMode::ALL {
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for j in -6i64..=6 {
                let wt = kaiser_kernel((j as f64 + 0.5 - 1.0) / 2.0);
                num += wt * mode.index(j, w) as f64;
                den += wt;
            }
            let got = kaiser_level(&im, 8, 1, Edges::both(mode)).data[0] as f64;
            assert!(
                (got - num / den).abs() < 1e-5,
                "{mode}: {got} vs {}",
                num / den
            );
        }
        let at0 = |mode| kaiser_level(&im, 8, 1, Edges::both(mode)).data[0];
        // Repeat pulls the far end (values near 15) into the first texel; clamp and mirror
        // stay near the near end, and differ (mirror repeats texels 0, 1, 2 backwards).
        let (r, c, m) = (
            at0(EdgeMode::Repeat),
            at0(EdgeMode::Clamp),
            at0(EdgeMode::Mirror),
        );
        assert!(r > c + 0.5 && r > m + 0.5 && c != m, "{r} {c} {m}");
        // Interior texels, whose taps all lie inside, agree in every mode.
        let a = kaiser_level(&im, 8, 1, Edges::both(EdgeMode::Repeat));
        let b = kaiser_level(&im, 8, 1, Edges::both(EdgeMode::Clamp));
        for x in 3..5 {
            assert!((a.data[x] - b.data[x]).abs() < 1e-5);
        }
    }
}
