//! glTF 2.0 meshes (`.gltf` with external or data-URI buffers, `.glb` with its binary chunk),
//! parsed with the `gltf` crate.
//!
//! One texture is processed (see [`load_gltf`] for which); the triangles are those of the
//! primitives whose material uses that texture, with the UV set the material names, placed by
//! the node transforms of the scene. glTF UVs already have `v = 0` at the first image row
//! (docs/design.md section 2): no flip.
//!
//! Everything read from the file is checked before the `gltf` crate's readers see it (accessor
//! types and byte ranges, index ranges, node cycles), because those readers assume valid data.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use ::gltf as gl;
use gl::accessor::{DataType, Dimensions};
use gl::mesh::{Mode, Semantic};
use gl::texture::WrappingMode;
use glam::{DMat4, DVec2, DVec3};

use super::load::{check_mesh, one_line, LoadOptions};
use super::{LoadedMesh, Mesh, TextureRef, Triangle};
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};

/// The most node instances a scene may expand to (a node graph that shares children can
/// otherwise grow exponentially).
const MAX_NODE_INSTANCES: usize = 1 << 20;
/// The most triangles a file may produce.
const MAX_TRIANGLES: usize = crate::limits::MAX_TRIANGLES;
/// The most elements of an accessor that has no buffer view (its data is zeros plus a sparse
/// part, so its size is not bounded by the file's).
const MAX_VIEWLESS_COUNT: usize = 1 << 26;

/// Loads a glTF 2.0 file.
///
/// The texture processed is `opts.texture_index` when given, else the base colour texture of
/// the first material that has one, else texture 0 if there is any. Every triangle primitive
/// (triangles, strips, fans) placed in the scene whose material uses that texture in any slot
/// contributes, with UVs from the `TEXCOORD_n` set that slot names; if none uses it (or there
/// is no texture), every triangle primitive with `TEXCOORD_0` does.
pub fn load_gltf(path: &Path, opts: &LoadOptions) -> Result<LoadedMesh> {
    let bytes = crate::input::read_input(path)?;
    load_gltf_slice(path, &bytes, opts)
}

/// [`load_gltf`] on the file's bytes; `path` names the file in errors and is the base for
/// relative URIs.
pub fn load_gltf_slice(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedMesh> {
    guarded(path, || load_inner(path, bytes, opts))
}

/// `f`, a panic of the `gltf` crate becoming an input error about `path`. The checks are meant
/// to keep the crate away from every input it would panic on; this is the safety net for any
/// case they miss.
fn guarded<T>(path: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|_| {
        Err(Error::input(
            path,
            "malformed glTF (the reader failed on it); check the file with the Khronos glTF \
                 validator",
        ))
    })
}

/// Checks a whole glTF document as [`load_gltf`] does before it reads any mesh: the GLB
/// header, the JSON, and the glTF validation (indices in range, required fields, supported
/// extensions). `path` names the file in errors. Reads no other file.
pub fn check_document(path: &Path, bytes: &[u8]) -> Result<()> {
    guarded(path, || parse_checked(path, bytes).map(|_| ()))
}

/// The document and its GLB binary chunk, once [`check_document`]'s checks have passed.
fn parse_checked(path: &Path, bytes: &[u8]) -> Result<gl::Gltf> {
    check_glb_header(path, bytes)?;
    let gltf = gl::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| Error::input(path, format!("not a valid glTF 2.0 file: {}", one_line(e))))?;
    validate(path, &gltf.document)?;
    Ok(gltf)
}

fn load_inner(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedMesh> {
    let gl::Gltf { document, blob } = parse_checked(path, bytes)?;
    let doc = &document;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let (buffers, files) = load_buffers(path, doc, &base, blob)?;

    let selected = select_texture(path, doc, opts)?;
    let placed = placements(path, doc)?;

    // The primitives to read, each with its UV set.
    let triangle_prims = || {
        placed.iter().flat_map(|(mesh, world)| {
            doc.meshes()
                .nth(*mesh)
                .into_iter()
                .flat_map(|m| m.primitives().map(move |p| (m.clone(), p)))
                .filter(|(_, p)| is_triangles(p.mode()))
                .map(move |(m, p)| (m, p, *world))
        })
    };
    let uses = |p: &gl::Primitive| selected.and_then(|t| slot_tex_coord(&p.material(), t));
    let any_uses = triangle_prims().any(|(_, p, _)| uses(&p).is_some());

    let mut triangles = Vec::new();
    let mut with_uv = 0usize;
    let mut prim_count = 0usize;
    for (mesh, prim, world) in triangle_prims() {
        prim_count += 1;
        let set = if any_uses {
            match uses(&prim) {
                Some(set) => set,
                None => continue,
            }
        } else {
            0
        };
        let label = prim_label(&mesh, &prim);
        if prim.get(&Semantic::TexCoords(set)).is_none() {
            if any_uses {
                return Err(Error::input(
                    path,
                    format!(
                        "{label}: its material reads the texture through TEXCOORD_{set}, which the \
                         primitive does not have"
                    ),
                ));
            }
            continue;
        }
        with_uv += 1;
        read_primitive(path, &buffers, &label, &prim, set, &world, &mut triangles)?;
    }

    if with_uv == 0 {
        let message = if prim_count == 0 {
            "no triangles (the scene places no triangle primitives)".to_string()
        } else {
            "no primitive has TEXCOORD_0 (the mesh has no texture coordinates)".to_string()
        };
        return Err(Error::input(path, message));
    }

    let (texture, edges) = match selected.and_then(|t| doc.textures().nth(t)) {
        Some(tex) => {
            let source = texture_source(path, doc, &buffers, &base, &tex)?;
            let edges = tex.sampler().index().map(|_| Edges {
                u: edge_mode(tex.sampler().wrap_s()),
                v: edge_mode(tex.sampler().wrap_t()),
            });
            (Some(source), edges)
        }
        None => (None, None),
    };

    let mesh = Mesh { triangles };
    check_mesh(path, &mesh)?;
    Ok(LoadedMesh {
        mesh,
        texture,
        edges,
        files,
    })
}

fn edge_mode(w: WrappingMode) -> EdgeMode {
    match w {
        WrappingMode::Repeat => EdgeMode::Repeat,
        WrappingMode::ClampToEdge => EdgeMode::Clamp,
        WrappingMode::MirroredRepeat => EdgeMode::Mirror,
    }
}

fn is_triangles(mode: Mode) -> bool {
    matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    )
}

fn prim_label(mesh: &gl::Mesh, prim: &gl::Primitive) -> String {
    match mesh.name() {
        Some(name) => format!(
            "mesh {} ('{name}') primitive {}",
            mesh.index(),
            prim.index()
        ),
        None => format!("mesh {} primitive {}", mesh.index(), prim.index()),
    }
}

/// The `gltf` crate's validation (indices in range, required fields, supported extensions),
/// except that the `min` and `max` glTF requires on `POSITION` accessors may be missing or
/// malformed: they are not used here, and some exporters leave them out.
fn validate(path: &Path, doc: &gl::Document) -> Result<()> {
    use gl::json::validation::{Checked, Validate};
    let root = doc.as_json();
    // The crate's validation indexes the POSITION accessor without checking it.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let pos = prim
                .attributes
                .get(&Checked::Valid(gl::json::mesh::Semantic::Positions));
            if let Some(a) = pos.filter(|a| a.value() >= root.accessors.len()) {
                return Err(Error::input(
                    path,
                    format!(
                        "mesh {m} primitive {p}: POSITION names accessor {}, but the file has {}",
                        a.value(),
                        root.accessors.len()
                    ),
                ));
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, gl::json::Path::new, &mut |p, e| {
        let p = p().to_string();
        if !(p.ends_with("[\"POSITION\"].min") || p.ends_with("[\"POSITION\"].max")) {
            errors.push(format!("{p}: {e}"));
        }
    });
    if errors.is_empty() {
        return Ok(());
    }
    let more = errors.len().saturating_sub(5);
    errors.truncate(5);
    let mut message = format!("not a valid glTF 2.0 file: {}", errors.join("; "));
    if more > 0 {
        message.push_str(&format!(" (and {more} more problems)"));
    }
    Err(Error::input(path, one_line(message)))
}

/// A GLB header the `gltf` crate can read without overflowing.
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<()> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let Some(len) = bytes.get(8..12) else {
        return Err(Error::input(
            path,
            "truncated GLB header (less than 12 bytes)",
        ));
    };
    let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]);
    if len < 12 {
        return Err(Error::input(
            path,
            format!("malformed GLB header: total length {len} is less than the 12-byte header"),
        ));
    }
    Ok(())
}

/// The data of every buffer (the GLB binary chunk, a data URI or an external file), and the
/// external files read.
fn load_buffers(
    path: &Path,
    doc: &gl::Document,
    base: &Path,
    mut blob: Option<Vec<u8>>,
) -> Result<(Vec<gl::buffer::Data>, Vec<PathBuf>)> {
    let mut out = Vec::new();
    let mut files = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let what = match buffer.source() {
            gl::buffer::Source::Bin => format!("buffer {i} (the GLB binary chunk)"),
            gl::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                format!("buffer {i} (data URI)")
            }
            gl::buffer::Source::Uri(uri) => {
                // The gltf crate unwraps the percent-decoding of relative URIs.
                let decoded = crate::uri::percent_decode(uri);
                if String::from_utf8(decoded.clone()).is_err() {
                    return Err(Error::input(
                        path,
                        format!("buffer {i}: URI '{uri}' is not valid UTF-8 once percent-decoded"),
                    ));
                }
                let file = base.join(String::from_utf8_lossy(&decoded).as_ref());
                format!("buffer {i} ({})", file.display())
            }
        };
        // External files are read here, not by the gltf crate: only regular files, bounded in
        // size (a URI such as /dev/zero or a FIFO would never end).
        let external = match buffer.source() {
            gl::buffer::Source::Uri(uri) if !uri.starts_with("data:") => external_file(base, uri)
                .map(Some)
                .map_err(|m| Error::input(path, format!("buffer {i} (URI '{uri}'): {m}")))?,
            _ => None,
        };
        let data = match external {
            Some(file) => {
                let mut bytes = crate::input::read_bounded(&file)
                    .map_err(|m| Error::input(path, format!("{what}: {m}")))?;
                files.push(file);
                bytes.resize(bytes.len().next_multiple_of(4), 0);
                Ok(gl::buffer::Data(bytes))
            }
            None => gl::buffer::Data::from_source_and_blob(buffer.source(), Some(base), &mut blob),
        }
        .map_err(|e| {
            let e = match e {
                gl::Error::Io(e) => format!("cannot read: {e}"),
                gl::Error::Base64(e) => format!("the data URI does not decode as base64: {e}"),
                gl::Error::MissingBlob => "the GLB file has no binary chunk".to_string(),
                e => one_line(e),
            };
            Error::input(path, format!("{what}: {e}"))
        })?;
        if data.len() < buffer.length() {
            return Err(Error::input(
                path,
                format!(
                    "{what}: byteLength is {} but the data has only {} bytes",
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        out.push(data);
    }
    Ok((out, files))
}

/// The file an external (not `data:`) URI names, as the gltf crate resolves it: `file:` and
/// `file://` URIs as they are, other URIs with a scheme refused, relative ones percent-decoded
/// below `base`.
fn external_file(base: &Path, uri: &str) -> std::result::Result<PathBuf, String> {
    if uri.contains(':') {
        if let Some(rest) = uri
            .strip_prefix("file://")
            .or_else(|| uri.strip_prefix("file:"))
        {
            return Ok(PathBuf::from(rest));
        }
        return Err("unsupported URI scheme (expected a file or data URI)".to_string());
    }
    Ok(base.join(String::from_utf8_lossy(&crate::uri::percent_decode(uri)).as_ref()))
}

/// Which texture to process (an index into `textures`), or none if the file has none.
fn select_texture(path: &Path, doc: &gl::Document, opts: &LoadOptions) -> Result<Option<usize>> {
    let count = doc.textures().len();
    if let Some(i) = opts.texture_index {
        if i >= count {
            return Err(Error::input(
                path,
                format!("texture index {i} out of range (the file has {count} textures)"),
            ));
        }
        return Ok(Some(i));
    }
    let base_color = doc.materials().find_map(|m| {
        m.pbr_metallic_roughness()
            .base_color_texture()
            .map(|info| info.texture().index())
    });
    Ok(base_color.or((count > 0).then_some(0)))
}

/// The UV set through which `material` reads texture `tex`, in any slot.
fn slot_tex_coord(material: &gl::Material, tex: usize) -> Option<u32> {
    let pbr = material.pbr_metallic_roughness();
    let infos = [
        pbr.base_color_texture(),
        pbr.metallic_roughness_texture(),
        material.emissive_texture(),
    ];
    if let Some(info) = infos.iter().flatten().find(|i| i.texture().index() == tex) {
        return Some(info.tex_coord());
    }
    if let Some(n) = material.normal_texture() {
        if n.texture().index() == tex {
            return Some(n.tex_coord());
        }
    }
    if let Some(o) = material.occlusion_texture() {
        if o.texture().index() == tex {
            return Some(o.tex_coord());
        }
    }
    None
}

fn node_matrix(node: &gl::Node) -> DMat4 {
    let m = node.transform().matrix();
    DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from)))
}

/// Every mesh instance of the scene with its world transform: the default scene, else scene
/// 0, else (no scenes) every root node; a file without nodes places each mesh once.
fn placements(path: &Path, doc: &gl::Document) -> Result<Vec<(usize, DMat4)>> {
    if doc.nodes().len() == 0 {
        return Ok(doc.meshes().map(|m| (m.index(), DMat4::IDENTITY)).collect());
    }
    check_acyclic(path, doc)?;
    let roots: Vec<gl::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let children: HashSet<usize> = doc
                .nodes()
                .flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>())
                .collect();
            doc.nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    let mut out = Vec::new();
    let mut stack: Vec<(gl::Node, DMat4)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, DMat4::IDENTITY))
        .collect();
    let mut visits = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visits += 1;
        if visits > MAX_NODE_INSTANCES {
            return Err(Error::input(
                path,
                format!(
                    "the node hierarchy expands to more than {MAX_NODE_INSTANCES} node instances"
                ),
            ));
        }
        let world = parent * node_matrix(&node);
        if let Some(mesh) = node.mesh() {
            out.push((mesh.index(), world));
        }
        let children: Vec<gl::Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(out)
}

/// Errors if some node is its own ancestor (the `gltf` crate does not check this).
fn check_acyclic(path: &Path, doc: &gl::Document) -> Result<()> {
    let children: Vec<Vec<usize>> = doc
        .nodes()
        .map(|n| n.children().map(|c| c.index()).collect())
        .collect();
    // 0: not seen, 1: on the current path, 2: done.
    let mut state = vec![0u8; children.len()];
    for start in 0..children.len() {
        if state[start] != 0 {
            continue;
        }
        let mut stack = vec![(start, 0usize)];
        state[start] = 1;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            match children[node].get(*next) {
                Some(&child) => {
                    *next += 1;
                    match state.get(child) {
                        Some(0) => {
                            state[child] = 1;
                            stack.push((child, 0));
                        }
                        Some(1) => {
                            return Err(Error::input(
                                path,
                                format!(
                                    "node hierarchy is cyclic (node {child} is its own ancestor)"
                                ),
                            ))
                        }
                        _ => {}
                    }
                }
                None => {
                    state[node] = 2;
                    stack.pop();
                }
            }
        }
    }
    Ok(())
}

/// Checks that an accessor has the expected type and that every byte it reads exists.
fn check_accessor(
    path: &Path,
    what: &str,
    acc: &gl::Accessor,
    dims: Dimensions,
    types: &[DataType],
    buffers: &[gl::buffer::Data],
) -> Result<()> {
    let label = format!("{what} (accessor {})", acc.index());
    let fail = |m: String| Error::input(path, format!("{label}: {m}"));
    if acc.dimensions() != dims || !types.contains(&acc.data_type()) {
        return Err(fail(format!(
            "has type {:?} of {:?}, expected {dims:?} of {}",
            acc.dimensions(),
            acc.data_type(),
            types
                .iter()
                .map(|t| format!("{t:?}"))
                .collect::<Vec<_>>()
                .join(" or ")
        )));
    }
    let count = acc.count();
    if count == 0 {
        return Err(fail("has no elements (count 0)".to_string()));
    }
    let elem = acc.size();
    match acc.view() {
        Some(view) => check_range(&view, acc.offset(), count, elem, buffers).map_err(fail)?,
        None if count > MAX_VIEWLESS_COUNT => {
            return Err(fail(format!(
                "has {count} elements without a buffer view (at most {MAX_VIEWLESS_COUNT})"
            )))
        }
        None => {}
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        if n == 0 {
            return Err(fail("has a sparse part with count 0".to_string()));
        }
        let idx = sparse.indices();
        check_range(
            &idx.view(),
            idx.offset(),
            n,
            idx.index_type().size(),
            buffers,
        )
        .map_err(|m| fail(format!("sparse indices: {m}")))?;
        let vals = sparse.values();
        check_range(&vals.view(), vals.offset(), n, elem, buffers)
            .map_err(|m| fail(format!("sparse values: {m}")))?;
    }
    Ok(())
}

/// `count` elements of `elem` bytes at `offset` in `view` (with its stride), inside its buffer.
fn check_range(
    view: &gl::buffer::View,
    offset: usize,
    count: usize,
    elem: usize,
    buffers: &[gl::buffer::Data],
) -> std::result::Result<(), String> {
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "buffer view {} has byteStride {stride}, less than the element size {elem}",
            view.index()
        ));
    }
    let end = stride
        .checked_mul(count - 1)
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(offset));
    if end.is_none_or(|e| e > view.length()) {
        return Err(format!(
            "{count} elements at byte {offset} reach past the end of buffer view {} ({} bytes)",
            view.index(),
            view.length()
        ));
    }
    view_bytes(view, buffers).map(|_| ())
}

/// The bytes of a buffer view, checked against its buffer.
fn view_bytes<'b>(
    view: &gl::buffer::View,
    buffers: &'b [gl::buffer::Data],
) -> std::result::Result<&'b [u8], String> {
    let b = view.buffer().index();
    let data = buffers.get(b).ok_or_else(|| {
        format!(
            "buffer view {} names buffer {b}, which is missing",
            view.index()
        )
    })?;
    view.offset()
        .checked_add(view.length())
        .and_then(|end| data.get(view.offset()..end))
        .ok_or_else(|| {
            format!(
                "buffer view {} (bytes {}..+{}) reaches past the end of buffer {b} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                data.len()
            )
        })
}

/// Appends the triangles of one primitive, placed by `world`, with UVs from `TEXCOORD_set`.
fn read_primitive(
    path: &Path,
    buffers: &[gl::buffer::Data],
    label: &str,
    prim: &gl::Primitive,
    set: u32,
    world: &DMat4,
    out: &mut Vec<Triangle>,
) -> Result<()> {
    let fail = |m: String| Error::input(path, format!("{label}: {m}"));
    let pos_acc = prim
        .get(&Semantic::Positions)
        .ok_or_else(|| fail("has no POSITION attribute".to_string()))?;
    let uv_acc = prim
        .get(&Semantic::TexCoords(set))
        .ok_or_else(|| fail(format!("has no TEXCOORD_{set} attribute")))?;
    check_accessor(
        path,
        &format!("{label} POSITION"),
        &pos_acc,
        Dimensions::Vec3,
        &[DataType::F32],
        buffers,
    )?;
    check_accessor(
        path,
        &format!("{label} TEXCOORD_{set}"),
        &uv_acc,
        Dimensions::Vec2,
        &[DataType::F32, DataType::U8, DataType::U16],
        buffers,
    )?;
    let n = pos_acc.count();
    if uv_acc.count() != n {
        return Err(fail(format!(
            "TEXCOORD_{set} has {} elements but POSITION has {n}",
            uv_acc.count()
        )));
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
    let positions: Vec<[f32; 3]> = reader
        .read_positions()
        .ok_or_else(|| fail("cannot read POSITION".to_string()))?
        .collect();
    let uvs: Vec<[f32; 2]> = reader
        .read_tex_coords(set)
        .ok_or_else(|| fail(format!("cannot read TEXCOORD_{set}")))?
        .into_f32()
        .collect();
    if positions.len() != n || uvs.len() != n {
        return Err(fail(format!(
            "read {} positions and {} UVs, expected {n}",
            positions.len(),
            uvs.len()
        )));
    }
    for (i, (p, t)) in positions.iter().zip(&uvs).enumerate() {
        if !p.iter().chain(t.iter()).all(|x| x.is_finite()) {
            return Err(fail(format!("non-finite coordinate at vertex {i}")));
        }
    }

    let indices: Vec<u32> = match prim.indices() {
        Some(acc) => {
            check_accessor(
                path,
                &format!("{label} indices"),
                &acc,
                Dimensions::Scalar,
                &[DataType::U8, DataType::U16, DataType::U32],
                buffers,
            )?;
            reader
                .read_indices()
                .ok_or_else(|| fail("cannot read the indices".to_string()))?
                .into_u32()
                .collect()
        }
        None => (0..n)
            .map(|i| u32::try_from(i).map_err(|_| fail(format!("too many vertices ({n})"))))
            .collect::<Result<_>>()?,
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(fail(format!(
            "index {bad} out of range (the primitive has {n} vertices)"
        )));
    }

    let corners = assemble(prim.mode(), &indices);
    if out.len() + corners.len() > MAX_TRIANGLES {
        return Err(Error::input(
            path,
            format!("more than {MAX_TRIANGLES} triangles; pamip cannot process this file"),
        ));
    }
    let placed: Vec<DVec3> = positions
        .iter()
        .map(|p| world.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect();
    for tri in corners {
        // In range: every index was checked above.
        let pos = tri.map(|i| placed[i as usize]);
        let uv = tri.map(|i| {
            let t = uvs[i as usize];
            DVec2::new(t[0] as f64, t[1] as f64)
        });
        out.push(Triangle { pos, uv });
    }
    Ok(())
}

/// The triangles of a primitive of this mode, as index triples (glTF 2.0 section 3.7.2.1).
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..idx.len().saturating_sub(1))
            .map(|i| [idx[i], idx[i + 1], idx[0]])
            .collect(),
        _ => Vec::new(),
    }
}

/// Where the texture's image is: a data URI or buffer view (embedded), or a file.
fn texture_source(
    path: &Path,
    doc: &gl::Document,
    buffers: &[gl::buffer::Data],
    base: &Path,
    tex: &gl::Texture,
) -> Result<TextureRef> {
    let i = tex.source().index();
    // The raw JSON: the crate's `Image::source` unwraps fields validation does not require.
    let raw = doc.as_json().images.get(i).ok_or_else(|| {
        Error::input(
            path,
            format!("texture {} names image {i}, which is missing", tex.index()),
        )
    })?;
    let label = match &raw.name {
        Some(n) => format!("images[{i}] ({n})"),
        None => format!("images[{i}]"),
    };
    let name = format!("{}#{label}", path.display());
    let fail = |m: String| Error::input(path, format!("{label}: {m}"));
    if let Some(view) = raw.buffer_view {
        let view = doc.views().nth(view.value()).ok_or_else(|| {
            fail(format!(
                "names buffer view {}, which is missing",
                view.value()
            ))
        })?;
        let bytes = view_bytes(&view, buffers).map_err(fail)?;
        return Ok(TextureRef::Embedded {
            name,
            bytes: bytes.to_vec(),
        });
    }
    let Some(uri) = raw.uri.as_deref() else {
        return Err(fail("has neither a uri nor a bufferView".to_string()));
    };
    if let Some(rest) = uri.strip_prefix("data:") {
        let bytes = crate::uri::decode_data_uri(rest).map_err(fail)?;
        return Ok(TextureRef::Embedded { name, bytes });
    }
    let file = if let Some(rest) = uri.strip_prefix("file://") {
        PathBuf::from(String::from_utf8_lossy(&crate::uri::percent_decode(rest)).as_ref())
    } else if uri.contains("://") {
        return Err(fail(format!(
            "URI '{uri}' is not a file or data URI; download the image next to the glTF file"
        )));
    } else {
        base.join(String::from_utf8_lossy(&crate::uri::percent_decode(uri)).as_ref())
    };
    Ok(TextureRef::File(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans() {
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(
            assemble(Mode::TriangleStrip, &idx),
            vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            assemble(Mode::TriangleFan, &idx),
            vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert_eq!(assemble(Mode::Triangles, &idx), vec![[0, 1, 2]]);
        assert!(assemble(Mode::TriangleStrip, &[0, 1]).is_empty());
        assert!(assemble(Mode::TriangleFan, &[]).is_empty());
    }
}
