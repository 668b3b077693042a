//! Normal maps paired with roughness textures through the surface, for specular anti-aliasing
//! (docs/design.md section 11; the mathematics is [`crate::specular`]).
//!
//! [`absorb_for`] loads nothing: it takes the decoded normal map, measures the surface of the
//! roughness texture's triangles on the [`pairing_grid`] of the two sizes (areas only, through
//! the one measurement function of every command, [`crate::pipeline::measure_surface`], so its
//! limits hold), pairs the normals with the roughness texels and returns the
//! [`Absorb`] the chain stage applies ([`crate::pipeline::ChainRequest::specular`]).
//! [`load_normal_map`] loads a normal map within the memory budget of this step. `pamip gltf`
//! ([`crate::asset`]), `pamip generate --roughness-from` ([`crate::pipeline::run`]) and the
//! Python binding ([`crate::arrays`]) all go through here.

use std::path::Path;

use crate::color::ColorSpace;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::limits::{format_bytes, Limits};
use crate::measure::{Needs, SurfaceMeasure};
use crate::mesh::{Mesh, TextureRef};
use crate::specular::{
    decode_normals, pairing_grid, working_bytes, Absorb, FootprintStats, NormalField, VarianceModel,
};
use crate::texture::load::TextureInfo;
use crate::texture::Texture;

/// How a roughness texture absorbs a normal map's variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pairing<'a> {
    /// What errors about the mesh name (its file, or the arrays it came from).
    pub file: &'a Path,
    /// The roughness texture's triangles, with the texture coordinates it is read through.
    pub mesh: &'a Mesh,
    /// The roughness texture's edge modes (the normal map must be read the same way).
    pub edges: Edges,
    /// The roughness texture's size.
    pub size: (usize, usize),
    /// glTF's `normalTexture.scale` (1 elsewhere).
    pub scale: f32,
    /// The channel of perceptual roughness (1, G, for glTF's metallic-roughness textures).
    pub channel: usize,
    pub model: VarianceModel,
}

/// The memory [`absorb_for`] needs for a normal map described by `normal`: the decoded map
/// (stored and working values), the measurement on the pairing grid and the pairing itself.
pub fn estimate_memory(p: &Pairing, normal: &TextureInfo) -> Result<u64> {
    let n = (normal.width, normal.height);
    let (gw, gh) = pairing_grid(n, p.size);
    let plan = SurfaceMeasure::plan(p.mesh, gw, gh, p.edges, Needs::AREAS)
        .map_err(|e| crate::pipeline::chains_in_file(p.file, e))?;
    let texels = (n.0 * n.1) as u64;
    let c = normal.format.channels as u64;
    let stored = match normal.format.depth {
        crate::texture::BitDepth::U8 => 1,
        crate::texture::BitDepth::U16 => 2,
        crate::texture::BitDepth::F32 => 4,
    };
    let threads = rayon::current_num_threads();
    Ok(normal.encoded_bytes
        + texels * c * (stored + 4)
        + plan.storage_bytes()
        + plan.working_bytes(threads)
        + 8 * (gw * gh) as u64
        + working_bytes(n, p.size))
}

/// Loads the normal map `source` (linear, as glTF's normal textures are) for `p`, checked
/// against `limits` (with `held` bytes the caller already holds) before it is decoded.
pub fn load_normal_map(
    p: &Pairing,
    source: &TextureRef,
    limits: &Limits,
    held: u64,
) -> Result<Texture> {
    crate::texture::load::load_texture_checked(source, Some(ColorSpace::Linear), &mut |info| {
        if info.format.channels < 2 {
            return Err(Error::Usage(format!(
                "{}: a normal map needs two (X, Y) or more channels; this image has one",
                source_name(source)
            )));
        }
        let need = estimate_memory(p, info)? + held;
        let budget = limits.memory_budget();
        if need > budget {
            return Err(Error::Limit(format!(
                "pairing the normal map {} ({} x {}) with the roughness texture would need about \
                 {} of memory, more than the budget of {}; raise --max-memory, or turn specular \
                 anti-aliasing off",
                source_name(source),
                info.width,
                info.height,
                format_bytes(need),
                format_bytes(budget)
            )));
        }
        Ok(())
    })
}

fn source_name(source: &TextureRef) -> String {
    match source {
        TextureRef::File(p) => p.display().to_string(),
        TextureRef::Embedded { name, .. } => name.clone(),
    }
}

/// The footprint statistics of `p`'s roughness texture from the normal map `normal` (working
/// values, as loaded), ready for the chain stage.
pub fn absorb_for(p: &Pairing, normal: &Texture) -> Result<Absorb> {
    let normals = decode_normals(&normal.image, p.scale)?;
    let (gw, gh) = pairing_grid((normals.width, normals.height), p.size);
    let measure = crate::pipeline::measure_surface(p.file, p.mesh, gw, gh, p.edges, Needs::AREAS)?;
    let areas = measure.texel_areas();
    drop(measure);
    let field = NormalField::paired(&normals, &areas, p.size);
    drop(normals);
    Ok(Absorb {
        stats: FootprintStats::new(&field, p.edges),
        channel: p.channel,
        model: p.model,
    })
}
