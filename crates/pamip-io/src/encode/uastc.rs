//! Basis Universal UASTC 4x4 through the `basis-universal` crate, with pamip's levels as the
//! encoder's user-supplied mip levels (`set_generate_mipmaps(false)`: nothing is regenerated).
//!
//! The crate writes a `.basis` file; for UASTC its slices are the raw 16-byte blocks of each
//! level, which are read out of it here (the layout of `basisu_file_headers.h`) and go into a
//! KTX2 container ([`crate::write::ktx2_block`]). [`decode`] transcodes blocks back to RGBA8 with
//! Basis Universal's own transcoder.

use basis_universal as basis;

use super::to_rgba8;
use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::Image;

/// How hard the UASTC encoder works.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UastcOptions {
    /// 0 (fastest) to 4 (very slow); the `basisu` tool's `-uastc_level`. Default 2.
    pub quality: u32,
    /// Rate-distortion optimisation scalar (smaller zstd output for some error); `None`: off.
    pub rdo: Option<f32>,
}

impl Default for UastcOptions {
    fn default() -> Self {
        UastcOptions {
            quality: 2,
            rdo: None,
        }
    }
}

/// The UASTC blocks of one level.
#[derive(Clone, Debug, PartialEq)]
pub struct UastcLevel {
    pub width: usize,
    pub height: usize,
    /// `ceil(w/4) * ceil(h/4)` blocks of 16 bytes, row-major.
    pub blocks: Vec<u8>,
}

/// Encodes a chain (stored values, level 0 first) as UASTC, one [`UastcLevel`] per level.
/// `color` chooses the encoder's error metric (perceptual for sRGB colour, plain for data).
///
/// ```
/// use pamip_io::encode::uastc::{decode, encode, UastcOptions};
/// use pamip_io::{ColorSpace, Image};
/// let chain = vec![
///     Image::filled(8, 8, &[1.0, 0.0, 0.0, 1.0]),
///     Image::filled(4, 4, &[0.0, 1.0, 0.0, 1.0]),
///     Image::filled(2, 2, &[0.0, 0.0, 1.0, 1.0]),
///     Image::filled(1, 1, &[1.0, 1.0, 1.0, 1.0]),
/// ];
/// let levels = encode(&chain, ColorSpace::Linear, &UastcOptions::default()).unwrap();
/// assert_eq!(levels.len(), 4);
/// // Level 1 transcodes back to its own green, not a colour regenerated from level 0.
/// let rgba = decode(&levels[1], false).unwrap();
/// assert_eq!(&rgba[..4], &[0, 255, 0, 255]);
/// ```
pub fn encode(levels: &[Image], color: ColorSpace, opts: &UastcOptions) -> Result<Vec<UastcLevel>> {
    let first = levels
        .first()
        .ok_or_else(|| Error::Internal("UASTC: empty mip chain".into()))?;
    if opts.quality > 4 {
        return Err(Error::Usage(format!(
            "UASTC quality {} out of range (0 to 4)",
            opts.quality
        )));
    }
    let max = basis::TEXTURE_DIMENSION_MAX as usize;
    if first.width > max || first.height > max {
        return Err(Error::encode(
            "UASTC",
            format!(
                "{}x{} is larger than Basis Universal's {max}",
                first.width, first.height
            ),
        ));
    }
    let mut params = basis::CompressorParams::new();
    params.set_basis_format(basis::BasisTextureFormat::UASTC4x4);
    // The crate's `set_uastc_quality_level` ORs the level into the flags, which already hold
    // the default level: replace the level bits instead.
    // SAFETY: `params.0` is the live parameter object the crate created.
    unsafe {
        let flags = basis::sys::compressor_params_get_pack_uastc_flags(params.0);
        let mask = basis::sys::UastcPackFlags_PackUASTCLevelMask;
        let level = (basis::UASTC_QUALITY_MIN + opts.quality) as i32;
        basis::sys::compressor_params_set_pack_uastc_flags(params.0, (flags & !mask) | level);
    }
    params.set_color_space(match color {
        ColorSpace::Srgb => basis::ColorSpace::Srgb,
        ColorSpace::Linear => basis::ColorSpace::Linear,
    });
    params.set_generate_mipmaps(false);
    params.set_rdo_uastc(opts.rdo);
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
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(8) as u32;
    let mut compressor = basis::Compressor::new(threads);
    // SAFETY: the parameters are the crate's defaults plus values checked above (UASTC, a
    // quality in range, image sizes within the library's limits, no generated mipmaps).
    let ok = unsafe { compressor.init(&params) };
    if !ok {
        return Err(Error::encode(
            "UASTC",
            "the Basis Universal encoder refused its parameters",
        ));
    }
    // SAFETY: as above.
    unsafe { compressor.process() }.map_err(|e| {
        Error::encode(
            "UASTC",
            format!("the Basis Universal encoder failed: {e:?}"),
        )
    })?;
    let out = slices(compressor.basis_file())
        .map_err(|m| Error::encode("UASTC", format!("unexpected .basis output: {m}")))?;
    if out.len() != levels.len() {
        return Err(Error::encode(
            "UASTC",
            format!(
                "the encoder wrote {} levels for a chain of {}",
                out.len(),
                levels.len()
            ),
        ));
    }
    for (l, (o, i)) in out.iter().zip(levels).enumerate() {
        if (o.width, o.height) != (i.width, i.height) {
            return Err(Error::encode(
                "UASTC",
                format!(
                    "level {l} came back {}x{}, expected {}x{}",
                    o.width, o.height, i.width, i.height
                ),
            ));
        }
    }
    Ok(out)
}

/// Transcodes one UASTC level to RGBA8 (`width * height * 4` bytes) with Basis Universal's
/// transcoder. `has_alpha`: whether the blocks carry alpha (else alpha decodes as 255).
pub fn decode(level: &UastcLevel, has_alpha: bool) -> Result<Vec<u8>> {
    let (bx, by) = (level.width.div_ceil(4), level.height.div_ceil(4));
    if level.blocks.len() != bx * by * 16 {
        // Blocks read from a file reach here (asset verification): data, not a bug.
        return Err(Error::encode(
            "UASTC",
            format!(
                "{} bytes for a {}x{} level (expected {})",
                level.blocks.len(),
                level.width,
                level.height,
                bx * by * 16
            ),
        ));
    }
    // The crate's `LowLevelUastcTranscoder::transcode_slice` computes the row pitch of
    // uncompressed outputs in blocks (a quarter of the width): call the library directly with
    // a pitch of one row of pixels.
    basis::transcoder_init();
    let (w, h) = (level.width, level.height);
    let mut rgba = vec![0u8; w * h * 4];
    // SAFETY: `rgba` holds `w * h` RGBA32 pixels, the pitch and row count the call is given;
    // the block data is `bx * by` blocks (checked above); the transcoder is deleted below.
    let ok = unsafe {
        let t = basis::sys::low_level_uastc_transcoder_new();
        let ok = basis::sys::low_level_uastc_transcoder_transcode_slice(
            t,
            rgba.as_mut_ptr().cast(),
            bx as u32,
            by as u32,
            level.blocks.as_ptr(),
            level.blocks.len() as u32,
            basis::TranscoderBlockFormat::RGBA32.into(),
            4,
            false,
            has_alpha,
            w as u32,
            h as u32,
            w as u32,
            std::ptr::null_mut(),
            h as u32,
            0,
            3,
            basis::DecodeFlags::HIGH_QUALITY.bits(),
        );
        basis::sys::low_level_uastc_transcoder_delete(t);
        ok
    };
    if !ok {
        return Err(Error::encode("UASTC", "transcoding failed"));
    }
    Ok(rgba)
}

/// The UASTC levels of a `.basis` file of one image: `basis_file_header` (77 bytes), then
/// `basis_slice_desc` records (23 bytes each), all fields little-endian.
fn slices(file: &[u8]) -> std::result::Result<Vec<UastcLevel>, String> {
    let u = |at: usize, n: usize| -> std::result::Result<usize, String> {
        let b = file
            .get(at..at + n)
            .ok_or_else(|| format!("truncated at byte {at}"))?;
        Ok(b.iter()
            .rev()
            .fold(0usize, |acc, &x| (acc << 8) | x as usize))
    };
    if u(0, 2)? != (usize::from(b'B') << 8 | usize::from(b's')) {
        return Err("no .basis signature".into());
    }
    const TEX_FORMAT_UASTC: usize = 1;
    if u(20, 1)? != TEX_FORMAT_UASTC {
        return Err(format!("texture format {} is not UASTC 4x4", u(20, 1)?));
    }
    let total = u(14, 3)?;
    let desc = u(65, 4)?;
    let mut out: Vec<(usize, UastcLevel)> = Vec::with_capacity(total);
    for s in 0..total {
        let d = desc + 23 * s;
        let image = u(d, 3)?;
        let level = u(d + 3, 1)?;
        let (w, h) = (u(d + 5, 2)?, u(d + 7, 2)?);
        let (bx, by) = (u(d + 9, 2)?, u(d + 11, 2)?);
        let (ofs, size) = (u(d + 13, 4)?, u(d + 17, 4)?);
        if image != 0 {
            return Err(format!("slice {s} is of image {image}"));
        }
        if size != bx * by * 16 || bx != w.div_ceil(4) || by != h.div_ceil(4) {
            return Err(format!(
                "slice {s}: {size} bytes for {w}x{h} ({bx}x{by} blocks)"
            ));
        }
        let blocks = file
            .get(ofs..ofs + size)
            .ok_or_else(|| format!("slice {s} reaches past the end of the file"))?
            .to_vec();
        out.push((
            level,
            UastcLevel {
                width: w,
                height: h,
                blocks,
            },
        ));
    }
    out.sort_by_key(|(l, _)| *l);
    if out.iter().enumerate().any(|(i, (l, _))| *l != i) {
        return Err("levels are not 0..n".into());
    }
    Ok(out.into_iter().map(|(_, l)| l).collect())
}
