//! Own gutters through the chain stage (docs/design.md section 3, "Own gutters"): level 0's
//! own empty-space content is kept, filtered as `box` filters it, in the regions that continue
//! their charts, and push-pull stays everywhere else; every method, edge mode and band, on
//! generated atlases of odd and even sizes.

use crate::common::{self, stage};

use glam::DVec2;
use pamip::gutter::{Gutter, GutterFill};
use pamip::image::{level_count, level_size};
use pamip::{EdgeMode, Edges, Image, Mesh, Method, SurfaceMeasure};

const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];
const SIZES: [(usize, usize); 3] = [(64, 64), (45, 30), (37, 20)];
const STEP: f32 = 1.0 / 255.0;
const CREAM: [f32; 3] = [0.95, 0.9, 0.85];

/// Per level, the texels some level-0 texel the surface touches lies under (level by level, as
/// `box` reduces: a coarse texel is touched when a fine one it overlaps is).
fn touched_levels(areas: &[f64], w: usize, h: usize) -> Vec<Vec<bool>> {
    let mut out = vec![areas.iter().map(|&a| a > 0.0).collect::<Vec<bool>>()];
    for l in 1..level_count(w, h) {
        let ((fw, fh), (cw, chh)) = (level_size(w, h, l - 1), level_size(w, h, l));
        let span = |x: usize, n: usize, m: usize| {
            (x * m / n, (((x + 1) * m).div_ceil(n) - 1).max(x * m / n))
        };
        let fine = out.last().unwrap();
        let mut next = vec![false; cw * chh];
        for y in 0..fh {
            for x in 0..fw {
                if fine[y * fw + x] {
                    let ((x0, x1), (y0, y1)) = (span(x, fw, cw), span(y, fh, chh));
                    for yy in y0..=y1 {
                        for xx in x0..=x1 {
                            next[yy * cw + xx] = true;
                        }
                    }
                }
            }
        }
        out.push(next);
    }
    out
}

/// Texels of level `l` with no touched texel among their 8 neighbours (through the edge
/// modes): every method fills them.
fn far(touched: &[bool], lw: usize, lh: usize, edges: Edges, x: usize, y: usize) -> bool {
    let a: Vec<f64> = touched.iter().map(|&t| f64::from(u8::from(t))).collect();
    !common::near_surface(&a, lw, lh, edges, x, y, 1)
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn a_background_that_continues_the_charts_is_kept_as_box_filters_it() {
    // Spot's case: the charts painted into a flat background of their own colour. Every
    // surface method's texels away from the surface are box's, at every level (in the band and
    // in the flat blocks beyond it, whose colour is the background's own); push-pull's are not.
    let mesh = common::atlas();
    for (w, h) in SIZES {
        for mode in MODES {
            let edges = Edges::both(mode);
            let img = common::painted_atlas(&mesh, w, h, edges, &CREAM, 3);
            let areas = SurfaceMeasure::measure(&mesh, w, h, edges, pamip::measure::Needs::AREAS)
                .unwrap()
                .texel_areas();
            let touched = touched_levels(&areas, w, h);
            for band in [Gutter::Band(0), Gutter::default(), Gutter::Band(16)] {
                let (own, report) = stage(&mesh, &img, edges, band, GutterFill::Own);
                let report = report.expect("the test ran");
                assert_eq!(report.continuing, report.regions, "{w}x{h} {mode}");
                assert_eq!(report.own_texels, report.empty_texels);
                let (pushed, none) = stage(&mesh, &img, edges, band, GutterFill::PushPull);
                assert!(none.is_none());
                let boxed = &own[0];
                for (i, m) in Method::ALL.iter().enumerate() {
                    if !m.uses_surface() {
                        assert_eq!(own[i], pushed[i], "{m}: image-space methods never change");
                        continue;
                    }
                    let mut pushed_differs = false;
                    for l in 1..boxed.len() {
                        let (lw, lh) = level_size(w, h, l);
                        for y in 0..lh {
                            for x in 0..lw {
                                if !far(&touched[l], lw, lh, edges, x, y) {
                                    continue;
                                }
                                let (b, o) = (boxed[l].texel(x, y), own[i][l].texel(x, y));
                                assert!(
                                    max_diff(b, o) <= 1e-6,
                                    "{m} {w}x{h} {mode} {band} level {l} ({x},{y}): {o:?} vs box {b:?}"
                                );
                                pushed_differs |= max_diff(b, pushed[i][l].texel(x, y)) > 1e-3;
                            }
                        }
                    }
                    assert!(
                        pushed_differs,
                        "{m} {w}x{h} {mode} {band}: push-pull should differ"
                    );
                    assert_eq!(own[i][0], boxed[0], "{m}: level 0 never changes");
                }
            }
        }
    }
}

#[test]
fn a_background_that_does_not_continue_the_charts_keeps_push_pull() {
    // Magenta, and a background two 8-bit steps off the charts' colour, beyond a ring of the
    // charts' colour: every chain is the push-pull one, bit for bit.
    let chart = [0.2f32, 0.9, 0.4];
    for far in [
        [1.0, 0.0, 1.0],
        [0.2, 0.9 - 2.0 * STEP, 0.4],
        [0.2 + 2.0 * STEP, 0.9, 0.4],
    ] {
        for mesh in [common::atlas(), common::sparse()] {
            for (w, h) in SIZES {
                for mode in MODES {
                    let edges = Edges::both(mode);
                    let img = common::ringed_atlas(&mesh, w, h, edges, &chart, &far);
                    let (own, report) =
                        stage(&mesh, &img, edges, Gutter::default(), GutterFill::Own);
                    let (pushed, _) =
                        stage(&mesh, &img, edges, Gutter::default(), GutterFill::PushPull);
                    let report = report.unwrap();
                    assert!(report.regions > 0);
                    assert_eq!(report.continuing, 0, "{far:?} {w}x{h} {mode}");
                    assert_eq!(report.own_texels, 0);
                    assert!(own == pushed, "{far:?} {w}x{h} {mode}");
                }
            }
        }
    }
}

#[test]
fn a_background_one_step_off_the_charts_is_kept_and_bleeds_at_most_that_step() {
    // Within the tolerance, a background is the charts' own colour: kept, and no texel of any
    // level strays from the charts' colour by more than the step.
    let chart = [0.2f32, 0.9, 0.4];
    let far = [0.2, 0.9 + STEP, 0.4];
    let mesh = common::atlas();
    for (w, h) in SIZES {
        for mode in MODES {
            let edges = Edges::both(mode);
            let img = common::ringed_atlas(&mesh, w, h, edges, &chart, &far);
            let (own, report) = stage(&mesh, &img, edges, Gutter::default(), GutterFill::Own);
            let report = report.unwrap();
            assert_eq!(report.continuing, report.regions, "{w}x{h} {mode}");
            for (m, chain) in Method::ALL.iter().zip(&own) {
                if !m.uses_surface() {
                    continue;
                }
                for (l, level) in chain.iter().enumerate().skip(1) {
                    for t in level.data.chunks(3) {
                        let ok = (t[0] - 0.2).abs() < 1e-5
                            && t[1] > 0.9 - 1e-5
                            && t[1] < 0.9 + STEP + 1e-5
                            && (t[2] - 0.4).abs() < 1e-5;
                        assert!(ok, "{m} {w}x{h} {mode} level {l}: {t:?}");
                    }
                }
            }
        }
    }
}

/// A frame chart around a hole, beside the atlas's charts: the hole is a region of its own.
fn frame() -> Mesh {
    let v = DVec2::new;
    let mut triangles = Vec::new();
    for (a, b) in [
        (v(0.2, 0.2), v(0.8, 0.4)),
        (v(0.2, 0.6), v(0.8, 0.8)),
        (v(0.2, 0.4), v(0.4, 0.6)),
        (v(0.6, 0.4), v(0.8, 0.6)),
    ] {
        let size = b - a;
        triangles.extend(common::chart(a, b, size.x * 3.0, size.y * 3.0, 3, 0.0, 0.0));
    }
    Mesh { triangles }
}

#[test]
fn each_region_of_the_empty_space_is_decided_on_its_own() {
    // Outside the frame, Spot's case (kept); in the hole, magenta beyond a ring of the frame's
    // border colour (push-pull). At every level, the texels over the hole are push-pull's and
    // the texels far outside are box's.
    let mesh = frame();
    for (w, h) in [(64usize, 64usize), (61, 50)] {
        for mode in MODES {
            let edges = Edges::both(mode);
            let mut img = common::painted_atlas(&mesh, w, h, edges, &CREAM, 5);
            let areas = SurfaceMeasure::measure(&mesh, w, h, edges, pamip::measure::Needs::AREAS)
                .unwrap()
                .texel_areas();
            let centre = |x: usize, n: usize| (x as f64 + 0.5) / n as f64;
            let hole: Vec<bool> = (0..w * h)
                .map(|k| {
                    let (u, v) = (centre(k % w, w), centre(k / w, h));
                    areas[k] == 0.0 && (0.4..0.6).contains(&u) && (0.4..0.6).contains(&v)
                })
                .collect();
            for y in 0..h {
                for x in 0..w {
                    if hole[y * w + x] && !common::near_surface(&areas, w, h, edges, x, y, 1) {
                        img.texel_mut(x, y).copy_from_slice(&[1.0, 0.0, 1.0]);
                    }
                }
            }
            let (own, report) = stage(&mesh, &img, edges, Gutter::Band(16), GutterFill::Own);
            let (pushed, _) = stage(&mesh, &img, edges, Gutter::Band(16), GutterFill::PushPull);
            let report = report.unwrap();
            assert_eq!(
                (report.regions, report.continuing),
                (2, 1),
                "{w}x{h} {mode}"
            );
            assert_eq!(
                report.empty_texels - report.own_texels,
                hole.iter().filter(|&&x| x).count()
            );
            let touched = touched_levels(&areas, w, h);
            // Per level: the texels whose whole footprint lies in the hole, or outside it.
            let mut in_hole = hole.clone();
            let mut outside: Vec<bool> = (0..w * h).map(|k| areas[k] == 0.0 && !hole[k]).collect();
            for l in 1..own[0].len() {
                let ((fw, fh), (lw, lh)) = (level_size(w, h, l - 1), level_size(w, h, l));
                let all = |fine: &[bool]| -> Vec<bool> {
                    (0..lw * lh)
                        .map(|k| {
                            let (x, y) = (k % lw, k / lw);
                            let (x0, x1) = (x * fw / lw, ((x + 1) * fw).div_ceil(lw) - 1);
                            let (y0, y1) = (y * fh / lh, ((y + 1) * fh).div_ceil(lh) - 1);
                            (y0..=y1).all(|yy| (x0..=x1).all(|xx| fine[yy * fw + xx]))
                        })
                        .collect()
                };
                in_hole = all(&in_hole);
                outside = all(&outside);
                let (mut holes, mut outs) = (0, 0);
                for (i, m) in Method::ALL.iter().enumerate() {
                    if !m.uses_surface() {
                        continue;
                    }
                    for y in 0..lh {
                        for x in 0..lw {
                            let k = y * lw + x;
                            if !far(&touched[l], lw, lh, edges, x, y) {
                                continue;
                            }
                            let o = own[i][l].texel(x, y);
                            if in_hole[k] {
                                assert_eq!(
                                    o,
                                    pushed[i][l].texel(x, y),
                                    "{m} {w}x{h} {mode} level {l} ({x},{y})"
                                );
                                holes += 1;
                            } else if outside[k] {
                                let b = own[0][l].texel(x, y);
                                assert!(
                                    max_diff(o, b) <= 1e-6,
                                    "{m} {w}x{h} {mode} level {l} ({x},{y})"
                                );
                                outs += 1;
                            }
                        }
                    }
                }
                if l == 1 {
                    assert!(
                        holes > 0 && outs > 0,
                        "{w}x{h} {mode}: both regions checked"
                    );
                }
            }
        }
    }
}

#[test]
fn own_gutters_are_identical_for_any_thread_count() {
    let mesh = common::atlas();
    let edges = Edges::both(EdgeMode::Repeat);
    let img = common::painted_atlas(&mesh, 45, 30, edges, &CREAM, 7);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| stage(&mesh, &img, edges, Gutter::default(), GutterFill::Own))
    };
    let (one, report) = run(1);
    assert!(report.unwrap().own_texels > 0);
    let bits = |c: &Vec<Vec<Image>>| -> Vec<u32> {
        c.iter()
            .flatten()
            .flat_map(|l| l.data.iter().map(|x| x.to_bits()))
            .collect()
    };
    for threads in [2, 3] {
        let (got, r) = run(threads);
        assert_eq!(r, report);
        assert!(bits(&got) == bits(&one), "{threads} threads");
    }
}
