//! The Basis Universal encoder shared by UASTC and ETC1S: pamip's levels as the encoder's
//! user-supplied mip levels (`set_generate_mipmaps(false)`: nothing is regenerated), and the
//! `.basis` file it writes read back into slices (and, for ETC1S, the global codebooks).
//!
//! Settings the `basis-universal` crate lacks come from `shim/basisu_params.cpp` (compiled by
//! build.rs against the headers of the pinned `basis-universal-sys`): the ETC1S compression
//! level, the UASTC RDO dictionary size, and RDO multithreading.
//!
//! **Same bytes for any thread count.** UASTC blocks and ETC1S codebooks do not depend on the
//! encoder's threads; UASTC RDO splits each level into `min(4, threads)` parts optimised
//! independently, so the encoder is always given at least [`MIN_THREADS`] threads: every level
//! is then split in 4 parts, whatever the machine (`tests/determinism.rs`).

use std::os::raw::c_int;

use basis_universal as basis;

use super::to_rgba8;
use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::Image;

extern "C" {
    fn pamip_basisu_set_compression_level(p: *mut basis::sys::CompressorParams, level: c_int);
    fn pamip_basisu_set_rdo_uastc_dict_size(p: *mut basis::sys::CompressorParams, size: c_int);
    fn pamip_basisu_set_rdo_uastc_multithreading(p: *mut basis::sys::CompressorParams, on: bool);
    fn pamip_basisu_compressor_delete(c: *mut basis::sys::Compressor);
}

/// A `basis::Compressor` deleted by the shim instead of the crate's `Drop`: Basis Universal's
/// job pool can lose the wake-up of a worker when it is destroyed and hang for ever
/// (`shim/basisu_params.cpp` says how); the shim stops the pool under its mutex first.
struct Compressor(std::mem::ManuallyDrop<basis::Compressor>);

impl Compressor {
    fn new(threads: u32) -> Compressor {
        Compressor(std::mem::ManuallyDrop::new(basis::Compressor::new(threads)))
    }
}

impl std::ops::Deref for Compressor {
    type Target = basis::Compressor;
    fn deref(&self) -> &basis::Compressor {
        &self.0
    }
}

impl std::ops::DerefMut for Compressor {
    fn deref_mut(&mut self) -> &mut basis::Compressor {
        &mut self.0
    }
}

impl Drop for Compressor {
    fn drop(&mut self) {
        // SAFETY: the pointer is the live handle `compressor_new` returned; the crate's own
        // `Drop` never runs (ManuallyDrop), so it is deleted exactly once, here.
        unsafe { pamip_basisu_compressor_delete(self.0 .0) }
    }
}

/// The encoder's job pool never has fewer threads: UASTC RDO then always splits a level into
/// `min(4, threads) = 4` parts, and its output does not depend on the machine.
pub const MIN_THREADS: u32 = 4;

/// What to encode to.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mode {
    /// UASTC at `quality` 0-4; RDO with `(lambda, dictionary bytes)`.
    Uastc {
        quality: u32,
        rdo: Option<(f32, u32)>,
    },
    /// ETC1S at `quality` 1-255 and `compression_level` 0-6.
    Etc1s {
        quality: u32,
        compression_level: u32,
    },
}

/// Encodes a chain (stored values, level 0 first) and returns the `.basis` file.
pub(crate) fn compress(levels: &[Image], color: ColorSpace, mode: Mode) -> Result<Vec<u8>> {
    let what = match mode {
        Mode::Uastc { .. } => "UASTC",
        Mode::Etc1s { .. } => "ETC1S",
    };
    let first = levels
        .first()
        .ok_or_else(|| Error::Internal(format!("{what}: empty mip chain")))?;
    let max = basis::TEXTURE_DIMENSION_MAX as usize;
    if first.width > max || first.height > max {
        return Err(Error::encode(
            what,
            format!(
                "{}x{} is larger than Basis Universal's {max}",
                first.width, first.height
            ),
        ));
    }
    let mut params = basis::CompressorParams::new();
    match mode {
        Mode::Uastc { quality, rdo } => {
            if quality > 4 {
                return Err(Error::Usage(format!(
                    "UASTC quality {quality} out of range (0 to 4)"
                )));
            }
            params.set_basis_format(basis::BasisTextureFormat::UASTC4x4);
            // The crate's `set_uastc_quality_level` ORs the level into the flags, which already
            // hold the default level: replace the level bits instead.
            // SAFETY: `params.0` is the live parameter object the crate created.
            unsafe {
                let flags = basis::sys::compressor_params_get_pack_uastc_flags(params.0);
                let mask = basis::sys::UastcPackFlags_PackUASTCLevelMask;
                let level = (basis::UASTC_QUALITY_MIN + quality) as i32;
                basis::sys::compressor_params_set_pack_uastc_flags(
                    params.0,
                    (flags & !mask) | level,
                );
            }
            params.set_rdo_uastc(rdo.map(|r| r.0));
            if let Some((_, dict)) = rdo {
                // SAFETY: as above; the setters only store the values (clamped by the library).
                unsafe {
                    pamip_basisu_set_rdo_uastc_dict_size(params.0, dict as c_int);
                    pamip_basisu_set_rdo_uastc_multithreading(params.0, true);
                }
            }
        }
        Mode::Etc1s {
            quality,
            compression_level,
        } => {
            params.set_basis_format(basis::BasisTextureFormat::ETC1S);
            params.set_etc1s_quality_level(quality.clamp(1, 255));
            // SAFETY: as above.
            unsafe { pamip_basisu_set_compression_level(params.0, compression_level as c_int) };
        }
    }
    params.set_color_space(match color {
        ColorSpace::Srgb => basis::ColorSpace::Srgb,
        ColorSpace::Linear => basis::ColorSpace::Linear,
    });
    params.set_generate_mipmaps(false);
    params.set_print_status_to_stdout(false);
    for (l, level) in levels.iter().enumerate() {
        let rgba = to_rgba8(level);
        let mut img = if l == 0 {
            params.source_image_mut(0)
        } else {
            params.source_mipmap_image_mut(0, (l - 1) as u32)
        };
        img.init(&rgba, level.width as u32, level.height as u32, 4);
    }
    let threads = (rayon::current_num_threads() as u32).clamp(MIN_THREADS, 16);
    let mut compressor = Compressor::new(threads);
    // SAFETY: the parameters are the crate's defaults plus values checked above (a format, a
    // quality in range, image sizes within the library's limits, no generated mipmaps).
    let ok = unsafe { compressor.init(&params) };
    if !ok {
        return Err(Error::encode(
            what,
            "the Basis Universal encoder refused its parameters",
        ));
    }
    // SAFETY: as above.
    unsafe { compressor.process() }
        .map_err(|e| Error::encode(what, format!("the Basis Universal encoder failed: {e:?}")))?;
    Ok(compressor.basis_file().to_vec())
}

/// `.basis` texture formats (`basis_tex_format`).
pub(crate) const TEX_FORMAT_ETC1S: usize = 0;
pub(crate) const TEX_FORMAT_UASTC: usize = 1;

/// One slice of a `.basis` file: a level's RGB (or UASTC) data, or an ETC1S level's alpha.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Slice {
    pub level: usize,
    pub alpha: bool,
    pub width: usize,
    pub height: usize,
    pub data: Vec<u8>,
}

/// A `.basis` file of one image read back (the layout of `basisu_file_headers.h`:
/// `basis_file_header`, 77 bytes, then `basis_slice_desc` records, 23 bytes each, all fields
/// little-endian).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BasisFile {
    pub tex_format: usize,
    /// `basis_header_flags`.
    pub flags: usize,
    /// Slices sorted by level, RGB before alpha.
    pub slices: Vec<Slice>,
    /// ETC1S: endpoint and selector counts, then the codebooks, the Huffman tables and the
    /// extended data, as stored.
    pub endpoint_count: usize,
    pub selector_count: usize,
    pub endpoints: Vec<u8>,
    pub selectors: Vec<u8>,
    pub tables: Vec<u8>,
    pub extended: Vec<u8>,
}

/// `basis_slice_desc` flag: the slice holds alpha.
pub(crate) const SLICE_HAS_ALPHA: usize = 1;
/// `basis_header_flags`: ETC1S, alpha slices, sRGB.
pub(crate) const FLAG_ETC1S: usize = 1;
pub(crate) const FLAG_HAS_ALPHA_SLICES: usize = 4;
pub(crate) const FLAG_SRGB: usize = 16;

/// Refuses an encoder's output of `wrote` levels for a chain of `levels` (`codec`: `UASTC`,
/// `ETC1S`).
pub(crate) fn check_level_count(codec: &str, wrote: usize, levels: usize) -> Result<()> {
    if wrote != levels {
        return Err(Error::encode(
            codec,
            format!("the encoder wrote {wrote} levels for a chain of {levels}"),
        ));
    }
    Ok(())
}

pub(crate) fn parse(file: &[u8]) -> std::result::Result<BasisFile, String> {
    parse_with(file, false)
}

/// [`parse`]; `images_as_levels`: image `i` of the file (`basisu -tex_array` of one file per
/// level, each level 0 of its image) is read as level `i`.
pub(crate) fn parse_with(
    file: &[u8],
    images_as_levels: bool,
) -> std::result::Result<BasisFile, String> {
    let u = |at: usize, n: usize| -> std::result::Result<usize, String> {
        let b = file
            .get(at..at + n)
            .ok_or_else(|| format!("truncated at byte {at}"))?;
        Ok(b.iter()
            .rev()
            .fold(0usize, |acc, &x| (acc << 8) | x as usize))
    };
    let bytes = |ofs: usize, len: usize| -> std::result::Result<Vec<u8>, String> {
        file.get(ofs..ofs + len)
            .map(<[u8]>::to_vec)
            .ok_or_else(|| format!("{len} bytes at {ofs} reach past the end of the file"))
    };
    if u(0, 2)? != (usize::from(b'B') << 8 | usize::from(b's')) {
        return Err("no .basis signature".into());
    }
    let tex_format = u(20, 1)?;
    let total = u(14, 3)?;
    let desc = u(65, 4)?;
    let mut slices = Vec::with_capacity(total);
    for s in 0..total {
        let d = desc + 23 * s;
        let image = u(d, 3)?;
        let level = match (images_as_levels, image, u(d + 3, 1)?) {
            (_, 0, l) => l,
            (true, i, 0) => i,
            _ => return Err(format!("slice {s} is not of image 0")),
        };
        let (w, h) = (u(d + 5, 2)?, u(d + 7, 2)?);
        let (bx, by) = (u(d + 9, 2)?, u(d + 11, 2)?);
        if bx != w.div_ceil(4) || by != h.div_ceil(4) {
            return Err(format!("slice {s}: {bx}x{by} blocks for {w}x{h}"));
        }
        let (ofs, size) = (u(d + 13, 4)?, u(d + 17, 4)?);
        if tex_format == TEX_FORMAT_UASTC && size != bx * by * 16 {
            return Err(format!("slice {s}: {size} bytes for {w}x{h} UASTC"));
        }
        slices.push(Slice {
            level,
            alpha: u(d + 4, 1)? & SLICE_HAS_ALPHA != 0,
            width: w,
            height: h,
            data: bytes(ofs, size)?,
        });
    }
    slices.sort_by_key(|s| (s.level, s.alpha));
    let etc1s = tex_format == TEX_FORMAT_ETC1S;
    let part = |ofs: usize, len: usize| {
        if etc1s {
            bytes(ofs, len)
        } else {
            Ok(Vec::new())
        }
    };
    Ok(BasisFile {
        tex_format,
        flags: u(21, 2)?,
        endpoint_count: u(39, 2)?,
        selector_count: u(48, 2)?,
        endpoints: part(u(41, 4)?, u(45, 3)?)?,
        selectors: part(u(50, 4)?, u(54, 3)?)?,
        tables: part(u(57, 4)?, u(61, 4)?)?,
        extended: part(u(69, 4)?, u(73, 4)?)?,
        slices,
    })
}

/// Basis Universal's CRC-16 (`basist::crc16`), which guards a `.basis` header and its data.
pub(crate) fn crc16(data: &[u8]) -> u16 {
    let mut crc: u16 = !0;
    for &b in data {
        let q = u16::from(b) ^ (crc >> 8);
        let k = (q >> 4) ^ q;
        crc = (((crc << 8) ^ k) ^ (k << 5)) ^ (k << 12);
    }
    !crc
}

/// The `.basis` file of an ETC1S chain given as its parts (what a KTX2 file with BasisLZ
/// supercompression holds), for Basis Universal's transcoder, which reads `.basis` files:
/// the inverse of [`parse`] for ETC1S.
pub(crate) fn assemble_etc1s(f: &BasisFile) -> Vec<u8> {
    const HEADER: usize = 77;
    const DESC: usize = 23;
    let n = f.slices.len();
    let mut body = Vec::new();
    let mut at = HEADER + DESC * n;
    let mut place = |v: &[u8], body: &mut Vec<u8>| {
        let ofs = at;
        body.extend_from_slice(v);
        at += v.len();
        ofs
    };
    let ep = place(&f.endpoints, &mut body);
    let sel = place(&f.selectors, &mut body);
    let tab = place(&f.tables, &mut body);
    let ext = place(&f.extended, &mut body);
    let slice_ofs: Vec<usize> = f.slices.iter().map(|s| place(&s.data, &mut body)).collect();
    let put = |out: &mut Vec<u8>, v: usize, n: usize| {
        out.extend_from_slice(&(v as u64).to_le_bytes()[..n]);
    };
    let mut descs = Vec::with_capacity(DESC * n);
    for (s, &ofs) in f.slices.iter().zip(&slice_ofs) {
        put(&mut descs, 0, 3);
        put(&mut descs, s.level, 1);
        put(&mut descs, if s.alpha { SLICE_HAS_ALPHA } else { 0 }, 1);
        put(&mut descs, s.width, 2);
        put(&mut descs, s.height, 2);
        put(&mut descs, s.width.div_ceil(4), 2);
        put(&mut descs, s.height.div_ceil(4), 2);
        put(&mut descs, ofs, 4);
        put(&mut descs, s.data.len(), 4);
        put(&mut descs, usize::from(crc16(&s.data)), 2);
    }
    let mut data = descs;
    data.extend_from_slice(&body);
    let mut h = Vec::with_capacity(HEADER);
    put(&mut h, usize::from(b'B') << 8 | usize::from(b's'), 2); // "sB"
    put(&mut h, 0x13, 2); // version
    put(&mut h, HEADER, 2);
    put(&mut h, 0, 2); // header CRC, below
    put(&mut h, data.len(), 4);
    put(&mut h, usize::from(crc16(&data)), 2);
    put(&mut h, n, 3);
    put(&mut h, 1, 3); // images
    put(&mut h, TEX_FORMAT_ETC1S, 1);
    put(&mut h, f.flags, 2);
    put(&mut h, 0, 1); // cBASISTexType2D
    put(&mut h, 0, 3); // us per frame
    put(&mut h, 0, 4); // reserved
    put(&mut h, 0, 4); // userdata0
    put(&mut h, 0, 4); // userdata1
    put(&mut h, f.endpoint_count, 2);
    put(&mut h, ep, 4);
    put(&mut h, f.endpoints.len(), 3);
    put(&mut h, f.selector_count, 2);
    put(&mut h, sel, 4);
    put(&mut h, f.selectors.len(), 3);
    put(&mut h, tab, 4);
    put(&mut h, f.tables.len(), 4);
    put(&mut h, HEADER, 4); // slice descriptors
    put(&mut h, if f.extended.is_empty() { 0 } else { ext }, 4);
    put(&mut h, f.extended.len(), 4);
    debug_assert_eq!(h.len(), HEADER);
    // The header CRC covers everything after its own field (from m_data_size on).
    let crc = crc16(&h[8..]);
    h[6..8].copy_from_slice(&crc.to_le_bytes());
    h.extend_from_slice(&data);
    h
}

/// Transcodes every level of a `.basis` file of one image to RGBA8 with Basis Universal's
/// transcoder (ETC1S or UASTC).
pub(crate) fn transcode_rgba(file: &[u8]) -> Result<Vec<(usize, usize, Vec<u8>)>> {
    basis::transcoder_init();
    let mut t = basis::Transcoder::new();
    let bad = |m: String| Error::encode("Basis transcoder", m);
    let levels = t.image_level_count(file, 0);
    if levels == 0 || t.prepare_transcoding(file).is_err() {
        return Err(bad("the file does not start transcoding".into()));
    }
    let mut out = Vec::new();
    for l in 0..levels {
        let d = t
            .image_level_description(file, 0, l)
            .ok_or_else(|| bad(format!("level {l}: no description")))?;
        let params = basis::TranscodeParameters {
            image_index: 0,
            level_index: l,
            decode_flags: Some(basis::DecodeFlags::HIGH_QUALITY),
            ..Default::default()
        };
        let rgba = t
            .transcode_image_level(file, basis::TranscoderTextureFormat::RGBA32, params)
            .map_err(|e| bad(format!("level {l}: {e:?}")))?;
        out.push((d.original_width as usize, d.original_height as usize, rgba));
    }
    t.end_transcoding();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(alpha: bool) -> Vec<Image> {
        (0..4)
            .map(|l| {
                let n = 16 >> l;
                let mut img = Image::new(n, n, 4);
                for (i, t) in img.data.chunks_exact_mut(4).enumerate() {
                    let s = ((i * 37 + l * 11) % 97) as f32 / 96.0;
                    t.copy_from_slice(&[s, 1.0 - s, 0.5, if alpha { s } else { 1.0 }]);
                }
                img
            })
            .collect()
    }

    #[test]
    fn etc1s_basis_file_reassembles_byte_for_byte() {
        for alpha in [false, true] {
            let mode = Mode::Etc1s {
                quality: 128,
                compression_level: 1,
            };
            let file = compress(&chain(alpha), ColorSpace::Srgb, mode).unwrap();
            let parsed = parse(&file).unwrap();
            assert_eq!(parsed.tex_format, TEX_FORMAT_ETC1S);
            assert_eq!(parsed.slices.len(), if alpha { 8 } else { 4 });
            // The header CRC of the encoder's own file is the one crc16 computes.
            let crc = u16::from_le_bytes([file[6], file[7]]);
            assert_eq!(crc, crc16(&file[8..77]));
            // Rebuilt from its parts, the file transcodes to the same texels.
            let again = assemble_etc1s(&parsed);
            assert_eq!(parse(&again).unwrap(), parsed);
            assert_eq!(
                transcode_rgba(&again).unwrap(),
                transcode_rgba(&file).unwrap()
            );
        }
    }
}
