//! The shaded evaluation of specular anti-aliasing (docs/design.md section 11): colour RMSE
//! cannot see a roughness chain's job, so this renders GGX specular (the glTF BRDF) from a
//! normal map's and a metallic-roughness texture's chains under fixed directional lights, on
//! the nonuniform plane, and compares it with the supersampled truth shaded from level 0.
//!
//! * **Chains.** The normal map's chain (renormalised) and the metallic-roughness texture's
//!   chain by the chain stage ([`make_chains`], one method), the latter twice: as filtered
//!   (`plain`) and with its roughness widened by the normal map's variance over the surface
//!   ([`crate::pipeline::roughness::absorb_for`], the same statistics `pamip gltf` applies), each
//!   variance model asked for. All stored in 8 bits and read back, as shipped.
//! * **Test shading.** At each pixel centre the GPU's filtered samples
//!   ([`crate::render::filtered`]: trilinear, or anisotropic for the `-aniso` views) of both
//!   chains give a normal (renormalised) and a perceptual roughness `r`, `alpha = r^2`; the
//!   radiance is `sum_k f(l_k, v) (n . l_k)` with `f = F D V` of glTF 2.0 appendix B (GGX `D`,
//!   the separable height-correlated Smith `V`, Schlick's `F` with `F0 = 0.04`).
//! * **Truth.** The mean over `S x S` stratified samples of the pixel of the same shading from
//!   bilinear samples of level 0 of both textures; the truth's own noise is the RMSE between
//!   the truth at `S` and at `2S`, and the truth compared with is the one at `2S`.
//! * **Lights and views.** The plane's four views (frontal and grazing, trilinear and 16x
//!   anisotropic) at distances `1, 2, 4, ...`; per view three unit lights: the mirror
//!   direction of the view about the plane's normal (the highlight is seen at every distance)
//!   and that direction tilted 10 and 25 degrees towards the normal (the lobe's flanks, where a
//!   too-glossy texel shows least and a too-rough one most).
//! * **Metric.** RMSE over covered pixels of the display value `x / (1 + x)` (Reinhard), sRGB
//!   encoded: highlights above 1 saturate rather than dominate.
//! * **Tangent frame.** Per triangle, from its UV derivatives (glTF's: `T` along `+u`, `B`
//!   opposite `+v`, so green is up in the image).

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::channels::Channels;
use crate::color::linear_to_srgb;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::mesh::Mesh;
use crate::method::Method;
use crate::pipeline::{make_chains, ChainRequest, ProcessOptions};
use crate::render::{self, raster, scene, Frame, Orbit, Samples};
use crate::specular::VarianceModel;
use crate::texture::Texture;

/// How to run the shaded evaluation.
#[derive(Clone, Debug)]
pub struct ShadedOptions {
    pub method: Method,
    /// The variance models to compare with the plain chain.
    pub models: Vec<VarianceModel>,
    pub distances: usize,
    pub size: usize,
    /// Truth samples per pixel axis `S` (the truth compared with uses `2S`).
    pub samples: usize,
    pub process: ProcessOptions,
    /// glTF's `normalTexture.scale`.
    pub scale: f32,
}

impl Default for ShadedOptions {
    fn default() -> Self {
        ShadedOptions {
            method: crate::method::DEFAULT_METHOD,
            models: VarianceModel::ALL.to_vec(),
            distances: 7,
            size: 256,
            samples: 4,
            process: ProcessOptions::default(),
            scale: 1.0,
        }
    }
}

/// One view and distance.
#[derive(Clone, Debug, Serialize)]
pub struct ShadedRow {
    pub view: String,
    pub distance: f64,
    /// Mean level of detail of the roughness chain's probes.
    pub mean_lod: f64,
    pub pixels: usize,
    /// RMSE of the truth at `S` against the truth at `2S`.
    pub truth_noise: f64,
    /// RMSE of the plain chains.
    pub plain: f64,
    /// RMSE with the roughness widened, per model (in [`ShadedOptions::models`]' order).
    pub adjusted: Vec<f64>,
}

/// The summary of one model: over the rows the truth resolves (its own noise, `S` against
/// `2S`, below the plain chains' RMSE: rows where the truth is mostly noise, the smallest
/// renders, say nothing of either chain), split by the mean level of detail at 2.
#[derive(Clone, Debug, Serialize)]
pub struct ShadedSummary {
    pub model: VarianceModel,
    /// Rows whose mean level of detail is at least 2: how many, their mean RMSE plain and
    /// adjusted, `adjusted / plain - 1` of those means, and the geometric mean of the rows'
    /// `adjusted / plain` minus 1.
    pub far_rows: usize,
    pub far_plain: f64,
    pub far_adjusted: f64,
    pub far_change: f64,
    pub far_change_geomean: f64,
    /// The same over the rows below level 2 (levels 0-1 sampled).
    pub near_rows: usize,
    pub near_plain: f64,
    pub near_adjusted: f64,
    pub near_change: f64,
    pub near_change_geomean: f64,
    /// The largest `adjusted / plain - 1` of any resolved row below level 2.
    pub near_worst_change: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ShadedReport {
    pub method: String,
    pub size: usize,
    pub samples: usize,
    pub rows: Vec<ShadedRow>,
    pub summary: Vec<ShadedSummary>,
}

/// A triangle's shading frame: the geometric normal (towards the eye is decided per pixel),
/// tangent and bitangent.
#[derive(Clone, Copy, Debug)]
struct TriFrame {
    p0: DVec3,
    n: DVec3,
    t: DVec3,
    b: DVec3,
}

fn tri_frames(mesh: &Mesh) -> Vec<Option<TriFrame>> {
    mesh.triangles
        .iter()
        .map(|tri| {
            let (e1, e2) = (tri.pos[1] - tri.pos[0], tri.pos[2] - tri.pos[0]);
            let (d1, d2) = (tri.uv[1] - tri.uv[0], tri.uv[2] - tri.uv[0]);
            let n = e1.cross(e2).try_normalize()?;
            let det = d1.x * d2.y - d1.y * d2.x;
            if det == 0.0 || !det.is_finite() {
                return None;
            }
            let dpdu = (e1 * d2.y - e2 * d1.y) / det;
            let dpdv = (e2 * d1.x - e1 * d2.x) / det;
            let t = (dpdu - n * n.dot(dpdu)).try_normalize()?;
            let b0 = n.cross(t);
            let b = if b0.dot(-dpdv) >= 0.0 { b0 } else { -b0 };
            Some(TriFrame {
                p0: tri.pos[0],
                n,
                t,
                b,
            })
        })
        .collect()
}

/// The glTF specular radiance at a surface point: tangent-space normal `nt` (any length; zero
/// gives the geometric normal), perceptual roughness `r`, frame `f`, view direction `v` (unit,
/// towards the eye), unit lights.
fn shade(nt: [f32; 3], r: f32, f: &TriFrame, v: DVec3, lights: &[DVec3]) -> f64 {
    let ng = if f.n.dot(v) >= 0.0 { f.n } else { -f.n };
    let n = (f.t * nt[0] as f64 + f.b * nt[1] as f64 + ng * nt[2] as f64)
        .try_normalize()
        .unwrap_or(ng);
    let p = (r as f64).clamp(0.0, 1.0);
    let a2 = (p * p).max(2e-3).powi(2);
    let nv = n.dot(v).abs().max(1e-4);
    let mut out = 0.0;
    for &l in lights {
        let nl = n.dot(l);
        if nl <= 0.0 || ng.dot(l) <= 0.0 {
            continue;
        }
        let h = (l + v).normalize();
        let nh = n.dot(h).max(0.0);
        let vh = v.dot(h).max(0.0);
        let d = a2 / (std::f64::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
        let vis = 1.0
            / ((nl + (a2 + (1.0 - a2) * nl * nl).sqrt())
                * (nv + (a2 + (1.0 - a2) * nv * nv).sqrt()));
        let fr = 0.04 + 0.96 * (1.0 - vh).powi(5);
        out += fr * d * vis * nl;
    }
    out
}

/// The display value the metric compares.
fn display(x: f64) -> f64 {
    let x = x.max(0.0);
    linear_to_srgb((x / (1.0 + x)) as f32) as f64
}

/// The tangent-space normal of a normal map's working values `c` (`(2c - 1)` with `scale` on
/// X and Y).
fn decode(c: [f32; 4], scale: f32) -> [f32; 3] {
    [
        (2.0 * c[0] - 1.0) * scale,
        (2.0 * c[1] - 1.0) * scale,
        2.0 * c[2] - 1.0,
    ]
}

/// The view vector at pixel position `p`: from the triangle's point under it to the eye.
fn view_at(cam: &render::Camera, f: &TriFrame, p: DVec2) -> DVec3 {
    let (right, up, back) = cam.axes();
    let (cx, cy) = cam.centre();
    let foc = cam.focal();
    let dir = right * ((p.x - cx) / foc) - up * ((p.y - cy) / foc) - back;
    let den = f.n.dot(dir);
    let t = if den.abs() > 1e-300 {
        f.n.dot(f.p0 - cam.eye) / den
    } else {
        1.0
    };
    let x = cam.eye + dir * t;
    (cam.eye - x).try_normalize().unwrap_or(back)
}

/// Shaded renders of one frame: the truth at `s` samples per axis, as display values (NaN where
/// uncovered).
#[allow(clippy::too_many_arguments)]
fn truth(
    frame: &Frame,
    frames: &[Option<TriFrame>],
    normal0: &Image,
    orm0: &Image,
    edges: Edges,
    s: usize,
    lights: &[DVec3],
    scale: f32,
) -> Vec<f64> {
    let w = frame.width;
    let samples = Samples::Stratified(s);
    let cam = frame.camera;
    let mut out = vec![f64::NAN; frame.width * frame.height];
    let rows: Vec<Vec<(usize, f64)>> = (0..frame.height)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(ids, depth), row| {
                frame.raster_row(row, samples, ids, depth);
                let mut vals = Vec::new();
                for x in 0..w {
                    let mut acc = 0.0;
                    let mut n = 0usize;
                    for b in 0..s {
                        for a in 0..s {
                            let id = ids[(x * s + b) * s + a];
                            if id == raster::NONE {
                                continue;
                            }
                            let Some(f) = frames[id as usize].as_ref() else {
                                continue;
                            };
                            let p = Frame::sample_position(samples, x, row, a, b);
                            let t = frame.map(id).unwrap().uv(p.x, p.y);
                            let nt = decode(render::bilinear(normal0, edges, t), scale);
                            let r = render::bilinear(orm0, edges, t)[1];
                            acc += shade(nt, r, f, view_at(&cam, f, p), lights);
                            n += 1;
                        }
                    }
                    if n > 0 {
                        vals.push((x, display(acc / n as f64)));
                    }
                }
                vals
            },
        )
        .collect();
    for (row, vals) in rows.into_iter().enumerate() {
        for (x, v) in vals {
            out[row * w + x] = v;
        }
    }
    out
}

/// The test shading of one frame from the chains, display values, with the roughness chain's
/// mean level of detail.
#[allow(clippy::too_many_arguments)]
fn test_render(
    frame: &Frame,
    frames: &[Option<TriFrame>],
    normal: &[Image],
    orm: &[Image],
    edges: Edges,
    aniso: u32,
    lights: &[DVec3],
    scale: f32,
) -> (Vec<f64>, f64) {
    let cam = frame.camera;
    let vals: Vec<(usize, f64, f64)> = frame
        .hits
        .par_iter()
        .with_min_len(512)
        .filter_map(|h| {
            let f = frames[h.triangle as usize].as_ref()?;
            let mut c = [0.0; 4];
            render::filtered(normal, edges, h.uv, &h.jacobian, aniso, &mut c);
            let nt = decode(c, scale);
            let p = render::filtered(orm, edges, h.uv, &h.jacobian, aniso, &mut c);
            let x = (h.pixel as usize % frame.width) as f64 + 0.5;
            let y = (h.pixel as usize / frame.width) as f64 + 0.5;
            let v = view_at(&cam, f, DVec2::new(x, y));
            Some((
                h.pixel as usize,
                display(shade(nt, c[1], f, v, lights)),
                p.lambda,
            ))
        })
        .collect();
    let mut out = vec![f64::NAN; frame.width * frame.height];
    let mut lod = 0.0;
    for &(i, v, l) in &vals {
        out[i] = v;
        lod += l;
    }
    (out, lod / vals.len().max(1) as f64)
}

/// RMSE over the pixels where both are finite, and their count.
fn rmse(a: &[f64], b: &[f64]) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        if x.is_finite() && y.is_finite() {
            s += (x - y) * (x - y);
            n += 1;
        }
    }
    ((s / n.max(1) as f64).sqrt(), n)
}

/// The three lights of a view: the mirror direction of `dir` about `+z` (the plane's normal),
/// and that direction tilted 10 and 25 degrees towards the normal.
fn lights_for(dir: DVec3) -> Vec<DVec3> {
    let mirror = DVec3::new(-dir.x, -dir.y, dir.z).normalize();
    let mut out = vec![mirror];
    for deg in [10.0f64, 25.0] {
        let axis = mirror.cross(DVec3::Z);
        let l = match axis.try_normalize() {
            Some(a) => rotate(mirror, a, deg.to_radians()),
            // Frontal: tilt about x.
            None => rotate(mirror, DVec3::X, deg.to_radians()),
        };
        out.push(l.normalize());
    }
    out
}

/// `v` rotated by `angle` about the unit `axis` (Rodrigues).
fn rotate(v: DVec3, axis: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

/// The chain of `texture` over `mesh` by `method` (the chain stage of every command).
fn chain(
    mesh: &Mesh,
    texture: &Texture,
    edges: Edges,
    method: Method,
    process: ProcessOptions,
    normal_map: bool,
) -> Result<Vec<Image>> {
    let methods = [method];
    let name = std::path::Path::new(super::PLANE_MESH);
    let mut req = ChainRequest {
        process,
        ..ChainRequest::new(name, mesh, edges, &methods)
    };
    req.channels = Channels {
        normal_map,
        ..Channels::default()
    };
    let mut t = texture.clone();
    let made = make_chains(&req, &mut t, &mut |_| {})?;
    let c = made
        .all_or_error()?
        .pop()
        .ok_or_else(|| Error::Internal("the chain stage made no chain".into()))?;
    Ok(c.levels)
}

/// Runs the shaded evaluation of a normal map and a metallic-roughness texture (working
/// values, linear) on the nonuniform plane.
pub fn evaluate_shaded(
    normal: &Texture,
    orm: &Texture,
    opts: &ShadedOptions,
) -> Result<ShadedReport> {
    if orm.image.channels < 2 || normal.image.channels < 3 {
        return Err(Error::Usage(
            "the shaded evaluation needs an RGB(A) normal map and a metallic-roughness texture \
             with a G channel"
                .into(),
        ));
    }
    if opts.size == 0 || opts.samples == 0 || opts.distances == 0 || opts.models.is_empty() {
        return Err(Error::Usage(
            "the shaded evaluation needs a size, samples, distances and a model".into(),
        ));
    }
    let mesh = scene::nonuniform_plane();
    let edges = Edges::both(crate::edge::EdgeMode::Repeat);
    let normal_chain = chain(&mesh, normal, edges, opts.method, opts.process, true)?;
    let plain = chain(&mesh, orm, edges, opts.method, opts.process, false)?;
    let file = std::path::Path::new(super::PLANE_MESH);
    let mut adjusted = Vec::new();
    for &model in &opts.models {
        let pairing = crate::pipeline::roughness::Pairing {
            file,
            mesh: &mesh,
            edges,
            size: (orm.image.width, orm.image.height),
            scale: opts.scale,
            channel: 1,
            model,
        };
        let absorb = crate::pipeline::roughness::absorb_for(&pairing, normal)?;
        let mut levels = plain.clone();
        absorb.apply(&mut levels)?;
        adjusted.push(super::as_stored(orm, &levels));
    }
    let normal_chain = super::as_stored(normal, &normal_chain);
    let plain = super::as_stored(orm, &plain);
    let frames = tri_frames(&mesh);
    let orbit = Orbit::of(&mesh, 40.0);
    let mut rows = Vec::new();
    for view in scene::plane_views(16) {
        let lights = lights_for(view.direction);
        for &d in &scene::distance_factors(opts.distances) {
            let cam = orbit.camera(&view, d, opts.size);
            let frame = Frame::new(&mesh, &cam);
            let args = (&frames[..], edges, &lights[..], opts.scale);
            let t1 = truth(
                &frame,
                args.0,
                &normal_chain[0],
                &plain[0],
                edges,
                opts.samples,
                args.2,
                args.3,
            );
            let t2 = truth(
                &frame,
                args.0,
                &normal_chain[0],
                &plain[0],
                edges,
                2 * opts.samples,
                args.2,
                args.3,
            );
            let (noise, _) = rmse(&t1, &t2);
            let (p, lod) = test_render(
                &frame,
                args.0,
                &normal_chain,
                &plain,
                edges,
                view.aniso,
                args.2,
                args.3,
            );
            let (plain_rmse, pixels) = rmse(&p, &t2);
            let adj = adjusted
                .iter()
                .map(|a| {
                    let (r, _) = test_render(
                        &frame,
                        args.0,
                        &normal_chain,
                        a,
                        edges,
                        view.aniso,
                        args.2,
                        args.3,
                    );
                    rmse(&r, &t2).0
                })
                .collect();
            rows.push(ShadedRow {
                view: view.name.clone(),
                distance: d,
                mean_lod: lod,
                pixels,
                truth_noise: noise,
                plain: plain_rmse,
                adjusted: adj,
            });
        }
    }
    let summary = opts
        .models
        .iter()
        .enumerate()
        .map(|(k, &model)| summarize(&rows, k, model))
        .collect();
    Ok(ShadedReport {
        method: opts.method.name().into(),
        size: opts.size,
        samples: opts.samples,
        rows,
        summary,
    })
}

fn summarize(rows: &[ShadedRow], k: usize, model: VarianceModel) -> ShadedSummary {
    let part = |far: bool| {
        let sel: Vec<&ShadedRow> = rows
            .iter()
            .filter(|r| r.pixels > 0 && r.truth_noise < r.plain && (r.mean_lod >= 2.0) == far)
            .collect();
        let n = sel.len().max(1) as f64;
        let plain = sel.iter().map(|r| r.plain).sum::<f64>() / n;
        let adjusted = sel.iter().map(|r| r.adjusted[k]).sum::<f64>() / n;
        let geo = (sel
            .iter()
            .map(|r| (r.adjusted[k] / r.plain).ln())
            .sum::<f64>()
            / n)
            .exp();
        let worst = sel
            .iter()
            .map(|r| r.adjusted[k] / r.plain - 1.0)
            .fold(f64::NEG_INFINITY, f64::max);
        (
            sel.len(),
            plain,
            adjusted,
            adjusted / plain - 1.0,
            geo - 1.0,
            worst,
        )
    };
    let (far_rows, far_plain, far_adjusted, far_change, far_change_geomean, _) = part(true);
    let (near_rows, near_plain, near_adjusted, near_change, near_change_geomean, near_worst) =
        part(false);
    ShadedSummary {
        model,
        far_rows,
        far_plain,
        far_adjusted,
        far_change,
        far_change_geomean,
        near_rows,
        near_plain,
        near_adjusted,
        near_change,
        near_change_geomean,
        near_worst_change: near_worst,
    }
}

/// A bumpy normal map (working values) of `size x size` texels for the evaluation's generated
/// plane: a sum of bumps at several scales, from two texels to a sixteenth of the texture, with
/// slopes up to about 30 degrees: the variance grows with every level.
pub fn bumpy_normal_map(size: usize) -> Image {
    let mut img = Image::new(size, size, 3);
    let tau = std::f64::consts::TAU;
    // Height h(u, v) = sum_k a_k sin(2 pi f_k u + p_k) sin(2 pi g_k v + q_k); slopes in texels.
    let waves: Vec<(f64, f64, f64, f64, f64)> = (0..6)
        .map(|k| {
            let f = (size as f64 / 2.0) / (2.0f64).powi(k);
            let fr = f.max(1.0).round();
            let amp = 0.18 / (2.0 * std::f64::consts::PI * fr / size as f64);
            (
                amp,
                fr,
                (fr * 0.77).round().max(1.0),
                0.3 * k as f64,
                1.1 * k as f64,
            )
        })
        .collect();
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (
                (x as f64 + 0.5) / size as f64,
                (y as f64 + 0.5) / size as f64,
            );
            let (mut du, mut dv) = (0.0, 0.0);
            for &(a, f, g, p, q) in &waves {
                let (su, cu) = (tau * f * u + p).sin_cos();
                let (sv, cv) = (tau * g * v + q).sin_cos();
                du += a * tau * f * cu * sv / size as f64;
                dv += a * tau * g * su * cv / size as f64;
            }
            let n = DVec3::new(-du, dv, 1.0).normalize();
            let t = img.texel_mut(x, y);
            t[0] = (0.5 * (n.x + 1.0)) as f32;
            t[1] = (0.5 * (n.y + 1.0)) as f32;
            t[2] = (0.5 * (n.z + 1.0)) as f32;
        }
    }
    img
}

/// A glossy metallic-roughness texture (working values) for the generated plane: roughness
/// 0.2 to 0.35 in large patches, metallic 0, occlusion 1.
pub fn glossy_orm(size: usize) -> Image {
    let mut img = Image::new(size, size, 3);
    for y in 0..size {
        for x in 0..size {
            let patch = ((x * 4 / size) + (y * 4 / size)) % 2;
            let t = img.texel_mut(x, y);
            t[0] = 1.0;
            t[1] = if patch == 0 { 0.2 } else { 0.35 };
            t[2] = 0.0;
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mirror_light_lights_a_flat_glossy_plane_most() {
        let f = TriFrame {
            p0: DVec3::ZERO,
            n: DVec3::Z,
            t: DVec3::X,
            b: DVec3::Y,
        };
        let v = DVec3::new(0.0, -0.5, 1.0).normalize();
        let lights = lights_for(v);
        let mirror = shade([0.0, 0.0, 1.0], 0.2, &f, v, &lights[..1]);
        let tilted = shade([0.0, 0.0, 1.0], 0.2, &f, v, &lights[1..2]);
        assert!(mirror > 10.0 * tilted, "{mirror} {tilted}");
        // Rougher: a lower, wider lobe (brighter than the glossy one 25 degrees off).
        let rough = shade([0.0, 0.0, 1.0], 0.6, &f, v, &lights[..1]);
        assert!(rough < mirror);
        let far = |r: f32| shade([0.0, 0.0, 1.0], r, &f, v, &lights[2..3]);
        assert!(far(0.6) > 2.0 * far(0.2), "{} {}", far(0.6), far(0.2));
        // A tilted normal map normal moves the highlight: the mirror light dims.
        assert!(shade([0.3, 0.0, 1.0], 0.2, &f, v, &lights[..1]) < 0.5 * mirror);
    }

    #[test]
    fn the_plane_frame_is_gltf_s() {
        let mesh = scene::nonuniform_plane();
        let f = tri_frames(&mesh)[0].unwrap();
        assert!((f.t - DVec3::X).length() < 1e-9);
        assert!((f.b - DVec3::Y).length() < 1e-9);
        assert!((f.n.z.abs() - 1.0).abs() < 1e-9);
        assert!(f.p0.z == 0.0);
    }
}
