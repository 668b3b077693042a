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
    let e = SurfaceMeasure::try_areas(&huge, 16, 16, edges).unwrap_err();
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
