//! KTX 2.0 files of block-compressed chains: BC4, BC5, BC7 (`vkFormat` of the block format,
//! no supercompression) and Basis Universal UASTC (`VK_FORMAT_UNDEFINED`, colour model
//! `KHR_DF_MODEL_UASTC`, zstd supercompression), the form `KHR_texture_basisu` requires.
//!
//! The layout is that of [`super::ktx2`]: header, level index, one Basic data format
//! descriptor, `KTXwriter`, then the levels from the smallest to level 0. Level data is aligned
//! to the block size without supercompression and not at all with it (KTX 2.0 section 3.9.7).

use std::path::Path;

use super::atomic_write;
use super::ktx2::{container, Header};
use crate::color::ColorSpace;
use crate::encode::BlockFormat;
use crate::error::{Error, Result};
use crate::image::{level_count, level_size};

pub const VK_FORMAT_UNDEFINED: u32 = 0;
pub const VK_FORMAT_BC4_UNORM_BLOCK: u32 = 139;
pub const VK_FORMAT_BC5_UNORM_BLOCK: u32 = 141;
pub const VK_FORMAT_BC7_UNORM_BLOCK: u32 = 145;
pub const VK_FORMAT_BC7_SRGB_BLOCK: u32 = 146;

/// `supercompressionScheme` values (KTX 2.0 section 3.1.6).
pub const SUPERCOMPRESSION_NONE: u32 = 0;
pub const SUPERCOMPRESSION_ZSTD: u32 = 2;

const KHR_DF_MODEL_BC4: u8 = 131;
const KHR_DF_MODEL_BC5: u8 = 132;
const KHR_DF_MODEL_BC7: u8 = 134;
const KHR_DF_MODEL_UASTC: u8 = 166;
/// UASTC channel ids (Khronos Data Format 1.3, section 5.6.16).
const UASTC_RGB: u8 = 0;
const UASTC_RGBA: u8 = 3;

/// What the blocks of a compressed chain are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BlockKind {
    /// BC4/BC5/BC7; the sRGB flag of BC7 says how its texels are encoded.
    Bc(BlockFormat),
    /// UASTC 4x4, in colour space `color`; `alpha`: whether the blocks carry alpha.
    Uastc { color: ColorSpace, alpha: bool },
}

impl BlockKind {
    pub fn vk_format(self) -> u32 {
        match self {
            BlockKind::Bc(BlockFormat::Bc4) => VK_FORMAT_BC4_UNORM_BLOCK,
            BlockKind::Bc(BlockFormat::Bc5) => VK_FORMAT_BC5_UNORM_BLOCK,
            BlockKind::Bc(BlockFormat::Bc7 { srgb: false }) => VK_FORMAT_BC7_UNORM_BLOCK,
            BlockKind::Bc(BlockFormat::Bc7 { srgb: true }) => VK_FORMAT_BC7_SRGB_BLOCK,
            BlockKind::Uastc { .. } => VK_FORMAT_UNDEFINED,
        }
    }

    fn block_bytes(self) -> usize {
        match self {
            BlockKind::Bc(f) => f.block_bytes(),
            BlockKind::Uastc { .. } => 16,
        }
    }

    fn srgb(self) -> bool {
        match self {
            BlockKind::Bc(BlockFormat::Bc7 { srgb }) => srgb,
            BlockKind::Bc(_) => false,
            BlockKind::Uastc { color, .. } => color == ColorSpace::Srgb,
        }
    }

    /// `(colorModel, [(bitOffset, bitLength - 1, channelType)])` of the DFD.
    fn model(self) -> (u8, Vec<(u16, u8, u8)>) {
        match self {
            BlockKind::Bc(BlockFormat::Bc4) => (KHR_DF_MODEL_BC4, vec![(0, 63, 0)]),
            BlockKind::Bc(BlockFormat::Bc5) => (KHR_DF_MODEL_BC5, vec![(0, 63, 0), (64, 63, 1)]),
            BlockKind::Bc(BlockFormat::Bc7 { .. }) => (KHR_DF_MODEL_BC7, vec![(0, 127, 0)]),
            BlockKind::Uastc { alpha, .. } => (
                KHR_DF_MODEL_UASTC,
                vec![(0, 127, if alpha { UASTC_RGBA } else { UASTC_RGB })],
            ),
        }
    }
}

/// Encodes a block-compressed chain as KTX2. `levels[l]` holds the blocks of level `l` of a
/// `width x height` chain (level sizes by the GPU rule); `zstd`: the zstd level to
/// supercompress every level with (`None`: no supercompression).
///
/// ```
/// use pamip_io::encode::{bc, BlockFormat};
/// use pamip_io::write::ktx2_block::{encode_ktx2_blocks, BlockKind};
/// use pamip_io::Image;
/// let chain = [Image::filled(4, 4, &[0.2]), Image::filled(2, 2, &[0.4]), Image::filled(1, 1, &[0.6])];
/// let blocks: Vec<Vec<u8>> = chain.iter().map(|l| bc::compress(l, BlockFormat::Bc4)).collect();
/// let file = encode_ktx2_blocks(BlockKind::Bc(BlockFormat::Bc4), 4, 4, &blocks, None).unwrap();
/// let reader = ktx2::Reader::new(&file[..]).unwrap();
/// assert_eq!(reader.header().level_count, 3);
/// assert_eq!(reader.header().format, Some(ktx2::Format::BC4_UNORM_BLOCK));
/// ```
pub fn encode_ktx2_blocks(
    kind: BlockKind,
    width: usize,
    height: usize,
    levels: &[Vec<u8>],
    zstd: Option<i32>,
) -> Result<Vec<u8>> {
    let n = levels.len();
    if n == 0 || width == 0 || height == 0 {
        return Err(Error::Internal("KTX2 output: empty mip chain".into()));
    }
    if n > level_count(width, height) {
        return Err(Error::Internal(format!(
            "KTX2 output: {n} levels given, but a {width}x{height} chain has at most {}",
            level_count(width, height)
        )));
    }
    if u32::try_from(width).is_err() || u32::try_from(height).is_err() {
        return Err(Error::Internal(format!(
            "KTX2 output: {width}x{height} is too large"
        )));
    }
    for (l, data) in levels.iter().enumerate() {
        let (w, h) = level_size(width, height, l);
        let want = w.div_ceil(4) * h.div_ceil(4) * kind.block_bytes();
        if data.len() != want {
            return Err(Error::Internal(format!(
                "KTX2 output: level {l} ({w}x{h}) has {} bytes of blocks, expected {want}",
                data.len()
            )));
        }
    }
    let stored: Vec<std::borrow::Cow<[u8]>> = match zstd {
        None => levels.iter().map(|d| d.as_slice().into()).collect(),
        Some(z) => {
            use rayon::prelude::*;
            levels
                .par_iter()
                .map(|d| zstd::bulk::compress(d, z).map(Into::into))
                .collect::<std::io::Result<_>>()
                .map_err(|e| Error::encode("KTX2 output", format!("zstd failed: {e}")))?
        }
    };
    let scheme = if zstd.is_some() {
        SUPERCOMPRESSION_ZSTD
    } else {
        SUPERCOMPRESSION_NONE
    };
    let align = if zstd.is_some() {
        1
    } else {
        kind.block_bytes()
    };

    let header = Header {
        vk_format: kind.vk_format(),
        type_size: 1, // 1 for block-compressed formats
        width: width as u32,
        height: height as u32,
        supercompression: scheme,
    };
    let lens: Vec<(usize, usize)> = stored
        .iter()
        .zip(levels)
        .map(|(s, l)| (s.len(), l.len()))
        .collect();
    Ok(container(header, &dfd(kind), align, &lens, |out, l| {
        out.extend_from_slice(&stored[l])
    }))
}

/// `supercompressionScheme` BasisLZ (ETC1S; KTX 2.0 section 3.1.6).
pub const SUPERCOMPRESSION_BASISLZ: u32 = 1;
const KHR_DF_MODEL_ETC1S: u8 = 163;
/// ETC1S channel ids (Khronos Data Format 1.3, section 5.6.15): RGB, and alpha in AAA.
const ETC1S_RGB: u8 = 0;
const ETC1S_AAA: u8 = 15;

/// Encodes an ETC1S chain as KTX2 (the form `KHR_texture_basisu` requires): `VK_FORMAT_UNDEFINED`,
/// BasisLZ supercompression with the chain's global data, colour model `KHR_DF_MODEL_ETC1S`
/// with an RGB sample and, with alpha, an AAA one; sRGB transfer when `color` is sRGB. Level data
/// is not aligned (supercompressed).
pub fn encode_ktx2_etc1s(
    chain: &crate::encode::etc1s::Etc1sChain,
    color: ColorSpace,
) -> Result<Vec<u8>> {
    let n = chain.levels();
    if n == 0 || n > level_count(chain.width, chain.height) {
        return Err(Error::Internal(format!(
            "KTX2 output: {n} ETC1S levels for a {}x{} chain",
            chain.width, chain.height
        )));
    }
    let data: Vec<Vec<u8>> = (0..n).map(|l| chain.level_data(l)).collect();
    let header = Header {
        vk_format: VK_FORMAT_UNDEFINED,
        type_size: 1,
        width: chain.width as u32,
        height: chain.height as u32,
        supercompression: SUPERCOMPRESSION_BASISLZ,
    };
    let mut samples = vec![(0u16, 63u8, ETC1S_RGB)];
    if chain.alpha {
        samples.push((64, 63, ETC1S_AAA));
    }
    let dfd = dfd_of(KHR_DF_MODEL_ETC1S, 0, color == ColorSpace::Srgb, &samples);
    // BasisLZ levels record no uncompressed length (KTX 2.0 section 3.9.7).
    let lens: Vec<(usize, usize)> = data.iter().map(|d| (d.len(), 0)).collect();
    Ok(super::ktx2::container_with_sgd(
        header,
        &dfd,
        &chain.global_data(),
        1,
        &lens,
        |out, l| out.extend_from_slice(&data[l]),
    ))
}

/// Encodes and writes atomically (see [`encode_ktx2_blocks`]).
pub fn write_ktx2_blocks(
    path: &Path,
    kind: BlockKind,
    width: usize,
    height: usize,
    levels: &[Vec<u8>],
    zstd: Option<i32>,
) -> Result<()> {
    let bytes = encode_ktx2_blocks(kind, width, height, levels, zstd)?;
    atomic_write(path, &bytes)
}

/// The Basic DFD of a block format (Khronos Data Format Specification 1.3, section 5.6):
/// 4x4 texel blocks, BT.709 primaries, sRGB or linear transfer, straight alpha.
fn dfd(kind: BlockKind) -> Vec<u8> {
    let (model, samples) = kind.model();
    dfd_of(model, kind.block_bytes() as u8, kind.srgb(), &samples)
}

/// The Basic DFD of a 4x4 block colour model with `bytes_plane0` bytes per block (0 for
/// BasisLZ) and `samples` as `(bitOffset, bitLength - 1, channelType)`.
fn dfd_of(model: u8, bytes_plane0: u8, srgb: bool, samples: &[(u16, u8, u8)]) -> Vec<u8> {
    let block_len = 24 + 16 * samples.len();
    let mut out = Vec::with_capacity(4 + block_len);
    out.extend_from_slice(&((4 + block_len) as u32).to_le_bytes()); // dfdTotalSize
    out.extend_from_slice(&0u32.to_le_bytes()); // vendorId 0, descriptorType 0
    out.extend_from_slice(&2u16.to_le_bytes()); // versionNumber
    out.extend_from_slice(&(block_len as u16).to_le_bytes());
    let transfer = if srgb { 2 } else { 1 };
    out.extend_from_slice(&[model, 1, transfer, 0]);
    out.extend_from_slice(&[3, 3, 0, 0]); // texelBlockDimension: 4x4x1x1, stored minus one
    out.extend_from_slice(&[bytes_plane0, 0, 0, 0, 0, 0, 0, 0]);
    for &(offset, len, channel) in samples {
        out.extend_from_slice(&offset.to_le_bytes());
        out.push(len);
        out.push(channel);
        out.extend_from_slice(&[0; 4]); // samplePosition
        out.extend_from_slice(&0u32.to_le_bytes()); // sampleLower
        out.extend_from_slice(&u32::MAX.to_le_bytes()); // sampleUpper
    }
    out
}

/// The KTX2 file (as [`encode_ktx2_etc1s`] writes it) of an ETC1S
/// `.basis` file that holds a chain: its levels as one image's mip levels, or (`basisu
/// -tex_array` of one file per level) as images `0..n`. What the comparison with the Basis
/// Universal CLI measures basisu's ETC1S output with.
pub fn ktx2_of_basis_file(basis_file: &[u8], srgb: bool) -> Result<Vec<u8>> {
    let chain = crate::encode::etc1s::Etc1sChain::from_basis_file(basis_file)?;
    let color = if srgb {
        ColorSpace::Srgb
    } else {
        ColorSpace::Linear
    };
    encode_ktx2_etc1s(&chain, color)
}
