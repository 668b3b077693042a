//! `pamip eval`: the report's schema, the page's links, the page in headless Chromium, the
//! method ranking on a scene with background between charts, and the CLI end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::inputs::ok;

use pamip::eval::{self, Options, Renderer, Scene};
use pamip::method::Method;
use pamip::texture::{BitDepth, StoredFormat, Texture};
use pamip::{ColorSpace, EdgeMode, Edges};

/// The small plane scene and options the report tests evaluate.
fn small_plane() -> (Scene, Options) {
    let scene = Scene::plane(None, 64, Edges::both(EdgeMode::Repeat), 1, 40.0);
    let opts = Options {
        methods: vec![Method::Box, Method::PamBox],
        distances: 3,
        size: 48,
        samples: 2,
        image_views: 2,
        renderer: Renderer::Software,
        ..Options::default()
    };
    (scene, opts)
}

fn small_plane_eval(dir: &Path) -> eval::Report {
    let (scene, opts) = small_plane();
    evaluate(&scene, &opts, dir)
}

/// An evaluation written into `dir` with a plan of its own, committed.
pub fn evaluate(scene: &eval::Scene, opts: &Options, dir: &Path) -> eval::Report {
    let plan = pamip::write::OutputPlan::new();
    eval::plan_outputs(scene, opts, dir, &plan).unwrap();
    let report = eval::evaluate(scene, opts, dir, &plan, &mut |_| {}).unwrap();
    plan.commit().unwrap();
    report
}

#[test]
fn report_json_has_the_documented_schema() {
    let dir = tempfile::tempdir().unwrap();
    let report = small_plane_eval(dir.path());
    let text = std::fs::read_to_string(dir.path().join("report.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let results = v["results"].as_array().unwrap();
    // 2 methods x 4 views x 3 distances, every one with pixels at this size.
    assert_eq!(results.len(), 2 * 4 * 3);
    assert_eq!(results.len(), report.results.len());
    let keys = [
        "method",
        "view",
        "distance",
        "rmse",
        "psnr",
        "rmse_linear",
        "flip",
        "mean_lod",
        "pixels",
    ];
    for r in results {
        let o = r.as_object().unwrap();
        let mut have: Vec<&str> = o.keys().map(|k| k.as_str()).collect();
        have.sort();
        let mut want = keys.to_vec();
        want.sort();
        assert_eq!(have, want);
        assert!(r["rmse"].as_f64().unwrap() >= 0.0);
        assert!(r["pixels"].as_u64().unwrap() > 0);
        assert!(r["psnr"].as_f64().unwrap() > 0.0);
        // FLIP is a mean over the compared pixels, in [0, 1], and some error is visible.
        let f = r["flip"].as_f64().unwrap();
        assert!(f > 0.0 && f <= 1.0, "{f}");
        assert!([1.0, 2.0, 4.0].contains(&r["distance"].as_f64().unwrap()));
    }
    // Distances increase the level of detail.
    let lod = |d: f64| {
        results
            .iter()
            .find(|r| r["view"] == "frontal" && r["distance"].as_f64() == Some(d))
            .unwrap()["mean_lod"]
            .as_f64()
            .unwrap()
    };
    assert!(lod(1.0) < lod(2.0) && lod(2.0) < lod(4.0));
    assert!(
        (lod(4.0) - lod(2.0) - 1.0).abs() < 0.2,
        "one level per doubling"
    );
    let summary = v["summary"].as_array().unwrap();
    assert_eq!(summary.len(), 2);
    for s in summary {
        for k in [
            "method",
            "rank",
            "rmse",
            "psnr",
            "rmse_linear",
            "rmse_pooled",
            "flip",
            "flip_pooled",
            "worse_than_box",
        ] {
            assert!(s.get(k).is_some(), "summary lacks {k}");
        }
    }
    // The overshoot of every method, per level 1..L (the plane's 64^2 texture: 6 levels);
    // pam-box stays within the local range of level 0 up to its rounding in linear light.
    let over = v["overshoot"].as_array().unwrap();
    assert_eq!(over.len(), 2);
    for o in over {
        let levels = o["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 6, "{o}");
        for l in levels {
            for k in [
                "level",
                "texels",
                "above_4",
                "above_16",
                "above_64",
                "max_steps",
            ] {
                assert!(l.get(k).is_some(), "overshoot lacks {k}");
            }
            if o["method"] == "pam-box" {
                assert!(l["max_steps"].as_f64().unwrap() <= 2.0, "{l}");
            }
        }
    }
    let b = summary.iter().find(|s| s["method"] == "box").unwrap();
    assert_eq!(b["worse_than_box"], 0);
    for k in [
        "scene",
        "methods",
        "views",
        "distances",
        "size",
        "samples",
        "renderer",
        "edges",
        "fov_y_deg",
    ] {
        assert!(v["settings"].get(k).is_some(), "settings lack {k}");
    }
    assert_eq!(v["settings"]["views"].as_array().unwrap().len(), 4);
    assert!(v["timings"]["total"].as_f64().unwrap() > 0.0);
}

/// Every `src="..."` and `href="..."` of the page.
fn links(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

#[test]
fn index_html_links_are_relative_and_exist() {
    let dir = tempfile::tempdir().unwrap();
    small_plane_eval(dir.path());
    let html = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    let l = links(&html);
    let imgs = l
        .iter()
        .filter(|s| s.ends_with(".png") || s.ends_with(".svg"));
    // Mean plot, 4 view plots, 2 views x 3 distances of strips.
    assert_eq!(imgs.count(), 1 + 4 + 2 * 3);
    for s in &l {
        if s == "data:," {
            continue;
        }
        assert!(
            !s.contains(':') && !s.starts_with('/') && !s.contains(".."),
            "not a relative link: {s}"
        );
        assert!(dir.path().join(s).is_file(), "missing {s}");
    }
    assert!(!html.contains("<script"), "the page needs no script");
    // The SVGs are plots with one line per method and a legend.
    let svg = std::fs::read_to_string(dir.path().join("plots/rmse_mean.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("pam-box") && svg.contains("polyline"));
}

fn which(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(name))
            .find(|f| f.is_file())
    })
}

#[test]
fn index_html_loads_in_headless_chromium_with_every_image_and_no_console_error() {
    let required = std::env::var("PAMIP_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1");
    let chromium = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| which("chromium"))
        .or_else(|| which("chromium-browser"));
    let (Some(chromium), Some(node)) = (chromium, which("node")) else {
        assert!(
            !required,
            "PAMIP_REQUIRE_CHROMIUM=1 but chromium or node is missing"
        );
        println!("skipped: needs chromium and node on PATH (.ci/run installs them)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    small_plane_eval(dir.path());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/chromium/check_html.mjs");
    let run = |page: &Path| {
        Command::new(&node)
            .arg(&script)
            .arg(page)
            .env("CHROMIUM", &chromium)
            .output()
            .unwrap()
    };
    let out = run(&dir.path().join("index.html"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("11 images, 11 loaded, 0 problems"),
        "{stdout}"
    );
    // The check itself catches a missing image and a script error.
    let bad = dir.path().join("bad.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><html><head><link rel=\"icon\" href=\"data:,\"></head><body>\
         <img src=\"plots/rmse_mean.svg\"><img src=\"images/missing.png\">\
         <script>console.error('boom')</script></body></html>",
    )
    .unwrap();
    let out = run(&bad);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("image not loaded: images/missing.png"),
        "{stdout}"
    );
    assert!(stdout.contains("boom"), "{stdout}");
}

#[test]
fn surface_methods_beat_box_where_background_lies_between_charts() {
    // The demo atlas: magenta between charts of very different densities. Box lets the
    // background into the charts' texels at distance; the surface methods do not.
    let ex = pamip::demo::example(128);
    let texture = Texture::from_stored(
        ex.texture.clone(),
        StoredFormat {
            depth: BitDepth::U8,
            channels: 3,
        },
        ColorSpace::Linear,
    );
    let scene = Scene::orbit(ex.mesh, texture, Edges::both(EdgeMode::Clamp), 3, 1, 40.0);
    let opts = Options {
        methods: vec![Method::Box, Method::BoxIgnore, Method::PamBox],
        distances: 4,
        size: 96,
        samples: 3,
        image_views: 0,
        renderer: Renderer::Software,
        ..Options::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let r = evaluate(&scene, &opts, dir.path());
    let get = |m: &str| r.summary.iter().find(|s| s.method == m).unwrap();
    for s in &r.summary {
        println!(
            "{} {:.5} worse than box in {:?} rows",
            s.method, s.rmse, s.worse_than_box
        );
    }
    assert!(get("pam-box").rmse < get("box").rmse);
    assert!(get("box-ignore").rmse < get("box").rmse);
    assert_eq!(r.summary.last().unwrap().method, "box");
}

#[test]
fn default_methods_follow_method_all() {
    let m = eval::default_methods();
    assert_eq!(m[0], Method::Box);
    assert!(m.contains(&Method::BoxIgnore) && m.contains(&Method::PamTent));
    assert!(!m.contains(&Method::Tent) && !m.contains(&Method::Lanczos3));
    assert_eq!(m.len(), Method::ALL.len() - 2);
}

/// `pamip <command> --scene plane <args> --out <out>`, which must succeed.
fn on_the_plane(command: &str, args: &[&str], out: &Path) -> Output {
    ok(Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args([command, "--scene", "plane"])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap())
}

#[test]
fn cli_eval_and_render_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let exe = env!("CARGO_BIN_EXE_pamip");
    let out = on_the_plane(
        "eval",
        &[
            "--plane-texture-size",
            "64",
            "--size",
            "40",
            "--distances",
            "2",
            "--samples",
            "2",
            "--images",
            "1",
            "-m",
            "box",
            "-m",
            "pam-box",
            "--json",
        ],
        &dir.path().join("ev"),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["summary"].as_array().unwrap().len(), 2);
    assert!(dir.path().join("ev/index.html").is_file());
    assert!(dir.path().join("ev/images/frontal_d2.png").is_file());
    assert!(!dir.path().join("ev/images/grazing_d1.png").exists());

    let png = dir.path().join("r.png");
    on_the_plane(
        "render",
        &[
            "--plane-texture-size",
            "32",
            "--size",
            "32",
            "--view",
            "1",
            "--truth",
            "--samples",
            "2",
        ],
        &png,
    );
    let img = image::open(&png).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (32, 32));
    let covered = img.pixels().filter(|p| p[3] == 255).count();
    assert!(covered > 10 && covered < 32 * 32, "{covered}");

    // Bad input: one line, status 2.
    let out = Command::new(exe)
        .args(["eval", "/nonexistent/mesh.obj", "--out"])
        .arg(dir.path().join("none"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!dir.path().join("none").exists());
}

/// Every file `evaluate` writes is one that `output_files` named before anything was built
/// (here every strip's truth covers pixels, so the two lists are equal).
#[test]
fn output_files_are_exactly_what_evaluate_writes() {
    let dir = tempfile::tempdir().unwrap();
    small_plane_eval(dir.path());
    let (scene, opts) = small_plane();
    let mut planned = eval::output_files(&scene, &opts, dir.path());
    planned.sort();
    let mut written = Vec::new();
    let mut stack = vec![dir.path().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                written.push(p);
            }
        }
    }
    written.sort();
    assert_eq!(written, planned);
}

/// `eval --tolerance` reaches the least-squares solver: a loose tolerance stops it early and
/// changes its chain's error, the image-space baseline's not at all.
#[test]
fn eval_tolerance_reaches_the_solver() {
    let dir = tempfile::tempdir().unwrap();
    let rmse = |tolerance: &str| -> Vec<(String, f64)> {
        let out = dir.path().join(format!("t{tolerance}"));
        let o = on_the_plane(
            "eval",
            &[
                "--plane-texture-size",
                "64",
                "--size",
                "32",
                "--distances",
                "3",
                "--samples",
                "1",
                "--images",
                "0",
                "-m",
                "box",
                "-m",
                "pam-bilinear",
                "--tolerance",
                tolerance,
                "--json",
            ],
            &out,
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let mut s: Vec<(String, f64)> = v["summary"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let m = s["method"].as_str().unwrap().to_string();
                (m, s["rmse"].as_f64().unwrap())
            })
            .collect();
        s.sort_by(|a, b| a.0.cmp(&b.0));
        s
    };
    let (tight, loose) = (rmse("1e-6"), rmse("0.9"));
    assert_eq!(tight[0], loose[0], "box does not solve");
    assert_eq!(tight[1].0, "pam-bilinear");
    assert_ne!(tight[1].1, loose[1].1, "the tolerance changed nothing");
}
