//! # pamip-eval: how good a mip chain is, as the viewer sees it
//!
//! The renderers (a software rasterizer with the GPU's sampling rules and an exact UV
//! Jacobian; a `wgpu` one with the adapter's own sampler), the supersampled truth, and
//! `pamip eval`'s protocol and report (docs/design.md section 7).
//!
//! The core's and pamip-io's modules are re-exported at this crate's root, so `crate::measure`
//! and `pamip::measure` name the same thing.

#![allow(clippy::needless_range_loop)]

pub use pamip_io::{
    asset, batch, chain, channels, color, demo, edge, encode, error, fill, gutter, image, input,
    limits, measure, mesh, method, pipeline, resample, specular, texture, uri, write,
};
pub use pamip_io::{
    ColorSpace, EdgeMode, Edges, Error, Image, Mesh, Method, MipChain, Result, SurfaceMeasure,
    Texture, Triangle,
};

pub mod eval;
pub mod render;
