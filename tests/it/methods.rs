//! Properties every mip method must have (docs/design.md section 3).

use crate::common;

use pamip::gutter::{Gutter, GutterFill};
use pamip::image::level_count;
use pamip::measure::Needs;
use pamip::method::{Method, MipBuilder};
use pamip::{EdgeMode, Edges, Image, Mesh, SurfaceMeasure};

const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];

use common::all_chains as chains;

#[test]
fn constant_texture_stays_constant_everywhere() {
    let value = [0.3f32, 0.75, 0.1, 1.0];
    for mesh in [common::atlas(), common::sparse()] {
        for (w, h) in [(32, 32), (37, 20), (8, 1)] {
            for mode in MODES {
                let img = Image::filled(w, h, &value);
                for (m, chain) in chains(&mesh, &img, Edges::both(mode)) {
                    assert_eq!(chain.levels.len(), pamip::image::level_count(w, h));
                    for (l, level) in chain.levels.iter().enumerate() {
                        let (lw, lh) = pamip::image::level_size(w, h, l);
                        assert_eq!((level.width, level.height), (lw, lh));
                        for (i, x) in level.data.iter().enumerate() {
                            let want = value[i % 4];
                            assert!((x - want).abs() < 1e-5, "{m} {mode} {w}x{h} level {l}: {x}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn pam_box_equals_box_on_an_isometric_square() {
    let img = common::noise(32, 16, 3, 1);
    for mode in MODES {
        let edges = Edges::both(mode);
        let all = chains(&common::square(1.0), &img, edges);
        let get = |m: Method| &all.iter().find(|c| c.0 == m).unwrap().1;
        for (a, b) in get(Method::PamBox)
            .levels
            .iter()
            .zip(&get(Method::Box).levels)
        {
            for (x, y) in a.data.iter().zip(&b.data) {
                assert!((x - y).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn pam_box_follows_the_stretch() {
    // Texels near u = 0 carry more surface; a horizontal ramp texture 0 -> 1 in u: pam-box
    // weights low-u texels more, so each level-1 texel is below box's mean.
    let (w, h) = (16, 4);
    let img = Image::from_fn(w, h, 1, |x, _, t| t[0] = x as f32 / (w - 1) as f32);
    let edges = Edges::both(EdgeMode::Clamp);
    let all = chains(&common::square(2.0), &img, edges);
    let get = |m: Method| &all.iter().find(|c| c.0 == m).unwrap().1;
    let (pb, bx) = (&get(Method::PamBox).levels[1], &get(Method::Box).levels[1]);
    for (x, y) in pb.data.iter().zip(&bx.data) {
        assert!(x < y, "pam-box {x} should be below box {y}");
    }
}

/// Texture: chart colour on texels within one texel of the surface, magenta elsewhere.
fn magenta_atlas(mesh: &Mesh, w: usize, h: usize, edges: Edges) -> Image {
    common::ringed_atlas(mesh, w, h, edges, &[0.2, 0.9, 0.4], &[1.0, 0.0, 1.0])
}

#[test]
fn no_empty_space_colour_reaches_the_surface() {
    // Gutter filling spreads the charts' own colour: no background colour at any level >= 1,
    // through the chain stage with every band and fill (the flat colour of the blocks no sample
    // reaches is the charts' too). The backgrounds: magenta, and colours two 8-bit steps off
    // the charts' in one channel, which the own gutter's continuation test must refuse as
    // surely as magenta (docs/design.md section 3, "Own gutters").
    let step = 1.0 / 255.0;
    let chart = [0.2f32, 0.9, 0.4];
    let backgrounds = [
        [1.0, 0.0, 1.0],
        [0.2 + 2.0 * step, 0.9, 0.4],
        [0.2, 0.9 - 2.0 * step, 0.4],
        [0.2, 0.9, 0.4 + 2.0 * step],
    ];
    for far in backgrounds {
        for mode in MODES {
            let edges = Edges::both(mode);
            for (w, h) in [(64, 64), (45, 30)] {
                let mesh = common::atlas();
                let img = common::ringed_atlas(&mesh, w, h, edges, &chart, &far);
                let areas = SurfaceMeasure::measure(&mesh, w, h, edges, Needs::AREAS).unwrap();
                let narrowest = Gutter::Band(0).reach(&areas).unwrap();
                // The atlas has empty space that the narrowest band flattens.
                assert!((1..level_count(w, h)).any(|l| narrowest.kept_fraction(l) < 1.0));
                for (gutter, fill) in [
                    (Gutter::Full, GutterFill::PushPull),
                    (Gutter::Band(0), GutterFill::Own),
                    (Gutter::Band(0), GutterFill::PushPull),
                    (Gutter::default(), GutterFill::Own),
                    (Gutter::default(), GutterFill::PushPull),
                ] {
                    let (chains, _) = common::stage(&mesh, &img, edges, gutter, fill);
                    for (m, levels) in Method::ALL.iter().zip(&chains) {
                        if !m.uses_surface() {
                            continue;
                        }
                        for (l, level) in levels.iter().enumerate().skip(1) {
                            for t in level.data.chunks(3) {
                                let d = (t[0] - chart[0]).abs()
                                    + (t[1] - chart[1]).abs()
                                    + (t[2] - chart[2]).abs();
                                assert!(
                                    d < 1e-4,
                                    "{far:?} {m} {gutter} {fill} {mode} {w}x{h} level {l}: {t:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn box_lets_the_empty_space_in() {
    // The baseline shows the problem the PAM methods solve: the test above would fail for it.
    let edges = Edges::both(EdgeMode::Clamp);
    let mesh = common::atlas();
    let img = magenta_atlas(&mesh, 64, 64, edges);
    let chain = &chains(&mesh, &img, edges)[0].1;
    let magenta = chain.levels[3]
        .data
        .chunks(3)
        .filter(|t| t[1] < 0.8)
        .count();
    assert!(magenta > 0);
}

#[test]
fn output_is_identical_for_any_thread_count() {
    // Every method's chain and the objective of one, bit for bit (the solvers' reductions are
    // fixed chunks summed in order).
    let mesh = common::atlas();
    let img = common::noise(96, 80, 3, 2);
    let run = |threads: usize| {
        common::on_threads(threads, || {
            let all = chains(&mesh, &img, Edges::both(EdgeMode::Repeat));
            let measure = SurfaceMeasure::new(&mesh, 96, 80, Edges::both(EdgeMode::Repeat));
            let e = pamip::method::objective::Objective::new(&measure, &img).trilinear(&all[0].1);
            let levels: Vec<_> = all.into_iter().map(|(_, c)| c.levels).collect();
            (levels, e.to_bits())
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn the_method_table_answers_every_question_about_a_method() {
    use pamip::method::table::TABLE;
    assert_eq!(Method::ALL.len(), TABLE.len());
    let mut names = std::collections::HashSet::new();
    for (i, (&m, row)) in Method::ALL.iter().zip(&TABLE).enumerate() {
        assert_eq!(m, row.method, "row {i}");
        assert_eq!(m.info().name, row.name);
        assert!(names.insert(m.name()), "{m}: name taken");
        // The command line's name is the one Display writes and FromStr reads.
        assert_eq!(m.to_string(), row.name);
        assert_eq!(row.name.parse::<Method>(), Ok(m));
        assert!(!m.description().is_empty() && !m.description().contains('\n'));
        assert_eq!(m.uses_surface(), row.needs != Needs::NOTHING, "{m}");
        assert_eq!(m.needs_moments(), row.needs.moments, "{m}");
        // Only pam-render shapes its targets by the stretch.
        assert_eq!(row.needs.stretch, m == Method::PamRender, "{m}");
        // The image-space baselines ignore the mesh; every `pam-*` method reads it.
        assert_eq!(
            m.uses_surface(),
            !matches!(
                m,
                Method::Box | Method::Tent | Method::Lanczos3 | Method::Kaiser
            )
        );
        assert_eq!(
            m.needs_moments(),
            m.name().starts_with("pam-") && m != Method::PamBox
        );
        assert_eq!(
            m.shown_in_eval(),
            !matches!(m, Method::Tent | Method::Lanczos3),
            "{m}"
        );
        assert_eq!(
            pamip::limits::method_bytes(m, 64, 32, 3),
            (row.memory)(64, 32, 3),
            "{m}"
        );
    }
    let err = "pam-nothing".parse::<Method>().unwrap_err();
    assert!(err.contains("pam-trilinear-constrained"), "{err}");
}

#[test]
fn a_method_without_the_measure_it_needs_is_an_internal_error() {
    let img = common::noise(16, 8, 3, 4);
    let edges = Edges::both(EdgeMode::Repeat);
    let areas = SurfaceMeasure::measure(&common::atlas(), 16, 8, edges, Needs::AREAS).unwrap();
    let other = SurfaceMeasure::new(&common::atlas(), 8, 8, edges);
    for m in Method::ALL {
        let plain = MipBuilder::new(&img, edges).build(m);
        let thin = MipBuilder::new(&img, edges).with_measure(&areas).build(m);
        let wrong = MipBuilder::new(&img, edges).with_measure(&other).build(m);
        if m.uses_surface() {
            // A caller's bug, reported as such (not a usage error, not a panic).
            for r in [&plain, &wrong] {
                assert!(matches!(r, Err(pamip::Error::Internal(_))), "{m}: {r:?}");
            }
            assert_eq!(
                matches!(thin, Err(pamip::Error::Internal(_))),
                m.needs_moments(),
                "{m}"
            );
        } else {
            // Image-space methods ignore whatever measure they are given.
            let want = plain.unwrap().levels;
            assert_eq!(want.len(), pamip::image::level_count(16, 8));
            assert_eq!(thin.unwrap().levels, want, "{m}");
            assert_eq!(wrong.unwrap().levels, want, "{m}");
        }
    }
}

#[test]
fn kaiser_makes_each_level_from_the_previous_one_within_the_bounds() {
    use pamip::image::{level_count, level_size};
    use pamip::resample::kaiser_level;
    // Hard edges (a step, in x, beside rows alternating in y): the windowed sinc overshoots
    // them, and the bounds clip every level before the next is made from it (as basisu's
    // resampler does).
    for (w, h) in [(32, 32), (37, 20), (8, 1), (451, 3)] {
        let mut img = Image::new(w, h, 2);
        for y in 0..h {
            for x in 0..w {
                let v = if x < w / 2 || y % 2 == 0 { 1.0 } else { 0.0 };
                img.texel_mut(x, y).copy_from_slice(&[v, 1.0 - v]);
            }
        }
        for mode in MODES {
            let edges = Edges::both(mode);
            let chain = MipBuilder::new(&img, edges)
                .with_bounds(0.0, 1.0)
                .build(Method::Kaiser)
                .unwrap();
            assert_eq!(chain.levels.len(), level_count(w, h));
            assert_eq!(chain.levels[0], img);
            let mut overshoot = false;
            for l in 1..chain.levels.len() {
                let (lw, lh) = level_size(w, h, l);
                let mut want = kaiser_level(&chain.levels[l - 1], lw, lh, edges);
                overshoot |= want.data.iter().any(|&x| !(0.0..=1.0).contains(&x));
                want.data.iter_mut().for_each(|x| *x = x.clamp(0.0, 1.0));
                assert_eq!(chain.levels[l], want, "{w}x{h} {mode} level {l}");
            }
            if w >= 32 {
                assert!(overshoot, "{w}x{h} {mode}: the pattern should ring");
            }
            // Without bounds (float data) nothing is clipped.
            let free = MipBuilder::new(&img, edges).build(Method::Kaiser).unwrap();
            let l1 = kaiser_level(&img, level_size(w, h, 1).0, level_size(w, h, 1).1, edges);
            assert_eq!(free.levels[1], l1);
        }
    }
}

/// A checker with one-texel lines: the content on which least-squares fits ring most.
fn checker_lines(w: usize, h: usize) -> Image {
    let mut img = Image::new(w, h, 3);
    for y in 0..h {
        for x in 0..w {
            let v = if x % 9 == 0 || y % 7 == 0 || ((x / 4) + (y / 4)) % 2 == 0 {
                0.95
            } else {
                0.05
            };
            let t = img.texel_mut(x, y);
            t.copy_from_slice(&[v, 1.0 - v, 0.5 * v]);
        }
    }
    img
}

/// pam-render has no overshoot, by construction: on generated atlases (charts of 100-fold
/// density differences, slivers, a lone small chart), on noise and on hard one-texel lines,
/// in every edge mode and for power-of-two and odd sizes, every texel whose hat meets the
/// surface lies within the local range of level 0 under its hat, at every level and for
/// every sampler it can be fitted for.
#[test]
fn pam_render_never_leaves_the_local_range_of_level_0() {
    use pamip::measure::local_range;
    use pamip::method::{FitFor, SolveOptions};
    for mesh in [common::atlas(), common::sparse(), common::square(3.0)] {
        for (w, h) in [(64, 64), (45, 30)] {
            for (k, img) in [common::noise(w, h, 3, 7), checker_lines(w, h)]
                .into_iter()
                .enumerate()
            {
                for mode in MODES {
                    for fit_for in [FitFor::Trilinear, FitFor::Anisotropic, FitFor::Both] {
                        let edges = Edges::both(mode);
                        let measure = SurfaceMeasure::new(&mesh, w, h, edges);
                        let areas = measure.texel_areas();
                        let chain = MipBuilder::new(&img, edges)
                            .with_measure(&measure)
                            .with_solve_options(SolveOptions {
                                fit_for,
                                ..SolveOptions::default()
                            })
                            .build(Method::PamRender)
                            .unwrap();
                        for l in 1..chain.levels.len() {
                            let r = local_range(&img, &areas, edges, l);
                            let level = &chain.levels[l];
                            for (i, v) in level.data.iter().enumerate() {
                                if r.used[i / 3] {
                                    assert!(
                                        *v >= r.lo[i] && *v <= r.hi[i],
                                        "{mode} {w}x{h} content {k} {fit_for} level {l} texel \
                                         {}: {v} outside [{}, {}]",
                                        i / 3,
                                        r.lo[i],
                                        r.hi[i]
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `fit_for` is pam-render's alone: on a stretched chart the three samplers give three
/// different chains, and every other method's chain is the same for all three.
#[test]
fn fit_for_changes_pam_render_only() {
    use pamip::method::{FitFor, SolveOptions};
    let mesh = common::square(3.0);
    let img = common::noise(64, 64, 3, 11);
    let edges = Edges::both(EdgeMode::Repeat);
    let measure = SurfaceMeasure::new(&mesh, 64, 64, edges);
    let build = |m: Method, fit_for: FitFor| {
        MipBuilder::new(&img, edges)
            .with_measure(&measure)
            .with_solve_options(SolveOptions {
                fit_for,
                ..SolveOptions::default()
            })
            .build(m)
            .unwrap()
            .levels
    };
    let all = [FitFor::Trilinear, FitFor::Anisotropic, FitFor::Both];
    let render: Vec<_> = all.iter().map(|&f| build(Method::PamRender, f)).collect();
    for i in 0..3 {
        for j in i + 1..3 {
            assert_ne!(render[i], render[j], "{} and {}", all[i], all[j]);
        }
    }
    for m in [Method::PamBox, Method::PamBilinearConstrained] {
        assert_eq!(
            build(m, FitFor::Trilinear),
            build(m, FitFor::Anisotropic),
            "{m}"
        );
    }
    assert_eq!("anisotropic".parse::<FitFor>(), Ok(FitFor::Anisotropic));
    assert!("bilinear".parse::<FitFor>().is_err());
}
