//! Triangle meshes with texture coordinates, as the surface measure needs them: 3-D positions
//! (node transforms applied) and UVs in the internal convention of docs/design.md section 2
//! (`v = 0` at the first image row).

use glam::{DVec2, DVec3};

use crate::edge::Edges;

// The loaders (OBJ, glTF) live in pamip-io (`pamip::mesh::{obj, gltf, load}`).

/// One triangle of the scene as placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub pos: [DVec3; 3],
    pub uv: [DVec2; 3],
}

impl Triangle {
    /// 3-D area `A_T`.
    pub fn area(&self) -> f64 {
        0.5 * (self.pos[1] - self.pos[0])
            .cross(self.pos[2] - self.pos[0])
            .length()
    }

    /// Signed UV area (positive when the UVs turn counter-clockwise).
    pub fn uv_signed_area(&self) -> f64 {
        0.5 * (self.uv[1] - self.uv[0]).perp_dot(self.uv[2] - self.uv[0])
    }
}

/// The triangles that map one texture.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub triangles: Vec<Triangle>,
}

impl Mesh {
    /// Total 3-D surface area of all triangles.
    pub fn surface_area(&self) -> f64 {
        self.triangles.iter().map(Triangle::area).sum()
    }
}

/// Where a mesh file says its texture is.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureRef {
    /// An image file on disk (OBJ `map_Kd`, glTF external URI), already resolved.
    File(std::path::PathBuf),
    /// Image bytes inside the mesh file (glTF data URI or buffer view); `name` describes it.
    Embedded { name: String, bytes: Vec<u8> },
}

/// A mesh as loaded from a file, with what the file says about its texture.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    pub mesh: Mesh,
    pub texture: Option<TextureRef>,
    /// Edge modes from a glTF sampler, when the file has one.
    pub edges: Option<Edges>,
    /// The other files read to load it (material libraries, external buffers): inputs that an
    /// output must never replace.
    pub files: Vec<std::path::PathBuf>,
}
