//! The `pamip` binary end to end: outputs, JSON report, and bad input (exit status 2, one line
//! naming the file, nothing written).

use crate::common;
use common::inputs::ok;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn pamip(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .output()
        .expect("run pamip")
}

/// `pamip generate <mesh> <args>`.
fn generate(mesh: &Path, args: &[&str]) -> Output {
    pamip(&[&["generate", s(mesh)], args].concat())
}

/// A path as an argument.
fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small atlas scene on disk: OBJ + MTL + PNG, made by the library's own demo writer.
fn scene_in(dir: &Path) -> PathBuf {
    let ex = pamip::demo::example(64);
    pamip::demo::write_example(&ex, dir).unwrap();
    dir.join("demo.obj")
}

/// [`scene_in`] a new temporary directory: the directory, the OBJ and an output directory in
/// it (not made).
fn scene() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = scene_in(tmp.path());
    let out = tmp.path().join("out");
    (tmp, mesh, out)
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn generate_writes_every_level_and_a_ktx2_per_method() {
    let (_tmp, mesh, out) = scene();
    let to = s(&out);
    let args = [
        "--method", "box", "--method", "pam-box", "--out", to, "--json",
    ];
    let o = ok(generate(&mesh, &args));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(report["inputs"]["width"], 64);
    assert_eq!(report["inputs"]["color"], "srgb");
    let timings = report["timings"].as_object().unwrap();
    for k in ["load", "measure", "box", "pam-box", "write"] {
        assert!(timings[k].as_f64().unwrap() >= 0.0, "{k}");
    }
    let methods = report["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    let levels = methods[1]["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 7);
    assert_eq!(levels[6], serde_json::json!([1, 1]));

    let names = files(&out);
    for m in ["box", "pam-box"] {
        for l in 0..7 {
            assert!(
                names.contains(&format!("demo_texture.{m}.mip{l}.png")),
                "{m} {l}"
            );
        }
        let ktx = std::fs::read(out.join(format!("demo_texture.{m}.ktx2"))).unwrap();
        let r = ktx2::Reader::new(&ktx[..]).expect("valid KTX2");
        assert_eq!(r.header().level_count, 7);
        assert_eq!(r.header().format, Some(ktx2::Format::R8G8B8A8_SRGB));
        for (l, level) in r.levels().enumerate() {
            let s = (64usize >> l).max(1);
            assert_eq!(level.data.len(), s * s * 4);
        }
        // Level 2 of the PNG files and of the KTX2 hold the same texels.
        let png = image::open(out.join(format!("demo_texture.{m}.mip2.png")))
            .unwrap()
            .to_rgb8();
        let lv = r.levels().nth(2).unwrap().data;
        for (i, p) in png.pixels().enumerate() {
            assert_eq!(&p.0[..], &lv[4 * i..4 * i + 3]);
        }
    }
    // Nothing half-written is left behind.
    assert!(names.iter().all(|n| !n.contains(".tmp")));
}

/// `--json` reports every chain's trilinear objective and the least-squares solvers' reach;
/// `--tolerance` changes where they stop.
#[test]
fn json_reports_solver_and_objective() {
    let (tmp, mesh, _) = scene();
    let run = |tol: &str, out: &str| -> serde_json::Value {
        let out = tmp.path().join(out);
        let args = ["-f", "ktx2", "--json", "--tolerance", tol, "--out", s(&out)];
        let o = ok(generate(&mesh, &args));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let tight = run("1e-8", "tight");
    let loose = run("1e-2", "loose");
    let methods = |r: &serde_json::Value| r["methods"].as_array().unwrap().clone();
    assert_eq!(methods(&tight).len(), pamip::Method::ALL.len());
    let objective = |r: &serde_json::Value, name: &str| {
        methods(r).iter().find(|m| m["name"] == name).unwrap()["objective"]
            .as_f64()
            .unwrap()
    };
    let best = objective(&tight, "pam-trilinear");
    for m in methods(&tight) {
        let name = m["name"].as_str().unwrap();
        let e = m["objective"]
            .as_f64()
            .expect("every chain has an objective");
        assert!(e.is_finite() && e > 0.0, "{name}: {e}");
        // pam-trilinear minimises E (8-bit storage is not involved: E is of the chain as made).
        assert!(
            best <= e * (1.0 + 1e-9),
            "pam-trilinear {best} > {name} {e}"
        );
        let solver = &m["solver"];
        if name.starts_with("pam-bilinear")
            || name.starts_with("pam-trilinear")
            || name == "pam-render"
        {
            let r_tight = solver["relative_residual"].as_f64().unwrap();
            let its = |r: &serde_json::Value| -> u64 {
                let s = methods(r).into_iter().find(|m| m["name"] == name).unwrap();
                s["solver"]["iterations"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|i| i.as_u64().unwrap())
                    .sum()
            };
            let r_loose = methods(&loose)
                .into_iter()
                .find(|m| m["name"] == name)
                .unwrap()["solver"]["relative_residual"]
                .as_f64()
                .unwrap();
            assert!(
                r_tight <= 1e-8 && r_loose <= 1e-2,
                "{name}: {r_tight} {r_loose}"
            );
            assert!(its(&loose) < its(&tight), "{name}");
        } else {
            assert!(solver.is_null(), "{name}: {solver}");
        }
    }
    // A tolerance outside (0, 1) is refused before anything runs.
    let o = generate(&mesh, &["-m", "box", "--tolerance", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("tolerance"));
}

#[test]
fn linear_colour_and_png_only() {
    let (_tmp, mesh, out) = scene();
    let to = s(&out);
    ok(generate(
        &mesh,
        &[
            "-m", "tent", "--color", "linear", "--format", "png", "-o", to,
        ],
    ));
    let names = files(&out);
    assert_eq!(names.len(), 7);
    assert!(names.iter().all(|n| n.ends_with(".png")));
}

#[test]
fn srgb_and_linear_filtering_differ_as_expected() {
    // A black/white checker: averaging in linear light gives 0.5 linear = 188 in sRGB; averaging
    // the stored values gives 128.
    let tmp = tempfile::tempdir().unwrap();
    let mut img = image::RgbImage::new(4, 4);
    for (x, y, p) in img.enumerate_pixels_mut() {
        *p = if (x + y) % 2 == 0 {
            image::Rgb([255; 3])
        } else {
            image::Rgb([0; 3])
        };
    }
    img.save(tmp.path().join("c.png")).unwrap();
    let mesh = pamip::Mesh {
        triangles: common::square(1.0).triangles,
    };
    pamip::demo::write_obj(&mesh, &tmp.path().join("sq.obj"), "sq.mtl").unwrap();
    for (color, want) in [("srgb", 188u8), ("linear", 128u8)] {
        let out = tmp.path().join(color);
        let (texture, to) = (tmp.path().join("c.png"), s(&out));
        let texture = s(&texture);
        let args = [
            "-t", texture, "-m", "box", "-f", "png", "--color", color, "-o", to,
        ];
        ok(generate(&tmp.path().join("sq.obj"), &args));
        let mip2 = image::open(out.join("c.box.mip2.png")).unwrap().to_rgb8();
        assert_eq!(mip2.get_pixel(0, 0).0[0], want, "{color}");
    }
}

fn assert_clean_failure(args: &[&str], file: &str, what: &str, out: &Path) {
    let o = pamip(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(lines[0].contains(file), "names {file}: {err}");
    assert!(
        lines[0].to_lowercase().contains(what),
        "says '{what}': {err}"
    );
    assert!(!err.contains("panicked"));
    assert!(!out.exists(), "nothing written for {args:?}");
}

#[test]
fn bad_input_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("never");
    let o = out.to_str().unwrap();
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    let mesh = scene_in(d);
    let mesh = mesh.to_str().unwrap();

    // A missing mesh and a missing texture.
    assert_clean_failure(
        &["generate", &p("nope.obj"), "-o", o],
        "nope.obj",
        "cannot read",
        &out,
    );
    assert_clean_failure(
        &["generate", mesh, "-t", &p("nope.png"), "-o", o],
        "nope.png",
        "cannot read",
        &out,
    );
    // An image that is not one.
    std::fs::write(d.join("fake.png"), b"this is text").unwrap();
    assert_clean_failure(
        &["generate", mesh, "-t", &p("fake.png"), "-o", o],
        "fake.png",
        "not a supported image",
        &out,
    );
    // glTF: texture index out of range.
    let gltf = |buffer_uri: &str, len: usize| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{buffer_uri}","byteLength":{len}}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#
        )
    };
    std::fs::write(
        d.join("idx.gltf"),
        gltf(
            "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA",
            36,
        ),
    )
    .unwrap();
    assert_clean_failure(
        &["generate", &p("idx.gltf"), "--texture-index", "3", "-o", o],
        "idx.gltf",
        "out of range",
        &out,
    );
    // With the demo texture: a mesh without UVs, NaN coordinates, zero triangles, only
    // degenerate ones (nothing to measure), and a glTF with a broken buffer.
    let broken_buffer = gltf("data:application/octet-stream;base64,AAAA", 36);
    for (name, text, what) in [
        (
            "nouv.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "texture coordinates",
        ),
        (
            "nan.obj",
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
            "non-finite",
        ),
        ("empty.obj", "v 0 0 0\nvt 0 0\n", "no triangles"),
        (
            "flat.obj",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
            "nothing to measure",
        ),
        ("buf.gltf", broken_buffer.as_str(), "buffer"),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        let texture = p("demo_texture.png");
        assert_clean_failure(
            &["generate", &p(name), "-t", &texture, "-o", o],
            name,
            what,
            &out,
        );
    }
}

#[test]
fn outputs_beside_the_inputs_leave_the_inputs_alone() {
    let (tmp, mesh, _) = scene();
    let inputs = ["demo.obj", "demo.mtl", "demo_texture.png"];
    let before: Vec<Vec<u8>> = inputs
        .iter()
        .map(|n| std::fs::read(tmp.path().join(n)).unwrap())
        .collect();
    ok(generate(&mesh, &["-o", s(tmp.path())]));
    for (n, b) in inputs.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(tmp.path().join(n)).unwrap(),
            b,
            "{n} unchanged"
        );
    }
}

#[test]
fn every_command_has_help() {
    for cmd in [
        vec!["--help"],
        vec!["generate", "--help"],
        vec!["demo", "--help"],
        vec!["bench", "--help"],
    ] {
        let o = ok(pamip(&cmd));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Usage"), "{cmd:?}");
    }
    let o = pamip(&["generate", "--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--texture",
        "--method",
        "--edge",
        "--color",
        "--format",
        "--out",
        "--json",
    ] {
        assert!(text.contains(opt), "{opt}");
    }
}

#[test]
fn demo_runs_every_method() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let o = ok(pamip(&["demo", "--size", "32", "--out", s(&out)]));
    let names = files(&out);
    for m in pamip::Method::ALL {
        assert!(names.contains(&format!("demo_texture.{m}.ktx2")), "{m}");
    }
    assert!(names.contains(&"demo.obj".to_string()));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("demo.obj"));
}

/// `pamip bench --json`: one row per size and method, `box` always timed, ratios to it, and
/// the least-squares methods' iterations.
#[test]
fn bench_json_has_one_row_per_size_and_method() {
    let o = ok(pamip(&[
        "bench",
        "--sizes",
        "16,32",
        "-m",
        "pam-box",
        "-m",
        "pam-bilinear",
        "--repeat",
        "1",
        "--json",
    ]));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let rows = r["results"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "{r}");
    for (i, row) in rows.iter().enumerate() {
        let (size, method) = ([16, 32][i / 3], ["box", "pam-box", "pam-bilinear"][i % 3]);
        assert_eq!(row["size"], size);
        assert_eq!(row["method"], method);
        let secs = row["seconds"].as_f64().unwrap();
        let boxed = rows[i / 3 * 3]["seconds"].as_f64().unwrap();
        assert!(
            secs > 0.0 && row["peak_bytes"].as_u64().unwrap() > 0,
            "{row}"
        );
        let ratio = row["ratio_to_box"].as_f64().unwrap();
        assert!((ratio - secs / boxed).abs() <= 1e-9 * ratio, "{row}");
        let its = &row["iterations"];
        if method == "pam-bilinear" {
            let levels = pamip::image::level_count(size, size);
            assert_eq!(its.as_array().unwrap().len(), levels - 1, "{row}");
        } else {
            assert!(its.is_null(), "{row}");
        }
    }
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run pamip")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The parser's own errors (unknown options, bad values, missing arguments, unknown
/// commands) are one line like every other error, with clap's tip kept and a pointer to the
/// command's help, status 2; `--help` and `--version` still print in full on stdout.
#[test]
fn parse_errors_are_one_line() {
    for (args, start, end) in [
        (
            vec!["generate", "x.obj", "--frobnicate"],
            "error: unexpected argument '--frobnicate' found",
            "; see 'pamip generate --help'",
        ),
        (
            vec!["generate", "x.obj", "--gutter", "wide"],
            "error: invalid value 'wide' for '--gutter <N|full>'",
            "; see 'pamip generate --help'",
        ),
        (
            vec!["generate"],
            "error: the following required arguments were not provided: <MESH>",
            "; see 'pamip generate --help'",
        ),
        (
            vec!["eval", "--views", "-3"],
            "error: unexpected argument '-3' found; tip: to pass '-3' as a value, use '-- -3'",
            "; see 'pamip eval --help'",
        ),
        (
            vec!["bench", "--repeat", "0"],
            "error: invalid value '0' for '--repeat <REPEAT>': 0 is not in 1..=1000",
            "; see 'pamip bench --help'",
        ),
        (
            vec!["frob"],
            "error: unrecognized subcommand 'frob'",
            "; see 'pamip --help'",
        ),
        (
            vec![],
            "error: give a command: generate, demo, bench, eval, render, gltf, batch",
            "; see 'pamip --help'",
        ),
    ] {
        let o = pamip(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err:?}");
        assert!(err.starts_with(start), "{args:?}: {err:?}");
        assert!(err.trim_end().ends_with(end), "{args:?}: {err:?}");
    }
    let o = pamip(&["--version"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("pamip "));
}

/// `-f png -f png` is one format: every file planned, written and listed once.
#[test]
fn a_format_given_twice_is_written_and_listed_once() {
    let (_tmp, mesh, out) = scene();
    let to = s(&out);
    let args = [
        "-m", "box", "-f", "png", "-f", "ktx2", "-f", "png", "-o", to, "--json",
    ];
    let o = ok(generate(&mesh, &args));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let listed: Vec<&str> = r["methods"][0]["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    let mut unique = listed.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(listed.len(), unique.len(), "{listed:?}");
    assert_eq!(listed.len(), 7 + 1, "{listed:?}");
    assert_eq!(files(&out).len(), 8);
}

/// `--gutter N` far past the texture's size costs what a band of the size costs and gives the
/// same files (it used to sum 2N + 1 terms per row); every surface method, within 5 s.
#[test]
fn a_huge_gutter_is_the_texture_wide_band() {
    let tmp = tempfile::tempdir().unwrap();
    let ex = pamip::demo::example(256);
    pamip::demo::write_example(&ex, tmp.path()).unwrap();
    let mesh = tmp.path().join("demo.obj");
    let run = |gutter: &str| {
        let out = tmp.path().join(format!("g{gutter}"));
        let t = std::time::Instant::now();
        let methods = ["-m", "box", "-m", "pam-box", "-m", "pam-tent"];
        let args = ["--gutter", gutter, "-f", "ktx2", "-o", s(&out)];
        ok(generate(&mesh, &[&methods[..], &args].concat()));
        let secs = t.elapsed().as_secs_f64();
        let bytes: Vec<Vec<u8>> = ["box", "pam-box", "pam-tent"]
            .iter()
            .map(|m| std::fs::read(out.join(format!("demo_texture.{m}.ktx2"))).unwrap())
            .collect();
        (bytes, secs)
    };
    let (wide, _) = run("256");
    for huge in ["1000000000", "4294967295"] {
        let (b, secs) = run(huge);
        assert!(b == wide, "--gutter {huge} differs from --gutter 256");
        assert!(secs < 5.0, "--gutter {huge}: {secs:.1} s");
    }
    // And a narrow band is not the texture-wide one (the option does something).
    let (narrow, _) = run("0");
    assert!(
        narrow[1] != wide[1],
        "--gutter 0 is --gutter 256 for pam-box"
    );
    assert!(narrow[0] == wide[0], "box does not fill gutters");
}

/// `--uastc-rdo` with a codec it does not apply to is refused (it would change nothing).
#[test]
fn uastc_rdo_needs_uastc() {
    let (_tmp, mesh, out) = scene();
    for (codec, tail) in [
        (Some("bc7"), ", not bc7"),
        (Some("etc1s"), ", not etc1s"),
        (None, " (no --codec was given)"),
    ] {
        let mut args = vec!["-m", "box", "-f", "ktx2"];
        args.extend(codec.map(|c| ["--codec", c]).iter().flatten());
        args.extend(["--uastc-rdo", "2", "-o", s(&out)]);
        let o = generate(&mesh, &args);
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(
            stderr(&o),
            format!("error: --uastc-rdo 2 applies to --codec uastc only{tail}; use --codec uastc, or leave --uastc-rdo out\n")
        );
        assert!(!out.exists());
    }
}

/// A one-channel OpenEXR is a grey float texture (as a grey PNG is a grey texture), one with
/// `A` beside it grey-alpha: every method makes its chain, level 0 is the input bit for bit.
#[test]
fn one_channel_exr_is_grey() {
    use exr::prelude::*;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    scene_in(d);
    let (w, h) = (32usize, 32usize);
    let value = |k: usize, i: usize| {
        if k == 0 {
            (i % 7) as f32 * 0.37 - 0.5
        } else {
            0.25
        }
    };
    for names in [vec!["Y"], vec!["depth"], vec!["A", "Y"]] {
        let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = names
            .iter()
            .map(|n| {
                let k = usize::from(*n == "A");
                AnyChannel::new(
                    *n,
                    FlatSamples::F32((0..w * h).map(|i| value(k, i)).collect()),
                )
            })
            .collect();
        let img = Image::from_channels((w, h), AnyChannels::sort(channels));
        img.write().to_file(d.join("g.exr")).unwrap();
        let o = run_in(
            d,
            &[
                "generate", "demo.obj", "-t", "g.exr", "-f", "ktx2", "-o", "out", "--json",
            ],
        );
        assert!(o.status.success(), "{names:?}: {}", stderr(&o));
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(r["inputs"]["format"]["channels"], names.len(), "{names:?}");
        assert_eq!(r["inputs"]["format"]["depth"], "f32");
        assert_eq!(
            r["methods"].as_array().unwrap().len(),
            pamip::Method::ALL.len()
        );
        for m in pamip::Method::ALL {
            let ktx = std::fs::read(d.join(format!("out/g.{m}.ktx2"))).unwrap();
            let reader = ktx2::Reader::new(&ktx[..]).unwrap();
            let l0 = reader.levels().next().unwrap().data;
            let texels: Vec<f32> = l0
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect();
            for i in 0..w * h {
                let t = &texels[4 * i..4 * i + 4];
                assert_eq!(
                    t[0].to_bits(),
                    value(0, i).to_bits(),
                    "{names:?} {m} texel {i}"
                );
                let alpha = if names.len() == 2 { value(1, i) } else { 1.0 };
                assert_eq!(t[3], alpha, "{names:?} {m} texel {i}");
            }
        }
        std::fs::remove_dir_all(d.join("out")).unwrap();
    }
}
