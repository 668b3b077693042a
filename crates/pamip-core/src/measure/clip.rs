//! Convex polygon clipping against axis-aligned lines and closed-form polygon moments
//! (docs/design.md section 4).

/// A convex polygon; a triangle clipped by two strips has at most 7 vertices.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Poly {
    pub n: usize,
    pub p: [[f64; 2]; 10],
}

impl Poly {
    pub fn triangle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Poly {
        let mut p = [[0.0; 2]; 10];
        p[0] = a;
        p[1] = b;
        p[2] = c;
        Poly { n: 3, p }
    }

    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.p[..self.n]
    }

    /// The range of coordinate `axis` (0 = u, 1 = v).
    pub fn range(&self, axis: usize) -> (f64, f64) {
        self.vertices()
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v[axis]), hi.max(v[axis]))
            })
    }

    /// The polygon cut to `lo <= x[axis] <= hi` (Sutherland-Hodgman on two parallel lines).
    /// Intersection points get the line's coordinate exactly.
    pub fn clip(&self, axis: usize, lo: f64, hi: f64) -> Poly {
        let a = self.clip_half(axis, lo, true);
        a.clip_half(axis, hi, false)
    }

    fn clip_half(&self, axis: usize, c: f64, keep_above: bool) -> Poly {
        let mut out = Poly {
            n: 0,
            p: [[0.0; 2]; 10],
        };
        if self.n == 0 {
            return out;
        }
        // Signed distance to the line, positive inside.
        let side = |v: &[f64; 2]| if keep_above { v[axis] - c } else { c - v[axis] };
        let other = 1 - axis;
        let mut a = self.p[self.n - 1];
        let mut da = side(&a);
        for &b in &self.p[..self.n] {
            let db = side(&b);
            if (da >= 0.0) != (db >= 0.0) && out.n < out.p.len() {
                let t = (c - a[axis]) / (b[axis] - a[axis]);
                let mut v = [0.0; 2];
                v[axis] = c;
                v[other] = a[other] + t * (b[other] - a[other]);
                out.p[out.n] = v;
                out.n += 1;
            }
            if db >= 0.0 && out.n < out.p.len() {
                out.p[out.n] = b;
                out.n += 1;
            }
            a = b;
            da = db;
        }
        if out.n < 3 {
            out.n = 0;
        }
        out
    }

    /// The interval of `u` on which the polygon meets the line `v = y` in its vertices (after
    /// a clip at `y`, exactly the polygon's chord there).
    pub fn chord_at(&self, y: f64) -> Option<(f64, f64)> {
        let mut r: Option<(f64, f64)> = None;
        for v in self.vertices() {
            if v[1] == y {
                r = Some(match r {
                    None => (v[0], v[0]),
                    Some((lo, hi)) => (lo.min(v[0]), hi.max(v[0])),
                });
            }
        }
        r
    }
}

/// `COEF[a][b][i][j] = C(a,i) C(b,j) (i+j)! (a+b-i-j)! / (a+b+2)!`: the integral of
/// `s^a t^b` over the triangle `(0, p, q)` is `cross(p, q) * sum COEF p_s^i p_t^j q_s^(a-i)
/// q_t^(b-j)` (barycentric monomial integration, `int l1^m l2^n = 2|T| m! n! / (m+n+2)!`).
#[cfg(test)]
const COEF: [[[[f64; 3]; 3]; 3]; 3] = coef_table();

#[cfg(test)]
const fn coef_table() -> [[[[f64; 3]; 3]; 3]; 3] {
    const FACT: [f64; 7] = [1.0, 1.0, 2.0, 6.0, 24.0, 120.0, 720.0];
    const BINOM: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 2.0, 1.0]];
    let mut t = [[[[0.0; 3]; 3]; 3]; 3];
    let mut a = 0;
    while a < 3 {
        let mut b = 0;
        while b < 3 {
            let mut i = 0;
            while i <= a {
                let mut j = 0;
                while j <= b {
                    t[a][b][i][j] = BINOM[a][i] * BINOM[b][j] * FACT[i + j] * FACT[a + b - i - j]
                        / FACT[a + b + 2];
                    j += 1;
                }
                i += 1;
            }
            b += 1;
        }
        a += 1;
    }
    t
}

/// The reference for [`column_moments`] in tests: a triangle fan from the local origin.
///
/// Moments `m[3a + b] = integral of s^a t^b ds dt` over the polygon in the local frame
/// `s = (u - x0) / dx`, `t = (v - y0) / dy`. Orientation-independent.
#[cfg(test)]
pub(crate) fn local_moments(poly: &Poly, x0: f64, y0: f64, dx: f64, dy: f64) -> [f64; 9] {
    let mut m = [0.0; 9];
    let n = poly.n;
    let (rx, ry) = (1.0 / dx, 1.0 / dy);
    let local = |v: [f64; 2]| [(v[0] - x0) * rx, (v[1] - y0) * ry];
    let mut p = local(poly.p[n - 1]);
    for k in 0..n {
        let q = local(poly.p[k]);
        let cross = p[0] * q[1] - p[1] * q[0];
        if cross != 0.0 {
            let ps = [1.0, p[0], p[0] * p[0]];
            let pt = [1.0, p[1], p[1] * p[1]];
            let qs = [1.0, q[0], q[0] * q[0]];
            let qt = [1.0, q[1], q[1] * q[1]];
            for a in 0..3 {
                for b in 0..3 {
                    let mut sum = 0.0;
                    for i in 0..=a {
                        for j in 0..=b {
                            sum += COEF[a][b][i][j] * ps[i] * pt[j] * qs[a - i] * qt[b - j];
                        }
                    }
                    m[3 * a + b] += cross * sum;
                }
            }
        }
        p = q;
    }
    if m[0] < 0.0 {
        m.iter_mut().for_each(|x| *x = -*x);
    }
    m
}

/// Moments of the whole local unit square: `1 / ((a+1)(b+1))`.
pub(crate) const FULL: [f64; 9] = [
    1.0,
    1.0 / 2.0,
    1.0 / 3.0,
    1.0 / 2.0,
    1.0 / 4.0,
    1.0 / 6.0,
    1.0 / 3.0,
    1.0 / 6.0,
    1.0 / 9.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_moments(poly: &Poly, n: usize) -> [f64; 9] {
        // Midpoint quadrature over a fine grid of the unit square, inside-test by half planes.
        let v = poly.vertices();
        let mut m = [0.0; 9];
        let h = 1.0 / n as f64;
        let orient = {
            let mut a = 0.0;
            for k in 0..v.len() {
                let (p, q) = (v[k], v[(k + 1) % v.len()]);
                a += p[0] * q[1] - p[1] * q[0];
            }
            a.signum()
        };
        for i in 0..n {
            for j in 0..n {
                let (s, t) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
                let inside = (0..v.len()).all(|k| {
                    let (p, q) = (v[k], v[(k + 1) % v.len()]);
                    orient * ((q[0] - p[0]) * (t - p[1]) - (q[1] - p[1]) * (s - p[0])) >= 0.0
                });
                if inside {
                    for a in 0..3 {
                        for b in 0..3 {
                            m[3 * a + b] += s.powi(a as i32) * t.powi(b as i32) * h * h;
                        }
                    }
                }
            }
        }
        m
    }

    #[test]
    fn unit_square_moments() {
        let mut sq = Poly::triangle([0.0, 0.0], [1.0, 0.0], [1.0, 1.0]);
        sq.p[3] = [0.0, 1.0];
        sq.n = 4;
        let m = local_moments(&sq, 0.0, 0.0, 1.0, 1.0);
        for k in 0..9 {
            assert!((m[k] - FULL[k]).abs() < 1e-15, "{k}");
        }
    }

    #[test]
    fn moments_match_quadrature_for_clipped_triangles() {
        let tris = [
            ([-0.3, 0.1], [1.4, 0.4], [0.2, 1.3]),
            ([0.9, 0.95], [0.1, 0.7], [0.5, -0.2]),
            ([0.2, 0.2], [0.8, 0.3], [0.4, 0.9]),
        ];
        for (a, b, c) in tris {
            let poly = Poly::triangle(a, b, c).clip(0, 0.0, 1.0).clip(1, 0.0, 1.0);
            let exact = local_moments(&poly, 0.0, 0.0, 1.0, 1.0);
            let quad = quad_moments(&poly, 1200);
            for k in 0..9 {
                assert!(
                    (exact[k] - quad[k]).abs() < 2e-3 * exact[0],
                    "{k}: {exact:?} {quad:?}"
                );
            }
        }
    }

    #[test]
    fn clipping_keeps_area() {
        let t = Poly::triangle([0.0, 0.0], [4.0, 0.0], [0.0, 4.0]);
        let mut total = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                let c = t
                    .clip(0, i as f64, i as f64 + 1.0)
                    .clip(1, j as f64, j as f64 + 1.0);
                if c.n > 0 {
                    total += local_moments(&c, 0.0, 0.0, 1.0, 1.0)[0];
                }
            }
        }
        assert!((total - 8.0).abs() < 1e-12);
    }
}

/// Moments (as [`local_moments`]) of the part of a convex counter-clockwise polygon lying in the
/// strip `y0 <= v <= y0 + dy` that falls in the column `x0 <= u <= x1`, without clipping it.
///
/// Green's theorem with the form `s^(a+1) t^b / (a+1) dt`: horizontal boundary pieces and the
/// column's left side (`s = 0`) add nothing, so the moments are the integrals along the polygon's
/// edges inside the column plus `integral of t^b / (a+1)` along the chord that the column's right
/// side (`s = 1`) cuts from the polygon. Each edge integral is a polynomial of degree <= 5 along
/// the edge: 3-point Gauss-Legendre is exact for it. With `ALL = false` only the area `m[0]` is
/// computed.
pub(crate) fn column_moments<const ALL: bool>(
    poly: &Poly,
    x0: f64,
    x1: f64,
    y0: f64,
    dy: f64,
) -> [f64; 9] {
    const G: [(f64, f64); 3] = [
        (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
    ];
    let (rx, ry) = (1.0 / (x1 - x0), 1.0 / dy);
    let mut m = [0.0; 9];
    // A polygon that reaches into the column by rounding only (a vertex a few ulps left of the
    // right side, as clipping makes when an edge lies on that line) has nothing in it; the
    // chord rule below would count the polygon's whole height there.
    let slack = 8.0 * f64::EPSILON * x1.abs().max(1.0);
    if poly.vertices().iter().all(|v| v[0] >= x1 - slack) {
        return m;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut p = poly.p[poly.n - 1];
    for &q in poly.vertices() {
        let p = std::mem::replace(&mut p, q);
        let (umin, umax) = (p[0].min(q[0]), p[0].max(q[0]));
        // The chord at the right side, from every edge that reaches it.
        if umin <= x1 && x1 <= umax {
            let v = if p[0] == q[0] {
                lo = lo.min(p[1].min(q[1]));
                hi = hi.max(p[1].max(q[1]));
                continue; // a vertical edge on the right side is the chord itself
            } else {
                p[1] + (x1 - p[0]) / (q[0] - p[0]) * (q[1] - p[1])
            };
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if umax <= x0 || umin >= x1 || p[1] == q[1] {
            continue; // outside the column, or horizontal (adds nothing)
        }
        // The part of the edge inside the column, in local coordinates.
        let (a, b) = if p[0] == q[0] {
            (
                [(p[0] - x0) * rx, (p[1] - y0) * ry],
                [(q[0] - x0) * rx, (q[1] - y0) * ry],
            )
        } else {
            let clip = |x: f64, s: f64| {
                let t = (x - p[0]) / (q[0] - p[0]);
                [s, (p[1] + t * (q[1] - p[1]) - y0) * ry]
            };
            let end = |v: [f64; 2]| {
                if v[0] < x0 {
                    clip(x0, 0.0)
                } else if v[0] > x1 {
                    clip(x1, 1.0)
                } else {
                    [(v[0] - x0) * rx, (v[1] - y0) * ry]
                }
            };
            (end(p), end(q))
        };
        let dt = b[1] - a[1];
        if dt == 0.0 {
            continue;
        }
        if !ALL {
            // Area only: the integrand s dt is linear along the edge.
            m[0] += 0.5 * (a[0] + b[0]) * dt;
            continue;
        }
        for (tau, w) in G {
            let s = a[0] + tau * (b[0] - a[0]);
            let t = a[1] + tau * dt;
            let wt = w * dt;
            let (s2, t2) = (s * s, t * t);
            let sp = [s, s2 / 2.0, s2 * s / 3.0];
            let tp = [1.0, t, t2];
            for i in 0..3 {
                for j in 0..3 {
                    m[3 * i + j] += wt * sp[i] * tp[j];
                }
            }
        }
    }
    if lo < hi && !ALL {
        m[0] += (hi - lo) * ry;
    } else if lo < hi {
        let (tl, th) = ((lo - y0) * ry, (hi - y0) * ry);
        let tb = [
            th - tl,
            (th * th - tl * tl) / 2.0,
            (th * th * th - tl * tl * tl) / 3.0,
        ];
        for i in 0..3 {
            for j in 0..3 {
                m[3 * i + j] += tb[j] / (i + 1) as f64;
            }
        }
    }
    m
}

#[cfg(test)]
mod column_tests {
    use super::*;

    /// A strip whose left side lies on the column's right line, with a clipped vertex one ulp
    /// left of it (fuzz finding `area-mismatch`): nothing is in the column.
    #[test]
    fn a_strip_right_of_the_column_adds_nothing() {
        let third = 1.0 / 3.0;
        let t = Poly::triangle([1.625, 1.625], [third, 0.75], [third, third]);
        let strip = t.clip(1, 0.5, 0.75);
        assert!(
            strip.vertices().iter().any(|v| v[0] < third),
            "the sliver vertex"
        );
        assert_eq!(
            column_moments::<false>(&strip, 0.0, third, 0.5, 0.25),
            [0.0; 9]
        );
        assert_eq!(
            column_moments::<true>(&strip, 0.0, third, 0.5, 0.25),
            [0.0; 9]
        );
        // And the column to its right gets the whole strip.
        let right = column_moments::<false>(&strip, third, 2.0 * third, 0.5, 0.25)[0];
        let inside = strip.clip(0, third, 2.0 * third);
        let want = local_moments(&inside, third, 0.5, third, 0.25)[0];
        assert!((right - want).abs() < 1e-12, "{right} {want}");
    }

    #[test]
    fn column_moments_equal_clipped_polygon_moments() {
        let mut r = crate::test_util::Lcg(12345);
        let mut rnd = || r.next();
        for _ in 0..2000 {
            let mut v = [[0.0; 2]; 3];
            for p in v.iter_mut() {
                *p = [rnd() * 3.0 - 1.0, rnd() * 3.0 - 1.0];
            }
            let area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1])
                - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
            if area.abs() < 1e-6 {
                continue;
            }
            if area < 0.0 {
                v.swap(1, 2);
            }
            let (y0, dy) = (rnd() * 0.5, 0.3 + rnd());
            let strip = Poly::triangle(v[0], v[1], v[2]).clip(1, y0, y0 + dy);
            if strip.n == 0 {
                continue;
            }
            let x0 = rnd() * 1.5 - 0.5;
            let x1 = x0 + 0.1 + rnd();
            let want = {
                let c = strip.clip(0, x0, x1);
                if c.n == 0 {
                    [0.0; 9]
                } else {
                    local_moments(&c, x0, y0, x1 - x0, dy)
                }
            };
            let got = column_moments::<true>(&strip, x0, x1, y0, dy);
            for k in 0..9 {
                assert!((want[k] - got[k]).abs() < 1e-12, "{k}: {want:?} {got:?}");
            }
            let area = column_moments::<false>(&strip, x0, x1, y0, dy)[0];
            assert!((want[0] - area).abs() < 1e-12);
        }
    }
}
