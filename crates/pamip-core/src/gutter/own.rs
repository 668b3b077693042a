//! Own gutters (docs/design.md section 3, "Own gutters"): where level 0's empty space already
//! continues the charts it borders, the surface methods' unused texels take level 0's own
//! content, filtered as `box` filters it, instead of push-pull's blend of distant chart colours.
//!
//! The empty space is cut into **regions**: the 8-connected components of the level-0 texels no
//! triangle overlaps (`areas == 0`), connected across a `repeat` border. Each region is decided
//! as a whole, so that the result has no patchwork of own and push-pull colours. A region
//! **continues its charts** when, in the stored encoding (sRGB-encoded values for sRGB
//! textures), with the tolerance [`TOLERANCE`] (one step of 8-bit values):
//!
//! 1. **Seams.** Every texel of it beside a chart (a touched texel among its 8 neighbours)
//!    lies, in every channel, within the range of the chart texels within [`CHART_RADIUS`]
//!    texels of it, widened by the tolerance: the gutter is a colour the chart itself shows
//!    there.
//! 2. **Inside.** Every texel of it is within the tolerance, in every channel, of the colour of
//!    a chart texel beside it (a touched 8-neighbour of one of its texels): the region holds no
//!    colour the charts do not show at its seams, so a box filter's footprint, however wide,
//!    brings in none.
//!
//! A magenta, black or grey background, or one a few steps off the charts, fails (1) or (2);
//! Spot's cream background, a flat background painted in the charts' colour, and a baker's
//! dilation (which copies the chart borders outward) pass. A texel of level `l >= 1` may take
//! the own value when every texel of the level above under its footprint may (the footprint of
//! an untouched texel lies in one region); the own value is `box`'s texel.

use std::collections::HashMap;

use crate::edge::Edges;
use crate::image::{level_count, level_size, Image};
use crate::resample::for_each_row;

/// The tolerance of the continuation test, in the stored encoding: 1.5 steps of 8-bit values,
/// so values one step apart agree and two steps apart do not. On Spot (1024^2) the chart
/// texels beside 4 of its 13,157 seam texels differ from the background by two steps or more
/// (a chart painted a step off the background near a few features); with the chart's range
/// within [`CHART_RADIUS`] every seam texel agrees within one step. Linear light would be the
/// wrong scale: one 8-bit step is `0.008` of linear light near white and `0.0003` near black,
/// so a linear tolerance loose enough for Spot's cream lets a background 10 steps off a dark
/// chart through.
pub const TOLERANCE: f32 = 1.5 / 255.0;

/// How far (texels of level 0, per axis) from a seam texel the chart texels whose range it is
/// compared with lie: 2, the reach of a bilinear tap of level 1 past the seam.
pub const CHART_RADIUS: i64 = 2;

/// What the continuation test decided, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct OwnReport {
    /// Regions of the empty space of level 0.
    pub regions: usize,
    /// Of them, those that continue their charts.
    pub continuing: usize,
    /// Texels of level 0 no triangle overlaps.
    pub empty_texels: usize,
    /// Of them, those in regions that continue their charts.
    pub own_texels: usize,
}

/// The regions of the empty space of level 0 and which continue their charts (see the module
/// docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Regions {
    /// Per texel of level 0: its region, or `u32::MAX` for a texel the surface touches.
    pub label: Vec<u32>,
    /// Per region: whether it continues its charts.
    pub continues: Vec<bool>,
}

impl Regions {
    /// Cuts the empty space of `stored` (level 0 in the stored encoding) into regions and
    /// decides each. `touched[k]`: a triangle overlaps texel `k`.
    pub fn new(stored: &Image, touched: &[bool], edges: Edges) -> Regions {
        let (w, h, ch) = (stored.width, stored.height, stored.channels);
        assert_eq!(touched.len(), w * h, "Regions: one flag per texel");
        assert!(ch <= 4, "Regions: at most 4 channels");
        let at = |x: usize, y: usize, dx: i64, dy: i64| {
            edges.v.index(y as i64 + dy, h) * w + edges.u.index(x as i64 + dx, w)
        };
        let label = components(touched, w, h, &at);
        let count = label
            .iter()
            .filter(|&&l| l != u32::MAX)
            .map(|&l| l as usize + 1)
            .max()
            .unwrap_or(0);
        let mut continues = vec![true; count];

        // 1. Seams: every seam texel within the range of the chart near it.
        let mut seam = vec![0u8; w * h]; // 0: not a seam texel, 1: seam, agrees, 2: disagrees
        {
            let row = |y: usize, out: &mut [u8]| {
                for x in 0..w {
                    let k = y * w + x;
                    if touched[k] {
                        continue;
                    }
                    let beside = (-1..=1).any(|dy| (-1..=1).any(|dx| touched[at(x, y, dx, dy)]));
                    if !beside {
                        continue;
                    }
                    let (mut lo, mut hi) = ([f32::INFINITY; 4], [f32::NEG_INFINITY; 4]);
                    let r = CHART_RADIUS;
                    for dy in -r..=r {
                        for dx in -r..=r {
                            let j = at(x, y, dx, dy);
                            if touched[j] {
                                for (c, v) in stored.data[j * ch..(j + 1) * ch].iter().enumerate() {
                                    lo[c] = lo[c].min(*v);
                                    hi[c] = hi[c].max(*v);
                                }
                            }
                        }
                    }
                    let e = &stored.data[k * ch..(k + 1) * ch];
                    let agrees = e
                        .iter()
                        .enumerate()
                        .all(|(c, v)| *v >= lo[c] - TOLERANCE && *v <= hi[c] + TOLERANCE);
                    out[x] = if agrees { 1 } else { 2 };
                }
            };
            for_each_row(&mut seam, w, row);
        }
        for (k, &s) in seam.iter().enumerate() {
            if s == 2 {
                continues[label[k] as usize] = false;
            }
        }

        // 2. Inside: every texel near the colour of a chart texel beside the region. Those
        // colours, for each region that is still in, are kept in cells of the tolerance's size:
        // a colour within the tolerance of a query lies in the query's cell or a neighbouring
        // one.
        let cell = |t: &[f32]| -> [i32; 4] {
            let mut c = [0i32; 4];
            for (o, v) in c.iter_mut().zip(t) {
                *o = (v / TOLERANCE).floor() as i32;
            }
            c
        };
        let key = |t: &[f32]| -> [u32; 4] {
            let mut c = [0u32; 4];
            for (o, v) in c.iter_mut().zip(t) {
                *o = v.to_bits();
            }
            c
        };
        let mut colours: HashMap<(u32, [i32; 4]), Vec<[f32; 4]>> = HashMap::new();
        let mut add = |region: u32, t: &[f32]| {
            let mut v = [0f32; 4];
            v[..ch].copy_from_slice(t);
            let list = colours.entry((region, cell(t))).or_default();
            if !list.contains(&v) {
                list.push(v);
            }
        };
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                if seam[k] == 0 || !continues[label[k] as usize] {
                    continue;
                }
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let j = at(x, y, dx, dy);
                        if touched[j] {
                            add(label[k], &stored.data[j * ch..(j + 1) * ch]);
                        }
                    }
                }
            }
        }
        let near = |region: u32, t: &[f32]| -> bool {
            let c = cell(t);
            // The 3^ch neighbouring cells, the texel's own first.
            let offsets = 3usize.pow(ch as u32);
            (0..offsets).any(|m| {
                let mut q = c;
                let mut m = m;
                for o in q.iter_mut().take(ch) {
                    // 0, +1, -1: the own cell first.
                    *o += [0, 1, -1][m % 3];
                    m /= 3;
                }
                colours.get(&(region, q)).is_some_and(|list| {
                    list.iter()
                        .any(|s| s.iter().zip(t).all(|(a, b)| (a - b).abs() <= TOLERANCE))
                })
            })
        };
        // Each (region, colour) is looked up once; a run of one colour (a flat background) once.
        let mut seen: HashMap<(u32, [u32; 4]), bool> = HashMap::new();
        let mut last: Option<(u32, [u32; 4])> = None;
        for k in 0..w * h {
            let r = label[k];
            if r == u32::MAX || !continues[r as usize] {
                continue;
            }
            let t = &stored.data[k * ch..(k + 1) * ch];
            let id = (r, key(t));
            if last == Some(id) {
                continue;
            }
            last = Some(id);
            let ok = *seen.entry(id).or_insert_with(|| near(r, t));
            if !ok {
                continues[r as usize] = false;
            }
        }
        Regions { label, continues }
    }

    /// The counts of [`OwnReport`].
    pub fn report(&self) -> OwnReport {
        let empty = self.label.iter().filter(|&&l| l != u32::MAX);
        OwnReport {
            regions: self.continues.len(),
            continuing: self.continues.iter().filter(|&&c| c).count(),
            empty_texels: empty.clone().count(),
            own_texels: empty.filter(|&&l| self.continues[l as usize]).count(),
        }
    }
}

/// The 8-connected components of the texels not `touched`, through `at` (the neighbour of
/// `(x, y)` at `(dx, dy)` by the edge modes), labelled `0..` in scan order; touched texels get
/// `u32::MAX`.
fn components(
    touched: &[bool],
    w: usize,
    h: usize,
    at: &impl Fn(usize, usize, i64, i64) -> usize,
) -> Vec<u32> {
    let mut label = vec![u32::MAX; w * h];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for s in 0..w * h {
        if touched[s] || label[s] != u32::MAX {
            continue;
        }
        label[s] = next;
        stack.push(s);
        while let Some(k) = stack.pop() {
            let (x, y) = (k % w, k / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let j = at(x, y, dx, dy);
                    if !touched[j] && label[j] == u32::MAX {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
        }
        next += 1;
    }
    label
}

/// Level 0's own gutter, ready to be kept in the surface methods' chains: per level, the texels
/// that may take it, and `box`'s chain, whose texels they take.
#[derive(Clone, Debug)]
pub struct OwnGutter {
    /// Per level `0..=L`, per texel: its footprint lies in a region that continues its charts.
    eligible: Vec<Vec<bool>>,
    /// `box`'s chain, finished as the surface methods' chains are.
    own: Vec<Image>,
    report: OwnReport,
}

impl OwnGutter {
    /// The own gutter of a texture whose level 0 is `stored` in the stored encoding, on a
    /// surface that overlaps the texels with `areas > 0`, with `own` its `box` chain (the
    /// values the eligible texels take; working values, as the chains it is kept in).
    pub fn new(stored: &Image, areas: &[f64], edges: Edges, own: Vec<Image>) -> OwnGutter {
        let (w, h) = (stored.width, stored.height);
        assert_eq!(own.len(), level_count(w, h), "OwnGutter: box's whole chain");
        let touched: Vec<bool> = areas.iter().map(|&a| a > 0.0).collect();
        let regions = Regions::new(stored, &touched, edges);
        let report = regions.report();
        let mut eligible = vec![regions
            .label
            .iter()
            .map(|&l| l != u32::MAX && regions.continues[l as usize])
            .collect::<Vec<bool>>()];
        drop(regions);
        let (mut lw, mut lh) = (w, h);
        for l in 1..own.len() {
            let (nw, nh) = level_size(w, h, l);
            let next = all_under(eligible.last().unwrap(), lw, lh, nw, nh);
            eligible.push(next);
            (lw, lh) = (nw, nh);
        }
        OwnGutter {
            eligible,
            own,
            report,
        }
    }

    /// What the continuation test decided.
    pub fn report(&self) -> OwnReport {
        self.report
    }

    /// Per texel of level `l`: whether it may take level 0's own value.
    pub fn eligible(&self, l: usize) -> &[bool] {
        &self.eligible[l]
    }

    /// `box`'s level `l`: the own values.
    pub fn own(&self, l: usize) -> &Image {
        &self.own[l]
    }

    /// Sets every texel of levels `1..L` that the method's gutter filling set (`filled[l]`;
    /// an empty mask: none) and that may take level 0's own value to `box`'s value. Solved
    /// texels and level 0 are left as they are.
    pub fn keep(&self, levels: &mut [Image], filled: &[Vec<bool>]) {
        assert_eq!(levels.len(), self.own.len(), "OwnGutter::keep: one chain");
        for (l, level) in levels.iter_mut().enumerate().skip(1) {
            let Some(filled) = filled.get(l).filter(|f| !f.is_empty()) else {
                continue;
            };
            let (own, eligible) = (&self.own[l], &self.eligible[l]);
            let (w, ch) = (level.width, level.channels);
            assert_eq!(
                (own.width, own.channels),
                (w, ch),
                "OwnGutter::keep: level size"
            );
            let row = |y: usize, data: &mut [f32]| {
                for x in 0..w {
                    let k = y * w + x;
                    if filled[k] && eligible[k] {
                        data[x * ch..(x + 1) * ch].copy_from_slice(own.texel(x, y));
                    }
                }
            };
            for_each_row(&mut level.data, w * ch, row);
        }
    }
}

/// Level `l + 1`'s flags from level `l`'s: a coarse texel is set when every fine texel its
/// footprint overlaps is (the footprints of [`crate::resample::box_reduce`]).
fn all_under(fine: &[bool], w: usize, h: usize, nw: usize, nh: usize) -> Vec<bool> {
    // Coarse index `X` overlaps fine indices `floor(X n / m) ..= ceil((X + 1) n / m) - 1`.
    let span = |x: usize, m: usize, n: usize| {
        let lo = x * n / m;
        let hi = ((x + 1) * n).div_ceil(m) - 1;
        (lo, hi.max(lo))
    };
    let mut out = vec![false; nw * nh];
    for y in 0..nh {
        let (y0, y1) = span(y, nh, h);
        for x in 0..nw {
            let (x0, x1) = span(x, nw, w);
            out[y * nw + x] =
                (y0..=y1).all(|yy| fine[yy * w + x0..=yy * w + x1].iter().all(|&f| f));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;

    const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];
    const STEP: f32 = 1.0 / 255.0;

    /// Touched texels: two rectangles (charts), the rest empty.
    fn charts(w: usize, h: usize) -> Vec<bool> {
        let mut t = vec![false; w * h];
        for (x0, y0, x1, y1) in [
            (w / 8, h / 6, w / 2, h / 2),
            (2 * w / 3, h / 3, w - 2, h - 3),
        ] {
            for y in y0..y1 {
                for x in x0..x1 {
                    t[y * w + x] = true;
                }
            }
        }
        t
    }

    /// Noise inside the charts, `border` on the charts' texels within 3 of the empty space and
    /// `background` on the empty space.
    fn painted(w: usize, h: usize, touched: &[bool], border: &[f32], background: &[f32]) -> Image {
        let ch = border.len();
        let mut img = Image::filled(w, h, background);
        let mut s = 12345u64;
        for y in 0..h {
            for x in 0..w {
                if !touched[y * w + x] {
                    continue;
                }
                let inner = (-3i64..=3).all(|dy| {
                    (-3i64..=3).all(|dx| {
                        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                        (0..w as i64).contains(&xx)
                            && (0..h as i64).contains(&yy)
                            && touched[yy as usize * w + xx as usize]
                    })
                });
                let t = img.texel_mut(x, y);
                if inner {
                    for v in t.iter_mut() {
                        s = s
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        *v = (s >> 40) as f32 / (1u64 << 24) as f32;
                    }
                } else {
                    t.copy_from_slice(&border[..ch]);
                }
            }
        }
        img
    }

    #[test]
    fn regions_are_the_8_connected_components_through_the_edge_modes() {
        for &(w, h) in &[(1usize, 1usize), (1, 7), (9, 1), (13, 11), (32, 20)] {
            for mode in MODES {
                let edges = Edges::both(mode);
                let touched: Vec<bool> = (0..w * h).map(|k| (k * 7 + k / 5) % 3 == 0).collect();
                let at = |x: usize, y: usize, dx: i64, dy: i64| {
                    edges.v.index(y as i64 + dy, h) * w + edges.u.index(x as i64 + dx, w)
                };
                let label = components(&touched, w, h, &at);
                // Union-find over every pair of empty 8-neighbours, by the edge modes.
                let mut parent: Vec<usize> = (0..w * h).collect();
                fn find(p: &mut [usize], mut k: usize) -> usize {
                    while p[k] != k {
                        p[k] = p[p[k]];
                        k = p[k];
                    }
                    k
                }
                for y in 0..h {
                    for x in 0..w {
                        for dy in -1..=1 {
                            for dx in -1..=1 {
                                let (a, b) = (y * w + x, at(x, y, dx, dy));
                                if !touched[a] && !touched[b] {
                                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                                    parent[ra] = rb;
                                }
                            }
                        }
                    }
                }
                for a in 0..w * h {
                    assert_eq!(touched[a], label[a] == u32::MAX);
                    for b in 0..w * h {
                        if !touched[a] && !touched[b] {
                            let same = find(&mut parent, a) == find(&mut parent, b);
                            assert_eq!(same, label[a] == label[b], "{w}x{h} {mode} {a} {b}");
                        }
                    }
                }
                // Labels are 0.. in scan order.
                let mut next = 0;
                for &l in label.iter().filter(|&&l| l != u32::MAX) {
                    assert!(l <= next);
                    next = next.max(l + 1);
                }
            }
        }
    }

    #[test]
    fn repeat_joins_the_empty_space_across_the_border_and_clamp_does_not() {
        // A chart spanning the whole height at x in [3, 6): the empty space is cut in two
        // unless it wraps around in u.
        let (w, h) = (12, 5);
        let touched: Vec<bool> = (0..w * h).map(|k| (3..6).contains(&(k % w))).collect();
        let img = Image::filled(w, h, &[0.5]);
        for (mode, regions) in [
            (EdgeMode::Repeat, 1),
            (EdgeMode::Clamp, 2),
            (EdgeMode::Mirror, 2),
        ] {
            let r = Regions::new(&img, &touched, Edges::both(mode));
            assert_eq!(r.continues.len(), regions, "{mode}");
            assert!(r.continues.iter().all(|&c| c), "{mode}");
        }
    }

    #[test]
    fn a_background_in_the_charts_colour_continues_them() {
        for &(w, h) in &[(64usize, 64usize), (45, 30), (37, 20)] {
            for mode in MODES {
                let touched = charts(w, h);
                let cream = [0.95, 0.9, 0.85];
                let img = painted(w, h, &touched, &cream, &cream);
                let r = Regions::new(&img, &touched, Edges::both(mode));
                assert!(!r.continues.is_empty());
                assert!(r.continues.iter().all(|&c| c), "{w}x{h} {mode}");
                let rep = r.report();
                assert_eq!(rep.own_texels, rep.empty_texels);
                assert_eq!(rep.continuing, rep.regions);
            }
        }
    }

    #[test]
    fn one_step_off_continues_two_steps_off_does_not_in_any_channel() {
        let (w, h) = (40, 36);
        let touched = charts(w, h);
        let chart = [0.4, 0.5, 0.6, 0.8];
        for ch in [1usize, 3, 4] {
            for c in 0..ch {
                for (steps, continues) in
                    [(1.0f32, true), (-1.0, true), (2.0, false), (-2.0, false)]
                {
                    let mut bg = chart;
                    bg[c] += steps * STEP;
                    let img = painted(w, h, &touched, &chart[..ch], &bg[..ch]);
                    for mode in MODES {
                        let r = Regions::new(&img, &touched, Edges::both(mode));
                        assert!(
                            r.continues.iter().all(|&x| x == continues),
                            "{ch} channels, channel {c} {steps} steps, {mode}: {:?}",
                            r.continues
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_ring_of_chart_colour_around_another_colour_does_not_continue() {
        // The charts' colour on the empty texels within one texel of a chart (the seams agree),
        // magenta beyond: the inside test refuses it, and so it does a colour 2 or 2.5 steps
        // off the charts' in one channel instead of magenta.
        let (w, h) = (48, 40);
        let touched = charts(w, h);
        let green = [0.2, 0.9, 0.4];
        for far in [
            [1.0, 0.0, 1.0],
            [0.2, 0.9, 0.4 + 2.0 * STEP],
            [0.2, 0.9 - 2.5 * STEP, 0.4],
        ] {
            let mut img = Image::filled(w, h, &far);
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let near = (-1..=1).any(|dy: i64| {
                        (-1..=1).any(|dx: i64| {
                            let (xx, yy) =
                                ((x + dx).rem_euclid(w as i64), (y + dy).rem_euclid(h as i64));
                            touched[yy as usize * w + xx as usize]
                        })
                    });
                    if near {
                        img.texel_mut(x as usize, y as usize)
                            .copy_from_slice(&green);
                    }
                }
            }
            let r = Regions::new(&img, &touched, Edges::both(EdgeMode::Repeat));
            assert_eq!(r.continues, vec![false], "{far:?}");
        }
    }

    #[test]
    fn a_chart_texture_dilated_into_the_empty_space_continues() {
        // What bakers do: every empty texel copies the chart texel nearest to it (breadth
        // first from the charts), over noise that differs from texel to texel.
        for mode in MODES {
            let (w, h) = (50, 34);
            let edges = Edges::both(mode);
            let touched = charts(w, h);
            let mut img = painted(w, h, &touched, &[0.0; 3], &[0.0; 3]);
            let mut s = 99u64;
            for k in 0..w * h {
                if touched[k] {
                    for v in &mut img.data[k * 3..k * 3 + 3] {
                        s = s
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        *v = (s >> 40) as f32 / (1u64 << 24) as f32;
                    }
                }
            }
            let mut done = touched.clone();
            let mut front: Vec<usize> = (0..w * h).filter(|&k| touched[k]).collect();
            while !front.is_empty() {
                let mut next = Vec::new();
                for &k in &front {
                    let (x, y) = (k % w, k / w);
                    for (dx, dy) in [
                        (1, 0),
                        (-1, 0),
                        (0, 1),
                        (0, -1),
                        (1, 1),
                        (-1, -1),
                        (1, -1),
                        (-1, 1),
                    ] {
                        let j =
                            edges.v.index(y as i64 + dy, h) * w + edges.u.index(x as i64 + dx, w);
                        if !done[j] {
                            done[j] = true;
                            let v = img.data[k * 3..k * 3 + 3].to_vec();
                            img.data[j * 3..j * 3 + 3].copy_from_slice(&v);
                            next.push(j);
                        }
                    }
                }
                front = next;
            }
            let r = Regions::new(&img, &touched, edges);
            assert!(r.continues.iter().all(|&c| c), "{mode}");
            // Noise in the empty space instead does not continue.
            let noise = painted(w, h, &touched, &[0.3; 3], &[0.3; 3]);
            let mut bad = noise.clone();
            for k in (0..w * h).filter(|&k| !touched[k]) {
                bad.data[k * 3] = ((k * 7919) % 256) as f32 / 255.0;
            }
            assert!(
                Regions::new(&bad, &touched, edges)
                    .continues
                    .iter()
                    .all(|&c| !c),
                "{mode}"
            );
        }
    }

    #[test]
    fn each_region_is_decided_on_its_own() {
        // A frame chart around a hole: the hole and the outside are two regions; magenta in
        // the hole only.
        let (w, h) = (40, 40);
        let mut touched = vec![false; w * h];
        for y in 8..32 {
            for x in 8..32 {
                touched[y * w + x] = !(14..26).contains(&x) || !(14..26).contains(&y);
            }
        }
        let grey = [0.5, 0.5, 0.5];
        let mut img = Image::filled(w, h, &grey);
        for y in 16..24 {
            for x in 16..24 {
                img.texel_mut(x, y).copy_from_slice(&[1.0, 0.0, 1.0]);
            }
        }
        for mode in MODES {
            let r = Regions::new(&img, &touched, Edges::both(mode));
            assert_eq!(r.continues.len(), 2);
            let (outside, hole) = (r.label[0] as usize, r.label[20 * w + 20] as usize);
            assert!(r.continues[outside] && !r.continues[hole], "{mode}");
            let rep = r.report();
            assert_eq!(rep.empty_texels - rep.own_texels, 12 * 12);
        }
    }

    #[test]
    fn a_level_may_take_its_own_value_when_its_whole_footprint_may() {
        for &(w, h) in &[(16usize, 16usize), (13, 7), (5, 9), (1, 6), (33, 2)] {
            let fine: Vec<bool> = (0..w * h).map(|k| (k * 5 + k / 3) % 7 != 0).collect();
            let (nw, nh) = level_size(w, h, 1);
            let coarse = all_under(&fine, w, h, nw, nh);
            for y in 0..nh {
                for x in 0..nw {
                    // Brute force: every fine texel whose square overlaps the coarse one.
                    let want = (0..h).all(|fy| {
                        (0..w).all(|fx| {
                            let overlaps = fx * nw < (x + 1) * w
                                && (fx + 1) * nw > x * w
                                && fy * nh < (y + 1) * h
                                && (fy + 1) * nh > y * h;
                            !overlaps || fine[fy * w + fx]
                        })
                    });
                    assert_eq!(coarse[y * nw + x], want, "{w}x{h} ({x},{y})");
                }
            }
        }
    }

    #[test]
    fn keep_replaces_only_the_filled_texels_that_may_take_their_own_value() {
        let (w, h) = (24, 20);
        let touched = charts(w, h);
        let cream = [0.9, 0.8, 0.7];
        let img = painted(w, h, &touched, &cream, &cream);
        let areas: Vec<f64> = touched.iter().map(|&t| if t { 1.0 } else { 0.0 }).collect();
        let n = level_count(w, h);
        let sizes: Vec<(usize, usize)> = (0..n).map(|l| level_size(w, h, l)).collect();
        let own: Vec<Image> = sizes
            .iter()
            .map(|&(a, b)| Image::filled(a, b, &[0.25; 3]))
            .collect();
        let g = OwnGutter::new(&img, &areas, Edges::default(), own);
        assert_eq!(g.report().own_texels, g.report().empty_texels);
        let mut levels: Vec<Image> = sizes
            .iter()
            .map(|&(a, b)| Image::filled(a, b, &[0.75; 3]))
            .collect();
        // Every other texel filled, level 1 with no mask at all.
        let filled: Vec<Vec<bool>> = sizes
            .iter()
            .enumerate()
            .map(|(l, &(a, b))| match l {
                0 | 1 => Vec::new(),
                _ => (0..a * b).map(|k| k % 2 == 0).collect(),
            })
            .collect();
        g.keep(&mut levels, &filled);
        assert!(levels[0]
            .data
            .iter()
            .chain(&levels[1].data)
            .all(|&v| v == 0.75));
        for l in 2..n {
            for k in 0..levels[l].texels() {
                let want = if filled[l][k] && g.eligible(l)[k] {
                    0.25
                } else {
                    0.75
                };
                assert_eq!(levels[l].data[k * 3], want, "level {l} texel {k}");
            }
        }
        assert!(g.eligible(2).iter().any(|&e| e));
    }
}
