//! Inputs the binary-level tests generate (PNGs, the glTF square, base64 data URIs) and the
//! ways they run `pamip` (under a deadline, interrupted) and look at what it left.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

// ---------------------------------------------------------------------------------------------
// Bytes

pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            s.push(if k <= c.len() {
                A[(n >> (18 - 6 * k) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    s
}

/// `data:<mime>;base64,...` of `bytes`.
pub fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64(bytes))
}

/// `img` encoded as `format`.
pub fn encode(img: image::DynamicImage, format: image::ImageFormat) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, format).unwrap();
    out.into_inner()
}

/// An RGB PNG of `w x h` with a gradient.
pub fn png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 9) as u8, (y * 5) as u8, 99]));
    encode(img.into(), image::ImageFormat::Png)
}

// ---------------------------------------------------------------------------------------------
// The glTF square

/// The UVs of the square's corners, the unit square.
pub const SQUARE_UV: [[f32; 2]; 4] = [[0., 0.], [1., 0.], [1., 1.], [0., 1.]];

/// The buffer of the square: positions (48 bytes), UVs `uv` (32), u16 indices (12).
pub fn square_bin(uv: [[f32; 2]; 4]) -> Vec<u8> {
    let pos: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let mut b: Vec<u8> = pos.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    b.extend(uv.iter().flatten().flat_map(|x| x.to_le_bytes()));
    b.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|x| x.to_le_bytes()));
    b
}

/// The square's document: one mesh over the buffer `square_bin` lays out, with `material` its
/// only material and `textures`, `images` and `buffer` (the only buffer) as given.
pub fn square_gltf(material: Value, textures: Value, images: Value, buffer: Value) -> Value {
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0
        }]}],
        "materials": [material],
        "textures": textures,
        "images": images,
        "buffers": [buffer],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    })
}

/// The square with the base colour `png` (texture 0, no sampler), image and buffer `bin` as
/// data URIs.
pub fn data_uri_square(png: &[u8], bin: &[u8]) -> Value {
    square_gltf(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
        json!([{"source": 0}]),
        json!([{"uri": data_uri("image/png", png)}]),
        json!({"byteLength": bin.len(), "uri": data_uri("application/octet-stream", bin)}),
    )
}

// ---------------------------------------------------------------------------------------------
// Running pamip

/// `o`, checked to be a success (its stderr shown when it is not).
pub fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// What the child did.
pub struct Run {
    /// `None`: killed at the deadline.
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// Runs `pamip args` in `dir` with `env`, killed once it has run past `deadline`; stdout and
/// stderr go to files outside `dir` (a full pipe cannot block it, and `dir` holds only the
/// case's files).
pub fn run_with_deadline(
    dir: &Path,
    args: &[&str],
    env: &[(&str, &str)],
    deadline: Duration,
) -> Run {
    let logs = tempfile::tempdir().unwrap();
    let (out, err) = (logs.path().join("stdout"), logs.path().join("stderr"));
    let t = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("run pamip");
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if t.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap()).into_owned();
    Run {
        code,
        stdout: read(&out),
        stderr: read(&err),
        elapsed: t.elapsed(),
    }
}

/// Runs `pamip args` in `dir` to its end, which must be a success: the seconds it took (what
/// [`interrupt_after`]'s delays are fractions of).
pub fn seconds_to_finish(args: &[String], dir: &Path) -> f64 {
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run pamip");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    t.elapsed().as_secs_f64()
}

/// Starts `pamip args` in `dir` (stdout dropped, stderr kept), sends it `signal` (`-INT`,
/// `-TERM`) after `seconds` and waits for it.
pub fn interrupt_after(args: &[String], dir: &Path, seconds: f64, signal: &str) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let _ = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    child.wait_with_output().unwrap()
}

/// What is wrong with `r`, a run in `dir` that must have refused its input: status 2 (not
/// killed at its deadline), within `quick` when given, and `dir` left as it was (`before`, its
/// [`snapshot`]): nothing written, changed or removed. What stderr must say is the caller's.
pub fn refusal_problems(
    r: &Run,
    dir: &Path,
    before: &BTreeMap<PathBuf, Entry>,
    quick: Option<Duration>,
) -> Vec<String> {
    let mut problems = Vec::new();
    match r.code {
        Some(2) => {}
        None => problems.push(format!(
            "still running after {:.0} s (killed)",
            r.elapsed.as_secs_f64()
        )),
        Some(c) => problems.push(format!("exit status {c}")),
    }
    if quick.is_some_and(|q| r.elapsed > q) {
        problems.push(format!("took {:.1} s", r.elapsed.as_secs_f64()));
    }
    let after = snapshot(dir);
    for (p, e) in &after {
        match before.get(p) {
            None => problems.push(format!("wrote {}", p.display())),
            Some(b) if b != e => problems.push(format!("changed {}", p.display())),
            _ => {}
        }
    }
    for p in before.keys().filter(|p| !after.contains_key(*p)) {
        problems.push(format!("removed {}", p.display()));
    }
    problems
}

/// Fails, listing them one a line, when any of the `ran` cases of a suite failed (`failures`:
/// `<case>: <its problems>`).
pub fn assert_no_failures(failures: &[String], ran: usize) {
    assert!(
        failures.is_empty(),
        "{} of {ran} cases:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Each asset's status in `batch --json` output, by name.
pub fn statuses(v: &Value) -> BTreeMap<String, String> {
    v["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            (
                o["name"].as_str().unwrap().to_string(),
                o["status"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// What is on disk

/// What is at a path, links not followed (FIFOs and devices are never opened).
#[derive(Debug, PartialEq)]
pub enum Entry {
    File(Vec<u8>),
    Dir,
    Link(PathBuf),
    /// A FIFO, socket or device: what it is (`fifo`, `socket`, `char 1:3`, `block 240:0`), so
    /// that one replaced by another kind of file, or by another device, shows.
    Other(String),
}

/// What a special file is, for [`Entry::Other`].
fn special_kind(meta: &std::fs::Metadata) -> String {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let ft = meta.file_type();
    let dev = |k: &str| format!("{k} {}:{}", meta.rdev() >> 8 & 0xfff, meta.rdev() & 0xff);
    if ft.is_fifo() {
        "fifo".into()
    } else if ft.is_socket() {
        "socket".into()
    } else if ft.is_char_device() {
        dev("char")
    } else if ft.is_block_device() {
        dev("block")
    } else {
        "other".into()
    }
}

/// Makes a special file at `path`, never touching a real one: `fifo` (mkfifo), `socket` (a
/// bound Unix socket, left behind), or a device node of its own made with `mknod`: `null`
/// (character 1:3, the null device's numbers: what is written vanishes), `full` (1:7: every
/// write fails with "no space left"), `block` (block 240:0, in the range for local use, which
/// no driver claims: opening it fails). `Err` says why it cannot be made here (device nodes
/// need root), for the case to be skipped with that message.
pub fn make_special(path: &Path, kind: &str) -> Result<(), String> {
    let mknod = |args: &[&str]| {
        let ok = Command::new("mknod")
            .arg(path)
            .args(args)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            Ok(())
        } else {
            Err(format!(
                "mknod {} {} failed (device nodes need root)",
                path.display(),
                args.join(" ")
            ))
        }
    };
    match kind {
        "fifo" => {
            let ok = Command::new("mkfifo")
                .arg(path)
                .status()
                .is_ok_and(|s| s.success());
            if ok {
                Ok(())
            } else {
                Err("mkfifo is missing or failed".into())
            }
        }
        "socket" => std::os::unix::net::UnixListener::bind(path)
            .map(drop)
            .map_err(|e| format!("cannot bind a socket: {e}")),
        "null" => mknod(&["c", "1", "3"]),
        "full" => mknod(&["c", "1", "7"]),
        "block" => mknod(&["b", "240", "0"]),
        other => panic!("unknown special file {other}"),
    }
}

/// Every entry under `dir` (links not followed), by path relative to `dir`.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Entry> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let meta = std::fs::symlink_metadata(&p).unwrap();
            let entry = if meta.file_type().is_symlink() {
                Entry::Link(std::fs::read_link(&p).unwrap())
            } else if meta.is_dir() {
                stack.push(p.clone());
                Entry::Dir
            } else if meta.is_file() {
                Entry::File(std::fs::read(&p).unwrap())
            } else {
                Entry::Other(special_kind(&meta))
            };
            out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), entry);
        }
    }
    out
}
