//! # pamip-core: the mathematics of parameterization-aware MIP-maps
//!
//! Mip chains for textures mapped onto triangle meshes through a UV atlas, computed over the
//! mesh's surface (Manson & Schaefer, *Parameterization-Aware MIP-Mapping*, EGSR 2012). This
//! crate has no file formats and no I/O: a [`Mesh`] and a level-0 [`Image`] in, a
//! [`MipChain`] out. Loaders, writers and encoders are in `pamip-io`, renderers and the
//! evaluation in `pamip-eval`; the `pamip` crate re-exports all three.
//!
//! Data flows one way, one module per stage:
//!
//! ```text
//! Mesh + Image  ->  measure::SurfaceMeasure  ->  method::Method  ->  chain::MipChain
//! ```
//!
//! The mathematics is in `docs/design.md` of the project; comments cite its sections.

// The numerical kernels index several arrays by the same texel, tap or channel: index loops
// read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod cancel;
pub mod chain;
pub mod channels;
pub mod color;
pub mod edge;
pub mod error;
pub mod fill;
pub mod gutter;
pub mod image;
pub mod measure;
pub mod mesh;
pub mod method;
pub mod names;
pub mod resample;
#[cfg(test)]
mod test_util;
pub mod texture;

pub use chain::MipChain;
pub use color::ColorSpace;
pub use edge::{EdgeMode, Edges};
pub use error::{Error, Result};
pub use image::Image;
pub use measure::SurfaceMeasure;
pub use mesh::{Mesh, Triangle};
pub use method::Method;
pub use texture::Texture;
