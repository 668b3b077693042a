//! Texel density (issue 21): `measure::density` against brute force and known cases, `pamip
//! inspect` (library and binary) on generated OBJ and glTF assets, and `pamip gltf
//! --max-texel-density` dropping top levels.

use glam::{DVec2, DVec3};
use pamip::asset::inspect::{inspect, InspectOptions};
use pamip::asset::GltfOptions;
use pamip::encode::Codec;
use pamip::measure::density::TexelDensity;
use pamip::{Mesh, Method, Triangle};
use serde_json::{json, Value};

use crate::common;
use common::gltf::{asset, dds_of, images, png_of, run_gltf, write, Prim};

/// The p-quantile by its definition, the slow way: the smallest `d_T` such that the triangles
/// of density at most `d_T` hold at least `p` of the surface (less `1e-12` of it, as
/// `weighted_quantile` says: ties such as a symmetric chart's halves must not hang on
/// rounding).
fn brute_quantile(d: &[(f64, f64)], p: f64) -> f64 {
    let total: f64 = d.iter().map(|x| x.1).sum();
    d.iter()
        .map(|x| x.0)
        .filter(|&c| d.iter().filter(|y| y.0 <= c).map(|y| y.1).sum::<f64>() >= (p - 1e-12) * total)
        .fold(f64::INFINITY, f64::min)
}

/// Per triangle `(sqrt(W H a / A), A)`, from the corners (Heron's formula for `A`, the
/// shoelace formula for `a`).
fn brute_densities(mesh: &Mesh, w: usize, h: usize) -> Vec<(f64, f64)> {
    mesh.triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.pos.map(|p| p);
            let (x, y, z) = ((b - a).length(), (c - b).length(), (a - c).length());
            let s = 0.5 * (x + y + z);
            let area = (s * (s - x) * (s - y) * (s - z)).max(0.0).sqrt();
            let [p, q, r] = t.uv;
            let uv = 0.5 * ((q.x - p.x) * (r.y - p.y) - (r.x - p.x) * (q.y - p.y)).abs();
            (area > 1e-300 && uv > 0.0).then(|| (((w * h) as f64 * uv / area).sqrt(), area))
        })
        .collect()
}

#[test]
fn densities_agree_with_brute_force() {
    for (i, (mesh, w, h)) in [
        (common::atlas(), 64, 64),
        (common::atlas(), 256, 32),
        (common::square(3.0), 128, 128),
        (common::sparse(), 37, 91),
        (pamip::demo::mesh(), 512, 512),
    ]
    .into_iter()
    .enumerate()
    {
        let d = TexelDensity::of(&mesh, w, h);
        let b = brute_densities(&mesh, w, h);
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        for (name, got, p) in [
            ("p5", d.p5, 0.05),
            ("median", d.median, 0.5),
            ("p95", d.p95, 0.95),
        ] {
            let want = brute_quantile(&b, p);
            assert!(
                rel(got, want) < 1e-9,
                "mesh {i} {name}: {got} against {want}"
            );
        }
        let area: f64 = b.iter().map(|x| x.1).sum();
        assert!(rel(d.surface_area, area) < 1e-9);
        assert!(rel(d.surface_area, mesh.surface_area()) < 1e-9);
        assert!(d.p5 <= d.median && d.median <= d.p95 && d.min <= d.p5 && d.p95 <= d.max);
    }
}

/// A flat `side x side` square at `z`, mapped onto the UV rectangle `uv0 .. uv0 + uv_size`.
fn square(side: f64, uv0: DVec2, uv_size: DVec2, z: f64) -> Vec<Triangle> {
    let p = |x: f64, y: f64| DVec3::new(side * x, side * y, z);
    let t = |x: f64, y: f64| uv0 + uv_size * DVec2::new(x, y);
    vec![
        Triangle {
            pos: [p(0., 0.), p(1., 0.), p(1., 1.)],
            uv: [t(0., 0.), t(1., 0.), t(1., 1.)],
        },
        Triangle {
            pos: [p(0., 0.), p(1., 1.), p(0., 1.)],
            uv: [t(0., 0.), t(1., 1.), t(0., 1.)],
        },
    ]
}

#[test]
fn known_densities_and_charts() {
    // 3 m^2 at 64 texels/m and 1 m^2 at 256 texels/m of a 256 x 256 texture: a square of side
    // sqrt(3) on a quarter of the texture's side... at 64 texels/m it spans sqrt(3) * 64 texels.
    let s3 = 3f64.sqrt();
    let mut tris = square(s3, DVec2::ZERO, DVec2::splat(s3 * 64.0 / 256.0), 0.0);
    tris.extend(square(1.0, DVec2::splat(0.5), DVec2::ONE, 1.0));
    let d = TexelDensity::of(&Mesh { triangles: tris }, 256, 256);
    let near = |x: f64, y: f64| (x - y).abs() < 1e-9 * y;
    assert!(
        near(d.median, 64.0) && near(d.p5, 64.0) && near(d.p95, 256.0),
        "{d:?}"
    );
    assert!(near(d.surface_area, 4.0));
    assert_eq!(d.charts, 2);
    // The demo: a cylinder and a warped plane (one chart each) and six cube faces.
    assert_eq!(TexelDensity::of(&pamip::demo::mesh(), 64, 64).charts, 8);
}

/// The rest of a glTF asset with one base-colour texture (RGB noise, `size` square).
fn one_texture(size: usize, sampler: Value) -> Value {
    json!({
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [sampler],
        "images": images(&[png_of(&common::noise(size, size, 3, 5))]),
    })
}

#[test]
fn inspect_reports_uses_size_touched_texels_charts_and_density() {
    let dir = tempfile::tempdir().unwrap();
    // A 2 m square over the left half of a 64 x 64 texture (32 x 64 texels: 16 texels/m
    // across, 32 along v): touched exactly half, one chart, sqrt(16 * 32) texels/m.
    let tris = square(2.0, DVec2::ZERO, DVec2::new(0.5, 1.0), 0.0);
    let doc = asset(
        &[Prim::new(tris, 0)],
        one_texture(64, json!({"wrapS": 33071})),
    );
    let path = write(dir.path(), "half.gltf", &doc);
    let opts = InspectOptions {
        texel_density: Some(8.0),
        ..InspectOptions::default()
    };
    let r = inspect(&path, &opts, &Default::default()).unwrap();
    let e = &r.textures[0];
    assert_eq!((e.width, e.height, e.textures.clone()), (64, 64, vec![0]));
    assert_eq!(e.touched_texels, 32 * 64);
    assert_eq!(e.touched, 0.5);
    assert_eq!(e.density.charts, 1);
    assert!((e.density.median - (16.0f64 * 32.0).sqrt()).abs() < 1e-9);
    assert_eq!(e.uses[0].slot, "pbrMetallicRoughness.baseColorTexture");
    assert_eq!(e.edges.u, pamip::EdgeMode::Clamp);
    // 22.6 texels/m down to 8: a third of the size, two levels dropped (22.6 -> 11.3 -> 5.7).
    let target = e.target.unwrap();
    assert_eq!(target.size, [23, 23]);
    assert_eq!(target.levels_to_drop, 2);

    // An OBJ: the demo, with its MTL's texture, through the binary (table and JSON).
    pamip::demo::write_example(&pamip::demo::example(64), dir.path()).unwrap();
    let run = |args: &[&str]| {
        common::inputs::run_with_deadline(dir.path(), args, &[], std::time::Duration::from_secs(30))
    };
    let table = run(&["inspect", "demo.obj", "--texel-density", "10"]);
    assert_eq!(table.code, Some(0), "{}", table.stderr);
    assert!(
        table.stdout.contains("median") && table.stdout.contains("map_Kd"),
        "{}",
        table.stdout
    );
    let json = run(&["inspect", "demo.obj", "--json"]);
    let v: Value = serde_json::from_str(&json.stdout).unwrap();
    let obj = &v["textures"][0];
    assert_eq!(obj["density"]["charts"], 8);
    let want = TexelDensity::of(&pamip::demo::mesh(), 64, 64);
    assert!((obj["density"]["median"].as_f64().unwrap() - want.median).abs() < 1e-9 * want.median);
    // An OBJ without a texture: one line, status 2.
    std::fs::write(
        dir.path().join("bare.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
    )
    .unwrap();
    let bare = run(&["inspect", "bare.obj"]);
    assert_eq!(bare.code, Some(2));
    assert_eq!(bare.stderr.lines().count(), 1, "{}", bare.stderr);
    assert!(
        bare.stderr.contains("bare.obj") && bare.stderr.contains("--texture"),
        "{}",
        bare.stderr
    );
    let bad = run(&["inspect", "demo.obj", "--texel-density", "-3"]);
    assert_eq!(bad.code, Some(2), "{}", bad.stderr);
}

#[test]
fn max_texel_density_drops_top_levels() {
    let dir = tempfile::tempdir().unwrap();
    // A 1 m square over the whole 64 x 64 texture: 64 texels/m.
    let tris = square(1.0, DVec2::ZERO, DVec2::ONE, 0.0);
    let doc = asset(&[Prim::new(tris, 0)], one_texture(64, json!({})));
    let input = write(dir.path(), "s.gltf", &doc);
    let run = |name: &str, max: Option<f64>, codec: Codec| {
        let opts = GltfOptions {
            method: Method::PamBox,
            codec,
            max_texel_density: max,
            ..GltfOptions::default()
        };
        let out = dir.path().join(name);
        (run_gltf(&input, &out, &opts).unwrap(), out)
    };
    let (full, full_out) = run("full/s.gltf", None, Codec::None);
    let (cut, cut_out) = run("cut/s.gltf", Some(20.0), Codec::None);
    // 64 -> 32 -> 16 texels/m: two levels; level 2 of the chain becomes level 0.
    let (f, c) = (&full.images[0], &cut.images[0]);
    assert_eq!((f.levels_dropped, f.width, f.levels), (0, 64, 7));
    assert_eq!(
        (c.levels_dropped, c.width, c.height, c.levels),
        (2, 16, 16, 5)
    );
    assert_eq!(c.gpu_bytes_saved, 4 * (64 * 64 + 32 * 32));
    assert!((c.texel_density.median - 64.0).abs() < 1e-9);
    assert_eq!(dds_of(&cut_out, 0), dds_of(&full_out, 0)[2..].to_vec());
    assert!(c.bytes < f.bytes);
    // At the density itself nothing is dropped; far below it, all but the 1 x 1 level.
    assert_eq!(
        run("at/s.gltf", Some(64.0), Codec::None).0.images[0].levels_dropped,
        0
    );
    let (tiny, _) = run("tiny/s.glb", Some(1e-6), Codec::None);
    assert_eq!(
        (tiny.images[0].levels_dropped, tiny.images[0].levels),
        (6, 1)
    );
    // UASTC: the KTX2 reads back with its levels, level 0 being the fallback's level 2.
    let (u, u_out) = run("u/s.glb", Some(20.0), Codec::Uastc);
    assert_eq!(u.images[0].gpu_bytes_saved, 16 * (16 * 16 + 8 * 8));
    let checks = pamip::asset::verify::check_asset(&u_out).unwrap();
    assert_eq!((checks[0].dropped, checks[0].levels.len()), (2, 5));
    assert_eq!(checks[0].level0_rmse, None);
    // The option's bounds, and its place in the manifest's JSON (left out when unset, so
    // the stamps of earlier runs still match).
    let bad = GltfOptions {
        max_texel_density: Some(0.0),
        ..GltfOptions::default()
    };
    assert!(matches!(bad.check(), Err(pamip::Error::Usage(_))));
    let o: GltfOptions = serde_json::from_str(r#"{"max_texel_density": 20}"#).unwrap();
    assert_eq!(o.max_texel_density, Some(20.0));
    let default = serde_json::to_value(GltfOptions::default()).unwrap();
    assert!(default.get("max_texel_density").is_none());
}

/// `--max-texel-density` through the binary: `pamip gltf` says what each chain lost, `pamip
/// batch` (a directory with the option, a manifest whose asset has its own) reports the levels
/// dropped and the bytes saved per asset, and a target that is not a positive number is one
/// line naming the option, as `pamip inspect --texel-density` and the library say it.
#[test]
fn max_texel_density_in_gltf_batch_and_their_reports() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 64 texels/m (a 1 m square over a 64 x 64 texture): at most 20 drops 2 levels, 40 one.
    let tris = square(1.0, DVec2::ZERO, DVec2::ONE, 0.0);
    let doc = asset(&[Prim::new(tris, 0)], one_texture(64, json!({})));
    std::fs::create_dir_all(d.join("lib")).unwrap();
    write(&d.join("lib"), "s.gltf", &doc);
    let run = |args: &[&str]| {
        common::inputs::run_with_deadline(d, args, &[], std::time::Duration::from_secs(60))
    };
    let saved = |k: u64| (0..k).map(|i| 4 * (64 >> i) * (64 >> i)).sum::<u64>();

    let text = run(&[
        "gltf",
        "lib/s.gltf",
        "-o",
        "cli/s.gltf",
        "--codec",
        "none",
        "--max-texel-density",
        "20",
    ]);
    assert_eq!(text.code, Some(0), "{}", text.stderr);
    let line = format!(
        "2 top levels dropped (median 64 texels/m), {} bytes of GPU memory saved",
        saved(2)
    );
    assert!(text.stdout.contains(&line), "{}", text.stdout);
    let json = run(&[
        "gltf",
        "lib/s.gltf",
        "-o",
        "cli/j.gltf",
        "--codec",
        "none",
        "--max-texel-density",
        "20",
        "--json",
    ]);
    let v: Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(v["images"][0]["levels_dropped"], 2);
    assert_eq!(v["images"][0]["gpu_bytes_saved"], saved(2));
    assert_eq!(v["images"][0]["width"], 16);

    // batch over the directory, the option for every asset.
    let b = run(&[
        "batch",
        "lib",
        "-o",
        "bout",
        "--codec",
        "none",
        "--max-texel-density",
        "20",
        "--json",
    ]);
    assert_eq!(b.code, Some(0), "{}", b.stderr);
    let v: Value = serde_json::from_str(&b.stdout).unwrap();
    let o = &v["outcomes"][0];
    assert_eq!(
        (o["levels_dropped"].clone(), o["gpu_bytes_saved"].clone()),
        (json!(2), json!(saved(2)))
    );
    let table = run(&[
        "batch",
        "lib",
        "-o",
        "tout",
        "--codec",
        "none",
        "--max-texel-density",
        "20",
    ]);
    assert!(
        table.stdout.contains(&format!(
            "2 top levels dropped (--max-texel-density), {} bytes",
            saved(2)
        )),
        "{}",
        table.stdout
    );
    // A manifest: the asset's own target (40: one level) over the command line's (20).
    std::fs::write(
        d.join("m.json"),
        serde_json::to_vec(&json!({
            "out": "mout",
            "options": {"codec": "none"},
            "assets": [{"input": "lib/s.gltf", "options": {"max_texel_density": 40}}],
        }))
        .unwrap(),
    )
    .unwrap();
    let m = run(&["batch", "m.json", "--max-texel-density", "20", "--json"]);
    assert_eq!(m.code, Some(0), "{}", m.stderr);
    let v: Value = serde_json::from_str(&m.stdout).unwrap();
    assert_eq!(v["outcomes"][0]["levels_dropped"], 1);
    assert_eq!(v["outcomes"][0]["gpu_bytes_saved"], saved(1));
    // Up to date: nothing made, nothing dropped this time.
    let again = run(&["batch", "m.json", "--max-texel-density", "20", "--json"]);
    let v: Value = serde_json::from_str(&again.stdout).unwrap();
    assert_eq!(v["outcomes"][0]["status"], "up-to-date", "{}", again.stdout);
    assert_eq!(v["outcomes"][0]["levels_dropped"], 0);

    // Targets that are not positive numbers: one message, wherever given.
    let msg = "texel density 0 is not a positive number of texels per metre (such as 1024)";
    for (args, opt) in [
        (
            vec!["gltf", "lib/s.gltf", "--max-texel-density", "0"],
            "--max-texel-density <T>",
        ),
        (
            vec!["batch", "lib", "--max-texel-density", "0"],
            "--max-texel-density <T>",
        ),
        (
            vec!["inspect", "lib/s.gltf", "--texel-density", "0"],
            "--texel-density <T>",
        ),
    ] {
        let r = run(&args);
        assert_eq!(r.code, Some(2), "{args:?}");
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
        assert!(
            r.stderr.starts_with(&format!(
                "error: invalid value '0' for '{opt}': {msg}; see 'pamip {}",
                args[0]
            )),
            "{}",
            r.stderr
        );
    }
    for t in ["inf", "NaN", "abc"] {
        let r = run(&["inspect", "lib/s.gltf", "--texel-density", t]);
        assert_eq!(r.code, Some(2));
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
        assert!(
            r.stderr.contains("positive number of texels per metre"),
            "{}",
            r.stderr
        );
    }
    std::fs::write(
        d.join("bad.json"),
        r#"{"options": {"max_texel_density": -1}, "assets": ["lib/s.gltf"]}"#,
    )
    .unwrap();
    let r = run(&["batch", "bad.json"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("bad.json")
            && r.stderr
                .contains("texel density -1 is not a positive number"),
        "{}",
        r.stderr
    );
    let lib = InspectOptions {
        texel_density: Some(0.0),
        ..InspectOptions::default()
    };
    let e = inspect(&d.join("lib/s.gltf"), &lib, &Default::default()).unwrap_err();
    assert_eq!(e.to_string(), msg);
    // --texture and --edge name the glTF they do not apply to.
    let r = run(&["inspect", "lib/s.gltf", "--edge", "clamp"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr
            .starts_with("error: lib/s.gltf: --texture and --edge are for OBJ files"),
        "{}",
        r.stderr
    );
}
