//! # pamip-io: pamip's inputs and outputs
//!
//! Everything that touches files: the mesh and texture loaders, the limits every input is
//! checked against, the writers (PNG, KTX2, DDS) and GPU encoders (BC4/5/7, Basis UASTC),
//! the one output stage ([`write::OutputPlan`]), the glTF asset pipeline and batches, and
//! [`pipeline`], the path from files to files that every command takes.
//!
//! The core's modules are re-exported at this crate's root, so `crate::measure` and
//! `pamip::measure` name the same thing.

#![allow(clippy::needless_range_loop)]

pub use pamip_core::{
    cancel, chain, channels, color, edge, error, fill, gutter, image, measure, method, names,
    resample, specular,
};
pub use pamip_core::{
    ColorSpace, EdgeMode, Edges, Error, Image, Method, MipChain, Result, SurfaceMeasure, Texture,
};
pub use pamip_core::{Mesh, Triangle};

pub mod arrays;
pub mod asset;
pub mod batch;
pub mod demo;
pub mod encode;
pub mod input;
pub mod limits;
pub mod mesh;
pub mod pipeline;
pub mod texture;
pub mod uri;
pub mod write;
