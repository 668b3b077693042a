//! The gutter policy at levels `1..L` (docs/design.md section 3, "Gutter filling" and "Own
//! gutters"): what the surface methods' unused texels show.
//!
//! Push-pull ([`crate::fill`]) fills the whole empty space with smooth chart colours, which costs
//! bits at every level although no sample reads most of it, and replaces the texture's own
//! empty-space content even where that content already continues the charts. Two policies, run
//! by the chain stage on every surface method's chain:
//!
//! * [`OwnGutter::keep`] (`--gutter-fill own`, the default): in the regions of level 0's empty
//!   space that continue the charts they border ([`Regions`]), the unused texels take `box`'s
//!   values, level 0's own content as `box` filters it; push-pull stays in the others.
//! * [`Reach::compact`]: the filled colours are kept only on the texels some GPU sample taken on
//!   the surface can reach (a band of `N` texels of each level around the texels the surface
//!   touches, rounded out to the 4x4 blocks of block compression); every other block becomes one
//!   flat colour, which every block codec and zstd store in almost nothing.
//!
//! Level 0 never changes. [`Gutter`] is the band option (`--gutter N|full`), [`GutterFill`] the
//! fill (`--gutter-fill own|push-pull`); `--gutter full` is push-pull everywhere.

use std::fmt;
use std::str::FromStr;

use crate::edge::{EdgeMode, Edges};
use crate::image::{level_count, level_size, Image};
use crate::measure::SurfaceMeasure;
use crate::resample::for_each_row;

mod own;
pub use own::{OwnGutter, OwnReport, Regions, CHART_RADIUS, TOLERANCE};

/// How far the gutter filling's chart colours reach at levels `1..L` (docs/design.md section 3,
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

/// What the surface methods' unused texels at levels `1..L` show within a [`Gutter::Band`]
/// (docs/design.md section 3, "Own gutters"; `--gutter-fill`). [`Gutter::Full`] is push-pull
/// everywhere, whatever this says.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum GutterFill {
    /// Level 0's own empty-space content, filtered as `box` filters it, in the regions of the
    /// empty space that continue their charts ([`OwnGutter`]); push-pull in the others.
    #[default]
    Own,
    /// Push-pull everywhere (the chart colours blended outward, [`crate::fill`]).
    PushPull,
}

impl GutterFill {
    pub const NAMES: [&'static str; 2] = ["own", "push-pull"];
}

impl fmt::Display for GutterFill {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GutterFill::Own => "own",
            GutterFill::PushPull => "push-pull",
        })
    }
}

impl FromStr for GutterFill {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "own" => Ok(GutterFill::Own),
            "push-pull" => Ok(GutterFill::PushPull),
            _ => Err(format!(
                "unknown gutter fill '{s}' (expected own or push-pull)"
            )),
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
    /// colour per level: with `own`, where some of those texels may take level 0's own value
    /// ([`OwnGutter::eligible`]), the mean of their own values (on Spot, its background
    /// colour itself); otherwise the mean of the kept blocks that border them (the chart
    /// colours the flat region meets). Either way a sample that strayed past the band would
    /// see the charts' own colours, never the background. Level 0 and the kept blocks are
    /// left bit for bit as they are.
    pub fn compact(&self, levels: &mut [Image], own: Option<&OwnGutter>) {
        assert_eq!(
            levels.len(),
            self.levels.len(),
            "Reach::compact: one mask per level"
        );
        for (l, (level, (bw, bh, keep))) in levels.iter_mut().zip(&self.levels).enumerate().skip(1)
        {
            let (bw, bh) = (*bw, *bh);
            if keep.iter().all(|&k| k) {
                continue;
            }
            let flat = own
                .and_then(|o| own_mean(o, l, bw, keep))
                .or_else(|| border_mean(level, bw, bh, keep));
            let Some(flat) = flat else {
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

/// The mean own value of the texels of level `l`'s blocks that are not kept and may take
/// level 0's own value; `None` when there is none.
fn own_mean(own: &OwnGutter, l: usize, bw: usize, keep: &[bool]) -> Option<Vec<f32>> {
    let (image, eligible) = (own.own(l), own.eligible(l));
    let ch = image.channels;
    let mut sum = vec![0.0f64; ch];
    let mut n = 0usize;
    for y in 0..image.height {
        for x in 0..image.width {
            if keep[(y / 4) * bw + x / 4] || !eligible[y * image.width + x] {
                continue;
            }
            for (s, v) in sum.iter_mut().zip(image.texel(x, y)) {
                *s += f64::from(*v);
            }
            n += 1;
        }
    }
    (n > 0).then(|| sum.iter().map(|s| (s / n as f64) as f32).collect())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;
    use crate::test_util::garbage;

    #[test]
    fn dilation_is_the_brute_force_one_in_every_mode() {
        for n in [1usize, 2, 5, 13, 40] {
            for band in [0usize, 1, 3, 16, 50] {
                for mode in EdgeMode::ALL {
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
            for mode in EdgeMode::ALL {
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
            for mode in EdgeMode::ALL {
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
                    reach.compact(&mut levels, None);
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
        assert_eq!(GutterFill::default(), GutterFill::Own);
        assert!("both"
            .parse::<GutterFill>()
            .unwrap_err()
            .contains("push-pull"));
        for (f, name) in [GutterFill::Own, GutterFill::PushPull]
            .into_iter()
            .zip(GutterFill::NAMES)
        {
            assert_eq!(f.to_string(), name);
            assert_eq!(name.parse::<GutterFill>(), Ok(f));
            assert_eq!(serde_json::to_string(&f).unwrap(), format!("\"{name}\""));
            assert_eq!(
                serde_json::from_str::<GutterFill>(&format!("\"{name}\"")).unwrap(),
                f
            );
        }
    }
}
