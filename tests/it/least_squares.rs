//! The least-squares methods and the objective (docs/design.md sections 3 and 5), checked through
//! the public API only: gradients come from finite differences of the exact objective, the
//! dual-basis prefilter from a dense solve, the objective from quadrature.

// The numerical kernels index several arrays (taps, slots, channels) by one index: index
// loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use crate::common;

use pamip::method::objective::Objective;
use pamip::method::{Method, MipBuilder, SolveOptions};
use pamip::{EdgeMode, Edges, Image, Mesh, MipChain, SurfaceMeasure};

const MODES: [EdgeMode; 3] = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];
const LS: [Method; 4] = [
    Method::PamBilinear,
    Method::PamBilinearConstrained,
    Method::PamTrilinear,
    Method::PamTrilinearConstrained,
];

fn build(mesh: &Mesh, img: &Image, edges: Edges, m: Method, opts: SolveOptions) -> MipChain {
    let measure = SurfaceMeasure::new(mesh, img.width, img.height, edges);
    MipBuilder::new(img, edges)
        .with_measure(&measure)
        .with_solve_options(opts)
        .build(m)
        .unwrap()
}

fn exact(opts: SolveOptions) -> SolveOptions {
    SolveOptions {
        regularization: 0.0,
        ..opts
    }
}

/// A sharp vertical black-white edge (plus a darker square), values exactly 0 and 1.
fn edge_texture(w: usize, h: usize, ch: usize) -> Image {
    let mut img = Image::new(w, h, ch);
    for y in 0..h {
        for x in 0..w {
            let v = if x >= w / 2 || (y < h / 3 && x < w / 4) {
                1.0
            } else {
                0.0
            };
            for c in 0..ch {
                img.texel_mut(x, y)[c] = if c == 1 { 1.0 - v } else { v };
            }
        }
    }
    img
}

/// A smooth texture with a few soft features, values in (0, 1).
fn smooth(w: usize, h: usize, ch: usize) -> Image {
    let mut img = Image::new(w, h, ch);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            for c in 0..ch {
                let s = (6.3 * (u + 0.3 * c as f64)).sin() * (4.1 * v).cos();
                img.texel_mut(x, y)[c] = (0.5 + 0.3 * s + 0.1 * (17.0 * u * v).sin()) as f32;
            }
        }
    }
    img
}

/// Value of an objective as a function of one coefficient: `(g, H)` with `E(c + t) = E(c) + g t
/// + H t^2 / 2` (exact for a quadratic, from three evaluations).
fn derivatives(
    eval: &dyn Fn(&MipChain) -> f64,
    chain: &mut MipChain,
    l: usize,
    i: usize,
) -> (f64, f64) {
    let c = chain.levels[l].data[i];
    let h = 1.0f32 / 64.0;
    let e0 = eval(chain);
    chain.levels[l].data[i] = c + h;
    let h1 = (chain.levels[l].data[i] - c) as f64;
    let ep = eval(chain);
    chain.levels[l].data[i] = c - h;
    let h2 = (c - chain.levels[l].data[i]) as f64;
    let em = eval(chain);
    chain.levels[l].data[i] = c;
    let den = h1 * h2 * (h1 + h2);
    let g = (h2 * h2 * (ep - e0) - h1 * h1 * (em - e0)) / den;
    let hh = 2.0 * (h2 * (ep - e0) + h1 * (em - e0)) / den;
    (g, hh)
}

/// Per coefficient of levels `1..`, `(gradient/2, diagonal A = H/2, gradient/2 at c = 0)` of the
/// objective `eval` (E's normal equations are `A c = r` with `grad E = 2 (A c - r)`).
fn normal_equations(
    eval: &dyn Fn(&MipChain) -> f64,
    chain: &MipChain,
    levels: std::ops::Range<usize>,
) -> Vec<(usize, usize, f64, f64, f64)> {
    let mut c = chain.clone();
    let mut zero = chain.clone();
    for l in levels.clone() {
        zero.levels[l].data.iter_mut().for_each(|v| *v = 0.0);
    }
    let mut out = Vec::new();
    for l in levels {
        for i in 0..c.levels[l].data.len() {
            let (g, h) = derivatives(eval, &mut c, l, i);
            let (g0, _) = derivatives(eval, &mut zero, l, i);
            out.push((l, i, 0.5 * g, 0.5 * h, 0.5 * g0));
        }
    }
    out
}

/// `||A c - r||_W / ||r||_W`, `||v||_W^2 = sum v_j^2 / A_jj` over coefficients with `A_jj > 0`.
fn relative_residual(ne: &[(usize, usize, f64, f64, f64)]) -> f64 {
    let scale = ne.iter().map(|e| e.3).fold(0.0, f64::max);
    let (mut r2, mut b2) = (0.0, 0.0);
    for &(_, _, g, a, g0) in ne {
        if a > 1e-12 * scale {
            r2 += g * g / a;
            b2 += g0 * g0 / a;
        }
    }
    (r2 / b2).sqrt()
}

#[test]
fn normal_equations_hold() {
    // Full-coverage meshes (no slivers): the exact normal equations, without regularisation.
    let opts = exact(SolveOptions::default());
    for (mesh, name) in [
        (common::square(1.0), "isometric"),
        (common::square(2.0), "stretched"),
    ] {
        for (w, h) in [(16, 16), (12, 10)] {
            for mode in MODES {
                let edges = Edges::both(mode);
                let img = common::noise(w, h, 2, 5);
                let measure = SurfaceMeasure::new(&mesh, w, h, edges);
                let obj = Objective::new(&measure, &img);
                let n = pamip::image::level_count(w, h);
                let chain = build(&mesh, &img, edges, Method::PamTrilinear, opts);
                let r = relative_residual(&normal_equations(&|c| obj.trilinear(c), &chain, 1..n));
                assert!(r < 3e-6, "{name} {w}x{h} {mode} trilinear: {r}");
                let chain = build(&mesh, &img, edges, Method::PamBilinear, opts);
                for l in 1..n {
                    let e = |c: &MipChain| obj.bilinear(c)[l - 1];
                    let r = relative_residual(&normal_equations(&e, &chain, l..l + 1));
                    assert!(r < 3e-6, "{name} {w}x{h} {mode} bilinear level {l}: {r}");
                }
            }
        }
    }
}

/// The atlas over an `n x n` texture of `smooth` values in `channels`, clamped at its edges:
/// the mesh, the edge modes, the texture and its measure.
fn clamped_atlas(n: usize, channels: usize) -> (Mesh, Edges, Image, SurfaceMeasure) {
    let (mesh, edges) = (common::atlas(), Edges::both(EdgeMode::Clamp));
    let img = smooth(n, n, channels);
    let measure = SurfaceMeasure::new(&mesh, n, n, edges);
    (mesh, edges, img, measure)
}

#[test]
fn normal_equations_hold_on_an_atlas_up_to_the_regularisation() {
    // With slivers: the default (regularised) solve; the Tikhonov term is the only residual.
    let (mesh, edges, img, measure) = clamped_atlas(32, 1);
    let obj = Objective::new(&measure, &img);
    let opts = SolveOptions::default();
    let chain = build(&mesh, &img, edges, Method::PamTrilinear, opts);
    let r = relative_residual(&normal_equations(&|c| obj.trilinear(c), &chain, 1..6));
    assert!(r < 1e-4, "trilinear {r}");
    let chain = build(&mesh, &img, edges, Method::PamTrilinear, exact(opts));
    let r = relative_residual(&normal_equations(&|c| obj.trilinear(c), &chain, 1..6));
    assert!(r < 3e-6, "trilinear, no regularisation: {r}");
}

#[test]
fn constrained_forms_satisfy_kkt() {
    let opts = exact(SolveOptions::default());
    for (w, h) in [(16, 16), (12, 10)] {
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp] {
            let edges = Edges::both(mode);
            let mesh = common::square(2.0);
            let img = edge_texture(w, h, 2);
            let measure = SurfaceMeasure::new(&mesh, w, h, edges);
            let obj = Objective::new(&measure, &img);
            let n = pamip::image::level_count(w, h);
            for m in [
                Method::PamBilinearConstrained,
                Method::PamTrilinearConstrained,
            ] {
                let chain = build(&mesh, &img, edges, m, opts);
                let mut checks = Vec::new();
                if m == Method::PamTrilinearConstrained {
                    checks.push(normal_equations(&|c| obj.trilinear(c), &chain, 1..n));
                } else {
                    for l in 1..n {
                        let e = |c: &MipChain| obj.bilinear(c)[l - 1];
                        checks.push(normal_equations(&e, &chain, l..l + 1));
                    }
                }
                let mut bound = 0;
                for ne in checks {
                    let b2: f64 = ne
                        .iter()
                        .filter(|e| e.3 > 0.0)
                        .map(|e| e.4 * e.4 / e.3)
                        .sum();
                    for &(l, i, g, a, _) in &ne {
                        // The gradient in the W norm, per coefficient: at most the tolerance.
                        let tol = 2e-6 * (b2 * a).sqrt();
                        let c = chain.levels[l].data[i];
                        assert!((0.0..=1.0).contains(&c), "{m}: {c} out of range");
                        let ok = if c == 0.0 {
                            bound += 1;
                            g >= -tol
                        } else if c == 1.0 {
                            bound += 1;
                            g <= tol
                        } else {
                            g.abs() <= tol
                        };
                        assert!(
                            ok,
                            "{m} {w}x{h} {mode} level {l} coef {i} = {c}: gradient {g}, tol {tol}"
                        );
                    }
                }
                assert!(
                    bound > 0,
                    "{m}: no bound was active, the test shows nothing"
                );
            }
        }
    }
}

#[test]
fn pam_trilinear_has_the_least_objective() {
    for (mesh, img, mode) in [
        (
            common::atlas(),
            common::noise(64, 64, 3, 7),
            EdgeMode::Repeat,
        ),
        (common::atlas(), smooth(48, 40, 2), EdgeMode::Clamp),
        (
            common::square(2.0),
            edge_texture(32, 32, 1),
            EdgeMode::Mirror,
        ),
    ] {
        let edges = Edges::both(mode);
        let measure = SurfaceMeasure::new(&mesh, img.width, img.height, edges);
        let obj = Objective::new(&measure, &img);
        let chains = common::all_chains(&mesh, &img, edges);
        let e: Vec<(Method, f64)> = chains.iter().map(|(m, c)| (*m, obj.trilinear(c))).collect();
        let best = e.iter().find(|x| x.0 == Method::PamTrilinear).unwrap().1;
        let best_c = e
            .iter()
            .find(|x| x.0 == Method::PamTrilinearConstrained)
            .unwrap()
            .1;
        // Two solves that both stop at the tolerance differ in E by about
        // ||r||_W^2 / lambda_min <= (1e-6)^2 F / eps: allow 1e-9 F, far below any real gap.
        let slack = 1e-9 * obj.f_squared();
        for &(m, v) in &e {
            assert!(
                best <= v + slack,
                "{mode}: pam-trilinear E = {best} > {m} E = {v}"
            );
            // Among chains within the range, the constrained one is best.
            if matches!(
                m,
                Method::Box | Method::Tent | Method::BoxIgnore | Method::PamBox | Method::PamTent
            ) || m == Method::PamBilinearConstrained
            {
                assert!(
                    best_c <= v + slack,
                    "{mode}: pam-trilinear-constrained {best_c} > {m} {v}"
                );
            }
        }
        // Each level of pam-bilinear is the best of its level.
        let bl: Vec<(Method, Vec<f64>)> =
            chains.iter().map(|(m, c)| (*m, obj.bilinear(c))).collect();
        let best = &bl.iter().find(|x| x.0 == Method::PamBilinear).unwrap().1;
        for (m, v) in &bl {
            for (l, (b, x)) in best.iter().zip(v).enumerate() {
                assert!(
                    *b <= x + slack,
                    "{mode} level {}: pam-bilinear {b} > {m} {x}",
                    l + 1
                );
            }
        }
    }
}

/// `integral_0^1 f g` for piecewise-linear `f`, `g` with breakpoints on multiples of `1/k`:
/// Simpson's rule on every piece is exact.
fn integrate(f: impl Fn(f64) -> f64, k: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..k {
        let (a, b) = (i as f64 / k as f64, (i + 1) as f64 / k as f64);
        s += (b - a) / 6.0 * (f(a) + 4.0 * f(0.5 * (a + b)) + f(b));
    }
    s
}

/// The periodic hat of texel `i` of an `n`-texel level.
fn periodic_hat(n: usize, i: usize, u: f64) -> f64 {
    (-3..=3)
        .map(|m| {
            let s = n as f64 * u - i as f64 - 0.5 + (m * n as i64) as f64;
            (1.0 - s.abs()).max(0.0)
        })
        .sum()
}

/// Solves the dense symmetric system `a x = b` (Gaussian elimination with partial pivoting).
fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

#[test]
fn isometric_repeat_is_the_dual_basis_prefilter() {
    // rho = 1 on the whole square, periodic hats: M = Kx (x) Ky and b = (Cx (x) Cy) c_0 with the
    // 1-D mass and cross matrices of the periodic bilinear basis (Kajiya-Ullner).
    let n0 = 16;
    let img = common::noise(n0, n0, 2, 3);
    let edges = Edges::both(EdgeMode::Repeat);
    let opts = SolveOptions {
        tolerance: 1e-11,
        ..exact(SolveOptions::default())
    };
    let chain = build(&common::square(1.0), &img, edges, Method::PamBilinear, opts);
    let k = 4 * n0;
    for l in 1..pamip::image::level_count(n0, n0) {
        let n = n0 >> l;
        // The 1-D integrals of level l's hats times those of a level of `m` texels.
        let gram = |m: usize| -> Vec<Vec<f64>> {
            (0..n)
                .map(|i| {
                    (0..m)
                        .map(|j| integrate(|u| periodic_hat(n, i, u) * periodic_hat(m, j, u), k))
                        .collect()
                })
                .collect()
        };
        let (kk, cc) = (gram(n), gram(n0));
        for c in 0..2 {
            let mut a = vec![vec![0.0; n * n]; n * n];
            let mut b = vec![0.0; n * n];
            for (jy, ky) in (0..n).flat_map(|y| (0..n).map(move |x| (y, x))).enumerate() {
                let (y1, x1) = ky;
                for (iy, (y2, x2)) in (0..n).flat_map(|y| (0..n).map(move |x| (y, x))).enumerate() {
                    a[jy][iy] = kk[y1][y2] * kk[x1][x2];
                }
                for y0 in 0..n0 {
                    for x0 in 0..n0 {
                        b[jy] += cc[y1][y0] * cc[x1][x0] * img.texel(x0, y0)[c] as f64;
                    }
                }
            }
            let x = dense_solve(a, b);
            for (j, want) in x.iter().enumerate() {
                let got = chain.levels[l].data[j * 2 + c] as f64;
                assert!(
                    (got - want).abs() < 2e-6,
                    "level {l} texel {j}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn constant_texture_stays_constant() {
    for value in [[0.3f32, 0.999, 0.0], [1.0, 0.5, 0.25]] {
        for mesh in [common::atlas(), common::sparse()] {
            for (w, h) in [(32, 32), (37, 20)] {
                for mode in MODES {
                    let img = Image::filled(w, h, &value);
                    let edges = Edges::both(mode);
                    for m in LS {
                        let chain = build(&mesh, &img, edges, m, SolveOptions::default());
                        for level in &chain.levels[1..] {
                            for (i, x) in level.data.iter().enumerate() {
                                assert!((x - value[i % 3]).abs() < 1e-6, "{m} {mode}: {x}");
                            }
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn constrained_forms_stay_in_range_and_unconstrained_overshoot() {
    let img = edge_texture(64, 64, 3);
    for mesh in [common::square(1.0), common::atlas()] {
        for mode in MODES {
            let edges = Edges::both(mode);
            for m in LS {
                let chain = build(&mesh, &img, edges, m, SolveOptions::default());
                let (lo, hi) = chain.levels[1..]
                    .iter()
                    .flat_map(|l| l.data.iter())
                    .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
                if matches!(m, Method::PamBilinear | Method::PamTrilinear) {
                    // Least squares rings at a sharp edge (slides "Optimized Filtering").
                    assert!(lo < -0.01 && hi > 1.01, "{m} {mode}: [{lo}, {hi}]");
                } else {
                    assert!(lo >= 0.0 && hi <= 1.0, "{m} {mode}: [{lo}, {hi}]");
                }
            }
        }
    }
    // Other bounds pass through.
    let measure = SurfaceMeasure::new(&common::atlas(), 64, 64, Edges::default());
    let chain = MipBuilder::new(&img, Edges::default())
        .with_measure(&measure)
        .with_bounds(0.1, 0.8)
        .build(Method::PamTrilinearConstrained)
        .unwrap();
    for x in chain.levels[1..].iter().flat_map(|l| l.data.iter()) {
        assert!((0.1..=0.8).contains(x), "{x}");
    }
    // Float textures store any value (`Texture::storable_range` is unbounded): the constrained
    // forms then reach the unconstrained optimum, overshoot included.
    let objective = Objective::new(&measure, &img);
    for (free, bounded) in [
        (Method::PamBilinear, Method::PamBilinearConstrained),
        (Method::PamTrilinear, Method::PamTrilinearConstrained),
    ] {
        let b = MipBuilder::new(&img, Edges::default()).with_measure(&measure);
        let a = b.build(free).unwrap();
        let c = b
            .with_bounds(f64::NEG_INFINITY, f64::INFINITY)
            .build(bounded)
            .unwrap();
        assert!(c
            .levels
            .iter()
            .all(|l| l.data.iter().all(|x| x.is_finite())));
        assert!(c.levels[1..]
            .iter()
            .any(|l| l.data.iter().any(|&x| x < -0.01)));
        let (ea, ec) = (objective.trilinear(&a), objective.trilinear(&c));
        assert!(
            (ea - ec).abs() <= 1e-6 * ea,
            "{free} {ea} vs {bounded} {ec}"
        );
    }
}

#[test]
fn every_size_and_edge_mode_converges() {
    let mesh = common::atlas();
    for (w, h) in [(37, 20), (8, 1), (1, 9), (2, 2), (100, 3)] {
        for mode in MODES {
            let img = common::noise(w, h, 4, 11);
            let edges = Edges {
                u: mode,
                v: MODES[(mode as usize + 1) % 3],
            };
            for m in LS {
                let chain = build(&mesh, &img, edges, m, SolveOptions::default());
                let r = chain.solver.as_ref().unwrap();
                let n = pamip::image::level_count(w, h);
                let solves = if matches!(m, Method::PamBilinear | Method::PamBilinearConstrained) {
                    n - 1
                } else {
                    1
                };
                assert_eq!(r.iterations.len(), solves, "{m} {w}x{h}");
                assert!(r.relative_residual <= 1e-6, "{m} {w}x{h} {mode}: {r:?}");
                assert!(chain
                    .levels
                    .iter()
                    .all(|l| l.data.iter().all(|x| x.is_finite())));
            }
        }
    }
}

/// Bilinear sample of `img` at `(u, v)` with the edge modes (GL rules).
fn sample(img: &Image, u: f64, v: f64, edges: Edges, c: usize) -> f64 {
    let (x, y) = (u * img.width as f64 - 0.5, v * img.height as f64 - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let ix = |i: f64| edges.u.index(i as i64, img.width);
    let iy = |i: f64| edges.v.index(i as i64, img.height);
    let t = |a: f64, b: f64| img.texel(ix(a), iy(b))[c] as f64;
    (1.0 - fy) * ((1.0 - fx) * t(x0, y0) + fx * t(x0 + 1.0, y0))
        + fy * ((1.0 - fx) * t(x0, y0 + 1.0) + fx * t(x0 + 1.0, y0 + 1.0))
}

/// A quadrature rule: `rule(f)` integrates `f(u, v) rho`.
type Rule<'a> = &'a dyn Fn(&dyn Fn(f64, f64) -> f64) -> f64;

/// `(E, bilinear objectives)` of `chain` by quadrature.
fn quadrature(chain: &MipChain, edges: Edges, rule: Rule) -> (f64, Vec<f64>) {
    let n = chain.levels.len();
    let ch = chain.levels[0].channels;
    let g = |l: usize, u: f64, v: f64, c: usize| sample(&chain.levels[l], u, v, edges, c);
    let e = rule(&|u, v| {
        let mut s = 0.0;
        for c in 0..ch {
            let f = g(0, u, v, c);
            for l in 0..n - 1 {
                let (a, b) = (g(l, u, v, c) - f, g(l + 1, u, v, c) - f);
                s += (a * a + b * b + a * b) / 3.0;
            }
        }
        s
    });
    let bl = (1..n)
        .map(|l| {
            rule(&|u, v| {
                (0..ch)
                    .map(|c| (g(l, u, v, c) - g(0, u, v, c)).powi(2))
                    .sum()
            })
        })
        .collect();
    (e, bl)
}

#[test]
fn objective_matches_quadrature() {
    // Full isometric square: rho = 1 and the integrand is a polynomial of degree <= 2 per axis
    // on every cell of the half-texel grid, so 3-point Gauss per cell is exact.
    let gauss = |n: usize, f: &dyn Fn(f64, f64) -> f64| {
        let (p, w) = (
            [-0.7745966692414834, 0.0, 0.7745966692414834],
            [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0],
        );
        let h = 1.0 / (2 * n) as f64;
        let mut s = 0.0;
        for i in 0..2 * n {
            for j in 0..2 * n {
                for a in 0..3 {
                    for b in 0..3 {
                        let u = (i as f64 + 0.5 + 0.5 * p[a]) * h;
                        let v = (j as f64 + 0.5 + 0.5 * p[b]) * h;
                        s += w[a] * w[b] * 0.25 * h * h * f(u, v);
                    }
                }
            }
        }
        s
    };
    for mode in MODES {
        let edges = Edges::both(mode);
        let img = common::noise(8, 8, 2, 13);
        let measure = SurfaceMeasure::new(&common::square(1.0), 8, 8, edges);
        let obj = Objective::new(&measure, &img);
        let b = MipBuilder::new(&img, edges).with_measure(&measure);
        for m in [Method::Box, Method::Lanczos3, Method::PamTrilinear] {
            let chain = b.build(m).unwrap();
            let (e, bl) = quadrature(&chain, edges, &|f| gauss(8, f));
            let got = obj.trilinear(&chain);
            assert!(
                (got - e).abs() < 1e-12 * obj.f_squared(),
                "{m} {mode}: {got} vs {e}"
            );
            for (x, y) in obj.bilinear(&chain).iter().zip(&bl) {
                assert!(
                    (x - y).abs() < 1e-12 * obj.f_squared(),
                    "{m} {mode}: {x} vs {y}"
                );
            }
        }
    }
    // An atlas: midpoint rule over each triangle's samples, rho summed where charts overlap.
    let mesh = common::atlas();
    let edges = Edges::both(EdgeMode::Clamp);
    let img = common::noise(8, 8, 1, 17);
    let measure = SurfaceMeasure::new(&mesh, 8, 8, edges);
    let obj = Objective::new(&measure, &img);
    let chain = MipBuilder::new(&img, edges).build(Method::Box).unwrap();
    let k = 1200;
    let midpoint = |f: &dyn Fn(f64, f64) -> f64| {
        let mut s = 0.0;
        for t in &mesh.triangles {
            let rho = t.area() / t.uv_signed_area().abs();
            let (lo, hi) = (
                t.uv[0].min(t.uv[1]).min(t.uv[2]),
                t.uv[0].max(t.uv[1]).max(t.uv[2]),
            );
            for i in (lo.x * k as f64) as usize..=(hi.x * k as f64) as usize {
                for j in (lo.y * k as f64) as usize..=(hi.y * k as f64) as usize {
                    let p =
                        glam::DVec2::new((i as f64 + 0.5) / k as f64, (j as f64 + 0.5) / k as f64);
                    let inside = (0..3).all(|e| {
                        let (a, b) = (t.uv[e], t.uv[(e + 1) % 3]);
                        (b - a).perp_dot(p - a) * t.uv_signed_area().signum() >= 0.0
                    });
                    if inside {
                        s += rho * f(p.x, p.y) / (k * k) as f64;
                    }
                }
            }
        }
        s
    };
    let (e, bl) = quadrature(&chain, edges, &midpoint);
    let got = obj.trilinear(&chain);
    assert!((got - e).abs() < 5e-3 * e, "atlas: {got} vs {e}");
    for (x, y) in obj.bilinear(&chain).iter().zip(&bl) {
        assert!((x - y).abs() < 5e-3 * y, "atlas bilinear: {x} vs {y}");
    }
    let f2 = midpoint(&|u, v| sample(&img, u, v, edges, 0).powi(2));
    assert!((obj.f_squared() - f2).abs() < 5e-3 * f2);
}

#[test]
fn regularisation_leaves_well_covered_texels_alone() {
    let (mesh, edges, img, measure) = clamped_atlas(64, 3);
    let (w, h) = (64, 64);
    let areas = measure.texel_areas();
    let tight = SolveOptions {
        tolerance: 1e-9,
        max_iterations: 20000,
        ..SolveOptions::default()
    };
    for m in [Method::PamBilinear, Method::PamTrilinear] {
        let reg = build(&mesh, &img, edges, m, tight);
        let none = build(
            &mesh,
            &img,
            edges,
            m,
            SolveOptions {
                regularization: 1e-10,
                ..tight
            },
        );
        let mut compared = 0;
        for l in 1..reg.levels.len() {
            let (lw, lh) = (reg.levels[l].width, reg.levels[l].height);
            let s = 1usize << l;
            for y in 0..lh {
                for x in 0..lw {
                    // Well covered: every level-0 texel under the hat's support, and one more
                    // around it, carries surface.
                    let (x0, x1) = (
                        (x * s) as i64 - s as i64 / 2 - 1,
                        ((x + 1) * s + s / 2) as i64 + 1,
                    );
                    let (y0, y1) = (
                        (y * s) as i64 - s as i64 / 2 - 1,
                        ((y + 1) * s + s / 2) as i64 + 1,
                    );
                    if x0 < 0 || y0 < 0 || x1 > w as i64 || y1 > h as i64 {
                        continue;
                    }
                    let covered = (y0..y1)
                        .all(|yy| (x0..x1).all(|xx| areas[yy as usize * w + xx as usize] > 0.0));
                    if !covered {
                        continue;
                    }
                    compared += 1;
                    for c in 0..3 {
                        let (a, b) = (reg.levels[l].texel(x, y)[c], none.levels[l].texel(x, y)[c]);
                        assert!((a - b).abs() < 1e-4, "{m} level {l} ({x},{y}): {a} vs {b}");
                    }
                }
            }
        }
        assert!(compared > 50, "{compared}");
    }
}

#[test]
fn solver_reports_what_it_reached() {
    let img = common::noise(64, 64, 3, 1);
    let edges = Edges::default();
    for m in LS {
        let chain = build(&common::atlas(), &img, edges, m, SolveOptions::default());
        let r = chain.solver.expect("least-squares methods report");
        assert!(r.relative_residual <= 1e-6, "{m} {r:?}");
        assert!(r.iterations.iter().any(|&i| i > 0));
    }
    let chain = MipBuilder::new(&img, edges).build(Method::Box).unwrap();
    assert!(chain.solver.is_none());
    // Too few iterations: the report says so.
    let chain = build(
        &common::atlas(),
        &img,
        edges,
        Method::PamTrilinear,
        SolveOptions {
            max_iterations: 2,
            ..SolveOptions::default()
        },
    );
    let r = chain.solver.unwrap();
    assert_eq!(r.iterations, vec![2]);
    assert!(r.relative_residual > 1e-6);
}

#[test]
fn solutions_do_not_depend_on_the_scale_of_the_surface() {
    // The density scales by s^2 when the mesh does by s; the minimisers do not change. Tiny and
    // huge surfaces must not underflow or overflow anywhere (fuzz finding ls-nan-tiny-surface).
    let img = common::noise(10, 4, 2, 9);
    let edges = Edges::both(EdgeMode::Mirror);
    let scaled = |s: f64| {
        let mut m = common::atlas();
        for t in &mut m.triangles {
            for p in &mut t.pos {
                *p *= s;
            }
        }
        m
    };
    for m in LS {
        let base = build(&common::atlas(), &img, edges, m, SolveOptions::default());
        for s in [1e-23, 1e20] {
            let chain = build(&scaled(s), &img, edges, m, SolveOptions::default());
            for (a, b) in chain.levels.iter().zip(&base.levels) {
                for (x, y) in a.data.iter().zip(&b.data) {
                    assert!((x - y).abs() < 1e-5, "{m} scale {s}: {x} vs {y}");
                }
            }
        }
    }
}

#[test]
fn extreme_density_contrasts_stay_finite() {
    // A sliver carrying 30 orders of magnitude more surface per UV area than its neighbour
    // (fuzz finding ls-precond-nan-extreme-density).
    use glam::{DVec2, DVec3};
    let v = DVec2::new;
    let mut mesh = Mesh {
        triangles: common::chart(v(0.1, 0.1), v(0.6, 0.7), 1.0, 1.0, 2, 0.0, 0.0),
    };
    let (a, b, c) = (v(0.5, 0.5), v(0.5 + 1e-6, 0.5), v(0.5, 0.5 + 3e-7));
    mesh.triangles.push(pamip::Triangle {
        pos: [
            DVec3::ZERO,
            DVec3::new(1e15, 0.0, 0.0),
            DVec3::new(0.0, 1e15, 0.0),
        ],
        uv: [a, b, c],
    });
    for mode in MODES {
        let img = common::noise(8, 8, 1, 3);
        for m in LS {
            let chain = build(&mesh, &img, Edges::both(mode), m, SolveOptions::default());
            for l in &chain.levels {
                assert!(
                    l.data.iter().all(|x| x.is_finite()),
                    "{m} {mode}: {:?}",
                    l.data
                );
            }
        }
    }
}
