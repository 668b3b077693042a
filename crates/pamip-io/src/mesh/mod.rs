//! Mesh loaders: Wavefront OBJ and glTF 2.0 into the core's [`Mesh`] (re-exported here with
//! the rest of `pamip_core::mesh`, so `pamip::mesh` is one module).

pub use pamip_core::mesh::*;

pub mod gltf;
mod load;
pub mod obj;
pub use load::{load, LoadOptions};
