//! Wavefront OBJ meshes (with their MTL libraries), read with `tobj`.
//!
//! The file is first scanned here: every face index is resolved and checked (OBJ indices are
//! 1-based, negative ones count back from the last vertex read), coordinates are checked to be
//! finite, and what the measure does not need (normals, vertex colours, points, lines) is left
//! out. `tobj` then triangulates the clean text (fans for quads and polygons). Material
//! libraries are read here too, for `map_Kd` only, so that a malformed or missing MTL never
//! stops the mesh from loading.
//!
//! UVs follow docs/design.md section 2: OBJ has `v = 0` at the bottom row, so `v` is flipped.
//! Coordinates are read as `f64` (tobj's `use_f64`), the decimal's nearest double: the values
//! a numpy or Python reader gets from the same text, so that `pamip.mip_chain` on them gives
//! `generate`'s bytes.

use std::borrow::Cow;
use std::cell::RefCell;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};

use super::load::{check_mesh, one_line};
use super::{LoadedMesh, Mesh, TextureRef, Triangle};
use crate::error::{Error, Result};

/// Loads an OBJ file: all faces of all objects, triangulated, with the `map_Kd` texture of the
/// first material that has one (resolved relative to its MTL file, then to the OBJ file).
pub fn load_obj(path: &Path) -> Result<LoadedMesh> {
    let bytes = crate::input::read_input(path)?;
    load_obj_bytes(path, &bytes)
}

/// [`load_obj`] on the file's bytes; `path` names the file in errors and is the base for the
/// material libraries (which are read from disk).
pub fn load_obj_bytes(path: &Path, bytes: &[u8]) -> Result<LoadedMesh> {
    let text = String::from_utf8_lossy(bytes);
    let prepared = prepare(path, &text)?;
    let dir = parent_dir(path);

    let libs: RefCell<Vec<MtlLib>> = RefCell::new(Vec::new());
    // The update keeps this compiling should tobj's `merging` or `reordering` feature be on.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj_buf(
        &mut Cursor::new(prepared.text.as_bytes()),
        &options,
        |mtl: &Path| load_mtl_libs(&dir, mtl, &libs),
    )
    .map_err(|e| Error::input(path, format!("cannot parse OBJ: {}", one_line(e))))?;

    let mut triangles = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        if m.texcoords.len() / 2 != n {
            return Err(Error::input(
                path,
                format!(
                    "object '{}': some face vertices have no texture coordinate (give every face \
                     vertex a vt index, with the vt lines before the faces)",
                    model.name
                ),
            ));
        }
        let vertex = |i: u32| -> Option<(DVec3, DVec2)> {
            let i = i as usize;
            let p = m.positions.get(3 * i..3 * i + 3)?;
            let t = m.texcoords.get(2 * i..2 * i + 2)?;
            Some((DVec3::new(p[0], p[1], p[2]), DVec2::new(t[0], 1.0 - t[1])))
        };
        for tri in m.indices.chunks_exact(3) {
            let mut pos = [DVec3::ZERO; 3];
            let mut uv = [DVec2::ZERO; 3];
            for k in 0..3 {
                let (p, t) = vertex(tri[k]).ok_or_else(|| {
                    Error::input(
                        path,
                        format!(
                            "object '{}': vertex index {} out of range ({n} vertices)",
                            model.name, tri[k]
                        ),
                    )
                })?;
                pos[k] = p;
                uv[k] = t;
            }
            triangles.push(Triangle { pos, uv });
        }
    }

    if triangles.is_empty() {
        let message = if prepared.faces_without_uv > 0 {
            format!(
                "has no texture coordinates (vt): none of its {} faces gives v/vt indices",
                prepared.faces_without_uv
            )
        } else {
            "no triangles (the file has no faces with three or more vertices)".to_string()
        };
        return Err(Error::input(path, message));
    }

    let texture = libs.borrow().iter().find_map(|lib| {
        lib.materials
            .iter()
            .find_map(|(_, tex)| tex.as_ref())
            .map(|tex| TextureRef::File(resolve_texture(&parent_dir(&lib.path), &dir, tex)))
    });

    let files = libs.borrow().iter().map(|lib| lib.path.clone()).collect();
    let mesh = Mesh { triangles };
    check_mesh(path, &mesh)?;
    Ok(LoadedMesh {
        mesh,
        texture,
        edges: None,
        files,
    })
}

fn parent_dir(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}

/// The OBJ text as `tobj` gets it, and what was left out.
struct Prepared {
    text: String,
    /// Faces left out because some vertex had no `vt` index.
    faces_without_uv: usize,
}

/// Where an index of a face came from, for the error message.
struct MaxRef {
    index: usize,
    line: usize,
}

fn line_error(path: &Path, line: usize, message: impl std::fmt::Display) -> Error {
    Error::input(path, format!("line {line}: {message}"))
}

/// Scans the OBJ text: checks coordinates and face indices, rewrites faces with absolute
/// `v/vt` indices and leaves out normals, vertex colours, points, lines and faces without UVs.
fn prepare(path: &Path, text: &str) -> Result<Prepared> {
    let mut out = String::with_capacity(text.len());
    let (mut nv, mut nvt) = (0usize, 0usize);
    let mut max_v: Option<MaxRef> = None;
    let mut max_vt: Option<MaxRef> = None;
    let mut faces_without_uv = 0usize;

    // Logical lines: physical ones with `\` continuations joined; the number is that of the
    // first physical line.
    let mut logical: Vec<(usize, Cow<str>)> = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        match (raw.strip_suffix('\\'), pending.as_mut()) {
            (Some(head), Some((_, p))) => {
                p.push_str(head);
                p.push(' ');
            }
            (Some(head), None) => pending = Some((i + 1, format!("{head} "))),
            (None, Some(_)) => {
                let (start, mut p) = pending.take().unwrap_or_default();
                p.push_str(raw);
                logical.push((start, Cow::Owned(p)));
            }
            (None, None) => logical.push((i + 1, Cow::Borrowed(raw))),
        }
    }
    if let Some((start, p)) = pending {
        logical.push((start, Cow::Owned(p)));
    }

    for (line_no, line) in &logical {
        let line_no = *line_no;
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else {
            out.push('\n');
            continue;
        };
        match key {
            "v" => {
                let vals: Vec<&str> = words.collect();
                nv += 1;
                let unreadable = "cannot read the vertex position (v x y z)";
                finite_coordinates(&vals, 3, unreadable, || format!("vertex {nv}"))
                    .map_err(|m| line_error(path, line_no, m))?;
                // Keep a homogeneous w (tobj divides by it); drop vertex colours.
                if vals.len() == 4 {
                    let w: f64 = vals[3].parse().map_err(|_| {
                        line_error(path, line_no, "cannot read the vertex weight (v x y z w)")
                    })?;
                    if !w.is_finite() || w == 0.0 {
                        return Err(line_error(
                            path,
                            line_no,
                            format!("non-finite coordinate at vertex {nv} (w = {w})"),
                        ));
                    }
                    out.push_str(&format!(
                        "v {} {} {} {}",
                        vals[0], vals[1], vals[2], vals[3]
                    ));
                } else {
                    out.push_str(&format!("v {} {} {}", vals[0], vals[1], vals[2]));
                }
            }
            "vt" => {
                let vals: Vec<&str> = words.collect();
                nvt += 1;
                let unreadable = "cannot read the texture coordinate (vt u v)";
                finite_coordinates(&vals, 2, unreadable, || {
                    format!("texture vertex {nvt} (vt)")
                })
                .map_err(|m| line_error(path, line_no, m))?;
                out.push_str(&format!("vt {} {}", vals[0], vals[1]));
            }
            "f" => {
                let mut face = String::from("f");
                let mut corners = 0usize;
                let mut all_uv = true;
                for word in words {
                    let mut parts = word.split('/');
                    let v = parts.next().unwrap_or("");
                    let vt = parts.next().unwrap_or("");
                    let v =
                        resolve_index(path, line_no, v, nv, "vertex (v)")?.ok_or_else(|| {
                            line_error(path, line_no, "face vertex without a v index")
                        })?;
                    note_max(&mut max_v, v, line_no);
                    match resolve_index(path, line_no, vt, nvt, "texture vertex (vt)")? {
                        Some(t) => {
                            note_max(&mut max_vt, t, line_no);
                            face.push_str(&format!(" {v}/{t}"));
                        }
                        None => all_uv = false,
                    }
                    corners += 1;
                }
                if corners >= 3 {
                    if all_uv {
                        out.push_str(&face);
                    } else {
                        faces_without_uv += 1;
                    }
                }
            }
            // Not needed by the measure (normals, points, lines, curves): left out.
            "vn" | "vp" | "l" | "p" | "curv" | "curv2" | "surf" => {}
            _ => out.push_str(line),
        }
        out.push('\n');
    }

    for (max, n, what, has) in [
        (max_v, nv, "vertex", format!("{nv} vertices (v)")),
        (max_vt, nvt, "texture vertex", format!("{nvt} (vt)")),
    ] {
        if let Some(m) = max.filter(|m| m.index > n) {
            return Err(line_error(
                path,
                m.line,
                format!(
                    "face refers to {what} {} but the file has {has}; index out of range",
                    m.index
                ),
            ));
        }
    }
    Ok(Prepared {
        text: out,
        faces_without_uv,
    })
}

/// Refuses `vals` unless its first `n` values are finite numbers: `unreadable` when one is
/// missing or not a number, `non-finite coordinate at <at()>` when one is infinite or NaN.
fn finite_coordinates(
    vals: &[&str],
    n: usize,
    unreadable: &str,
    at: impl FnOnce() -> String,
) -> std::result::Result<(), String> {
    let values = parse_floats(vals, n).ok_or_else(|| unreadable.to_string())?;
    if values.iter().any(|x| !x.is_finite()) {
        return Err(format!("non-finite coordinate at {}", at()));
    }
    Ok(())
}

fn parse_floats(vals: &[&str], n: usize) -> Option<Vec<f64>> {
    if vals.len() < n {
        return None;
    }
    vals[..n].iter().map(|s| s.parse::<f64>().ok()).collect()
}

fn note_max(max: &mut Option<MaxRef>, index: usize, line: usize) {
    if max.as_ref().is_none_or(|m| index > m.index) {
        *max = Some(MaxRef { index, line });
    }
}

/// Resolves one OBJ index to a 1-based absolute one; `count` is how many were read so far.
/// `Ok(None)` for an empty field (`1//3`, or no `/` at all).
fn resolve_index(
    path: &Path,
    line: usize,
    field: &str,
    count: usize,
    what: &str,
) -> Result<Option<usize>> {
    if field.is_empty() {
        return Ok(None);
    }
    let x: i64 = field
        .parse()
        .map_err(|_| line_error(path, line, format!("cannot read face index '{field}'")))?;
    if x == 0 {
        return Err(line_error(
            path,
            line,
            format!("face index 0 for a {what} (OBJ indices start at 1); index out of range"),
        ));
    }
    if x > 0 {
        return Ok(Some(x as usize));
    }
    // Negative: -1 is the last one read so far.
    let back = x.unsigned_abs();
    if back > count as u64 {
        return Err(line_error(
            path,
            line,
            format!(
                "relative face index {x} for a {what} reaches before the first one ({count} read \
                 so far); index out of range"
            ),
        ));
    }
    Ok(Some(count - back as usize + 1))
}

/// One material library as read: its resolved path and `(material name, map_Kd)` pairs.
struct MtlLib {
    path: PathBuf,
    materials: Vec<(String, Option<String>)>,
}

/// The material loader given to `tobj`: reads the MTL file(s) named by a `mtllib` line
/// (several names on one line when the whole line is not one file name).
fn load_mtl_libs(dir: &Path, mtl: &Path, libs: &RefCell<Vec<MtlLib>>) -> tobj::MTLLoadResult {
    let whole = dir.join(mtl);
    let files: Vec<PathBuf> = if whole.is_file() {
        vec![whole]
    } else {
        mtl.to_string_lossy()
            .split_whitespace()
            .map(|name| dir.join(name))
            .collect()
    };
    let mut materials = Vec::new();
    for file in files {
        let Ok(bytes) = crate::input::read_bounded(&file) else {
            continue; // a missing MTL is not an error: there is just no texture from it
        };
        let parsed = parse_mtl(&String::from_utf8_lossy(&bytes));
        materials.extend(parsed.iter().map(|(name, tex)| tobj::Material {
            name: name.clone(),
            diffuse_texture: tex.clone(),
            ..Default::default()
        }));
        libs.borrow_mut().push(MtlLib {
            path: file,
            materials: parsed,
        });
    }
    if materials.is_empty() {
        return Err(tobj::LoadError::OpenFileFailed);
    }
    let names = materials
        .iter()
        .enumerate()
        .map(|(i, m)| (m.name.clone(), i))
        .collect();
    Ok((materials, names))
}

/// The materials of an MTL file with their `map_Kd` file names (texture options removed).
fn parse_mtl(text: &str) -> Vec<(String, Option<String>)> {
    let mut out: Vec<(String, Option<String>)> = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        let Some(key) = line.split_whitespace().next() else {
            continue;
        };
        let rest = line[key.len()..].trim();
        if key == "newmtl" {
            out.push((rest.to_string(), None));
        } else if key.eq_ignore_ascii_case("map_Kd") {
            if let (Some(last), Some(name)) = (out.last_mut(), strip_map_options(rest)) {
                last.1 = Some(name);
            }
        }
    }
    out
}

/// Removes the options of an MTL texture statement (`-s 1 1 1 -clamp on file.png`) and
/// returns the file name, which may contain spaces.
fn strip_map_options(rest: &str) -> Option<String> {
    let words: Vec<(usize, &str)> = rest
        .split_whitespace()
        .map(|w| (w.as_ptr() as usize - rest.as_ptr() as usize, w))
        .collect();
    let mut i = 0;
    while i < words.len() {
        let args = match words[i].1 {
            "-blendu" | "-blendv" | "-cc" | "-clamp" | "-bm" | "-boost" | "-texres"
            | "-imfchan" | "-type" => 1,
            "-mm" => 2,
            "-o" | "-s" | "-t" => {
                let numeric = words[i + 1..]
                    .iter()
                    .take(3)
                    .take_while(|(_, w)| w.parse::<f64>().is_ok())
                    .count();
                // Leave at least one word for the file name.
                numeric.min(words.len().saturating_sub(i + 2))
            }
            _ => break,
        };
        i += 1 + args;
    }
    let (offset, _) = words.get(i)?;
    let name = rest[*offset..].trim();
    (!name.is_empty()).then(|| name.to_string())
}

/// A texture file name from an MTL file: relative to the MTL file, else to the OBJ file
/// (also with `\` read as `/`); when neither exists, the first (the texture loader reports it).
fn resolve_texture(mtl_dir: &Path, obj_dir: &Path, name: &str) -> PathBuf {
    let mut names = vec![name.to_string()];
    if name.contains('\\') {
        names.push(name.replace('\\', "/"));
    }
    for n in &names {
        let p = Path::new(n);
        if p.is_absolute() {
            if p.exists() {
                return p.to_path_buf();
            }
            continue;
        }
        for base in [mtl_dir, obj_dir] {
            let q = base.join(p);
            if q.exists() {
                return q;
            }
        }
    }
    let p = Path::new(name);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        mtl_dir.join(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_options_are_stripped() {
        assert_eq!(strip_map_options("tex.png").as_deref(), Some("tex.png"));
        assert_eq!(
            strip_map_options("-s 2 2 1 -clamp on my tex.png").as_deref(),
            Some("my tex.png")
        );
        assert_eq!(
            strip_map_options("-o 0.5 tex.png").as_deref(),
            Some("tex.png")
        );
        assert_eq!(strip_map_options("-bm 1").as_deref(), None);
        assert_eq!(strip_map_options("-s 1 2").as_deref(), Some("2"));
    }

    #[test]
    fn relative_indices_resolve() {
        let p = Path::new("x.obj");
        assert_eq!(resolve_index(p, 1, "-1", 4, "v").unwrap(), Some(4));
        assert_eq!(resolve_index(p, 1, "-4", 4, "v").unwrap(), Some(1));
        assert!(resolve_index(p, 1, "-5", 4, "v").is_err());
        assert!(resolve_index(p, 1, "0", 4, "v").is_err());
        assert_eq!(resolve_index(p, 1, "", 4, "v").unwrap(), None);
        assert!(resolve_index(p, 1, "-9223372036854775808", 4, "v").is_err());
    }
}
