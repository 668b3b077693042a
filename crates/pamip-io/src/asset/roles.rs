//! Texture roles: what each texture of a glTF asset is for, read from its materials.
//!
//! Every slot of the glTF 2.0 core (section 3.9) and of the ratified material extensions
//! (`KHR_materials_*`) is a row of [`ROLES`]: the channels it reads, as its specification
//! says, and how those channels are processed ([`Class`]):
//!
//! | class | channels | filtered |
//! | --- | --- | --- |
//! | [`Class::Color`] | R, G, B sRGB; A linear | in linear light |
//! | [`Class::Data`] | linear | as stored |
//! | [`Class::Normal`] | R, G, B a unit vector; A linear | as stored, RGB renormalised |
//! | [`Class::Direction`] | R, G a unit 2-D vector; B, A linear | as stored, RG renormalised |
//!
//! Slots of other extensions are classified by name: `...NormalTexture` is a normal map,
//! `...ColorTexture` and `diffuseTexture` colour, anything else data. A texture read through
//! several slots is processed the one way that gives every slot the channels it reads as it
//! needs them ([`processing`]): a sheen colour (RGB, sRGB) and a sheen roughness (A) packed in
//! one image are colour, an occlusion (R) and a metallic-roughness (G, B) map data. When no
//! one way serves every slot (occlusion and base colour in one image), the texture is
//! processed for its first use and the others are reported as conflicts.

use serde_json::Value;

use crate::color::ColorSpace;
use crate::mesh::gltf::{texture_infos, TextureTransform};

/// The slot a material reads a texture through.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Role {
    BaseColor,
    MetallicRoughness,
    Normal,
    Occlusion,
    Emissive,
    /// `KHR_materials_clearcoat`.
    Clearcoat,
    ClearcoatRoughness,
    ClearcoatNormal,
    /// `KHR_materials_sheen`.
    SheenColor,
    SheenRoughness,
    /// `KHR_materials_specular`.
    Specular,
    SpecularColor,
    /// `KHR_materials_transmission`.
    Transmission,
    /// `KHR_materials_volume`.
    Thickness,
    /// `KHR_materials_iridescence`.
    Iridescence,
    IridescenceThickness,
    /// `KHR_materials_anisotropy`.
    Anisotropy,
    /// `KHR_materials_diffuse_transmission`.
    DiffuseTransmission,
    DiffuseTransmissionColor,
    /// `KHR_materials_pbrSpecularGlossiness` (archived).
    Diffuse,
    SpecularGlossiness,
    /// Another extension's colour texture (`...ColorTexture`, `diffuseTexture`).
    ExtensionColor,
    /// Another extension's normal map (`...NormalTexture`).
    ExtensionNormal,
    /// Another extension's texture of any other name.
    ExtensionData,
}

/// How a texture's texels are processed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// R, G, B sRGB colour, filtered in linear light; A linear.
    Color,
    /// Linear data, filtered as stored.
    Data,
    /// A normal map: R, G, B a unit vector, filtered as stored and renormalised; A linear.
    Normal,
    /// A direction map (`KHR_materials_anisotropy`): R, G a unit 2-D vector, filtered as
    /// stored and renormalised; B, A linear.
    Direction,
}

/// What a class does to one channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Treatment {
    Srgb,
    Linear,
    Vector3,
    Vector2,
}

impl Class {
    fn treats(self, channel: usize) -> Treatment {
        match (self, channel) {
            (Class::Color, 0..=2) => Treatment::Srgb,
            (Class::Normal, 0..=2) => Treatment::Vector3,
            (Class::Direction, 0..=1) => Treatment::Vector2,
            _ => Treatment::Linear,
        }
    }

    pub fn color_space(self) -> ColorSpace {
        match self {
            Class::Color => ColorSpace::Srgb,
            Class::Data | Class::Normal | Class::Direction => ColorSpace::Linear,
        }
    }
}

/// Channel masks.
const R: u8 = 1;
const G: u8 = 2;
const B: u8 = 4;
const A: u8 = 8;
const RGB: u8 = R | G | B;
const RGBA: u8 = RGB | A;

/// One row of [`ROLES`]: a slot, its class and the channels it reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoleSpec {
    pub role: Role,
    /// The slot's path inside a material (as [`crate::mesh::gltf::TextureInfo::slot`]).
    pub slot: &'static str,
    pub class: Class,
    /// The channels it reads, as its specification states them.
    pub reads: &'static str,
    channels: u8,
}

const fn row(
    role: Role,
    slot: &'static str,
    class: Class,
    reads: &'static str,
    channels: u8,
) -> RoleSpec {
    RoleSpec {
        role,
        slot,
        class,
        reads,
        channels,
    }
}

/// Every slot pamip knows, from the glTF 2.0 specification and the ratified
/// `KHR_materials_*` extensions (and the archived `KHR_materials_pbrSpecularGlossiness`).
#[rustfmt::skip]
pub const ROLES: &[RoleSpec] = &[
    row(Role::BaseColor, "pbrMetallicRoughness.baseColorTexture", Class::Color, "RGB colour + A alpha", RGBA),
    row(Role::MetallicRoughness, "pbrMetallicRoughness.metallicRoughnessTexture", Class::Data, "G roughness + B metalness", G | B),
    row(Role::Normal, "normalTexture", Class::Normal, "RGB normal", RGB),
    row(Role::Occlusion, "occlusionTexture", Class::Data, "R occlusion", R),
    row(Role::Emissive, "emissiveTexture", Class::Color, "RGB colour", RGB),
    row(Role::Clearcoat, "extensions.KHR_materials_clearcoat.clearcoatTexture", Class::Data, "R clearcoat", R),
    row(Role::ClearcoatRoughness, "extensions.KHR_materials_clearcoat.clearcoatRoughnessTexture", Class::Data, "G clearcoat roughness", G),
    row(Role::ClearcoatNormal, "extensions.KHR_materials_clearcoat.clearcoatNormalTexture", Class::Normal, "RGB normal", RGB),
    row(Role::SheenColor, "extensions.KHR_materials_sheen.sheenColorTexture", Class::Color, "RGB colour", RGB),
    row(Role::SheenRoughness, "extensions.KHR_materials_sheen.sheenRoughnessTexture", Class::Data, "A sheen roughness", A),
    row(Role::Specular, "extensions.KHR_materials_specular.specularTexture", Class::Data, "A specular", A),
    row(Role::SpecularColor, "extensions.KHR_materials_specular.specularColorTexture", Class::Color, "RGB colour", RGB),
    row(Role::Transmission, "extensions.KHR_materials_transmission.transmissionTexture", Class::Data, "R transmission", R),
    row(Role::Thickness, "extensions.KHR_materials_volume.thicknessTexture", Class::Data, "G thickness", G),
    row(Role::Iridescence, "extensions.KHR_materials_iridescence.iridescenceTexture", Class::Data, "R iridescence", R),
    row(Role::IridescenceThickness, "extensions.KHR_materials_iridescence.iridescenceThicknessTexture", Class::Data, "G iridescence thickness", G),
    row(Role::Anisotropy, "extensions.KHR_materials_anisotropy.anisotropyTexture", Class::Direction, "RG direction + B strength", RGB),
    row(Role::DiffuseTransmission, "extensions.KHR_materials_diffuse_transmission.diffuseTransmissionTexture", Class::Data, "A diffuse transmission", A),
    row(Role::DiffuseTransmissionColor, "extensions.KHR_materials_diffuse_transmission.diffuseTransmissionColorTexture", Class::Color, "RGB colour", RGB),
    row(Role::Diffuse, "extensions.KHR_materials_pbrSpecularGlossiness.diffuseTexture", Class::Color, "RGB colour + A alpha", RGBA),
    row(Role::SpecularGlossiness, "extensions.KHR_materials_pbrSpecularGlossiness.specularGlossinessTexture", Class::Color, "RGB specular colour + A glossiness", RGBA),
];

const EXTENSION_COLOR: RoleSpec = row(
    Role::ExtensionColor,
    "",
    Class::Color,
    "RGBA (unknown slot)",
    RGBA,
);
const EXTENSION_NORMAL: RoleSpec = row(
    Role::ExtensionNormal,
    "",
    Class::Normal,
    "RGB normal (unknown slot)",
    RGB,
);
const EXTENSION_DATA: RoleSpec = row(
    Role::ExtensionData,
    "",
    Class::Data,
    "RGBA (unknown slot)",
    RGBA,
);

impl Role {
    /// Its row of [`ROLES`] (for the roles of unknown slots, a row of their own).
    pub fn spec(self) -> &'static RoleSpec {
        match self {
            Role::ExtensionColor => &EXTENSION_COLOR,
            Role::ExtensionNormal => &EXTENSION_NORMAL,
            Role::ExtensionData => &EXTENSION_DATA,
            r => ROLES
                .iter()
                .find(|s| s.role == r)
                .expect("every known role has a row"),
        }
    }

    pub fn class(self) -> Class {
        self.spec().class
    }

    pub fn color_space(self) -> ColorSpace {
        self.class().color_space()
    }

    /// The channels it reads, as its specification states them (`R occlusion`, ...).
    pub fn reads(self) -> &'static str {
        self.spec().reads
    }

    /// Its name in reports: the slot's name without `Texture` (`baseColor`,
    /// `clearcoatRoughness`, ...), or `extension colour`, `extension normal`, `extension data`.
    pub fn name(self) -> &'static str {
        match self {
            Role::BaseColor => "baseColor",
            Role::MetallicRoughness => "metallicRoughness",
            Role::Normal => "normal",
            Role::Occlusion => "occlusion",
            Role::Emissive => "emissive",
            Role::Clearcoat => "clearcoat",
            Role::ClearcoatRoughness => "clearcoatRoughness",
            Role::ClearcoatNormal => "clearcoatNormal",
            Role::SheenColor => "sheenColor",
            Role::SheenRoughness => "sheenRoughness",
            Role::Specular => "specular",
            Role::SpecularColor => "specularColor",
            Role::Transmission => "transmission",
            Role::Thickness => "thickness",
            Role::Iridescence => "iridescence",
            Role::IridescenceThickness => "iridescenceThickness",
            Role::Anisotropy => "anisotropy",
            Role::DiffuseTransmission => "diffuseTransmission",
            Role::DiffuseTransmissionColor => "diffuseTransmissionColor",
            Role::Diffuse => "diffuse",
            Role::SpecularGlossiness => "specularGlossiness",
            Role::ExtensionColor => "extension colour",
            Role::ExtensionNormal => "extension normal",
            Role::ExtensionData => "extension data",
        }
    }

    /// Whether `class` gives every channel this role reads the treatment the role needs.
    fn served_by(self, class: Class) -> bool {
        let spec = self.spec();
        (0..4)
            .filter(|c| spec.channels & (1 << c) != 0)
            .all(|c| class.treats(c) == spec.class.treats(c))
    }

    /// The role of a slot path ([`ROLES`], else by the slot's name).
    fn of_slot(slot: &str) -> Role {
        if let Some(s) = ROLES.iter().find(|s| s.slot == slot) {
            return s.role;
        }
        let key = slot.rsplit('.').next().unwrap_or(slot);
        if key.ends_with("NormalTexture") {
            Role::ExtensionNormal
        } else if key.ends_with("ColorTexture") || key == "diffuseTexture" {
            Role::ExtensionColor
        } else {
            Role::ExtensionData
        }
    }
}

/// One use of a texture by a material.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Use {
    /// The texture (index into `textures`).
    pub texture: usize,
    pub material: usize,
    /// The JSON path of the slot inside the material, e.g. `normalTexture` or
    /// `extensions.KHR_materials_clearcoat.clearcoatNormalTexture`.
    pub slot: String,
    pub role: Role,
    /// The channels the slot reads ([`Role::reads`]).
    pub reads: &'static str,
    /// The `TEXCOORD_n` set it reads (a `KHR_texture_transform`'s `texCoord` overrides the
    /// texture info's).
    pub tex_coord: u64,
    /// Its `KHR_texture_transform`, applied to the UVs before the surface is measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transform: Option<TextureTransform>,
    /// The material's `alphaMode` is `MASK`: its `alphaCutoff` (default 0.5).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_cutoff: Option<f32>,
}

/// Every use of every texture, indexed by texture, in material order and, within a material,
/// in the order of [`texture_infos`] (baseColor, metallicRoughness, normal, occlusion,
/// emissive, extensions). A malformed texture info is an error naming its slot.
pub fn uses(json: &Value) -> Result<Vec<Vec<Use>>, String> {
    let count = json["textures"].as_array().map_or(0, Vec::len);
    let mut out = vec![Vec::new(); count];
    for info in texture_infos(json)? {
        let mat = &json["materials"][info.material];
        let role = Role::of_slot(&info.slot);
        let cutoff = (mat["alphaMode"].as_str() == Some("MASK"))
            .then(|| mat["alphaCutoff"].as_f64().unwrap_or(0.5) as f32);
        out[info.texture].push(Use {
            texture: info.texture,
            material: info.material,
            role,
            reads: role.reads(),
            tex_coord: u64::from(info.tex_coord),
            transform: info.transform,
            alpha_cutoff: cutoff.filter(|_| role == Role::BaseColor),
            slot: info.slot,
        });
    }
    Ok(out)
}

/// How a texture read by `uses` is processed.
#[derive(Clone, Debug, PartialEq)]
pub struct Processing<'a> {
    pub class: Class,
    /// The first use of that class: what the texture is reported as processed for.
    pub role: Role,
    /// The uses that class does not serve (reported; the texture is processed for `role`).
    pub conflicts: Vec<&'a Use>,
    /// Every use reads the red channel alone (a one-channel image may then be BC4).
    pub red_only: bool,
}

/// The one way to process a texture that serves every use: the first of the uses' classes
/// (in use order) that gives each use the channels it reads as it needs them; when none does,
/// the first use's class, the uses it does not serve being the conflicts. `None` without uses.
pub fn processing(uses: &[Use]) -> Option<Processing<'_>> {
    let first = uses.first()?;
    let class = uses
        .iter()
        .map(|u| u.role.class())
        .find(|&c| uses.iter().all(|u| u.role.served_by(c)))
        .unwrap_or(first.role.class());
    let role = uses
        .iter()
        .find(|u| u.role.class() == class)
        .map_or(first.role, |u| u.role);
    Some(Processing {
        class,
        role,
        conflicts: uses.iter().filter(|u| !u.role.served_by(class)).collect(),
        red_only: uses.iter().all(|u| u.role.spec().channels == R),
    })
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
        let u = uses(&json).unwrap();
        assert_eq!(u[0][0].role, Role::BaseColor);
        assert_eq!(u[0][0].alpha_cutoff, Some(0.5));
        assert_eq!(u[0][1].role, Role::ClearcoatNormal);
        assert_eq!(u[2].len(), 2);
        assert_eq!(u[2][0].tex_coord, 1);
        // ORM packing (metallicRoughness + occlusion) is no conflict; normal + emissive is.
        let p = |t: usize| processing(&u[t]).unwrap();
        assert!(p(2).conflicts.is_empty());
        assert_eq!(p(2).class, Class::Data);
        assert_eq!(p(1).conflicts.len(), 1);
        assert_eq!(p(0).conflicts.len(), 1);
        assert_eq!(p(0).role, Role::BaseColor);
    }

    #[test]
    fn packed_slots_share_one_processing() {
        let use_of = |role: Role| Use {
            texture: 0,
            material: 0,
            slot: role.spec().slot.into(),
            role,
            reads: role.reads(),
            tex_coord: 0,
            transform: None,
            alpha_cutoff: None,
        };
        let p = |roles: &[Role]| {
            let us: Vec<Use> = roles.iter().map(|&r| use_of(r)).collect();
            let p = processing(&us).unwrap();
            (p.class, p.role, p.conflicts.len(), p.red_only)
        };
        // Sheen roughness (A) first, then sheen colour (RGB): colour serves both.
        assert_eq!(
            p(&[Role::SheenRoughness, Role::SheenColor]),
            (Class::Color, Role::SheenColor, 0, false)
        );
        assert_eq!(p(&[Role::Specular, Role::SpecularColor]).0, Class::Color);
        assert_eq!(
            p(&[Role::DiffuseTransmission, Role::DiffuseTransmissionColor]).2,
            0
        );
        assert_eq!(
            p(&[Role::Clearcoat, Role::ClearcoatRoughness]),
            (Class::Data, Role::Clearcoat, 0, false)
        );
        assert_eq!(
            p(&[Role::Transmission, Role::Iridescence]),
            (Class::Data, Role::Transmission, 0, true)
        );
        // Occlusion (R linear) with a normal map (R a vector component): a conflict.
        assert_eq!(
            p(&[Role::Occlusion, Role::ClearcoatNormal]),
            (Class::Data, Role::Occlusion, 1, false)
        );
        // An anisotropy map's RG are a direction: not served by data or colour.
        assert_eq!(p(&[Role::Anisotropy, Role::Thickness]).2, 1);
        for s in ROLES {
            assert!(s.role.served_by(s.class), "{:?}", s.role);
            assert_eq!(Role::of_slot(s.slot), s.role);
        }
        assert_eq!(
            Role::of_slot("extensions.EXT_x.fooNormalTexture"),
            Role::ExtensionNormal
        );
    }
}
