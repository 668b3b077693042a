//! Small glTF scenes made on the fly, for the examples, the tests and CI: the sample
//! ([`write_sample`]), the demo's mesh ([`crate::demo`]) with a base-colour, a normal and an
//! occlusion-roughness-metallic map that share its atlas, and the transformed sample
//! ([`write_transformed_sample`]): `KHR_texture_transform` required, tiled and rotated
//! textures, material extensions' textures.
//!
//! * mesh 0 (material 0, opaque): the first half of the demo's triangles; mesh 1 (material 1,
//!   `alphaMode: MASK`): the other half, placed by two nodes.
//! * textures: 0 base colour (RGBA PNG, alpha 0 in holes), 1 normal map (RGB), 2 ORM
//!   (`occlusionTexture` and `metallicRoughnessTexture` of material 0, through `TEXCOORD_1`,
//!   a copy of `TEXCOORD_0`), 3 the base-colour image again as material 1's emissive texture
//!   through a sampler with `wrapS = CLAMP_TO_EDGE`, `wrapT = MIRRORED_REPEAT`.
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = pamip_io::asset::sample::write_sample(dir.path(), 32, false).unwrap();
//! let loaded = pamip_io::mesh::load(&path, &Default::default()).unwrap();
//! assert!(!loaded.mesh.triangles.is_empty());
//! ```

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde_json::json;

use crate::error::Result;
use crate::image::Image;
use crate::mesh::Triangle;
use crate::texture::{BitDepth, StoredFormat};
use crate::write::{atomic_write, encode_png};

/// Every texel `(x, y)` of a `size x size` image with its centre `(u, v)`, row by row.
fn texel_centres(size: usize) -> impl Iterator<Item = (usize, usize, f32, f32)> {
    (0..size).flat_map(move |y| {
        (0..size).map(move |x| {
            let (u, v) = crate::image::texel_centre(x, y, size, size);
            (x, y, u as f32, v as f32)
        })
    })
}

/// The sample's three images (stored values): base colour RGBA, normal map RGB, ORM RGB.
pub fn sample_images(size: usize) -> [Image; 3] {
    let ex = crate::demo::example(size);
    let mut base = Image::new(size, size, 4);
    let mut normal = Image::new(size, size, 3);
    let mut orm = Image::new(size, size, 3);
    let tau = std::f32::consts::TAU;
    for (x, y, u, v) in texel_centres(size) {
        let c = ex.texture.texel(x, y);
        // Holes: discs on a 6x6 lattice.
        let (fu, fv) = ((u * 6.0).fract() - 0.5, (v * 6.0).fract() - 0.5);
        let hole = fu * fu + fv * fv < 0.09;
        let a = if hole { 0.0 } else { 1.0 };
        base.texel_mut(x, y).copy_from_slice(&[c[0], c[1], c[2], a]);
        // Height h = 0.04 sin(2 pi 5u) sin(2 pi 3v): n = normalize(-dh/du, -dh/dv, 1).
        let k = 0.04 * tau;
        let dx = -k * 5.0 * (tau * 5.0 * u).cos() * (tau * 3.0 * v).sin();
        let dy = -k * 3.0 * (tau * 5.0 * u).sin() * (tau * 3.0 * v).cos();
        let len = (dx * dx + dy * dy + 1.0).sqrt();
        let n = [dx / len, dy / len, 1.0 / len];
        normal
            .texel_mut(x, y)
            .copy_from_slice(&n.map(|c| 0.5 * (c + 1.0)));
        let o = 0.6 + 0.4 * (tau * 2.0 * u).cos().abs();
        let r = if (x / 3 + y / 3) % 2 == 0 { 0.2 } else { 0.9 };
        let m = if u > 0.5 { 1.0 } else { 0.0 };
        orm.texel_mut(x, y).copy_from_slice(&[o, r, m]);
    }
    [base, normal, orm]
}

/// The binary chunk of a sample scene being built: buffer views and accessors of unindexed
/// triangle primitives (positions, flat normals, UVs), then the images of a GLB.
#[derive(Default)]
struct Buffers {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl Buffers {
    /// The attributes of a primitive made of `tris`: `POSITION` (with its bounds), `NORMAL`,
    /// `TEXCOORD_0`, and `TEXCOORD_1` the same accessor when `uv1`.
    fn primitive(&mut self, tris: &[Triangle], uv1: bool) -> serde_json::Value {
        let (pos, nor, uv) = attributes(tris);
        let first = self.accessors.len();
        for (data, ty, comps) in [(pos, "VEC3", 3), (nor, "VEC3", 3), (uv, "VEC2", 2)] {
            let offset = self.bin.len();
            for x in &data {
                self.bin.extend_from_slice(&x.to_le_bytes());
            }
            self.views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4, "target": 34962}));
            let mut acc = json!({
                "bufferView": self.views.len() - 1,
                "componentType": 5126,
                "count": data.len() / comps,
                "type": ty,
            });
            if comps == 3 && first == self.accessors.len() {
                let (lo, hi) = bounds(&data);
                acc["min"] = json!(lo);
                acc["max"] = json!(hi);
            }
            self.accessors.push(acc);
        }
        let mut attrs = json!({"POSITION": first, "NORMAL": first + 1, "TEXCOORD_0": first + 2});
        if uv1 {
            attrs["TEXCOORD_1"] = json!(first + 2);
        }
        attrs
    }

    /// The images: in the binary chunk (`glb`), else as files beside the asset (returned).
    fn images(
        &mut self,
        dir: &Path,
        pngs: &[(String, Vec<u8>)],
        glb: bool,
    ) -> (Vec<serde_json::Value>, Vec<(PathBuf, Vec<u8>)>) {
        let mut images = Vec::new();
        let mut files = Vec::new();
        for (name, data) in pngs {
            if glb {
                while !self.bin.len().is_multiple_of(4) {
                    self.bin.push(0);
                }
                self.views.push(
                    json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len()}),
                );
                self.bin.extend_from_slice(data);
                images.push(json!({"name": name.trim_end_matches(".png"), "bufferView": self.views.len() - 1, "mimeType": "image/png"}));
            } else {
                images.push(json!({"uri": name}));
                files.push((dir.join(name), data.clone()));
            }
        }
        (images, files)
    }

    /// Writes the asset `doc` (its `accessors`, `bufferViews` and `buffers` filled in here)
    /// as `dir/<stem>.glb` or `dir/<stem>.gltf` with `<stem>.bin` and the image `files`.
    fn write(
        self,
        dir: &Path,
        stem: &str,
        mut doc: serde_json::Value,
        mut files: Vec<(PathBuf, Vec<u8>)>,
        glb: bool,
    ) -> Result<PathBuf> {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if !glb {
            buffer["uri"] = json!(format!("{stem}.bin"));
        }
        doc["accessors"] = json!(self.accessors);
        doc["bufferViews"] = json!(self.views);
        doc["buffers"] = json!([buffer]);
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::output(dir, e))?;
        let c = super::document::Document {
            json: doc,
            bin: glb.then_some(self.bin.clone()),
        };
        let path = dir.join(format!("{stem}.{}", if glb { "glb" } else { "gltf" }));
        if glb {
            atomic_write(&path, &c.to_glb()?)?;
        } else {
            files.push((dir.join(format!("{stem}.bin")), self.bin));
            for (p, d) in &files {
                atomic_write(p, d)?;
            }
            atomic_write(&path, &c.to_gltf_text()?)?;
        }
        Ok(path)
    }
}

fn png_of(name: &str, img: &Image) -> Result<(String, Vec<u8>)> {
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels: img.channels,
    };
    Ok((name.to_string(), encode_png(img, format)?))
}

/// Writes the sample scene as `dir/sample.gltf` (with `sample.bin` and three PNG files) or,
/// with `glb`, as one `dir/sample.glb`; returns its path. `size` is the textures' side (16 or
/// more).
pub fn write_sample(dir: &Path, size: usize, glb: bool) -> Result<PathBuf> {
    let ex = crate::demo::example(size);
    let tris = &ex.mesh.triangles;
    let half = tris.len() / 2;
    let parts = [&tris[..half], &tris[half..]];

    // Buffer: per part, positions, normals, uv (TEXCOORD_0 and TEXCOORD_1 share one view).
    let mut buffers = Buffers::default();
    let mut meshes = Vec::new();
    for (p, part) in parts.iter().enumerate() {
        let attrs = buffers.primitive(part, p == 0);
        meshes.push(json!({"name": format!("part{p}"), "primitives": [{"attributes": attrs, "material": p}]}));
    }
    let [base, normal, orm] = sample_images(size);
    let pngs = [
        png_of("sample_basecolor.png", &base)?,
        png_of("sample_normal.png", &normal)?,
        png_of("sample_orm.png", &orm)?,
    ];
    let (images, files) = buffers.images(dir, &pngs, glb);
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("pamip ", env!("CARGO_PKG_VERSION"), " sample")},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0, "name": "opaque"},
            {"mesh": 1, "name": "masked"},
            {"mesh": 1, "name": "masked copy", "translation": [0.0, 0.0, 3.0], "scale": [2.0, 2.0, 2.0]}
        ],
        "meshes": meshes,
        "materials": [
            {
                "name": "opaque",
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": 0},
                    "metallicRoughnessTexture": {"index": 2, "texCoord": 1}
                },
                "normalTexture": {"index": 1, "scale": 0.8},
                "occlusionTexture": {"index": 2, "texCoord": 1, "strength": 0.9}
            },
            {
                "name": "masked",
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0},
                "normalTexture": {"index": 1},
                "emissiveTexture": {"index": 3},
                "emissiveFactor": [0.2, 0.2, 0.2],
                "alphaMode": "MASK",
                "alphaCutoff": 0.5,
                "doubleSided": true
            }
        ],
        "samplers": [
            {"magFilter": 9729, "minFilter": 9987},
            {"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33648}
        ],
        "textures": [
            {"sampler": 0, "source": 0},
            {"sampler": 0, "source": 1},
            {"sampler": 0, "source": 2},
            {"sampler": 1, "source": 0}
        ],
        "images": images,
    });
    buffers.write(dir, "sample", doc, files, glb)
}

/// The transformed sample's extra images (stored values): the body's clearcoat (R) and
/// clearcoat roughness (G) packed in one RGB image, its anisotropy direction (RG) and strength
/// (B), and the fabric's base colour (RGB), normal map (RGB), occlusion (grey) and sheen
/// colour (RGB) with sheen roughness (A), each a weave that repeats once over the image.
pub fn transformed_images(size: usize) -> [Image; 6] {
    let mut coat = Image::new(size, size, 3);
    let mut aniso = Image::new(size, size, 3);
    let mut fabric = Image::new(size, size, 3);
    let mut weave = Image::new(size, size, 3);
    let mut occlusion = Image::new(size, size, 1);
    let mut sheen = Image::new(size, size, 4);
    let tau = std::f32::consts::TAU;
    for (x, y, u, v) in texel_centres(size) {
        let c = 0.5 + 0.5 * (tau * 3.0 * u).sin() * (tau * 2.0 * v).cos();
        coat.texel_mut(x, y)
            .copy_from_slice(&[c, 0.2 + 0.6 * v, 0.0]);
        let a = tau * (u + 0.25 * v);
        aniso.texel_mut(x, y).copy_from_slice(&[
            0.5 + 0.5 * a.cos(),
            0.5 + 0.5 * a.sin(),
            0.3 + 0.7 * u,
        ]);
        // Warp and weft threads, 8 of each over the image.
        let (wu, wv) = ((tau * 8.0 * u).sin(), (tau * 8.0 * v).sin());
        let over = if wu * wv > 0.0 { 1.0 } else { 0.0 };
        fabric.texel_mut(x, y).copy_from_slice(&[
            0.2 + 0.5 * over,
            0.15 + 0.2 * wv.abs(),
            0.3 + 0.3 * wu.abs(),
        ]);
        let (dx, dy) = (
            0.3 * (tau * 8.0 * u).cos() * over,
            0.3 * (tau * 8.0 * v).cos() * (1.0 - over),
        );
        let len = (dx * dx + dy * dy + 1.0).sqrt();
        weave.texel_mut(x, y).copy_from_slice(&[
            0.5 * (dx / len + 1.0),
            0.5 * (dy / len + 1.0),
            0.5 * (1.0 / len + 1.0),
        ]);
        occlusion.texel_mut(x, y)[0] = 0.7 + 0.3 * (wu * wv).abs();
        sheen
            .texel_mut(x, y)
            .copy_from_slice(&[0.9, 0.3 + 0.4 * over, 0.2, 0.3 + 0.5 * wu.abs()]);
    }
    [coat, aniso, fabric, weave, occlusion, sheen]
}

/// The transformed sample: an asset as glTF exporters write one with `KHR_texture_transform`
/// required (the Khronos ToyCar's structure), for the tests and CI; returns its path
/// (`dir/transformed.gltf` with its `.bin` and PNG files, or `dir/transformed.glb`).
///
/// * node 0, the body (material 0): the demo's mesh with the sample's base colour, normal and
///   ORM maps, `KHR_materials_clearcoat` (clearcoat R and roughness G packed in texture 3, the
///   normal map as the clearcoat normal) and `KHR_materials_anisotropy` (texture 4);
/// * node 1, the fabric (material 1): a 1 m square (TEXCOORD_1 a copy of TEXCOORD_0) whose
///   base colour (texture 5) and normal map (texture 6, also rotated and offset) are tiled 3 x 3
///   by `KHR_texture_transform`, its occlusion (texture 7, grey) read through TEXCOORD_1 by the
///   transform's `texCoord`, and `KHR_materials_sheen` colour and roughness packed in texture 8
///   (RGB, A), tiled 3 x 3 too;
/// * `extensionsRequired`: `KHR_texture_transform`.
pub fn write_transformed_sample(dir: &Path, size: usize, glb: bool) -> Result<PathBuf> {
    let ex = crate::demo::example(size);
    let mut buffers = Buffers::default();
    let body = buffers.primitive(&ex.mesh.triangles, false);
    let v = glam::DVec2::new;
    let n = 4;
    let mut square = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
            let d = 1.0 / n as f64;
            let p = |x: f64, y: f64| DVec3::new(x, 0.0, y);
            let corners = [v(a, b), v(a + d, b), v(a + d, b + d), v(a, b + d)];
            for k in [[0, 1, 2], [0, 2, 3]] {
                square.push(Triangle {
                    pos: k.map(|c| p(corners[c].x, corners[c].y)),
                    uv: k.map(|c| corners[c]),
                });
            }
        }
    }
    let fabric = buffers.primitive(&square, true);
    let [base, normal, orm] = sample_images(size);
    let [coat, aniso, cloth, weave, occlusion, sheen] = transformed_images(size);
    let pngs = [
        png_of("transformed_basecolor.png", &base)?,
        png_of("transformed_normal.png", &normal)?,
        png_of("transformed_orm.png", &orm)?,
        png_of("transformed_clearcoat.png", &coat)?,
        png_of("transformed_anisotropy.png", &aniso)?,
        png_of("transformed_fabric.png", &cloth)?,
        png_of("transformed_fabric_normal.png", &weave)?,
        png_of("transformed_fabric_occlusion.png", &occlusion)?,
        png_of("transformed_sheen.png", &sheen)?,
    ];
    let (images, files) = buffers.images(dir, &pngs, glb);
    let tiled = json!({"KHR_texture_transform": {"scale": [3.0, 3.0]}});
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("pamip ", env!("CARGO_PKG_VERSION"), " transformed sample")},
        "extensionsUsed": [
            "KHR_texture_transform", "KHR_materials_clearcoat", "KHR_materials_anisotropy",
            "KHR_materials_sheen"
        ],
        "extensionsRequired": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0, "name": "body"},
            {"mesh": 1, "name": "fabric", "translation": [0.0, -1.5, 0.0]}
        ],
        "meshes": [
            {"name": "body", "primitives": [{"attributes": body, "material": 0}]},
            {"name": "fabric", "primitives": [{"attributes": fabric, "material": 1}]}
        ],
        "materials": [
            {
                "name": "body",
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": 0},
                    "metallicRoughnessTexture": {"index": 2}
                },
                "normalTexture": {"index": 1},
                "occlusionTexture": {"index": 2},
                "extensions": {
                    "KHR_materials_clearcoat": {
                        "clearcoatFactor": 1.0,
                        "clearcoatTexture": {"index": 3},
                        "clearcoatRoughnessFactor": 1.0,
                        "clearcoatRoughnessTexture": {"index": 3},
                        "clearcoatNormalTexture": {"index": 1}
                    },
                    "KHR_materials_anisotropy": {
                        "anisotropyStrength": 0.8,
                        "anisotropyTexture": {"index": 4}
                    }
                }
            },
            {
                "name": "fabric",
                "doubleSided": true,
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": 5, "extensions": tiled},
                    "metallicFactor": 0.0
                },
                "normalTexture": {"index": 6, "extensions": {"KHR_texture_transform": {
                    "offset": [0.25, 0.0], "rotation": 0.5, "scale": [3.0, 3.0]
                }}},
                "occlusionTexture": {"index": 7, "extensions": {"KHR_texture_transform": {
                    "texCoord": 1
                }}},
                "extensions": {
                    "KHR_materials_sheen": {
                        "sheenColorFactor": [1.0, 1.0, 1.0],
                        "sheenColorTexture": {"index": 8, "extensions": tiled},
                        "sheenRoughnessFactor": 1.0,
                        "sheenRoughnessTexture": {"index": 8, "extensions": tiled}
                    }
                }
            }
        ],
        "samplers": [{"magFilter": 9729, "minFilter": 9987}],
        "textures": (0..9).map(|i| json!({"sampler": 0, "source": i})).collect::<Vec<_>>(),
        "images": images,
    });
    buffers.write(dir, "transformed", doc, files, glb)
}

/// Unindexed positions, flat normals and UVs of the triangles.
fn attributes(tris: &[Triangle]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut pos = Vec::with_capacity(tris.len() * 9);
    let mut nor = Vec::with_capacity(tris.len() * 9);
    let mut uv = Vec::with_capacity(tris.len() * 6);
    for t in tris {
        let n = (t.pos[1] - t.pos[0]).cross(t.pos[2] - t.pos[0]);
        let n = if n.length() > 0.0 {
            n.normalize()
        } else {
            DVec3::Z
        };
        for k in 0..3 {
            pos.extend(t.pos[k].to_array().map(|x| x as f32));
            nor.extend(n.to_array().map(|x| x as f32));
            uv.extend(t.uv[k].to_array().map(|x| x as f32));
        }
    }
    (pos, nor, uv)
}

fn bounds(xyz: &[f32]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in xyz.chunks_exact(3) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}
