//! The hostile inputs of `eval`, `render`, `bench` and `demo`, run through the `pamip` binary
//! in the style of `tests/corpus.rs`: outputs that would land on inputs (as named, through a
//! symlink, through `..`), UVs past the limits, all-zero UVs, FIFOs and `/dev/zero` as the mesh
//! or the texture, sizes far past the caps and runs past the memory budget. Each case must exit
//! with status 2 and exactly the expected line on stderr, write nothing (no output, no
//! temporary file, no directory), leave every input byte-identical and finish within 5 s. An
//! interrupted `eval` must leave nothing either.
//!
//! Every input is generated here. Each child runs with a deadline: a hang fails the case
//! instead of blocking the suite.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::inputs::{
    assert_no_failures, data_uri_square, make_special, png, refusal_problems, run_with_deadline,
    snapshot, square_bin, Entry, Run, SQUARE_UV,
};

// ---------------------------------------------------------------------------------------------
// Inputs

const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                   f 1/1 2/2 3/3 4/4\n";

/// The inputs of `tests/corpus.rs`'s "obj: UV beyond 2^24" and "obj: UVs over a million
/// tiles" (the cell-visit limit) cases.
const UV_3E7: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 3e7 1\nf 1/1 2/2 3/3\n";
const CELLS: &str =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt -1e5 -1e5\nvt 1e5 -1e5\nvt -1e5 1e5\nf 1/1 2/2 3/3\n";
/// Every UV `0 0`: no triangle has a UV area.
const ZERO_UV: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n";

/// A valid `.gltf`: a textured square, buffer and image as data URIs.
fn gltf() -> Vec<u8> {
    serde_json::to_vec(&data_uri_square(&png(4, 4), &square_bin(SQUARE_UV))).unwrap()
}

// ---------------------------------------------------------------------------------------------
// Running

/// Runs `pamip args` in `dir` with `env`, killed after 10 s.
fn run_in(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Run {
    run_with_deadline(dir, args, env, Duration::from_secs(10))
}

fn have_mkfifo() -> bool {
    Command::new("mkfifo")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

// ---------------------------------------------------------------------------------------------
// The corpus

/// What stderr must be.
#[derive(Clone, Copy)]
enum Expect {
    /// Exactly this line.
    Line(&'static str),
    /// One line that starts with this (the rest names a temporary directory).
    Starts(&'static str),
    /// The memory budget's error (its numbers depend on the machine's threads).
    Memory,
}

struct Case {
    name: &'static str,
    /// Files beside `tex.png` (8 x 8) and `quad.obj`, which every case has.
    files: Vec<(&'static str, Vec<u8>)>,
    /// Directories made first.
    dirs: &'static [&'static str],
    /// `(link, target)` symbolic links.
    links: &'static [(&'static str, &'static str)],
    /// FIFOs (the case is skipped, with a message, without `mkfifo`).
    fifos: &'static [&'static str],
    /// `(name, kind)` special files of [`make_special`] (sockets, device nodes of the case's
    /// own; skipped, with a message, where they cannot be made).
    specials: &'static [(&'static str, &'static str)],
    args: &'static [&'static str],
    expected: Expect,
}

fn case(name: &'static str, args: &'static [&'static str], expected: &'static str) -> Case {
    Case {
        name,
        files: vec![],
        dirs: &[],
        links: &[],
        fifos: &[],
        specials: &[],
        args,
        expected: Expect::Line(expected),
    }
}

impl Case {
    fn files(mut self, files: Vec<(&'static str, Vec<u8>)>) -> Case {
        self.files = files;
        self
    }
    fn dirs(mut self, dirs: &'static [&'static str]) -> Case {
        self.dirs = dirs;
        self
    }
    fn links(mut self, links: &'static [(&'static str, &'static str)]) -> Case {
        self.links = links;
        self
    }
    fn fifos(mut self, fifos: &'static [&'static str]) -> Case {
        self.fifos = fifos;
        self
    }
    fn memory(mut self) -> Case {
        self.expected = Expect::Memory;
        self
    }
    fn specials(mut self, specials: &'static [(&'static str, &'static str)]) -> Case {
        self.specials = specials;
        self
    }
    fn starts(mut self) -> Case {
        if let Expect::Line(l) = self.expected {
            self.expected = Expect::Starts(l);
        }
        self
    }
}

/// The refusal of an output `$file` that is `$what` (a FIFO, ...): it is never replaced.
macro_rules! not_regular {
    ($file:literal, $what:literal) => {
        concat!(
            "error: ",
            $file,
            ": output is ",
            $what,
            "; pamip replaces only regular files (and writes through character devices such as \
             /dev/null); choose another --out"
        )
    };
}

fn bad_objs() -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("uv.obj", UV_3E7.as_bytes().to_vec()),
        ("cells.obj", CELLS.as_bytes().to_vec()),
        ("zero.obj", ZERO_UV.as_bytes().to_vec()),
    ]
}

const UV_ERR: &str = "error: uv.obj: triangle 0 has the UV coordinate 30000000, beyond the supported range of +-16777216 (2^24)";
const ZERO_ERR: &str =
    "error: zero.obj: none of its 1 triangles has both a 3-D and a UV area; nothing to measure";
const FIFO_OBJ_ERR: &str =
    "error: fifo.obj: cannot read: not a regular file (a device, FIFO or socket)";
const FIFO_PNG_ERR: &str =
    "error: fifo.png: cannot read: not a regular file (a device, FIFO or socket)";
const ZERO_DEV_ERR: &str =
    "error: /dev/zero: cannot read: not a regular file (a device, FIFO or socket)";
const DEV_OBJ_ERR: &str =
    "error: dev.obj: cannot read: not a regular file (a device, FIFO or socket)";
/// The cell-visit limit, measured with the moments on the 8 x 8 texture's 16 x 16 grid (the
/// surface methods eval compares by default) and on its texel grid (areas only).
const CELLS_MOMENTS_ERR: &str = "error: cells.obj: the surface measurement would visit more than 67112960 grid cells (16 times the 16 x 16 grid, plus 2^26), reached at triangle 0: the UVs cover the texture too many times over, or span too many tiles in repeat or mirror mode";
const CELLS_AREAS_ERR: &str = "error: cells.obj: the surface measurement would visit more than 67109888 grid cells (16 times the 8 x 8 grid, plus 2^26), reached at triangle 0: the UVs cover the texture too many times over, or span too many tiles in repeat or mirror mode";

/// A quick evaluation (what the inputs are does not change how soon it fails).
const EV: [&str; 6] = ["--size", "16", "--distances", "1", "--samples", "1"];

fn eval_cases() -> Vec<Case> {
    let mtl = b"newmtl a\nmap_Kd tex.png\n".to_vec();
    let obj_with = |lib: &str| format!("mtllib {lib}\nusemtl a\n{OBJ}").into_bytes();
    vec![
        // --- inputs an output would replace
        case(
            "eval --shaded -o .: normal map named shaded.json",
            &["eval", "--shaded", "shaded.json", "-t", "mr.png", "-o", "."],
            "error: ./shaded.json: output would overwrite an input (shaded.json); choose another --out",
        )
        .files(vec![("shaded.json", png(8, 8)), ("mr.png", png(8, 8))]),
        case(
            "eval --shaded -o .: shaded.json is a FIFO",
            &["eval", "--shaded", "n.png", "-t", "mr.png", "-o", "."],
            not_regular!("./shaded.json", "a FIFO"),
        )
        .files(vec![("n.png", png(8, 8)), ("mr.png", png(8, 8))])
        .fifos(&["shaded.json"]),
        case(
            "eval -o .: texture named report.json",
            &["eval", "quad.obj", "-t", "report.json", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./report.json: output would overwrite an input (report.json); choose another --out",
        )
        .files(vec![("report.json", png(8, 8))]),
        case(
            "eval -o .: texture named index.html",
            &["eval", "quad.obj", "-t", "index.html", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./index.html: output would overwrite an input (index.html); choose another --out",
        )
        .files(vec![("index.html", png(8, 8))]),
        case(
            "eval -o .: texture named like a strip",
            &["eval", "quad.obj", "-t", "images/v0_d1.png", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./images/v0_d1.png: output would overwrite an input (images/v0_d1.png); choose another --out",
        )
        .dirs(&["images"])
        .files(vec![("images/v0_d1.png", png(8, 8))]),
        case(
            "eval -o .: plane texture named like a plot",
            &["eval", "--scene", "plane", "-t", "plots/rmse_mean.svg", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./plots/rmse_mean.svg: output would overwrite an input (plots/rmse_mean.svg); choose another --out",
        )
        .dirs(&["plots"])
        .files(vec![("plots/rmse_mean.svg", png(8, 8))]),
        case(
            "eval -o .: material library named report.json",
            &["eval", "m.obj", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./report.json: output would overwrite an input (report.json); choose another --out",
        )
        .files(vec![("m.obj", obj_with("report.json")), ("report.json", mtl.clone())]),
        case(
            "eval -o .: strip reached through a symlinked directory",
            &["eval", "quad.obj", "-t", "t/v0_d1.png", "-o", ".", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]],
            "error: ./images/v0_d1.png: output would overwrite an input (t/v0_d1.png); choose another --out",
        )
        .dirs(&["t"])
        .files(vec![("t/v0_d1.png", png(8, 8))])
        .links(&[("images", "t")]),
        case(
            "eval -o the mesh",
            &["eval", "quad.obj", "-t", "tex.png", "-o", "quad.obj"],
            "error: quad.obj: output would overwrite an input; choose another --out",
        ),
        case(
            "eval -o a file",
            &["eval", "quad.obj", "-t", "tex.png", "-o", "note.txt"],
            "error: note.txt: --out is a file, not a directory; choose a directory for the outputs",
        )
        .files(vec![("note.txt", b"keep me\n".to_vec())]),
        // --- limits that panicked, and nothing to measure
        case("eval: UV beyond 2^24", &["eval", "uv.obj", "-t", "tex.png", "-o", "out"], UV_ERR).files(bad_objs()),
        case("eval: cell-visit limit", &["eval", "cells.obj", "-t", "tex.png", "-o", "out"], CELLS_MOMENTS_ERR).files(bad_objs()),
        case("eval: all-zero UVs", &["eval", "zero.obj", "-t", "tex.png", "-o", "out"], ZERO_ERR).files(bad_objs()),
        // --- inputs that are not regular files
        case("eval: FIFO mesh", &["eval", "fifo.obj", "-t", "tex.png", "-o", "out"], FIFO_OBJ_ERR).fifos(&["fifo.obj"]),
        case("eval: FIFO texture", &["eval", "quad.obj", "-t", "fifo.png", "-o", "out"], FIFO_PNG_ERR).fifos(&["fifo.png"]),
        case("eval: FIFO plane texture", &["eval", "--scene", "plane", "-t", "fifo.png", "-o", "out"], FIFO_PNG_ERR).fifos(&["fifo.png"]),
        case("eval: /dev/zero texture", &["eval", "quad.obj", "-t", "/dev/zero", "-o", "out"], ZERO_DEV_ERR),
        case("eval: mesh links to /dev/zero", &["eval", "dev.obj", "-t", "tex.png", "-o", "out"], DEV_OBJ_ERR).links(&[("dev.obj", "/dev/zero")]),
        // --- sizes and memory
        case(
            "eval --plane-texture-size 100000",
            &["eval", "--scene", "plane", "--plane-texture-size", "100000", "-o", "out"],
            "error: --plane-texture-size: 100000 x 100000 is out of range; sizes go from 1 to 16384",
        ),
        case(
            "eval --size 100000",
            &["eval", "--scene", "plane", "--size", "100000", "-o", "out"],
            "error: --size: 100000 x 100000 is out of range; sizes go from 1 to 8192",
        ),
        case(
            "eval: plane texture past --max-memory",
            &["eval", "--scene", "plane", "--plane-texture-size", "8192", "--max-memory", "64MiB", "-o", "out"],
            "",
        )
        .memory(),
        // --- outputs that are not regular files: refused before any work, never replaced
        case("eval: report.json is a FIFO", &["eval", "quad.obj", "-t", "tex.png", "-o", "out"], not_regular!("out/report.json", "a FIFO"))
            .dirs(&["out"])
            .fifos(&["out/report.json"]),
        case("eval: a strip is a socket", &["eval", "quad.obj", "-t", "tex.png", "-o", "out"], not_regular!("out/images/v0_d1.png", "a socket"))
            .dirs(&["out/images"])
            .specials(&[("out/images/v0_d1.png", "socket")]),
        case("eval: a plot is a block device", &["eval", "--scene", "plane", "-o", "out", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]], not_regular!("out/plots/rmse_mean.svg", "a block device"))
            .dirs(&["out/plots"])
            .specials(&[("out/plots/rmse_mean.svg", "block")]),
        case("eval: index.html links to a FIFO", &["eval", "--scene", "plane", "-o", "out", EV[0], EV[1], EV[2], EV[3], EV[4], EV[5]], "error: out/index.html: output is a symbolic link to a FIFO (")
            .dirs(&["out"])
            .fifos(&["f"])
            .links(&[("out/index.html", "../f")])
            .starts(),
        case("eval -o a character device", &["eval", "--scene", "plane", "-o", "null"], "error: null: --out is a file, not a directory; choose a directory for the outputs")
            .specials(&[("null", "null")]),
        // --- counts past their limits, and renders past the memory budget
        case("eval --views 1000000000", &["eval", "quad.obj", "-t", "tex.png", "--views", "1000000000", "-o", "out"], "error: --views 1000000000 is out of range; it goes from 1 to 256"),
        case("eval --views 0", &["eval", "quad.obj", "-t", "tex.png", "--views", "0", "-o", "out"], "error: --views must be at least 1"),
        case("eval --distances 25", &["eval", "--scene", "plane", "--distances", "25", "-o", "out"], "error: --distances must be between 1 and 24 (got 25)"),
        case("eval --samples 65", &["eval", "--scene", "plane", "--samples", "65", "-o", "out"], "error: --samples must be between 1 and 64 (got 65)"),
        case(
            "eval: renders past --max-memory (size and samples)",
            &["eval", "--scene", "plane", "--plane-texture-size", "16", "--size", "8192", "--samples", "64", "--max-memory", "512MiB", "-o", "out"],
            "",
        )
        .memory(),
        case(
            "eval: mesh's texture past --max-memory",
            &["eval", "quad.obj", "-t", "big.png", "--max-memory", "1MiB", "-o", "out"],
            "",
        )
        .files(vec![("big.png", png(256, 256))])
        .memory(),
    ]
}

fn render_cases() -> Vec<Case> {
    let mtl = b"newmtl a\nmap_Kd tex.png\n".to_vec();
    let obj_with = format!("mtllib m.mtl\nusemtl a\n{OBJ}").into_bytes();
    vec![
        case(
            "render -o the glTF",
            &["render", "a.gltf", "-o", "a.gltf"],
            "error: a.gltf: output would overwrite an input; choose another --out",
        )
        .files(vec![("a.gltf", gltf())]),
        case(
            "render -o the texture",
            &["render", "quad.obj", "-t", "tex.png", "-o", "tex.png"],
            "error: tex.png: output would overwrite an input; choose another --out",
        ),
        case(
            "render -o a symlink to the texture",
            &["render", "quad.obj", "-t", "tex.png", "-o", "link.png"],
            "error: link.png: output would overwrite an input (tex.png); choose another --out",
        )
        .links(&[("link.png", "tex.png")]),
        case(
            "render -o s/../tex.png",
            &["render", "quad.obj", "-t", "tex.png", "-o", "s/../tex.png"],
            "error: s/../tex.png: output would overwrite an input (tex.png); choose another --out",
        )
        .dirs(&["s"]),
        case(
            "render -o the material library",
            &["render", "m.obj", "-o", "m.mtl"],
            "error: m.mtl: output would overwrite an input; choose another --out",
        )
        .files(vec![("m.obj", obj_with), ("m.mtl", mtl)]),
        case(
            "render -o a directory",
            &["render", "quad.obj", "-t", "tex.png", "-o", "s"],
            "error: s: output is a directory, not a file; choose another --out",
        )
        .dirs(&["s"]),
        case("render: UV beyond 2^24", &["render", "uv.obj", "-t", "tex.png", "-o", "r.png"], UV_ERR).files(bad_objs()),
        case("render: cell-visit limit", &["render", "cells.obj", "-t", "tex.png", "-o", "r.png"], CELLS_AREAS_ERR).files(bad_objs()),
        case(
            "render -m pam-tent: cell-visit limit (with the moments)",
            &["render", "cells.obj", "-t", "tex.png", "-m", "pam-tent", "-o", "r.png"],
            CELLS_MOMENTS_ERR,
        )
        .files(bad_objs()),
        case("render: all-zero UVs", &["render", "zero.obj", "-t", "tex.png", "-o", "r.png"], ZERO_ERR).files(bad_objs()),
        case("render: FIFO mesh", &["render", "fifo.obj", "-t", "tex.png", "-o", "r.png"], FIFO_OBJ_ERR).fifos(&["fifo.obj"]),
        case("render: FIFO texture", &["render", "quad.obj", "-t", "fifo.png", "-o", "r.png"], FIFO_PNG_ERR).fifos(&["fifo.png"]),
        case("render: /dev/zero texture", &["render", "quad.obj", "-t", "/dev/zero", "-o", "r.png"], ZERO_DEV_ERR),
        case("render: mesh links to /dev/zero", &["render", "dev.obj", "-t", "tex.png", "-o", "r.png"], DEV_OBJ_ERR).links(&[("dev.obj", "/dev/zero")]),
        case(
            "render --size 100000",
            &["render", "--scene", "plane", "--size", "100000", "-o", "r.png"],
            "error: --size: 100000 x 100000 is out of range; sizes go from 1 to 8192",
        ),
        case(
            "render --plane-texture-size 100000",
            &["render", "--scene", "plane", "--plane-texture-size", "100000", "-o", "r.png"],
            "error: --plane-texture-size: 100000 x 100000 is out of range; sizes go from 1 to 16384",
        ),
        // --- outputs that are not regular files: refused before any work, never replaced
        case("render -o a FIFO", &["render", "quad.obj", "-t", "tex.png", "-o", "fifo.png"], not_regular!("fifo.png", "a FIFO")).fifos(&["fifo.png"]),
        case("render -o a socket", &["render", "quad.obj", "-t", "tex.png", "-o", "s.png"], not_regular!("s.png", "a socket")).specials(&[("s.png", "socket")]),
        case("render -o a block device", &["render", "quad.obj", "-t", "tex.png", "-o", "blk"], not_regular!("blk", "a block device")).specials(&[("blk", "block")]),
        case("render -o a link to a FIFO", &["render", "quad.obj", "-t", "tex.png", "-o", "l.png"], "error: l.png: output is a symbolic link to a FIFO (")
            .fifos(&["fifo.png"])
            .links(&[("l.png", "fifo.png")])
            .starts(),
        case("render -o a link to a block device", &["render", "quad.obj", "-t", "tex.png", "-o", "l.png"], "error: l.png: output is a symbolic link to a block device (")
            .specials(&[("blk", "block")])
            .links(&[("l.png", "blk")])
            .starts(),
        case(
            "render -o a full character device (written through, the write fails)",
            &["render", "quad.obj", "-t", "tex.png", "-o", "full"],
            "error: full: cannot write: No space left on device (os error 28)",
        )
        .specials(&[("full", "full")]),
        // --- counts past their limits, and renders past the memory budget
        case("render --view 1000000000", &["render", "quad.obj", "-t", "tex.png", "--view", "1000000000", "-o", "r.png"], "error: --view 1000000000 is out of range; views go from 0 to 255"),
        case("render --views 300", &["render", "quad.obj", "-t", "tex.png", "--views", "300", "-o", "r.png"], "error: --views 300 is out of range; it goes from 1 to 256"),
        case("render --view past the plane's views", &["render", "--scene", "plane", "--view", "7", "-o", "r.png"], "error: --view 7 out of range: the scene has 4 views"),
        case(
            "render --truth: past --max-memory (size and samples)",
            &["render", "--scene", "plane", "--plane-texture-size", "16", "--truth", "--size", "8192", "--samples", "64", "--max-memory", "512MiB", "-o", "r.png"],
            "",
        )
        .memory(),
        case(
            "render: past --max-memory",
            &["render", "--scene", "plane", "--plane-texture-size", "8192", "--max-memory", "64MiB", "-o", "r.png"],
            "",
        )
        .memory(),
    ]
}

/// `bench` writes no file: its cases check that nothing appears and nothing changes.
fn bench_cases() -> Vec<Case> {
    const B: [&str; 4] = ["--sizes", "16", "--repeat", "1"];
    vec![
        case(
            "bench --sizes 100000",
            &["bench", "--sizes", "100000"],
            "error: --sizes: 100000 x 100000 is out of range; sizes go from 1 to 16384",
        ),
        case(
            "bench --sizes 16,100000 (checked before any timing)",
            &["bench", "quad.obj", "-t", "tex.png", "--sizes", "16,100000"],
            "error: --sizes: 100000 x 100000 is out of range; sizes go from 1 to 16384",
        ),
        case(
            "bench --repeat 100000",
            &["bench", "--repeat", "100000"],
            "error: invalid value '100000' for '--repeat <REPEAT>': 100000 is not in 1..=1000; see 'pamip bench --help'",
        ),
        case(
            "bench --sizes 0",
            &["bench", "--sizes", "0"],
            "error: --sizes: 0 x 0 is out of range; sizes go from 1 to 16384",
        ),
        case(
            "bench: UV beyond 2^24",
            &["bench", "uv.obj", "-t", "tex.png", B[0], B[1], B[2], B[3]],
            UV_ERR,
        )
        .files(bad_objs()),
        case(
            "bench: cell-visit limit",
            &[
                "bench",
                "cells.obj",
                "-t",
                "tex.png",
                B[0],
                B[1],
                B[2],
                B[3],
            ],
            CELLS_AREAS_ERR,
        )
        .files(bad_objs()),
        case(
            "bench: all-zero UVs",
            &["bench", "zero.obj", "-t", "tex.png", B[0], B[1], B[2], B[3]],
            ZERO_ERR,
        )
        .files(bad_objs()),
        case(
            "bench: all-zero UVs, image-space methods only",
            &[
                "bench", "zero.obj", "-t", "tex.png", "-m", "tent", B[0], B[1], B[2], B[3],
            ],
            ZERO_ERR,
        )
        .files(bad_objs()),
        case(
            "bench: FIFO mesh",
            &["bench", "fifo.obj", "-t", "tex.png", B[0], B[1], B[2], B[3]],
            FIFO_OBJ_ERR,
        )
        .fifos(&["fifo.obj"]),
        case(
            "bench: FIFO texture",
            &[
                "bench", "quad.obj", "-t", "fifo.png", B[0], B[1], B[2], B[3],
            ],
            FIFO_PNG_ERR,
        )
        .fifos(&["fifo.png"]),
        case(
            "bench: /dev/zero texture",
            &[
                "bench",
                "quad.obj",
                "-t",
                "/dev/zero",
                B[0],
                B[1],
                B[2],
                B[3],
            ],
            ZERO_DEV_ERR,
        ),
        case(
            "bench: mesh links to /dev/zero",
            &["bench", "dev.obj", "-t", "tex.png", B[0], B[1], B[2], B[3]],
            DEV_OBJ_ERR,
        )
        .links(&[("dev.obj", "/dev/zero")]),
        case(
            "bench: a size past --max-memory",
            &[
                "bench",
                "quad.obj",
                "-t",
                "tex.png",
                "--sizes",
                "16,4096",
                "--max-memory",
                "64MiB",
            ],
            "",
        )
        .memory(),
        case(
            "bench: the built-in example past --max-memory",
            &["bench", "--sizes", "16", "--max-memory", "1MiB"],
            "",
        )
        .memory(),
    ]
}

fn demo_cases() -> Vec<Case> {
    vec![
        case(
            "demo --size 100000",
            &["demo", "--size", "100000", "-o", "out"],
            "error: --size: 100000 x 100000 is out of range; sizes go from 1 to 16384",
        ),
        case(
            "demo --size 15",
            &["demo", "--size", "15", "-o", "out"],
            "error: --size must be at least 16 (got 15)",
        ),
        case(
            "demo: past --max-memory",
            &["demo", "--size", "4096", "--max-memory", "64MiB", "-o", "out"],
            "",
        )
        .memory(),
        case(
            "demo: uastc in DDS (refused before the example is written)",
            &["demo", "--size", "16", "--codec", "uastc", "-f", "dds", "-o", "out"],
            "error: --codec uastc needs --format ktx2 (DDS holds BC or uncompressed texels); use --codec bc7 or none with --format dds",
        ),
        case(
            "demo: the example's mesh is a FIFO (nothing of the example written)",
            &["demo", "--size", "16", "-o", "out"],
            not_regular!("out/demo.obj", "a FIFO"),
        )
        .dirs(&["out"])
        .fifos(&["out/demo.obj"]),
        case(
            "demo: a chain's level is a socket (the example not written either)",
            &["demo", "--size", "16", "-m", "box", "-f", "png", "-o", "out"],
            not_regular!("out/demo_texture.box.mip4.png", "a socket"),
        )
        .dirs(&["out"])
        .specials(&[("out/demo_texture.box.mip4.png", "socket")]),
        case(
            "demo --uastc-rdo without uastc",
            &["demo", "--size", "16", "--codec", "bc7", "--uastc-rdo", "1", "-o", "out"],
            "error: --uastc-rdo 1 applies to --codec uastc only, not bc7; use --codec uastc, or leave --uastc-rdo out",
        ),
        case(
            "demo -o a file",
            &["demo", "--size", "16", "-o", "note.txt"],
            "error: note.txt: cannot write: File exists (os error 17)",
        )
        .files(vec![("note.txt", b"keep me\n".to_vec())]),
    ]
}

fn check(cases: &[Case]) {
    let fifo = have_mkfifo();
    let mut failures = Vec::new();
    let mut ran = 0;
    for c in cases {
        if !c.fifos.is_empty() && !fifo {
            println!("skipped {}: mkfifo is missing", c.name);
            continue;
        }
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        std::fs::write(d.join("tex.png"), png(8, 8)).unwrap();
        std::fs::write(d.join("quad.obj"), OBJ).unwrap();
        for dir in c.dirs {
            std::fs::create_dir_all(d.join(dir)).unwrap();
        }
        for (name, bytes) in &c.files {
            std::fs::write(d.join(name), bytes).unwrap();
        }
        for (link, target) in c.links {
            std::os::unix::fs::symlink(target, d.join(link)).unwrap();
        }
        for f in c.fifos {
            let ok = Command::new("mkfifo").arg(d.join(f)).status().unwrap();
            assert!(ok.success(), "mkfifo {f}");
        }
        if let Err(why) = c
            .specials
            .iter()
            .try_for_each(|(name, kind)| make_special(&d.join(name), kind))
        {
            println!("skipped {}: {why}", c.name);
            continue;
        }
        let before = snapshot(d);
        let r = run_in(d, c.args, &[]);
        ran += 1;
        let mut problems = refusal_problems(&r, d, &before, Some(Duration::from_secs(5)));
        let ok = match c.expected {
            Expect::Line(line) => r.stderr == format!("{line}\n"),
            Expect::Starts(start) => r.stderr.starts_with(start) && r.stderr.lines().count() == 1,
            Expect::Memory => {
                r.stderr.lines().count() == 1
                    && r.stderr.starts_with("error: this run would need about ")
                    && r.stderr.contains("more than the budget of")
                    && r.stderr.contains("(--max-memory)")
            }
        };
        if !ok {
            problems.push(format!("stderr {:?}", r.stderr));
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {}", c.name, problems.join("; ")));
        }
    }
    assert_no_failures(&failures, ran);
}

#[test]
fn eval_refuses_hostile_inputs_and_writes_nothing() {
    check(&eval_cases());
}

#[test]
fn render_refuses_hostile_inputs_and_writes_nothing() {
    check(&render_cases());
}

#[test]
fn bench_refuses_hostile_inputs_and_writes_nothing() {
    check(&bench_cases());
}

#[test]
fn demo_refuses_hostile_inputs_and_writes_nothing() {
    check(&demo_cases());
}

// ---------------------------------------------------------------------------------------------
// What a valid run writes, and an interrupted one leaves

fn names(dir: &Path) -> Vec<String> {
    if !dir.exists() {
        return Vec::new();
    }
    snapshot(dir)
        .keys()
        .map(|p| p.display().to_string())
        .collect()
}

/// An evaluation writes exactly the files it planned from the scene and the options (here
/// every strip's truth covers pixels, so none is left out), and `-o .` beside its own inputs
/// works when no name is shared.
#[test]
fn eval_writes_exactly_its_planned_files() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("tex.png"), png(8, 8)).unwrap();
    let r = run_in(
        d,
        &[
            "eval",
            "--scene",
            "plane",
            "-t",
            "tex.png",
            "--images",
            "2",
            "--size",
            "16",
            "--distances",
            "2",
            "--samples",
            "1",
            "-m",
            "box",
            "-m",
            "pam-box",
            "-o",
            ".",
        ],
        &[],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let mut want: Vec<String> = [
        "images",
        "images/frontal_d1.png",
        "images/frontal_d2.png",
        "images/grazing_d1.png",
        "images/grazing_d2.png",
        "index.html",
        "plots",
        "plots/rmse_mean.svg",
        "plots/rmse_frontal.svg",
        "plots/rmse_grazing.svg",
        "plots/rmse_frontal-aniso16.svg",
        "plots/rmse_grazing-aniso16.svg",
        "report.json",
        "tex.png",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    want.sort();
    assert_eq!(names(d), want);
    assert_eq!(std::fs::read(d.join("tex.png")).unwrap(), png(8, 8));
}

/// Ctrl-C (SIGINT) and SIGTERM at several moments of an evaluation: it either finished (every
/// output there) or stopped with status 130 and "no partial output was left", leaving nothing
/// at all (no image, plot, temporary file or the directory it created).
#[test]
fn interrupted_eval_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let args = |out: &str| -> Vec<String> {
        [
            "eval",
            "--scene",
            "plane",
            "--plane-texture-size",
            "256",
            "--size",
            "128",
            "--distances",
            "4",
            "--samples",
            "6",
            "-m",
            "box",
            "-m",
            "pam-box",
            "-m",
            "pam-tent",
            "-m",
            "pam-bilinear",
            "-o",
            out,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let t = Instant::now();
    let a = args("full");
    let r = run_in(d, &a.iter().map(String::as_str).collect::<Vec<_>>(), &[]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let full = t.elapsed().as_secs_f64();
    let expected = names(&d.join("full"));
    assert!(expected.len() > 20, "{expected:?}");
    let mut interrupted = 0;
    for (k, frac) in [0.1, 0.25, 0.4, 0.6, 0.8, 0.95].iter().enumerate() {
        let out = format!("o{k}");
        let logs = tempfile::tempdir().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_pamip"))
            .args(args(&out))
            .current_dir(d)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(logs.path().join("stderr")).unwrap())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(full * frac));
        let signal = if k % 2 == 0 { "-INT" } else { "-TERM" };
        let _ = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status();
        let t = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t.elapsed() > Duration::from_secs(10) {
                let _ = child.kill();
                panic!("still running 10 s after the signal at {frac}");
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let err = std::fs::read_to_string(logs.path().join("stderr")).unwrap();
        let left = names(&d.join(&out));
        let stray: Vec<String> = names(d)
            .into_iter()
            .filter(|p| p.contains(".tmp-"))
            .collect();
        assert!(
            stray.is_empty(),
            "temporary files left at {frac}: {stray:?}"
        );
        match status.code() {
            Some(0) => assert_eq!(left, expected, "finished at {frac}: every output"),
            Some(130) => {
                interrupted += 1;
                assert_eq!(err, "error: interrupted; no partial output was left\n");
                // All or nothing: a signal after the renames (a loaded machine) finds them whole.
                assert!(
                    left.is_empty() || left == expected,
                    "interrupted at {frac}: left {left:?}"
                );
                assert!(left.is_empty() || d.join(&out).join("report.json").is_file());
            }
            other => panic!("status {other:?} at {frac}: {err}"),
        }
    }
    println!("{interrupted} of 6 runs interrupted (a full run took {full:.2} s)");
    assert!(interrupted >= 2, "only {interrupted} runs were interrupted");
}

/// `render -o` a character device (a node of the test's own with the null device's numbers,
/// made with `mknod`; skipped with a message where that needs root): the PNG is written
/// through it, the node stays the same device, nothing else appears, and so through a
/// symbolic link to it; `eval` never takes one as its directory.
#[test]
fn render_writes_through_a_character_device() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("tex.png"), png(8, 8)).unwrap();
    std::fs::write(d.join("quad.obj"), OBJ).unwrap();
    if let Err(why) = make_special(&d.join("null"), "null") {
        println!("skipped: {why}");
        return;
    }
    std::os::unix::fs::symlink("null", d.join("link.png")).unwrap();
    let before = snapshot(d);
    assert_eq!(before[Path::new("null")], Entry::Other("char 1:3".into()));
    for out in ["null", "link.png"] {
        let r = run_in(
            d,
            &[
                "render", "quad.obj", "-t", "tex.png", "--size", "32", "-o", out,
            ],
            &[],
        );
        assert_eq!(r.code, Some(0), "{out}: {}", r.stderr);
        assert!(
            r.stdout.starts_with(&format!("{out}: box of quad.obj")),
            "{}",
            r.stdout
        );
        assert!(r.elapsed.as_secs_f64() < 5.0, "{out}: {:?}", r.elapsed);
        assert_eq!(
            snapshot(d),
            before,
            "{out}: the device or the directory changed"
        );
    }
}
