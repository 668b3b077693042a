//! The renderer against hand-computed values: GPU sampling rules, the level of detail, the
//! truth's convergence, and the wgpu sampler against the software one.

use crate::common;

use glam::{DVec2, DVec3};
use pamip::method::{Method, MipBuilder};
use pamip::render::{self, bilinear, filtered, scene, trilinear, Camera, Frame, Jacobian, Render};
use pamip::{EdgeMode, Edges, Image, Mesh, Triangle};

const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];

fn box_chain(img: &Image) -> Vec<Image> {
    MipBuilder::new(img, Edges::default())
        .build(Method::Box)
        .unwrap()
        .levels
}

/// The square `[-1, 1]^2` in `z = 0` with UVs `(0,0)` top left to `(1,1)` bottom right.
fn frontal_quad() -> Mesh {
    let v = |x: f64, y: f64| DVec3::new(x, y, 0.0);
    let t = DVec2::new;
    Mesh {
        triangles: vec![
            Triangle {
                pos: [v(-1.0, 1.0), v(1.0, 1.0), v(1.0, -1.0)],
                uv: [t(0.0, 0.0), t(1.0, 0.0), t(1.0, 1.0)],
            },
            Triangle {
                pos: [v(-1.0, 1.0), v(1.0, -1.0), v(-1.0, -1.0)],
                uv: [t(0.0, 0.0), t(1.0, 1.0), t(0.0, 1.0)],
            },
        ],
    }
}

/// A 64 x 64 camera with a 90-degree field of view at distance 2: the quad covers the central
/// 32 x 32 pixels exactly.
fn frontal_camera() -> Camera {
    Camera::look_at(
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::ZERO,
        DVec3::Y,
        90.0,
        64,
        64,
    )
}

#[test]
fn bilinear_at_texel_centres_returns_the_texel() {
    for (w, h) in [(5, 3), (8, 8), (1, 4)] {
        let img = common::noise(w, h, 3, 7);
        for mode in MODES {
            let e = Edges::both(mode);
            for y in 0..h {
                for x in 0..w {
                    let t = DVec2::new((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                    let v = bilinear(&img, e, t);
                    assert_eq!(&v[..3], img.texel(x, y), "{mode} {w}x{h} ({x},{y})");
                }
            }
        }
    }
}

#[test]
fn edge_modes_wrap_clamp_and_mirror_as_the_gpu() {
    // One row 0, 1, 2, 3. Hand-computed with GL's rule (x = u W - 1/2, indices wrapped).
    let mut img = Image::new(4, 1, 1);
    for x in 0..4 {
        img.texel_mut(x, 0)[0] = x as f32;
    }
    let cases: [(f64, [f32; 3]); 6] = [
        // u       repeat clamp mirror
        (0.0, [1.5, 0.0, 0.0]),
        (-0.25, [2.5, 0.0, 0.5]),
        (1.1, [0.3, 3.0, 3.0]),
        (1.3, [0.7, 3.0, 2.3]),
        (0.5, [1.5, 1.5, 1.5]),
        (-1.125, [3.0, 0.0, 3.0]),
    ];
    for (u, want) in cases {
        for (mode, w) in MODES.into_iter().zip(want) {
            let v = bilinear(&img, Edges::both(mode), DVec2::new(u, 0.5))[0];
            assert!((v - w).abs() < 1e-5, "{mode} at u = {u}: {v}, want {w}");
        }
    }
    // Mirror equals sampling the reflected coordinate (GL_MIRRORED_REPEAT); repeat is periodic.
    let img = common::noise(7, 5, 1, 3);
    for u in [-1.3, -0.6, 0.2, 1.7, 2.45] {
        let t = DVec2::new(u, 0.3);
        let m = u.rem_euclid(2.0);
        let r = if m > 1.0 { 2.0 - m } else { m };
        let a = bilinear(&img, Edges::both(EdgeMode::Mirror), t)[0];
        let b = bilinear(&img, Edges::both(EdgeMode::Mirror), DVec2::new(r, 0.3))[0];
        assert!((a - b).abs() < 1e-5, "mirror at {u}");
        let a = bilinear(&img, Edges::both(EdgeMode::Repeat), t)[0];
        let b = bilinear(
            &img,
            Edges::both(EdgeMode::Repeat),
            DVec2::new(u + 3.0, 0.3),
        )[0];
        assert!((a - b).abs() < 1e-5, "repeat at {u}");
    }
    // Edge modes apart per axis: clamp in u, repeat in v.
    let e = Edges {
        u: EdgeMode::Clamp,
        v: EdgeMode::Repeat,
    };
    let img = common::noise(4, 4, 1, 9);
    let v = bilinear(&img, e, DVec2::new(-3.0, 0.0))[0];
    let want = 0.5 * (img.texel(0, 3)[0] + img.texel(0, 0)[0]);
    assert!((v - want).abs() < 1e-6);
}

#[test]
fn trilinear_at_integer_lod_equals_that_level() {
    let img = common::noise(32, 16, 3, 11);
    let chain = box_chain(&img);
    let e = Edges::default();
    for (l, level) in chain.iter().enumerate() {
        for t in [
            DVec2::new(0.13, 0.77),
            DVec2::new(0.5, 0.5),
            DVec2::new(0.91, 0.02),
        ] {
            let a = trilinear(&chain, e, t, l as f64);
            let b = bilinear(level, e, t);
            assert_eq!(a, b, "level {l}");
            // Halfway to the next level: the mean of both.
            if l + 1 < chain.len() {
                let m = trilinear(&chain, e, t, l as f64 + 0.5);
                let c = bilinear(&chain[l + 1], e, t);
                for k in 0..3 {
                    assert!((m[k] - 0.5 * (b[k] + c[k])).abs() < 1e-6);
                }
            }
        }
    }
    // Clamped to [0, L].
    let t = DVec2::new(0.3, 0.6);
    assert_eq!(trilinear(&chain, e, t, -3.0), bilinear(&chain[0], e, t));
    let last = chain.len() - 1;
    assert_eq!(trilinear(&chain, e, t, 40.0), bilinear(&chain[last], e, t));
}

#[test]
fn lod_of_a_frontal_quad_is_exact() {
    let frame = Frame::new(&frontal_quad(), &frontal_camera());
    assert_eq!(frame.hits.len(), 32 * 32, "the quad covers 32 x 32 pixels");
    // 64 x 64 texels on 32 x 32 pixels: each pixel covers 2 x 2 texels, lambda = 1.
    let img = common::noise(64, 64, 3, 5);
    let chain = box_chain(&img);
    let r = render::render(&frame, &chain, Edges::default(), 1);
    for h in &frame.hits {
        let l = render::lod(&h.jacobian, 64, 64);
        assert!((l - 1.0).abs() < 1e-12, "lambda {l}");
        let i = h.pixel as usize;
        let want = bilinear(&chain[1], Edges::default(), h.uv);
        for (a, b) in r.color[i * 3..i * 3 + 3].iter().zip(&want) {
            assert!((a - b).abs() < 1e-5);
        }
        assert!((r.lod[i] - 1.0).abs() < 1e-6);
    }
    // The pixel centres sample level 1 exactly at its texel centres.
    let h = &frame.hits[0];
    assert!((h.uv - DVec2::new(1.0 / 64.0, 1.0 / 64.0)).length() < 1e-12);
    // 16 x 16 texels on 32 x 32 pixels: each texel covers 2 x 2 pixels, lambda = -1, and the
    // GPU magnifies level 0 (lambda clamped to 0).
    let small = common::noise(16, 16, 3, 6);
    let chain = box_chain(&small);
    let r = render::render(&frame, &chain, Edges::default(), 16);
    for h in &frame.hits {
        assert!((render::lod(&h.jacobian, 16, 16) + 1.0).abs() < 1e-12);
        assert_eq!(r.lod[h.pixel as usize], 0.0);
        let want = bilinear(&small, Edges::default(), h.uv);
        let i = h.pixel as usize;
        assert!((r.color[i * 3] - want[0]).abs() < 1e-6);
    }
}

#[test]
fn anisotropic_filtering_follows_the_extension() {
    let img = common::noise(64, 64, 1, 2);
    let chain = box_chain(&img);
    let e = Edges::default();
    let t = DVec2::new(0.4, 0.6);
    // |dt/dx| = 8 texels, |dt/dy| = 2 texels: N = 4 probes at lambda = log2(8 / 4) = 1 along x.
    let j = Jacobian {
        dx: DVec2::new(8.0 / 64.0, 0.0),
        dy: DVec2::new(0.0, 2.0 / 64.0),
    };
    let mut acc = [0.0; 4];
    let p = filtered(&chain, e, t, &j, 16, &mut acc);
    assert_eq!((p.n, p.lambda), (4, 1.0));
    let mut want = 0.0;
    for i in 1..=4 {
        let off = -0.5 + i as f64 / 5.0;
        want += trilinear(&chain, e, t + off * j.dx, 1.0)[0] / 4.0;
    }
    assert!((acc[0] - want).abs() < 1e-6);
    // Capped at 2x: 2 probes at log2(8 / 2) = 2.
    let p = filtered(&chain, e, t, &j, 2, &mut acc);
    assert_eq!((p.n, p.lambda), (2, 2.0));
    // Trilinear only: lambda = log2(8) = 3 at the centre.
    let p = filtered(&chain, e, t, &j, 1, &mut acc);
    assert_eq!((p.n, p.lambda), (1, 3.0));
    assert_eq!(acc, trilinear(&chain, e, t, 3.0));
    // An isotropic footprint is plain trilinear whatever the maximum.
    let iso = Jacobian {
        dx: DVec2::new(3.0 / 64.0, 0.0),
        dy: DVec2::new(0.0, 3.0 / 64.0),
    };
    filtered(&chain, e, t, &iso, 16, &mut acc);
    assert_eq!(acc, trilinear(&chain, e, t, 3f64.log2()));
}

#[test]
fn a_constant_texture_renders_constant_everywhere() {
    let value = [0.25f32, 0.5, 0.75];
    let img = Image::filled(32, 32, &value);
    let mesh = scene::nonuniform_plane();
    let orbit = render::Orbit::of(&mesh, 40.0);
    for mode in MODES {
        let e = Edges::both(mode);
        let chain = MipBuilder::new(&img, e).build(Method::Box).unwrap().levels;
        for view in scene::plane_views(16) {
            for factor in [1.0, 4.0] {
                let frame = Frame::new(&mesh, &orbit.camera(&view, factor, 48));
                assert!(!frame.hits.is_empty());
                for r in [
                    render::render(&frame, &chain, e, view.aniso),
                    render::truth(&frame, &img, e, 3),
                ] {
                    for (p, &m) in r.mask.iter().enumerate() {
                        if m {
                            for (a, b) in r.color[p * 3..p * 3 + 3].iter().zip(&value) {
                                assert!((a - b).abs() < 1e-5);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn rmse(a: &Render, b: &Render) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for p in 0..a.mask.len() {
        if a.mask[p] && b.mask[p] {
            for k in 0..a.channels {
                let d = (a.color[p * a.channels + k] - b.color[p * a.channels + k]) as f64;
                s += d * d;
                n += 1;
            }
        }
    }
    (s / n.max(1) as f64).sqrt()
}

#[test]
fn the_truth_converges_as_samples_double() {
    // The plane's built-in checker, seen frontally and grazing at distance 2 (lambda ~ 2-4).
    let tex = scene::plane_texture(256);
    let mesh = scene::nonuniform_plane();
    let orbit = render::Orbit::of(&mesh, 40.0);
    let e = Edges::default();
    let views = scene::plane_views(16);
    let chain = box_chain(&tex);
    for view in &views[..2] {
        let frame = Frame::new(&mesh, &orbit.camera(view, 2.0, 96));
        let test = render::render(&frame, &chain, e, 1);
        let truths: Vec<Render> = [4, 8, 16, 32]
            .iter()
            .map(|&s| render::truth(&frame, &tex, e, s))
            .collect();
        let steps: Vec<f64> = truths.windows(2).map(|w| rmse(&w[0], &w[1])).collect();
        let errs: Vec<f64> = truths.iter().map(|t| rmse(&test, t)).collect();
        println!(
            "{}: RMSE(truth S, truth 2S) for S = 4, 8, 16: {:.5} {:.5} {:.5}; box RMSE against \
             truth S = 4, 8, 16, 32: {:.5} {:.5} {:.5} {:.5}",
            view.name, steps[0], steps[1], steps[2], errs[0], errs[1], errs[2], errs[3]
        );
        // Jittered stratified sampling: each doubling at least ~halves the change.
        assert!(
            steps[1] < 0.75 * steps[0] && steps[2] < 0.75 * steps[1],
            "{steps:?}"
        );
        assert!(steps[2] < 0.01, "{steps:?}");
        // What the evaluation reports moves far less than the truth itself.
        assert!((errs[1] - errs[2]).abs() < 0.1 * errs[2], "{errs:?}");
    }
}

#[test]
fn renders_do_not_depend_on_the_thread_count() {
    let tex = scene::plane_texture(64);
    let mesh = scene::nonuniform_plane();
    let orbit = render::Orbit::of(&mesh, 40.0);
    let chain = box_chain(&tex);
    let view = &scene::plane_views(16)[3];
    let run = |threads| {
        common::on_threads(threads, || {
            let frame = Frame::new(&mesh, &orbit.camera(view, 1.5, 64));
            (
                render::render(&frame, &chain, Edges::default(), 16),
                render::truth(&frame, &tex, Edges::default(), 4),
            )
        })
    };
    let same = |a: &Render, b: &Render| {
        a.mask == b.mask
            && a.color == b.color
            && a.lod
                .iter()
                .map(|x| x.to_bits())
                .eq(b.lod.iter().map(|x| x.to_bits()))
    };
    let (a, b) = (run(1), run(2));
    assert!(
        same(&a.0, &b.0),
        "test render differs between 1 and 2 threads"
    );
    assert!(same(&a.1, &b.1), "truth differs between 1 and 2 threads");
}

#[test]
fn truth_and_test_render_agree_where_texels_are_larger_than_pixels() {
    // A smooth 8 x 8 texture on 32 x 32 pixels (lambda = -2): both show level 0, bilinear.
    let img = Image::from_fn(8, 8, 1, |x, y, t| t[0] = ((x + y) as f32 / 14.0).powi(2));
    let frame = Frame::new(&frontal_quad(), &frontal_camera());
    let chain = box_chain(&img);
    let a = render::render(&frame, &chain, Edges::both(EdgeMode::Clamp), 1);
    let b = render::truth(&frame, &img, Edges::both(EdgeMode::Clamp), 8);
    assert!(rmse(&a, &b) < 2e-3, "{}", rmse(&a, &b));
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_and_software_renders_agree() {
    use pamip::color::ColorSpace;
    use pamip::render::gpu::GpuRenderer;
    use pamip::texture::{BitDepth, StoredFormat, Texture};

    let mesh = scene::nonuniform_plane();
    let size = 128;
    let g = match GpuRenderer::new(&mesh, size, size) {
        Ok(g) => g,
        Err(e) => {
            println!("skipped: no wgpu adapter here ({e})");
            return;
        }
    };
    println!("adapter: {}", g.adapter_info());
    let tex = Texture::from_stored(
        scene::plane_texture(256),
        StoredFormat {
            depth: BitDepth::U8,
            channels: 3,
        },
        ColorSpace::Srgb,
    );
    let orbit = render::Orbit::of(&mesh, 40.0);
    let measure = pamip::SurfaceMeasure::new(&mesh, 256, 256, Edges::default());
    let builder = MipBuilder::new(&tex.image, Edges::default()).with_measure(&measure);
    let methods = [Method::Box, Method::PamBox, Method::PamTent];
    let views = scene::plane_views(16);
    let factors = [1.0, 2.0, 4.0];
    // err[view][method] = (software RMSE, GPU RMSE) against the truth, summed over distances.
    let mut err = vec![vec![(0.0f64, 0.0f64); methods.len()]; views.len()];
    let (mut tri_mean, mut tri_max): (f64, f64) = (0.0, 0.0);
    for (mi, &m) in methods.iter().enumerate() {
        let chain = builder.build(m).unwrap();
        let stored = chain
            .levels
            .iter()
            .map(|l| tex.to_stored(l))
            .collect::<Vec<_>>();
        let stored = pamip::eval::as_stored(&tex, &stored);
        let gt = g
            .upload(&stored, Edges::default(), tex.format, tex.color)
            .unwrap();
        for (vi, view) in views.iter().enumerate() {
            for factor in factors {
                let cam = orbit.camera(view, factor, size);
                let frame = Frame::new(&mesh, &cam);
                let soft = render::render(&frame, &stored, Edges::default(), view.aniso);
                let gpu = g.render(&cam, &gt, view.aniso).unwrap();
                let truth = render::truth(&frame, &stored[0], Edges::default(), 8);
                let (ds, dg, dt) = (
                    soft.display(tex.color),
                    gpu.display(tex.color),
                    truth.display(tex.color),
                );
                let (mut sum, mut max, mut n, mut cover_diff) = (0.0f64, 0.0f64, 0usize, 0);
                for p in 0..size * size {
                    if soft.mask[p] != gpu.mask[p] {
                        cover_diff += 1;
                    }
                    if soft.mask[p] && gpu.mask[p] {
                        for k in 0..3 {
                            let d = (ds[p * 3 + k] - dg[p * 3 + k]).abs() as f64;
                            sum += d;
                            max = max.max(d);
                        }
                        n += 1;
                    }
                }
                let mean = sum / (3 * n.max(1)) as f64;
                let es = pamip::eval::errors(&soft, &truth, &ds, &dt).rmse;
                let eg = pamip::eval::errors(&gpu, &truth, &dg, &dt).rmse;
                err[vi][mi].0 += es;
                err[vi][mi].1 += eg;
                println!(
                    "{m} {} x{factor}: {n} pixels ({cover_diff} covered by one renderer only); \
                     |software - wgpu| mean {mean:.5}, max {max:.4}; RMSE vs truth: software \
                     {es:.5}, wgpu {eg:.5}",
                    view.name
                );
                assert!(
                    cover_diff * 50 <= n + 50,
                    "coverage differs: {cover_diff} of {n}"
                );
                if view.aniso == 1 {
                    tri_mean = tri_mean.max(mean);
                    tri_max = tri_max.max(max);
                } else {
                    // Anisotropic footprints are implementation-defined: only a sanity bound.
                    assert!(mean < 0.15, "anisotropic mean display difference {mean}");
                }
            }
        }
    }
    println!("trilinear views: worst mean difference {tri_mean:.5}, max {tri_max:.4}");
    // Trilinear filtering is specified to the weight: the renders agree closely.
    assert!(tri_mean < 0.005, "trilinear mean difference {tri_mean}");
    assert!(tri_max < 0.06, "trilinear max difference {tri_max}");
    // Both renderers rank the methods alike wherever the software gap is clear (> 5 %).
    for (vi, view) in views.iter().enumerate() {
        let rank = |k: usize| {
            let mut idx: Vec<usize> = (0..methods.len()).collect();
            idx.sort_by(|&a, &b| {
                let (x, y) = if k == 0 {
                    (err[vi][a].0, err[vi][b].0)
                } else {
                    (err[vi][a].1, err[vi][b].1)
                };
                x.total_cmp(&y)
            });
            idx.iter().map(|&i| methods[i].name()).collect::<Vec<_>>()
        };
        println!(
            "{}: software ranks {:?}, wgpu ranks {:?}",
            view.name,
            rank(0),
            rank(1)
        );
        if view.aniso > 1 {
            continue;
        }
        for a in 0..methods.len() {
            for b in 0..methods.len() {
                let (sa, sb) = (err[vi][a].0, err[vi][b].0);
                if sa < sb * 0.95 {
                    assert!(
                        err[vi][a].1 < err[vi][b].1,
                        "{}: {} beats {} in software but not on wgpu",
                        view.name,
                        methods[a],
                        methods[b]
                    );
                }
            }
        }
    }
}
