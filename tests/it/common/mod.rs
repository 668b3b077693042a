//! Meshes and textures the tests make themselves.
#![allow(dead_code)]

pub mod gltf;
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

/// Whether some texel within `r` texels (per axis, through the edge modes) of `(x, y)` is
/// touched (`areas > 0`).
pub fn near_surface(
    areas: &[f64],
    w: usize,
    h: usize,
    edges: pamip::Edges,
    x: usize,
    y: usize,
    r: i64,
) -> bool {
    (-r..=r).any(|dy| {
        (-r..=r).any(|dx| {
            let (xx, yy) = (
                edges.u.index(x as i64 + dx, w),
                edges.v.index(y as i64 + dy, h),
            );
            areas[yy * w + xx] > 0.0
        })
    })
}

/// `chart` on the texels within one texel of the surface, `far` elsewhere: a background that
/// the charts' seams do not show (magenta; or a colour a few steps off theirs).
pub fn ringed_atlas(
    mesh: &Mesh,
    w: usize,
    h: usize,
    edges: pamip::Edges,
    chart: &[f32],
    far: &[f32],
) -> pamip::Image {
    let areas = pamip::SurfaceMeasure::measure(mesh, w, h, edges, pamip::measure::Needs::AREAS)
        .unwrap()
        .texel_areas();
    let mut img = pamip::Image::filled(w, h, far);
    for y in 0..h {
        for x in 0..w {
            if near_surface(&areas, w, h, edges, x, y, 1) {
                img.texel_mut(x, y).copy_from_slice(chart);
            }
        }
    }
    img
}

/// An atlas like Spot's: noise inside the charts, `background` on the empty space and on the
/// chart texels within 3 texels of it (the charts painted into a flat background of their own
/// colour).
pub fn painted_atlas(
    mesh: &Mesh,
    w: usize,
    h: usize,
    edges: pamip::Edges,
    background: &[f32],
    seed: u64,
) -> pamip::Image {
    let areas = pamip::SurfaceMeasure::measure(mesh, w, h, edges, pamip::measure::Needs::AREAS)
        .unwrap()
        .texel_areas();
    let empty: Vec<f64> = areas
        .iter()
        .map(|&a| if a > 0.0 { 0.0 } else { 1.0 })
        .collect();
    let noise = noise(w, h, background.len(), seed);
    let mut img = pamip::Image::filled(w, h, background);
    for y in 0..h {
        for x in 0..w {
            if areas[y * w + x] > 0.0 && !near_surface(&empty, w, h, edges, x, y, 3) {
                img.texel_mut(x, y).copy_from_slice(noise.texel(x, y));
            }
        }
    }
    img
}

/// Every method's stored levels from the chain stage, in `Method::ALL`'s order, and what the
/// continuation test decided.
pub fn stage(
    mesh: &Mesh,
    img: &pamip::Image,
    edges: pamip::Edges,
    gutter: pamip::gutter::Gutter,
    fill: pamip::gutter::GutterFill,
) -> (Vec<Vec<pamip::Image>>, Option<pamip::gutter::OwnReport>) {
    use pamip::pipeline::{make_chains, ChainRequest, ProcessOptions};
    use pamip::texture::{BitDepth, StoredFormat};
    use pamip::{ColorSpace, Method, Texture};
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels: img.channels,
    };
    let mut tex = Texture::from_stored(img.clone(), format, ColorSpace::Linear);
    let req = ChainRequest {
        process: ProcessOptions {
            gutter,
            gutter_fill: fill,
            ..ProcessOptions::default()
        },
        ..ChainRequest::new(std::path::Path::new("atlas"), mesh, edges, &Method::ALL)
    };
    let made = make_chains(&req, &mut tex, &mut |_| {}).unwrap();
    let report = made.own_gutter.map(|(r, _)| r);
    let chains = made.all_or_error().unwrap();
    assert_eq!(chains.len(), Method::ALL.len());
    (chains.into_iter().map(|c| c.levels).collect(), report)
}
