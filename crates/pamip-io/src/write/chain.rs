//! A whole chain as one file: the one codec dispatch of every command, from stored levels to
//! the bytes of a KTX2 or DDS file.

use crate::color::ColorSpace;
use crate::encode::{basis_needs_ktx2, bc, etc1s, has_alpha, uastc, Codec, CodecOptions, Sampling};
use crate::error::{Error, Result};
use crate::image::Image;
use pamip_core::texture::{BitDepth, StoredFormat};

use super::{dds, encode_ktx2, ktx2_block, FileFormat};

/// An encoded chain: the file's bytes and what its texels are (`UASTC`, `BC7_SRGB`,
/// `R8G8B8A8_UNORM`, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct Encoded {
    pub bytes: Vec<u8>,
    pub format: &'static str,
}

/// Encodes a chain (stored values in `format` and `color`, level 0 first) as one `file`
/// (KTX2 or DDS) with `codec` (its `None`: uncompressed for KTX2, BC for DDS). Block-compressed
/// and Basis outputs take 8 bits per channel; the block format of BC follows `sampling`.
///
/// ```
/// use pamip_io::encode::{Codec, CodecOptions, Sampling};
/// use pamip_io::texture::{BitDepth, StoredFormat};
/// use pamip_io::write::{encode_chain, FileFormat};
/// use pamip_io::{ColorSpace, Image};
/// let chain = [Image::filled(4, 4, &[0.5]), Image::filled(2, 2, &[0.5]), Image::filled(1, 1, &[0.5])];
/// let format = StoredFormat { depth: BitDepth::U8, channels: 1 };
/// let codec = CodecOptions { codec: Some(Codec::Bc7), ..Default::default() };
/// let sampling = Sampling::Gltf { red_only: true };
/// let dds = encode_chain(&chain, format, ColorSpace::Linear, FileFormat::Dds, &codec, sampling);
/// assert_eq!(dds.unwrap().format, "BC4_UNORM");
/// ```
pub fn encode_chain(
    levels: &[Image],
    format: StoredFormat,
    color: ColorSpace,
    file: FileFormat,
    codec: &CodecOptions,
    sampling: Sampling,
) -> Result<Encoded> {
    let first = levels
        .first()
        .ok_or_else(|| Error::Internal("empty mip chain given to the encoder".into()))?;
    let (w, h) = (first.width, first.height);
    let srgb = color == ColorSpace::Srgb;
    let block = || sampling.block_format(format.channels, color);
    let settings = &codec.settings;
    let chosen = codec.codec.unwrap_or(match file {
        FileFormat::Dds => Codec::Bc7,
        _ => Codec::None,
    });
    let (bytes, name) = match (file, chosen) {
        (FileFormat::Png, _) => {
            return Err(Error::Internal(
                "a PNG holds one level: encode each level with write::encode_png".into(),
            ))
        }
        (FileFormat::Ktx2, Codec::None) => {
            let name = match format.depth {
                BitDepth::U8 if srgb => "R8G8B8A8_SRGB",
                BitDepth::U8 => "R8G8B8A8_UNORM",
                BitDepth::U16 => "R16G16B16A16_UNORM",
                BitDepth::F32 => "R32G32B32A32_SFLOAT",
            };
            (encode_ktx2(levels, format, color)?, name)
        }
        (FileFormat::Ktx2, Codec::Bc7) => {
            let f = block();
            let blocks = bc::compress_chain(levels, f);
            let kind = ktx2_block::BlockKind::Bc(f);
            (
                ktx2_block::encode_ktx2_blocks(kind, w, h, &blocks, None)?,
                f.name(),
            )
        }
        (FileFormat::Ktx2, Codec::Uastc) => {
            settings.check()?;
            let enc = uastc::encode(levels, color, &settings.uastc)?;
            let blocks: Vec<Vec<u8>> = enc.into_iter().map(|l| l.blocks).collect();
            let kind = ktx2_block::BlockKind::Uastc {
                color,
                alpha: has_alpha(levels),
            };
            let zstd = Some(settings.zstd_level);
            (
                ktx2_block::encode_ktx2_blocks(kind, w, h, &blocks, zstd)?,
                "UASTC",
            )
        }
        (FileFormat::Ktx2, Codec::Etc1s) => {
            settings.check()?;
            let chain = etc1s::encode(levels, color, &settings.etc1s)?;
            (ktx2_block::encode_ktx2_etc1s(&chain, color)?, "ETC1S")
        }
        (FileFormat::Dds, Codec::Bc7) => {
            let f = block();
            let blocks = bc::compress_chain(levels, f);
            (
                dds::encode_dds(dds::DdsFormat::Block(f), w, h, &blocks)?,
                f.name(),
            )
        }
        (FileFormat::Dds, Codec::None) => {
            let rgba = dds::rgba8_levels(levels);
            let name = if srgb {
                "R8G8B8A8_SRGB"
            } else {
                "R8G8B8A8_UNORM"
            };
            (
                dds::encode_dds(dds::DdsFormat::Rgba8 { srgb }, w, h, &rgba)?,
                name,
            )
        }
        (FileFormat::Dds, c @ (Codec::Uastc | Codec::Etc1s)) => return Err(basis_needs_ktx2(c)),
    };
    Ok(Encoded {
        bytes,
        format: name,
    })
}
