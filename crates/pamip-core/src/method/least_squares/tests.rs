//! The assembly against an independent dense one made straight from the base grid, where the
//! hats of every level are polynomial (no bands, no coarse grids, no compact storage).

use glam::{DVec2, DVec3};

use super::system::{assemble, Assembly};
use super::*;
use crate::edge::EdgeMode;
use crate::image::level_count;
use crate::measure::grid::{level_len, Tap};
use crate::mesh::{Mesh, Triangle};
use crate::test_util::{self, noise};

/// `n` random triangles of radius 0.05 to 0.2 over `[lo, hi]^2`.
fn random_mesh(n: usize, seed: u64, lo: f64, hi: f64) -> Mesh {
    test_util::random_mesh(n, seed, lo, hi, 0.15)
}

fn product(t: &Tap, u: &Tap) -> [f64; 3] {
    [t.a * u.a, t.a * u.b + t.b * u.a, t.b * u.b]
}

/// Dense `M_ll`, `M_l,l+1` and `b_l` of level `l` from the base cells.
/// Dense `M_ll`, `M_l,l+1` and `b_l`.
type Dense = (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<Vec<f64>>);

fn reference(m: &SurfaceMeasure, img: &Image, l: usize, coarsest: bool) -> Dense {
    let (w, h) = (m.width(), m.height());
    let (wl, hl) = (level_len(w, l), level_len(h, l));
    let (wu, hu) = (level_len(w, l + 1), level_len(h, l + 1));
    let ch = img.channels;
    let mut mll = vec![vec![0.0; wl * hl]; wl * hl];
    let mut mlu = vec![vec![0.0; wu * hu]; wl * hl];
    let mut b = vec![vec![0.0; ch]; wl * hl];
    let nx = m.xa.cells();
    let mut row = vec![[0.0; 9]; nx];
    for q in 0..m.ya.cells() {
        m.row_moments(q, &mut row);
        let (ty, tuy, t0y) = (m.ya.taps(l, q), m.ya.taps(l + 1, q), m.ya.taps(0, q));
        for (p, mm) in row.iter().enumerate() {
            let (tx, tux, t0x) = (m.xa.taps(l, p), m.xa.taps(l + 1, p), m.xa.taps(0, p));
            let int = |cx: [f64; 3], cy: [f64; 3]| {
                let mut s = 0.0;
                for a in 0..3 {
                    for bb in 0..3 {
                        s += cx[a] * cy[bb] * mm[3 * a + bb];
                    }
                }
                s
            };
            for iy in &ty {
                for ix in &tx {
                    let j = iy.texel * wl + ix.texel;
                    for ky in &ty {
                        for kx in &tx {
                            mll[j][ky.texel * wl + kx.texel] +=
                                int(product(ix, kx), product(iy, ky));
                        }
                    }
                    if !coarsest {
                        for ky in &tuy {
                            for kx in &tux {
                                mlu[j][ky.texel * wu + kx.texel] +=
                                    int(product(ix, kx), product(iy, ky));
                            }
                        }
                    }
                    for ky in &t0y {
                        for kx in &t0x {
                            let v = int(product(ix, kx), product(iy, ky));
                            for (c, bo) in b[j].iter_mut().enumerate() {
                                *bo += v * img.texel(kx.texel, ky.texel)[c] as f64;
                            }
                        }
                    }
                }
            }
        }
    }
    (mll, mlu, b)
}

fn check(asm: &Assembly, m: &SurfaceMeasure, img: &Image, what: &str) {
    let levels = level_count(m.width(), m.height());
    assert_eq!(asm.levels.len(), levels - 1);
    let scale = m.total();
    for (li, s) in asm.levels.iter().enumerate() {
        let l = li + 1;
        let coarsest = l + 1 == levels;
        let (mll, mlu, b) = reference(m, img, l, coarsest);
        let (w, h) = (s.width(), s.height());
        let wu = level_len(m.width(), l + 1);
        let mut got = vec![vec![0.0; mll.len()]; mll.len()];
        let mut got_u = vec![vec![0.0; mlu[0].len()]; mll.len()];
        for jy in 0..h {
            for jx in 0..w {
                let j = jy * w + jx;
                for sy in 0..3 {
                    for sx in 0..3 {
                        let k = s.y.part[jy][sy] as usize * w + s.x.part[jx][sx] as usize;
                        got[j][k] += s.entry(jx, jy, sy, sx) * asm.scale;
                        if !coarsest {
                            let k = s.y.up[jy][sy] as usize * wu + s.x.up[jx][sx] as usize;
                            got_u[j][k] += s.coupling(jx, jy, sy, sx) * asm.scale;
                        }
                    }
                }
                let den: f64 = mll[j].iter().sum();
                assert!(
                    (s.rows[jy].den[jx] * asm.scale - den).abs() <= 1e-11 * scale,
                    "{what} l{l} den {jx},{jy}: {} vs {den}",
                    s.rows[jy].den[jx]
                );
                for c in 0..img.channels {
                    let v = s.rows[jy].b[jx * img.channels + c] * asm.scale;
                    assert!((v - b[j][c]).abs() <= 1e-11 * scale, "{what} l{l} b");
                }
            }
        }
        // The assembled matrix M (and coupling C) against the dense one, entry by entry.
        for (name, got, want) in [("M", &got, &mll), ("C", &got_u, &mlu)] {
            for (j, (g, w)) in got.iter().zip(want.iter()).enumerate() {
                for (k, (g, w)) in g.iter().zip(w).enumerate() {
                    let d = (g - w).abs();
                    assert!(d <= 1e-11 * scale, "{what} l{l} {name}[{j},{k}] {g} vs {w}");
                }
            }
        }
    }
}

#[test]
fn assembly_matches_a_dense_one_from_the_base_grid() {
    let modes = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];
    for (w, h) in [(8, 8), (5, 3), (13, 6), (2, 7), (1, 4), (64, 32)] {
        for (i, mode) in modes.into_iter().enumerate() {
            // Triangles past the border exercise the folds of every mode.
            let mesh = random_mesh(25, 7 + i as u64, -0.2, 1.2);
            let m = SurfaceMeasure::new(&mesh, w, h, Edges::both(mode));
            let img = noise(w, h, 2, 3);
            let asm = assemble(&m, &img);
            check(&asm, &m, &img, &format!("{w}x{h} {mode}"));
        }
    }
    // Mixed modes.
    let mesh = random_mesh(25, 11, -0.2, 1.2);
    let edges = Edges {
        u: EdgeMode::Repeat,
        v: EdgeMode::Clamp,
    };
    let m = SurfaceMeasure::new(&mesh, 12, 10, edges);
    let img = noise(12, 10, 1, 4);
    check(&assemble(&m, &img), &m, &img, "mixed");
}

#[test]
fn compact_texels_are_the_common_case_inside_charts() {
    // One big isometric chart: most level-1 texels have a constant density on their support.
    let v = DVec2::new;
    let t = |a: DVec2, b: DVec2, c: DVec2| Triangle {
        pos: [a, b, c].map(|p| DVec3::new(p.x, p.y, 0.0)),
        uv: [a, b, c],
    };
    let mesh = Mesh {
        triangles: vec![
            t(v(0.1, 0.1), v(0.9, 0.1), v(0.9, 0.9)),
            t(v(0.1, 0.1), v(0.9, 0.9), v(0.1, 0.9)),
        ],
    };
    let m = SurfaceMeasure::new(&mesh, 128, 128, Edges::both(EdgeMode::Repeat));
    let img = noise(128, 128, 3, 5);
    let asm = assemble(&m, &img);
    let s = &asm.levels[0];
    let compact: usize = s
        .rows
        .iter()
        .map(|r| r.rec.iter().filter(|&&r| r == system::UNIFORM).count())
        .sum();
    assert!(
        compact as f64 > 0.8 * s.texels() as f64,
        "{compact} of {}",
        s.texels()
    );
    check(&asm, &m, &img, "one chart");
}

#[test]
fn warm_start_is_pam_tent() {
    let mesh = random_mesh(30, 5, 0.0, 1.0);
    let m = SurfaceMeasure::new(&mesh, 40, 24, Edges::both(EdgeMode::Clamp));
    let img = noise(40, 24, 3, 9);
    let asm = assemble(&m, &img);
    let tent = crate::method::pam::tent_levels(&img, &m, Edges::both(EdgeMode::Clamp));
    for (li, (t, _)) in tent.iter().enumerate() {
        let sys = Problem::new(&asm, Kind::Bilinear(li), 1e-4);
        for j in 0..t.texels() {
            if sys.used[0][j] {
                for c in 0..3 {
                    let d = sys.tent(0, j, c) - t.data[j * 3 + c] as f64;
                    assert!(d.abs() < 1e-6, "level {} texel {j}: {d}", li + 1);
                }
            }
        }
    }
}
