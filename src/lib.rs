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
//! The mathematics is in `DESIGN.md` of the project; comments cite its sections.

// The numerical kernels index several arrays by the same texel, tap or channel: index loops
// read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod asset;
pub mod batch;
pub mod chain;
pub mod channels;
pub mod color;
pub mod demo;
pub mod edge;
pub mod encode;
pub mod error;
pub mod eval;
pub mod gutter;
pub mod image;
pub mod limits;
pub mod measure;
pub mod mesh;
pub mod method;
pub mod pipeline;
pub mod render;
pub mod texture;
pub mod write;

pub use chain::MipChain;
pub use color::ColorSpace;
pub use edge::{EdgeMode, Edges};
pub use error::{Error, Result};
pub use image::Image;
pub use measure::SurfaceMeasure;
pub use mesh::{Mesh, Triangle};
pub use method::Method;
pub use texture::Texture;
