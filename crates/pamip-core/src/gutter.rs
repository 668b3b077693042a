//! Gutter filling by push-pull (Gortler et al., *The Lumigraph*, 1996; DESIGN.md section 3,
//! "Gutter filling").
//!
//! Texels that no objective constrains (outside every chart) still get sampled: by bilinear and
//! anisotropic taps that reach past a chart border, by LOD bias, and by block compression. They
//! are filled from the used texels so that those taps see the chart's own colours.
//!
//! * **Push.** Coarser images are built down to `1 x 1` by the weighted box reduction of
//!   [`box_reduce`] (2x2 means, exact area-overlap footprints for odd sizes), each coarse value
//!   being the mean of the used level-0 texels under it; a coarse texel is used if any used texel
//!   lies under it.
//! * **Pull.** From the coarsest level to the finest, every unused texel takes the bilinear
//!   interpolation of the next coarser (already complete) level at its centre, with the taps past
//!   the border mapped by the edge mode. Used texels never change.
//!
//! **Compact gutters** ([`Gutter`], [`Reach`]). Push-pull fills the whole empty space with
//! smooth chart colours, which costs bits at every level although no sample reads most of it.
//! [`Reach::compact`] keeps the filled colours only on the texels some GPU sample taken on the
//! surface can reach (a band of `N` texels of each level around the texels the surface touches,
//! rounded out to the 4x4 blocks of block compression) and sets every other block to one flat
//! colour, which every block codec and zstd store in almost nothing. Level 0 never changes.

use std::fmt;
use std::str::FromStr;

use crate::edge::{EdgeMode, Edges};
use crate::image::{level_count, level_size, Image};
use crate::measure::SurfaceMeasure;
use crate::method::image_space::{box_reduce, for_each_row};
use crate::method::Method;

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

/// How far the gutter filling's chart colours reach at levels `1..L` (DESIGN.md section 3,
/// "Gutter filling"; `--gutter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gutter {
    /// Every unused texel keeps its push-pull colour (`--gutter full`; before compact gutters).
    Full,
    /// Texels farther than `N` texels of their level from every texel the surface touches, in
    /// 4x4 blocks none of whose texels is that close, are set to one flat colour.
    Band(u32),
}

/// The default band, in texels of each level, chosen by measurement: `pamip eval --aniso 16`
/// on chains decoded back from BC7 and UASTC, every default method, against
/// [`Gutter::Full`]: on Spot every row is unchanged from band 4 on (band 2: 0.024% at most),
/// on the demo atlas (tiny cube charts beside large ones) the largest change of a row is 0.21%
/// at band 4 (0.58% at band 2, 0.66% at band 1). 16x anisotropic probes can reach 14.1 texels
/// in the worst case (`N (N - 1) / (N + 1)` of the finer level of their trilinear pair) but
/// carry `1/N` of the sample each; `--gutter 16` keeps that worst case.
pub const DEFAULT_BAND: u32 = 4;

impl Default for Gutter {
    fn default() -> Self {
        Gutter::Band(DEFAULT_BAND)
    }
}

impl fmt::Display for Gutter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Gutter::Full => f.write_str("full"),
            Gutter::Band(n) => write!(f, "{n}"),
        }
    }
}

impl FromStr for Gutter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "full" => Ok(Gutter::Full),
            _ => s.parse::<u32>().map(Gutter::Band).map_err(|_| {
                format!("'{s}' is not a gutter width: a number of texels (such as 16) or 'full'")
            }),
        }
    }
}

impl serde::Serialize for Gutter {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Gutter::Full => s.serialize_str("full"),
            Gutter::Band(n) => s.serialize_u32(*n),
        }
    }
}

impl<'de> serde::Deserialize<'de> for Gutter {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Raw {
            N(u32),
            S(String),
        }
        match Raw::deserialize(d)? {
            Raw::N(n) => Ok(Gutter::Band(n)),
            Raw::S(s) => s.parse().map_err(serde::de::Error::custom),
        }
    }
}

impl Gutter {
    /// The blocks `measure`'s surface reaches with this band (`None` for [`Gutter::Full`]:
    /// nothing is compacted).
    pub fn reach(self, measure: &SurfaceMeasure) -> Option<Reach> {
        match self {
            Gutter::Full => None,
            Gutter::Band(band) => Some(Reach::new(
                &measure.texel_areas(),
                measure.width(),
                measure.height(),
                measure.edges(),
                band,
            )),
        }
    }
}

/// Compacts the gutters of `method`'s chain with `reach` (see [`Reach::compact`]): only the
/// methods that fill gutters (those that read the surface) are changed; the image-space
/// baselines keep what their filter made of the empty space.
pub fn compact_chain(reach: Option<&Reach>, method: Method, levels: &mut [Image]) {
    if let (Some(r), true) = (reach, method.uses_surface()) {
        r.compact(levels);
    }
}

/// Which 4x4 blocks of every level a sample taken on the surface can reach, for
/// [`Reach::compact`].
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// Per level `0..=L`: `(blocks across, blocks down, one flag per block)`.
    levels: Vec<(usize, usize, Vec<bool>)>,
}

impl Reach {
    /// The blocks within `band` texels (of each level) of a texel the surface touches: texel
    /// `k` of level 0 touches it when `areas[k] > 0`, a texel of a coarser level when a texel
    /// under it does (for odd sizes, every texel its footprint overlaps). Distances are per
    /// axis (a square, which holds the disk of any probe direction), taken through the edge
    /// modes (`repeat` wraps around the border; past a `clamp` or `mirror` border the taps
    /// land on texels already within the band). A block is kept when any of its texels is.
    pub fn new(areas: &[f64], width: usize, height: usize, edges: Edges, band: u32) -> Reach {
        assert_eq!(areas.len(), width * height, "Reach: one area per texel");
        let mut touched: Vec<bool> = areas.iter().map(|&a| a > 0.0).collect();
        let (mut w, mut h) = (width, height);
        let mut levels = Vec::new();
        for l in 0..level_count(width, height) {
            if l > 0 {
                let (nw, nh) = level_size(width, height, l);
                touched = coarsen(&touched, w, h, nw, nh);
                (w, h) = (nw, nh);
            }
            if l == 0 {
                // Level 0 is never changed: every block kept.
                levels.push((
                    w.div_ceil(4),
                    h.div_ceil(4),
                    vec![true; w.div_ceil(4) * h.div_ceil(4)],
                ));
                continue;
            }
            let near = dilate(&touched, w, h, edges, band as usize);
            levels.push(blocks(&near, w, h));
        }
        Reach { levels }
    }

    /// Whether block `(bx, by)` of level `l` is kept.
    pub fn keeps(&self, l: usize, bx: usize, by: usize) -> bool {
        let (bw, _, keep) = &self.levels[l];
        keep[by * bw + bx]
    }

    /// The fraction of level `l`'s blocks that are kept.
    pub fn kept_fraction(&self, l: usize) -> f64 {
        let keep = &self.levels[l].2;
        keep.iter().filter(|&&k| k).count() as f64 / keep.len().max(1) as f64
    }

    /// Sets every texel of the blocks of levels `1..L` that no sample reaches to one flat
    /// colour per level: the mean of the kept blocks that border them (the chart colours the
    /// flat region meets, so that even a sample that strayed past the band would see the
    /// charts' own colours, never the background). Level 0 and the kept blocks are left bit
    /// for bit as they are.
    pub fn compact(&self, levels: &mut [Image]) {
        assert_eq!(
            levels.len(),
            self.levels.len(),
            "Reach::compact: one mask per level"
        );
        for (level, (bw, bh, keep)) in levels.iter_mut().zip(&self.levels).skip(1) {
            let (bw, bh) = (*bw, *bh);
            let Some(flat) = border_mean(level, bw, bh, keep) else {
                continue;
            };
            let (w, ch) = (level.width, level.channels);
            let row = |y: usize, data: &mut [f32]| {
                let by = y / 4;
                for x in 0..w {
                    if !keep[by * bw + x / 4] {
                        data[x * ch..(x + 1) * ch].copy_from_slice(&flat);
                    }
                }
            };
            for_each_row(&mut level.data, w * ch, row);
        }
    }
}

/// The mean colour of the kept blocks of a level that touch (8-neighbourhood) a block that is
/// not kept; `None` when every block is kept or none is.
fn border_mean(level: &Image, bw: usize, bh: usize, keep: &[bool]) -> Option<Vec<f32>> {
    let ch = level.channels;
    let mut sum = vec![0.0f64; ch];
    let mut n = 0usize;
    for by in 0..bh {
        for bx in 0..bw {
            if !keep[by * bw + bx] {
                continue;
            }
            let borders = (by.saturating_sub(1)..(by + 2).min(bh))
                .any(|y| (bx.saturating_sub(1)..(bx + 2).min(bw)).any(|x| !keep[y * bw + x]));
            if !borders {
                continue;
            }
            for y in 4 * by..(4 * by + 4).min(level.height) {
                for x in 4 * bx..(4 * bx + 4).min(level.width) {
                    for (s, v) in sum.iter_mut().zip(level.texel(x, y)) {
                        *s += f64::from(*v);
                    }
                    n += 1;
                }
            }
        }
    }
    (n > 0).then(|| sum.iter().map(|s| (s / n as f64) as f32).collect())
}

/// Level `l + 1`'s touched texels from level `l`'s: a coarse texel is touched when any fine
/// texel that overlaps it is.
fn coarsen(fine: &[bool], w: usize, h: usize, nw: usize, nh: usize) -> Vec<bool> {
    // Fine index `x` overlaps coarse indices `floor(x n / w) ..= ceil((x + 1) n / w) - 1`.
    let span = |x: usize, n: usize, m: usize| {
        let lo = x * m / n;
        let hi = ((x + 1) * m).div_ceil(n) - 1;
        (lo, hi.max(lo))
    };
    let mut out = vec![false; nw * nh];
    for y in 0..h {
        let (y0, y1) = span(y, h, nh);
        for x in 0..w {
            if fine[y * w + x] {
                let (x0, x1) = span(x, w, nw);
                for yy in y0..=y1 {
                    out[yy * nw + x0..=yy * nw + x1].fill(true);
                }
            }
        }
    }
    out
}

/// Texels within `band` texels (per axis, through the edge modes) of a set one.
fn dilate(set: &[bool], w: usize, h: usize, edges: Edges, band: usize) -> Vec<bool> {
    let mut rows = vec![false; w * h];
    for y in 0..h {
        dilate_line(
            &set[y * w..(y + 1) * w],
            &mut rows[y * w..(y + 1) * w],
            edges.u,
            band,
        );
    }
    let mut out = vec![false; w * h];
    let (mut col, mut dst) = (vec![false; h], vec![false; h]);
    for x in 0..w {
        for y in 0..h {
            col[y] = rows[y * w + x];
        }
        dilate_line(&col, &mut dst, edges.v, band);
        for y in 0..h {
            out[y * w + x] = dst[y];
        }
    }
    out
}

/// `out[i]`: some `src[mode.index(i + d)]` with `|d| <= band` is set (a sliding count). A band
/// of the line's length or more reaches every index from every other in every edge mode, so it
/// is cut to that length: the cost is `O(n)` whatever the band (`--gutter 1000000000`).
fn dilate_line(src: &[bool], out: &mut [bool], mode: EdgeMode, band: usize) {
    let n = src.len();
    let at = |i: i64| src[mode.index(i, n)] as i64;
    let b = band.min(n) as i64;
    let mut count: i64 = (-b..=b).map(at).sum();
    for i in 0..n as i64 {
        out[i as usize] = count > 0;
        count += at(i + b + 1) - at(i - b);
    }
}

/// One flag per 4x4 block (partial blocks at the right and bottom): any of its texels is set.
fn blocks(near: &[bool], w: usize, h: usize) -> (usize, usize, Vec<bool>) {
    let (bw, bh) = (w.div_ceil(4), h.div_ceil(4));
    let mut keep = vec![false; bw * bh];
    for y in 0..h {
        for x in 0..w {
            if near[y * w + x] {
                keep[(y / 4) * bw + x / 4] = true;
            }
        }
    }
    (bw, bh, keep)
}

/// Sets every unused texel of `fine` to the bilinear interpolation of `coarse` at its centre.
fn pull(fine: &mut Image, is_used: impl Fn(usize) -> bool + Sync, coarse: &Image, edges: Edges) {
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

    const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];

    fn garbage(w: usize, h: usize, ch: usize) -> Image {
        let mut im = Image::new(w, h, ch);
        for (i, v) in im.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 1000) as f32 / 10.0 - 50.0;
        }
        im
    }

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
            for mode in MODES {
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
    fn dilation_is_the_brute_force_one_in_every_mode() {
        for n in [1usize, 2, 5, 13, 40] {
            for band in [0usize, 1, 3, 16, 50] {
                for mode in MODES {
                    let src: Vec<bool> = (0..n).map(|i| (i * 7 + 3) % 11 == 0).collect();
                    let mut out = vec![false; n];
                    dilate_line(&src, &mut out, mode, band);
                    let b = band as i64;
                    for i in 0..n {
                        let want = (-b..=b).any(|d| src[mode.index(i as i64 + d, n)]);
                        assert_eq!(out[i], want, "n {n} band {band} {mode} at {i}");
                    }
                }
            }
        }
    }

    /// A band past the line's length (`--gutter 4000000000`) is that length: the same flags,
    /// in time linear in the line, not in the band.
    #[test]
    fn huge_bands_cost_what_the_line_costs() {
        let t = std::time::Instant::now();
        for n in [1usize, 2, 5, 13, 40] {
            for mode in MODES {
                let src: Vec<bool> = (0..n).map(|i| (i * 7 + 3) % 11 == 0).collect();
                let (mut a, mut b) = (vec![false; n], vec![false; n]);
                dilate_line(&src, &mut a, mode, usize::MAX);
                dilate_line(&src, &mut b, mode, n);
                assert_eq!(a, b, "n {n} {mode}");
            }
        }
        let areas: Vec<f64> = (0..64 * 64)
            .map(|k| if k == 700 { 1.0 } else { 0.0 })
            .collect();
        let edges = Edges::both(EdgeMode::Clamp);
        let huge = Reach::new(&areas, 64, 64, edges, u32::MAX);
        assert_eq!(huge, Reach::new(&areas, 64, 64, edges, 64));
        assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
    }

    #[test]
    fn reach_keeps_every_block_within_the_band_and_compact_flattens_the_rest() {
        for &(w, h) in &[(64usize, 64usize), (45, 30), (7, 33)] {
            for mode in MODES {
                let edges = Edges::both(mode);
                // Two small "charts" of touched level-0 texels.
                let mut areas = vec![0.0; w * h];
                for (x0, y0) in [(w / 5, h / 4), (3 * w / 4, 2 * h / 3)] {
                    for y in y0..(y0 + 3).min(h) {
                        for x in x0..(x0 + 2).min(w) {
                            areas[y * w + x] = 1.0;
                        }
                    }
                }
                for band in [0u32, 2, 5] {
                    let reach = Reach::new(&areas, w, h, edges, band);
                    let mut levels: Vec<Image> = (0..level_count(w, h))
                        .map(|l| {
                            let (lw, lh) = level_size(w, h, l);
                            garbage(lw, lh, 3)
                        })
                        .collect();
                    let orig = levels.clone();
                    reach.compact(&mut levels);
                    assert_eq!(levels[0], orig[0], "level 0 never changes");
                    for l in 1..levels.len() {
                        let (lw, lh) = level_size(w, h, l);
                        // Brute force: a level-l texel is touched when a touched level-0
                        // texel's square overlaps its square.
                        let touched = |i: usize, j: usize| {
                            (0..h).any(|y| {
                                (0..w).any(|x| {
                                    areas[y * w + x] > 0.0
                                        && x * lw < (i + 1) * w
                                        && (x + 1) * lw > i * w
                                        && y * lh < (j + 1) * h
                                        && (y + 1) * lh > j * h
                                })
                            })
                        };
                        let b = band as i64;
                        let mut flat: Option<Vec<f32>> = None;
                        for j in 0..lh {
                            for i in 0..lw {
                                let near = (-b..=b).any(|dy| {
                                    (-b..=b).any(|dx| {
                                        touched(
                                            mode.index(i as i64 + dx, lw),
                                            mode.index(j as i64 + dy, lh),
                                        )
                                    })
                                });
                                let kept = reach.keeps(l, i / 4, j / 4);
                                assert!(
                                    !near || kept,
                                    "{w}x{h} {mode} band {band} level {l} ({i},{j})"
                                );
                                if kept {
                                    assert_eq!(levels[l].texel(i, j), orig[l].texel(i, j));
                                } else {
                                    // One flat colour per level.
                                    let t = levels[l].texel(i, j).to_vec();
                                    assert_eq!(flat.get_or_insert_with(|| t.clone()), &t);
                                }
                            }
                        }
                    }
                }
                // A band wider than the texture keeps every texel of every level.
                let all = Reach::new(&areas, w, h, edges, (w + h) as u32);
                for l in 0..level_count(w, h) {
                    assert_eq!(all.kept_fraction(l), 1.0);
                }
            }
        }
    }

    #[test]
    fn gutter_option_round_trips() {
        assert_eq!("full".parse::<Gutter>(), Ok(Gutter::Full));
        assert_eq!("3".parse::<Gutter>(), Ok(Gutter::Band(3)));
        assert!("wide".parse::<Gutter>().unwrap_err().contains("'full'"));
        for g in [Gutter::Full, Gutter::Band(7)] {
            assert_eq!(g.to_string().parse::<Gutter>(), Ok(g));
            let j = serde_json::to_string(&g).unwrap();
            assert_eq!(serde_json::from_str::<Gutter>(&j).unwrap(), g);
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
            for mode in MODES {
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
            for mode in MODES {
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
            for mode in MODES {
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
