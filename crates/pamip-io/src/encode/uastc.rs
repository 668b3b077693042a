//! Basis Universal UASTC 4x4 ([`super::basis`]: pamip's levels as the encoder's user-supplied
//! mip levels, nothing regenerated), with optional rate-distortion optimisation.
//!
//! The encoder writes a `.basis` file; for UASTC its slices are the raw 16-byte blocks of each
//! level, which are read out of it and go into a KTX2 container
//! ([`crate::write::ktx2_block`]). [`decode`] transcodes blocks back to RGBA8 with
//! Basis Universal's own transcoder.

use basis_universal as basis;

use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::Image;

/// How hard the UASTC encoder works, and its rate-distortion optimisation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct UastcOptions {
    /// 0 (fastest) to 4 (very slow); the `basisu` tool's `-uastc_level`. Default 2.
    pub quality: u32,
    /// Rate-distortion optimisation: `basisu -uastc_rdo_l`'s lambda (smaller zstd output for
    /// some error; 0.25 to 10 is the useful range); `None`: off.
    pub rdo: Option<f32>,
    /// The RDO's dictionary in bytes (`basisu -uastc_rdo_d`), 64 to 65536. Default 4096.
    pub rdo_dict_size: u32,
}

/// The RDO dictionary size unless one is given (`--uastc-rdo-dict`; basisu's default).
pub const DEFAULT_RDO_DICT_SIZE: u32 = 4096;

impl Default for UastcOptions {
    fn default() -> Self {
        UastcOptions {
            quality: 2,
            rdo: None,
            rdo_dict_size: DEFAULT_RDO_DICT_SIZE,
        }
    }
}

impl UastcOptions {
    /// Refuses settings out of range ([`Error::Usage`] naming the option).
    pub fn check(&self) -> Result<()> {
        if self.quality > 4 {
            return Err(Error::Usage(format!(
                "--uastc-quality {} is out of range (0 to 4)",
                self.quality
            )));
        }
        if let Some(l) = self.rdo {
            if !(l.is_finite() && (0.001..=50.0).contains(&l)) {
                return Err(Error::Usage(format!(
                    "--uastc-rdo {l} is out of range (0.001 to 50; 1 is a common choice)"
                )));
            }
        }
        if !(64..=65536).contains(&self.rdo_dict_size) {
            return Err(Error::Usage(format!(
                "--uastc-rdo-dict {} is out of range (64 to 65536)",
                self.rdo_dict_size
            )));
        }
        Ok(())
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
    opts.check()?;
    let mode = super::basis::Mode::Uastc {
        quality: opts.quality,
        rdo: opts.rdo.map(|l| (l, opts.rdo_dict_size)),
    };
    let file = super::basis::compress(levels, color, mode)?;
    let out = slices(&file)
        .map_err(|m| Error::encode("UASTC", format!("unexpected .basis output: {m}")))?;
    super::basis::check_level_count("UASTC", out.len(), levels.len())?;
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

/// The UASTC levels of a `.basis` file of one image.
fn slices(file: &[u8]) -> std::result::Result<Vec<UastcLevel>, String> {
    let f = super::basis::parse(file)?;
    if f.tex_format != super::basis::TEX_FORMAT_UASTC {
        return Err(format!("texture format {} is not UASTC 4x4", f.tex_format));
    }
    if f.slices.iter().enumerate().any(|(i, s)| s.level != i) {
        return Err("levels are not 0..n".into());
    }
    Ok(f.slices
        .into_iter()
        .map(|s| UastcLevel {
            width: s.width,
            height: s.height,
            blocks: s.data,
        })
        .collect())
}
