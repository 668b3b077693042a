//! `box`, `box-ignore` and `pam-box` (docs/design.md section 3): repeated weighted box reductions of
//! the previous level ([`resample::box_reduce`]), each texel `sum w_k c_k / sum w_k`.
//!
//! `box` weighs every texel 1. `box-ignore` weighs a texel 1 when some triangle overlaps it and
//! 0 otherwise (`m_k` in {0, 1}); `pam-box` weighs it by the surface area it carries (`a_k`).
//! Both then fill the gutter of every level.

use super::table::{Source, F32};
use crate::chain::MipChain;
use crate::error::Result;
use crate::image::level_count;
use crate::resample;

/// `box`: the unweighted reduction.
pub(crate) fn build_box(src: &Source<'_>) -> Result<MipChain> {
    let img = src.level0;
    let mut out = vec![img.clone()];
    let mut w = vec![1.0; img.texels()];
    for _ in 1..level_count(img.width, img.height) {
        let (next, nw) = resample::box_reduce(out.last().unwrap(), &w);
        out.push(next);
        w = nw;
    }
    Ok(MipChain {
        levels: out,
        solver: None,
        filled: Vec::new(),
    })
}

/// `box-ignore`: texels that no triangle overlaps weigh 0.
pub(crate) fn build_box_ignore(src: &Source<'_>) -> Result<MipChain> {
    surface_box(src, true)
}

/// `pam-box`: texels weigh the surface area they carry.
pub(crate) fn build_pam_box(src: &Source<'_>) -> Result<MipChain> {
    surface_box(src, false)
}

/// The reduction weighted by the measure's per-texel areas (`binary`: by whether they are
/// positive), then one pull pass over the chain for the gutters.
fn surface_box(src: &Source<'_>, binary: bool) -> Result<MipChain> {
    let img = src.level0;
    let mut out = vec![img.clone()];
    let areas = src.measure()?.texel_areas();
    let mut w: Vec<f64> = if binary {
        areas
            .iter()
            .map(|&a| if a > 0.0 { 1.0 } else { 0.0 })
            .collect()
    } else {
        areas
    };
    let mut used = vec![w.iter().map(|&x| x > 0.0).collect::<Vec<bool>>()];
    for _ in 1..level_count(img.width, img.height) {
        let (next, mut nw) = resample::box_reduce(out.last().unwrap(), &w);
        if binary {
            // A texel counts when any texel under it does (c = sum m f / sum m).
            nw.iter_mut()
                .for_each(|x| *x = if *x > 0.0 { 1.0 } else { 0.0 });
        }
        used.push(nw.iter().map(|&x| x > 0.0).collect());
        out.push(next);
        w = nw;
    }
    // The chain is its own push pyramid: one pull pass fills every level's gutter.
    crate::fill::pull_chain(&mut out, &used, src.edges);
    // pull_chain fills levels 1..L - 1; the coarsest is 1 x 1 and used.
    let last = used.len() - 1;
    let filled = used
        .iter()
        .enumerate()
        .map(|(l, u)| match l {
            0 => Vec::new(),
            l if l == last => Vec::new(),
            _ => crate::fill::filled_mask(u),
        })
        .collect();
    Ok(MipChain {
        levels: out,
        solver: None,
        filled,
    })
}

/// Working set of `box` (calibrated by `tests/limits.rs`).
pub(crate) fn box_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    12 * n + 2 * n * c * F32
}

/// Working set of `box-ignore` and `pam-box` (calibrated by `tests/limits.rs`).
pub(crate) fn surface_box_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    24 * n + 2 * n * c * F32
}
