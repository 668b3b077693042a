//! `pamip eval --corpus` (the frozen content corpus, `pamip::eval::corpus`): the tables'
//! arithmetic against the rows, every scene deterministic and frozen, missing assets reported
//! (not a panic), the held-out split, and the shared truth of views that differ only in
//! anisotropy. Runs on assets the test makes itself (never the shared ones).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use pamip::eval::corpus::{
    self, content, CorpusMesh, CorpusOptions, CorpusReport, CorpusRow, MethodLine,
};
use pamip::eval::{self, Scene};
use pamip::method::Method;
use pamip::write::OutputPlan;
use pamip::{EdgeMode, Edges};

/// Small settings: every row is cheap, and the nearest ones still have >= 1024 pixels.
fn small(assets: &Path) -> CorpusOptions {
    CorpusOptions {
        methods: vec![
            Method::Kaiser,
            Method::PamBox,
            Method::PamBilinearConstrained,
        ],
        size: 64,
        samples: 2,
        distances: 3,
        generated_size: 64,
        ..CorpusOptions::frozen(assets)
    }
}

/// A stand-in for the shared assets: the demo atlas as `spot/spot_triangulated.obj` (with its
/// MTL and texture) and small PNGs of every size and channel count under `textures/`.
fn fake_assets(dir: &Path) -> PathBuf {
    let spot = dir.join("spot");
    pamip::demo::write_example(&pamip::demo::example(32), &spot).unwrap();
    std::fs::rename(spot.join("demo.obj"), spot.join("spot_triangulated.obj")).unwrap();
    let tex = dir.join("textures");
    std::fs::create_dir_all(&tex).unwrap();
    for (file, w, h, grey) in [
        ("astronaut.png", 24, 24, false),
        ("brick.png", 16, 16, true),
        ("grass.png", 16, 16, true),
        ("chelsea.png", 15, 10, false),
        ("coffee.png", 20, 12, false),
        ("page.png", 12, 7, true),
    ] {
        let f = |x: u32, y: u32, k: u32| ((x * 37 + y * 91 + k * 53) % 256) as u8;
        let img = if grey {
            image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(w, h, |x, y| {
                image::Luma([f(x, y, 0)])
            }))
        } else {
            image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(w, h, |x, y| {
                image::Rgb([f(x, y, 0), f(x, y, 1), f(x, y, 2)])
            }))
        };
        img.save(tex.join(file)).unwrap();
    }
    dir.to_path_buf()
}

fn run(specs: &[corpus::SceneSpec], opts: &CorpusOptions, out: &Path) -> CorpusReport {
    corpus::run(specs, opts, out, &mut |_| {}).unwrap()
}

#[test]
fn the_corpus_is_frozen() {
    let names: Vec<String> = corpus::scenes().into_iter().map(|s| s.name).collect();
    let want = [
        "spot-own",
        "spot-astronaut",
        "spot-brick",
        "spot-grass",
        "spot-chelsea",
        "spot-coffee",
        "spot-page",
        "spot-checker",
        "spot-text",
        "spot-noise",
        "plane-own",
        "plane-astronaut",
        "plane-brick",
        "plane-grass",
        "plane-chelsea",
        "plane-coffee",
        "plane-page",
        "plane-text",
        "plane-noise",
        "avocado-own",
        "waterbottle-own",
        "blub-own",
    ];
    assert_eq!(names, want);
    let o = CorpusOptions::frozen("x");
    assert!(o.is_frozen());
    assert_eq!(
        (o.size, o.samples, o.distances, o.generated_size),
        (512, 8, 8, 512)
    );
    assert!(!small(Path::new("x")).is_frozen());
    // The generated textures, texel for texel (FNV-1a of the 8-bit stored values): a change
    // to a generator, a seed or a size changes the corpus and fails here.
    let fnv = |img: &pamip::Image| {
        img.data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
            (h ^ u64::from(pamip::write::quantize_u8(x))).wrapping_mul(0x100_0000_01b3)
        })
    };
    let n = corpus::GENERATED_SIZE;
    let got = [
        fnv(&content::text(n, n, corpus::TEXT_SEED)),
        fnv(&content::noise(n, n, 3, corpus::NOISE_SEED)),
        fnv(&pamip::render::scene::plane_texture(n)),
    ];
    println!("{got:#x?}");
    assert_eq!(got, FROZEN_TEXTURES);
    // Views: Spot 8 directions x (trilinear, 16x), the plane's 4 plus the oblique pair.
    let spot: Vec<(String, u32)> = corpus::spot_views()
        .into_iter()
        .map(|v| (v.name, v.aniso))
        .collect();
    assert_eq!(spot.len(), 16);
    assert_eq!(spot[0], ("v0".to_string(), 1));
    assert_eq!(spot[1], ("v0-aniso16".to_string(), 16));
    let plane: Vec<String> = corpus::plane_views().into_iter().map(|v| v.name).collect();
    assert_eq!(
        plane,
        [
            "frontal",
            "grazing",
            "frontal-aniso16",
            "grazing-aniso16",
            "oblique",
            "oblique-aniso16"
        ]
    );
    let held: Vec<&String> = spot
        .iter()
        .map(|v| &v.0)
        .filter(|v| corpus::is_held_out(CorpusMesh::Spot, v))
        .collect();
    assert_eq!(
        held,
        [
            "v1",
            "v1-aniso16",
            "v3",
            "v3-aniso16",
            "v5",
            "v5-aniso16",
            "v7",
            "v7-aniso16"
        ]
    );
    let held: Vec<&String> = plane
        .iter()
        .filter(|v| corpus::is_held_out(CorpusMesh::Plane, v))
        .collect();
    assert_eq!(held, ["oblique", "oblique-aniso16"]);
}

/// FNV-1a of the generated text, noise and checker at the frozen size and seeds.
const FROZEN_TEXTURES: [u64; 3] = [
    0x8378_acb0_009e_2485,
    0xc5c3_dfae_4d62_b6e8,
    0x6292_2b27_ed34_f1e1,
];

#[test]
fn every_scene_loads_the_same_texels_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let assets = fake_assets(tmp.path());
    let opts = small(&assets);
    // The real assets (glTF and OBJ files as shipped) have no stand-in here: their scenes
    // skip when missing (missing_assets_are_reported_and_the_generated_scenes_run).
    let specs: Vec<corpus::SceneSpec> = corpus::scenes()
        .into_iter()
        .filter(|s| !matches!(s.mesh, CorpusMesh::Real(_)))
        .collect();
    let load = || corpus::load(&specs, &opts, &OutputPlan::new()).unwrap();
    let (a, b) = (load(), load());
    assert!(a.skipped.is_empty(), "{:?}", a.skipped);
    assert_eq!(a.scenes.len(), 19);
    for (x, y) in a.scenes.iter().zip(&b.scenes) {
        let name = &x.spec.name;
        assert_eq!(x.scene.texture.image, y.scene.texture.image, "{name}");
        assert_eq!(x.scene.texture.format, y.scene.texture.format, "{name}");
        assert_eq!(x.scene.views, y.scene.views, "{name}");
        assert_eq!(x.scene.mesh.triangles.len(), y.scene.mesh.triangles.len());
        let views = match x.spec.mesh {
            CorpusMesh::Spot | CorpusMesh::Real(_) => 16,
            CorpusMesh::Plane => 6,
        };
        assert_eq!(x.scene.views.len(), views, "{name}");
        assert_eq!(x.scene.edges, Edges::both(EdgeMode::Repeat));
    }
    let get = |n: &str| &a.scenes.iter().find(|s| s.spec.name == n).unwrap().scene;
    // The generated textures are the generators' output at the options' size and seeds.
    let n = opts.generated_size;
    let q = |img: pamip::Image| -> Vec<u8> {
        img.data
            .iter()
            .map(|&x| pamip::write::quantize_u8(x))
            .collect()
    };
    let stored = |s: &Scene| q(s.texture.to_stored(&s.texture.image));
    assert_eq!(
        stored(get("plane-text")),
        q(content::text(n, n, corpus::TEXT_SEED))
    );
    assert_eq!(stored(get("spot-text")), stored(get("plane-text")));
    assert_eq!(
        stored(get("spot-noise")),
        q(content::noise(n, n, 3, corpus::NOISE_SEED))
    );
    assert_eq!(
        stored(get("spot-checker")),
        q(pamip::render::scene::plane_texture(n))
    );
    assert_eq!(stored(get("plane-own")), stored(get("spot-checker")));
    // The asset textures are the files, at their own sizes and channel counts.
    let page = get("plane-page");
    assert_eq!(
        (page.texture.image.width, page.texture.image.height),
        (12, 7)
    );
    assert_eq!(page.texture.image.channels, 1);
    assert_eq!(get("spot-own").texture.image.width, 32);
    assert!(get("spot-chelsea")
        .texture_name
        .ends_with("textures/chelsea.png"));
}

#[test]
fn missing_assets_are_reported_and_the_generated_scenes_run() {
    let tmp = tempfile::tempdir().unwrap();
    let none = tmp.path().join("no-assets");
    let opts = small(&none);
    let out = tmp.path().join("out");
    let r = run(&corpus::scenes(), &opts, &out);
    let skipped: Vec<&str> = r.skipped.iter().map(|s| s.scene.as_str()).collect();
    assert_eq!(skipped.len(), 19, "{skipped:?}");
    assert!(skipped.iter().all(|s| s.starts_with("spot-")
        || ["avocado-own", "waterbottle-own", "blub-own"].contains(s)
        || [
            "plane-astronaut",
            "plane-brick",
            "plane-grass",
            "plane-chelsea",
            "plane-coffee",
            "plane-page"
        ]
        .contains(s)));
    for s in &r.skipped {
        let real = corpus::REAL_ASSETS
            .iter()
            .find(|a| s.scene == format!("{}-own", a.0));
        let want = if let Some(a) = real {
            none.join(a.1)
        } else if s.scene.starts_with("spot-") {
            none.join(corpus::SPOT_MESH)
        } else {
            none.join("textures")
                .join(format!("{}.png", &s.scene["plane-".len()..]))
        };
        assert_eq!(s.missing, want);
    }
    let ran: Vec<&str> = r.summary.scenes.iter().map(|s| s.scene.as_str()).collect();
    assert_eq!(ran, ["plane-own", "plane-text", "plane-noise"]);
    let md = std::fs::read_to_string(out.join("corpus.md")).unwrap();
    assert!(
        md.contains("SKIPPED spot-own:") && md.contains("not found"),
        "{md}"
    );
    assert!(md.contains("NOT the frozen corpus"));
    for f in ["corpus.json", "index.html", "scenes/plane-text/report.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // Nothing at all to run is an error naming the missing file, not an empty report.
    let only_spot = corpus::select(&["spot-*".to_string()]).unwrap();
    let err = corpus::run(&only_spot, &opts, &tmp.path().join("o2"), &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("spot_triangulated.obj: not found") && err.contains("--assets"),
        "{err}"
    );
    assert!(!tmp.path().join("o2").exists());
}

/// `box`'s RMSE per (scene, view, distance).
fn boxes(rows: &[CorpusRow]) -> HashMap<(String, String, u64), f64> {
    rows.iter()
        .filter(|r| r.row.method == "box")
        .map(|r| {
            (
                (
                    r.scene.clone(),
                    r.row.view.clone(),
                    r.row.distance.to_bits(),
                ),
                r.row.rmse,
            )
        })
        .collect()
}

/// A line recomputed from the rows, the way the issue states the targets.
fn expected(
    rows: &[&CorpusRow],
    b: &HashMap<(String, String, u64), f64>,
) -> (usize, f64, Option<f64>, usize, usize, usize) {
    let box_of = |r: &CorpusRow| {
        b[&(
            r.scene.clone(),
            r.row.view.clone(),
            r.row.distance.to_bits(),
        )]
    };
    let n = rows.len();
    let mean = rows.iter().map(|r| r.row.rmse).sum::<f64>() / n.max(1) as f64;
    let counted: Vec<&&CorpusRow> = rows.iter().filter(|r| r.row.pixels >= 1024).collect();
    let worst = counted
        .iter()
        .map(|r| r.row.rmse / box_of(r))
        .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))));
    let above_t = counted
        .iter()
        .filter(|r| r.row.rmse > 1.02 * box_of(r) + 1e-4)
        .count();
    let above_b = counted.iter().filter(|r| r.row.rmse > box_of(r)).count();
    (n, mean, worst, counted.len(), above_t, above_b)
}

fn check_line(l: &MethodLine, rows: &[&CorpusRow], b: &HashMap<(String, String, u64), f64>) {
    let (n, mean, worst, counted, above_t, above_b) = expected(rows, b);
    assert_eq!(l.rows, n, "{}", l.method);
    assert!(
        (l.mean_rmse - mean).abs() <= 1e-15 * mean.max(1.0),
        "{}",
        l.method
    );
    assert_eq!(l.counted, counted, "{}", l.method);
    assert_eq!(l.worst_ratio, worst, "{}", l.method);
    assert_eq!(l.above_target, above_t, "{}", l.method);
    assert_eq!(l.above_box, above_b, "{}", l.method);
}

#[test]
fn the_tables_follow_from_the_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let assets = fake_assets(tmp.path());
    let opts = small(&assets);
    let specs = corpus::select(&[
        "spot-own".to_string(),
        "spot-page".to_string(),
        "plane-*".to_string(),
    ])
    .unwrap();
    assert_eq!(specs.len(), 11);
    let out = tmp.path().join("out");
    let r = run(&specs, &opts, &out);
    assert!(r.skipped.is_empty());
    let b = boxes(&r.rows);
    // box is run although not asked for, first.
    let methods = ["box", "kaiser", "pam-box", "pam-bilinear-constrained"];
    assert_eq!(r.settings["methods"], serde_json::json!(methods));
    let (mut some_counted, mut some_not, mut some_above) = (false, false, false);
    for s in &r.summary.scenes {
        let mesh = if s.scene.starts_with("spot") {
            CorpusMesh::Spot
        } else {
            CorpusMesh::Plane
        };
        for (k, m) in methods.iter().enumerate() {
            let mine: Vec<&CorpusRow> = r
                .rows
                .iter()
                .filter(|x| x.scene == s.scene && x.row.method == *m)
                .collect();
            // Held out exactly where the corpus says, and every row in one of the two sets.
            for x in &mine {
                assert_eq!(x.held_out, corpus::is_held_out(mesh, &x.row.view));
            }
            let tune: Vec<&CorpusRow> = mine.iter().copied().filter(|x| !x.held_out).collect();
            let held: Vec<&CorpusRow> = mine.iter().copied().filter(|x| x.held_out).collect();
            assert!(!tune.is_empty() && !held.is_empty(), "{} {m}", s.scene);
            assert_eq!(s.tuning[k].method, *m);
            check_line(&s.tuning[k], &tune, &b);
            check_line(&s.held_out[k], &held, &b);
            some_counted |= mine.iter().any(|x| x.row.pixels >= 1024);
            some_not |= mine.iter().any(|x| x.row.pixels < 1024);
            some_above |= s.tuning[k].above_box > 0;
            if *m == "box" {
                assert_eq!(s.tuning[k].worst_ratio.unwrap_or(1.0), 1.0);
                assert_eq!((s.tuning[k].above_target, s.tuning[k].above_box), (0, 0));
                assert_eq!(s.tuning[k].mean_vs_box, Some(1.0));
            }
        }
    }
    // The test means something: rows on both sides of the pixel threshold, and losses to box.
    assert!(some_counted && some_not && some_above);
    // Corpus lines: means of the scenes' means, the worst of the worst, counts summed, and
    // "best" counts the scenes where the method's mean is the lowest.
    for (k, m) in methods.iter().enumerate() {
        for (line, pick) in [
            (&r.summary.corpus_tuning[k], 0),
            (&r.summary.corpus_held_out[k], 1),
        ] {
            let per: Vec<&MethodLine> = r
                .summary
                .scenes
                .iter()
                .map(|s| {
                    if pick == 0 {
                        &s.tuning[k]
                    } else {
                        &s.held_out[k]
                    }
                })
                .collect();
            let mean = per.iter().map(|l| l.mean_rmse).sum::<f64>() / per.len() as f64;
            assert!((line.mean_rmse - mean).abs() < 1e-15, "{m}");
            let worst = per
                .iter()
                .filter_map(|l| l.worst_ratio)
                .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))));
            assert_eq!(line.worst_ratio, worst, "{m}");
            assert_eq!(
                line.above_target,
                per.iter().map(|l| l.above_target).sum::<usize>()
            );
            assert_eq!(
                line.above_box,
                per.iter().map(|l| l.above_box).sum::<usize>()
            );
            assert_eq!(line.counted, per.iter().map(|l| l.counted).sum::<usize>());
            let best = r
                .summary
                .scenes
                .iter()
                .filter(|s| {
                    let ls = if pick == 0 { &s.tuning } else { &s.held_out };
                    ls.iter().all(|l| ls[k].mean_rmse <= l.mean_rmse)
                })
                .count();
            assert_eq!(line.best_scenes, Some(best), "{m}");
        }
    }
    // The files: the JSON holds the same summary, the Markdown one table per scene, and each
    // scene has its own report.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("corpus.json")).unwrap()).unwrap();
    assert_eq!(v["rows"].as_array().unwrap().len(), r.rows.len());
    // (Both through serde_json's text parser, whose floats may differ from the values in
    // their last bit.)
    let text = serde_json::to_string(&r.summary).unwrap();
    assert_eq!(
        v["summary"],
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    );
    let md = std::fs::read_to_string(out.join("corpus.md")).unwrap();
    for s in &specs {
        assert!(md.contains(&format!("## [{}](scenes/{}/index.html)", s.name, s.name)));
        let rep = out.join("scenes").join(&s.name).join("report.json");
        let rows: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(rep).unwrap()).unwrap();
        let n = r.rows.iter().filter(|x| x.scene == s.name).count();
        assert_eq!(rows["results"].as_array().unwrap().len(), n);
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("<a href=\"scenes/plane-own/index.html\">plane-own</a>"));
    // A corpus line per method in both the Markdown and the page.
    for m in methods {
        assert!(md.contains(&format!("| {m} |")), "{m}");
    }
}

#[test]
fn plane_own_is_pamip_eval_on_the_plane_and_shares_truths_exactly() {
    // The corpus's plane-own rows of the standard views are `pamip eval --scene plane`'s.
    let tmp = tempfile::tempdir().unwrap();
    let opts = small(&tmp.path().join("none"));
    let specs = corpus::select(&["plane-own".to_string()]).unwrap();
    let r = run(&specs, &opts, &tmp.path().join("c"));
    let scene = Scene::plane(
        None,
        opts.generated_size,
        Edges::both(EdgeMode::Repeat),
        16,
        40.0,
    );
    let eo = opts.eval_options();
    let single = crate::eval::evaluate(&scene, &eo, &tmp.path().join("e"));
    let corpus_rows: Vec<&eval::Row> = r
        .rows
        .iter()
        .filter(|x| !x.row.view.starts_with("oblique"))
        .map(|x| &x.row)
        .collect();
    assert_eq!(corpus_rows, single.results.iter().collect::<Vec<_>>());
    // A view evaluated alone (its own truth) and after a view with the same camera (whose
    // truth it reuses) gives the same rows, bit for bit.
    let mut alone = scene.clone();
    alone.views.retain(|v| v.name == "grazing-aniso16");
    let a = crate::eval::evaluate(&alone, &eo, &tmp.path().join("a"));
    let shared: Vec<&eval::Row> = single
        .results
        .iter()
        .filter(|x| x.view == "grazing-aniso16")
        .collect();
    assert_eq!(a.results.iter().collect::<Vec<_>>(), shared);
}

fn pamip() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pamip"))
}

#[test]
fn the_command_line_refuses_what_would_unfreeze_the_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let none = tmp.path().join("none");
    let run = |args: &[&str]| {
        let o = pamip().args(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let o = out.to_str().unwrap();
    let n = none.to_str().unwrap();
    // Settings that would change the numbers conflict with --corpus.
    for extra in [
        &["--size", "64"][..],
        &["--samples", "2"],
        &["--distances", "2"],
        &["--scene", "plane"],
        &["--views", "3"],
    ] {
        let mut args = vec!["eval", "--corpus", "--out", o];
        args.extend_from_slice(extra);
        let (code, err) = run(&args);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains("cannot be used with"), "{extra:?}: {err}");
    }
    // --scenes and --assets belong to --corpus.
    let (code, err) = run(&[
        "eval",
        "--scene",
        "plane",
        "--scenes",
        "plane-own",
        "--out",
        o,
    ]);
    assert_eq!(code, Some(2), "{err}");
    // An unknown scene, and a missing asset for a scene asked for by name: one line each.
    let (code, err) = run(&["eval", "--corpus", "--scenes", "plane-nothing", "--out", o]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("no corpus scene 'plane-nothing'") && err.contains("plane-own"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let (code, err) = run(&[
        "eval", "--corpus", "--assets", n, "--scenes", "spot-own", "--out", o,
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("spot_triangulated.obj: not found") && err.contains("--assets"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!out.exists());
}

/// The overshoot table (issue 19): on the generated scenes (the plane's checker with one-texel
/// lines, its text and its noise), pam-render meets the target at every level (no surface
/// texel beyond the local range of level 0 by more than 16 steps, at most 0.1% by more than
/// 4), while the unbounded least-squares fit does not; box and pam-box never leave it by more
/// than their rounding in linear light. The table in `corpus.md` says so.
#[test]
fn pam_render_meets_the_overshoot_target_on_the_generated_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let opts = CorpusOptions {
        methods: vec![Method::PamBox, Method::PamBilinear, Method::PamRender],
        generated_size: 128,
        ..small(&tmp.path().join("no-assets"))
    };
    let out = tmp.path().join("out");
    let specs = corpus::select(&["plane-*".to_string()]).unwrap();
    let r = run(&specs, &opts, &out);
    assert_eq!(r.overshoot.len(), 3);
    let mut unbounded = 0.0f64;
    for so in &r.overshoot {
        for o in &so.methods {
            assert_eq!(o.levels.len(), 7, "{} {}", so.scene, o.method);
            match o.method.as_str() {
                "pam-render" => {
                    assert!(o.meets_target(), "{} {o:?}", so.scene);
                    assert_eq!(o.max_steps(), 0.0, "{} {o:?}", so.scene);
                }
                "box" | "pam-box" => assert!(o.max_steps() <= 2.0, "{} {o:?}", so.scene),
                _ => unbounded = unbounded.max(o.max_steps()),
            }
        }
    }
    assert!(unbounded > 16.0, "pam-bilinear's overshoot: {unbounded}");
    let md = std::fs::read_to_string(out.join("corpus.md")).unwrap();
    assert!(md.contains("Overshoot beyond the local range"), "{md}");
}
