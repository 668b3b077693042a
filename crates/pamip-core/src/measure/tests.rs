use glam::{DVec2, DVec3};

use super::*;
use crate::edge::EdgeMode;
use crate::mesh::Triangle;
use crate::test_util;

/// `n` random triangles of radius 0.05 to 0.15 over `[lo, hi]^2`.
fn random_mesh(n: usize, seed: u64, lo: f64, hi: f64) -> Mesh {
    test_util::random_mesh(n, seed, lo, hi, 0.1)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn areas_sum_to_surface_area() {
    let mesh = random_mesh(200, 1, 0.0, 1.0);
    let area = mesh.surface_area();
    for (w, h) in [(16, 16), (64, 32), (13, 7), (1, 1), (5, 1)] {
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
            let m = SurfaceMeasure::new(&mesh, w, h, Edges::both(mode));
            assert!(
                rel(m.total(), area) < 1e-9,
                "{w}x{h} {mode}: {} vs {area}",
                m.total()
            );
            assert_eq!(m.stats().surface_area, area);
        }
    }
}

#[test]
fn triangles_outside_the_square_keep_their_area_in_every_mode() {
    let mesh = random_mesh(100, 2, -1.5, 2.5);
    let area = mesh.surface_area();
    for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
        let m = SurfaceMeasure::new(&mesh, 32, 16, Edges::both(mode));
        assert!(rel(m.total(), area) < 1e-9, "{mode}");
    }
}

/// All cell moments of the base grid, dense.
fn all_moments(m: &SurfaceMeasure) -> Vec<[f64; 9]> {
    let nx = m.xa.cells();
    let mut out = vec![[0.0; 9]; nx * m.ya.cells()];
    for q in 0..m.ya.cells() {
        m.row_moments(q, &mut out[q * nx..(q + 1) * nx]);
    }
    out
}

fn assert_close(a: &[[f64; 9]], b: &[[f64; 9]], tol: f64) {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().map(|m| m[0]).fold(0.0, f64::max);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for k in 0..9 {
            assert!(
                (x[k] - y[k]).abs() <= tol * scale,
                "cell {i} moment {k}: {} vs {}",
                x[k],
                y[k]
            );
        }
    }
}

#[test]
fn moments_match_brute_force_quadrature() {
    let mesh = random_mesh(6, 3, 0.05, 0.95);
    for (w, h) in [(4, 4), (5, 3)] {
        let m = SurfaceMeasure::new(&mesh, w, h, Edges::both(EdgeMode::Clamp));
        let exact = all_moments(&m);
        let (nx, ny) = (m.xa.cells(), m.ya.cells());
        let n = 160;
        let mut quad = vec![[0.0; 9]; nx * ny];
        for q in 0..ny {
            for p in 0..nx {
                let (x0, dx, y0, dy) = (m.xa.lines[p], m.xa.width(p), m.ya.lines[q], m.ya.width(q));
                for i in 0..n {
                    for j in 0..n {
                        let (s, t) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                        let pt = DVec2::new(x0 + s * dx, y0 + t * dy);
                        let rho: f64 = mesh
                            .triangles
                            .iter()
                            .filter(|tr| inside(tr, pt))
                            .map(|tr| tr.area() / tr.uv_signed_area().abs())
                            .sum();
                        let da = dx * dy / (n * n) as f64;
                        for a in 0..3 {
                            for b in 0..3 {
                                quad[q * nx + p][3 * a + b] +=
                                    rho * s.powi(a as i32) * t.powi(b as i32) * da;
                            }
                        }
                    }
                }
            }
        }
        assert_close(&exact, &quad, 2e-2);
    }
}

fn inside(t: &Triangle, p: DVec2) -> bool {
    let d = |a: DVec2, b: DVec2| (b - a).perp_dot(p - a);
    let (d0, d1, d2) = (
        d(t.uv[0], t.uv[1]),
        d(t.uv[1], t.uv[2]),
        d(t.uv[2], t.uv[0]),
    );
    (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
}

#[test]
fn overlapping_charts_add() {
    let a = random_mesh(40, 4, 0.0, 1.0);
    let b = random_mesh(40, 5, 0.0, 1.0);
    let mut ab = a.clone();
    ab.triangles.extend(b.triangles.iter().copied());
    let e = Edges::both(EdgeMode::Repeat);
    let (ma, mb, mab) = (
        all_moments(&SurfaceMeasure::new(&a, 12, 10, e)),
        all_moments(&SurfaceMeasure::new(&b, 12, 10, e)),
        all_moments(&SurfaceMeasure::new(&ab, 12, 10, e)),
    );
    let sum: Vec<[f64; 9]> = ma
        .iter()
        .zip(&mb)
        .map(|(x, y)| std::array::from_fn(|k| x[k] + y[k]))
        .collect();
    assert_close(&mab, &sum, 1e-12);
}

fn shifted(mesh: &Mesh, f: impl Fn(DVec2) -> DVec2) -> Mesh {
    Mesh {
        triangles: mesh
            .triangles
            .iter()
            .map(|t| Triangle {
                pos: t.pos,
                uv: t.uv.map(&f),
            })
            .collect(),
    }
}

#[test]
fn repeat_wraps_and_mirror_reflects() {
    let mesh = random_mesh(30, 6, 0.0, 1.0);
    let rep = Edges::both(EdgeMode::Repeat);
    let base = all_moments(&SurfaceMeasure::new(&mesh, 8, 8, rep));
    let moved = shifted(&mesh, |p| p + DVec2::new(3.0, -2.0));
    assert_close(
        &all_moments(&SurfaceMeasure::new(&moved, 8, 8, rep)),
        &base,
        1e-9,
    );

    let mir = Edges::both(EdgeMode::Mirror);
    let base = all_moments(&SurfaceMeasure::new(&mesh, 6, 5, mir));
    let reflected = shifted(&mesh, |p| DVec2::new(2.0 - p.x, -p.y));
    assert_close(
        &all_moments(&SurfaceMeasure::new(&reflected, 6, 5, mir)),
        &base,
        1e-9,
    );
}

#[test]
fn clamp_collapses_outside_pieces_onto_the_border() {
    // A triangle wholly right of u = 1 lands on the last column at s = 1.
    let t = Triangle {
        pos: [DVec3::ZERO, DVec3::X, DVec3::Y],
        uv: [
            DVec2::new(1.2, 0.1),
            DVec2::new(1.6, 0.1),
            DVec2::new(1.2, 0.4),
        ],
    };
    let m = SurfaceMeasure::new(
        &Mesh { triangles: vec![t] },
        4,
        4,
        Edges::both(EdgeMode::Clamp),
    );
    let all = all_moments(&m);
    let nx = m.xa.cells();
    for (c, mo) in all.iter().enumerate() {
        if mo[0] != 0.0 {
            assert_eq!(c % nx, nx - 1);
            assert!((mo[3] - mo[0]).abs() < 1e-15 && (mo[6] - mo[0]).abs() < 1e-15);
        }
    }
    assert!(rel(m.total(), 0.5) < 1e-12);
}

#[test]
fn isometric_square_has_uniform_density() {
    let mesh = crate::measure::tests::unit_square(1.0);
    let m = SurfaceMeasure::new(&mesh, 8, 4, Edges::both(EdgeMode::Clamp));
    for a in m.texel_areas() {
        assert!(rel(a, 1.0 / 32.0) < 1e-12);
    }
    // Only the cells on the diagonal are cut.
    assert_eq!(m.cut_cells(), 16);
}

pub(crate) fn unit_square(size: f64) -> Mesh {
    let p = |x: f64, y: f64| DVec3::new(x * size, y * size, 0.0);
    let t = |x: f64, y: f64| DVec2::new(x, y);
    Mesh {
        triangles: vec![
            Triangle {
                pos: [p(0., 0.), p(1., 0.), p(1., 1.)],
                uv: [t(0., 0.), t(1., 0.), t(1., 1.)],
            },
            Triangle {
                pos: [p(0., 0.), p(1., 1.), p(0., 1.)],
                uv: [t(0., 0.), t(1., 1.), t(0., 1.)],
            },
        ],
    }
}

#[test]
fn result_is_identical_for_any_thread_count() {
    let mesh = random_mesh(300, 7, -0.5, 1.5);
    let run = |threads: usize| {
        test_util::on_threads(threads, || {
            let m = SurfaceMeasure::new(&mesh, 64, 48, Edges::both(EdgeMode::Repeat));
            (0..m.ya.cells())
                .map(|q| {
                    let (r, c, k) = m.row_parts(q);
                    (r.to_vec(), c.to_vec(), k.to_vec())
                })
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(run(1), run(2));
    assert_eq!(run(1), run(5));
}

#[test]
fn coarse_grids_keep_mass_and_hats_partition_it() {
    let mesh = random_mesh(80, 8, -0.2, 1.2);
    for (w, h) in [(16, 16), (13, 6)] {
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
            let m = SurfaceMeasure::new(&mesh, w, h, Edges::both(mode));
            let total = m.total();
            let img = crate::image::Image::filled(w, h, &[0.25, 1.0]);
            let mut g = CellGrid::first(&m, Some(&img));
            while let Some(grid) = g {
                let mass: f64 = grid.rho.iter().map(|r| r[0]).sum();
                assert!(rel(mass, total) < 1e-9, "level {} {mode}", grid.level);
                let (den, num) = grid.hat_integrals();
                assert!(rel(den.iter().sum(), total) < 1e-9);
                // A constant texture: every numerator is the constant times the denominator.
                for (k, d) in den.iter().enumerate() {
                    assert!((num[2 * k] - 0.25 * d).abs() <= 1e-9 * total);
                    assert!((num[2 * k + 1] - d).abs() <= 1e-9 * total);
                }
                g = grid.coarser();
            }
        }
    }
}

#[test]
fn area_only_measure_gives_the_same_texel_areas() {
    let mesh = random_mesh(150, 9, -0.6, 1.6);
    for (w, h) in [(32, 32), (13, 7), (1, 5)] {
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
            let e = Edges::both(mode);
            let full = SurfaceMeasure::new(&mesh, w, h, e).texel_areas();
            let areas = SurfaceMeasure::measure(&mesh, w, h, e, Needs::AREAS).unwrap();
            assert!(!areas.has_moments());
            let total: f64 = full.iter().sum();
            for (a, b) in full.iter().zip(areas.texel_areas()) {
                assert!((a - b).abs() <= 1e-12 * total, "{w}x{h} {mode}: {a} vs {b}");
            }
        }
    }
}
