//! Push-pull filling (Gortler et al., *The Lumigraph*, 1996; docs/design.md section 3, "Gutter
//! filling"): texels that no objective constrains take colours from the used ones.
//!
//! Texels outside every chart still get sampled: by bilinear and anisotropic taps that reach past
//! a chart border, by LOD bias, and by block compression. They are filled from the used texels so
//! that those taps see the chart's own colours. How far the filled colours are kept at levels
//! `1..L` is the gutter policy's ([`crate::gutter`]).
//!
//! * **Push.** Coarser images are built down to `1 x 1` by the weighted box reduction of
//!   [`box_reduce`] (2x2 means, exact area-overlap footprints for odd sizes), each coarse value
//!   being the mean of the used level-0 texels under it; a coarse texel is used if any used texel
//!   lies under it.
//! * **Pull.** From the coarsest level to the finest, every unused texel takes the bilinear
//!   interpolation of the next coarser (already complete) level at its centre, with the taps past
//!   the border mapped by the edge mode. Used texels never change.

use crate::edge::Edges;
use crate::image::Image;
use crate::resample::{box_reduce, for_each_row};

/// Fills every texel with `used[k] == false` from the used ones by push-pull. Used texels are left
/// bit-for-bit unchanged. If no texel is used the image is left as it is.
pub fn push_pull(image: &mut Image, used: &[bool], edges: Edges) {
    assert_eq!(used.len(), image.texels(), "push_pull: one flag per texel");
    if !used.iter().any(|&u| u) || used.iter().all(|&u| u) {
        return;
    }

    // Push: levels[0] is the first coarser level; weights > 0 mark used texels.
    let level0_weights: Vec<f64> = used.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
    let mut levels: Vec<(Image, Vec<f64>)> = Vec::new();
    {
        let (mut w, mut h) = (image.width, image.height);
        while w > 1 || h > 1 {
            let next = match levels.last() {
                None => box_reduce(image, &level0_weights),
                Some((im, wts)) => box_reduce(im, wts),
            };
            w = next.0.width;
            h = next.0.height;
            levels.push(next);
        }
    }

    // Pull: the coarsest level is 1 x 1 and used (some level-0 texel is). Fill each finer level
    // from the one below it.
    for l in (0..levels.len()).rev() {
        if l == 0 {
            let coarse = &levels[0].0;
            pull(image, |k| used[k], coarse, edges);
        } else {
            let (finer, coarser) = levels.split_at_mut(l);
            let coarse = &coarser[0].0;
            let (fine, fine_w) = &mut finer[l - 1];
            let fine_w: &[f64] = fine_w;
            pull(fine, |k| fine_w[k] > 0.0, coarse, edges);
        }
    }
}

/// The texels [`push_pull`] (or [`pull_chain`]) fills for the mask `used`: the unused ones, or
/// none (an empty mask) when no texel is used or every texel is.
pub(crate) fn filled_mask(used: &[bool]) -> Vec<bool> {
    if !used.iter().any(|&u| u) || used.iter().all(|&u| u) {
        return Vec::new();
    }
    used.iter().map(|&u| !u).collect()
}

/// Gutter filling of a whole chain whose levels are themselves a push pyramid (`box-ignore`,
/// `pam-box`: each level is the weighted mean of the used texels of the one above). The pull
/// pass of push-pull then needs no pyramid of its own: from the coarsest level up, every unused
/// texel of level `l` takes the bilinear value of the already filled level `l + 1`.
/// `used[l]` flags level `l`'s texels; level 0 is never changed. A level with no used texel is
/// left as it is.
pub fn pull_chain(levels: &mut [Image], used: &[Vec<bool>], edges: Edges) {
    assert_eq!(levels.len(), used.len(), "pull_chain: one mask per level");
    for l in (1..levels.len().saturating_sub(1)).rev() {
        if !used[l].iter().any(|&u| u) || used[l].iter().all(|&u| u) {
            continue;
        }
        let (fine, coarse) = levels.split_at_mut(l + 1);
        let mask = &used[l];
        pull(&mut fine[l], |k| mask[k], &coarse[0], edges);
    }
}

/// Sets every unused texel of `fine` to the bilinear interpolation of `coarse` at its centre.
pub(crate) fn pull(
    fine: &mut Image,
    is_used: impl Fn(usize) -> bool + Sync,
    coarse: &Image,
    edges: Edges,
) {
    let (fw, fh, ch) = (fine.width, fine.height, fine.channels);
    let (cw, chh) = (coarse.width, coarse.height);
    // Per-axis taps: (index0, index1, fraction of index1).
    let axis = |n_fine: usize, n_coarse: usize, mode: crate::edge::EdgeMode| {
        (0..n_fine)
            .map(|i| {
                let p = (i as f64 + 0.5) / n_fine as f64 * n_coarse as f64 - 0.5;
                let i0 = p.floor();
                let f = p - i0;
                let i0 = i0 as i64;
                (mode.index(i0, n_coarse), mode.index(i0 + 1, n_coarse), f)
            })
            .collect::<Vec<_>>()
    };
    let xt = axis(fw, cw, edges.u);
    let yt = axis(fh, chh, edges.v);

    let row = |y: usize, data: &mut [f32]| {
        let (y0, y1, fy) = yt[y];
        for x in 0..fw {
            if is_used(y * fw + x) {
                continue;
            }
            let (x0, x1, fx) = xt[x];
            let a = coarse.texel(x0, y0);
            let b = coarse.texel(x1, y0);
            let c = coarse.texel(x0, y1);
            let d = coarse.texel(x1, y1);
            for k in 0..ch {
                let top = (1.0 - fx) * a[k] as f64 + fx * b[k] as f64;
                let bot = (1.0 - fx) * c[k] as f64 + fx * d[k] as f64;
                data[x * ch + k] = ((1.0 - fy) * top + fy * bot) as f32;
            }
        }
    };
    for_each_row(&mut fine.data, fw * ch, row);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;
    use crate::test_util::garbage;

    fn dist(a: &[f32], b: &[f32]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f32>()
            .sqrt()
    }

    #[test]
    fn used_texels_unchanged_and_no_nan() {
        for &(w, h) in &[(16usize, 16usize), (7, 5), (33, 17), (1, 9), (100, 70)] {
            for mode in EdgeMode::ALL {
                let orig = garbage(w, h, 3);
                let used: Vec<bool> = (0..w * h).map(|k| (k * 31 + k / 3) % 5 == 0).collect();
                let mut im = orig.clone();
                push_pull(&mut im, &used, Edges::both(mode));
                for (k, &u) in used.iter().enumerate() {
                    let (a, b) = (&im.data[k * 3..k * 3 + 3], &orig.data[k * 3..k * 3 + 3]);
                    assert!(a.iter().all(|v| v.is_finite()));
                    if u {
                        assert_eq!(a, b);
                    }
                }
            }
        }
    }

    #[test]
    fn nothing_used_leaves_image() {
        let orig = garbage(8, 8, 2);
        let mut im = orig.clone();
        push_pull(&mut im, &[false; 64], Edges::default());
        assert_eq!(im, orig);
    }

    #[test]
    fn single_texel_spreads_everywhere() {
        for &(w, h) in &[(16usize, 16usize), (13, 7), (5, 1)] {
            for mode in EdgeMode::ALL {
                let mut im = garbage(w, h, 3);
                let mut used = vec![false; w * h];
                let k = (h / 2) * w + w / 3;
                used[k] = true;
                im.data[k * 3..k * 3 + 3].copy_from_slice(&[0.2, 0.4, 0.9]);
                push_pull(&mut im, &used, Edges::both(mode));
                for t in im.data.chunks(3) {
                    assert!(dist(t, &[0.2, 0.4, 0.9]) < 1e-5, "{t:?}");
                }
            }
        }
    }

    #[test]
    fn constant_region_gives_constant_image() {
        for &(w, h) in &[(32usize, 32usize), (37, 23)] {
            for mode in EdgeMode::ALL {
                let mut im = garbage(w, h, 3);
                let mut used = vec![false; w * h];
                for y in h / 4..h / 2 {
                    for x in w / 5..w / 2 {
                        used[y * w + x] = true;
                        im.texel_mut(x, y).copy_from_slice(&[0.6, 0.1, 0.3]);
                    }
                }
                push_pull(&mut im, &used, Edges::both(mode));
                for t in im.data.chunks(3) {
                    assert!(dist(t, &[0.6, 0.1, 0.3]) < 1e-5, "{t:?}");
                }
            }
        }
    }

    #[test]
    fn two_charts_fill_their_own_gutters() {
        let a = [1.0f32, 0.0, 0.0];
        let b = [0.0f32, 0.0, 1.0];
        for &(w, h) in &[(64usize, 64usize), (61, 45)] {
            for mode in EdgeMode::ALL {
                let mut im = Image::filled(w, h, &[1.0, 0.0, 1.0]);
                let mut used = vec![false; w * h];
                // Chart A: x in [4, w/3), chart B: x in [2w/3, w - 4); rows [4, h - 4).
                let (a_end, b_start) = (w / 3, 2 * w / 3);
                for y in 4..h - 4 {
                    for x in 4..a_end {
                        used[y * w + x] = true;
                        im.texel_mut(x, y).copy_from_slice(&a);
                    }
                    for x in b_start..w - 4 {
                        used[y * w + x] = true;
                        im.texel_mut(x, y).copy_from_slice(&b);
                    }
                }
                push_pull(&mut im, &used, Edges::both(mode));
                for y in 4..h - 4 {
                    for (x, near, far) in [
                        (a_end, &a, &b),
                        (a_end + 1, &a, &b),
                        (b_start - 1, &b, &a),
                        (b_start - 2, &b, &a),
                        (3, &a, &b),
                    ] {
                        let t = im.texel(x, y);
                        assert!(
                            dist(t, near) * 4.0 < dist(t, far),
                            "{w}x{h} {mode} ({x},{y}) {t:?}"
                        );
                    }
                }
                // Nothing is left magenta-like: every filled texel is a blend of A and B.
                for t in im.data.chunks(3) {
                    assert!(t[1].abs() < 1e-6 && (t[0] + t[2] - 1.0).abs() < 1e-5);
                }
            }
        }
    }
}
