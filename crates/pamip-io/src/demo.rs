//! The built-in example of `pamip demo`: a procedural scene with a real UV atlas and a procedural
//! texture, fully deterministic.
//!
//! The atlas (internal convention, `v = 0` at the first image row, docs/design.md section 2) holds
//! charts at clearly different texel densities `rho = A_3D / A_uv`:
//!
//! * a finely tessellated open cylinder (radius 1, height 2, 64 x 8 quads) unwrapped to the large
//!   band `u in [0.04, 0.96], v in [0.04, 0.34]` (`rho ~ 45`);
//! * a flat 2 x 2 quad patch (24 x 24 quads) on `u in [0.04, 0.56], v in [0.42, 0.96]` whose UV
//!   grid is warped by `g(s) = (s + 2 s^2) / 3` in both directions, so its per-triangle density
//!   varies about 20x across the chart (`rho` from 5 to 109, 14 overall);
//! * a cube of side 1.6 whose six faces (2 x 2 quads each) are small `0.1 x 0.1` charts in the
//!   lower right (`rho = 256`).
//!
//! Charts are separated by empty space. Every triangle is counter-clockwise seen from outside
//! (outward normals) and no chart is mirrored (with `v` pointing down the image, every UV
//! triangle has negative signed area).
//!
//! The texture holds fine detail that depends on the chart (checkers, stripes and grid lines a
//! few texels wide over colour gradients); texels whose square no triangle overlaps are pure
//! magenta, a colour kept away from every chart colour.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

use glam::{DVec2, DVec3};

use crate::image::Image;
use crate::mesh::{Mesh, Triangle};

/// Default texture size of `pamip demo`.
pub const DEFAULT_SIZE: usize = 512;

/// The colour of the empty space of the demo texture.
pub const EMPTY_COLOR: [f32; 3] = [1.0, 0.0, 1.0];

/// Name of the material the OBJ uses and the MTL defines.
pub const MATERIAL: &str = "pamip_demo";

/// The demo scene: mesh, level-0 texture (working values in `[0, 1]`, RGB) and the colour of its
/// empty space.
#[derive(Clone, Debug)]
pub struct Example {
    pub mesh: Mesh,
    pub texture: Image,
    pub empty_color: [f32; 3],
}

/// Builds the demo scene with a `size x size` texture (`size >= 16`; any size, power of two or
/// not). The mesh does not depend on `size`.
pub fn example(size: usize) -> Example {
    assert!(size >= 16, "demo texture size must be at least 16");
    let (mesh, charts) = build_mesh();
    let labels = rasterize(&mesh, &charts, size, size);
    let texture = paint(&charts, &labels, size, size);
    Example {
        mesh,
        texture,
        empty_color: EMPTY_COLOR,
    }
}

/// The demo scene's mesh alone (it does not depend on the texture size): what a run's limits
/// are checked on before the texture is made.
pub fn mesh() -> Mesh {
    build_mesh().0
}

// ---------------------------------------------------------------------------------------------
// Mesh
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum ChartKind {
    Cylinder,
    Plane,
    CubeFace(usize),
}

#[derive(Clone, Debug)]
struct Chart {
    kind: ChartKind,
    triangles: Range<usize>,
    uv_min: DVec2,
    uv_max: DVec2,
}

const CYL_UV: ([f64; 2], [f64; 2]) = ([0.04, 0.04], [0.96, 0.34]);
const PLANE_UV: ([f64; 2], [f64; 2]) = ([0.04, 0.42], [0.56, 0.96]);
const CUBE_COLS: [f64; 2] = [0.64, 0.82];
const CUBE_ROWS: [f64; 3] = [0.44, 0.62, 0.80];
const CUBE_FACE_UV: f64 = 0.1;

/// The plane's UV warp, monotone on `[0, 1]` with `g' in [1/3, 5/3]`.
fn warp(s: f64) -> f64 {
    (s + 2.0 * s * s) / 3.0
}

/// Inverse of [`warp`] on `[0, 1]`.
fn unwarp(g: f64) -> f64 {
    let g = g.clamp(0.0, 1.0);
    ((1.0 + 24.0 * g).sqrt() - 1.0) / 4.0
}

/// Emits an `ns x nt` grid of quads. `pos(s, t)` must be such that, seen from outside, `s` runs
/// to the right and `t` downwards (as `u` and `v` do in the image); the triangles then have
/// outward normals and un-mirrored UVs.
fn grid(
    tris: &mut Vec<Triangle>,
    ns: usize,
    nt: usize,
    pos: impl Fn(f64, f64) -> DVec3,
    uv: impl Fn(f64, f64) -> DVec2,
) {
    for j in 0..nt {
        for i in 0..ns {
            let (s0, s1) = (i as f64 / ns as f64, (i + 1) as f64 / ns as f64);
            let (t0, t1) = (j as f64 / nt as f64, (j + 1) as f64 / nt as f64);
            let p = |s: f64, t: f64| (pos(s, t), uv(s, t));
            let (a, b, c, d) = (p(s0, t0), p(s1, t0), p(s1, t1), p(s0, t1));
            for [x, y, z] in [[a, d, c], [a, c, b]] {
                tris.push(Triangle {
                    pos: [x.0, y.0, z.0],
                    uv: [x.1, y.1, z.1],
                });
            }
        }
    }
}

fn rect_uv(min: DVec2, max: DVec2) -> impl Fn(f64, f64) -> DVec2 {
    move |s, t| DVec2::new(min.x + s * (max.x - min.x), min.y + t * (max.y - min.y))
}

fn build_mesh() -> (Mesh, Vec<Chart>) {
    let mut tris = Vec::new();
    let mut charts = Vec::new();
    let mut push_chart = |tris: &Vec<Triangle>, start: usize, kind, min: DVec2, max: DVec2| {
        charts.push(Chart {
            kind,
            triangles: start..tris.len(),
            uv_min: min,
            uv_max: max,
        });
    };

    // Cylinder: axis z, radius 1, z in [-1, 1]; s runs with the angle, t down the axis.
    {
        let (min, max) = (DVec2::from(CYL_UV.0), DVec2::from(CYL_UV.1));
        let (ns, nt) = (64usize, 8usize);
        let start = tris.len();
        grid(
            &mut tris,
            ns,
            nt,
            |s, t| {
                // Snap to the segment so the seam's two sides share exact positions.
                let seg = ((s * ns as f64).round() as usize) % ns;
                let a = std::f64::consts::TAU * seg as f64 / ns as f64;
                DVec3::new(a.cos(), a.sin(), 1.0 - 2.0 * t)
            },
            rect_uv(min, max),
        );
        push_chart(&tris, start, ChartKind::Cylinder, min, max);
    }

    // Warped plane: z = 0, x in [-4.5, -2.5], y in [-1, 1], normal +z.
    {
        let (min, max) = (DVec2::from(PLANE_UV.0), DVec2::from(PLANE_UV.1));
        let start = tris.len();
        grid(
            &mut tris,
            24,
            24,
            |s, t| DVec3::new(-4.5 + 2.0 * s, 1.0 - 2.0 * t, 0.0),
            |s, t| {
                DVec2::new(
                    min.x + warp(s) * (max.x - min.x),
                    min.y + warp(t) * (max.y - min.y),
                )
            },
        );
        push_chart(&tris, start, ChartKind::Plane, min, max);
    }

    // Cube: centre (3.5, 0, 0), half side 0.8; one chart per face.
    {
        let centre = DVec3::new(3.5, 0.0, 0.0);
        let h = 0.8;
        let faces: [(DVec3, DVec3); 6] = [
            (DVec3::X, DVec3::Z),
            (DVec3::NEG_X, DVec3::Z),
            (DVec3::Y, DVec3::Z),
            (DVec3::NEG_Y, DVec3::Z),
            (DVec3::Z, DVec3::Y),
            (DVec3::NEG_Z, DVec3::Y),
        ];
        for (f, &(n, up)) in faces.iter().enumerate() {
            // Seen from outside (looking along -n with `up` up), `right = up x n`.
            let right = up.cross(n);
            let min = DVec2::new(CUBE_COLS[f % 2], CUBE_ROWS[f / 2]);
            let max = min + DVec2::splat(CUBE_FACE_UV);
            let start = tris.len();
            grid(
                &mut tris,
                2,
                2,
                |s, t| centre + h * (n + (2.0 * s - 1.0) * right + (1.0 - 2.0 * t) * up),
                rect_uv(min, max),
            );
            push_chart(&tris, start, ChartKind::CubeFace(f), min, max);
        }
    }

    (Mesh { triangles: tris }, charts)
}

// ---------------------------------------------------------------------------------------------
// Coverage
// ---------------------------------------------------------------------------------------------

/// Slack of the coverage test, in texels: a triangle closer than this to a texel's square counts
/// as touching it.
const COVER_EPS: f64 = 1e-6;

/// Conservative coverage: whether the triangle `p` (texel coordinates) overlaps or touches (to
/// within [`COVER_EPS`]) the square `[x0, x0+1] x [y0, y0+1]` (separating-axis test). Being
/// conservative, every texel that any rule could count as overlapped gets a chart colour, never
/// magenta.
fn overlaps_square(p: &[DVec2; 3], x0: f64, y0: f64) -> bool {
    let eps = COVER_EPS;
    let (x1, y1) = (x0 + 1.0, y0 + 1.0);
    let minx = p[0].x.min(p[1].x).min(p[2].x);
    let maxx = p[0].x.max(p[1].x).max(p[2].x);
    let miny = p[0].y.min(p[1].y).min(p[2].y);
    let maxy = p[0].y.max(p[1].y).max(p[2].y);
    if maxx < x0 - eps || minx > x1 + eps || maxy < y0 - eps || miny > y1 + eps {
        return false;
    }
    let corners = [
        DVec2::new(x0, y0),
        DVec2::new(x1, y0),
        DVec2::new(x1, y1),
        DVec2::new(x0, y1),
    ];
    for i in 0..3 {
        let e = p[(i + 1) % 3] - p[i];
        let n = e.perp();
        let proj = |q: DVec2| n.dot(q);
        let (tmin, tmax) = p
            .iter()
            .map(|&q| proj(q))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let (smin, smax) = corners
            .iter()
            .map(|&q| proj(q))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let slack = eps * n.length();
        if tmax < smin - slack || smax < tmin - slack {
            return false;
        }
    }
    true
}

/// For each texel of a `w x h` image, the index of the first chart with a triangle overlapping
/// its square, if any.
fn rasterize(mesh: &Mesh, charts: &[Chart], w: usize, h: usize) -> Vec<Option<usize>> {
    let mut labels = vec![None; w * h];
    for (ci, chart) in charts.iter().enumerate() {
        for tri in &mesh.triangles[chart.triangles.clone()] {
            let p = tri.uv.map(|t| DVec2::new(t.x * w as f64, t.y * h as f64));
            let minx = p.iter().map(|q| q.x).fold(f64::INFINITY, f64::min);
            let maxx = p.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max);
            let miny = p.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
            let maxy = p.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max);
            let eps = COVER_EPS;
            let xa = ((minx - eps).floor().max(0.0) as usize).min(w);
            let xb = ((maxx + eps).ceil().max(0.0) as usize).min(w);
            let ya = ((miny - eps).floor().max(0.0) as usize).min(h);
            let yb = ((maxy + eps).ceil().max(0.0) as usize).min(h);
            for y in ya..yb {
                for x in xa..xb {
                    let l = &mut labels[y * w + x];
                    if l.is_none() && overlaps_square(&p, x as f64, y as f64) {
                        *l = Some(ci);
                    }
                }
            }
        }
    }
    labels
}

// ---------------------------------------------------------------------------------------------
// Texture
// ---------------------------------------------------------------------------------------------

/// A fixed integer hash to `[0, 1)`.
fn hash01(x: usize, y: usize, z: usize) -> f64 {
    let mut h = (x as u32)
        .wrapping_mul(0x9E37_79B1)
        .wrapping_add((y as u32).wrapping_mul(0x85EB_CA77))
        .wrapping_add((z as u32).wrapping_mul(0xC2B2_AE3D));
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^= h >> 16;
    (h >> 8) as f64 / (1u32 << 24) as f64
}

fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t)
}

fn scale3(a: [f64; 3], s: f64) -> [f64; 3] {
    a.map(|v| v * s)
}

const CUBE_COLORS: [[f64; 3]; 6] = [
    [0.85, 0.12, 0.08], // red
    [0.15, 0.70, 0.20], // green
    [0.12, 0.28, 0.90], // blue
    [0.95, 0.85, 0.15], // yellow
    [0.10, 0.80, 0.85], // cyan
    [0.90, 0.90, 0.85], // off-white
];

/// Colour of texel `(x, y)` of a `w x h` texture inside `chart`.
fn chart_color(chart: &Chart, x: usize, y: usize, w: usize, h: usize) -> [f64; 3] {
    let (u, v) = crate::image::texel_centre(x, y, w, h);
    let size = chart.uv_max - chart.uv_min;
    let a = ((u - chart.uv_min.x) / size.x).clamp(0.0, 1.0);
    let b = ((v - chart.uv_min.y) / size.y).clamp(0.0, 1.0);
    match chart.kind {
        ChartKind::Cylinder => {
            // Orange-to-teal gradient, 2-texel checkers, thin light lines every 16 texels.
            if x.is_multiple_of(16) || y.is_multiple_of(16) {
                return [0.95, 0.95, 0.75];
            }
            let base = lerp3([0.95, 0.55, 0.10], [0.05, 0.55, 0.55], a);
            let base = scale3(base, 0.8 + 0.2 * (1.0 - b));
            if (x / 2 + y / 2).is_multiple_of(2) {
                base
            } else {
                scale3(base, 0.45)
            }
        }
        ChartKind::Plane => {
            // Dark lines along the plane's own (warped) grid: 8 cells per side, so the lines'
            // spacing in texels shows the density variation.
            let cell = |lo: f64, hi: f64, min: f64, len: f64| {
                let s0 = unwarp((lo - min) / len);
                let s1 = unwarp((hi - min) / len);
                (s0 * 8.0).floor() != (s1 * 8.0).floor()
            };
            let line_u = cell(
                x as f64 / w as f64,
                (x + 1) as f64 / w as f64,
                chart.uv_min.x,
                size.x,
            );
            let line_v = cell(
                y as f64 / h as f64,
                (y + 1) as f64 / h as f64,
                chart.uv_min.y,
                size.y,
            );
            if line_u || line_v {
                return [0.08, 0.10, 0.12];
            }
            // Yellow-to-sky gradient across u, greener down v; diagonal stripes of period 3.
            let base = lerp3([0.90, 0.85, 0.20], [0.35, 0.75, 0.95], a);
            let base = lerp3(base, [0.30, 0.80, 0.35], 0.5 * b);
            if (x + y).is_multiple_of(3) {
                scale3(base, 0.4)
            } else {
                base
            }
        }
        ChartKind::CubeFace(f) => {
            // Face colour, 1-texel checkers and a little fixed noise.
            let base = CUBE_COLORS[f];
            let base = if (x + y).is_multiple_of(2) {
                base
            } else {
                scale3(base, 0.55)
            };
            let n = 0.1 * (hash01(x, y, f) - 0.5);
            base.map(|c| c + n)
        }
    }
}

fn paint(charts: &[Chart], labels: &[Option<usize>], w: usize, h: usize) -> Image {
    let mut im = Image::new(w, h, 3);
    for y in 0..h {
        for x in 0..w {
            let c = match labels[y * w + x] {
                None => EMPTY_COLOR,
                Some(ci) => chart_color(&charts[ci], x, y, w, h).map(|v| v.clamp(0.0, 1.0) as f32),
            };
            im.texel_mut(x, y).copy_from_slice(&c);
        }
    }
    im
}

// ---------------------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------------------

/// Writes `mesh` as a Wavefront OBJ that uses material [`MATERIAL`] from the library `mtl_name`
/// (a file name relative to the OBJ). Vertices (position + UV pairs) are shared where identical;
/// UVs are written in the OBJ convention (`v_obj = 1 - v`).
pub fn write_obj(mesh: &Mesh, path: &Path, mtl_name: &str) -> crate::Result<()> {
    crate::write::atomic_write(path, obj_text(mesh, mtl_name).as_bytes())
}

/// The text [`write_obj`] writes.
fn obj_text(mesh: &Mesh, mtl_name: &str) -> String {
    let mut index: std::collections::HashMap<[u64; 5], usize> = Default::default();
    let mut verts = String::new();
    let mut uvs = String::new();
    let mut faces = String::new();
    let mut count = 0usize;
    for tri in &mesh.triangles {
        let mut ids = [0usize; 3];
        for (k, id) in ids.iter_mut().enumerate() {
            let (p, t) = (tri.pos[k], tri.uv[k]);
            let key = [p.x, p.y, p.z, t.x, t.y].map(f64::to_bits);
            *id = *index.entry(key).or_insert_with(|| {
                count += 1;
                writeln!(verts, "v {} {} {}", p.x, p.y, p.z).unwrap();
                writeln!(uvs, "vt {} {}", t.x, 1.0 - t.y).unwrap();
                count
            });
        }
        let [a, b, c] = ids;
        writeln!(faces, "f {a}/{a} {b}/{b} {c}/{c}").unwrap();
    }
    let mut out = String::new();
    writeln!(
        out,
        "# pamip demo scene: {} triangles",
        mesh.triangles.len()
    )
    .unwrap();
    writeln!(out, "mtllib {mtl_name}").unwrap();
    writeln!(out, "o {MATERIAL}").unwrap();
    out.push_str(&verts);
    out.push_str(&uvs);
    writeln!(out, "usemtl {MATERIAL}").unwrap();
    out.push_str(&faces);
    out
}

/// Writes the MTL library defining [`MATERIAL`] with `map_Kd <texture_file_name>`.
pub fn write_mtl(path: &Path, texture_file_name: &str) -> crate::Result<()> {
    crate::write::atomic_write(path, mtl_text(texture_file_name).as_bytes())
}

/// The text [`write_mtl`] writes.
fn mtl_text(texture_file_name: &str) -> String {
    format!(
        "# pamip demo material\nnewmtl {MATERIAL}\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {texture_file_name}\n"
    )
}

/// Writes the example into `dir` as `demo.obj`, `demo.mtl` and `demo_texture.png` (8-bit sRGB
/// RGB), the files `pamip generate` reads.
/// All three or none: they are planned (an output that is a FIFO, socket or block device is
/// refused before anything is written), staged and renamed into place together.
pub fn write_example(example: &Example, dir: &Path) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::output(dir, e))?;
    let format = crate::texture::StoredFormat {
        depth: crate::texture::BitDepth::U8,
        channels: 3,
    };
    let plan = crate::write::OutputPlan::new().with_hint("choose another --out");
    let (png, mtl, obj) = (
        dir.join("demo_texture.png"),
        dir.join("demo.mtl"),
        dir.join("demo.obj"),
    );
    for p in [&png, &mtl, &obj] {
        plan.output(p)?;
    }
    plan.stage(&png, &crate::write::encode_png(&example.texture, format)?)?;
    plan.stage(&mtl, mtl_text("demo_texture.png").as_bytes())?;
    plan.stage(&obj, obj_text(&example.mesh, "demo.mtl").as_bytes())?;
    plan.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Area of the triangle (texel coordinates) inside the square `[x0, x0+1] x [y0, y0+1]`, by
    /// Sutherland-Hodgman clipping.
    fn clipped_area(p: &[DVec2; 3], x0: f64, y0: f64) -> f64 {
        let mut poly: Vec<DVec2> = p.to_vec();
        // Half-planes as (axis, bound, keep-greater).
        for (axis, bound, greater) in [
            (0, x0, true),
            (0, x0 + 1.0, false),
            (1, y0, true),
            (1, y0 + 1.0, false),
        ] {
            let inside = |q: DVec2| {
                let c = if axis == 0 { q.x } else { q.y };
                if greater {
                    c >= bound
                } else {
                    c <= bound
                }
            };
            let mut out = Vec::new();
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let (ia, ib) = (inside(a), inside(b));
                if ia {
                    out.push(a);
                }
                if ia != ib {
                    let (ca, cb) = if axis == 0 { (a.x, b.x) } else { (a.y, b.y) };
                    let t = (bound - ca) / (cb - ca);
                    out.push(a + (b - a) * t);
                }
            }
            poly = out;
            if poly.is_empty() {
                return 0.0;
            }
        }
        let mut s = 0.0;
        for i in 0..poly.len() {
            s += poly[i].perp_dot(poly[(i + 1) % poly.len()]);
        }
        0.5 * s.abs()
    }

    #[test]
    fn magenta_exactly_where_no_triangle_overlaps() {
        for size in [16usize, 37, 64, 100] {
            let ex = example(size);
            assert_eq!(
                (ex.texture.width, ex.texture.height, ex.texture.channels),
                (size, size, 3)
            );
            let mut area = vec![0.0f64; size * size];
            for tri in &ex.mesh.triangles {
                let p = tri.uv.map(|t| t * size as f64);
                let minx = p.iter().map(|q| q.x).fold(f64::INFINITY, f64::min);
                let maxx = p.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max);
                let miny = p.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
                let maxy = p.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max);
                let xa = (minx.floor() as usize).saturating_sub(1);
                let ya = (miny.floor() as usize).saturating_sub(1);
                let xb = (maxx.ceil() as usize + 1).min(size);
                let yb = (maxy.ceil() as usize + 1).min(size);
                for y in ya..yb {
                    for x in xa..xb {
                        area[y * size + x] += clipped_area(&p, x as f64, y as f64);
                    }
                }
            }
            let mut magenta = 0;
            for (k, &a) in area.iter().enumerate() {
                let (x, y) = (k % size, k / size);
                let is_magenta = ex.texture.texel(x, y) == ex.empty_color;
                magenta += is_magenta as usize;
                if a > 0.0 {
                    assert!(
                        !is_magenta,
                        "size {size} ({x},{y}): overlapped (area {a}) but magenta"
                    );
                } else if !is_magenta {
                    // Conservative rule: a chart-coloured texel without overlap only touches a
                    // chart, so it borders an overlapped texel.
                    let near = (y.saturating_sub(1)..(y + 2).min(size)).any(|yy| {
                        (x.saturating_sub(1)..(x + 2).min(size))
                            .any(|xx| area[yy * size + xx] > 1e-6)
                    });
                    assert!(
                        near,
                        "size {size} ({x},{y}): not overlapped, not touching, not magenta"
                    );
                }
            }
            assert!(magenta > size * size / 10, "there is empty space");
            assert!(magenta < size * size * 9 / 10, "there are charts");
        }
    }

    #[test]
    fn chart_colors_stay_away_from_magenta_and_in_range() {
        let ex = example(128);
        for t in ex.texture.data.chunks(3) {
            assert!(t.iter().all(|v| (0.0..=1.0).contains(v)));
            if t != ex.empty_color {
                let d: f32 = t
                    .iter()
                    .zip(&ex.empty_color)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f32>()
                    .sqrt();
                assert!(d > 0.5, "{t:?} too close to magenta");
            }
        }
    }

    #[test]
    fn uvs_inside_unit_square_and_orientation_consistent() {
        let (mesh, charts) = build_mesh();
        assert!(mesh.triangles.len() >= 500 && mesh.triangles.len() <= 5000);
        for tri in &mesh.triangles {
            for t in tri.uv {
                assert!(
                    t.x >= 0.02 && t.x <= 0.98 && t.y >= 0.02 && t.y <= 0.98,
                    "{t:?}"
                );
            }
            assert!(tri.uv_signed_area() < 0.0, "un-mirrored UVs");
            assert!(tri.area() > 0.0);
        }
        // Outward normals for the closed-ish shapes.
        for c in &charts {
            let centre = match c.kind {
                ChartKind::Cylinder => None,
                ChartKind::Plane => continue,
                ChartKind::CubeFace(_) => Some(DVec3::new(3.5, 0.0, 0.0)),
            };
            for tri in &mesh.triangles[c.triangles.clone()] {
                let n = (tri.pos[1] - tri.pos[0]).cross(tri.pos[2] - tri.pos[0]);
                let g = (tri.pos[0] + tri.pos[1] + tri.pos[2]) / 3.0;
                let out = match centre {
                    Some(cc) => g - cc,
                    None => DVec3::new(g.x, g.y, 0.0),
                };
                assert!(n.dot(out) > 0.0, "{:?} inward", c.kind);
            }
        }
        let plane = charts.iter().find(|c| c.kind == ChartKind::Plane).unwrap();
        for tri in &mesh.triangles[plane.triangles.clone()] {
            let n = (tri.pos[1] - tri.pos[0]).cross(tri.pos[2] - tri.pos[0]);
            assert!(n.z > 0.0);
        }
    }

    #[test]
    fn chart_densities_differ() {
        let (mesh, charts) = build_mesh();
        let rho: Vec<f64> = charts
            .iter()
            .map(|c| {
                let tris = &mesh.triangles[c.triangles.clone()];
                let a3: f64 = tris.iter().map(Triangle::area).sum();
                let auv: f64 = tris.iter().map(|t| t.uv_signed_area().abs()).sum();
                a3 / auv
            })
            .collect();
        let max = rho.iter().cloned().fold(0.0, f64::max);
        let min = rho.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(max / min >= 4.0, "densities {rho:?}");
        // Density also varies inside the warped plane.
        let plane = charts.iter().find(|c| c.kind == ChartKind::Plane).unwrap();
        let per_tri: Vec<f64> = mesh.triangles[plane.triangles.clone()]
            .iter()
            .map(|t| t.area() / t.uv_signed_area().abs())
            .collect();
        let pmax = per_tri.iter().cloned().fold(0.0, f64::max);
        let pmin = per_tri.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(pmax / pmin >= 4.0, "plane densities {pmin}..{pmax}");
    }

    #[test]
    fn deterministic_and_any_size() {
        let a = example(16);
        let b = example(16);
        assert_eq!(a.texture, b.texture);
        assert_eq!(a.mesh, b.mesh);
        let c = example(200);
        assert_eq!((c.texture.width, c.texture.height), (200, 200));
    }

    #[test]
    fn obj_round_trips_through_tobj() {
        let dir = tempfile::tempdir().unwrap();
        let ex = example(32);
        let obj = dir.path().join("demo.obj");
        write_obj(&ex.mesh, &obj, "demo.mtl").unwrap();
        write_mtl(&dir.path().join("demo.mtl"), "demo.png").unwrap();
        let (models, materials) = tobj::load_obj(
            &obj,
            &tobj::LoadOptions {
                single_index: true,
                triangulate: true,
                ..Default::default()
            },
        )
        .unwrap();
        let materials = materials.unwrap();
        assert_eq!(materials.len(), 1);
        assert_eq!(materials[0].diffuse_texture.as_deref(), Some("demo.png"));
        let tris: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
        assert_eq!(tris, ex.mesh.triangles.len());
        // Positions and flipped UVs come back.
        let m = &models[0].mesh;
        for (t, tri) in ex.mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let i = m.indices[3 * t + k] as usize;
                let p = DVec3::new(
                    m.positions[3 * i],
                    m.positions[3 * i + 1],
                    m.positions[3 * i + 2],
                );
                let uv = DVec2::new(m.texcoords[2 * i], 1.0 - m.texcoords[2 * i + 1]);
                assert!((p - tri.pos[k]).length() < 1e-5);
                assert!((uv - tri.uv[k]).length() < 1e-5);
            }
        }
    }
}
