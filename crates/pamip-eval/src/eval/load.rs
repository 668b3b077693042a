//! The scenes `pamip eval` and `pamip render` (and the bindings' `eval`) evaluate: a mesh file's
//! orbit or the built-in nonuniform plane, loaded within the size and memory limits, and the
//! checks of the options that say how they are seen.

use std::path::{Path, PathBuf};

use super::{Options, Scene, PLANE_MESH};
use crate::color::ColorSpace;
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};
use crate::limits::{self, Limits};
use crate::method::Method;
use crate::pipeline::{self, ChainRequest, InputOptions};
use crate::render;
use crate::texture::load::TextureInfo;
use crate::texture::{BitDepth, StoredFormat};
use crate::write::OutputPlan;

/// Which scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SceneKind {
    /// The mesh's own orbit: views on a Fibonacci sphere around its bounding sphere.
    #[default]
    Orbit,
    /// The built-in nonuniform plane (frontal and grazing, trilinear and anisotropic).
    Plane,
}

pamip_core::named_values!(SceneKind, "scene", Or, [Orbit = "orbit", Plane = "plane"]);

/// The scene and how it is seen (the options `eval` and `render` share; defaults as theirs).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneOptions {
    pub kind: SceneKind,
    /// The mesh (OBJ or glTF); not needed for the plane.
    pub mesh: Option<PathBuf>,
    /// Overrides the texture the mesh file names (for the plane: replaces the built-in one).
    pub texture: Option<PathBuf>,
    /// glTF only: index of the texture (default: the first base-colour texture).
    pub texture_index: Option<usize>,
    /// View directions on the Fibonacci sphere (orbit).
    pub views: usize,
    /// Maximum anisotropy of the test renders, 1 to 16 (1: trilinear).
    pub aniso: u32,
    /// Edge mode when the mesh file gives none.
    pub edge: Option<EdgeMode>,
    pub color: Option<ColorSpace>,
    /// Vertical field of view, degrees.
    pub fov: f64,
    /// Texture size of the plane's built-in texture.
    pub plane_texture_size: usize,
    pub limits: Limits,
}

impl Default for SceneOptions {
    fn default() -> Self {
        SceneOptions {
            kind: SceneKind::Orbit,
            mesh: None,
            texture: None,
            texture_index: None,
            views: 8,
            aniso: 1,
            edge: None,
            color: None,
            fov: 40.0,
            plane_texture_size: 512,
            limits: Limits::default(),
        }
    }
}

impl SceneOptions {
    /// Refuses a render `size`, truth `samples`, view count, anisotropy or field of view out
    /// of range ([`Error::Usage`] or [`Error::Limit`] naming the option).
    pub fn check(&self, size: usize, samples: usize) -> Result<()> {
        limits::check_render_size("--size", size, size)?;
        if samples == 0 || samples > limits::MAX_SAMPLES {
            return Err(usage(format!(
                "--samples must be between 1 and {} (got {samples})",
                limits::MAX_SAMPLES
            )));
        }
        limits::check_count("--views", self.views, limits::MAX_VIEWS)?;
        if !(1..=16).contains(&self.aniso) {
            return Err(usage(format!(
                "--aniso must be between 1 and 16 (got {})",
                self.aniso
            )));
        }
        if !(self.fov > 1.0 && self.fov < 170.0) {
            return Err(usage(format!(
                "--fov must be between 1 and 170 degrees (got {})",
                self.fov
            )));
        }
        Ok(())
    }

    /// The scene with `views` views, loaded within the size and memory limits for `methods`
    /// (checked before the texture is decoded or made); every file read is recorded in `plan`.
    pub fn load(&self, views: usize, methods: &[Method], plan: &OutputPlan) -> Result<Scene> {
        let limits = self.limits;
        match self.kind {
            SceneKind::Plane => {
                if self.plane_texture_size < 2 {
                    return Err(usage("--plane-texture-size must be at least 2".into()));
                }
                let n = self.plane_texture_size;
                limits::check_texture_size("--plane-texture-size", n, n)?;
                let edges = Edges::both(self.edge.unwrap_or_default());
                let mesh = render::scene::nonuniform_plane();
                let request = ChainRequest::new(Path::new(PLANE_MESH), &mesh, edges, methods);
                let mut check =
                    |info: &TextureInfo| request.check_memory(info, &[], &limits).map(|_| ());
                let texture = match &self.texture {
                    Some(p) => {
                        plan.input(p);
                        let source = crate::mesh::TextureRef::File(p.clone());
                        let t = crate::texture::load::load_texture_checked(
                            &source, self.color, &mut check,
                        )?;
                        Some(t)
                    }
                    None => {
                        // The built-in texture: 8-bit sRGB RGB, made only once it fits.
                        check(&TextureInfo {
                            width: n,
                            height: n,
                            format: StoredFormat {
                                depth: BitDepth::U8,
                                channels: 3,
                            },
                            encoded_bytes: 0,
                        })?;
                        None
                    }
                };
                let mut s = Scene::plane(texture, n, edges, self.aniso, self.fov);
                if let Some(p) = &self.texture {
                    s.texture_name = p.display().to_string();
                }
                Ok(s)
            }
            SceneKind::Orbit => {
                let Some(mesh) = &self.mesh else {
                    return Err(usage("give a mesh file, or --scene plane".into()));
                };
                let input = InputOptions {
                    mesh: mesh.clone(),
                    texture: self.texture.clone(),
                    texture_index: self.texture_index,
                    edge: self.edge,
                    color: self.color,
                };
                let empty = crate::mesh::Mesh::default();
                let request = ChainRequest::new(mesh, &empty, Edges::default(), methods);
                let (l, _) = pipeline::load_within(&input, &request, &[], &limits)?;
                plan.inputs(&l.inputs);
                let mut s = Scene::orbit(l.mesh, l.texture, l.edges, views, self.aniso, self.fov);
                s.mesh_name = mesh.display().to_string();
                s.texture_name = l.texture_name;
                Ok(s)
            }
        }
    }
}

/// Refuses an evaluation's distance count out of range (1 to [`limits::MAX_DISTANCES`]).
pub fn check_distances(opts: &Options) -> Result<()> {
    if opts.distances == 0 || opts.distances > limits::MAX_DISTANCES {
        return Err(usage(format!(
            "--distances must be between 1 and {} (got {})",
            limits::MAX_DISTANCES,
            opts.distances
        )));
    }
    Ok(())
}

fn usage(m: String) -> Error {
    Error::Usage(m)
}
