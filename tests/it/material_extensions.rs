//! Every texture of the ratified material extensions processed as its role needs (issue 21):
//! per slot, on a hand-made asset that uses one noise image through that slot alone, its
//! colour space (the DDS format and level 1 against a box filter in linear light or on the
//! stored values), its treatment (normal and direction vectors renormalised) and the channels
//! the report says it reads, as the Khronos specifications state them.

use pamip::asset::roles::Class;
use pamip::asset::GltfOptions;
use pamip::encode::Codec;
use pamip::Method;
use serde_json::{json, Value};

use crate::common;
use common::gltf::{asset, box_level1, dds_is_srgb, dds_of, images, png_of, run_gltf, write, Prim};

const SIZE: usize = 32;

/// The RGBA noise image every slot reads here, as stored 8-bit texels.
fn noise() -> (Vec<u8>, Vec<u8>) {
    let img = common::noise(SIZE, SIZE, 4, 7);
    (png_of(&img), pamip::encode::to_rgba8(&img))
}

/// What one run made: the report's image, the warnings, the chain's levels and whether they
/// are stored as sRGB.
struct Made {
    image: pamip::asset::ImageReport,
    warnings: Vec<String>,
    levels: Vec<(usize, usize, Vec<u8>)>,
    srgb: bool,
}

/// Runs `pamip gltf` (box, uncompressed DDS) on an asset whose only material reads texture 0
/// through `material`.
fn run(material: Value) -> Made {
    let dir = tempfile::tempdir().unwrap();
    let (png, _) = noise();
    let doc = asset(
        &[Prim::new(common::atlas().triangles, 0)],
        json!({"materials": [material], "textures": [{"source": 0}], "images": images(&[png])}),
    );
    let input = write(dir.path(), "a.gltf", &doc);
    let out = dir.path().join("o/a.gltf");
    let opts = GltfOptions {
        method: Method::Box,
        codec: Codec::None,
        ..GltfOptions::default()
    };
    let mut r = run_gltf(&input, &out, &opts).unwrap();
    assert_eq!(r.images.len(), 1);
    Made {
        image: r.images.remove(0),
        warnings: r.warnings,
        levels: dds_of(&out, 0),
        srgb: dds_is_srgb(&out, 0),
    }
}

/// `2c - 1` of stored 8-bit values.
fn signed(c: u8) -> f32 {
    2.0 * c as f32 / 255.0 - 1.0
}

/// Checks slot `key` of extension `ext` alone: the class, the channels it reads, the colour
/// space and the treatment of every level.
fn check_slot(ext: &str, key: &str, class: Class, reads: &str) {
    let material = json!({"extensions": {ext: {key: {"index": 0}}}});
    let Made {
        image,
        warnings,
        levels,
        srgb,
    } = run(material);
    let what = format!("{ext}.{key}");
    assert!(warnings.is_empty(), "{what}: {warnings:?}");
    assert_eq!(image.class, class, "{what}");
    assert_eq!(image.uses.len(), 1, "{what}");
    assert_eq!(image.uses[0].reads, reads, "{what}");
    assert_eq!(image.uses[0].slot, format!("extensions.{ext}.{key}"));
    if !image.role.starts_with("extension ") {
        assert_eq!(image.role, key.trim_end_matches("Texture"), "{what}");
    }
    assert_eq!(srgb, class == Class::Color, "{what}: DDS sRGB format");
    let (_, l0) = noise();
    assert_eq!(levels[0].2, l0, "{what}: level 0 is the input");
    let l1 = &levels[1].2;
    let lin = box_level1(&l0, SIZE, SIZE, false);
    let srgb_box = box_level1(&l0, SIZE, SIZE, true);
    let off = |want: &[u8], channels: std::ops::Range<usize>| {
        l1.chunks_exact(4)
            .zip(want.chunks_exact(4))
            .flat_map(|(g, w)| channels.clone().map(move |k| g[k].abs_diff(w[k])))
            .max()
            .unwrap()
    };
    match class {
        Class::Color => {
            assert!(off(&srgb_box, 0..3) <= 1, "{what}: RGB in linear light");
            assert!(
                off(&lin, 0..3) > 2,
                "{what}: the noise tells the spaces apart"
            );
            assert!(off(&lin, 3..4) <= 1, "{what}: A linear");
        }
        Class::Data => assert!(off(&lin, 0..4) <= 1, "{what}: as stored"),
        Class::Normal => {
            for (l, (_, _, d)) in levels.iter().enumerate().skip(1) {
                for t in d.chunks_exact(4) {
                    let n = [signed(t[0]), signed(t[1]), signed(t[2])];
                    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    assert!((len - 1.0).abs() < 0.02, "{what} level {l}: |n| = {len}");
                }
            }
            assert!(off(&lin, 3..4) <= 1, "{what}: A linear");
        }
        Class::Direction => {
            for (l, (_, _, d)) in levels.iter().enumerate().skip(1) {
                for t in d.chunks_exact(4) {
                    let len = (signed(t[0]).powi(2) + signed(t[1]).powi(2)).sqrt();
                    assert!((len - 1.0).abs() < 0.02, "{what} level {l}: |d| = {len}");
                }
            }
            assert!(off(&lin, 2..4) <= 1, "{what}: B (strength) and A as stored");
            // Level 1's direction is the box mean of the level-0 directions, renormalised.
            for (g, w) in l1.chunks_exact(4).zip(lin.chunks_exact(4)) {
                let (x, y) = (signed(w[0]), signed(w[1]));
                let len = (x * x + y * y).sqrt();
                if len > 0.1 {
                    let want = [x / len, y / len];
                    let got = [signed(g[0]), signed(g[1])];
                    let e = (got[0] - want[0]).abs().max((got[1] - want[1]).abs());
                    assert!(e < 0.05, "{what}: direction {got:?} against {want:?}");
                }
            }
        }
    }
}

#[test]
fn clearcoat() {
    let e = "KHR_materials_clearcoat";
    check_slot(e, "clearcoatTexture", Class::Data, "R clearcoat");
    check_slot(
        e,
        "clearcoatRoughnessTexture",
        Class::Data,
        "G clearcoat roughness",
    );
    check_slot(e, "clearcoatNormalTexture", Class::Normal, "RGB normal");
}

#[test]
fn sheen() {
    let e = "KHR_materials_sheen";
    check_slot(e, "sheenColorTexture", Class::Color, "RGB colour");
    check_slot(e, "sheenRoughnessTexture", Class::Data, "A sheen roughness");
}

#[test]
fn specular() {
    let e = "KHR_materials_specular";
    check_slot(e, "specularTexture", Class::Data, "A specular");
    check_slot(e, "specularColorTexture", Class::Color, "RGB colour");
}

#[test]
fn transmission() {
    let e = "KHR_materials_transmission";
    check_slot(e, "transmissionTexture", Class::Data, "R transmission");
}

#[test]
fn volume() {
    check_slot(
        "KHR_materials_volume",
        "thicknessTexture",
        Class::Data,
        "G thickness",
    );
}

#[test]
fn iridescence() {
    let e = "KHR_materials_iridescence";
    check_slot(e, "iridescenceTexture", Class::Data, "R iridescence");
    check_slot(
        e,
        "iridescenceThicknessTexture",
        Class::Data,
        "G iridescence thickness",
    );
}

#[test]
fn anisotropy() {
    let e = "KHR_materials_anisotropy";
    check_slot(
        e,
        "anisotropyTexture",
        Class::Direction,
        "RG direction + B strength",
    );
}

#[test]
fn diffuse_transmission() {
    let e = "KHR_materials_diffuse_transmission";
    check_slot(
        e,
        "diffuseTransmissionTexture",
        Class::Data,
        "A diffuse transmission",
    );
    check_slot(
        e,
        "diffuseTransmissionColorTexture",
        Class::Color,
        "RGB colour",
    );
}

#[test]
fn pbr_specular_glossiness() {
    let e = "KHR_materials_pbrSpecularGlossiness";
    check_slot(e, "diffuseTexture", Class::Color, "RGB colour + A alpha");
    check_slot(
        e,
        "specularGlossinessTexture",
        Class::Color,
        "RGB specular colour + A glossiness",
    );
}

#[test]
fn slots_of_unknown_extensions_are_classified_by_name() {
    check_slot(
        "EXT_x",
        "fuzzColorTexture",
        Class::Color,
        "RGBA (unknown slot)",
    );
    check_slot(
        "EXT_x",
        "coatNormalTexture",
        Class::Normal,
        "RGB normal (unknown slot)",
    );
    check_slot("EXT_x", "fuzzTexture", Class::Data, "RGBA (unknown slot)");
}

#[test]
fn packed_slots_share_a_chain_and_conflicts_are_reported() {
    // Sheen colour (RGB, sRGB) and roughness (A) packed in one image: colour serves both, in
    // either order, without a warning.
    for (first, second) in [
        ("sheenRoughnessTexture", "sheenColorTexture"),
        ("sheenColorTexture", "sheenRoughnessTexture"),
    ] {
        let m = json!({"extensions": {"KHR_materials_sheen": {first: {"index": 0}, second: {"index": 0}}}});
        let made = run(m);
        assert!(made.warnings.is_empty(), "{:?}", made.warnings);
        assert_eq!(
            (made.image.class, made.image.role),
            (Class::Color, "sheenColor")
        );
        assert!(made.srgb);
    }
    // Occlusion (R, linear) and a clearcoat normal map (R a vector component): reported.
    let m = json!({
        "occlusionTexture": {"index": 0},
        "extensions": {"KHR_materials_clearcoat": {"clearcoatNormalTexture": {"index": 0}}}
    });
    let Made {
        image, warnings, ..
    } = run(m);
    assert_eq!(image.role, "occlusion");
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("texture 0 is used as occlusion")
                && w.contains("as clearcoatNormal")
                && w.contains("processed as occlusion")),
        "{warnings:?}"
    );
}

#[test]
fn an_extension_texture_is_measured_over_its_own_materials_surface() {
    // Texture 1 is read by material 1's clearcoat only: its surface is primitive 1's.
    let dir = tempfile::tempdir().unwrap();
    let (png, _) = noise();
    let atlas = common::atlas().triangles;
    let (a, b) = atlas.split_at(40);
    let doc = asset(
        &[Prim::new(a.to_vec(), 0), Prim::new(b.to_vec(), 1)],
        json!({
            "materials": [
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                {"extensions": {"KHR_materials_transmission": {"transmissionTexture": {"index": 1}}}}
            ],
            "textures": [{"source": 0}, {"source": 1}],
            "images": images(&[png.clone(), png]),
        }),
    );
    let input = write(dir.path(), "a.gltf", &doc);
    let r = run_gltf(&input, &dir.path().join("o/a.glb"), &GltfOptions::default()).unwrap();
    let find = |t: usize| r.images.iter().find(|i| i.textures == [t]).unwrap();
    assert_eq!(find(0).triangles, a.len());
    assert_eq!(find(1).triangles, b.len());
    assert_eq!(find(1).role, "transmission");
}
