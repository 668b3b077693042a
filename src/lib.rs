//! # pamip: parameterization-aware MIP-maps
//!
//! Mip chains for textures mapped onto triangle meshes through a UV atlas, computed over the
//! mesh's surface (Manson & Schaefer, *Parameterization-Aware MIP-Mapping*, EGSR 2012).
//!
//! Data flows one way, one module per stage:
//!
//! ```text
//! mesh + texture  ->  measure::SurfaceMeasure  ->  method::Method  ->  chain::MipChain  ->  write
//! ```
//!
//! This crate is the public face of three (`crates/` of the repository), each depending only
//! on those before it:
//!
//! | crate | modules | depends on |
//! | --- | --- | --- |
//! | `pamip-core` | [`measure`], [`method`], [`resample`] -> [`fill`] -> [`gutter`], [`cancel`], [`chain`], [`channels`], [`specular`], [`image`], [`mesh`] and [`texture`] types, [`color`], [`edge`], [`error`] | rayon, glam, serde, thiserror |
//! | `pamip-io` | [`input`], [`uri`], [`limits`], [`mesh`] and [`texture`] loaders, [`encode`] -> [`write`](mod@write), [`pipeline`] (the one chain stage; `pipeline::roughness`, normal maps paired with roughness textures), [`asset`], [`batch`], [`arrays`], [`demo`] | pamip-core, image, gltf, tobj, ktx2, Basis Universal, intel_tex, zstd |
//! | `pamip-eval` | [`render`], [`eval`] | pamip-io, plotters, wgpu |
//!
//! The `pamip` binary (`src/main.rs`, `src/cli/`) only parses, reports progress and calls
//! these; [`alloc`] is its counting allocator (the peak heap of `pamip bench`). The mathematics is in `docs/design.md` of the project; comments cite its sections.

pub mod alloc;

pub use pamip_eval::{eval, render};
pub use pamip_io::{
    arrays, asset, batch, cancel, chain, channels, color, demo, edge, encode, error, fill, gutter,
    image, input, limits, measure, mesh, method, names, pipeline, resample, specular, texture, uri,
    write,
};
pub use pamip_io::{
    ColorSpace, EdgeMode, Edges, Error, Image, Mesh, Method, MipChain, Result, SurfaceMeasure,
    Texture, Triangle,
};
