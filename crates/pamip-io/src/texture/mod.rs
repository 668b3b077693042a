//! Texture decoding (PNG, JPEG, OpenEXR) into the core's [`Texture`] (re-exported here with
//! the rest of `pamip_core::texture`, so `pamip::texture` is one module).

pub use pamip_core::texture::*;

pub mod load;
pub use load::load_texture;
