//! KTX 2.0 output (Khronos KTX File Format Specification 2.0): a whole mip chain in one file.
//!
//! Layout, every offset from the start of the file:
//!
//! ```text
//! 0     identifier (12 bytes) + header (9 x u32) + index (4 x u32, 2 x u64)      80 bytes
//! 80    level index, level 0 first: {byteOffset, byteLength, uncompressedByteLength} u64
//! ..    data format descriptor: dfdTotalSize u32 + one Basic block (24 + 4 x 16 bytes)
//! ..    key/value data: KTXwriter = "pamip <version>"  (length u32, key NUL value NUL, pad 4)
//! ..    level data, smallest level first, each start aligned to lcm(texel size, 4)
//! ```
//!
//! Texels are always RGBA (grey is replicated to RGB; alpha is 1 where the input has none):
//!
//! | stored | vkFormat                                         | typeSize | texel |
//! | ------ | ------------------------------------------------ | -------- | ----- |
//! | U8     | `R8G8B8A8_SRGB` (43) / `R8G8B8A8_UNORM` (37)     | 1        | 4 B   |
//! | U16    | `R16G16B16A16_UNORM` (91)                        | 2        | 8 B   |
//! | F32    | `R32G32B32A32_SFLOAT` (109)                      | 4        | 16 B  |
//!
//! The DFD's transfer function is sRGB when `color` is [`ColorSpace::Srgb`], else linear. For
//! 16-bit and float data, which have no `_SRGB` vkFormat, an sRGB transfer in the DFD is how
//! KTX 2.0 says that the stored values are sRGB-encoded (the application decodes them); alpha
//! is always marked linear. No supercompression, no supercompression global data.

use std::path::Path;

use super::{atomic_write, check_level, quantize_u16, quantize_u8};
use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::{level_count, level_size, Image};
use pamip_core::texture::{BitDepth, StoredFormat};

/// The 12-byte KTX 2.0 file identifier `«KTX 20»\r\n\x1A\n`.
pub const IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

pub const VK_FORMAT_R8G8B8A8_UNORM: u32 = 37;
pub const VK_FORMAT_R8G8B8A8_SRGB: u32 = 43;
pub const VK_FORMAT_R16G16B16A16_UNORM: u32 = 91;
pub const VK_FORMAT_R32G32B32A32_SFLOAT: u32 = 109;

const HEADER_LEN: usize = 80;
const LEVEL_INDEX_ENTRY_LEN: usize = 24;
/// Basic DFD block: 8-byte block header, 16 bytes of fixed fields, 16 bytes per sample.
const DFD_BLOCK_LEN: usize = 8 + 16 + 4 * 16;
/// `dfdTotalSize` field plus the one block.
const DFD_LEN: usize = 4 + DFD_BLOCK_LEN;

const KHR_DF_MODEL_RGBSDA: u8 = 1;
const KHR_DF_PRIMARIES_BT709: u8 = 1;
const KHR_DF_TRANSFER_LINEAR: u8 = 1;
const KHR_DF_TRANSFER_SRGB: u8 = 2;
const KHR_DF_VERSION: u16 = 2;
/// Sample qualifiers, in the high nibble of the channel byte.
const QUALIFIER_LINEAR: u8 = 0x10;
const QUALIFIER_SIGNED: u8 = 0x40;
const QUALIFIER_FLOAT: u8 = 0x80;
/// RGBSDA channel ids of R, G, B and A.
const CHANNEL_IDS: [u8; 4] = [0, 1, 2, 15];

/// The vkFormat pamip writes for `depth` in colour space `color`.
pub fn vk_format(depth: BitDepth, color: ColorSpace) -> u32 {
    match (depth, color) {
        (BitDepth::U8, ColorSpace::Srgb) => VK_FORMAT_R8G8B8A8_SRGB,
        (BitDepth::U8, ColorSpace::Linear) => VK_FORMAT_R8G8B8A8_UNORM,
        (BitDepth::U16, _) => VK_FORMAT_R16G16B16A16_UNORM,
        (BitDepth::F32, _) => VK_FORMAT_R32G32B32A32_SFLOAT,
    }
}

/// Bytes per component (the header's `typeSize`).
fn type_size(depth: BitDepth) -> usize {
    match depth {
        BitDepth::U8 => 1,
        BitDepth::U16 => 2,
        BitDepth::F32 => 4,
    }
}

/// Encodes a mip chain (level 0 first, stored values) as a KTX2 file in memory.
///
/// `levels[l]` must be `max(1, w >> l) x max(1, h >> l)` for the `w x h` of level 0, with at
/// most the levels of a full chain (down to `1 x 1`); a partial chain is allowed. Every level
/// has `format.channels` channels.
pub fn encode_ktx2(levels: &[Image], format: StoredFormat, color: ColorSpace) -> Result<Vec<u8>> {
    check_chain(levels, format)?;
    let ts = type_size(format.depth);
    let texel = 4 * ts;
    let mut dfd = Vec::with_capacity(DFD_LEN);
    write_dfd(&mut dfd, format.depth, color);
    debug_assert_eq!(dfd.len(), DFD_LEN);
    let header = Header {
        vk_format: vk_format(format.depth, color),
        type_size: ts as u32,
        width: levels[0].width as u32,
        height: levels[0].height as u32,
        supercompression: 0,
    };
    // No supercompression: uncompressedByteLength = byteLength.
    let lens: Vec<(usize, usize)> = levels
        .iter()
        .map(|l| (l.texels() * texel, l.texels() * texel))
        .collect();
    Ok(container(header, &dfd, lcm(texel, 4), &lens, |out, l| {
        write_texels(out, &levels[l], format.depth)
    }))
}

/// The header fields that differ between pamip's KTX2 files.
pub(crate) struct Header {
    pub vk_format: u32,
    pub type_size: u32,
    pub width: u32,
    pub height: u32,
    pub supercompression: u32,
}

/// A KTX2 file laid out as the module docs say: `header`, the level index, `dfd`, the
/// key/value data, then the levels from the smallest to level 0, each starting at a multiple
/// of `align` (mipPadding zeros before it). Level `l` has `lens[l] = (byteLength,
/// uncompressedByteLength)`; `write(out, l)` appends its `byteLength` bytes.
pub(crate) fn container(
    header: Header,
    dfd: &[u8],
    align: usize,
    lens: &[(usize, usize)],
    write: impl FnMut(&mut Vec<u8>, usize),
) -> Vec<u8> {
    container_with_sgd(header, dfd, &[], align, lens, write)
}

/// [`container`] with supercompression global data `sgd` (BasisLZ's codebooks and tables)
/// after the key/value data, 8-byte aligned (KTX 2.0 section 3.10).
pub(crate) fn container_with_sgd(
    header: Header,
    dfd: &[u8],
    sgd: &[u8],
    align: usize,
    lens: &[(usize, usize)],
    mut write: impl FnMut(&mut Vec<u8>, usize),
) -> Vec<u8> {
    let n = lens.len();
    let dfd_offset = HEADER_LEN + n * LEVEL_INDEX_ENTRY_LEN;
    let kvd_offset = dfd_offset + dfd.len();
    let kvd = key_value_data();
    let sgd_offset = if sgd.is_empty() {
        0
    } else {
        (kvd_offset + kvd.len()).next_multiple_of(8)
    };
    let data_start = if sgd.is_empty() {
        kvd_offset + kvd.len()
    } else {
        sgd_offset + sgd.len()
    };

    // Level data from the smallest level (n - 1) to level 0.
    let mut offsets = vec![0usize; n];
    let mut end = data_start;
    for l in (0..n).rev() {
        let start = end.next_multiple_of(align);
        offsets[l] = start;
        end = start + lens[l].0;
    }

    let mut out = Vec::with_capacity(end);
    out.extend_from_slice(&IDENTIFIER);
    for v in [
        header.vk_format,
        header.type_size,
        header.width,
        header.height,
        0, // pixelDepth
        0, // layerCount
        1, // faceCount
        n as u32,
        header.supercompression,
        dfd_offset as u32,
        dfd.len() as u32,
        kvd_offset as u32,
        kvd.len() as u32,
    ] {
        put_u32(&mut out, v);
    }
    put_u64(&mut out, sgd_offset as u64);
    put_u64(&mut out, sgd.len() as u64);
    debug_assert_eq!(out.len(), HEADER_LEN);

    for (&offset, &(len, uncompressed)) in offsets.iter().zip(lens) {
        put_u64(&mut out, offset as u64);
        put_u64(&mut out, len as u64);
        put_u64(&mut out, uncompressed as u64);
    }
    debug_assert_eq!(out.len(), dfd_offset);
    out.extend_from_slice(dfd);
    debug_assert_eq!(out.len(), kvd_offset);
    out.extend_from_slice(&kvd);
    if !sgd.is_empty() {
        out.resize(sgd_offset, 0);
        out.extend_from_slice(sgd);
    }

    for l in (0..n).rev() {
        out.resize(offsets[l], 0); // mipPadding
        write(&mut out, l);
    }
    debug_assert_eq!(out.len(), end);
    out
}

/// Encodes the chain and writes it to `path` atomically.
pub fn write_ktx2(
    path: &Path,
    levels: &[Image],
    format: StoredFormat,
    color: ColorSpace,
) -> Result<()> {
    let bytes = encode_ktx2(levels, format, color)?;
    atomic_write(path, &bytes)
}

fn check_chain(levels: &[Image], format: StoredFormat) -> Result<()> {
    let first = levels
        .first()
        .ok_or_else(|| Error::Internal("KTX2 output: empty mip chain".into()))?;
    check_level(first, format, "KTX2 output, level 0")?;
    let (w, h) = (first.width, first.height);
    let full = level_count(w, h);
    if levels.len() > full {
        return Err(Error::Internal(format!(
            "KTX2 output: {} levels given, but a {w}x{h} chain has at most {full}",
            levels.len()
        )));
    }
    for (l, level) in levels.iter().enumerate().skip(1) {
        check_level(level, format, &format!("KTX2 output, level {l}"))?;
        let (wl, hl) = level_size(w, h, l);
        if (level.width, level.height) != (wl, hl) {
            return Err(Error::Internal(format!(
                "KTX2 output: level {l} is {}x{}, expected {wl}x{hl} for a {w}x{h} chain",
                level.width, level.height
            )));
        }
    }
    Ok(())
}

/// The Basic Data Format Descriptor (Khronos Data Format Specification 1.3) of the RGBA format.
fn write_dfd(out: &mut Vec<u8>, depth: BitDepth, color: ColorSpace) {
    let ts = type_size(depth);
    let bits = 8 * ts as u32;
    put_u32(out, DFD_LEN as u32); // dfdTotalSize
    put_u32(out, 0); // vendorId 0 (Khronos) | descriptorType 0 (basic) << 17
    put_u16(out, KHR_DF_VERSION);
    put_u16(out, DFD_BLOCK_LEN as u16);
    let transfer = match color {
        ColorSpace::Srgb => KHR_DF_TRANSFER_SRGB,
        ColorSpace::Linear => KHR_DF_TRANSFER_LINEAR,
    };
    out.extend_from_slice(&[KHR_DF_MODEL_RGBSDA, KHR_DF_PRIMARIES_BT709, transfer, 0]);
    out.extend_from_slice(&[0; 4]); // texelBlockDimension 0..3: 1x1x1x1, stored minus one
    out.extend_from_slice(&[4 * ts as u8, 0, 0, 0, 0, 0, 0, 0]); // bytesPlane0..7
    for (i, &channel) in CHANNEL_IDS.iter().enumerate() {
        let mut qualifiers = 0;
        let (lower, upper) = match depth {
            BitDepth::F32 => {
                qualifiers |= QUALIFIER_FLOAT | QUALIFIER_SIGNED;
                ((-1.0f32).to_bits(), 1.0f32.to_bits())
            }
            _ => (0, (1u32 << bits) - 1),
        };
        if channel == 15 && transfer == KHR_DF_TRANSFER_SRGB {
            qualifiers |= QUALIFIER_LINEAR;
        }
        put_u16(out, (i as u32 * bits) as u16); // bitOffset
        out.push((bits - 1) as u8); // bitLength - 1
        out.push(channel | qualifiers);
        out.extend_from_slice(&[0; 4]); // samplePosition0..3
        put_u32(out, lower);
        put_u32(out, upper);
    }
}

/// `KTXwriter` = "pamip <version>", NUL-terminated, padded to a multiple of 4.
fn key_value_data() -> Vec<u8> {
    let mut kv = b"KTXwriter\0".to_vec();
    kv.extend_from_slice(concat!("pamip ", env!("CARGO_PKG_VERSION")).as_bytes());
    kv.push(0);
    let mut out = Vec::with_capacity(kv.len() + 8);
    put_u32(&mut out, kv.len() as u32);
    out.extend_from_slice(&kv);
    out.resize(out.len().next_multiple_of(4), 0);
    out
}

fn write_texels(out: &mut Vec<u8>, level: &Image, depth: BitDepth) {
    for t in level.data.chunks_exact(level.channels) {
        let rgba = match *t {
            [g] => [g, g, g, 1.0],
            [g, a] => [g, g, g, a],
            [r, g, b] => [r, g, b, 1.0],
            [r, g, b, a] => [r, g, b, a],
            _ => unreachable!("channel count checked"),
        };
        for x in rgba {
            match depth {
                BitDepth::U8 => out.push(quantize_u8(x)),
                BitDepth::U16 => put_u16(out, quantize_u16(x)),
                BitDepth::F32 => put_u32(out, x.to_bits()),
            }
        }
    }
}

fn lcm(a: usize, b: usize) -> usize {
    fn gcd(a: usize, b: usize) -> usize {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    a / gcd(a, b) * b
}

fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}
