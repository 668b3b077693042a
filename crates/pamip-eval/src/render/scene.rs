//! The views of docs/design.md section 7: an orbit around the asset's bounding sphere (directions on a
//! Fibonacci sphere, distances doubling so the screen size halves) and the built-in
//! *nonuniform plane* of the slides.

use glam::{DVec2, DVec3};

use super::camera::Camera;
use crate::image::Image;
use crate::mesh::{Mesh, Triangle};

/// One view direction of a scene, with the anisotropy its renders use.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub name: String,
    /// From the scene's centre towards the eye (unit length).
    pub direction: DVec3,
    /// Approximate up direction of the camera.
    pub up: DVec3,
    /// Maximum anisotropy of the test renders (1: trilinear only).
    pub aniso: u32,
}

/// The scene's bounding sphere and the field of view: where the cameras go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub centre: DVec3,
    pub radius: f64,
    pub fov_y_deg: f64,
}

impl Orbit {
    /// The sphere around the centre of the mesh's bounding box that holds every vertex.
    pub fn of(mesh: &Mesh, fov_y_deg: f64) -> Orbit {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for t in &mesh.triangles {
            for p in t.pos {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let centre = if lo.x.is_finite() {
            0.5 * (lo + hi)
        } else {
            DVec3::ZERO
        };
        let radius = mesh
            .triangles
            .iter()
            .flat_map(|t| t.pos)
            .map(|p| (p - centre).length())
            .fold(0.0, f64::max)
            .max(1e-9);
        Orbit {
            centre,
            radius,
            fov_y_deg,
        }
    }

    /// The distance at which the bounding sphere just fills the image height (distance 1).
    pub fn fit_distance(&self) -> f64 {
        self.radius / (0.5 * self.fov_y_deg.to_radians()).sin()
    }

    /// The camera of `view` at `factor` times the fit distance, `size x size` pixels.
    pub fn camera(&self, view: &View, factor: f64, size: usize) -> Camera {
        let eye = self.centre + view.direction * (self.fit_distance() * factor);
        Camera::look_at(eye, self.centre, view.up, self.fov_y_deg, size, size)
    }
}

/// `n` directions spread evenly over the sphere (the Fibonacci lattice), named `v0`, `v1`, ...
pub fn fibonacci_views(n: usize, aniso: u32) -> Vec<View> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let phi = golden * i as f64;
            View {
                name: format!("v{i}"),
                direction: DVec3::new(r * phi.cos(), y, r * phi.sin()),
                up: DVec3::Y,
                aniso,
            }
        })
        .collect()
}

/// Distance factors `1, 2, 4, ...`: each step halves the object's size on screen.
pub fn distance_factors(n: usize) -> Vec<f64> {
    (0..n).map(|k| (1u64 << k.min(62)) as f64).collect()
}

/// Tilt of the plane's grazing views from its normal, degrees.
pub const GRAZING_DEG: f64 = 75.0;

/// Quads per side of the nonuniform plane.
pub const PLANE_QUADS: usize = 32;

/// The UV warp of the nonuniform plane, `g(s) = (s + 3 s^2) / 4`: `g' in [1/4, 7/4]`, so the
/// surface density `rho = 1 / (g'(s) g'(t))` varies 49x across the square.
pub fn plane_warp(s: f64) -> f64 {
    (s + 3.0 * s * s) / 4.0
}

/// The nonuniform plane: the square `[-1, 1]^2` in `z = 0` (normal `+z`), `32 x 32` quads whose
/// texture coordinates `(g(s), g(t))` cover the whole texture with strongly varying density
/// (`s` along `+x`, `t` along `-y`, so the texture reads upright from the front).
pub fn nonuniform_plane() -> Mesh {
    let n = PLANE_QUADS;
    let p = |i: usize, j: usize| {
        let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
        (
            DVec3::new(-1.0 + 2.0 * s, 1.0 - 2.0 * t, 0.0),
            DVec2::new(plane_warp(s), plane_warp(t)),
        )
    };
    let mut triangles = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            for [x, y, z] in [[a, d, c], [a, c, b]] {
                triangles.push(Triangle {
                    pos: [x.0, y.0, z.0],
                    uv: [x.1, y.1, z.1],
                });
            }
        }
    }
    Mesh { triangles }
}

/// The plane's views: frontal and grazing ([`GRAZING_DEG`]), each with trilinear filtering and
/// with `aniso`-x anisotropic filtering.
pub fn plane_views(aniso: u32) -> Vec<View> {
    let g = GRAZING_DEG.to_radians();
    let grazing = DVec3::new(0.0, -g.sin(), g.cos());
    let mut v = vec![
        View {
            name: "frontal".into(),
            direction: DVec3::Z,
            up: DVec3::Y,
            aniso: 1,
        },
        View {
            name: "grazing".into(),
            direction: grazing,
            up: DVec3::Z,
            aniso: 1,
        },
    ];
    let a = aniso.max(2);
    v.push(View {
        name: format!("frontal-aniso{a}"),
        aniso: a,
        ..v[0].clone()
    });
    v.push(View {
        name: format!("grazing-aniso{a}"),
        aniso: a,
        ..v[1].clone()
    });
    v
}

/// The plane's texture, `size x size` RGB stored (sRGB-encoded) values: a hue gradient under an
/// 8-texel checker and 1-texel grid lines every 32 texels, detail that every level of a chain
/// must filter.
pub fn plane_texture(size: usize) -> Image {
    let mut img = Image::new(size, size, 3);
    let tau = std::f64::consts::TAU;
    for y in 0..size {
        for x in 0..size {
            let (u, v) = crate::image::texel_centre(x, y, size, size);
            let base = [
                0.55 + 0.4 * (tau * u).cos(),
                0.55 + 0.4 * (tau * (v + 1.0 / 3.0)).cos(),
                0.55 + 0.4 * (tau * (u + v + 2.0 / 3.0)).cos(),
            ];
            let checker = if ((x / 8) + (y / 8)) % 2 == 0 {
                1.0
            } else {
                0.35
            };
            let line = x % 32 == 0 || y % 32 == 0;
            let t = img.texel_mut(x, y);
            for k in 0..3 {
                let c = if line { 0.04 } else { base[k] * checker };
                t[k] = c.clamp(0.0, 1.0) as f32;
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fibonacci_directions_are_unit_and_spread() {
        let v = fibonacci_views(8, 1);
        assert_eq!(v.len(), 8);
        let mean: DVec3 = v.iter().map(|v| v.direction).sum::<DVec3>() / 8.0;
        assert!(mean.length() < 0.15);
        for a in &v {
            assert!((a.direction.length() - 1.0).abs() < 1e-12);
        }
        assert_eq!(distance_factors(4), [1.0, 2.0, 4.0, 8.0]);
    }

    #[test]
    fn plane_density_varies_49x_and_covers_the_texture() {
        let m = nonuniform_plane();
        let uv_area: f64 = m.triangles.iter().map(|t| t.uv_signed_area().abs()).sum();
        assert!((uv_area - 1.0).abs() < 1e-12);
        assert!((m.surface_area() - 4.0).abs() < 1e-12);
        let rho: Vec<f64> = m
            .triangles
            .iter()
            .map(|t| t.area() / t.uv_signed_area().abs())
            .collect();
        let (lo, hi) = rho
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
        assert!(hi / lo > 30.0, "{lo} {hi}");
    }
}
