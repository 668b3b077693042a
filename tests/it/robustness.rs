//! Numerical robustness: degenerate, sliver, overlapping, mirrored and border-crossing
//! triangles, meshes that use one texel or none, in every edge mode, through every method
//! (`Method::ALL`, so methods added later are covered): no NaN, no infinity, no value out of
//! range. And the fuzz targets' seeds and every crash input they found (`fuzz/regressions/`),
//! through the same code as the fuzz targets (`fuzz/harness.rs`).

#[path = "../../fuzz/harness.rs"]
mod harness;

use std::cell::Cell;
use std::path::Path;

use glam::{DVec2, DVec3};
use pamip::measure::Needs;
use pamip::method::MipBuilder;
use pamip::{EdgeMode, Edges, Mesh, Method, SurfaceMeasure, Triangle};

const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];

fn tri(p: [[f64; 3]; 3], uv: [[f64; 2]; 3]) -> Triangle {
    Triangle {
        pos: p.map(DVec3::from_array),
        uv: uv.map(DVec2::from_array),
    }
}

/// A flat right triangle of side `s` in 3-D, mapped to `uv`.
fn flat(s: f64, uv: [[f64; 2]; 3]) -> Triangle {
    tri([[0.0, 0.0, 0.0], [s, 0.0, 0.0], [0.0, s, 0.0]], uv)
}

/// A square chart `uv0..uv1` (two triangles), `flip` mirrors it in `u`.
fn chart(uv0: [f64; 2], uv1: [f64; 2], scale: f64, flip: bool) -> Vec<Triangle> {
    let (mut a, mut b) = (uv0[0], uv1[0]);
    if flip {
        std::mem::swap(&mut a, &mut b);
    }
    let (c, d) = (uv0[1], uv1[1]);
    let p = |x: f64, y: f64| [x * scale, y * scale, 0.0];
    vec![
        tri(
            [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)],
            [[a, c], [b, c], [b, d]],
        ),
        tri(
            [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
            [[a, c], [b, d], [a, d]],
        ),
    ]
}

/// Every case: a name and its triangles (for a texture of `w x h`).
fn cases(w: usize, h: usize) -> Vec<(&'static str, Vec<Triangle>)> {
    let (tw, th) = (1.0 / w as f64, 1.0 / h as f64);
    let mut v: Vec<(&'static str, Vec<Triangle>)> = Vec::new();
    let good = chart([0.1, 0.2], [0.7, 0.9], 1.0, false);
    let zero_uv = flat(1.0, [[0.2, 0.2], [0.6, 0.6], [0.9, 0.9]]);
    let zero_3d = tri(
        [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]],
        [[0.1, 0.1], [0.9, 0.1], [0.1, 0.9]],
    );
    let point = flat(1.0, [[0.5, 0.5]; 3]);
    v.push(("only zero UV area", vec![zero_uv, point]));
    v.push(("only zero 3-D area", vec![zero_3d]));
    v.push(("degenerate beside a chart", {
        let mut t = good.clone();
        t.extend([zero_uv, zero_3d, point]);
        t
    }));
    // Slivers: thin in UV (huge density), thin in 3-D (tiny density), and both.
    v.push((
        "UV slivers",
        vec![
            flat(1.0, [[0.1, 0.1], [0.9, 0.9], [0.1, 0.1 + 1e-9]]),
            flat(1e3, [[0.3, 0.7], [0.3 + 1e-12, 0.2], [0.31, 0.7]]),
        ],
    ));
    v.push((
        "3-D slivers",
        vec![
            tri(
                [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-12, 0.0]],
                [[0.1, 0.1], [0.9, 0.1], [0.5, 0.9]],
            ),
            tri(
                [[0.0, 0.0, 0.0], [1e-20, 0.0, 0.0], [0.0, 1e-20, 0.0]],
                [[0.2, 0.2], [0.8, 0.2], [0.2, 0.8]],
            ),
        ],
    ));
    v.push(("huge beside tiny density", {
        let mut t = chart([0.0, 0.0], [0.5, 0.5], 1e15, false);
        t.extend(chart([0.5, 0.5], [1.0, 1.0], 1e-15, false));
        t
    }));
    v.push(("overlapping charts", {
        let mut t = chart([0.1, 0.1], [0.8, 0.8], 1.0, false);
        t.extend(chart([0.1, 0.1], [0.8, 0.8], 7.0, false));
        t.extend(chart([0.3, 0.0], [1.0, 0.6], 0.5, false));
        t
    }));
    v.push(("mirrored charts", {
        let mut t = chart([0.1, 0.1], [0.5, 0.9], 1.0, false);
        t.extend(chart([0.1, 0.1], [0.5, 0.9], 1.0, true));
        t.extend(chart([0.5, 0.1], [0.9, 0.9], 2.0, true));
        t
    }));
    v.push((
        "crossing every border",
        chart([-0.3, -0.45], [1.4, 1.25], 1.0, false),
    ));
    v.push(("far outside, several tiles", {
        let mut t = chart([-3.7, 2.2], [-1.1, 4.9], 1.0, false);
        t.extend(chart([100.25, -50.5], [100.75, -50.0], 1.0, true));
        t
    }));
    v.push((
        "inside one texel",
        vec![flat(
            1.0,
            [
                [0.5 * tw + 0.1 * tw, 0.1 * th],
                [0.9 * tw, 0.1 * th],
                [0.6 * tw, 0.8 * th],
            ],
        )],
    ));
    v.push((
        "exactly one texel",
        chart([tw, th], [2.0 * tw.min(0.5), 2.0 * th.min(0.5)], 1.0, false),
    ));
    v.push((
        "on texel edges and centres",
        vec![
            flat(1.0, [[0.0, 0.0], [tw, 0.0], [0.0, th]]),
            flat(
                1.0,
                [
                    [0.5 * tw, 0.5 * th],
                    [1.5 * tw, 0.5 * th],
                    [0.5 * tw, 1.5 * th],
                ],
            ),
            flat(1.0, [[1.0, 1.0], [1.0 - tw, 1.0], [1.0, 1.0 - th]]),
        ],
    ));
    v
}

/// Every method on every case, texture size and edge mode: the measurement's texel areas are
/// finite and non-negative, and every level of every chain passes `harness::check_chain`.
#[test]
fn every_method_stays_finite_and_in_range() {
    let sizes = [(1, 1), (1, 7), (6, 1), (5, 3), (8, 8), (13, 10)];
    let mut checked = 0;
    for (w, h) in sizes {
        let img = harness::texture(w, h, 3);
        for (name, triangles) in cases(w, h) {
            let mesh = Mesh { triangles };
            for (eu, ev) in [(0, 0), (1, 1), (2, 2), (0, 1), (2, 0)] {
                let edges = Edges {
                    u: MODES[eu],
                    v: MODES[ev],
                };
                let what = format!("{name}, {w}x{h}, {edges:?}");
                let measure = SurfaceMeasure::try_new(&mesh, w, h, edges)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                let areas = measure.texel_areas();
                assert!(
                    areas.iter().all(|a| a.is_finite() && *a >= 0.0),
                    "{what}: {areas:?}"
                );
                let builder = MipBuilder::new(&img, edges)
                    .with_measure(&measure)
                    .with_bounds(0.0, 1.0);
                for m in Method::ALL {
                    let chain = builder
                        .build(m)
                        .unwrap_or_else(|e| panic!("{what}, {m}: {e}"));
                    std::panic::catch_unwind(|| harness::check_chain(m, &img, &chain.levels))
                        .unwrap_or_else(|_| panic!("{what}, {m}"));
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

/// Huge UVs and too many cells are refused before the work, with a clear error.
#[test]
fn limits_of_the_measurement() {
    let edges = Edges::both(EdgeMode::Repeat);
    // Beyond 2^24: refused, naming the triangle and the coordinate.
    let far = Mesh {
        triangles: vec![flat(1.0, [[3e7, 0.0], [3e7 + 0.5, 0.0], [3e7, 0.5]])],
    };
    let e = SurfaceMeasure::try_new(&far, 8, 8, edges).unwrap_err();
    assert!(matches!(e, pamip::Error::Limit(_)));
    assert!(
        e.to_string()
            .contains("triangle 0 has the UV coordinate 30000000"),
        "{e}"
    );
    // A triangle over 10^6 x 10^6 tiles of a 16 x 16 texture: ~10^15 cells in repeat mode.
    let huge = Mesh {
        triangles: vec![flat(1.0, [[-5e5, -5e5], [5e5, -5e5], [-5e5, 5e5]])],
    };
    let t = std::time::Instant::now();
    for needs in [Needs::FOOTPRINT, Needs::AREAS] {
        let e = SurfaceMeasure::plan(&huge, 16, 16, edges, needs).unwrap_err();
        assert!(e.to_string().contains("would visit more than"), "{e}");
    }
    let e = SurfaceMeasure::measure(&huge, 16, 16, edges, Needs::AREAS).unwrap_err();
    assert!(e.to_string().contains("too many times over"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 2.0, "refused quickly");
    // A long diagonal sliver across many tiles is counted by rows, not by its bounding box.
    let sliver = Mesh {
        triangles: vec![flat(1.0, [[0.0, 0.0], [300.0, 300.0], [0.0, 0.01]])],
    };
    let plan = SurfaceMeasure::plan(&sliver, 16, 16, edges, Needs::MOMENTS).unwrap();
    assert!(plan.cell_visits < 100_000_000, "{plan:?}");
    assert!(plan.cell_visits as f64 <= plan.max_cell_visits as f64);
    let m = SurfaceMeasure::try_new(&sliver, 16, 16, edges).unwrap();
    let s = m.stats().surface_area;
    assert!((m.total() - s).abs() < 1e-9 * s);
}

thread_local! {
    /// Set by the panic hook on the thread that panicked (the glTF loader catches panics as a
    /// safety net; a regression must not hide behind it).
    static PANICKED: Cell<bool> = const { Cell::new(false) };
}

fn inputs(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// The fuzz targets' seed corpus and every input a fuzzing run found a bug with, through the
/// fuzz targets' own code.
#[test]
fn fuzz_seeds_and_regressions() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICKED.with(|p| p.set(true));
        default(info);
    }));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    type Target = (&'static str, fn(&[u8]));
    let targets: [Target; 3] = [
        ("obj", harness::obj),
        ("gltf", harness::gltf),
        ("measure", harness::measure),
    ];
    let mut n = 0;
    for (name, run) in targets {
        for kind in ["seeds", "regressions"] {
            for file in inputs(&root.join(kind).join(name)) {
                let data = std::fs::read(&file).unwrap();
                PANICKED.with(|p| p.set(false));
                let r = std::panic::catch_unwind(|| run(&data));
                let caught = PANICKED.with(|p| p.get());
                assert!(r.is_ok() && !caught, "{}", file.display());
                n += 1;
            }
        }
    }
    assert!(n >= 20, "{n} inputs");
}

/// Finite float textures near the top of the range ([`pamip::limits::MAX_FLOAT_SAMPLE`],
/// either sign, next to tiny and zero values; alpha as wild), in either colour space, with
/// straight or premultiplied alpha, alpha coverage and as normal maps, one to four channels,
/// through every method and the whole pipeline of `pamip::arrays`: every level of every chain
/// is finite, and level 0 is the input bit for bit (but for normal maps, renormalised).
#[test]
fn extreme_float_textures_give_finite_chains_and_level_0_unchanged() {
    use pamip::arrays::{self, Array, ChainOptions, LevelData, Samples, TextureArray};
    use pamip::channels::{AlphaMode, Channels};
    use pamip::ColorSpace;
    let max = pamip::limits::MAX_FLOAT_SAMPLE;
    // The largest sRGB-encoded value whose linear value stays within the bound.
    let srgb_max = {
        let mut x = 1.0e7f32;
        while pamip::color::srgb_to_linear(x * 1.01) <= max {
            x *= 1.01;
        }
        x
    };
    let atlas = [
        chart([0.05, 0.1], [0.45, 0.6], 1.0, false),
        chart([0.6, 0.55], [0.95, 0.9], 30.0, true),
    ]
    .concat();
    let (mut pos, mut uv) = (Vec::new(), Vec::new());
    for t in &atlas {
        for k in 0..3 {
            pos.extend(t.pos[k].to_array());
            uv.extend(t.uv[k].to_array());
        }
    }
    let rows = pos.len() / 3;
    let (w, h) = (19usize, 12usize);
    let straight = Channels::default();
    let premultiplied = Channels {
        alpha: AlphaMode::Premultiplied,
        ..straight
    };
    let configs: [(usize, Channels); 8] = [
        (4, straight),
        (4, premultiplied),
        (
            4,
            Channels {
                alpha_coverage: Some(0.5),
                ..straight
            },
        ),
        (
            4,
            Channels {
                alpha_coverage: Some(0.5),
                ..premultiplied
            },
        ),
        (2, premultiplied),
        (
            3,
            Channels {
                normal_map: true,
                ..straight
            },
        ),
        (
            2,
            Channels {
                normal_map: true,
                ..straight
            },
        ),
        (1, straight),
    ];
    let mut failures = Vec::new();
    let mut checked = 0;
    for seed in 0..3u64 {
        for color in [ColorSpace::Linear, ColorSpace::Srgb] {
            let top = if color == ColorSpace::Srgb {
                srgb_max
            } else {
                max
            };
            // Huge values of both signs beside tiny and zero ones.
            let values = [
                top,
                -top,
                top * 0.999,
                1e-38,
                0.0,
                -1e-30,
                top / 3.0,
                2.0,
                1e-6,
            ];
            for &(c, channels) in &configs {
                let mut s = seed;
                let data: Vec<f32> = (0..w * h * c)
                    .map(|_| {
                        s = s
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        values[(s >> 59) as usize % values.len()]
                    })
                    .collect();
                for m in Method::ALL {
                    let opts = ChainOptions {
                        method: m,
                        edges: Edges::default(),
                        color: Some(color),
                        channels,
                        ..ChainOptions::default()
                    };
                    let what = format!("seed {seed}, {m}, {color}, {c} channels, {channels:?}");
                    let chain = arrays::mip_chain(
                        Array {
                            data: &pos,
                            shape: &[rows, 3],
                        },
                        Array {
                            data: &uv,
                            shape: &[rows, 2],
                        },
                        None,
                        false,
                        TextureArray {
                            samples: Samples::F32(&data),
                            shape: &[h, w, c],
                        },
                        &opts,
                    );
                    let chain = match chain {
                        Ok(c) => c,
                        Err(e) => {
                            failures.push(format!("{what}: {e}"));
                            continue;
                        }
                    };
                    for (l, level) in chain.levels.iter().enumerate() {
                        let LevelData::F32(v) = &level.data else {
                            panic!("{what}: not float")
                        };
                        let changed = v.len() != data.len()
                            || v.iter().zip(&data).any(|(a, b)| a.to_bits() != b.to_bits());
                        if l == 0 && !channels.normal_map && changed {
                            failures.push(format!("{what}: level 0 is not the input"));
                        }
                        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                            failures.push(format!("{what}: level {l} holds {x}"));
                        }
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures in {checked} chains:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(checked >= 500, "{checked}");
}
