//! Loading a mesh file: dispatch on the extension, then the checks both formats share.

use std::path::Path;

use super::{LoadedMesh, Mesh};
use crate::error::{Error, Result};

/// What the caller may choose when loading a mesh.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// glTF only: the index of the texture to process (into the file's `textures` array).
    /// Without it the base colour texture of the first material that has one is taken.
    pub texture_index: Option<usize>,
}

/// Loads the triangles of a `.obj`, `.gltf` or `.glb` file (extension, case-insensitive) that
/// map one texture, with what the file says about that texture.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<LoadedMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("obj") => super::obj::load_obj(path),
        Some("gltf") | Some("glb") => super::gltf::load_gltf(path, opts),
        _ => Err(Error::input(
            path,
            "unsupported mesh format (expected .obj, .gltf or .glb)",
        )),
    }
}

/// The last check of every loader: at least one triangle, and finite coordinates everywhere
/// (also after node transforms).
pub(super) fn check_mesh(path: &Path, mesh: &Mesh) -> Result<()> {
    if mesh.triangles.is_empty() {
        return Err(Error::input(path, "no triangles"));
    }
    for (i, t) in mesh.triangles.iter().enumerate() {
        let finite = t.pos.iter().all(|p| p.is_finite()) && t.uv.iter().all(|u| u.is_finite());
        if !finite {
            return Err(Error::input(
                path,
                format!("non-finite coordinate in triangle {i} (NaN or infinite position or UV)"),
            ));
        }
    }
    Ok(())
}

/// Collapses a message from another library into one line.
pub(super) fn one_line(s: impl std::fmt::Display) -> String {
    let s = s.to_string();
    let mut out = String::with_capacity(s.len());
    for part in s
        .split(['\n', '\r'])
        .map(str::trim)
        .filter(|p| !p.is_empty())
    {
        if !out.is_empty() {
            out.push(' ');
        }
        out.push_str(part);
    }
    out
}
