//! Texture roles: what each texture of a glTF asset is for, read from its materials.
//!
//! The core slots set the processing (glTF 2.0 section 3.9): `baseColorTexture` and
//! `emissiveTexture` hold sRGB colour; `normalTexture` a tangent-space normal map (linear,
//! renormalised; its `scale` is a material factor and stays as it is);
//! `metallicRoughnessTexture` and `occlusionTexture` linear data. Textures of material
//! extensions (`KHR_materials_*`) are classified by their slot name: `...NormalTexture` is a
//! normal map, `...ColorTexture` and `diffuseTexture` colour, anything else data.

use serde_json::Value;

use crate::color::ColorSpace;

/// The slot a material reads a texture through.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Role {
    BaseColor,
    MetallicRoughness,
    Normal,
    Occlusion,
    Emissive,
    /// A material extension's colour texture (`sheenColorTexture`, `specularColorTexture`, ...).
    ExtensionColor,
    /// A material extension's normal map (`clearcoatNormalTexture`).
    ExtensionNormal,
    /// A material extension's data texture (`clearcoatTexture`, `transmissionTexture`, ...).
    ExtensionData,
}

/// How a role's texels are processed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// sRGB colour, filtered in linear light.
    Color,
    /// Linear data, filtered as stored.
    Data,
    /// A normal map: linear, renormalised.
    Normal,
}

impl Role {
    pub fn class(self) -> Class {
        match self {
            Role::BaseColor | Role::Emissive | Role::ExtensionColor => Class::Color,
            Role::Normal | Role::ExtensionNormal => Class::Normal,
            Role::MetallicRoughness | Role::Occlusion | Role::ExtensionData => Class::Data,
        }
    }

    pub fn color_space(self) -> ColorSpace {
        match self.class() {
            Class::Color => ColorSpace::Srgb,
            Class::Data | Class::Normal => ColorSpace::Linear,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Role::BaseColor => "baseColor",
            Role::MetallicRoughness => "metallicRoughness",
            Role::Normal => "normal",
            Role::Occlusion => "occlusion",
            Role::Emissive => "emissive",
            Role::ExtensionColor => "extension colour",
            Role::ExtensionNormal => "extension normal",
            Role::ExtensionData => "extension data",
        }
    }
}

/// One use of a texture by a material.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Use {
    pub material: usize,
    /// The JSON path of the slot inside the material, e.g. `normalTexture` or
    /// `extensions.KHR_materials_clearcoat.clearcoatNormalTexture`.
    pub slot: String,
    pub role: Role,
    /// The `TEXCOORD_n` set the texture info names.
    pub tex_coord: u64,
    /// The material's `alphaMode` is `MASK`: its `alphaCutoff` (default 0.5).
    pub alpha_cutoff: Option<f32>,
    /// The texture info has a `KHR_texture_transform`.
    pub transformed: bool,
}

/// Every use of every texture, indexed by texture, in material order and, within a material,
/// in the order baseColor, metallicRoughness, normal, occlusion, emissive, extensions.
pub fn uses(json: &Value) -> Vec<Vec<Use>> {
    let count = json["textures"].as_array().map_or(0, Vec::len);
    let mut out = vec![Vec::new(); count];
    let materials = json["materials"].as_array().cloned().unwrap_or_default();
    for (m, mat) in materials.iter().enumerate() {
        let cutoff = (mat["alphaMode"].as_str() == Some("MASK"))
            .then(|| mat["alphaCutoff"].as_f64().unwrap_or(0.5) as f32);
        let mut add = |info: &Value, slot: String, role: Role| {
            let Some(t) = info["index"].as_u64().map(|t| t as usize) else {
                return;
            };
            if t >= count {
                return;
            }
            out[t].push(Use {
                material: m,
                slot,
                role,
                tex_coord: info["texCoord"].as_u64().unwrap_or(0),
                alpha_cutoff: if role == Role::BaseColor {
                    cutoff
                } else {
                    None
                },
                transformed: info["extensions"]["KHR_texture_transform"].is_object(),
            });
        };
        let pbr = &mat["pbrMetallicRoughness"];
        add(
            &pbr["baseColorTexture"],
            "pbrMetallicRoughness.baseColorTexture".into(),
            Role::BaseColor,
        );
        add(
            &pbr["metallicRoughnessTexture"],
            "pbrMetallicRoughness.metallicRoughnessTexture".into(),
            Role::MetallicRoughness,
        );
        add(&mat["normalTexture"], "normalTexture".into(), Role::Normal);
        add(
            &mat["occlusionTexture"],
            "occlusionTexture".into(),
            Role::Occlusion,
        );
        add(
            &mat["emissiveTexture"],
            "emissiveTexture".into(),
            Role::Emissive,
        );
        if let Some(exts) = mat["extensions"].as_object() {
            for (ext, body) in exts {
                let Some(body) = body.as_object() else {
                    continue;
                };
                for (key, info) in body {
                    if key.ends_with("Texture") && info.is_object() {
                        add(info, format!("extensions.{ext}.{key}"), extension_role(key));
                    }
                }
            }
        }
    }
    out
}

fn extension_role(key: &str) -> Role {
    if key.ends_with("NormalTexture") {
        Role::ExtensionNormal
    } else if key.ends_with("ColorTexture") || key == "diffuseTexture" {
        Role::ExtensionColor
    } else {
        Role::ExtensionData
    }
}

/// The uses whose class differs from the first use's: a conflict, reported; the texture is
/// processed for its first role.
pub fn conflicts(uses: &[Use]) -> Vec<&Use> {
    match uses.first() {
        Some(first) => uses
            .iter()
            .filter(|u| u.role.class() != first.role.class())
            .collect(),
        None => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_from_materials() {
        let json: Value = serde_json::json!({
            "textures": [{"source": 0}, {"source": 1}, {"source": 2}],
            "materials": [
                {
                    "pbrMetallicRoughness": {
                        "baseColorTexture": {"index": 0},
                        "metallicRoughnessTexture": {"index": 2, "texCoord": 1}
                    },
                    "normalTexture": {"index": 1, "scale": 0.5},
                    "occlusionTexture": {"index": 2, "texCoord": 1},
                    "alphaMode": "MASK"
                },
                {
                    "emissiveTexture": {"index": 1},
                    "extensions": {"KHR_materials_clearcoat": {"clearcoatNormalTexture": {"index": 0}}}
                }
            ]
        });
        let u = uses(&json);
        assert_eq!(u[0][0].role, Role::BaseColor);
        assert_eq!(u[0][0].alpha_cutoff, Some(0.5));
        assert_eq!(u[0][1].role, Role::ExtensionNormal);
        assert_eq!(u[2].len(), 2);
        assert_eq!(u[2][0].tex_coord, 1);
        // ORM packing (metallicRoughness + occlusion) is no conflict; normal + emissive is.
        assert!(conflicts(&u[2]).is_empty());
        assert_eq!(conflicts(&u[1]).len(), 1);
        assert_eq!(conflicts(&u[0]).len(), 1);
    }
}
