//! `pamip inspect`: what the surface says about each texture of an asset (OBJ, glTF, GLB):
//! its uses, its size, the fraction of its texels the surface touches, its UV charts and its
//! texel density over the surface (docs/design.md section 2, "Texel density"), and the size at
//! which the median density would meet a target. Nothing is decoded but the images' headers,
//! nothing is written.
//!
//! The textures of a glTF asset are those [`super::process_gltf`] processes, grouped as it
//! groups them (textures that share an image, edge modes and processing are one entry), each
//! over the surface of all its uses, through the UV set and `KHR_texture_transform` of each.
//!
//! ```no_run
//! use pamip_io::asset::inspect::{inspect, InspectOptions};
//! let report = inspect(std::path::Path::new("scene.glb"), &InspectOptions::default(), &Default::default())?;
//! for t in &report.textures {
//!     println!("{}: median {:.0} texels/m", t.image, t.density.median);
//! }
//! # Ok::<(), pamip_io::Error>(())
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::roles::{Class, Role, Use};
use super::{document, group_surface, groups, image_label, GltfOptions, KHR_TEXTURE_BASISU};
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::measure::density::{levels_to_drop, size_for_density, TexelDensity};
use crate::measure::Needs;
use crate::mesh::{LoadOptions, Mesh, TextureRef};
use crate::method::Method;
use crate::pipeline::{self, ChainRequest};

/// What `pamip inspect` is told.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InspectOptions {
    /// OBJ only: the texture (default: the MTL's `map_Kd`).
    pub texture: Option<PathBuf>,
    /// OBJ only: the edge mode (default `repeat`; a glTF texture's sampler gives its own).
    pub edge: Option<EdgeMode>,
    /// A target density (texels per metre, `--texel-density`): each texture's report then
    /// says the size at which its median would meet it.
    pub texel_density: Option<f64>,
}

impl InspectOptions {
    /// Refuses a target that is not a positive number ([`Error::Usage`]).
    pub fn check(&self) -> Result<()> {
        match self.texel_density {
            Some(t) => crate::measure::density::check_texel_density(t),
            None => Ok(()),
        }
    }
}

/// One texture (or the textures that share one chain) of an inspected asset.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TextureInspect {
    /// Indices into the glTF `textures` (empty for an OBJ).
    pub textures: Vec<usize>,
    /// The image: its file stem or name (glTF), or its path (OBJ).
    pub image: String,
    /// Every use: material, slot, role, the channels it reads, UV set and transform (an OBJ's
    /// one use is its material's `map_Kd`, a base colour).
    pub uses: Vec<Use>,
    /// What it is processed as, and for which role.
    pub role: &'static str,
    pub class: Class,
    pub width: usize,
    pub height: usize,
    pub edges: Edges,
    /// Triangles of all its uses.
    pub triangles: usize,
    /// Level-0 texels that some surface touches (a positive area `a_k`), and their fraction
    /// of all texels.
    pub touched_texels: usize,
    pub touched: f64,
    /// The texel density over the surface (texels per metre: per unit of the scene's
    /// coordinates, the metre in glTF), with its charts.
    pub density: TexelDensity,
    /// Where the median would meet [`InspectOptions::texel_density`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<Target>,
    pub seconds: f64,
}

/// The size at which a texture's median density meets a target.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Target {
    /// The target (texels per metre).
    pub texel_density: f64,
    /// Both sides scaled by `target / median`, rounded.
    pub size: [usize; 2],
    /// The levels `pamip gltf --max-texel-density` with this target would drop (the least
    /// `k` whose level brings the median to at most the target).
    pub levels_to_drop: usize,
}

/// What [`inspect`] found.
#[derive(Clone, Debug, serde::Serialize)]
pub struct InspectReport {
    pub input: PathBuf,
    pub textures: Vec<TextureInspect>,
    /// Textures left out and other things worth knowing.
    pub warnings: Vec<String>,
    pub seconds: f64,
}

/// Inspects every texture of the asset at `path` (`.obj`, `.gltf`, `.glb`). The measurement of
/// each is checked against `limits` (as a chain's would be) before anything large is made.
pub fn inspect(path: &Path, opts: &InspectOptions, limits: &Limits) -> Result<InspectReport> {
    let start = Instant::now();
    opts.check()?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let mut warnings = Vec::new();
    let textures = match ext.as_deref() {
        Some("gltf" | "glb") => {
            if opts.texture.is_some() || opts.edge.is_some() {
                return Err(Error::Usage(format!(
                    "{}: --texture and --edge are for OBJ files (a glTF asset names its \
                     textures and their samplers); leave them out",
                    path.display()
                )));
            }
            inspect_gltf(path, opts, limits, &mut warnings)?
        }
        _ => vec![inspect_obj(path, opts, limits)?],
    };
    Ok(InspectReport {
        input: path.to_path_buf(),
        textures,
        warnings,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn inspect_gltf(
    path: &Path,
    opts: &InspectOptions,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Vec<TextureInspect>> {
    let bytes = crate::input::read_input(path)?;
    crate::mesh::gltf::check_document(path, &bytes)?;
    let c = document::read(path, &bytes)?;
    let groups = groups(
        path,
        &c.json,
        &GltfOptions::default(),
        KHR_TEXTURE_BASISU,
        warnings,
    )
    .map_err(|m| Error::input(path, m))?;
    // `groups` warns that pamip would replace an image: not what inspect does.
    warnings.retain(|w| !w.contains("its image is replaced by pamip's chain"));
    let mut out = Vec::new();
    let mut touched = Touched::default();
    for group in &groups {
        let t0 = Instant::now();
        let (mesh, source) = group_surface(path, &bytes, group)?;
        let entry = Entry {
            textures: group.textures.clone(),
            image: image_label(&c.json, group.source),
            uses: group.uses.clone(),
            role: group.role,
            class: group.class,
            edges: group.edges,
        };
        out.push(measure(
            path,
            &mesh,
            &source,
            entry,
            opts,
            limits,
            &mut touched,
            t0,
        )?);
    }
    Ok(out)
}

fn inspect_obj(path: &Path, opts: &InspectOptions, limits: &Limits) -> Result<TextureInspect> {
    let t0 = Instant::now();
    let loaded = crate::mesh::load(path, &LoadOptions::default())?;
    let source = match (&opts.texture, loaded.texture) {
        (Some(t), _) => TextureRef::File(t.clone()),
        (None, Some(t)) => t,
        (None, None) => return Err(Error::input(path, pipeline::NO_TEXTURE)),
    };
    let image = match &source {
        TextureRef::File(f) => f.display().to_string(),
        TextureRef::Embedded { name, .. } => name.clone(),
    };
    let role = Role::BaseColor;
    let entry = Entry {
        textures: Vec::new(),
        image,
        uses: vec![Use {
            texture: 0,
            material: 0,
            slot: "map_Kd".into(),
            role,
            reads: role.reads(),
            tex_coord: 0,
            transform: None,
            alpha_cutoff: None,
        }],
        role,
        class: role.class(),
        edges: Edges::both(opts.edge.unwrap_or_default()),
    };
    let mut touched = Touched::default();
    measure(
        path,
        &loaded.mesh,
        &source,
        entry,
        opts,
        limits,
        &mut touched,
        t0,
    )
}

/// The texels touched of the surfaces measured so far, by mesh, size and edge modes: the
/// textures of one material share a surface (WaterBottle's four), measured once.
#[derive(Default)]
struct Touched(Vec<(Mesh, usize, usize, Edges, usize)>);

/// What an entry is, before it is measured.
struct Entry {
    textures: Vec<usize>,
    image: String,
    uses: Vec<Use>,
    role: Role,
    class: Class,
    edges: Edges,
}

/// The texels touched, the charts and the density of `mesh` over the image `source` (its
/// header only), measured through the guarded measurement of every command.
#[allow(clippy::too_many_arguments)]
fn measure(
    path: &Path,
    mesh: &Mesh,
    source: &TextureRef,
    e: Entry,
    opts: &InspectOptions,
    limits: &Limits,
    touched: &mut Touched,
    t0: Instant,
) -> Result<TextureInspect> {
    let info = crate::texture::load::read_info(source)?;
    let (w, h) = (info.width, info.height);
    let known = touched
        .0
        .iter()
        .find(|t| (t.1, t.2, t.3) == (w, h, e.edges) && t.0 == *mesh)
        .map(|t| t.4);
    let touched_texels = match known {
        Some(n) => n,
        None => {
            // The guards of a `box-ignore` chain's run, whose measurement (per-texel areas)
            // this is.
            let methods = [Method::BoxIgnore];
            ChainRequest::new(path, mesh, e.edges, &methods).check_memory(&info, &[], limits)?;
            let n = match pipeline::measure_surface(path, mesh, w, h, e.edges, Needs::AREAS) {
                Ok(m) => m.texel_areas().iter().filter(|&&a| a > 0.0).count(),
                // Nothing to measure: no triangle has both a 3-D and a UV area.
                Err(Error::Input { .. }) => 0,
                Err(err) => return Err(err),
            };
            touched.0.push((mesh.clone(), w, h, e.edges, n));
            n
        }
    };
    let density = TexelDensity::of(mesh, w, h);
    let target = opts.texel_density.map(|t| Target {
        texel_density: t,
        size: size_for_density(density.median, w, h, t),
        levels_to_drop: if density.median > 0.0 {
            levels_to_drop(density.median, w, h, t)
        } else {
            0
        },
    });
    Ok(TextureInspect {
        textures: e.textures,
        image: e.image,
        uses: e.uses,
        role: e.role.name(),
        class: e.class,
        width: w,
        height: h,
        edges: e.edges,
        triangles: mesh.triangles.len(),
        touched_texels,
        touched: touched_texels as f64 / (w as f64 * h as f64),
        density,
        target,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
