//! A small glTF scene made on the fly, for the examples, the tests and CI: the demo's mesh
//! ([`crate::demo`]) with a base-colour, a normal and an occlusion-roughness-metallic map that
//! share its atlas.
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

/// The sample's three images (stored values): base colour RGBA, normal map RGB, ORM RGB.
pub fn sample_images(size: usize) -> [Image; 3] {
    let ex = crate::demo::example(size);
    let mut base = Image::new(size, size, 4);
    let mut normal = Image::new(size, size, 3);
    let mut orm = Image::new(size, size, 3);
    let tau = std::f32::consts::TAU;
    for y in 0..size {
        for x in 0..size {
            let (u, v) = crate::image::texel_centre(x, y, size, size);
            let (u, v) = (u as f32, v as f32);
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
    }
    [base, normal, orm]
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
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    for (p, part) in parts.iter().enumerate() {
        let (pos, nor, uv) = attributes(part);
        let first = accessors.len();
        for (data, ty, comps) in [(pos, "VEC3", 3), (nor, "VEC3", 3), (uv, "VEC2", 2)] {
            let offset = bin.len();
            for x in &data {
                bin.extend_from_slice(&x.to_le_bytes());
            }
            views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4, "target": 34962}));
            let mut acc = json!({
                "bufferView": views.len() - 1,
                "componentType": 5126,
                "count": data.len() / comps,
                "type": ty,
            });
            if comps == 3 && first == accessors.len() {
                let (lo, hi) = bounds(&data);
                acc["min"] = json!(lo);
                acc["max"] = json!(hi);
            }
            accessors.push(acc);
        }
        let mut attrs = json!({"POSITION": first, "NORMAL": first + 1, "TEXCOORD_0": first + 2});
        if p == 0 {
            attrs["TEXCOORD_1"] = json!(first + 2);
        }
        meshes.push(json!({"name": format!("part{p}"), "primitives": [{"attributes": attrs, "material": p}]}));
    }

    let fmt = |channels| StoredFormat {
        depth: BitDepth::U8,
        channels,
    };
    let [base, normal, orm] = sample_images(size);
    let pngs = [
        ("sample_basecolor.png", encode_png(&base, fmt(4))?),
        ("sample_normal.png", encode_png(&normal, fmt(3))?),
        ("sample_orm.png", encode_png(&orm, fmt(3))?),
    ];
    let mut images = Vec::new();
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for (name, data) in &pngs {
        if glb {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len()}));
            bin.extend_from_slice(data);
            images.push(json!({"name": name.trim_end_matches(".png"), "bufferView": views.len() - 1, "mimeType": "image/png"}));
        } else {
            images.push(json!({"uri": name}));
            files.push((dir.join(name), data.clone()));
        }
    }
    let mut buffer = json!({"byteLength": bin.len()});
    if !glb {
        buffer["uri"] = json!("sample.bin");
    }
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
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [buffer]
    });
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::output(dir, e))?;
    let c = super::document::Document {
        json: doc,
        bin: glb.then_some(bin.clone()),
    };
    let path = dir.join(if glb { "sample.glb" } else { "sample.gltf" });
    if glb {
        atomic_write(&path, &c.to_glb()?)?;
    } else {
        files.push((dir.join("sample.bin"), bin));
        for (p, d) in &files {
            atomic_write(p, d)?;
        }
        atomic_write(&path, &c.to_gltf_text()?)?;
    }
    Ok(path)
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
