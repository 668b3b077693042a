//! The triangle rasterizer: depth buffer, perspective-correct texture coordinates and the exact
//! per-pixel UV Jacobian.
//!
//! Each triangle's texture coordinates are a projective function of the pixel position: on the
//! triangle's plane `n . P = k` (camera space) the ray through pixel `(x, y)` has direction
//! `d(x, y) = ((x - cx) / f, -(y - cy) / f, -1)`, affine in `(x, y)`, and meets the plane at
//! `P = (k / n.d) d`. A UV coordinate is affine on the plane, `u(P) = g . P + h`, so
//! `u = a(x, y) / q(x, y)` with `a = (g + h n / k) . d` and `q = n . d / k` both affine: [`UvMap`]
//! stores the three affine forms, and `q` is also the inverse view depth (`1 / -z`), the depth
//! buffer's key. The derivative of `u` is `du/dx = (a_x - u q_x) / q`: exact, no finite
//! differences.
//!
//! Coverage: triangles are clipped against the near plane in camera space, projected, and each
//! sample position is tested against the edge functions with a top-left-style tie rule (a
//! sample on an edge shared by two triangles belongs to exactly one). No back-face culling.
//! Triangles are binned by the pixel rows their bounding box touches; rows are rasterized in
//! parallel.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::camera::Camera;
use super::sample::Jacobian;
use crate::mesh::Mesh;

/// "No triangle" in a triangle-id buffer.
pub const NONE: u32 = u32::MAX;

/// The projective map from pixel coordinates to a triangle's texture coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UvMap {
    /// Affine forms `[c_x, c_y, c_1]` in pixel coordinates: `u = a / q`, `v = b / q`.
    pub a: [f64; 3],
    pub b: [f64; 3],
    /// Inverse view depth `1 / -z_camera` at the pixel position.
    pub q: [f64; 3],
}

#[inline]
fn aff(c: &[f64; 3], x: f64, y: f64) -> f64 {
    c[0] * x + c[1] * y + c[2]
}

impl UvMap {
    /// Inverse depth at pixel position `(x, y)`.
    #[inline]
    pub fn inv_depth(&self, x: f64, y: f64) -> f64 {
        aff(&self.q, x, y)
    }

    /// Texture coordinates at pixel position `(x, y)`.
    #[inline]
    pub fn uv(&self, x: f64, y: f64) -> DVec2 {
        let q = aff(&self.q, x, y);
        DVec2::new(aff(&self.a, x, y) / q, aff(&self.b, x, y) / q)
    }

    /// Texture coordinates and their exact screen derivatives at `(x, y)`.
    #[inline]
    pub fn uv_jacobian(&self, x: f64, y: f64) -> (DVec2, Jacobian) {
        let q = aff(&self.q, x, y);
        let t = DVec2::new(aff(&self.a, x, y) / q, aff(&self.b, x, y) / q);
        let dx = DVec2::new(
            (self.a[0] - t.x * self.q[0]) / q,
            (self.b[0] - t.y * self.q[0]) / q,
        );
        let dy = DVec2::new(
            (self.a[1] - t.x * self.q[1]) / q,
            (self.b[1] - t.y * self.q[1]) / q,
        );
        (t, Jacobian { dx, dy })
    }

    /// The map of a camera-space triangle `p` with texture coordinates `t`; `None` when the
    /// triangle has no area or its plane passes through the eye (seen edge-on).
    pub fn new(p: [DVec3; 3], t: [DVec2; 3], focal: f64, centre: (f64, f64)) -> Option<UvMap> {
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let n = e1.cross(e2);
        let nn = n.length_squared();
        if nn.is_nan() || nn <= 0.0 || !nn.is_finite() {
            return None;
        }
        let k = n.dot(p[0]);
        if k.abs() <= 1e-12 * nn.sqrt() * p[0].length().max(1e-300) {
            return None;
        }
        // Gradients on the plane: g . e1 = du1, g . e2 = du2, g . n = 0.
        let (a1, a2) = (e2.cross(n) / nn, n.cross(e1) / nn);
        let gu = (t[1].x - t[0].x) * a1 + (t[2].x - t[0].x) * a2;
        let gv = (t[1].y - t[0].y) * a1 + (t[2].y - t[0].y) * a2;
        let hu = t[0].x - gu.dot(p[0]);
        let hv = t[0].y - gv.dot(p[0]);
        let (cx, cy) = centre;
        // d(x, y) = x ex + y ey + e0.
        let ex = DVec3::new(1.0 / focal, 0.0, 0.0);
        let ey = DVec3::new(0.0, -1.0 / focal, 0.0);
        let e0 = DVec3::new(-cx / focal, cy / focal, -1.0);
        let form = |g: DVec3| [g.dot(ex), g.dot(ey), g.dot(e0)];
        Some(UvMap {
            a: form(gu + hu / k * n),
            b: form(gv + hv / k * n),
            q: form(n / k),
        })
    }
}

/// A projected (clipped) triangle, in pixel coordinates, positively oriented.
#[derive(Clone, Copy, Debug)]
struct ScreenTri {
    p: [DVec2; 3],
    /// Index of the mesh triangle (its [`UvMap`]).
    id: u32,
    xmin: f64,
    xmax: f64,
}

impl ScreenTri {
    #[inline]
    fn inside(&self, x: f64, y: f64) -> bool {
        for i in 0..3 {
            let a = self.p[i];
            let b = self.p[(i + 1) % 3];
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let e = dx * (y - a.y) - dy * (x - a.x);
            if e < 0.0 || (e == 0.0 && !(dy > 0.0 || (dy == 0.0 && dx < 0.0))) {
                return false;
            }
        }
        true
    }
}

/// Where the samples of a pixel lie: its centre, or `S x S` stratified positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Samples {
    /// One sample at the pixel centre (the GPU's, and the test render's).
    Centre,
    /// `S x S` strata, one sample each at a deterministic pseudo-random position inside its
    /// stratum (jittered stratified sampling).
    Stratified(usize),
}

impl Samples {
    fn per_axis(self) -> usize {
        match self {
            Samples::Centre => 1,
            Samples::Stratified(s) => s.max(1),
        }
    }
}

/// A fixed integer hash to `[0, 1)`.
#[inline]
fn hash01(a: u64) -> f64 {
    let mut z = a.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// What the centre of one covered pixel sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// Pixel index `y * width + x`.
    pub pixel: u32,
    /// The mesh triangle.
    pub triangle: u32,
    pub uv: DVec2,
    pub jacobian: Jacobian,
}

/// A mesh seen by a camera: projected triangles binned by row, their UV maps, and the pixels
/// whose centre the mesh covers.
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub camera: Camera,
    /// One per mesh triangle (`None`: never drawn).
    maps: Vec<Option<UvMap>>,
    screen: Vec<ScreenTri>,
    /// For each pixel row, the screen triangles whose bounding box touches it.
    bins: Vec<Vec<u32>>,
    /// Covered pixels in row-major order.
    pub hits: Vec<PixelHit>,
}

impl Frame {
    /// Projects, clips and bins `mesh`, and rasterizes the pixel centres.
    pub fn new(mesh: &Mesh, camera: &Camera) -> Frame {
        let (w, h) = (camera.width, camera.height);
        let to_cam = camera.transform();
        let f = camera.focal();
        let centre = camera.centre();
        let near = 1e-4 * camera.distance().max(1e-12);
        let mut maps = Vec::with_capacity(mesh.triangles.len());
        let mut screen = Vec::new();
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); h];
        for (id, tri) in mesh.triangles.iter().enumerate() {
            let pc = tri.pos.map(&to_cam);
            let map = UvMap::new(pc, tri.uv, f, centre);
            maps.push(map);
            if map.is_none() {
                continue;
            }
            let poly = clip_near(&pc, near);
            if poly.len() < 3 {
                continue;
            }
            let proj: Vec<DVec2> = poly
                .iter()
                .map(|&c| {
                    let (x, y) = camera.project(c);
                    DVec2::new(x, y)
                })
                .collect();
            for k in 1..proj.len() - 1 {
                let mut p = [proj[0], proj[k], proj[k + 1]];
                let area2 = (p[1] - p[0]).perp_dot(p[2] - p[0]);
                if area2.is_nan() || area2 == 0.0 {
                    continue;
                }
                if area2 < 0.0 {
                    p.swap(1, 2);
                }
                let xmin = p[0].x.min(p[1].x).min(p[2].x);
                let xmax = p[0].x.max(p[1].x).max(p[2].x);
                let ymin = p[0].y.min(p[1].y).min(p[2].y);
                let ymax = p[0].y.max(p[1].y).max(p[2].y);
                if xmax < 0.0 || ymax < 0.0 || xmin > w as f64 || ymin > h as f64 {
                    continue;
                }
                let r0 = ymin.floor().max(0.0) as usize;
                let r1 = (ymax.floor().max(0.0) as usize).min(h - 1);
                let si = screen.len() as u32;
                screen.push(ScreenTri {
                    p,
                    id: id as u32,
                    xmin,
                    xmax,
                });
                for bin in &mut bins[r0..=r1] {
                    bin.push(si);
                }
            }
        }
        let mut frame = Frame {
            width: w,
            height: h,
            camera: *camera,
            maps,
            screen,
            bins,
            hits: Vec::new(),
        };
        let rows: Vec<Vec<PixelHit>> = (0..h)
            .into_par_iter()
            .map(|row| {
                let mut ids = Vec::new();
                let mut depth = Vec::new();
                frame.raster_row(row, Samples::Centre, &mut ids, &mut depth);
                let yc = row as f64 + 0.5;
                ids.iter()
                    .enumerate()
                    .filter(|(_, &id)| id != NONE)
                    .map(|(x, &id)| {
                        let m = frame.maps[id as usize].as_ref().unwrap();
                        let (uv, jacobian) = m.uv_jacobian(x as f64 + 0.5, yc);
                        PixelHit {
                            pixel: (row * w + x) as u32,
                            triangle: id,
                            uv,
                            jacobian,
                        }
                    })
                    .collect()
            })
            .collect();
        frame.hits = rows.into_iter().flatten().collect();
        frame
    }

    /// The UV map of mesh triangle `id`.
    pub fn map(&self, id: u32) -> Option<&UvMap> {
        self.maps.get(id as usize).and_then(|m| m.as_ref())
    }

    /// Position of sample `(a, b)` (column, row within the pixel) of pixel `(x, y)`.
    #[inline]
    pub fn sample_position(samples: Samples, x: usize, y: usize, a: usize, b: usize) -> DVec2 {
        match samples {
            Samples::Centre => DVec2::new(x as f64 + 0.5, y as f64 + 0.5),
            Samples::Stratified(s) => {
                let s = s.max(1);
                let key = ((((y as u64) << 20 | x as u64) << 10 | b as u64) << 10) | a as u64;
                let jx = hash01(key.wrapping_mul(2));
                let jy = hash01(key.wrapping_mul(2) | 1);
                DVec2::new(
                    x as f64 + (a as f64 + jx) / s as f64,
                    y as f64 + (b as f64 + jy) / s as f64,
                )
            }
        }
    }

    /// Rasterizes pixel row `row` at the given samples: `ids[(x * S + b) * S + a]` is the
    /// visible triangle at sample `(a, b)` of pixel `x` (or [`NONE`]); `inv_depth` is scratch.
    pub fn raster_row(
        &self,
        row: usize,
        samples: Samples,
        ids: &mut Vec<u32>,
        inv_depth: &mut Vec<f64>,
    ) {
        let s = samples.per_axis();
        let n = s * s;
        let w = self.width;
        ids.clear();
        ids.resize(w * n, NONE);
        inv_depth.clear();
        inv_depth.resize(w * n, f64::NEG_INFINITY);
        let mut pos = vec![DVec2::ZERO; n];
        for &si in &self.bins[row] {
            let t = &self.screen[si as usize];
            let map = self.maps[t.id as usize].as_ref().unwrap();
            let x0 = t.xmin.floor().max(0.0) as usize;
            let x1 = ((t.xmax.floor() + 1.0).max(0.0) as usize).min(w);
            for x in x0..x1 {
                for b in 0..s {
                    for a in 0..s {
                        pos[b * s + a] = Self::sample_position(samples, x, row, a, b);
                    }
                }
                for (k, p) in pos.iter().enumerate() {
                    if t.inside(p.x, p.y) {
                        let q = map.inv_depth(p.x, p.y);
                        let i = x * n + k;
                        if q > inv_depth[i] {
                            inv_depth[i] = q;
                            ids[i] = t.id;
                        }
                    }
                }
            }
        }
    }

    /// Whether the centre of pixel `(x, y)` is covered.
    pub fn mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.width * self.height];
        for h in &self.hits {
            m[h.pixel as usize] = true;
        }
        m
    }
}

/// Clips a camera-space triangle against the near plane `z <= -near`.
fn clip_near(p: &[DVec3; 3], near: f64) -> Vec<DVec3> {
    let inside = |v: &DVec3| v.z <= -near;
    if p.iter().all(inside) {
        return p.to_vec();
    }
    let mut out = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        let (ia, ib) = (inside(&a), inside(&b));
        if ia {
            out.push(a);
        }
        if ia != ib {
            let s = (-near - a.z) / (b.z - a.z);
            out.push(a + (b - a) * s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Triangle;

    fn quad(z: f64, half: f64) -> Mesh {
        let v = |x: f64, y: f64| DVec3::new(x, y, z);
        let t = DVec2::new;
        let (a, b, c, d) = (
            v(-half, half),
            v(half, half),
            v(half, -half),
            v(-half, -half),
        );
        Mesh {
            triangles: vec![
                Triangle {
                    pos: [a, b, c],
                    uv: [t(0.0, 0.0), t(1.0, 0.0), t(1.0, 1.0)],
                },
                Triangle {
                    pos: [a, c, d],
                    uv: [t(0.0, 0.0), t(1.0, 1.0), t(0.0, 1.0)],
                },
            ],
        }
    }

    #[test]
    fn shared_edges_cover_each_sample_once_and_uv_is_affine_frontally() {
        let cam = Camera::on_z_axis(4.0, 50.0, 33, 33);
        let frame = Frame::new(&quad(0.0, 1.0), &cam);
        let f = cam.focal();
        // The quad spans 2 f / 4 pixels; every covered pixel belongs to one triangle.
        let n = frame.hits.len();
        let side = 2.0 * f / 4.0;
        assert!(
            (n as f64 - side * side).abs() < 4.0 * side,
            "{n} vs {side}^2"
        );
        for h in &frame.hits {
            let (x, y) = ((h.pixel % 33) as f64 + 0.5, (h.pixel / 33) as f64 + 0.5);
            let want = DVec2::new((x - 16.5) / side + 0.5, (y - 16.5) / side + 0.5);
            assert!((h.uv - want).length() < 1e-12);
            assert!((h.jacobian.dx - DVec2::new(1.0 / side, 0.0)).length() < 1e-12);
            assert!((h.jacobian.dy - DVec2::new(0.0, 1.0 / side)).length() < 1e-12);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences_in_perspective() {
        let cam = Camera::look_at(
            DVec3::new(0.3, -2.0, 1.5),
            DVec3::new(0.0, 0.2, 0.0),
            DVec3::Z,
            60.0,
            64,
            48,
        );
        let mesh = quad(0.0, 1.0);
        let to_cam = cam.transform();
        for tri in &mesh.triangles {
            let m = UvMap::new(tri.pos.map(&to_cam), tri.uv, cam.focal(), cam.centre()).unwrap();
            let (x, y) = (30.3, 20.7);
            let (_, j) = m.uv_jacobian(x, y);
            let e = 1e-5;
            let fdx = (m.uv(x + e, y) - m.uv(x - e, y)) / (2.0 * e);
            let fdy = (m.uv(x, y + e) - m.uv(x, y - e)) / (2.0 * e);
            assert!((fdx - j.dx).length() < 1e-7 * j.dx.length().max(1e-3));
            assert!((fdy - j.dy).length() < 1e-7 * j.dy.length().max(1e-3));
            // The map inverts the projection of the 3-D points: vertex UVs come back.
            for k in 0..3 {
                let (px, py) = cam.project(to_cam(tri.pos[k]));
                assert!((m.uv(px, py) - tri.uv[k]).length() < 1e-9);
                assert!((m.inv_depth(px, py) - 1.0 / -to_cam(tri.pos[k]).z).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn depth_buffer_keeps_the_nearest_and_near_plane_clips() {
        let mut mesh = quad(0.0, 1.0);
        // A second, smaller quad in front, with other UVs.
        let mut front = quad(1.0, 0.25);
        for t in &mut front.triangles {
            t.uv = t.uv.map(|u| u * 0.0 + DVec2::splat(0.75));
        }
        mesh.triangles.extend(front.triangles.clone());
        let cam = Camera::on_z_axis(4.0, 50.0, 32, 32);
        let frame = Frame::new(&mesh, &cam);
        let centre = frame.hits.iter().find(|h| h.pixel == 16 * 32 + 16).unwrap();
        assert!(centre.triangle >= 2);
        assert!((centre.uv - DVec2::splat(0.75)).length() < 1e-12);
        // A camera between the quads: the front quad is behind it (clipped away entirely).
        let cam = Camera::on_z_axis(0.5, 120.0, 32, 32);
        let frame = Frame::new(&mesh, &cam);
        assert!(frame.hits.iter().all(|h| h.triangle < 2));
        // A triangle straddling the near plane is clipped, not dropped.
        let big = Mesh {
            triangles: vec![Triangle {
                pos: [
                    DVec3::new(-5.0, -1.0, -3.0),
                    DVec3::new(5.0, -1.0, -3.0),
                    DVec3::new(0.0, -1.0, 10.0),
                ],
                uv: [DVec2::ZERO, DVec2::X, DVec2::Y],
            }],
        };
        let cam = Camera::look_at(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::Y,
            90.0,
            16,
            16,
        );
        let frame = Frame::new(&big, &cam);
        assert!(!frame.hits.is_empty());
        assert!(frame.hits.iter().all(|h| h.pixel >= 8 * 16));
    }
}
