//! Mesh and texture loaders. Every input is generated here, in a temporary directory.

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use pamip::color::srgb_to_linear;
use pamip::mesh::{self, LoadOptions, LoadedMesh, TextureRef};
use pamip::texture::{load::load_texture_file, load_texture, BitDepth, StoredFormat};
use pamip::{ColorSpace, EdgeMode, Edges, Error};
use serde_json::{json, Value};

fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&path, contents).unwrap();
    path
}

fn load(path: &Path) -> pamip::Result<LoadedMesh> {
    mesh::load(path, &LoadOptions::default())
}

/// The message of an `Error::Input`, checked to be one line and to name `path`.
fn input_error(result: pamip::Result<impl std::fmt::Debug>, path: &Path) -> String {
    match result {
        Err(Error::Input { path: p, message }) => {
            assert_eq!(p, path, "error names the wrong file: {message}");
            assert!(
                !message.contains('\n'),
                "message is not one line: {message:?}"
            );
            message
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// Whether a corner of `m` is at `pos` with the UV `uv`.
fn has_corner(m: &LoadedMesh, pos: [f64; 3], uv: [f64; 2]) -> bool {
    let (pos, uv) = (DVec3::from(pos), DVec2::from(uv));
    m.mesh
        .triangles
        .iter()
        .any(|t| (0..3).any(|k| t.pos[k].distance(pos) < 1e-6 && t.uv[k].distance(uv) < 1e-6))
}

/// Writes `contents` as `dir/name` and loads it as a mesh: the message of the input error it
/// must give.
fn mesh_error(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> String {
    let path = write(dir, name, contents);
    input_error(load(&path), &path)
}

/// A texture's stored format.
fn stored(depth: BitDepth, channels: usize) -> StoredFormat {
    StoredFormat { depth, channels }
}

// ---------------------------------------------------------------------------------------------
// OBJ

#[test]
fn obj_quad_and_pentagon_are_triangulated_with_v_flipped() {
    let dir = tempfile::tempdir().unwrap();
    // A unit quad at z = 0 and a pentagon of area 3 at z = 1 (a 2 x 1 rectangle with a roof of
    // area 1), the pentagon with relative indices.
    let obj = "\
# test
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0.25 0.1
vt 0.75 0.1
vt 0.75 0.6
vt 0.25 0.6
vn 0 0 1
f 1/1/1 2/2/1 3/3/1 4/4/1
o pentagon
v 0 0 1
v 2 0 1
v 2 1 1
v 1 2 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 0.5
vt 0.5 1
vt 0 0.5
f -5/-5 -4/-4 -3/-3 -2/-2 -1/-1
";
    let path = write(dir.path(), "shapes.obj", obj);
    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2 + 3);
    assert!(close(m.mesh.surface_area(), 1.0 + 3.0));
    assert!(m.texture.is_none());
    assert!(m.edges.is_none());
    // v is flipped: internal v = 1 - v_obj.
    assert!(has_corner(&m, [0.0, 0.0, 0.0], [0.25, 0.9]));
    assert!(has_corner(&m, [1.0, 1.0, 0.0], [0.75, 0.4]));
    assert!(has_corner(&m, [1.0, 2.0, 1.0], [0.5, 0.0]));
    // Same orientation in 3-D and in UV space for this planar, unmirrored mapping.
    for t in &m.mesh.triangles {
        assert!(t.area() > 0.0);
        assert!(t.uv_signed_area() < 0.0, "the flip mirrors the UVs");
    }
}

#[test]
fn obj_crlf_line_continuations_and_non_utf8_comments() {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = b"# caf\xe9\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\n".to_vec();
    obj.extend_from_slice(b"vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nvt 0 1\r\nf 1/1 2/2 \\\r\n 3/3 4/4\r\n");
    let path = write(dir.path(), "crlf.obj", obj);
    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2);
    assert!(close(m.mesh.surface_area(), 1.0));
}

#[test]
fn obj_extension_is_case_insensitive_and_unknown_ones_error() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    let path = write(dir.path(), "tri.OBJ", obj);
    assert_eq!(load(&path).unwrap().mesh.triangles.len(), 1);
    let path = write(dir.path(), "tri.ply", obj);
    let msg = input_error(load(&path), &path);
    assert_eq!(
        msg,
        "unsupported mesh format (expected .obj, .gltf or .glb)"
    );
}

#[test]
fn obj_map_kd_resolves_relative_to_the_mtl() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "\
mtllib materials/scene.mtl
v 0 0 0
v 1 0 0
v 0 1 0
vt 0 0
vt 1 0
vt 0 1
usemtl painted
f 1/1 2/2 3/3
";
    let mtl = "\
newmtl plain
Kd 1 1 1
newmtl painted
Kd 1 1
map_Kd -s 1 1 1 -clamp on textures/my albedo.png
";
    let path = write(dir.path(), "scene.obj", obj);
    write(dir.path(), "materials/scene.mtl", mtl);
    let tex = write(dir.path(), "materials/textures/my albedo.png", b"");
    let m = load(&path).unwrap();
    assert_eq!(m.texture, Some(TextureRef::File(tex)));

    // A missing MTL is not an error: there is just no texture.
    let path = write(
        dir.path(),
        "alone.obj",
        obj.replace("materials/", "nowhere/"),
    );
    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 1);
    assert_eq!(m.texture, None);
}

#[test]
fn obj_map_kd_falls_back_to_the_obj_directory() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "mtllib m/a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    let path = write(dir.path(), "a.obj", obj);
    write(dir.path(), "m/a.mtl", "newmtl x\nmap_Kd tex\\color.png\n");
    let tex = write(dir.path(), "tex/color.png", b"");
    assert_eq!(load(&path).unwrap().texture, Some(TextureRef::File(tex)));
}

/// OBJ files that are not meshes pamip can use, and what their error says: no texture
/// coordinates, non-finite ones, no faces.
#[test]
fn obj_without_vt_finite_coordinates_or_faces_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, says) in [
        (
            "novt.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "has no texture coordinates (vt)",
        ),
        (
            "normals.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",
            "has no texture coordinates (vt)",
        ),
        (
            "nan.obj",
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
            "non-finite coordinate at vertex 2",
        ),
        (
            "inf.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt inf 0\nvt 0 1\nf 1/1 2/2 3/3\n",
            "non-finite coordinate",
        ),
        (
            "lines.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nl 1 2 3\n",
            "no triangles",
        ),
        ("empty.obj", "", "no triangles"),
    ] {
        let msg = mesh_error(dir.path(), name, text);
        assert!(msg.contains(says), "{name}: {msg}");
    }
}

#[test]
fn obj_out_of_range_indices_error_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n";
    for (i, face) in [
        "f 1/1 2/2 9/3",
        "f 1/1 2/2 3/9",
        "f 0/1 2/2 3/3",
        "f 1/0 2/2 3/3",
        "f -4/1 2/2 3/3",
        "f 1/-7 2/2 3/3",
        "f 1/1 2/2 99999999999999999999/3",
        "f 1/1 2/2 -9223372036854775808/3",
    ]
    .iter()
    .enumerate()
    {
        let msg = mesh_error(
            dir.path(),
            &format!("bad{i}.obj"),
            format!("{head}{face}\n"),
        );
        assert!(
            msg.contains("out of range") || msg.contains("cannot read face index"),
            "{face}: {msg}"
        );
    }
}

#[test]
fn missing_mesh_file_errors() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["nothing.obj", "nothing.glb"] {
        let path = dir.path().join(name);
        let msg = input_error(load(&path), &path);
        assert!(msg.starts_with("cannot read"), "{msg}");
    }
}

// ---------------------------------------------------------------------------------------------
// glTF

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A binary buffer with its views and accessors, as glTF JSON.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()
        }));
        self.data.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn accessor(
        &mut self,
        bytes: &[u8],
        count: usize,
        ty: &str,
        component: u32,
        normalized: bool,
    ) -> usize {
        let view = self.view(bytes);
        let mut a = json!({
            "bufferView": view, "componentType": component, "count": count, "type": ty
        });
        if normalized {
            a["normalized"] = json!(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Positions, with the min and max glTF requires for them.
    fn vec3(&mut self, v: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let a = self.accessor(&bytes, v.len(), "VEC3", 5126, false);
        let bound = |f: fn(f32, f32) -> f32| -> Vec<f32> {
            (0..3)
                .map(|k| v.iter().map(|p| p[k]).fold(v[0][k], f))
                .collect()
        };
        self.accessors[a]["min"] = json!(bound(f32::min));
        self.accessors[a]["max"] = json!(bound(f32::max));
        a
    }

    fn vec2(&mut self, v: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, v.len(), "VEC2", 5126, false)
    }

    fn vec2_u16(&mut self, v: &[[u16; 2]]) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, v.len(), "VEC2", 5123, true)
    }

    fn indices(&mut self, v: &[u16]) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, v.len(), "SCALAR", 5123, false)
    }
}

const SQUARE: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];
const SQUARE_UV: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
const SQUARE_IDX: [u16; 6] = [0, 1, 2, 0, 2, 3];

fn png_bytes(w: u32, h: u32) -> Vec<u8> {
    let img =
        image::RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 20) as u8, (y * 20) as u8, 7]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A unit square under a node hierarchy: the root translates by (10, 0, 0) and scales by
/// (2, 3, 1), its child scales by (2, 1, 1), so the placed square has area 12.
fn square_scene(bin: &mut Bin) -> Value {
    let pos = bin.vec3(&SQUARE);
    let uv = bin.vec2(&SQUARE_UV);
    let idx = bin.indices(&SQUARE_IDX);
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"translation": [10.0, 0.0, 0.0], "scale": [2.0, 3.0, 1.0], "children": [1]},
            {"scale": [2.0, 1.0, 1.0], "mesh": 0}
        ],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx, "material": 0
        }]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33071, "wrapT": 33648}],
    })
}

/// The square scene (not finished) with a 3 x 5 PNG in its buffer, the one image (`image`
/// with the PNG's buffer view and type): the document, its buffer and the PNG.
fn square_with_png(mut image: Value) -> (Value, Bin, Vec<u8>) {
    let mut bin = Bin::default();
    let mut doc = square_scene(&mut bin);
    let png = png_bytes(3, 5);
    image["bufferView"] = json!(bin.view(&png));
    image["mimeType"] = json!("image/png");
    doc["images"] = json!([image]);
    (doc, bin, png)
}

/// Finishes a `.gltf` whose buffer is a base64 data URI.
fn gltf_with_data_uri(mut doc: Value, bin: Bin) -> Value {
    doc["buffers"] = json!([{
        "byteLength": bin.data.len(),
        "uri": format!("data:application/octet-stream;base64,{}", base64(&bin.data))
    }]);
    doc["bufferViews"] = json!(bin.views);
    doc["accessors"] = json!(bin.accessors);
    doc
}

/// A `.glb` whose one buffer is the binary chunk.
fn glb(mut doc: Value, mut bin: Bin) -> Vec<u8> {
    while !bin.data.len().is_multiple_of(4) {
        bin.data.push(0);
    }
    doc["buffers"] = json!([{"byteLength": bin.data.len()}]);
    doc["bufferViews"] = json!(bin.views);
    doc["accessors"] = json!(bin.accessors);
    glb_raw(&doc, &bin.data)
}

/// The 12-byte header, the JSON chunk (padded with spaces), the BIN chunk (padded with zeros).
fn glb_raw(doc: &Value, data: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(doc).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut data = data.to_vec();
    while !data.len().is_multiple_of(4) {
        data.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + data.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&data);
    out
}

fn write_json(dir: &Path, name: &str, doc: &Value) -> PathBuf {
    write(dir, name, serde_json::to_vec_pretty(doc).unwrap())
}

/// Sets the value at the JSON pointer `at` (`/a/0/b`) of `doc`, as `doc["a"][0]["b"] = value`
/// would (keys missing on the way are made).
fn set(doc: &mut Value, at: &str, value: Value) {
    let mut v = doc;
    for key in at.split('/').skip(1) {
        v = match key.parse::<usize>() {
            Ok(i) if v.is_array() => &mut v[i],
            _ => &mut v[key],
        };
    }
    *v = value;
}

/// [`mesh_error`] of the `.gltf` document `doc`.
fn gltf_error(dir: &Path, name: &str, doc: &Value) -> String {
    mesh_error(dir, name, serde_json::to_vec_pretty(doc).unwrap())
}

/// The finished [`square_scene`] document (its buffer a data URI) with `images`.
fn square_doc(images: Value) -> Value {
    let mut bin = Bin::default();
    let mut doc = square_scene(&mut bin);
    doc["images"] = images;
    gltf_with_data_uri(doc, bin)
}

/// A finished document of one mesh of one primitive (`attributes`, `indices` and `mode` over
/// the accessors of `bin`), under one node.
fn one_primitive(primitive: Value, bin: Bin) -> Value {
    let doc = json!({
        "asset": {"version": "2.0"},
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [primitive]}],
    });
    gltf_with_data_uri(doc, bin)
}

#[test]
fn gltf_data_uri_buffer_and_node_transforms() {
    let dir = tempfile::tempdir().unwrap();
    let png = png_bytes(4, 2);
    let doc = square_doc(json!([{"uri": format!("data:image/png;base64,{}", base64(&png))}]));
    let path = write_json(dir.path(), "square.gltf", &doc);

    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2);
    assert!(
        close(m.mesh.surface_area(), 12.0),
        "{}",
        m.mesh.surface_area()
    );
    // Translation after the scales; glTF UVs are not flipped.
    assert!(has_corner(&m, [10.0, 0.0, 0.0], [0.0, 0.0]));
    assert!(has_corner(&m, [14.0, 3.0, 0.0], [1.0, 1.0]));
    assert_eq!(
        m.edges,
        Some(Edges {
            u: EdgeMode::Clamp,
            v: EdgeMode::Mirror
        })
    );
    match &m.texture {
        Some(TextureRef::Embedded { name, bytes }) => {
            assert_eq!(bytes, &png);
            assert!(name.starts_with(&format!("{}#", path.display())), "{name}");
        }
        other => panic!("expected an embedded texture, got {other:?}"),
    }
    let tex = load_texture(m.texture.as_ref().unwrap(), None).unwrap();
    assert_eq!((tex.image.width, tex.image.height), (4, 2));
    assert_eq!(tex.format, stored(BitDepth::U8, 3));
}

#[test]
fn gltf_external_image_uri_is_percent_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let doc = square_doc(json!([{"uri": "tex/base%20color.png"}]));
    let path = write_json(dir.path(), "square.gltf", &doc);
    let m = load(&path).unwrap();
    assert_eq!(
        m.texture,
        Some(TextureRef::File(dir.path().join("tex/base color.png")))
    );
}

#[test]
fn glb_with_binary_chunk_and_buffer_view_image() {
    let dir = tempfile::tempdir().unwrap();
    let (doc, bin, png) = square_with_png(json!({"name": "albedo"}));
    let path = write(dir.path(), "square.glb", glb(doc, bin));

    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2);
    assert!(close(m.mesh.surface_area(), 12.0));
    match &m.texture {
        Some(TextureRef::Embedded { name, bytes }) => {
            assert_eq!(bytes, &png);
            assert!(name.contains("albedo"), "{name}");
        }
        other => panic!("expected an embedded texture, got {other:?}"),
    }
    let tex = load_texture(m.texture.as_ref().unwrap(), None).unwrap();
    assert_eq!((tex.image.width, tex.image.height), (3, 5));

    // The same file named .GLB, and a truncated one.
    let upper = write(dir.path(), "copy.GLB", std::fs::read(&path).unwrap());
    assert_eq!(load(&upper).unwrap().mesh.triangles.len(), 2);
    let bytes = std::fs::read(&path).unwrap();
    for cut in [4, 11, 12, 30, bytes.len() - 1] {
        let broken = write(dir.path(), "broken.glb", &bytes[..cut]);
        input_error(load(&broken), &broken);
    }
    let mut bad_len = bytes.clone();
    bad_len[8..12].copy_from_slice(&3u32.to_le_bytes());
    let broken = write(dir.path(), "badlen.glb", &bad_len);
    input_error(load(&broken), &broken);
}

#[test]
fn gltf_material_tex_coord_selects_the_uv_set() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Bin::default();
    let pos = bin.vec3(&SQUARE);
    let uv0 = bin.vec2(&SQUARE_UV);
    // TEXCOORD_1: normalised u16, the square's UVs halved and shifted.
    let uv1 = bin.vec2_u16(&[[0, 0], [32768, 0], [32768, 65535], [0, 65535]]);
    let idx = bin.indices(&SQUARE_IDX);
    // A second primitive, far away, whose material uses another texture: left out.
    let far: Vec<[f32; 3]> = SQUARE.iter().map(|p| [p[0] + 100.0, p[1], p[2]]).collect();
    let pos_far = bin.vec3(&far);
    let uv_far = bin.vec2(&SQUARE_UV);
    // A strip over a unit square at z = 5, whose material uses texture 0 in its occlusion
    // slot (TEXCOORD_0 by default).
    let strip_pos = bin.vec3(&[
        [0.0, 0.0, 5.0],
        [1.0, 0.0, 5.0],
        [0.0, 1.0, 5.0],
        [1.0, 1.0, 5.0],
    ]);
    let strip_uv = bin.vec2(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
    let doc = json!({
        "asset": {"version": "2.0"},
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": pos, "TEXCOORD_0": uv0, "TEXCOORD_1": uv1},
             "indices": idx, "material": 0},
            {"attributes": {"POSITION": pos_far, "TEXCOORD_0": uv_far}, "indices": idx,
             "material": 1},
            {"attributes": {"POSITION": strip_pos, "TEXCOORD_0": strip_uv}, "mode": 5,
             "material": 2},
            {"attributes": {"POSITION": pos_far}, "mode": 0, "material": 0}
        ]}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}},
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}},
            {"occlusionTexture": {"index": 0}}
        ],
        "textures": [{"source": 0}, {"source": 0}],
        "images": [{"uri": "color.png"}],
    });
    let path = write_json(dir.path(), "two_sets.gltf", &gltf_with_data_uri(doc, bin));

    let m = load(&path).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2 + 2);
    assert!(close(m.mesh.surface_area(), 2.0));
    let u_half = 32768.0 / 65535.0;
    assert!(has_corner(&m, [1.0, 1.0, 0.0], [u_half, 1.0]));
    assert!(has_corner(&m, [1.0, 1.0, 5.0], [1.0, 1.0]));
    assert!(m
        .mesh
        .triangles
        .iter()
        .all(|t| t.pos.iter().all(|p| p.x < 50.0)));
    // No sampler: no edge modes from the file.
    assert_eq!(m.edges, None);
    assert_eq!(
        m.texture,
        Some(TextureRef::File(dir.path().join("color.png")))
    );

    // Texture 1 selects the far primitive only.
    let opts = LoadOptions {
        texture_index: Some(1),
    };
    let m = mesh::load(&path, &opts).unwrap();
    assert_eq!(m.mesh.triangles.len(), 2);
    assert!(m
        .mesh
        .triangles
        .iter()
        .all(|t| t.pos.iter().all(|p| p.x >= 100.0)));
}

#[test]
fn gltf_sampler_wrap_modes_are_mapped() {
    let dir = tempfile::tempdir().unwrap();
    for (s, t, u, v) in [
        (10497, 33071, EdgeMode::Repeat, EdgeMode::Clamp),
        (33648, 10497, EdgeMode::Mirror, EdgeMode::Repeat),
        (33071, 33071, EdgeMode::Clamp, EdgeMode::Clamp),
    ] {
        let mut doc = square_doc(json!([{"uri": "a.png"}]));
        doc["samplers"] = json!([{"wrapS": s, "wrapT": t}]);
        let path = write_json(dir.path(), "s.gltf", &doc);
        assert_eq!(load(&path).unwrap().edges, Some(Edges { u, v }));
    }
    // A sampler without wrap modes: the glTF default, repeat.
    let mut doc = square_doc(json!([{"uri": "a.png"}]));
    doc["samplers"] = json!([{}]);
    let path = write_json(dir.path(), "s.gltf", &doc);
    assert_eq!(
        load(&path).unwrap().edges,
        Some(Edges::both(EdgeMode::Repeat))
    );
}

#[test]
fn gltf_texture_index_out_of_range_errors() {
    let dir = tempfile::tempdir().unwrap();
    let doc = square_doc(json!([{"uri": "a.png"}]));
    let path = write_json(dir.path(), "s.gltf", &doc);
    let opts = LoadOptions {
        texture_index: Some(3),
    };
    let msg = input_error(mesh::load(&path, &opts), &path);
    assert_eq!(
        msg,
        "texture index 3 out of range (the file has 1 textures)"
    );
}

#[test]
fn gltf_broken_buffers_error() {
    let dir = tempfile::tempdir().unwrap();
    let good = square_doc(json!([{"uri": "a.png"}]));
    let n = good["buffers"][0]["byteLength"].as_u64().unwrap();
    // Each edit of the good document (a JSON pointer and its new value) with what its error
    // must say (nothing: only that it is one).
    let edits: [(&str, Value, &[&str]); 9] = [
        (
            "/buffers/0/uri",
            json!("data:application/octet-stream;base64,@@@@not base64"),
            &["buffer 0"],
        ),
        ("/buffers/0/byteLength", json!(n + 100), &["byteLength"]),
        // An external buffer that is missing.
        (
            "/buffers/0/uri",
            json!("missing.bin"),
            &["missing.bin", "cannot read"],
        ),
        // A URI that does not percent-decode to UTF-8 (the gltf crate would panic on it).
        ("/buffers/0/uri", json!("%FF%FE.bin"), &[]),
        // An accessor reaching past its view, and a view past its buffer.
        ("/accessors/0/count", json!(1000), &["past the end"]),
        (
            "/bufferViews/0/byteLength",
            json!(100000),
            &["past the end"],
        ),
        // Wrong accessor types and a zero count.
        ("/accessors/0/type", json!("VEC2"), &[]),
        ("/accessors/2/componentType", json!(5126), &[]),
        ("/accessors/1/count", json!(0), &[]),
    ];
    for (i, (at, value, says)) in edits.into_iter().enumerate() {
        let mut bad = good.clone();
        set(&mut bad, at, value);
        let msg = gltf_error(dir.path(), &format!("{i}.gltf"), &bad);
        assert!(says.iter().all(|s| msg.contains(s)), "{at}: {msg}");
    }

    // Not JSON at all.
    let msg = mesh_error(dir.path(), "j.gltf", "{ this is not json");
    assert!(msg.contains("not a valid glTF"), "{msg}");
}

/// Primitives of one mesh that pamip cannot use, and what their error says: an index past the
/// vertices, no TEXCOORD_0, lines only, a NaN position.
#[test]
fn gltf_primitives_without_triangles_uvs_or_finite_positions_error() {
    let dir = tempfile::tempdir().unwrap();
    type Primitive = fn(&mut Bin) -> Value;
    let cases: [(Primitive, &str); 4] = [
        (
            |bin| {
                let (pos, uv) = (bin.vec3(&SQUARE), bin.vec2(&SQUARE_UV));
                let idx = bin.indices(&[0, 1, 7]);
                json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx})
            },
            "index 7 out of range",
        ),
        (
            |bin| json!({"attributes": {"POSITION": bin.vec3(&SQUARE)}}),
            "no primitive has TEXCOORD_0",
        ),
        (
            |bin| {
                let (pos, uv) = (bin.vec3(&SQUARE), bin.vec2(&SQUARE_UV));
                json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "mode": 1})
            },
            "no triangles",
        ),
        (
            |bin| {
                let pos = bin.vec3(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
                let uv = bin.vec2(&SQUARE_UV[..3]);
                json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}})
            },
            "non-finite coordinate at vertex 1",
        ),
    ];
    for (i, (primitive, says)) in cases.into_iter().enumerate() {
        let mut bin = Bin::default();
        let doc = one_primitive(primitive(&mut bin), bin);
        let msg = gltf_error(dir.path(), &format!("{i}.gltf"), &doc);
        assert!(msg.contains(says), "{says}: {msg}");
    }
}

/// The square scene with one edit, and what its error says: the material reads TEXCOORD_2,
/// which the primitive lacks; finite data placed at infinity by a node transform; cyclic node
/// hierarchies.
#[test]
fn gltf_scene_edits_error() {
    let dir = tempfile::tempdir().unwrap();
    let two = json!([{"children": [1], "mesh": 0}, {"children": [0]}]);
    let deep = json!([{"children": [1]}, {"children": [2]}, {"children": [1], "mesh": 0}]);
    for (at, value, says) in [
        (
            "/materials/0/pbrMetallicRoughness/baseColorTexture/texCoord",
            json!(2),
            "TEXCOORD_2",
        ),
        (
            "/nodes/0/translation",
            json!([1e300, 0.0, 0.0]),
            "non-finite coordinate",
        ),
        ("/nodes", two, "node hierarchy is cyclic"),
        (
            "/nodes",
            json!([{"children": [0], "mesh": 0}]),
            "node hierarchy is cyclic",
        ),
        ("/nodes", deep, "node hierarchy is cyclic"),
    ] {
        let mut doc = square_doc(json!([{"uri": "a.png"}]));
        set(&mut doc, at, value);
        let msg = gltf_error(dir.path(), "edited.gltf", &doc);
        assert!(msg.contains(says), "{at}: {msg}");
    }
}

#[test]
fn gltf_position_bounds_may_be_missing() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = square_doc(json!([{"uri": "a.png"}]));
    for a in doc["accessors"].as_array_mut().unwrap() {
        a.as_object_mut().unwrap().remove("min");
        a.as_object_mut().unwrap().remove("max");
    }
    let path = write_json(dir.path(), "a.gltf", &doc);
    assert!(close(load(&path).unwrap().mesh.surface_area(), 12.0));
    // Other validation errors still count.
    doc["meshes"][0]["primitives"][0]["material"] = json!(9);
    let msg = gltf_error(dir.path(), "b.gltf", &doc);
    assert!(msg.contains("material"), "{msg}");
}

#[test]
fn gltf_without_scenes_uses_root_nodes() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = square_doc(json!([{"uri": "a.png"}]));
    doc.as_object_mut().unwrap().remove("scene");
    doc.as_object_mut().unwrap().remove("scenes");
    let path = write_json(dir.path(), "a.gltf", &doc);
    let m = load(&path).unwrap();
    assert!(close(m.mesh.surface_area(), 12.0));
}

// ---------------------------------------------------------------------------------------------
// Textures

/// Saves `img` as `dir/name` in `format`.
fn save_as(
    dir: &Path,
    name: &str,
    img: image::DynamicImage,
    format: image::ImageFormat,
) -> PathBuf {
    let path = dir.join(name);
    img.save_with_format(&path, format).unwrap();
    path
}

/// Saves `img` as `dir/name` in the format its extension names.
fn save(dir: &Path, name: &str, img: impl Into<image::DynamicImage>) -> PathBuf {
    let format = image::ImageFormat::from_path(name).unwrap();
    save_as(dir, name, img.into(), format)
}

#[test]
fn png_8bit_rgb_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::RgbImage::from_fn(5, 3, |x, y| image::Rgb([x as u8 * 50, y as u8 * 100, 200]));
    let path = save(dir.path(), "rgb.png", img.clone());

    let t = load_texture_file(&path, Some(ColorSpace::Linear)).unwrap();
    assert_eq!(t.format, stored(BitDepth::U8, 3));
    assert_eq!(t.color, ColorSpace::Linear);
    assert_eq!((t.image.width, t.image.height, t.image.channels), (5, 3, 3));
    for (x, y, p) in img.enumerate_pixels() {
        let expect: Vec<f32> = p.0.iter().map(|&c| c as f32 / 255.0).collect();
        assert_eq!(t.image.texel(x as usize, y as usize), &expect[..]);
    }

    // The default colour space of 8-bit data is sRGB: working values are linear light.
    let t = load_texture(&TextureRef::File(path), None).unwrap();
    assert_eq!(t.color, ColorSpace::Srgb);
    let v = t.image.texel(2, 1)[0];
    assert!((v - srgb_to_linear(100.0 / 255.0)).abs() < 1e-6);
}

#[test]
fn png_16bit_grey_alpha_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::ImageBuffer::<image::LumaA<u16>, Vec<u16>>::from_fn(4, 4, |x, y| {
        image::LumaA([(x * 16000 + y) as u16, 65535 - (y * 1000) as u16])
    });
    let path = save(dir.path(), "la16.png", img.clone());
    let t = load_texture_file(&path, None).unwrap();
    assert_eq!(t.format, stored(BitDepth::U16, 2));
    assert_eq!(t.color, ColorSpace::Linear);
    for (x, y, p) in img.enumerate_pixels() {
        let expect: Vec<f32> = p.0.iter().map(|&c| c as f32 / 65535.0).collect();
        assert_eq!(t.image.texel(x as usize, y as usize), &expect[..]);
    }
}

#[test]
fn png_8bit_grey_and_rgba() {
    let dir = tempfile::tempdir().unwrap();
    let grey = image::GrayImage::from_fn(2, 2, |x, y| image::Luma([(x + 2 * y) as u8 * 60]));
    let path = save(dir.path(), "g.png", grey);
    let t = load_texture_file(&path, Some(ColorSpace::Linear)).unwrap();
    assert_eq!(t.format, stored(BitDepth::U8, 1));
    assert_eq!(t.image.texel(1, 1), &[180.0 / 255.0]);

    let rgba = image::RgbaImage::from_fn(2, 2, |_, _| image::Rgba([10, 20, 30, 40]));
    let path = save(dir.path(), "a.png", rgba);
    let t = load_texture_file(&path, None).unwrap();
    assert_eq!(t.format, stored(BitDepth::U8, 4));
    // Alpha is not sRGB-decoded.
    assert_eq!(t.image.texel(0, 0)[3], 40.0 / 255.0);
}

#[test]
fn jpeg_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::RgbImage::from_fn(16, 16, |_, _| image::Rgb([200, 100, 50]));
    // Saved under a misleading name: the content decides.
    let path = save_as(
        dir.path(),
        "photo.png",
        img.into(),
        image::ImageFormat::Jpeg,
    );
    let t = load_texture_file(&path, Some(ColorSpace::Linear)).unwrap();
    assert_eq!(t.format, stored(BitDepth::U8, 3));
    let p = t.image.texel(7, 9);
    for (got, want) in p.iter().zip([200.0, 100.0, 50.0]) {
        assert!((got * 255.0 - want).abs() <= 3.0, "{p:?}");
    }
}

#[test]
fn exr_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = image::Rgb32FImage::from_fn(3, 2, |x, y| {
        image::Rgb([x as f32 * 2.5, -1.0, y as f32 + 0.125])
    });
    let path = save(dir.path(), "hdr.exr", rgb.clone());
    let t = load_texture_file(&path, None).unwrap();
    assert_eq!(t.format, stored(BitDepth::F32, 3));
    assert_eq!(t.color, ColorSpace::Linear);
    for (x, y, p) in rgb.enumerate_pixels() {
        assert_eq!(t.image.texel(x as usize, y as usize), &p.0[..]);
    }

    let rgba =
        image::Rgba32FImage::from_fn(2, 2, |x, y| image::Rgba([x as f32, y as f32, 7.5, 0.25]));
    let path = save(dir.path(), "hdra.exr", rgba.clone());
    let t = load_texture_file(&path, None).unwrap();
    assert_eq!(t.format, stored(BitDepth::F32, 4));
    for (x, y, p) in rgba.enumerate_pixels() {
        assert_eq!(t.image.texel(x as usize, y as usize), &p.0[..]);
    }
}

#[test]
fn text_file_named_png_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "notes.png", "this is not an image\n");
    let msg = input_error(load_texture_file(&path, None), &path);
    assert!(
        msg.starts_with("not a supported image (PNG, JPEG or OpenEXR)"),
        "{msg}"
    );
    let shown = Error::input(&path, msg).to_string();
    assert!(shown.contains("notes.png"), "{shown}");

    // A truncated PNG.
    let png = png_bytes(8, 8);
    let path = write(dir.path(), "cut.png", &png[..png.len() / 2]);
    let msg = input_error(load_texture_file(&path, None), &path);
    assert!(msg.starts_with("not a supported image"), "{msg}");
}

#[test]
fn missing_texture_file_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.png");
    let msg = input_error(load_texture(&TextureRef::File(path.clone()), None), &path);
    assert!(
        msg.starts_with("cannot read: No such file or directory"),
        "{msg}"
    );
}

#[test]
fn embedded_texture_errors_name_the_mesh_file() {
    let name = "/models/scene.glb#images[0]".to_string();
    let r = load_texture(
        &TextureRef::Embedded {
            name: name.clone(),
            bytes: b"garbage".to_vec(),
        },
        None,
    );
    let msg = input_error(r, Path::new(&name));
    assert!(msg.starts_with("not a supported image"), "{msg}");
}

#[test]
fn oversized_texture_errors() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::GrayImage::new(16385, 1);
    let path = save(dir.path(), "wide.png", img);
    let msg = input_error(load_texture_file(&path, None), &path);
    assert_eq!(
        msg,
        "texture is 16385x1; the largest supported is 16384 x 16384"
    );
}

// ---------------------------------------------------------------------------------------------
// Robustness: malformed files give errors, never panics.

/// Every leaf of a JSON document, as a path of keys and indices.
fn json_leaves(v: &Value, prefix: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                prefix.push(json!(k));
                json_leaves(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(json!(i));
                json_leaves(x, prefix, out);
                prefix.pop();
            }
        }
        _ => out.push(prefix.clone()),
    }
}

fn json_at<'a>(mut v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    for k in path {
        v = match k {
            Value::String(s) => &mut v[s.as_str()],
            Value::Number(n) => &mut v[n.as_u64().unwrap() as usize],
            _ => unreachable!(),
        };
    }
    v
}

#[test]
fn malformed_gltf_fields_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let (doc, mut bin, _) = square_with_png(json!({}));
    // A sparse part on the UVs: vertex 2 gets (0, 0).
    let sparse_idx = bin.view(&2u16.to_le_bytes());
    let sparse_val = bin.view(&[0u8; 8]);
    bin.accessors[1]["sparse"] = json!({
        "count": 1,
        "indices": {"bufferView": sparse_idx, "componentType": 5123},
        "values": {"bufferView": sparse_val}
    });
    let data = bin.data.clone();
    let mut doc = gltf_with_data_uri(doc, bin);
    doc["buffers"] = json!([{"byteLength": data.len()}]);
    let to_glb = |doc: &Value| glb_raw(doc, &data);

    let ok = write(dir.path(), "ok.glb", to_glb(&doc));
    let m = load(&ok).unwrap();
    assert!(has_corner(&m, [14.0, 3.0, 0.0], [0.0, 0.0]), "sparse UVs");

    let mut leaves = Vec::new();
    json_leaves(&doc, &mut Vec::new(), &mut leaves);
    let values = [
        json!(0),
        json!(1),
        json!(3),
        json!(-1),
        json!(6),
        json!(255),
        json!(4294967295u64),
        json!(18446744073709551615u64),
        json!(1e300),
        json!(null),
        json!("x"),
        json!(5121),
        json!(5126),
        json!("VEC2"),
        json!("SCALAR"),
    ];
    for leaf in &leaves {
        for v in &values {
            let mut d = doc.clone();
            *json_at(&mut d, leaf) = v.clone();
            let path = write(dir.path(), "m.glb", to_glb(&d));
            match load(&path) {
                Err(e) => {
                    let s = e.to_string();
                    assert!(!s.contains('\n'), "{s}");
                    assert!(!s.contains("reader failed"), "{leaf:?} = {v}: {s}");
                }
                Ok(m) => {
                    if let Some(t) = &m.texture {
                        let _ = load_texture(t, None);
                    }
                }
            }
        }
    }
}

#[test]
fn malformed_obj_and_mtl_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "mtllib m.mtl\no a\nv 0 0 0\nv 1 0 0 1\nv 1 1 0 0.5 0.5 0.5\nv 0 1 0\nvt 0 0\n\
               vt 1 0\nvt 1 1 0\nvt 0 1\nvn 0 0 1\ng b\nusemtl x\nf 1/1/1 2/2/1 3/3/1 4/4/1\n\
               f -1/-1 -2/-2 -3/-3\ns 1\nl 1 2\n";
    let mtl = "newmtl x\nKd 1 1 1\nmap_Kd -o 1 t.png\nnewmtl y\nmap_Kd u.png\n";
    let values = [
        "",
        "0",
        "-1",
        "-99",
        "99",
        "nan",
        "inf",
        "1e400",
        "x",
        "f",
        "v",
        "vt",
        "/",
        "//",
        "\\",
        "o",
        "usemtl",
        "mtllib",
        "\n",
        "-9223372036854775808",
        "18446744073709551616",
    ];
    // Every token of `text`, replaced by every value.
    fn variants<'a>(text: &'a str, values: &'a [&str]) -> impl Iterator<Item = String> + 'a {
        let mut spans = Vec::new();
        let mut start = None;
        for (i, c) in text.char_indices().chain([(text.len(), ' ')]) {
            let sep = c == ' ' || c == '\n' || c == '/';
            match (start, sep) {
                (None, false) => start = Some(i),
                (Some(s), true) => {
                    spans.push((s, i));
                    start = None;
                }
                _ => {}
            }
        }
        spans.into_iter().flat_map(move |(s, e)| {
            values
                .iter()
                .map(move |v| format!("{}{v}{}", &text[..s], &text[e..]))
        })
    }
    write(dir.path(), "m.mtl", mtl);
    for text in variants(obj, &values) {
        let path = write(dir.path(), "f.obj", &text);
        match load(&path) {
            Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
            Ok(m) => assert!(m
                .mesh
                .triangles
                .iter()
                .all(|t| t.pos.iter().all(|p| p.is_finite()))),
        }
    }
    let path = write(dir.path(), "f.obj", obj);
    for text in variants(mtl, &values) {
        write(dir.path(), "m.mtl", &text);
        // A malformed MTL never stops the mesh from loading.
        assert_eq!(load(&path).unwrap().mesh.triangles.len(), 3);
    }
}
