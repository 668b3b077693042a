//! DDS output with the DX10 header extension (the form `texconv` writes and Direct3D 10+,
//! Vulkan and Metal importers read): every level of the chain, level 0 first, as BC4, BC5 or
//! BC7 blocks or as uncompressed `R8G8B8A8`.
//!
//! ```text
//! 0    "DDS "                                                              4 bytes
//! 4    DDS_HEADER: size 124, flags, height, width, linear size (or pitch), 0, mip count,
//!      11 x reserved, DDS_PIXELFORMAT (size 32, DDPF_FOURCC, "DX10"), caps, ...   124 bytes
//! 128  DDS_HEADER_DXT10: dxgiFormat, D3D10_RESOURCE_DIMENSION_TEXTURE2D, 0, 1, alpha mode
//! 148  level 0, level 1, ... (whole 4x4 blocks for the compressed formats)
//! ```

use std::path::Path;

use super::atomic_write;
use crate::encode::{to_rgba8, BlockFormat};
use crate::error::{Error, Result};
use crate::image::{level_count, level_size, Image};

pub const DXGI_FORMAT_R8G8B8A8_UNORM: u32 = 28;
pub const DXGI_FORMAT_R8G8B8A8_UNORM_SRGB: u32 = 29;
pub const DXGI_FORMAT_BC4_UNORM: u32 = 80;
pub const DXGI_FORMAT_BC5_UNORM: u32 = 83;
pub const DXGI_FORMAT_BC7_UNORM: u32 = 98;
pub const DXGI_FORMAT_BC7_UNORM_SRGB: u32 = 99;

const DDSD_CAPS: u32 = 0x1;
const DDSD_HEIGHT: u32 = 0x2;
const DDSD_WIDTH: u32 = 0x4;
const DDSD_PITCH: u32 = 0x8;
const DDSD_PIXELFORMAT: u32 = 0x1000;
const DDSD_MIPMAPCOUNT: u32 = 0x20000;
const DDSD_LINEARSIZE: u32 = 0x80000;
const DDPF_FOURCC: u32 = 0x4;
const DDSCAPS_COMPLEX: u32 = 0x8;
const DDSCAPS_TEXTURE: u32 = 0x1000;
const DDSCAPS_MIPMAP: u32 = 0x40_0000;
const D3D10_RESOURCE_DIMENSION_TEXTURE2D: u32 = 3;

/// What the texels of a DDS file are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DdsFormat {
    Block(BlockFormat),
    /// Uncompressed 8-bit RGBA; `srgb` selects `_UNORM_SRGB`.
    Rgba8 {
        srgb: bool,
    },
}

impl DdsFormat {
    pub fn dxgi_format(self) -> u32 {
        match self {
            DdsFormat::Block(BlockFormat::Bc4) => DXGI_FORMAT_BC4_UNORM,
            DdsFormat::Block(BlockFormat::Bc5) => DXGI_FORMAT_BC5_UNORM,
            DdsFormat::Block(BlockFormat::Bc7 { srgb: false }) => DXGI_FORMAT_BC7_UNORM,
            DdsFormat::Block(BlockFormat::Bc7 { srgb: true }) => DXGI_FORMAT_BC7_UNORM_SRGB,
            DdsFormat::Rgba8 { srgb: false } => DXGI_FORMAT_R8G8B8A8_UNORM,
            DdsFormat::Rgba8 { srgb: true } => DXGI_FORMAT_R8G8B8A8_UNORM_SRGB,
        }
    }

    /// Bytes of a `w x h` level.
    pub fn level_bytes(self, w: usize, h: usize) -> usize {
        match self {
            DdsFormat::Block(f) => f.level_bytes(w, h),
            DdsFormat::Rgba8 { .. } => w * h * 4,
        }
    }
}

/// Encodes a chain whose levels are already in `format` (`levels[l]`: the bytes of level `l` of
/// a `width x height` chain) as a DDS file in memory.
///
/// ```
/// use pamip_io::write::dds::{encode_dds, DdsFormat};
/// let levels = vec![vec![0u8; 2 * 2 * 4], vec![0u8; 4]];
/// let dds = encode_dds(DdsFormat::Rgba8 { srgb: true }, 2, 2, &levels).unwrap();
/// assert_eq!(&dds[..4], b"DDS ");
/// assert_eq!(dds.len(), 148 + 16 + 4);
/// ```
pub fn encode_dds(
    format: DdsFormat,
    width: usize,
    height: usize,
    levels: &[Vec<u8>],
) -> Result<Vec<u8>> {
    let n = levels.len();
    if n == 0 || width == 0 || height == 0 {
        return Err(Error::Internal("DDS output: empty mip chain".into()));
    }
    if n > level_count(width, height)
        || u32::try_from(width).is_err()
        || u32::try_from(height).is_err()
    {
        return Err(Error::Internal(format!(
            "DDS output: {n} levels of {width}x{height} do not form a mip chain"
        )));
    }
    for (l, d) in levels.iter().enumerate() {
        let (w, h) = level_size(width, height, l);
        if d.len() != format.level_bytes(w, h) {
            return Err(Error::Internal(format!(
                "DDS output: level {l} ({w}x{h}) has {} bytes, expected {}",
                d.len(),
                format.level_bytes(w, h)
            )));
        }
    }
    let total: usize = levels.iter().map(Vec::len).sum();
    let mut out = Vec::with_capacity(148 + total);
    let put = |out: &mut Vec<u8>, v: u32| out.extend_from_slice(&v.to_le_bytes());
    out.extend_from_slice(b"DDS ");
    let compressed = matches!(format, DdsFormat::Block(_));
    let mut flags = DDSD_CAPS | DDSD_HEIGHT | DDSD_WIDTH | DDSD_PIXELFORMAT | DDSD_MIPMAPCOUNT;
    flags |= if compressed {
        DDSD_LINEARSIZE
    } else {
        DDSD_PITCH
    };
    let pitch_or_linear = if compressed {
        levels[0].len()
    } else {
        width * 4
    };
    for v in [
        124,
        flags,
        height as u32,
        width as u32,
        pitch_or_linear as u32,
        0,
        n as u32,
    ] {
        put(&mut out, v);
    }
    for _ in 0..11 {
        put(&mut out, 0); // dwReserved1
    }
    // DDS_PIXELFORMAT: the DX10 header follows.
    for v in [32, DDPF_FOURCC, u32::from_le_bytes(*b"DX10"), 0, 0, 0, 0, 0] {
        put(&mut out, v);
    }
    let mut caps = DDSCAPS_TEXTURE;
    if n > 1 {
        caps |= DDSCAPS_COMPLEX | DDSCAPS_MIPMAP;
    }
    for v in [caps, 0, 0, 0, 0] {
        put(&mut out, v); // dwCaps, dwCaps2..4, dwReserved2
    }
    debug_assert_eq!(out.len(), 128);
    // DDS_HEADER_DXT10; miscFlags2 0: DDS_ALPHA_MODE_UNKNOWN (straight, as texconv writes).
    for v in [
        format.dxgi_format(),
        D3D10_RESOURCE_DIMENSION_TEXTURE2D,
        0,
        1,
        0,
    ] {
        put(&mut out, v);
    }
    for d in levels {
        out.extend_from_slice(d);
    }
    Ok(out)
}

/// Encodes the stored levels of a chain as uncompressed RGBA8 DDS level data.
pub fn rgba8_levels(levels: &[Image]) -> Vec<Vec<u8>> {
    levels.iter().map(to_rgba8).collect()
}

/// Encodes and writes a DDS file atomically (see [`encode_dds`]).
pub fn write_dds(
    path: &Path,
    format: DdsFormat,
    width: usize,
    height: usize,
    levels: &[Vec<u8>],
) -> Result<()> {
    let bytes = encode_dds(format, width, height, levels)?;
    atomic_write(path, &bytes)
}
