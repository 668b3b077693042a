//! `KHR_texture_transform` (issue 21): applied to the UVs of each texture info before the
//! surface is measured, in core and extension slots, each use with its own transform; pinned
//! by twins, assets whose plain UVs are the transformed ones. Required extensions pamip knows
//! are accepted; others are refused with an error naming them.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use glam::DVec2;
use pamip::asset::GltfOptions;
use pamip::encode::Codec;
use pamip::mesh::LoadOptions;
use pamip::{Method, Triangle};
use serde_json::{json, Value};

use crate::common;
use common::gltf::{asset, dds_of, images, json_of, png_of, run_gltf, write, Prim};

const SIZE: usize = 32;

/// Two charts at different densities with UVs on a grid of 1/64 (exact in f32, and three
/// times them too).
fn charts() -> Vec<Triangle> {
    let v = DVec2::new;
    let mut t = common::chart(v(0.0625, 0.125), v(0.5, 0.625), 2.0, 1.0, 4, 0.0, 0.0);
    t.extend(common::chart(
        v(0.625, 0.5),
        v(0.9375, 0.875),
        0.3,
        0.5,
        2,
        0.0,
        1.0,
    ));
    t
}

/// `tris` with every UV mapped by `f`.
fn map_uv(tris: &[Triangle], f: impl Fn(DVec2) -> DVec2) -> Vec<Triangle> {
    tris.iter()
        .map(|t| Triangle {
            pos: t.pos,
            uv: t.uv.map(&f),
        })
        .collect()
}

/// A base-colour texture info of texture 0 with `transform` (none when null).
fn base_color(transform: Value) -> Value {
    let mut info = json!({"index": 0});
    if !transform.is_null() {
        info["extensions"] = json!({"KHR_texture_transform": transform});
    }
    json!({"pbrMetallicRoughness": {"baseColorTexture": info}})
}

/// The rest of an asset: `materials`, one texture (RGB noise, repeat), `KHR_texture_transform`
/// required.
fn rest(materials: Value) -> Value {
    let png = png_of(&common::noise(SIZE, SIZE, 3, 21));
    json!({
        "materials": materials,
        "textures": [{"source": 0}],
        "images": images(&[png]),
        "extensionsUsed": ["KHR_texture_transform"],
        "extensionsRequired": ["KHR_texture_transform"],
    })
}

/// Every level of texture 0's chain (`pam-box`, uncompressed RGBA8 DDS) of the asset `doc`.
fn chain(dir: &Path, name: &str, doc: &Value) -> Vec<(usize, usize, Vec<u8>)> {
    let input = write(dir, &format!("{name}.gltf"), doc);
    let out = dir.join(format!("{name}.out/a.gltf"));
    let opts = GltfOptions {
        method: Method::PamBox,
        codec: Codec::None,
        ..GltfOptions::default()
    };
    run_gltf(&input, &out, &opts).unwrap();
    dds_of(&out, 0)
}

/// The UVs the loader gives texture 0's triangles.
fn loaded_uvs(dir: &Path, name: &str, doc: &Value) -> Vec<[DVec2; 3]> {
    let p = write(dir, &format!("{name}.uv.gltf"), doc);
    let lo = LoadOptions {
        texture_index: Some(0),
    };
    let m = pamip::mesh::load(&p, &lo).unwrap().mesh;
    m.triangles.iter().map(|t| t.uv).collect()
}

/// The largest difference of two chains' texels, in 8-bit steps.
fn max_step(a: &[(usize, usize, Vec<u8>)], b: &[(usize, usize, Vec<u8>)]) -> u8 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.2.iter().zip(&y.2).map(|(p, q)| p.abs_diff(*q)))
        .max()
        .unwrap()
}

#[test]
fn the_specs_example_transform_equals_its_untransformed_twin() {
    // The extension's example: offset (0, 1), rotation pi/2, scale 0.5 "utilizes only the lower
    // left quadrant of the source image, rotated": the unit square's corners (0,0), (1,0), (0,1)
    // land on (0,1), (0,0.5), (0.5,1) (v grows downwards, so v = 1 is the bottom row). The twin
    // holds those UVs plainly: (u, v) -> (0.5 v, 1 - 0.5 u).
    let dir = tempfile::tempdir().unwrap();
    let tris = charts();
    let transform = json!({"offset": [0.0, 1.0], "rotation": FRAC_PI_2, "scale": [0.5, 0.5]});
    let transformed = asset(
        &[Prim::new(tris.clone(), 0)],
        rest(json!([base_color(transform)])),
    );
    let twin_tris = map_uv(&tris, |t| DVec2::new(0.5 * t.y, 1.0 - 0.5 * t.x));
    let twin = asset(
        &[Prim::new(twin_tris, 0)],
        rest(json!([base_color(Value::Null)])),
    );
    // The rotation the other way round (the spec's GLSL listing read as column-major).
    let wrong_tris = map_uv(&tris, |t| DVec2::new(-0.5 * t.y, 1.0 + 0.5 * t.x));
    let wrong = asset(
        &[Prim::new(wrong_tris, 0)],
        rest(json!([base_color(Value::Null)])),
    );

    let (a, b) = (
        loaded_uvs(dir.path(), "t", &transformed),
        loaded_uvs(dir.path(), "twin", &twin),
    );
    assert_eq!(a, b, "the transform maps the UVs exactly onto the twin's");
    let c = chain(dir.path(), "t", &transformed);
    let t = chain(dir.path(), "twin", &twin);
    let w = chain(dir.path(), "wrong", &wrong);
    assert_eq!(c, t, "byte for byte");
    assert!(
        max_step(&c, &w) > 20,
        "the test cannot tell the rotation's sign"
    );
    // The output keeps the transform as it was.
    let out = json_of(&dir.path().join("t.out/a.gltf"));
    assert_eq!(out["materials"], transformed["materials"]);
    assert_eq!(out["extensionsRequired"], json!(["KHR_texture_transform"]));
}

#[test]
fn a_3x3_tiling_gives_the_chain_of_the_3x3_tiled_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let tris = charts();
    let tiled = asset(
        &[Prim::new(tris.clone(), 0)],
        rest(json!([base_color(json!({"scale": [3.0, 3.0]}))])),
    );
    let twin = asset(
        &[Prim::new(map_uv(&tris, |t| 3.0 * t), 0)],
        rest(json!([base_color(Value::Null)])),
    );
    let once = asset(
        &[Prim::new(tris, 0)],
        rest(json!([base_color(Value::Null)])),
    );
    let c = chain(dir.path(), "tiled", &tiled);
    assert_eq!(c, chain(dir.path(), "twin", &twin), "byte for byte");
    assert_ne!(c, chain(dir.path(), "once", &once));
    // Three times the texels on the same surface.
    let d = |name: &str, doc: &Value| {
        let p = write(dir.path(), name, doc);
        let r = pamip::asset::inspect::inspect(&p, &Default::default(), &Default::default());
        r.unwrap().textures[0].density
    };
    let (t, o) = (d("i1.gltf", &tiled), d("i2.gltf", &once));
    assert!((t.median / o.median - 3.0).abs() < 1e-9);
    assert!((t.uv_area / o.uv_area - 9.0).abs() < 1e-9);
}

#[test]
fn each_use_has_its_own_transform_and_one_chain_covers_both() {
    // Material 0 tiles the image 3x3 on the first chart, material 1 maps it once on the
    // second: two uses, one chain over both surfaces.
    let dir = tempfile::tempdir().unwrap();
    let all = charts();
    let (first, second) = all.split_at(32);
    let materials = json!([
        base_color(json!({"scale": [3.0, 3.0]})),
        base_color(Value::Null)
    ]);
    let doc = asset(
        &[Prim::new(first.to_vec(), 0), Prim::new(second.to_vec(), 1)],
        rest(materials),
    );
    let plain = json!([base_color(Value::Null), base_color(Value::Null)]);
    let twin = asset(
        &[
            Prim::new(map_uv(first, |t| 3.0 * t), 0),
            Prim::new(second.to_vec(), 1),
        ],
        rest(plain.clone()),
    );
    let untransformed = asset(
        &[Prim::new(first.to_vec(), 0), Prim::new(second.to_vec(), 1)],
        rest(plain),
    );
    let c = chain(dir.path(), "two", &doc);
    assert_eq!(c, chain(dir.path(), "twin", &twin));
    assert_ne!(c, chain(dir.path(), "plain", &untransformed));
    let input = write(dir.path(), "r.gltf", &doc);
    let opts = GltfOptions {
        method: Method::Box,
        codec: Codec::None,
        ..GltfOptions::default()
    };
    let r = run_gltf(&input, &dir.path().join("r/o.gltf"), &opts).unwrap();
    assert_eq!(r.images.len(), 1);
    assert_eq!(r.images[0].triangles, all.len());
    assert_eq!(r.images[0].uses.len(), 2);
    assert_eq!(
        r.images[0].uses[0].transform.unwrap().scale,
        [3.0, 3.0],
        "the report shows each use's transform"
    );
    assert!(r.images[0].uses[1].transform.is_none());
    assert!(
        !r.warnings
            .iter()
            .any(|w| w.contains("KHR_texture_transform")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn the_transforms_tex_coord_overrides_the_texture_infos() {
    // TEXCOORD_0 squeezes everything into one corner; TEXCOORD_1 is the real mapping.
    let dir = tempfile::tempdir().unwrap();
    let tris = charts();
    let squeezed = map_uv(&tris, |t| 0.125 * t);
    let mut prim = Prim::new(squeezed, 0);
    prim.uv1 = Some(tris.iter().map(|t| t.uv).collect());
    let doc = asset(&[prim], rest(json!([base_color(json!({"texCoord": 1}))])));
    let twin = asset(
        &[Prim::new(tris, 0)],
        rest(json!([base_color(Value::Null)])),
    );
    assert_eq!(
        chain(dir.path(), "override", &doc),
        chain(dir.path(), "twin", &twin)
    );
    let input = write(dir.path(), "r.gltf", &doc);
    let r = run_gltf(
        &input,
        &dir.path().join("r/o.gltf"),
        &GltfOptions::default(),
    )
    .unwrap();
    assert_eq!(r.images[0].tex_coords, vec![1]);
}

#[test]
fn transforms_apply_in_extension_slots_too() {
    // A clearcoat texture (R) tiled 3x3 is measured over the tiled UVs.
    let dir = tempfile::tempdir().unwrap();
    let tris = charts();
    let clearcoat = |transform: Value| {
        let mut info = json!({"index": 0});
        if !transform.is_null() {
            info["extensions"] = json!({"KHR_texture_transform": transform});
        }
        json!([{"extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 1.0, "clearcoatTexture": info}}}])
    };
    let tiled = asset(
        &[Prim::new(tris.clone(), 0)],
        rest(clearcoat(json!({"scale": [3.0, 3.0]}))),
    );
    let twin = asset(
        &[Prim::new(map_uv(&tris, |t| 3.0 * t), 0)],
        rest(clearcoat(Value::Null)),
    );
    assert_eq!(
        chain(dir.path(), "cc", &tiled),
        chain(dir.path(), "cc-twin", &twin)
    );
}

#[test]
fn required_extensions_pamip_knows_are_accepted_and_others_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let tris = charts();
    let mut doc = asset(
        &[Prim::new(tris, 0)],
        rest(json!([base_color(json!({"scale": [2.0, 2.0]}))])),
    );
    doc["extensionsRequired"] = json!(["KHR_texture_transform", "KHR_materials_clearcoat"]);
    let ok = write(dir.path(), "ok.gltf", &doc);
    run_gltf(&ok, &dir.path().join("ok/o.glb"), &GltfOptions::default()).unwrap();

    doc["extensionsRequired"] = json!(["KHR_texture_transform", "KHR_draco_mesh_compression"]);
    let bad = write(dir.path(), "draco.gltf", &doc);
    let e = run_gltf(&bad, &dir.path().join("bad/o.glb"), &GltfOptions::default()).unwrap_err();
    assert!(matches!(e, pamip::Error::Input { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("draco.gltf")
            && msg.contains("requires the extension KHR_draco_mesh_compression"),
        "{msg}"
    );
    // Through the binary: status 2, one line, nothing written; inspect and generate refuse it
    // the same way.
    for args in [
        vec!["gltf", "draco.gltf", "--out", "out/o.glb"],
        vec!["inspect", "draco.gltf"],
        vec!["generate", "draco.gltf", "--out", "out"],
    ] {
        let run = common::inputs::run_with_deadline(
            dir.path(),
            &args,
            &[],
            std::time::Duration::from_secs(30),
        );
        assert_eq!(run.code, Some(2), "{args:?}: {}", run.stderr);
        assert_eq!(run.stderr.lines().count(), 1, "{}", run.stderr);
        assert!(
            run.stderr.contains("KHR_draco_mesh_compression"),
            "{}",
            run.stderr
        );
        assert!(!dir.path().join("out").exists());
    }
}

#[test]
fn a_malformed_transform_is_an_error_naming_its_slot() {
    let dir = tempfile::tempdir().unwrap();
    let doc = asset(
        &[Prim::new(charts(), 0)],
        rest(json!([base_color(json!({"scale": [3.0]}))])),
    );
    let p = write(dir.path(), "m.gltf", &doc);
    let e = run_gltf(&p, &dir.path().join("o.glb"), &GltfOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("m.gltf")
            && msg.contains(
                "materials[0].pbrMetallicRoughness.baseColorTexture: KHR_texture_transform scale [3.0] is not an array of two numbers"
            ),
        "{msg}"
    );
    assert!(!dir.path().join("o.glb").exists());
}
