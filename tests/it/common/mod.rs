//! Meshes and textures the tests make themselves.
#![allow(dead_code)]

pub mod inputs;

use glam::{DVec2, DVec3};
use pamip::{Mesh, Triangle};

/// A quad chart: UV rectangle `uv0..uv1` mapped onto a 3-D rectangle `sx x sy`, split into
/// `n x n` cells of two triangles; `warp` bends the UVs (0 = affine).
pub fn chart(
    uv0: DVec2,
    uv1: DVec2,
    sx: f64,
    sy: f64,
    n: usize,
    warp: f64,
    z: f64,
) -> Vec<Triangle> {
    let uv = |i: usize, j: usize| {
        let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
        let a2 = a + warp * a * (1.0 - a);
        uv0 + (uv1 - uv0) * DVec2::new(a2, b)
    };
    let pos =
        |i: usize, j: usize| DVec3::new(sx * i as f64 / n as f64, sy * j as f64 / n as f64, z);
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..n {
            t.push(Triangle {
                pos: [pos(i, j), pos(i + 1, j), pos(i + 1, j + 1)],
                uv: [uv(i, j), uv(i + 1, j), uv(i + 1, j + 1)],
            });
            t.push(Triangle {
                pos: [pos(i, j), pos(i + 1, j + 1), pos(i, j + 1)],
                uv: [uv(i, j), uv(i + 1, j + 1), uv(i, j + 1)],
            });
        }
    }
    t
}

/// Three charts at very different texel densities, with empty space between them.
pub fn atlas() -> Mesh {
    let v = DVec2::new;
    let mut triangles = chart(v(0.05, 0.07), v(0.45, 0.52), 4.0, 4.0, 6, 0.6, 0.0);
    triangles.extend(chart(v(0.58, 0.1), v(0.93, 0.33), 0.3, 0.2, 3, 0.0, 1.0));
    triangles.extend(chart(v(0.55, 0.6), v(0.9, 0.95), 1.0, 8.0, 5, -0.5, 2.0));
    Mesh { triangles }
}

/// One small chart in a corner: most of the texture is empty.
pub fn sparse() -> Mesh {
    let v = DVec2::new;
    Mesh {
        triangles: chart(v(0.71, 0.66), v(0.83, 0.8), 1.0, 1.0, 2, 0.3, 0.0),
    }
}

/// A flat square mapped onto the whole texture; `stretch` > 1 squeezes the left half of the
/// surface into less texture (non-uniform density).
pub fn square(stretch: f64) -> Mesh {
    let v = DVec2::new;
    // Fine enough that the piecewise-constant density differs between neighbouring texels.
    let n = if stretch == 1.0 { 4 } else { 32 };
    let mut t = chart(v(0.0, 0.0), v(1.0, 1.0), 1.0, 1.0, n, 0.0, 0.0);
    if stretch != 1.0 {
        for tri in &mut t {
            for k in 0..3 {
                // Surface x in [0, 1] -> u = x^stretch: texture near u = 0 carries more surface.
                let x = tri.pos[k].x;
                tri.uv[k].x = x.powf(stretch);
            }
        }
    }
    Mesh { triangles: t }
}

/// Every method's chain of `img` on `mesh` (one measurement shared), in [`Method::ALL`]'s order.
///
/// [`Method::ALL`]: pamip::Method::ALL
pub fn all_chains(
    mesh: &Mesh,
    img: &pamip::Image,
    edges: pamip::Edges,
) -> Vec<(pamip::Method, pamip::MipChain)> {
    let measure = pamip::SurfaceMeasure::new(mesh, img.width, img.height, edges);
    let b = pamip::method::MipBuilder::new(img, edges).with_measure(&measure);
    pamip::Method::ALL
        .iter()
        .map(|&m| (m, b.build(m).unwrap()))
        .collect()
}

/// `f` run on a pool of `threads` threads (results must not depend on how many).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads);
    pool.build().unwrap().install(f)
}

/// A deterministic pseudo-random image with values in [0, 1].
pub fn noise(w: usize, h: usize, ch: usize, seed: u64) -> pamip::Image {
    let mut s = seed;
    let mut img = pamip::Image::new(w, h, ch);
    for x in img.data.iter_mut() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *x = ((s >> 40) as f64 / (1u64 << 24) as f64) as f32;
    }
    img
}
