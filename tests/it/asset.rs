//! `pamip gltf` in the library: the sample scene (base colour, normal and ORM maps on one
//! atlas) through `process_gltf`, every texture checked for its role's processing.

use std::path::Path;

use pamip::asset::{sample, verify, GltfOptions, GltfReport};
use pamip::color::{linear_to_srgb, srgb_to_linear};
use pamip::encode::Codec;
use pamip::{EdgeMode, Method};
use serde_json::Value;

use crate::common;
use common::inputs::{data_uri_square, encode, square_bin};

/// `pamip gltf`'s library call with the default limits and no progress.
fn run_gltf(input: &Path, output: &Path, opts: &GltfOptions) -> pamip::Result<GltfReport> {
    let limits = pamip::limits::Limits::default();
    pamip::asset::process_gltf(input, output, opts, &limits, &mut |_, _, _| {})
}

const SIZE: usize = 32;

fn json_of(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    pamip::asset::document::read(path, &bytes).unwrap().json
}

/// The levels of an uncompressed RGBA8 DDS file, as `(w, h, texels)`.
fn dds_levels(bytes: &[u8]) -> Vec<(usize, usize, Vec<u8>)> {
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

/// The DDS of texture `t` in a .gltf output.
fn dds_of(out: &Path, t: usize) -> Vec<(usize, usize, Vec<u8>)> {
    let json = json_of(out);
    let img = json["textures"][t]["extensions"]["MSFT_texture_dds"]["source"]
        .as_u64()
        .unwrap();
    let uri = json["images"][img as usize]["uri"].as_str().unwrap();
    dds_levels(&std::fs::read(out.parent().unwrap().join(uri)).unwrap())
}

/// Level 1 of a 2x box filter of RGBA8 texels `src` (w x h), in linear light (`srgb`) or on
/// the stored values; alpha always on stored values.
fn box_level1(src: &[u8], w: usize, h: usize, srgb: bool) -> Vec<u8> {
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

fn process(
    dir: &Path,
    glb: bool,
    out: &str,
    codec: Codec,
    method: Method,
) -> (pamip::asset::GltfReport, std::path::PathBuf) {
    let input = sample::write_sample(&dir.join("in"), SIZE, glb).unwrap();
    let out = dir.join("out").join(out);
    let opts = GltfOptions {
        method,
        codec,
        ..GltfOptions::default()
    };
    (run_gltf(&input, &out, &opts).unwrap(), out)
}

#[test]
fn every_texture_gets_a_full_chain_and_the_rest_is_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let (report, out) = process(dir.path(), false, "s.gltf", Codec::None, Method::Box);
    let input = json_of(&dir.path().join("in/sample.gltf"));
    let output = json_of(&out);
    assert_eq!(report.images.len(), 4);
    for (t, tex) in output["textures"].as_array().unwrap().iter().enumerate() {
        // The fallback source is the original image; the extension names a new one.
        assert_eq!(tex["source"], input["textures"][t]["source"]);
        let img = tex["extensions"]["MSFT_texture_dds"]["source"]
            .as_u64()
            .unwrap() as usize;
        assert!(img >= input["images"].as_array().unwrap().len());
        assert_eq!(dds_of(&out, t).len(), 6, "texture {t}: 32x32 .. 1x1");
    }
    for key in [
        "meshes",
        "accessors",
        "bufferViews",
        "buffers",
        "nodes",
        "materials",
        "samplers",
        "scenes",
        "asset",
    ] {
        assert_eq!(output[key], input[key], "{key} changed");
    }
    assert_eq!(output["materials"][0]["normalTexture"]["scale"], 0.8);
    let original = input["images"].as_array().unwrap();
    assert_eq!(
        &output["images"].as_array().unwrap()[..original.len()],
        &original[..]
    );
    assert_eq!(
        output["extensionsUsed"],
        serde_json::json!(["MSFT_texture_dds"])
    );
    // The PNGs and the buffer were copied beside the output (another directory).
    for f in [
        "sample.bin",
        "sample_basecolor.png",
        "sample_normal.png",
        "sample_orm.png",
    ] {
        assert!(out.parent().unwrap().join(f).is_file(), "{f}");
    }
    // Level 0 is the input, bit for bit.
    let [base, _, _] = sample::sample_images(SIZE);
    assert_eq!(dds_of(&out, 0)[0].2, pamip::encode::to_rgba8(&base));
}

#[test]
fn base_colour_is_filtered_in_linear_light_and_orm_as_stored() {
    let dir = tempfile::tempdir().unwrap();
    let (_, out) = process(dir.path(), false, "s.gltf", Codec::None, Method::Box);
    let [base, _, orm] = sample::sample_images(SIZE);
    let check = |t: usize, src: &pamip::Image, srgb: bool| {
        let l0 = pamip::encode::to_rgba8(src);
        let got = &dds_of(&out, t)[1].2;
        let right = box_level1(&l0, SIZE, SIZE, srgb);
        let wrong = box_level1(&l0, SIZE, SIZE, !srgb);
        let (mut off_right, mut off_wrong) = (0, 0);
        for (i, g) in got.iter().enumerate() {
            if i % 4 == 3 {
                continue; // alpha: coverage-adjusted on the masked material's texture
            }
            off_right = off_right.max(g.abs_diff(right[i]));
            if g.abs_diff(wrong[i]) > 2 {
                off_wrong += 1;
            }
        }
        assert!(
            off_right <= 1,
            "texture {t}: {off_right} steps from the right filter"
        );
        assert!(
            off_wrong > 20,
            "texture {t}: only {off_wrong} colour values tell the colour spaces apart"
        );
    };
    check(0, &base, true); // baseColor: sRGB
    check(2, &orm, false); // occlusion + metallicRoughness: linear
}

#[test]
fn normal_maps_are_renormalised_at_every_level() {
    let dir = tempfile::tempdir().unwrap();
    let (report, out) = process(dir.path(), false, "s.gltf", Codec::None, Method::Box);
    assert!(report
        .images
        .iter()
        .any(|i| i.textures == [1] && i.normal_map));
    let levels = dds_of(&out, 1);
    let len = |t: &[u8]| {
        let n: Vec<f32> = t[..3]
            .iter()
            .map(|&c| 2.0 * c as f32 / 255.0 - 1.0)
            .collect();
        (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    };
    for (l, (_, _, d)) in levels.iter().enumerate().skip(1) {
        for t in d.chunks_exact(4) {
            assert!((len(t) - 1.0).abs() < 0.02, "level {l}: |n| = {}", len(t));
        }
    }
    // Without renormalisation level 1 would hold vectors far shorter than 1.
    let [_, normal, _] = sample::sample_images(SIZE);
    let plain = box_level1(&pamip::encode::to_rgba8(&normal), SIZE, SIZE, false);
    let shortest = plain.chunks_exact(4).map(len).fold(f32::INFINITY, f32::min);
    assert!(
        shortest < 0.95,
        "the test map is too flat to tell ({shortest})"
    );
}

#[test]
fn surfaces_of_all_uses_texcoords_and_samplers() {
    let dir = tempfile::tempdir().unwrap();
    let (report, out) = process(dir.path(), true, "s.glb", Codec::Uastc, Method::PamBox);
    let input = json_of(&dir.path().join("in/sample.glb"));
    let count = |m: usize| {
        input["accessors"][input["meshes"][m]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize]["count"]
            .as_u64()
            .unwrap() as usize
            / 3
    };
    let (part0, part1) = (count(0), count(1));
    let find = |t: usize| {
        report
            .images
            .iter()
            .find(|i| i.textures.contains(&t))
            .unwrap()
    };
    // baseColor: material 0 (node 0) and material 1 (nodes 1 and 2).
    assert_eq!(find(0).triangles, part0 + 2 * part1);
    assert_eq!(find(1).triangles, part0 + 2 * part1);
    // ORM: material 0 only, through TEXCOORD_1.
    assert_eq!(find(2).triangles, part0);
    assert_eq!(find(2).tex_coords, vec![1]);
    // The emissive texture shares the base colour's image through another sampler.
    assert_eq!(find(3).triangles, 2 * part1);
    assert_eq!(find(3).edges.u, EdgeMode::Clamp);
    assert_eq!(find(3).edges.v, EdgeMode::Mirror);
    assert_eq!(find(0).edges.u, EdgeMode::Repeat);
    // The masked material's alphaCutoff drives the base colour's alpha coverage.
    assert_eq!(find(0).alpha_coverage, Some(0.5));
    assert_eq!(find(3).alpha_coverage, None);
    // Every KTX2 image transcodes back; level 0 is close to the fallback.
    let checks = verify::check_asset(&out).unwrap();
    assert_eq!(checks.len(), 4);
    for c in checks {
        assert_eq!(c.levels.len(), 6);
        assert_eq!(c.srgb, c.texture == 0 || c.texture == 3);
        // At 32x32 the sample is dense (the demo atlas with holes; a 5x3-wave normal map): hard
        // for 4x4 blocks. At 128x128 the RMSEs are about 6.5 (colour) and 2.6 (normal).
        let bound = if c.srgb { 25.0 } else { 12.0 };
        assert!(
            c.level0_rmse < bound,
            "texture {}: RMSE {}",
            c.texture,
            c.level0_rmse
        );
    }
    let json = json_of(&out);
    assert_eq!(
        json["extensionsUsed"],
        serde_json::json!(["KHR_texture_basisu"])
    );
    assert!(json.get("extensionsRequired").is_none());
}

#[test]
fn conflicting_roles_are_reported_and_the_first_wins() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(dir.path(), SIZE, false).unwrap();
    let mut json = json_of(&input);
    json["materials"][1]["normalTexture"]["index"] = serde_json::json!(0);
    std::fs::write(&input, serde_json::to_vec(&json).unwrap()).unwrap();
    let opts = GltfOptions {
        method: Method::Box,
        codec: Codec::None,
        ..GltfOptions::default()
    };
    let r = run_gltf(&input, &dir.path().join("c.gltf"), &opts).unwrap();
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("texture 0") && w.contains("processed as baseColor")),
        "{:?}",
        r.warnings
    );
    let t0 = r.images.iter().find(|i| i.textures.contains(&0)).unwrap();
    assert_eq!(t0.role, "baseColor");
    assert!(!t0.normal_map);
}

#[test]
fn never_overwrites_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(dir.path(), SIZE, true).unwrap();
    let before = std::fs::read(&input).unwrap();
    let err = run_gltf(&input, &input, &GltfOptions::default()).unwrap_err();
    assert!(err.to_string().contains("overwrite an input"), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn the_plan_names_every_file_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(&dir.path().join("in"), SIZE, false).unwrap();
    let out = dir.path().join("out/s.gltf");
    let opts = GltfOptions {
        method: Method::Box,
        codec: Codec::Bc7,
        ..GltfOptions::default()
    };
    let plan = pamip::asset::plan_gltf(&input, &out, &opts).unwrap();
    let in_dir = dir.path().join("in");
    let external = [
        "sample.bin",
        "sample_basecolor.png",
        "sample_normal.png",
        "sample_orm.png",
    ];
    let mut inputs = vec![input.clone()];
    inputs.extend(external.iter().map(|f| in_dir.join(f)));
    assert_eq!(plan.inputs(), &inputs[..]);
    // The asset first, then one DDS per chain (four: the emissive texture shares the base
    // colour's image through another sampler), then the copies of the input's files.
    let outputs = plan.outputs();
    assert_eq!(outputs[0], out);
    let dds: Vec<&std::path::PathBuf> = outputs
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "dds"))
        .collect();
    assert_eq!(dds.len(), 4, "{outputs:?}");
    for f in external {
        assert!(outputs.contains(&dir.path().join("out").join(f)), "{f}");
    }
    assert_eq!(outputs.len(), 1 + 4 + external.len());
    // The work makes exactly the planned files and writes none of them.
    let made = plan
        .make(&pamip::limits::Limits::default(), &mut |_, _, _| {})
        .unwrap();
    let mut made_files: Vec<_> = made.files.iter().map(|(p, _)| p.clone()).collect();
    assert_eq!(made_files.last(), Some(&out), "the asset comes last");
    assert_eq!(made.report.files, made_files);
    let mut planned = outputs.clone();
    planned.sort();
    made_files.sort();
    assert_eq!(made_files, planned);
    assert!(!dir.path().join("out").exists(), "make wrote something");
    let writes = pamip::write::OutputPlan::new();
    made.stage(&writes).unwrap();
    assert!(!out.exists(), "staged files replaced before the commit");
    writes.commit().unwrap();
    assert!(planned.iter().all(|p| p.is_file()));
}

#[test]
fn an_output_on_an_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(dir.path(), SIZE, false).unwrap();
    let before = std::fs::read(dir.path().join("sample_orm.png")).unwrap();
    // The copy of sample.bin beside s/o.gltf would be the input's own buffer.
    std::fs::create_dir(dir.path().join("s")).unwrap();
    std::os::unix::fs::symlink("../sample.bin", dir.path().join("s/sample.bin")).unwrap();
    // The normal map is gone: the work would fail on it, but the refusal comes before any.
    std::fs::remove_file(dir.path().join("sample_normal.png")).unwrap();
    let refusal = |out: &str| {
        let out = dir.path().join(out);
        run_gltf(&input, &out, &GltfOptions::default())
            .unwrap_err()
            .to_string()
    };
    let err = refusal("s/o.gltf");
    assert!(
        err.contains("s/sample.bin: output would overwrite an input"),
        "{err}"
    );
    let err = refusal("sample_orm.png");
    assert!(err.contains("output would overwrite an input"), "{err}");
    assert_eq!(
        std::fs::read(dir.path().join("sample_orm.png")).unwrap(),
        before
    );
    let left: Vec<_> = std::fs::read_dir(dir.path().join("s")).unwrap().collect();
    assert_eq!(left.len(), 1, "only the link");
}

#[test]
fn whole_document_checks_run_even_without_textures() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [("a.gltf", "{}"), ("b.gltf", "[]"), ("c.gltf", "null")] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let err = run_gltf(&p, &dir.path().join("o.gltf"), &GltfOptions::default()).unwrap_err();
        assert!(matches!(err, pamip::Error::Input { .. }), "{err}");
        assert!(err.to_string().contains(name), "{err}");
    }
    assert!(!dir.path().join("o.gltf").exists());
}

/// A square whose UVs are all `0 0` (no UV area: nothing to measure), image and buffer as data
/// URIs.
fn flat_uv_square() -> serde_json::Value {
    let bin = square_bin([[0., 0.]; 4]);
    let img =
        image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([(x * 30) as u8, (y * 30) as u8, 7]));
    let mut doc = data_uri_square(&encode(img.into(), image::ImageFormat::Png), &bin);
    doc.as_object_mut().unwrap().remove("scene");
    doc
}

#[test]
fn nothing_to_measure_falls_back_to_box_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("flat.gltf");
    std::fs::write(&input, serde_json::to_vec(&flat_uv_square()).unwrap()).unwrap();
    let opts = GltfOptions {
        method: Method::PamTrilinear,
        codec: Codec::None,
        ..GltfOptions::default()
    };
    let r = run_gltf(&input, &dir.path().join("o.glb"), &opts).unwrap();
    assert_eq!(r.images[0].method, "box");
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("made with box instead of pam-trilinear")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn the_memory_budget_holds_for_each_texture() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(dir.path(), SIZE, true).unwrap();
    let out = dir.path().join("o.glb");
    let limits = pamip::limits::Limits {
        max_memory: Some(1 << 20),
    };
    let err = pamip::asset::process_gltf(
        &input,
        &out,
        &GltfOptions::default(),
        &limits,
        &mut |_, _, _| {},
    )
    .unwrap_err();
    assert!(matches!(err, pamip::Error::Limit(_)), "{err}");
    assert!(err.to_string().contains("--max-memory"), "{err}");
    assert!(!out.exists());
}

/// The KTX2 file of texture `t` (`KHR_texture_basisu`) and its supercompression scheme.
fn basisu_scheme_of(out: &Path, t: usize) -> Option<ktx2::SupercompressionScheme> {
    let json = json_of(out);
    let img = json["textures"][t]["extensions"]["KHR_texture_basisu"]["source"]
        .as_u64()
        .unwrap();
    let uri = json["images"][img as usize]["uri"].as_str().unwrap();
    let bytes = std::fs::read(out.parent().unwrap().join(uri)).unwrap();
    ktx2::Reader::new(&bytes[..])
        .unwrap()
        .header()
        .supercompression_scheme
}

#[test]
fn etc1s_leaves_normal_maps_in_uastc_unless_the_normal_codec_names_it() {
    // Texture 0 is the base colour, 1 the normal map (see `sample`).
    let dir = tempfile::tempdir().unwrap();
    let input = sample::write_sample(&dir.path().join("in"), SIZE, false).unwrap();
    let run = |name: &str, normal_codec: Option<Codec>| {
        let out = dir.path().join("out").join(name);
        let opts = GltfOptions {
            method: Method::PamBox,
            codec: Codec::Etc1s,
            normal_codec,
            ..GltfOptions::default()
        };
        run_gltf(&input, &out, &opts).unwrap();
        (basisu_scheme_of(&out, 0), basisu_scheme_of(&out, 1))
    };
    use ktx2::SupercompressionScheme as S;
    assert_eq!(run("a.gltf", None), (Some(S::BasisLZ), Some(S::Zstandard)));
    assert_eq!(
        run("b.gltf", Some(Codec::Etc1s)),
        (Some(S::BasisLZ), Some(S::BasisLZ))
    );
}
