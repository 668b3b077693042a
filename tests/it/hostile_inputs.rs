//! A corpus of broken inputs, run through the `pamip` binary, each with the exact error line it
//! must produce: exit status 2, one line on stderr naming the file and the problem, nothing
//! written (no output directory, no temporary file), no panic, inputs untouched. Then what
//! must never be lost: inputs that an output would replace, outputs replaced only whole, a
//! failing method that leaves the others' outputs, and Ctrl-C.
//!
//! Every input is generated here. `{d}` in arguments and expected lines stands for the case's
//! temporary directory. `PAMIP_CORPUS_PRINT=1` prints what each case gives instead of checking.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use serde_json::{json, Value};

use crate::common;
use common::inputs::{
    assert_no_failures, base64, data_uri_square, encode, interrupt_after, make_special, png,
    refusal_problems, run_with_deadline, seconds_to_finish, snapshot, square_bin, Entry, SQUARE_UV,
};

// ---------------------------------------------------------------------------------------------
// Inputs

fn jpeg() -> Vec<u8> {
    let img =
        image::RgbImage::from_fn(16, 16, |x, y| image::Rgb([(x * 9) as u8, (y * 5) as u8, 9]));
    encode(img.into(), image::ImageFormat::Jpeg)
}

fn exr() -> Vec<u8> {
    exr_with(0.5)
}

/// An 8 x 4 RGB float EXR whose texel (x, y) is `(x, y, blue)`.
fn exr_with(blue: f32) -> Vec<u8> {
    let img = image::Rgb32FImage::from_fn(8, 4, |x, y| image::Rgb([x as f32, y as f32, blue]));
    encode(img.into(), image::ImageFormat::OpenExr)
}

/// A float EXR of `w x h` with the channels `names`, channel `k` of texel `i` being
/// `value(k, i)` (`image` writes RGB(A) only).
pub fn exr_channels(
    w: usize,
    h: usize,
    names: &[&str],
    value: impl Fn(usize, usize) -> f32,
) -> Vec<u8> {
    use exr::prelude::*;
    let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            AnyChannel::new(
                *n,
                FlatSamples::F32((0..w * h).map(|i| value(k, i)).collect()),
            )
        })
        .collect();
    let img = Image::from_channels((w, h), AnyChannels::sort(channels));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write().to_buffered(&mut out).unwrap();
    out.into_inner()
}

/// A PNG chunk with its CRC.
fn chunk(kind: &[u8; 4], body: &[u8]) -> Vec<u8> {
    let mut crc_in = kind.to_vec();
    crc_in.extend_from_slice(body);
    let mut out = (body.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(&crc_in);
    out.extend_from_slice(&crc32(&crc_in).to_be_bytes());
    out
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb88320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG whose IHDR says `w x h` (RGB, 8 bits) and whose data is one tiny IDAT.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    png_header(w, h, 8)
}

fn png_header(w: u32, h: u32, depth: u8) -> Vec<u8> {
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[depth, 2, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend(chunk(b"IHDR", &ihdr));
    out.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    out.extend(chunk(b"IEND", &[]));
    out
}

const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                   f 1/1 2/2 3/3 4/4\n";

/// The binary buffer of the glTF square: positions (48 bytes), UVs (32), u16 indices (12).
fn gltf_bin() -> Vec<u8> {
    square_bin(SQUARE_UV)
}

/// A valid `.gltf`: a textured square, buffer and image as data URIs.
fn gltf() -> Value {
    let mut d = data_uri_square(&png(4, 4), &gltf_bin());
    d["textures"][0]["sampler"] = json!(0);
    d["samplers"] = json!([{"wrapS": 33071, "wrapT": 33071}]);
    d
}

fn gltf_with(f: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut d = gltf();
    f(&mut d);
    serde_json::to_vec(&d).unwrap()
}

/// A `.glb` of the square: the buffer is the BIN chunk.
fn glb(total_len_delta: i64, with_bin: bool) -> Vec<u8> {
    let mut d = gltf();
    let bin = gltf_bin();
    d["buffers"] = json!([{"byteLength": bin.len()}]);
    let mut text = serde_json::to_vec(&d).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut body = (text.len() as u32).to_le_bytes().to_vec();
    body.extend_from_slice(b"JSON");
    body.extend_from_slice(&text);
    if with_bin {
        body.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        body.extend_from_slice(b"BIN\0");
        body.extend_from_slice(&bin);
    }
    let total = (12 + body.len()) as i64 + total_len_delta;
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

// ---------------------------------------------------------------------------------------------
// The corpus

struct Case {
    name: &'static str,
    /// Files of the case (beside `tex.png` and `quad.obj`, which every case has).
    files: Vec<(&'static str, Vec<u8>)>,
    /// Arguments after `generate`; `-o {d}/out` is added.
    args: Vec<&'static str>,
    /// The whole stderr line.
    expected: &'static str,
}

fn case(
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: &[&'static str],
    expected: &'static str,
) -> Case {
    Case {
        name,
        files,
        args: args.to_vec(),
        expected,
    }
}

/// A texture case: `bad.<ext>` as the texture of the valid quad.
fn texture(name: &'static str, file: &'static str, bytes: Vec<u8>, expected: &'static str) -> Case {
    case(
        name,
        vec![(file, bytes)],
        &["quad.obj", "-t", file],
        expected,
    )
}

fn obj(name: &'static str, text: &str, expected: &'static str) -> Case {
    case(
        name,
        vec![("bad.obj", text.as_bytes().to_vec())],
        &["bad.obj", "-t", "tex.png"],
        expected,
    )
}

fn gltf_case(name: &'static str, bytes: Vec<u8>, expected: &'static str) -> Case {
    case(name, vec![("bad.gltf", bytes)], &["bad.gltf"], expected)
}

fn corpus() -> Vec<Case> {
    let good_png = png(8, 8);
    let mut crc = good_png.clone();
    crc[29] ^= 0xff; // IHDR's CRC
    let mut idat = good_png.clone();
    let at = idat.windows(4).position(|w| w == b"IDAT").unwrap() + 6;
    for b in &mut idat[at..at + 8] {
        *b ^= 0x5a;
    }
    let depth = png_header(4, 4, 3); // bit depth 3 for RGB: invalid
    let jpg = jpeg();
    let mut sof = jpg.clone();
    let at = sof.windows(2).position(|w| w == [0xff, 0xc0]).unwrap();
    sof[at + 9] = 0; // no components
    let mut huge_jpg = jpg.clone();
    huge_jpg[at + 5..at + 9].copy_from_slice(&[0xfd, 0xe8, 0xfd, 0xe8]); // 65000 x 65000
    let ex = exr();
    let mut exr_bad = ex.clone();
    exr_bad[4] = 99; // version

    let mut v = vec![
        // --- PNG
        texture("png: signature only", "bad.png", good_png[..8].to_vec(), "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): unexpected end of file"),
        texture(
            "png: truncated IHDR",
            "bad.png",
            good_png[..20].to_vec(),
            "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): unexpected end of file",
        ),
        texture(
            "png: truncated data",
            "bad.png",
            good_png[..good_png.len() / 2].to_vec(),
            "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): unexpected end of file",
        ),
        texture("png: IHDR CRC mismatch", "bad.png", crc, "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Png: CRC error: expected 0xb46d29dc have 0x4b6d29dc while decoding ChunkType { type: IHDR, critical: true, private: false, reserved: false, safecopy: false } chunk."),
        texture("png: corrupted zlib data", "bad.png", idat, "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Png: Corrupt deflate stream. InvalidBlockType"),
        texture("png: invalid bit depth", "bad.png", depth, "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Png: Invalid bit depth 3."),
        texture("png: zero width", "bad.png", png_header_only(0, 4), "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Png: Invalid image dimensions"),
        texture("png: zero height", "bad.png", png_header_only(4, 0), "error: bad.png: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Png: Invalid image dimensions"),
        texture("png: wider than the limit", "wide.png", png(16385, 1), "error: wide.png: texture is 16385x1; the largest supported is 16384 x 16384"),
        texture("png: taller than the limit", "tall.png", png(1, 16385), "error: tall.png: texture is 1x16385; the largest supported is 16384 x 16384"),
        texture(
            "png: header claims 100000^2",
            "bomb.png",
            png_header_only(100_000, 100_000),
            "error: bomb.png: texture is 100000x100000; the largest supported is 16384 x 16384",
        ),
        // --- JPEG
        texture("jpeg: SOI only", "bad.jpg", jpg[..2].to_vec(), "error: bad.jpg: not a supported image (PNG, JPEG or OpenEXR): the format could not be determined from the content"),
        texture(
            "jpeg: truncated",
            "bad.jpg",
            jpg[..jpg.len() / 3].to_vec(),
            "error: bad.jpg: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Jpeg: I/O errors Not enough bytes, expected 16 but found 8",
        ),
        texture("jpeg: no components", "bad.jpg", sof, "error: bad.jpg: not a supported image (PNG, JPEG or OpenEXR): Format error decoding Jpeg: Error parsing SOF segment. Reason:Number of components cannot be zero."),
        texture("jpeg: header claims 65000^2", "bomb.jpg", huge_jpg, "error: bomb.jpg: texture is 65000x65000; the largest supported is 16384 x 16384"),
        // --- OpenEXR
        texture("exr: an infinite sample", "bad.exr", exr_with(f32::INFINITY), "error: bad.exr: the sample at row 0, column 0, channel 2 is inf; float textures must be finite"),
        texture("exr: a NaN sample", "bad.exr", exr_with(f32::NAN), "error: bad.exr: the sample at row 0, column 0, channel 2 is NaN; float textures must be finite"),
        texture("exr: a sample past 2^60", "bad.exr", exr_with(-1e30), "error: bad.exr: the sample at row 0, column 0, channel 2 is -1e30; float samples may be at most 2^60 (1.1529215e18) in magnitude (scale the texture)"),
        texture("exr: two channels without alpha", "bad.exr", exr_channels(4, 4, &["U", "V"], |k, i| (k + i) as f32), "error: bad.exr: not a supported image (PNG, JPEG or OpenEXR): its channels are U, V; pamip reads R, G, B (and A), one channel (grey) or one channel with A (grey-alpha)"),
        texture("exr: magic only", "bad.exr", ex[..4].to_vec(), "error: bad.exr: not a supported image (PNG, JPEG or OpenEXR): Format error decoding OpenExr: invalid: reference to missing bytes"),
        texture("exr: truncated", "bad.exr", ex[..ex.len() / 2].to_vec(), "error: bad.exr: not a supported image (PNG, JPEG or OpenEXR): Format error decoding OpenExr: invalid: reference to missing bytes"),
        texture("exr: unknown version", "bad.exr", exr_bad, "error: bad.exr: not a supported image (PNG, JPEG or OpenEXR): Format error decoding OpenExr: not supported: file versions other than 2.0 are not supported"),
        // --- not images
        texture("empty file", "empty.png", Vec::new(), "error: empty.png: not a supported image (PNG, JPEG or OpenEXR): the format could not be determined from the content"),
        texture(
            "text named .png",
            "text.png",
            b"hello, world\n".to_vec(),
            "error: text.png: not a supported image (PNG, JPEG or OpenEXR): the format could not be determined from the content",
        ),
        texture(
            "a GIF",
            "anim.png",
            b"GIF89a\x02\0\x02\0\0\0\0;".to_vec(),
            "error: anim.png: not a supported image (PNG, JPEG or OpenEXR): the content is Gif",
        ),
        texture(
            "a BMP",
            "pic.png",
            [b"BM".as_slice(), &[0u8; 60]].concat(),
            "error: pic.png: not a supported image (PNG, JPEG or OpenEXR): the content is Bmp",
        ),
        case(
            "texture is a directory",
            vec![],
            &["quad.obj", "-t", "."],
            "error: .: cannot read: not a regular file (a directory)",
        ),
        case(
            "texture is /dev/zero",
            vec![],
            &["quad.obj", "-t", "/dev/zero"],
            "error: /dev/zero: cannot read: not a regular file (a device, FIFO or socket)",
        ),
        // --- OBJ
        obj(
            "obj: vertex index past the end",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 9/1\n",
            "error: bad.obj: line 5: face refers to vertex 9 but the file has 3 vertices (v); index out of range",
        ),
        obj(
            "obj: vt index past the end",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
            "error: bad.obj: line 5: face refers to texture vertex 2 but the file has 1 (vt); index out of range",
        ),
        obj(
            "obj: index 0",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 0/1 2/1 3/1\n",
            "error: bad.obj: line 5: face index 0 for a vertex (v) (OBJ indices start at 1); index out of range",
        ),
        obj(
            "obj: relative index before the first",
            "v 0 0 0\nvt 0 0\nf -2/1 -1/1 -1/1\n",
            "error: bad.obj: line 3: relative face index -2 for a vertex (v) reaches before the first one (1 read so far); index out of range",
        ),
        obj(
            "obj: unreadable index",
            "v 0 0 0\nvt 0 0\nf 1/1 x/1 1/1\n",
            "error: bad.obj: line 3: cannot read face index 'x'",
        ),
        obj(
            "obj: face without a v index",
            "v 0 0 0\nvt 0 0\nf /1 1/1 1/1\n",
            "error: bad.obj: line 3: face vertex without a v index",
        ),
        obj("obj: no vt", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "error: bad.obj: has no texture coordinates (vt): none of its 1 faces gives v/vt indices"),
        obj(
            "obj: NaN position",
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
            "error: bad.obj: line 2: non-finite coordinate at vertex 2",
        ),
        obj(
            "obj: infinite vt",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt inf 0\nf 1/1 2/1 3/1\n",
            "error: bad.obj: line 4: non-finite coordinate at texture vertex 1 (vt)",
        ),
        obj(
            "obj: overflowing position",
            "v 1e400 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
            "error: bad.obj: line 1: non-finite coordinate at vertex 1",
        ),
        obj(
            "obj: zero w",
            "v 0 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
            "error: bad.obj: line 1: non-finite coordinate at vertex 1 (w = 0)",
        ),
        obj("obj: short vertex line", "v 0 0\n", "error: bad.obj: line 1: cannot read the vertex position (v x y z)"),
        obj(
            "obj: faces of two vertices",
            "v 0 0 0\nv 1 0 0\nvt 0 0\nf 1/1 2/1\n",
            "error: bad.obj: no triangles (the file has no faces with three or more vertices)",
        ),
        obj(
            "obj: empty file",
            "",
            "error: bad.obj: no triangles (the file has no faces with three or more vertices)",
        ),
        obj(
            "obj: binary garbage",
            "\u{0}\u{1}\u{2}\u{ff}garbage\u{7f}\n",
            "error: bad.obj: no triangles (the file has no faces with three or more vertices)",
        ),
        obj(
            "obj: only degenerate triangles",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
            "error: bad.obj: none of its 1 triangles has both a 3-D and a UV area; nothing to measure",
        ),
        obj(
            "obj: UV beyond 2^24",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 3e7 1\nf 1/1 2/2 3/3\n",
            "error: bad.obj: triangle 0 has the UV coordinate 30000000, beyond the supported range of +-16777216 (2^24)",
        ),
        obj(
            "obj: UVs over a million tiles",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt -1e5 -1e5\nvt 1e5 -1e5\nvt -1e5 1e5\nf 1/1 2/2 3/3\n",
            "error: bad.obj: the surface measurement would visit more than 67112960 grid cells (16 times the 16 x 16 grid, plus 2^26), reached at triangle 0: the UVs cover the texture too many times over, or span too many tiles in repeat or mirror mode",
        ),
        case(
            "obj: map_Kd names a missing texture",
            vec![
                (
                    "m.obj",
                    format!("mtllib m.mtl\nusemtl a\n{OBJ}").into_bytes(),
                ),
                ("m.mtl", b"newmtl a\nmap_Kd missing.png\n".to_vec()),
            ],
            &["m.obj"],
            "error: missing.png: cannot read: No such file or directory (os error 2)",
        ),
        case(
            "obj: map_Kd names /dev/zero",
            vec![
                (
                    "m.obj",
                    format!("mtllib m.mtl\nusemtl a\n{OBJ}").into_bytes(),
                ),
                ("m.mtl", b"newmtl a\nmap_Kd /dev/zero\n".to_vec()),
            ],
            &["m.obj"],
            "error: /dev/zero: cannot read: not a regular file (a device, FIFO or socket)",
        ),
        case("obj: no texture anywhere", vec![], &["quad.obj"], "error: quad.obj: names no texture; pass one with --texture <IMAGE>"),
        case(
            "mesh: unknown extension",
            vec![("m.stl", b"solid".to_vec())],
            &["m.stl", "-t", "tex.png"],
            "error: m.stl: unsupported mesh format (expected .obj, .gltf or .glb)",
        ),
        case("mesh: missing", vec![], &["nope.obj", "-t", "tex.png"], "error: nope.obj: cannot read: No such file or directory (os error 2)"),
        // --- glTF
        gltf_case("gltf: not JSON", b"{\"asset\": ".to_vec(), "error: bad.gltf: not a valid glTF 2.0 file: EOF while parsing a value at line 1 column 10"),
        gltf_case("gltf: JSON but not glTF", b"[1, 2, 3]".to_vec(), "error: bad.gltf: not a valid glTF 2.0 file: invalid type: integer `1`, expected a sequence at line 1 column 2"),
        gltf_case(
            "gltf: POSITION as VEC2",
            gltf_with(|d| d["accessors"][0]["type"] = json!("VEC2")),
            "error: bad.gltf: mesh 0 primitive 0 POSITION (accessor 0): has type Vec2 of F32, expected Vec3 of F32",
        ),
        gltf_case(
            "gltf: TEXCOORD_0 as VEC3",
            gltf_with(|d| d["accessors"][1]["type"] = json!("VEC3")),
            "error: bad.gltf: mesh 0 primitive 0 TEXCOORD_0 (accessor 1): has type Vec3 of F32, expected Vec2 of F32 or U8 or U16",
        ),
        gltf_case(
            "gltf: float indices",
            gltf_with(|d| d["accessors"][2]["componentType"] = json!(5126)),
            "error: bad.gltf: mesh 0 primitive 0 indices (accessor 2): has type Scalar of F32, expected Scalar of U8 or U16 or U32",
        ),
        gltf_case(
            "gltf: unknown component type",
            gltf_with(|d| d["accessors"][0]["componentType"] = json!(1234)),
            "error: bad.gltf: not a valid glTF 2.0 file: accessors[0].componentType: Invalid value",
        ),
        gltf_case(
            "gltf: accessor offset past its view",
            gltf_with(|d| d["accessors"][1]["byteOffset"] = json!(64)),
            "error: bad.gltf: mesh 0 primitive 0 TEXCOORD_0 (accessor 1): 4 elements at byte 64 reach past the end of buffer view 1 (32 bytes)",
        ),
        gltf_case(
            "gltf: accessor count past its view",
            gltf_with(|d| d["accessors"][0]["count"] = json!(1000)),
            "error: bad.gltf: mesh 0 primitive 0 POSITION (accessor 0): 1000 elements at byte 0 reach past the end of buffer view 0 (48 bytes)",
        ),
        gltf_case(
            "gltf: view past the buffer",
            gltf_with(|d| d["bufferViews"][2]["byteOffset"] = json!(4000)),
            "error: bad.gltf: mesh 0 primitive 0 indices (accessor 2): buffer view 2 (bytes 4000..+12) reaches past the end of buffer 0 (92 bytes)",
        ),
        gltf_case(
            "gltf: view names a missing buffer",
            gltf_with(|d| d["bufferViews"][0]["buffer"] = json!(3)),
            "error: bad.gltf: not a valid glTF 2.0 file: bufferViews[0].buffer: Index out of bounds",
        ),
        gltf_case(
            "gltf: no buffers at all",
            gltf_with(|d| {
                d.as_object_mut().unwrap().remove("buffers");
            }),
            "error: bad.gltf: not a valid glTF 2.0 file: bufferViews[0].buffer: Index out of bounds; bufferViews[1].buffer: Index out of bounds; bufferViews[2].buffer: Index out of bounds",
        ),
        gltf_case(
            "gltf: external buffer missing",
            gltf_with(|d| d["buffers"][0]["uri"] = json!("missing.bin")),
            "error: bad.gltf: buffer 0 (missing.bin): cannot read: No such file or directory (os error 2)",
        ),
        gltf_case(
            "gltf: buffer is /dev/zero",
            gltf_with(|d| d["buffers"][0]["uri"] = json!("/dev/zero")),
            "error: bad.gltf: buffer 0 (/dev/zero): cannot read: not a regular file (a device, FIFO or socket)",
        ),
        gltf_case(
            "gltf: buffer shorter than byteLength",
            gltf_with(|d| d["buffers"][0]["byteLength"] = json!(400)),
            "error: bad.gltf: buffer 0 (data URI): byteLength is 400 but the data has only 92 bytes",
        ),
        gltf_case(
            "gltf: buffer data URI does not decode",
            gltf_with(|d| {
                d["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,AAA*AAAA")
            }),
            "error: bad.gltf: buffer 0 (data URI): the data URI does not decode as base64: Invalid byte 42, offset 3.",
        ),
        gltf_case(
            "gltf: image data URI does not decode",
            gltf_with(|d| d["images"][0]["uri"] = json!("data:image/png;base64,iVBO!!")),
            "error: bad.gltf: images[0]: the data URI does not decode as base64: invalid character '!' at offset 4",
        ),
        gltf_case(
            "gltf: image is not an image",
            gltf_with(|d| {
                d["images"][0]["uri"] =
                    json!(format!("data:image/png;base64,{}", base64(b"plain text")))
            }),
            "error: bad.gltf#images[0]: not a supported image (PNG, JPEG or OpenEXR): the format could not be determined from the content",
        ),
        gltf_case(
            "gltf: image view holds vertex data",
            gltf_with(|d| d["images"][0] = json!({"bufferView": 0, "mimeType": "image/png"})),
            "error: bad.gltf#images[0]: not a supported image (PNG, JPEG or OpenEXR): the format could not be determined from the content",
        ),
        gltf_case(
            "gltf: image names a missing file",
            gltf_with(|d| d["images"][0]["uri"] = json!("missing.png")),
            "error: missing.png: cannot read: No such file or directory (os error 2)",
        ),
        gltf_case(
            "gltf: material names a missing texture",
            gltf_with(|d| {
                d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = json!(3)
            }),
            "error: bad.gltf: not a valid glTF 2.0 file: materials[0].pbrMetallicRoughness.baseColorTexture.index: Index out of bounds",
        ),
        gltf_case(
            "gltf: texture names a missing image",
            gltf_with(|d| d["textures"][0]["source"] = json!(7)),
            "error: bad.gltf: not a valid glTF 2.0 file: textures[0].source: Index out of bounds",
        ),
        gltf_case(
            "gltf: texture names a missing sampler",
            gltf_with(|d| d["textures"][0]["sampler"] = json!(2)),
            "error: bad.gltf: not a valid glTF 2.0 file: textures[0].sampler: Index out of bounds",
        ),
        case(
            "gltf: --texture-index out of range",
            vec![("ok.gltf", gltf_with(|_| ()))],
            &["ok.gltf", "--texture-index", "5"],
            "error: ok.gltf: texture index 5 out of range (the file has 1 textures)",
        ),
        gltf_case(
            "gltf: cyclic nodes",
            gltf_with(|d| d["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}])),
            "error: bad.gltf: node hierarchy is cyclic (node 0 is its own ancestor)",
        ),
        gltf_case(
            "gltf: node is its own child",
            gltf_with(|d| d["nodes"] = json!([{"mesh": 0, "children": [0]}])),
            "error: bad.gltf: node hierarchy is cyclic (node 0 is its own ancestor)",
        ),
        gltf_case(
            "gltf: scene names a missing node",
            gltf_with(|d| d["scenes"][0]["nodes"] = json!([4])),
            "error: bad.gltf: not a valid glTF 2.0 file: scenes[0].nodes[0]: Index out of bounds",
        ),
        gltf_case(
            "gltf: index past the vertices",
            {
                let mut bin = gltf_bin();
                bin[80..82].copy_from_slice(&9u16.to_le_bytes());
                gltf_with(|d| {
                    d["buffers"][0]["uri"] = json!(format!(
                        "data:application/octet-stream;base64,{}",
                        base64(&bin)
                    ))
                })
            },
            "error: bad.gltf: mesh 0 primitive 0: index 9 out of range (the primitive has 4 vertices)",
        ),
        gltf_case(
            "gltf: NaN position",
            {
                let mut bin = gltf_bin();
                bin[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
                gltf_with(|d| {
                    d["buffers"][0]["uri"] = json!(format!(
                        "data:application/octet-stream;base64,{}",
                        base64(&bin)
                    ))
                })
            },
            "error: bad.gltf: mesh 0 primitive 0: non-finite coordinate at vertex 0",
        ),
        gltf_case(
            "gltf: no TEXCOORD_0",
            gltf_with(|d| {
                d["meshes"][0]["primitives"][0]["attributes"]
                    .as_object_mut()
                    .unwrap()
                    .remove("TEXCOORD_0");
            }),
            "error: bad.gltf: mesh 0 primitive 0: its material reads the texture through TEXCOORD_0, which the primitive does not have",
        ),
        gltf_case(
            "gltf: points only",
            gltf_with(|d| d["meshes"][0]["primitives"][0]["mode"] = json!(0)),
            "error: bad.gltf: no triangles (the scene places no triangle primitives)",
        ),
        case(
            "glb: truncated",
            vec![("bad.glb", glb(0, true)[..40].to_vec())],
            &["bad.glb"],
            "error: bad.glb: not a valid glTF 2.0 file: could not completely read the object",
        ),
        case(
            "glb: length field too short",
            vec![("bad.glb", glb(-2000, true))],
            &["bad.glb"],
            "error: bad.glb: not a valid glTF 2.0 file: could not completely read the object",
        ),
        case(
            "glb: no BIN chunk",
            vec![("bad.glb", glb(0, false))],
            &["bad.glb"],
            "error: bad.glb: buffer 0 (the GLB binary chunk): the GLB file has no binary chunk",
        ),
        case(
            "glb: header only",
            vec![("bad.glb", b"glTF\x02\0\0\0".to_vec())],
            &["bad.glb"],
            "error: bad.glb: truncated GLB header (less than 12 bytes)",
        ),
    ];
    // A texture of 1 x N is fine (see `one_by_n_textures_work`); zero and over-limit are above.
    v.retain(|c| !c.name.is_empty());
    v
}

fn list(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(list(&p));
        }
        out.push(p);
    }
    out.sort();
    out
}

#[test]
fn broken_inputs_fail_with_their_exact_error() {
    let print = std::env::var_os("PAMIP_CORPUS_PRINT").is_some();
    let mut failures = Vec::new();
    let cases = corpus();
    for c in &cases {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        std::fs::write(d.join("tex.png"), png(8, 8)).unwrap();
        std::fs::write(d.join("quad.obj"), OBJ).unwrap();
        for (name, bytes) in &c.files {
            std::fs::write(d.join(name), bytes).unwrap();
        }
        let before = snapshot(d);
        let ds = d.to_str().unwrap();
        let mut args: Vec<String> = vec!["generate".into()];
        args.extend(c.args.iter().map(|a| a.replace("{d}", ds)));
        args.extend(["-o".to_string(), format!("{ds}/out")]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = run_with_deadline(d, &args, &[], DEADLINE);
        let err = &r.stderr;
        if print {
            println!(
                "{:<45} {:?} {}",
                c.name,
                r.code,
                err.trim_end().replace(ds, "{d}")
            );
            continue;
        }
        let expected = format!("{}\n", c.expected.replace("{d}", ds));
        let mut problems = refusal_problems(&r, d, &before, None);
        if *err != expected {
            problems.push(format!("stderr {err:?}, expected {expected:?}"));
        }
        if err.contains("panicked") || err.contains("internal error") {
            problems.push("panicked".into());
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {}", c.name, problems.join("; ")));
        }
    }
    assert_no_failures(&failures, cases.len());
    assert!(cases.len() >= 70, "{}", cases.len());
}

// ---------------------------------------------------------------------------------------------
// Nothing lost

/// A child still running after this is killed (a hang fails its case).
const DEADLINE: Duration = Duration::from_secs(60);

fn run(args: &[&str], dir: &Path, env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(dir)
        .output()
        .expect("run pamip")
}

fn one_line_error(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    err.trim_end().to_string()
}

/// Runs `pamip args` in `d`, which must refuse with the one line `line` and leave every file
/// of `d` as it was.
fn refused(d: &Path, args: &[&str], line: &str) {
    let before = snapshot(d);
    assert_eq!(one_line_error(&run(args, d, &[])), line, "{args:?}");
    assert_eq!(snapshot(d), before, "{args:?}");
}

/// A temporary directory with the quad (`quad.obj`) and an `8 x 8` PNG `t.png`.
fn quad_dir() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("t.png"), png(8, 8)).unwrap();
    std::fs::write(tmp.path().join("quad.obj"), OBJ).unwrap();
    tmp
}

/// 1 x N and N x 1 textures are valid: every method makes a full chain for them.
#[test]
fn one_by_n_textures_work() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("quad.obj"), OBJ).unwrap();
    for (w, h) in [(1, 37), (64, 1), (1, 1)] {
        std::fs::write(d.join("t.png"), png(w, h)).unwrap();
        let o = run(
            &["generate", "quad.obj", "-t", "t.png", "-o", "out", "--json"],
            d,
            &[],
        );
        assert!(
            o.status.success(),
            "{w}x{h}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let r: Value = serde_json::from_slice(&o.stdout).unwrap();
        let levels = pamip::image::level_count(w as usize, h as usize);
        for m in r["methods"].as_array().unwrap() {
            assert_eq!(m["levels"].as_array().unwrap().len(), levels, "{w}x{h} {m}");
        }
        assert_eq!(
            r["methods"].as_array().unwrap().len(),
            pamip::Method::ALL.len()
        );
        assert!(r["failed"].as_array().unwrap().is_empty(), "{r}");
        std::fs::remove_dir_all(d.join("out")).unwrap();
    }
}

/// An output of `generate` that exists and is not a regular file: a FIFO, a socket, a block
/// device (a node of the test's own, no driver behind it) or a link to one is refused before
/// anything is loaded or written, with one line naming it, and every file stays as it was; a
/// character device (a node with the null device's numbers) is written through and stays
/// the device it was. Device nodes need root (`mknod`): those cases are skipped with a
/// message elsewhere.
#[test]
fn outputs_that_are_not_regular_files_are_never_replaced() {
    let tail = "; pamip replaces only regular files (and writes through character devices such as /dev/null); choose another --out";
    // (file under out/, what it is made as, a link to it instead, the line's "output is ...")
    let cases: [(&str, &str, bool, &str); 6] = [
        ("t.box.mip0.png", "fifo", false, "a FIFO"),
        ("t.box.mip3.png", "socket", false, "a socket"),
        ("t.box.ktx2", "block", false, "a block device"),
        (
            "t.box.mip1.png",
            "fifo",
            true,
            "a symbolic link to a FIFO (",
        ),
        (
            "t.box.ktx2",
            "socket",
            true,
            "a symbolic link to a socket (",
        ),
        (
            "t.box.dds",
            "block",
            true,
            "a symbolic link to a block device (",
        ),
    ];
    let mut ran = 0;
    for (file, kind, link, what) in cases {
        let tmp = quad_dir();
        let d = tmp.path();
        std::fs::create_dir(d.join("out")).unwrap();
        let target = if link {
            d.join("special")
        } else {
            d.join("out").join(file)
        };
        if let Err(why) = make_special(&target, kind) {
            println!("skipped {file} ({kind}): {why}");
            continue;
        }
        if link {
            std::os::unix::fs::symlink("../special", d.join("out").join(file)).unwrap();
        }
        let before = snapshot(d);
        let t = std::time::Instant::now();
        let o = run(
            &[
                "generate", "quad.obj", "-t", "t.png", "-m", "box", "-f", "png", "-f", "ktx2",
                "-f", "dds", "-o", "out",
            ],
            d,
            &[],
        );
        let err = one_line_error(&o);
        let start = format!("error: out/{file}: output is {what}");
        assert!(err.starts_with(&start), "{file} ({kind}): {err}");
        assert!(err.ends_with(tail), "{file} ({kind}): {err}");
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
        assert_eq!(snapshot(d), before, "{file} ({kind}): something changed");
        ran += 1;
    }
    println!("{ran} of {} cases ran", cases.len());
    // A character device is written through; the other outputs are written as usual.
    let tmp = quad_dir();
    let d = tmp.path();
    std::fs::create_dir(d.join("out")).unwrap();
    if let Err(why) = make_special(&d.join("out/t.box.ktx2"), "null") {
        println!("skipped the character device: {why}");
        return;
    }
    let o = run(
        &[
            "generate", "quad.obj", "-t", "t.png", "-m", "box", "-o", "out",
        ],
        d,
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = snapshot(d);
    assert_eq!(
        after[Path::new("out/t.box.ktx2")],
        Entry::Other("char 1:3".into())
    );
    assert!(matches!(
        after[Path::new("out/t.box.mip0.png")],
        Entry::File(_)
    ));
    assert!(
        !after.keys().any(|p| p.to_string_lossy().contains(".tmp-")),
        "{after:?}"
    );
}

#[test]
fn inputs_are_never_overwritten() {
    let tmp = quad_dir();
    let d = tmp.path();
    refused(
        d,
        &["generate", "quad.obj", "-t", "t.png", "-o", "t.png"],
        "error: t.png: --out is an input file, not a directory; choose a directory for the outputs",
    );
    // The material library has the name of an output (t.box.ktx2) in --out.
    std::fs::write(d.join("m.obj"), format!("mtllib t.box.ktx2\n{OBJ}")).unwrap();
    std::fs::write(d.join("t.box.ktx2"), "newmtl a\nmap_Kd t.png\n").unwrap();
    refused(
        d,
        &["generate", "m.obj", "-m", "box", "-o", "."],
        "error: ./t.box.ktx2: output would overwrite an input (t.box.ktx2); choose another --out",
    );
    // A glTF's external buffer has the name of an output (the embedded image's stem is the
    // mesh's).
    let bin = gltf_bin();
    std::fs::write(d.join("g.box.mip0.png"), &bin).unwrap();
    let doc = gltf_with(|v| v["buffers"][0]["uri"] = json!("g.box.mip0.png"));
    std::fs::write(d.join("g.gltf"), doc).unwrap();
    refused(
        d,
        &["generate", "g.gltf", "-m", "box", "-o", "."],
        "error: ./g.box.mip0.png: output would overwrite an input (g.box.mip0.png); choose another --out",
    );
    // An output name that is a symbolic link to an input, or a hard link to it.
    std::fs::create_dir(d.join("sym")).unwrap();
    std::os::unix::fs::symlink(d.join("t.png"), d.join("sym/t.box.mip0.png")).unwrap();
    std::fs::create_dir(d.join("hard")).unwrap();
    std::fs::hard_link(d.join("t.png"), d.join("hard/t.box.mip0.png")).unwrap();
    for out in ["sym", "hard", "sym/../hard"] {
        refused(
            d,
            &["generate", "quad.obj", "-t", "t.png", "-m", "box", "-o", out],
            &format!(
                "error: {out}/t.box.mip0.png: output would overwrite an input (t.png); choose another --out"
            ),
        );
    }
}

#[test]
fn a_failing_method_leaves_the_others_and_old_outputs_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("quad.obj"), OBJ).unwrap();
    let args = [
        "generate", "quad.obj", "-t", "t.png", "-m", "box", "-m", "pam-box", "-o", "out",
    ];
    // First run: texture A, both methods.
    std::fs::write(d.join("t.png"), png(8, 8)).unwrap();
    assert!(run(&args, d, &[]).status.success());
    let first = snapshot(&d.join("out"));
    assert_eq!(first.len(), 2 * (4 + 1));
    // Second run: texture B, pam-box fails. box's outputs are replaced (by B's), pam-box's stay
    // A's, whole; the error says what happened.
    let b = image::RgbImage::from_fn(8, 8, |x, y| {
        image::Rgb([(x * 30) as u8, 200, (y * 30) as u8])
    });
    std::fs::write(d.join("t.png"), encode(b.into(), image::ImageFormat::Png)).unwrap();
    let o = run(&args, d, &[("PAMIP_TEST_FAIL_METHOD", "pam-box")]);
    assert_eq!(
        one_line_error(&o),
        "error: method pam-box failed: internal error: failure injected by \
         PAMIP_TEST_FAIL_METHOD; the other methods' outputs were written"
    );
    let second = snapshot(&d.join("out"));
    assert_eq!(second.len(), first.len(), "no file added or lost");
    for ((p, old), (q, new)) in first.iter().zip(&second) {
        assert_eq!(p, q);
        let name = p.file_name().unwrap().to_string_lossy();
        if name.contains(".pam-box.") {
            assert_eq!(old, new, "{name} kept");
        } else {
            assert_ne!(old, new, "{name} replaced");
        }
    }
    // Every method failing writes nothing.
    let o = run(&args[..6], d, &[("PAMIP_TEST_FAIL_METHOD", "box")]);
    assert_eq!(
        one_line_error(&o),
        "error: method box failed: internal error: failure injected by \
         PAMIP_TEST_FAIL_METHOD; nothing was written"
    );
    assert_eq!(snapshot(&d.join("out")), second);
}

#[test]
fn the_memory_budget_is_checked_before_the_work() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("quad.obj"), OBJ).unwrap();
    std::fs::write(d.join("t.png"), png(64, 64)).unwrap();
    let quad = ["generate", "quad.obj", "-t", "t.png"];
    let o = run(
        &[&quad[..], &["--max-memory", "1MiB", "-o", "out"]].concat(),
        d,
        &[],
    );
    let err = one_line_error(&o);
    assert!(
        err.starts_with("error: this run would need about ")
            && err.contains("of memory (64 x 64 texture, 3 channels"),
        "{err}"
    );
    assert!(
        err.contains("more than the budget of 1.00 MiB (--max-memory)"),
        "{err}"
    );
    assert!(!d.join("out").exists());
    let within = ["--max-memory", "1 GiB", "-m", "box", "-o", "out"];
    let o = run(&[&quad[..], &within].concat(), d, &[]);
    assert!(o.status.success(), "{o:?}");
    let o = run(&["generate", "quad.obj", "--max-memory", "lots"], d, &[]);
    assert_eq!(o.status.code(), Some(2));
}

/// Ctrl-C (SIGINT) and SIGTERM at several moments of a run: it either finished (every output
/// there) or stopped with status 130 leaving nothing at all (no output, no temporary file, not
/// even the output directory it created).
#[test]
fn interrupts_leave_all_or_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ex = pamip::demo::example(384);
    pamip::demo::write_example(&ex, d).unwrap();
    let args = |out: &str| -> Vec<String> {
        [
            "generate", "demo.obj", "-m", "box", "-m", "tent", "-m", "pam-tent", "-m", "pam-box",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain(["-o".to_string(), out.to_string()])
        .collect()
    };
    // How long an uninterrupted run takes, and what it writes.
    let full = seconds_to_finish(&args("full"), d);
    let expected: Vec<String> = list(&d.join("full"))
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let mut interrupted = 0;
    // A loaded machine runs slower than the calibration run: signals then come too early or
    // too late for some fractions. Rounds with earlier fractions follow until two runs were
    // interrupted (every run is checked whatever its outcome).
    let fractions = [0.05, 0.3, 0.6, 0.8, 0.9, 0.97];
    let rounds = [1.0, 0.5, 0.25, 1.5];
    let tries = rounds
        .iter()
        .flat_map(|r| fractions.iter().map(move |f| f * r))
        .enumerate();
    for (k, frac) in tries {
        if interrupted >= 2 && k >= fractions.len() {
            break;
        }
        let frac = &frac;
        let out = format!("o{k}");
        let signal = if k % 2 == 0 { "-INT" } else { "-TERM" };
        let o = interrupt_after(&args(&out), d, full * frac, signal);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let names: Vec<String> = if d.join(&out).exists() {
            list(&d.join(&out))
                .iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
                .collect()
        } else {
            Vec::new()
        };
        let stray: Vec<&String> = list(d)
            .iter()
            .filter(|p| p.to_string_lossy().contains(".tmp-"))
            .map(|_| &out)
            .collect();
        assert!(stray.is_empty(), "temporary files left at {frac}");
        match o.status.code() {
            Some(0) => assert_eq!(names, expected, "finished at {frac}: every output"),
            Some(130) => {
                interrupted += 1;
                assert_eq!(err, "error: interrupted; no partial output was left\n");
                // All or nothing: a signal after the renames (a loaded machine) finds them whole.
                assert!(
                    !d.join(&out).exists() || names == expected,
                    "interrupted at {frac}: left {names:?}"
                );
            }
            other => panic!("status {other:?} at {frac}: {err}"),
        }
    }
    assert!(interrupted >= 2, "only {interrupted} runs were interrupted");
}
