//! glTF assets the tests make (triangle primitives with data-URI buffers and images) and what
//! they read back from `pamip gltf`'s outputs (JSON, DDS levels, a box-filtered level 1).

use std::path::Path;

use glam::DVec2;
use pamip::asset::{GltfOptions, GltfReport};
use pamip::color::{linear_to_srgb, srgb_to_linear};
use pamip::texture::{BitDepth, StoredFormat};
use pamip::Triangle;
use serde_json::{json, Value};

use super::inputs::data_uri;

/// `pamip gltf`'s library call with the default limits and no progress.
pub fn run_gltf(input: &Path, output: &Path, opts: &GltfOptions) -> pamip::Result<GltfReport> {
    let limits = pamip::limits::Limits::default();
    pamip::asset::process_gltf(input, output, opts, &limits, &mut |_, _, _| {})
}

/// The JSON of a `.gltf` or `.glb` file.
pub fn json_of(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    pamip::asset::document::read(path, &bytes).unwrap().json
}

/// The levels of an uncompressed RGBA8 DDS file, as `(w, h, texels)`.
pub fn dds_levels(bytes: &[u8]) -> Vec<(usize, usize, Vec<u8>)> {
    let u = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[..4], b"DDS ");
    assert!(matches!(u(128), 28 | 29), "RGBA8 DDS expected");
    let (h, w, n) = (u(12), u(16), u(28));
    let mut at = 148;
    (0..n)
        .map(|l| {
            let (lw, lh) = ((w >> l).max(1), (h >> l).max(1));
            let d = bytes[at..at + lw * lh * 4].to_vec();
            at += lw * lh * 4;
            (lw, lh, d)
        })
        .collect()
}

/// The DDS file of texture `t` (`MSFT_texture_dds`) in a `.gltf` output.
pub fn dds_file_of(out: &Path, t: usize) -> Vec<u8> {
    let json = json_of(out);
    let img = json["textures"][t]["extensions"]["MSFT_texture_dds"]["source"]
        .as_u64()
        .unwrap();
    let uri = json["images"][img as usize]["uri"].as_str().unwrap();
    std::fs::read(out.parent().unwrap().join(uri)).unwrap()
}

/// The DDS levels of texture `t` in a `.gltf` output.
pub fn dds_of(out: &Path, t: usize) -> Vec<(usize, usize, Vec<u8>)> {
    dds_levels(&dds_file_of(out, t))
}

/// Whether the DDS file of texture `t` holds sRGB texels (`R8G8B8A8_UNORM_SRGB`).
pub fn dds_is_srgb(out: &Path, t: usize) -> bool {
    let bytes = dds_file_of(out, t);
    u32::from_le_bytes(bytes[128..132].try_into().unwrap()) == 29
}

/// Level 1 of a 2x box filter of RGBA8 texels `src` (w x h), in linear light (`srgb`) or on
/// the stored values; alpha always on stored values.
pub fn box_level1(src: &[u8], w: usize, h: usize, srgb: bool) -> Vec<u8> {
    let mut out = Vec::new();
    for y in 0..h / 2 {
        for x in 0..w / 2 {
            for k in 0..4 {
                let mut s = 0.0;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let v = src[((2 * y + dy) * w + 2 * x + dx) * 4 + k] as f32 / 255.0;
                    s += if srgb && k < 3 { srgb_to_linear(v) } else { v };
                }
                let m = s / 4.0;
                let m = if srgb && k < 3 { linear_to_srgb(m) } else { m };
                out.push((m * 255.0).round() as u8);
            }
        }
    }
    out
}

/// An 8-bit PNG of `img` (values in [0, 1]).
pub fn png_of(img: &pamip::Image) -> Vec<u8> {
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels: img.channels,
    };
    pamip::write::encode_png(img, format).unwrap()
}

/// One triangle primitive of [`asset`]: its triangles (positions as placed, `TEXCOORD_0`), an
/// optional `TEXCOORD_1` per triangle, and its material.
pub struct Prim {
    pub tris: Vec<Triangle>,
    pub uv1: Option<Vec<[DVec2; 3]>>,
    pub material: usize,
}

impl Prim {
    pub fn new(tris: Vec<Triangle>, material: usize) -> Prim {
        Prim {
            tris,
            uv1: None,
            material,
        }
    }
}

/// A glTF document with one mesh of `prims` (unindexed, f32 positions and UVs, one buffer as
/// a data URI) placed once, and `rest`'s members (`materials`, `textures`, `images`,
/// `samplers`, `extensionsRequired`, ...).
pub fn asset(prims: &[Prim], rest: Value) -> Value {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut primitives = Vec::new();
    let mut push = |data: Vec<f32>, ty: &str, comps: usize| {
        let offset = bin.len();
        bin.extend(data.iter().flat_map(|x| x.to_le_bytes()));
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        let mut acc = json!({"bufferView": views.len() - 1, "componentType": 5126,
            "count": data.len() / comps, "type": ty});
        if comps == 3 {
            let lo: Vec<f32> = (0..3)
                .map(|k| {
                    data.iter()
                        .skip(k)
                        .step_by(3)
                        .copied()
                        .fold(f32::INFINITY, f32::min)
                })
                .collect();
            let hi: Vec<f32> = (0..3)
                .map(|k| {
                    data.iter()
                        .skip(k)
                        .step_by(3)
                        .copied()
                        .fold(f32::NEG_INFINITY, f32::max)
                })
                .collect();
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        accessors.push(acc);
        accessors.len() - 1
    };
    for p in prims {
        let pos: Vec<f32> = p
            .tris
            .iter()
            .flat_map(|t| t.pos.iter().flat_map(|v| v.to_array().map(|x| x as f32)))
            .collect();
        let uv0: Vec<f32> = p
            .tris
            .iter()
            .flat_map(|t| t.uv.iter().flat_map(|v| v.to_array().map(|x| x as f32)))
            .collect();
        let mut attrs =
            json!({"POSITION": push(pos, "VEC3", 3), "TEXCOORD_0": push(uv0, "VEC2", 2)});
        if let Some(uv1) = &p.uv1 {
            let uv1: Vec<f32> = uv1
                .iter()
                .flat_map(|t| t.iter().flat_map(|v| v.to_array().map(|x| x as f32)))
                .collect();
            attrs["TEXCOORD_1"] = json!(push(uv1, "VEC2", 2));
        }
        primitives.push(json!({"attributes": attrs, "material": p.material}));
    }
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": primitives}],
        "buffers": [{"byteLength": bin.len(), "uri": data_uri("application/octet-stream", &bin)}],
        "bufferViews": views,
        "accessors": accessors,
    });
    for (k, v) in rest.as_object().unwrap() {
        doc[k] = v.clone();
    }
    doc
}

/// `images` with each PNG as a data URI.
pub fn images(pngs: &[Vec<u8>]) -> Value {
    Value::Array(
        pngs.iter()
            .map(|p| json!({"uri": data_uri("image/png", p)}))
            .collect(),
    )
}

/// Writes `doc` as `dir/name` (a `.gltf`).
pub fn write(dir: &Path, name: &str, doc: &Value) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_vec(doc).unwrap()).unwrap();
    p
}
