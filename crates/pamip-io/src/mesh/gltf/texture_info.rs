//! Where the materials of a glTF asset read their textures: every `textureInfo` (glTF 2.0
//! section 5.33) of every material, in the core slots and in the slots of material extensions
//! (`KHR_materials_*` and any other extension whose key ends in `Texture`), with the UV set it
//! reads and its `KHR_texture_transform` (docs/design.md section 2, "Texture transforms").
//!
//! The `gltf` crate parses neither the material extensions' textures nor (without a feature)
//! `KHR_texture_transform`: both are read from the document's JSON here, and checked, since
//! the crate's validation does not see them.

use glam::DVec2;
use serde_json::Value;

/// The extension that transforms a texture info's UVs.
pub const KHR_TEXTURE_TRANSFORM: &str = "KHR_texture_transform";

/// A `KHR_texture_transform`: the affine map `uv' = T R S uv` applied to the UVs of one
/// texture info before the texture is sampled.
///
/// With `c = cos(rotation)`, `s = sin(rotation)`:
///
/// ```text
/// u' =  c (scale_u u) + s (scale_v v) + offset_u
/// v' = -s (scale_u u) + c (scale_v v) + offset_v
/// ```
///
/// `R` is the transpose of the extension's GLSL listing read as column-major (the listing's
/// known error, KhronosGroup/glTF issue 1563): this is the matrix of the extension's own
/// example (rotation pi/2, scale 0.5, offset (0, 1) maps the unit square onto the lower left
/// quadrant of the image), of its TextureTransformTest sample model and of the Khronos
/// implementations (Blender, Babylon.js, three.js). In glTF's UV space, where `v` grows
/// downwards, it turns the UVs counter-clockwise as the image is seen.
///
/// ```
/// use glam::DVec2;
/// use pamip_io::mesh::gltf::TextureTransform;
/// let t = TextureTransform { offset: [0.0, 1.0], rotation: std::f64::consts::FRAC_PI_2, scale: [0.5, 0.5] };
/// let near = |a: DVec2, b: DVec2| (a - b).length() < 1e-12;
/// assert!(near(t.apply(DVec2::new(1.0, 0.0)), DVec2::new(0.0, 0.5)));
/// assert!(near(t.apply(DVec2::new(1.0, 1.0)), DVec2::new(0.5, 0.5)));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TextureTransform {
    pub offset: [f64; 2],
    /// Radians.
    pub rotation: f64,
    pub scale: [f64; 2],
}

impl Default for TextureTransform {
    fn default() -> Self {
        TextureTransform {
            offset: [0.0, 0.0],
            rotation: 0.0,
            scale: [1.0, 1.0],
        }
    }
}

impl TextureTransform {
    /// `T R S uv` (see the type's docs). A sine or cosine within `1e-12` of 0 or 1 in
    /// magnitude is taken as exact: a quarter turn written as the double nearest `pi/2` (whose
    /// cosine is `6e-17`) then maps UVs on texel edges onto texel edges, as the author meant,
    /// instead of `1e-17` past them.
    pub fn apply(&self, uv: DVec2) -> DVec2 {
        let (u, v) = (uv.x * self.scale[0], uv.y * self.scale[1]);
        let snap = |x: f64| {
            if x.abs() < 1e-12 {
                0.0
            } else if (x.abs() - 1.0).abs() < 1e-12 {
                x.signum()
            } else {
                x
            }
        };
        let (s, c) = self.rotation.sin_cos();
        let (s, c) = (snap(s), snap(c));
        DVec2::new(
            c * u + s * v + self.offset[0],
            -s * u + c * v + self.offset[1],
        )
    }

    pub fn is_identity(&self) -> bool {
        *self == TextureTransform::default()
    }
}

/// One texture info of a material: a slot through which it samples a texture.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TextureInfo {
    pub material: usize,
    /// The slot's JSON path inside the material, e.g. `normalTexture` or
    /// `extensions.KHR_materials_clearcoat.clearcoatNormalTexture`.
    pub slot: String,
    /// The texture (index into `textures`).
    pub texture: usize,
    /// The `TEXCOORD_n` it reads: the transform's `texCoord` when it has one (the extension
    /// overrides the texture info's), else the texture info's (default 0).
    pub tex_coord: u32,
    /// Its `KHR_texture_transform`, when it has one that is not the identity.
    pub transform: Option<TextureTransform>,
}

impl TextureInfo {
    /// How this slot maps the surface onto the texture: the UV set and the transform.
    pub fn mapping(&self) -> (u32, Option<TextureTransform>) {
        (self.tex_coord, self.transform)
    }
}

/// Every texture info of every material of `json` (a glTF document), in material order and,
/// within a material, `pbrMetallicRoughness.baseColorTexture`, `.metallicRoughnessTexture`,
/// `normalTexture`, `occlusionTexture`, `emissiveTexture`, then the extensions' slots (by
/// extension name, then slot name). An extension's member counts as a texture info when its
/// key ends in `Texture` and its value is an object with an `index`.
///
/// A texture index out of range, a `texCoord` that is not a small non-negative integer or a
/// malformed `KHR_texture_transform` is an error (the message names the slot).
pub fn texture_infos(json: &Value) -> Result<Vec<TextureInfo>, String> {
    let count = json["textures"].as_array().map_or(0, Vec::len);
    let mut out = Vec::new();
    let Some(materials) = json["materials"].as_array() else {
        return Ok(out);
    };
    for (m, mat) in materials.iter().enumerate() {
        let mut slots: Vec<(String, &Value)> = [
            "pbrMetallicRoughness.baseColorTexture",
            "pbrMetallicRoughness.metallicRoughnessTexture",
            "normalTexture",
            "occlusionTexture",
            "emissiveTexture",
        ]
        .into_iter()
        .map(|path| (path.to_string(), lookup(mat, path)))
        .collect();
        if let Some(exts) = mat["extensions"].as_object() {
            for (ext, body) in exts {
                for (key, info) in body.as_object().into_iter().flatten() {
                    if key.ends_with("Texture") && info.get("index").is_some() {
                        slots.push((format!("extensions.{ext}.{key}"), info));
                    }
                }
            }
        }
        for (slot, info) in slots {
            if info.is_null() {
                continue;
            }
            let at = format!("materials[{m}].{slot}");
            let texture =
                index(&info["index"], count).map_err(|e| format!("{at}: texture index {e}"))?;
            let mut tex_coord = set(&info["texCoord"]).map_err(|e| format!("{at}: {e}"))?;
            let ext = &info["extensions"][KHR_TEXTURE_TRANSFORM];
            let transform = if ext.is_null() {
                None
            } else {
                let (t, over) = transform(ext).map_err(|e| format!("{at}: {e}"))?;
                if let Some(n) = over {
                    tex_coord = n;
                }
                Some(t).filter(|t| !t.is_identity())
            };
            out.push(TextureInfo {
                material: m,
                slot,
                texture,
                tex_coord,
                transform,
            });
        }
    }
    Ok(out)
}

/// `value` at a dotted `path`.
fn lookup<'a>(value: &'a Value, path: &str) -> &'a Value {
    path.split('.').fold(value, |v, k| &v[k])
}

fn index(v: &Value, count: usize) -> Result<usize, String> {
    match v.as_u64() {
        Some(i) if (i as usize) < count => Ok(i as usize),
        _ => Err(format!(
            "{v} is not one of the file's {count} textures (0 to {})",
            count as i64 - 1
        )),
    }
}

/// A `texCoord`: absent (0) or a non-negative integer below 2^31.
fn set(v: &Value) -> Result<u32, String> {
    if v.is_null() {
        return Ok(0);
    }
    v.as_u64()
        .filter(|&n| n < 1 << 31)
        .map(|n| n as u32)
        .ok_or_else(|| format!("texCoord {v} is not a non-negative integer"))
}

/// A `KHR_texture_transform` object and its `texCoord` override.
fn transform(ext: &Value) -> Result<(TextureTransform, Option<u32>), String> {
    let fail = |m: String| format!("{KHR_TEXTURE_TRANSFORM} {m}");
    if !ext.is_object() {
        return Err(fail(format!("is {ext}, not an object")));
    }
    let mut t = TextureTransform::default();
    let pair = |key: &str, default: [f64; 2]| -> Result<[f64; 2], String> {
        let v = &ext[key];
        if v.is_null() {
            return Ok(default);
        }
        match v
            .as_array()
            .map(|a| a.iter().map(Value::as_f64).collect::<Vec<_>>())
        {
            Some(a) if a.len() == 2 && a.iter().all(Option::is_some) => {
                Ok([a[0].unwrap_or(0.0), a[1].unwrap_or(0.0)])
            }
            _ => Err(fail(format!("{key} {v} is not an array of two numbers"))),
        }
    };
    t.offset = pair("offset", t.offset)?;
    t.scale = pair("scale", t.scale)?;
    let r = &ext["rotation"];
    if !r.is_null() {
        t.rotation = r
            .as_f64()
            .ok_or_else(|| fail(format!("rotation {r} is not a number")))?;
    }
    let over = &ext["texCoord"];
    let over = if over.is_null() {
        None
    } else {
        Some(set(over).map_err(fail)?)
    };
    Ok((t, over))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn infos_of_core_and_extension_slots_with_transforms() {
        let doc = json!({
            "textures": [{"source": 0}, {"source": 0}],
            "materials": [{
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1,
                    "extensions": {"KHR_texture_transform": {"scale": [3, 3], "texCoord": 2}}}},
                "extensions": {"KHR_materials_clearcoat": {
                    "clearcoatFactor": 1, "clearcoatTexture": {"index": 1}}}
            }]
        });
        let infos = texture_infos(&doc).unwrap();
        assert_eq!(infos.len(), 2);
        assert_eq!(infos[0].tex_coord, 2, "the transform's texCoord overrides");
        assert_eq!(infos[0].transform.unwrap().scale, [3.0, 3.0]);
        assert_eq!(
            infos[1].slot,
            "extensions.KHR_materials_clearcoat.clearcoatTexture"
        );
        assert_eq!(infos[1].transform, None);
        for (bad, says) in [
            (
                json!({"offset": [1]}),
                "offset [1] is not an array of two numbers",
            ),
            (json!({"rotation": "x"}), "rotation \"x\" is not a number"),
            (
                json!({"texCoord": -1}),
                "texCoord -1 is not a non-negative integer",
            ),
            (json!(3), "is 3, not an object"),
        ] {
            let mut d = doc.clone();
            d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]
                ["KHR_texture_transform"] = bad;
            let e = texture_infos(&d).unwrap_err();
            assert!(e.contains(says), "{e}");
            assert!(e.starts_with("materials[0].pbrMetallicRoughness.baseColorTexture: "));
        }
        let mut d = doc.clone();
        d["materials"][0]["extensions"]["KHR_materials_clearcoat"]["clearcoatTexture"]["index"] =
            json!(7);
        let e = texture_infos(&d).unwrap_err();
        assert!(
            e.contains("texture index 7 is not one of the file's 2 textures"),
            "{e}"
        );
    }
}
