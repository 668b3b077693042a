//! File sizes against Basis Universal's own mips: for each texture, pamip's UASTC KTX2 of every
//! method (`pamip generate ... --codec uastc`, or `pamip gltf --method M` for every texture of
//! a glTF asset) against `basisu -mipmap` on the same level 0 with the same settings (UASTC
//! level 2, zstd 18; `-linear` for data textures, `-normal_map` for normal maps, `-mip_clamp`
//! for clamped textures). Run by `scripts/compare-basisu --sizes`.
//!
//! ```sh
//! cargo run --release --example compare_sizes -- BASISU DEMO_OBJ [ASSETS]
//! ```
//!
//! Assets: the generated demo scene, and from `ASSETS` (default `../shared/assets`) when
//! present: Spot, Spot's charts on magenta (texels within one texel of the surface keep their
//! colour, the rest magenta, as `tests/it/methods.rs` makes its atlases; written here), Blub,
//! and every texture of Avocado and WaterBottle. `METHODS=box,pam-box` limits the methods
//! (`box` is always run); `ONLY=spot,demo` limits the assets (by name prefix).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::run;

use pamip::mesh::LoadOptions;
use pamip::{Edges, SurfaceMeasure};

/// How a texture is given to basisu.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Srgb,
    Linear,
    Normal,
}

/// One texture: its names and the level 0 basisu gets, as what.
#[derive(Clone)]
struct Texture {
    asset: String,
    label: String,
    png: PathBuf,
    role: Role,
    clamp: bool,
}

/// `basisu -mipmap` on `t`'s level 0: the file's bytes.
fn basisu_bytes(basisu: &Path, t: &Texture, dir: &Path) -> u64 {
    std::fs::create_dir_all(dir).unwrap();
    let out = dir.join("own.ktx2");
    let mut cmd = Command::new(basisu);
    cmd.current_dir(dir)
        .args(common::UASTC_2_BASISU)
        .arg("-mipmap");
    match t.role {
        Role::Srgb => {}
        Role::Linear => {
            cmd.arg("-linear");
        }
        Role::Normal => {
            cmd.arg("-normal_map");
        }
    }
    if t.clamp {
        cmd.arg("-mip_clamp");
    }
    cmd.arg("-file").arg(&t.png).arg("-output_file").arg(&out);
    run(&mut cmd);
    let n = std::fs::metadata(&out).unwrap().len();
    std::fs::remove_file(&out).unwrap();
    n
}

/// Spot's charts on magenta (see the module docs), written to `out`.
fn magenta(mesh: &Path, out: &Path) {
    let loaded = pamip::mesh::load(mesh, &LoadOptions::default()).unwrap();
    let tex = pamip::texture::load::load_texture(loaded.texture.as_ref().unwrap(), None).unwrap();
    let stored = tex.to_stored(&tex.image);
    let (w, h) = (stored.width, stored.height);
    let edges = loaded.edges.unwrap_or_default();
    let areas = SurfaceMeasure::measure(&loaded.mesh, w, h, edges, pamip::measure::Needs::AREAS)
        .unwrap()
        .texel_areas();
    let near = |x: usize, y: usize| {
        (-1i64..=1).any(|dy| {
            (-1i64..=1).any(|dx| {
                let (xx, yy) = (
                    edges.u.index(x as i64 + dx, w),
                    edges.v.index(y as i64 + dy, h),
                );
                areas[yy * w + xx] > 0.0
            })
        })
    };
    let img = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let (x, y) = (x as usize, y as usize);
        let t = stored.texel(x, y);
        let px = if near(x, y) {
            [t[0], t[1], t[2]]
        } else {
            [1.0, 0.0, 1.0]
        };
        image::Rgb(px.map(|v| (v * 255.0).round() as u8))
    });
    img.save(out).unwrap();
}

/// The textures of a glTF asset with the role each is processed as (its first use decides,
/// as in `pamip gltf`) and whether its sampler clamps, keyed by image file stem.
fn gltf_textures(gltf: &Path) -> Vec<(String, PathBuf, Role, bool)> {
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(gltf).unwrap()).unwrap();
    let mut roles: BTreeMap<u64, Role> = BTreeMap::new();
    for m in doc["materials"].as_array().unwrap() {
        let pbr = &m["pbrMetallicRoughness"];
        for (info, role) in [
            (&pbr["baseColorTexture"], Role::Srgb),
            (&pbr["metallicRoughnessTexture"], Role::Linear),
            (&m["normalTexture"], Role::Normal),
            (&m["occlusionTexture"], Role::Linear),
            (&m["emissiveTexture"], Role::Srgb),
        ] {
            if let Some(i) = info["index"].as_u64() {
                roles.entry(i).or_insert(role);
            }
        }
    }
    let dir = gltf.parent().unwrap();
    roles
        .into_iter()
        .map(|(i, role)| {
            let texture = &doc["textures"][i as usize];
            let source = texture["source"].as_u64().unwrap();
            let uri = doc["images"][source as usize]["uri"].as_str().unwrap();
            let png = dir.join(uri);
            let stem = png.file_stem().unwrap().to_string_lossy().into_owned();
            // GL_CLAMP_TO_EDGE.
            let clamp = texture["sampler"]
                .as_u64()
                .is_some_and(|s| doc["samplers"][s as usize]["wrapS"].as_u64() == Some(33071));
            (stem, png, role, clamp)
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: compare_sizes BASISU DEMO_OBJ [ASSETS]");
        std::process::exit(2);
    }
    let basisu = PathBuf::from(&args[0]);
    let demo = PathBuf::from(&args[1]);
    let assets = PathBuf::from(args.get(2).map_or("../shared/assets", String::as_str));
    let pamip = common::pamip_binary();
    let mut methods: Vec<String> = match std::env::var("METHODS") {
        Ok(m) => m.split(',').map(str::to_owned).collect(),
        Err(_) => pamip::Method::ALL
            .iter()
            .filter(|m| m.uses_surface())
            .map(|m| m.name().to_owned())
            .collect(),
    };
    methods.retain(|m| m != "box");
    methods.insert(0, "box".into());
    let only: Option<Vec<String>> = std::env::var("ONLY")
        .ok()
        .map(|o| o.split(',').map(str::to_owned).collect());
    let wanted = |name: &str| {
        only.as_ref()
            .is_none_or(|o| o.iter().any(|p| name.starts_with(p.as_str())))
    };
    let tmp = tempfile::tempdir().unwrap();
    let gen = |mesh: &Path, texture: Option<&Path>, m: &str, out: &Path| -> u64 {
        std::fs::remove_dir_all(out).ok();
        let mut cmd = Command::new(&pamip);
        cmd.arg("generate").arg(mesh);
        if let Some(t) = texture {
            cmd.arg("--texture").arg(t);
        }
        cmd.args(["-m", m, "-f", "ktx2", "-o"])
            .arg(out)
            .args(common::UASTC_2_PAMIP);
        run(&mut cmd);
        let f = std::fs::read_dir(out)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        std::fs::metadata(f).unwrap().len()
    };

    println!("| asset | texture | method | file bytes | vs box | vs basisu own mips |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let print = |t: &Texture, sizes: &[(String, u64)], basisu: u64| {
        let boxed = sizes[0].1 as f64;
        for (m, n) in sizes {
            println!(
                "| {} | {} | {m} | {n} | {:.3} | {:.3} |",
                t.asset,
                t.label,
                *n as f64 / boxed,
                *n as f64 / basisu as f64
            );
        }
        println!(
            "| {} | {} | basisu -mipmap | {basisu} | {:.3} | 1 |",
            t.asset,
            t.label,
            basisu as f64 / boxed
        );
    };

    // One-texture meshes through `pamip generate`.
    let spot = assets.join("spot/spot_triangulated.obj");
    let blub = assets.join("real/blub/blub_triangulated.obj");
    let mut singles: Vec<(PathBuf, Option<PathBuf>, Texture)> = Vec::new();
    let demo_png = demo.with_file_name("demo_texture.png");
    if wanted("demo") {
        singles.push((
            demo.clone(),
            None,
            Texture {
                asset: "demo".into(),
                label: "demo_texture".into(),
                png: demo_png,
                role: Role::Srgb,
                clamp: false,
            },
        ));
    }
    if spot.is_file() {
        if wanted("spot") {
            singles.push((
                spot.clone(),
                None,
                Texture {
                    asset: "spot".into(),
                    label: "spot_texture".into(),
                    png: assets.join("spot/spot_texture.png"),
                    role: Role::Srgb,
                    clamp: false,
                },
            ));
        }
        if wanted("magenta") {
            let png = tmp.path().join("spot_magenta.png");
            magenta(&spot, &png);
            singles.push((
                spot.clone(),
                Some(png.clone()),
                Texture {
                    asset: "magenta".into(),
                    label: "Spot's charts on magenta".into(),
                    png,
                    role: Role::Srgb,
                    clamp: false,
                },
            ));
        }
    } else {
        eprintln!("compare_sizes: no Spot at {} (skipped)", spot.display());
    }
    if blub.is_file() && wanted("blub") {
        let png = assets.join("real/blub/blub_texture.png");
        singles.push((
            blub.clone(),
            Some(png.clone()),
            Texture {
                asset: "blub".into(),
                label: "blub_texture".into(),
                png,
                role: Role::Srgb,
                clamp: false,
            },
        ));
    }
    for (mesh, texture, t) in &singles {
        let loaded = pamip::mesh::load(mesh, &LoadOptions::default()).unwrap();
        let edges: Edges = loaded.edges.unwrap_or_default();
        let t = Texture {
            clamp: edges.u == pamip::EdgeMode::Clamp,
            ..t.clone()
        };
        let out = tmp.path().join("out");
        let sizes: Vec<(String, u64)> = methods
            .iter()
            .map(|m| (m.clone(), gen(mesh, texture.as_deref(), m, &out)))
            .collect();
        let b = basisu_bytes(&basisu, &t, &tmp.path().join("basisu"));
        print(&t, &sizes, b);
    }

    // glTF assets through `pamip gltf`: one run per method, every texture.
    for name in ["Avocado", "WaterBottle"] {
        let gltf = assets.join(format!("real/{name}/{name}.gltf"));
        if !wanted(&name.to_lowercase()) {
            continue;
        }
        if !gltf.is_file() {
            eprintln!("compare_sizes: no {} (skipped)", gltf.display());
            continue;
        }
        let textures = gltf_textures(&gltf);
        let mut sizes: BTreeMap<String, Vec<(String, u64)>> = BTreeMap::new();
        for m in &methods {
            let out = tmp.path().join(format!("{name}-{m}"));
            std::fs::create_dir_all(&out).unwrap();
            run(Command::new(&pamip)
                .arg("gltf")
                .arg(&gltf)
                .args(["--method", m, "--out"])
                .arg(out.join(format!("{name}.gltf")))
                .args(common::UASTC_2_PAMIP));
            for (stem, ..) in &textures {
                let f = std::fs::read_dir(&out)
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .find(|p| p.to_string_lossy().ends_with(&format!("{stem}.ktx2")))
                    .unwrap_or_else(|| panic!("{name} {m}: no KTX2 for {stem}"));
                let n = std::fs::metadata(f).unwrap().len();
                sizes.entry(stem.clone()).or_default().push((m.clone(), n));
            }
            std::fs::remove_dir_all(&out).unwrap();
        }
        for (stem, png, role, clamp) in textures {
            let t = Texture {
                asset: name.into(),
                label: stem.clone(),
                png,
                role,
                clamp,
            };
            let b = basisu_bytes(&basisu, &t, &tmp.path().join("basisu"));
            print(&t, &sizes[&stem], b);
        }
    }
}
