//! Hostile inputs for `pamip gltf` and `pamip batch`, through the binary, in the style of
//! `tests/corpus.rs`: each case must exit 2 with one line on stderr naming the file (or the
//! option), write nothing (no output, no temporary file, no directory), leave every input
//! byte-identical, never panic, and finish within 5 seconds. Every child runs under a deadline
//! (killed after 10 s), so that a hang fails its case instead of blocking the suite. Then what
//! `batch` must keep: the other assets, the old outputs and stamp of a failed rerun, one walk of
//! a directory with links back up.
//!
//! Every input is generated here. Cases with FIFOs are skipped (with a message) where `mkfifo`
//! is missing.
#![cfg(unix)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use serde_json::{json, Value};

use crate::common;
use common::inputs::{
    assert_no_failures, encode, make_special, refusal_problems, run_with_deadline, snapshot,
    square_bin, square_gltf, statuses, Entry, Run, SQUARE_UV,
};

/// A child still running after this is killed (a hang).
const DEADLINE: Duration = Duration::from_secs(10);
/// What a refusal may take.
const QUICK: Duration = Duration::from_secs(5);

// ---------------------------------------------------------------------------------------------
// Running pamip

fn pamip(dir: &Path, args: &[&str]) -> Run {
    run_with_deadline(dir, args, &[], DEADLINE)
}

fn mkfifo(p: &Path) -> bool {
    match Command::new("mkfifo").arg(p).status() {
        Ok(s) if s.success() => true,
        _ => {
            eprintln!("skipped: mkfifo is missing or failed");
            false
        }
    }
}

/// A special file of [`make_special`] (a FIFO, a socket, a device node of the test's own); `false`
/// (the case skipped, with a message) where it cannot be made.
fn special(p: &Path, kind: &str) -> bool {
    match make_special(p, kind) {
        Ok(()) => true,
        Err(why) => {
            eprintln!("skipped: {why}");
            false
        }
    }
}

/// What an output that is not a regular file is refused with, after "<file>: output is <what>".
const NOT_REGULAR: &str = "; pamip replaces only regular files (and writes through character devices such as /dev/null); choose another --out";

fn symlink(target: &str, link: &Path) {
    std::os::unix::fs::symlink(target, link).unwrap();
}

// ---------------------------------------------------------------------------------------------
// Inputs

fn png(w: u32, h: u32, seed: u8) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 29) as u8 ^ seed, (y * 17) as u8, seed.wrapping_mul(7)])
    });
    encode(img.into(), image::ImageFormat::Png)
}

fn grey_png(w: u32, h: u32) -> Vec<u8> {
    let img = image::GrayImage::from_fn(w, h, |x, y| image::Luma([(x * 20 + y * 9) as u8]));
    encode(img.into(), image::ImageFormat::Png)
}

const UV: [[f32; 2]; 4] = SQUARE_UV;

/// A textured square as `<name>.gltf` in `dir`, with its files beside it: the buffer
/// `<name>.bin`, the base colour `<name>.png` and the occlusion map `<name>_occ.png` (one
/// channel). `edit` changes the JSON before it is written.
fn write_asset(dir: &Path, name: &str, uv: [[f32; 2]; 4], edit: impl FnOnce(&mut Value)) {
    std::fs::create_dir_all(dir).unwrap();
    let bin = square_bin(uv);
    let mut doc = square_gltf(
        json!({
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
            "occlusionTexture": {"index": 1}
        }),
        json!([{"source": 0}, {"source": 1}]),
        json!([{"uri": format!("{name}.png")}, {"uri": format!("{name}_occ.png")}]),
        json!({"byteLength": bin.len(), "uri": format!("{name}.bin")}),
    );
    edit(&mut doc);
    std::fs::write(
        dir.join(format!("{name}.gltf")),
        serde_json::to_vec(&doc).unwrap(),
    )
    .unwrap();
    std::fs::write(dir.join(format!("{name}.bin")), bin).unwrap();
    std::fs::write(
        dir.join(format!("{name}.png")),
        png(16, 16, name.len() as u8),
    )
    .unwrap();
    std::fs::write(dir.join(format!("{name}_occ.png")), grey_png(16, 16)).unwrap();
}

fn plain(dir: &Path, name: &str) {
    write_asset(dir, name, UV, |_| {});
}

fn write_json(p: &Path, v: Value) {
    std::fs::write(p, serde_json::to_vec(&v).unwrap()).unwrap();
}

/// UVs far beyond 2^24 (the measurement's coordinate limit).
const UV_HUGE: [[f32; 2]; 4] = [[0., 0.], [1., 0.], [3e7, 1.], [0., 1.]];
/// UVs that wrap the texture 10^10 times (past the cell-visit limit).
const UV_TILES: [[f32; 2]; 4] = [[-1e5, -1e5], [1e5, -1e5], [1e5, 1e5], [-1e5, 1e5]];

// ---------------------------------------------------------------------------------------------
// The corpus

type Setup = Box<dyn Fn(&Path) -> bool>;

struct Case {
    name: &'static str,
    /// Makes the case's files; `false`: the case cannot run here (skipped).
    setup: Setup,
    args: Vec<String>,
    /// What the error line must contain (the file or the option at fault, and the problem).
    names: Vec<String>,
}

fn case(
    name: &'static str,
    setup: impl Fn(&Path) -> bool + 'static,
    args: &[&str],
    names: &[&str],
) -> Case {
    Case {
        name,
        setup: Box::new(setup),
        args: args.iter().map(|s| s.to_string()).collect(),
        names: names.iter().map(|s| s.to_string()).collect(),
    }
}

/// Runs every case in its own directory; returns the problems found.
fn check(cases: Vec<Case>) -> Vec<String> {
    let mut failures = Vec::new();
    for c in &cases {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        if !(c.setup)(d) {
            continue;
        }
        let before = snapshot(d);
        let ds = d.to_str().unwrap();
        let args: Vec<String> = c.args.iter().map(|a| a.replace("{d}", ds)).collect();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = pamip(d, &args);
        let mut problems = refusal_problems(&r, d, &before, Some(QUICK));
        let lines: Vec<&str> = r.stderr.lines().collect();
        if lines.len() != 1 || !lines[0].starts_with("error: ") {
            problems.push(format!("stderr is not one error line: {:?}", r.stderr));
        }
        for n in &c.names {
            let n = n.replace("{d}", ds);
            if !r.stderr.contains(&n) {
                problems.push(format!("stderr {:?} does not name {n:?}", r.stderr));
            }
        }
        let all = format!("{}{}", r.stdout, r.stderr);
        if all.contains("panicked") || all.contains("internal error") || all.contains("a bug") {
            problems.push(format!("panicked: {all:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {}", c.name, problems.join("; ")));
        }
    }
    failures
}

fn gltf_cases() -> Vec<Case> {
    let long = format!("new/{}.gltf", "a".repeat(251));
    vec![
        // Inputs destroyed.
        case(
            "output is the asset",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "-o", "a.gltf"],
            &["a.gltf: output would overwrite an input"],
        ),
        case(
            "output is its texture",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "-o", "a.png"],
            &["a.png: output would overwrite an input"],
        ),
        case(
            "output is its buffer",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "-o", "a.bin"],
            &["a.bin: output would overwrite an input"],
        ),
        case(
            "output is a symlink to the asset",
            |d| {
                plain(d, "a");
                symlink("a.gltf", &d.join("l.gltf"));
                true
            },
            &["gltf", "a.gltf", "-o", "l.gltf"],
            &["l.gltf: output would overwrite an input"],
        ),
        case(
            "output climbs onto the texture",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("s")).unwrap();
                true
            },
            &["gltf", "a.gltf", "-o", "s/../a.png"],
            &["s/../a.png: output would overwrite an input"],
        ),
        case(
            "a copy lands on the texture through a symlink",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("s")).unwrap();
                symlink("../a.png", &d.join("s/a.png"));
                true
            },
            &["gltf", "a.gltf", "-o", "s/o.gltf"],
            &["s/a.png: output would overwrite an input"],
        ),
        case(
            "a new image's name is the texture of another asset's output",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("o")).unwrap();
                // o/x.gltf's new base colour would be o/x_a.dds: here a link to the input.
                symlink("../a.png", &d.join("o/x_a.dds"));
                true
            },
            &["gltf", "a.gltf", "--codec", "bc7", "-o", "o/x.gltf"],
            &["o/x_a.dds: output would overwrite an input"],
        ),
        // Outputs that are not regular files: refused before any chain, never replaced.
        case(
            "output is a FIFO",
            |d| {
                plain(d, "a");
                special(&d.join("o.glb"), "fifo")
            },
            &["gltf", "a.gltf", "-o", "o.glb"],
            &[&format!("o.glb: output is a FIFO{NOT_REGULAR}")],
        ),
        case(
            "output is a socket",
            |d| {
                plain(d, "a");
                special(&d.join("o.gltf"), "socket")
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &[&format!("o.gltf: output is a socket{NOT_REGULAR}")],
        ),
        case(
            "output is a block device",
            |d| {
                plain(d, "a");
                special(&d.join("o.glb"), "block")
            },
            &["gltf", "a.gltf", "-o", "o.glb"],
            &[&format!("o.glb: output is a block device{NOT_REGULAR}")],
        ),
        case(
            "output is a link to a FIFO",
            |d| {
                plain(d, "a");
                symlink("f", &d.join("o.glb"));
                special(&d.join("f"), "fifo")
            },
            &["gltf", "a.gltf", "-o", "o.glb"],
            &["o.glb: output is a symbolic link to a FIFO (", "/f)"],
        ),
        case(
            "a copied buffer beside the output is a FIFO",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("o")).unwrap();
                special(&d.join("o/a.bin"), "fifo")
            },
            &["gltf", "a.gltf", "-o", "o/x.gltf"],
            &[&format!("o/a.bin: output is a FIFO{NOT_REGULAR}")],
        ),
        case(
            "a copied image beside the output is a block device",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("o")).unwrap();
                special(&d.join("o/a_occ.png"), "block")
            },
            &["gltf", "a.gltf", "-o", "o/x.gltf"],
            &[&format!(
                "o/a_occ.png: output is a block device{NOT_REGULAR}"
            )],
        ),
        case(
            "a new KTX2 image beside the output is a socket",
            |d| {
                plain(d, "a");
                special(&d.join("x_a.ktx2"), "socket")
            },
            &["gltf", "a.gltf", "-o", "x.gltf"],
            &[&format!("x_a.ktx2: output is a socket{NOT_REGULAR}")],
        ),
        case(
            "a new DDS image beside the output links to a FIFO",
            |d| {
                plain(d, "a");
                symlink("f", &d.join("x_a_occ.dds"));
                special(&d.join("f"), "fifo")
            },
            &["gltf", "a.gltf", "--codec", "bc7", "-o", "x.gltf"],
            &["x_a_occ.dds: output is a symbolic link to a FIFO ("],
        ),
        case(
            "a GLB input's buffer beside a .gltf output is a FIFO",
            |d| {
                plain(d, "a");
                let r = pamip(d, &["gltf", "a.gltf", "--codec", "none", "-o", "g/a.glb"]);
                assert_eq!(r.code, Some(0), "{}", r.stderr);
                special(&d.join("x.bin"), "fifo")
            },
            &["gltf", "g/a.glb", "-o", "x.gltf"],
            &[&format!("x.bin: output is a FIFO{NOT_REGULAR}")],
        ),
        case(
            "--uastc-rdo with no texture in UASTC",
            |d| {
                plain(d, "a");
                true
            },
            &[
                "gltf",
                "a.gltf",
                "--codec",
                "bc7",
                "--uastc-rdo",
                "1",
                "-o",
                "o.gltf",
            ],
            &["--uastc-rdo 1 applies to UASTC only, and --codec bc7 encodes no texture in UASTC"],
        ),
        // Panics.
        case(
            "UV beyond 2^24",
            |d| {
                write_asset(d, "a", UV_HUGE, |_| {});
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.gltf: ", "beyond the supported range"],
        ),
        case(
            "UV beyond 2^24, method box",
            |d| {
                write_asset(d, "a", UV_HUGE, |_| {});
                true
            },
            &["gltf", "a.gltf", "-m", "box", "-o", "o.gltf"],
            &["a.gltf: ", "beyond the supported range"],
        ),
        case(
            "cell-visit limit",
            |d| {
                write_asset(d, "a", UV_TILES, |_| {});
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.gltf: the surface measurement would visit more than"],
        ),
        case(
            "cell-visit limit, pam-trilinear",
            |d| {
                write_asset(d, "a", UV_TILES, |_| {});
                true
            },
            &["gltf", "a.gltf", "-m", "pam-trilinear", "-o", "o.gltf"],
            &["a.gltf: the surface measurement would visit more than"],
        ),
        // Hangs.
        case(
            "the asset is a FIFO",
            |d| mkfifo(&d.join("f.gltf")),
            &["gltf", "f.gltf", "-o", "o.gltf"],
            &["f.gltf: cannot read: not a regular file"],
        ),
        case(
            "the texture is a FIFO",
            |d| {
                plain(d, "a");
                std::fs::remove_file(d.join("a.png")).unwrap();
                mkfifo(&d.join("a.png"))
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.png: cannot read: not a regular file"],
        ),
        case(
            "the texture is a FIFO, output elsewhere (copied)",
            |d| {
                plain(d, "a");
                std::fs::remove_file(d.join("a_occ.png")).unwrap();
                mkfifo(&d.join("a_occ.png"))
            },
            &["gltf", "a.gltf", "-o", "out/o.gltf"],
            &["a_occ.png: cannot read: not a regular file"],
        ),
        case(
            "the buffer is a FIFO",
            |d| {
                plain(d, "a");
                std::fs::remove_file(d.join("a.bin")).unwrap();
                mkfifo(&d.join("a.bin"))
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.bin): cannot read: not a regular file"],
        ),
        case(
            "the asset is /dev/zero",
            |_| true,
            &["gltf", "/dev/zero", "-o", "o.gltf"],
            &["/dev/zero: cannot read: not a regular file"],
        ),
        case(
            "the buffer is /dev/zero",
            |d| {
                write_asset(d, "a", UV, |v| v["buffers"][0]["uri"] = json!("/dev/zero"));
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["/dev/zero", "not a regular file"],
        ),
        // Half-done outputs.
        case(
            "output is the current directory",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "-o", "."],
            &[".: output is a directory"],
        ),
        case(
            "output is a directory",
            |d| {
                plain(d, "a");
                std::fs::create_dir(d.join("x.gltf")).unwrap();
                true
            },
            &["gltf", "a.gltf", "-o", "x.gltf"],
            &["x.gltf: output is a directory"],
        ),
        case(
            "too long a file name",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "-o", &long],
            &["new/aaaaaaaa", "cannot write"],
        ),
        // Accepted nonsense.
        case(
            "{}",
            |d| {
                std::fs::write(d.join("x.gltf"), "{}").unwrap();
                true
            },
            &["gltf", "x.gltf", "-o", "o.gltf"],
            &["x.gltf: not a valid glTF 2.0 file"],
        ),
        case(
            "[]",
            |d| {
                std::fs::write(d.join("x.gltf"), "[]").unwrap();
                true
            },
            &["gltf", "x.gltf", "-o", "o.gltf"],
            &["x.gltf: not a valid glTF 2.0 file"],
        ),
        case(
            "null",
            |d| {
                std::fs::write(d.join("x.gltf"), "null").unwrap();
                true
            },
            &["gltf", "x.gltf", "-o", "o.gltf"],
            &["x.gltf: not a valid glTF 2.0 file"],
        ),
        case(
            "null as a .glb",
            |d| {
                std::fs::write(d.join("x.glb"), "null").unwrap();
                true
            },
            &["gltf", "x.glb", "-o", "o.glb"],
            &["x.glb: not a valid glTF 2.0 file"],
        ),
        case(
            "a material's texture index out of range",
            |d| {
                write_asset(d, "a", UV, |v| {
                    v["materials"][0]["occlusionTexture"]["index"] = json!(7)
                });
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.gltf: not a valid glTF 2.0 file", "occlusionTexture"],
        ),
        case(
            "a texture's image out of range",
            |d| {
                write_asset(d, "a", UV, |v| v["textures"][1]["source"] = json!(9));
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.gltf: not a valid glTF 2.0 file"],
        ),
        case(
            "no textures, but invalid",
            |d| {
                write_asset(d, "a", UV, |v| {
                    v.as_object_mut().unwrap().remove("textures");
                    v.as_object_mut().unwrap().remove("materials");
                    v["meshes"][0]["primitives"][0]["indices"] = json!(5);
                });
                true
            },
            &["gltf", "a.gltf", "-o", "o.gltf"],
            &["a.gltf: not a valid glTF 2.0 file"],
        ),
        // Options.
        case(
            "memory budget too small",
            |d| {
                plain(d, "a");
                true
            },
            &["gltf", "a.gltf", "--max-memory", "1MiB", "-o", "o.gltf"],
            &["--max-memory"],
        ),
    ]
}

#[test]
fn gltf_refuses_hostile_inputs_cleanly() {
    let cases = gltf_cases();
    let n = cases.len();
    assert_no_failures(&check(cases), n);
}

/// The manifest `m.json` with `v`, and the asset `lib/a.gltf`.
fn manifest(v: Value) -> impl Fn(&Path) -> bool {
    move |d: &Path| {
        plain(&d.join("lib"), "a");
        write_json(&d.join("m.json"), v.clone());
        true
    }
}

fn batch_cases() -> Vec<Case> {
    let long = format!("{}.gltf", "a".repeat(251));
    vec![
        // Inputs destroyed.
        case("the second asset writes over the first's buffer and texture", |d| {
            plain(&d.join("lib/a"), "a");
            plain(&d.join("lib/b"), "a");
            write_json(&d.join("m.json"), json!({"out": ".", "assets": [
                {"input": "lib/a/a.gltf", "output": "build/a.gltf"},
                {"input": "lib/b/a.gltf", "output": "lib/a/x.gltf"}
            ]}));
            true
        }, &["batch", "m.json"], &["m.json: assets[1] (lib/b/a.gltf): ", "lib/a/a.bin: output would overwrite an input"]),
        case("an output over the manifest", manifest(json!({"out": ".", "assets": [{"input": "lib/a.gltf", "output": "m.json"}]})),
            &["batch", "m.json"], &["m.json: assets[0] (lib/a.gltf): ", "output would overwrite an input"]),
        case("an output over its own input", manifest(json!({"out": ".", "assets": ["lib/a.gltf"]})),
            &["batch", "m.json"], &["m.json: assets[0] (lib/a.gltf): ", "output would overwrite an input"]),
        case("the directory is its own --out", |d| { plain(&d.join("lib"), "a"); true },
            &["batch", "lib", "-o", "lib"], &["lib: a.gltf: ", "output would overwrite an input"]),
        case("two assets on one output", |d| {
            plain(&d.join("lib"), "a");
            plain(&d.join("lib"), "b");
            write_json(&d.join("m.json"), json!({"assets": [
                {"input": "lib/a.gltf", "output": "x.gltf"},
                {"input": "lib/b.gltf", "output": "y/../x.gltf"}
            ]}));
            true
        }, &["batch", "m.json"], &["m.json: assets[1] (lib/b.gltf): ", "two outputs would be the same file"]),
        // Outputs that are not regular files: the whole batch refused before any asset runs.
        case("an asset's output is a FIFO", |d| {
            plain(&d.join("lib"), "a");
            plain(&d.join("lib"), "b");
            std::fs::create_dir(d.join("out")).unwrap();
            special(&d.join("out/b.gltf"), "fifo")
        }, &["batch", "lib", "-o", "out"], &[&format!("out/b.gltf: output is a FIFO{NOT_REGULAR}")]),
        case("an asset's new image is a link to a block device", |d| {
            plain(&d.join("lib"), "a");
            std::fs::create_dir(d.join("out")).unwrap();
            symlink("../blk", &d.join("out/a_a.ktx2"));
            special(&d.join("blk"), "block")
        }, &["batch", "lib", "-o", "out"], &["out/a_a.ktx2: output is a symbolic link to a block device ("]),
        // Panics.
        case("UV beyond 2^24", |d| { write_asset(&d.join("lib"), "a", UV_HUGE, |_| {}); true },
            &["batch", "lib", "-o", "out"], &["1 of 1 assets failed", "lib/a.gltf: ", "beyond the supported range"]),
        case("cell-visit limit", |d| { write_asset(&d.join("lib"), "a", UV_TILES, |_| {}); true },
            &["batch", "lib", "-o", "out"], &["1 of 1 assets failed", "lib/a.gltf: the surface measurement would visit more than"]),
        // Hangs.
        case("the manifest is a FIFO", |d| mkfifo(&d.join("m.json")), &["batch", "m.json"], &["m.json: cannot read: not a regular file"]),
        case("the manifest is /dev/zero", |_| true, &["batch", "/dev/zero"], &["/dev/zero: cannot read: not a regular file"]),
        case("an asset is a FIFO", |d| {
            write_json(&d.join("m.json"), json!({"assets": ["lib/f.gltf"]}));
            std::fs::create_dir(d.join("lib")).unwrap();
            mkfifo(&d.join("lib/f.gltf"))
        }, &["batch", "m.json"], &["1 of 1 assets failed", "lib/f.gltf: cannot read: not a regular file"]),
        case("an asset is /dev/zero", manifest(json!({"assets": [{"input": "/dev/zero", "output": "z.gltf"}]})),
            &["batch", "m.json"], &["1 of 1 assets failed", "/dev/zero: cannot read: not a regular file"]),
        case("an asset's texture is a FIFO", |d| {
            plain(&d.join("lib"), "a");
            std::fs::remove_file(d.join("lib/a.png")).unwrap();
            mkfifo(&d.join("lib/a.png"))
        }, &["batch", "lib", "-o", "out"], &["1 of 1 assets failed", "a.png: cannot read: not a regular file"]),
        case("the stamp is a FIFO", |d| {
            plain(&d.join("lib"), "a");
            let r = pamip(d, &["batch", "lib", "-o", "out"]);
            assert_eq!(r.code, Some(0), "{}", r.stderr);
            let stamp = d.join("out/a.gltf.pamip-stamp.json");
            std::fs::remove_file(&stamp).unwrap();
            mkfifo(&stamp)
        }, &["batch", "lib", "-o", "out"], &[&format!("out/a.gltf.pamip-stamp.json: output is a FIFO{NOT_REGULAR}")]),
        // Half-done outputs.
        case("too long a file name", manifest(json!({"out": "build", "assets": [{"input": "lib/a.gltf", "output": long}]})),
            &["batch", "m.json"], &["1 of 1 assets failed", "build/aaaaaaaa", "cannot write"]),
        case("memory budget too small", |d| { plain(&d.join("lib"), "a"); true },
            &["batch", "lib", "-o", "out", "--max-memory", "1MiB"], &["1 of 1 assets failed", "--max-memory"]),
        // Accepted nonsense.
        case("the manifest is null", |d| { std::fs::write(d.join("m.json"), "null").unwrap(); true }, &["batch", "m.json"], &["m.json: is null, not a manifest"]),
        case("the manifest is an array", manifest(json!(["lib/a.gltf"])), &["batch", "m.json"], &["m.json: is an array, not a manifest"]),
        case("the manifest is {}", manifest(json!({})), &["batch", "m.json"], &["m.json: needs an \"assets\" array"]),
        case("the manifest lists no assets", manifest(json!({"assets": []})), &["batch", "m.json"], &["m.json: lists no assets"]),
        case("the manifest lists itself", manifest(json!({"assets": ["lib/a.gltf", "m.json"]})), &["batch", "m.json"], &["m.json: assets[1] (m.json) is the manifest itself"]),
        case("the manifest lists itself by another spelling", manifest(json!({"assets": ["lib/../m.json"]})), &["batch", "m.json"], &["m.json: assets[0] (lib/../m.json) is the manifest itself"]),
        case("one asset by two spellings", manifest(json!({"assets": ["lib/a.gltf", "lib/../lib/a.gltf"]})), &["batch", "m.json"], &["m.json: assets[1] (lib/../lib/a.gltf) is the same file as assets[0] (lib/a.gltf)"]),
        case("an output that climbs out of out", manifest(json!({"assets": [{"input": "lib/a.gltf", "output": "x/../../a.gltf"}]})), &["batch", "m.json"], &["m.json: assets[0] (lib/a.gltf): output 'x/../../a.gltf' is not a file inside \"out\""]),
        case("an input that climbs out of out", manifest(json!({"assets": ["../elsewhere/a.gltf"]})), &["batch", "m.json"], &["m.json: assets[0] (../elsewhere/a.gltf): its output", "is not a file inside \"out\""]),
        case("an absolute output", |d| {
            plain(&d.join("lib"), "a");
            let abs = d.join("abs.gltf");
            write_json(&d.join("m.json"), json!({"assets": [{"input": "lib/a.gltf", "output": abs.to_str().unwrap()}]}));
            true
        }, &["batch", "m.json"], &["m.json: assets[0] (lib/a.gltf): output '{d}/abs.gltf' is not a file inside \"out\""]),
        case("an asset entry with an unknown key", manifest(json!({"assets": [{"input": "lib/a.gltf", "ouput": "x.gltf"}]})), &["batch", "m.json"], &["m.json: assets[0]: unknown key 'ouput'"]),
        case("options out of range", manifest(json!({"options": {"zstd_level": 99}, "assets": ["lib/a.gltf"]})), &["batch", "m.json"], &["m.json: assets[0] (lib/a.gltf): options: --zstd-level 99 is out of range"]),
        case("an asset that is {}", |d| { std::fs::create_dir(d.join("lib")).unwrap(); std::fs::write(d.join("lib/x.gltf"), "{}").unwrap(); true },
            &["batch", "lib", "-o", "out"], &["1 of 1 assets failed", "lib/x.gltf: not a valid glTF 2.0 file"]),
        case("an asset whose texture index is out of range", |d| {
            write_asset(&d.join("lib"), "a", UV, |v| v["materials"][0]["occlusionTexture"]["index"] = json!(7));
            true
        }, &["batch", "lib", "-o", "out"], &["1 of 1 assets failed", "lib/a.gltf: not a valid glTF 2.0 file"]),
    ]
}

#[test]
fn batch_refuses_hostile_inputs_cleanly() {
    let cases = batch_cases();
    let n = cases.len();
    assert_no_failures(&check(cases), n);
}

// ---------------------------------------------------------------------------------------------
// What batch keeps

fn outcomes(r: &Run) -> BTreeMap<String, String> {
    let v: Value = serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", r.stdout));
    statuses(&v)
}

#[test]
fn links_back_up_are_walked_once() {
    for links in [1, 2] {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        plain(&d.join("lib"), "a");
        plain(&d.join("lib/sub"), "b");
        symlink("..", &d.join("lib/up"));
        if links == 2 {
            symlink("../..", &d.join("lib/sub/up2"));
        }
        let r = pamip(d, &["batch", "lib", "-o", "out", "--json"]);
        assert_eq!(r.code, Some(0), "{links} links: {}", r.stderr);
        assert!(r.elapsed < QUICK, "{links} links: {:?}", r.elapsed);
        let done: BTreeMap<String, String> = [("a.gltf", "done"), ("sub/b.gltf", "done")]
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        assert_eq!(outcomes(&r), done, "{links} links");
    }
}

#[test]
fn fifos_in_a_directory_are_not_assets() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    plain(&d.join("lib"), "a");
    if !mkfifo(&d.join("lib/f.gltf")) {
        return;
    }
    let r = pamip(d, &["batch", "lib", "-o", "out", "--json"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.elapsed < QUICK);
    assert_eq!(outcomes(&r).keys().collect::<Vec<_>>(), ["a.gltf"]);
}

#[test]
fn a_failed_rerun_leaves_the_old_outputs_and_stamp() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    plain(&d.join("lib"), "a");
    let r = pamip(d, &["batch", "lib", "-o", "out", "--codec", "bc7"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let before = snapshot(&d.join("out"));
    assert!(before.contains_key(Path::new("a.gltf.pamip-stamp.json")));
    assert!(
        before.contains_key(Path::new("a_a.dds")),
        "{:?}",
        before.keys()
    );
    // The second texture (occlusion) no longer decodes: the first one's chain is made, then
    // the asset fails, and nothing of it is written.
    std::fs::write(d.join("lib/a_occ.png"), b"\x89PNG\r\n\x1a\nbroken").unwrap();
    let r = pamip(d, &["batch", "lib", "-o", "out", "--codec", "bc7"]);
    assert_eq!(r.code, Some(2));
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains("a_occ.png"), "{}", r.stderr);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the old outputs and stamp changed"
    );
    // Mended, the rerun replaces both together.
    std::fs::write(d.join("lib/a_occ.png"), grey_png(8, 8)).unwrap();
    let r = pamip(d, &["batch", "lib", "-o", "out", "--codec", "bc7"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let after = snapshot(&d.join("out"));
    assert_ne!(
        after[Path::new("a_a_occ.dds")],
        before[Path::new("a_a_occ.dds")]
    );
    assert_ne!(
        after[Path::new("a.gltf.pamip-stamp.json")],
        before[Path::new("a.gltf.pamip-stamp.json")]
    );
    let r = pamip(
        d,
        &["batch", "lib", "-o", "out", "--codec", "bc7", "--json"],
    );
    assert_eq!(outcomes(&r)["a.gltf"], "up-to-date");
}

#[test]
fn a_failing_asset_fails_alone_and_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    plain(&d.join("lib"), "good");
    write_asset(&d.join("lib"), "huge", UV_HUGE, |_| {});
    write_asset(&d.join("lib"), "tiles", UV_TILES, |_| {});
    let r = pamip(d, &["batch", "lib", "-o", "out", "--jobs", "2"]);
    assert_eq!(r.code, Some(2));
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(
        r.stderr
            .starts_with("error: 2 of 3 assets failed; lib/huge.gltf: ")
            && r.stderr.contains("beyond the supported range"),
        "{}",
        r.stderr
    );
    // The table says why each failed, never "internal error".
    assert!(!r.stdout.contains("internal error"), "{}", r.stdout);
    assert!(r.stdout.contains("would visit more than"), "{}", r.stdout);
    let out = snapshot(&d.join("out"));
    assert!(out.contains_key(Path::new("good.gltf")));
    assert!(out.contains_key(Path::new("good.gltf.pamip-stamp.json")));
    assert!(
        out.keys().all(|p| p.to_string_lossy().starts_with("good")),
        "{:?}",
        out.keys()
    );
}

#[test]
fn tolerance_and_memory_mean_the_same_for_gltf_and_batch() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    plain(&d.join("lib"), "a");
    // --tolerance reaches the least-squares solver: a loose one stops it early.
    let method = ["-m", "pam-bilinear", "--codec", "none"];
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["gltf", "lib/a.gltf", "-o", out];
        args.extend(method);
        args.extend(extra);
        let r = pamip(d, &args);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        std::fs::read(d.join(out.replace(".gltf", "_a.dds"))).unwrap()
    };
    let tight = run("t/a.gltf", &[]);
    let loose = run("l/a.gltf", &["--tolerance", "0.5"]);
    assert_ne!(tight, loose, "--tolerance changed nothing");
    // batch with the same option makes the same files.
    let mut args = vec!["batch", "lib", "-o", "b"];
    args.extend(method);
    args.extend(["--tolerance", "0.5"]);
    assert_eq!(pamip(d, &args).code, Some(0));
    assert_eq!(std::fs::read(d.join("b/a_a.dds")).unwrap(), loose);
    // Out-of-range values are clap's usage errors for both commands.
    for cmd in [["gltf", "lib/a.gltf"], ["batch", "lib"]] {
        for bad in [
            ["--tolerance", "2"],
            ["--zstd-level", "30"],
            ["--uastc-quality", "9"],
            ["--max-memory", "lots"],
        ] {
            let mut args = cmd.to_vec();
            args.extend(bad);
            let r = pamip(d, &args);
            assert_eq!(r.code, Some(2), "{args:?}");
            assert!(r.stderr.contains(bad[0]), "{args:?}: {}", r.stderr);
        }
    }
    // A manifest's options: tolerance is optional (older manifests parse) and checked.
    write_json(
        &d.join("m.json"),
        json!({"out": "m", "options": {"method": "pam-bilinear", "codec": "none", "tolerance": 0.5}, "assets": ["lib/a.gltf"]}),
    );
    assert_eq!(pamip(d, &["batch", "m.json"]).code, Some(0));
    assert_eq!(std::fs::read(d.join("m/lib/a_a.dds")).unwrap(), loose);
    write_json(
        &d.join("m.json"),
        json!({"out": "m2", "options": {"tolerance": 3.0}, "assets": ["lib/a.gltf"]}),
    );
    let r = pamip(d, &["batch", "m.json"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("tolerance 3 is not between 0 and 1"),
        "{}",
        r.stderr
    );
}

/// `gltf --out` a character device (a node of the test's own with the null device's numbers,
/// made with `mknod`; skipped with a message where that needs root): the asset is written
/// through it as one GLB whatever its name (no image, buffer or copy beside it), the node
/// stays the same device and nothing else appears; the same through a symbolic link.
#[test]
fn gltf_writes_through_a_character_device() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    plain(&d.join("lib"), "a");
    if !special(&d.join("null"), "null") {
        return;
    }
    symlink("null", &d.join("link.gltf"));
    let before = snapshot(d);
    assert_eq!(before[Path::new("null")], Entry::Other("char 1:3".into()));
    for out in ["null", "link.gltf"] {
        let r = pamip(
            d,
            &["gltf", "lib/a.gltf", "--codec", "none", "--json", "-o", out],
        );
        assert_eq!(r.code, Some(0), "{out}: {}", r.stderr);
        let v: Value = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(v["files"], json!([out]), "{out}: one file");
        assert!(r.elapsed < QUICK, "{out}: {:?}", r.elapsed);
        assert_eq!(
            snapshot(d),
            before,
            "{out}: the device or the directory changed"
        );
    }
}

/// A `MASK` material's `alphaCutoff` outside `[0, 1]` (5: valid glTF, every texel cut at every
/// level) keeps no coverage: the asset is processed, with one warning naming the file, the
/// material and the texture (it used to fail as `--alpha-coverage 5`); `--alpha-coverage 5` on
/// the command line is refused naming the option, before anything runs.
#[test]
fn an_alpha_cutoff_past_one_is_reported_with_its_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write_asset(d, "a", UV, |v| {
        v["materials"][0]["alphaMode"] = json!("MASK");
        v["materials"][0]["alphaCutoff"] = json!(5);
    });
    let rgba = image::RgbaImage::from_fn(16, 16, |x, y| {
        image::Rgba([x as u8 * 9, y as u8 * 7, 50, (x * 16) as u8])
    });
    std::fs::write(
        d.join("a.png"),
        encode(rgba.into(), image::ImageFormat::Png),
    )
    .unwrap();
    let r = pamip(d, &["gltf", "a.gltf", "--codec", "none", "-o", "o.gltf"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_eq!(
        r.stderr,
        "warning: a.gltf: material 0 has alphaCutoff 5, outside [0, 1]: every texel passes or fails its alpha test at every level, so texture 0's alpha is left as filtered\n"
    );
    let before = snapshot(d);
    let r = pamip(
        d,
        &["gltf", "a.gltf", "--alpha-coverage", "5", "-o", "p.gltf"],
    );
    assert_eq!(r.code, Some(2));
    assert_eq!(
        r.stderr,
        "error: --alpha-coverage 5: the reference must be in [0, 1]\n"
    );
    assert_eq!(snapshot(d), before);
}
