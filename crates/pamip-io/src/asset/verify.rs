//! Reading back what [`super::process_gltf`] wrote: every `KHR_texture_basisu` image of an
//! asset (UASTC zstd-decoded, ETC1S from its BasisLZ global data and slices), transcoded to
//! RGBA8 by Basis Universal's transcoder, level by level,
//! with level 0 compared to the PNG/JPEG fallback it replaces (when it has the fallback's
//! size: a chain written without its top levels, `--max-texel-density`, starts smaller).

use std::path::Path;

use crate::encode::uastc::{self, UastcLevel};
use crate::error::{Error, Result};

use super::document::{self, Document};

/// One level decoded to RGBA8.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgba8Level {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<u8>,
}

/// What one texture's KTX2 image held.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TextureCheck {
    pub texture: usize,
    /// `[width, height]` of every level.
    pub levels: Vec<[usize; 2]>,
    pub srgb: bool,
    /// ETC1S (else UASTC).
    pub etc1s: bool,
    pub bytes: usize,
    /// Levels of the fallback's chain that the image leaves out: its level 0 is the
    /// fallback's level `dropped` (`pamip gltf --max-texel-density`).
    pub dropped: usize,
    /// Level 0 against the fallback image: RMSE and largest difference, in 8-bit steps, over
    /// the colour of the texels the fallback shows (alpha above 0) and every texel's alpha.
    /// `None` when levels were dropped (the fallback is then larger than level 0).
    pub level0_rmse: Option<f64>,
    pub level0_max: Option<u8>,
}

/// Decodes every level of a Basis Universal KTX2 file to RGBA8: UASTC (zstd-supercompressed
/// or not, [`decode_uastc_ktx2`]) or ETC1S (BasisLZ: the global data's codebooks and each
/// level's slices, transcoded by Basis Universal's transcoder). Returns the levels and whether
/// the transfer function is sRGB.
pub fn decode_basis_ktx2(bytes: &[u8]) -> Result<(Vec<Rgba8Level>, bool)> {
    let bad = |m: String| Error::encode("KTX2", m);
    let r = ktx2::Reader::new(bytes).map_err(|e| bad(format!("{e:?}")))?;
    if r.color_model() != Some(ktx2::ColorModel::ETC1S) {
        return decode_uastc_ktx2(bytes);
    }
    let h = r.header();
    if h.supercompression_scheme != Some(ktx2::SupercompressionScheme::BasisLZ) {
        return Err(bad(format!(
            "ETC1S with supercompression {:?}, expected BasisLZ",
            h.supercompression_scheme
        )));
    }
    let srgb = r.transfer_function() == Some(ktx2::TransferFunction::SRGB);
    let (w, hh) = (h.pixel_width as usize, h.pixel_height as usize);
    let data: Vec<&[u8]> = r.levels().map(|l| l.data).collect();
    let chain = crate::encode::etc1s::Etc1sChain::from_parts(
        w,
        hh,
        srgb,
        &data,
        r.supercompression_global_data(),
    )?;
    let levels = crate::encode::etc1s::decode(&chain)?;
    Ok((
        levels
            .into_iter()
            .enumerate()
            .map(|(l, rgba)| {
                let (width, height) = crate::image::level_size(w, hh, l);
                Rgba8Level {
                    width,
                    height,
                    rgba,
                }
            })
            .collect(),
        srgb,
    ))
}

/// Decodes every level of a UASTC KTX2 file (zstd-supercompressed or not) to RGBA8.
pub fn decode_uastc_ktx2(bytes: &[u8]) -> Result<(Vec<Rgba8Level>, bool)> {
    let bad = |m: String| Error::encode("KTX2", m);
    let r = ktx2::Reader::new(bytes).map_err(|e| bad(format!("{e:?}")))?;
    let h = r.header();
    if h.format.is_some() {
        return Err(bad(format!("vkFormat {:?}, expected UASTC (0)", h.format)));
    }
    let dfd = r.basic_dfd().ok_or_else(|| bad("no basic DFD".into()))?;
    let model = r.color_model();
    if model != Some(ktx2::ColorModel::UASTC) {
        return Err(bad(format!("colour model {model:?}, expected UASTC")));
    }
    let alpha = dfd
        .sample_information
        .first()
        .is_some_and(|s| s.channel_type == 3);
    let srgb = r.transfer_function() == Some(ktx2::TransferFunction::SRGB);
    let zstd = match h.supercompression_scheme {
        None => false,
        Some(ktx2::SupercompressionScheme::Zstandard) => true,
        Some(s) => return Err(bad(format!("supercompression {s:?}"))),
    };
    let mut out = Vec::new();
    for (l, level) in r.levels().enumerate() {
        let (w, hh) = crate::image::level_size(h.pixel_width as usize, h.pixel_height as usize, l);
        let blocks = if zstd {
            zstd::bulk::decompress(level.data, level.uncompressed_byte_length as usize)
                .map_err(|e| bad(format!("level {l}: zstd: {e}")))?
        } else {
            level.data.to_vec()
        };
        let rgba = uastc::decode(
            &UastcLevel {
                width: w,
                height: hh,
                blocks,
            },
            alpha,
        )?;
        out.push(Rgba8Level {
            width: w,
            height: hh,
            rgba,
        });
    }
    Ok((out, srgb))
}

/// Transcodes every `KHR_texture_basisu` image of the asset at `path` and compares level 0
/// with the texture's fallback `source`.
///
/// ```no_run
/// for t in pamip_io::asset::verify::check_asset(std::path::Path::new("scene.pamip.glb"))? {
///     println!("texture {}: {} levels, level 0 RMSE {:?}", t.texture, t.levels.len(), t.level0_rmse);
/// }
/// # Ok::<(), pamip_io::Error>(())
/// ```
pub fn check_asset(path: &Path) -> Result<Vec<TextureCheck>> {
    let bytes = crate::input::read_input(path)?;
    let c = document::read(path, &bytes)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (t, tex) in c.json["textures"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let Some(src) = tex["extensions"][super::KHR_TEXTURE_BASISU]["source"].as_u64() else {
            continue;
        };
        let ktx = image_bytes(&c, dir, src as usize).map_err(|m| Error::input(path, m))?;
        let (levels, srgb) =
            decode_basis_ktx2(&ktx).map_err(|e| Error::input(path, format!("texture {t}: {e}")))?;
        let fallback = tex["source"]
            .as_u64()
            .ok_or_else(|| Error::input(path, format!("texture {t} has no fallback source")))?;
        let fb = image_bytes(&c, dir, fallback as usize).map_err(|m| Error::input(path, m))?;
        let fb = image::load_from_memory(&fb)
            .map_err(|e| Error::input(path, format!("texture {t}: fallback: {e}")))?
            .to_rgba8();
        let l0 = &levels[0];
        let (fw, fh) = (fb.width() as usize, fb.height() as usize);
        let dropped = (0..crate::image::level_count(fw, fh))
            .find(|&k| crate::image::level_size(fw, fh, k) == (l0.width, l0.height))
            .ok_or_else(|| {
                Error::input(
                    path,
                    format!(
                        "texture {t}: level 0 ({}x{}) is no level of the {fw}x{fh} fallback's chain",
                        l0.width, l0.height
                    ),
                )
            })?;
        // Colour counts where the fallback is visible (alpha > 0): encoders may spend nothing
        // on the colour of fully transparent texels. Alpha counts everywhere.
        let (mut sq, mut n, mut max) = (0f64, 0usize, 0u8);
        let same = if dropped == 0 { fb.as_raw().len() } else { 0 };
        for (a, b) in l0
            .rgba
            .chunks_exact(4)
            .zip(fb.as_raw()[..same].chunks_exact(4))
        {
            let channels = if b[3] > 0 { 0..4 } else { 3..4 };
            for k in channels {
                let d = a[k].abs_diff(b[k]);
                sq += f64::from(d) * f64::from(d);
                n += 1;
                max = max.max(d);
            }
        }
        out.push(TextureCheck {
            texture: t,
            levels: levels.iter().map(|l| [l.width, l.height]).collect(),
            srgb,
            etc1s: ktx2::Reader::new(&ktx[..])
                .is_ok_and(|r| r.color_model() == Some(ktx2::ColorModel::ETC1S)),
            bytes: ktx.len(),
            dropped,
            level0_rmse: (dropped == 0).then(|| (sq / n.max(1) as f64).sqrt()),
            level0_max: (dropped == 0).then_some(max),
        });
    }
    Ok(out)
}

/// The bytes of image `i`: a file beside the asset, a data URI, or a buffer view of the GLB
/// binary chunk.
pub fn image_bytes(c: &Document, dir: &Path, i: usize) -> std::result::Result<Vec<u8>, String> {
    let img = &c.json["images"][i];
    if let Some(uri) = img["uri"].as_str() {
        if let Some(rest) = uri.strip_prefix("data:") {
            return crate::uri::decode_data_uri(rest).map_err(|e| format!("image {i}: {e}"));
        }
        let p = document::file_uri(uri)
            .ok_or_else(|| format!("image {i}: URI '{uri}' is not a file"))?;
        let file = dir.join(p);
        return crate::input::read_bounded(&file).map_err(|e| format!("{}: {e}", file.display()));
    }
    let v = img["bufferView"]
        .as_u64()
        .ok_or_else(|| format!("image {i} has no data"))?;
    let view = &c.json["bufferViews"][v as usize];
    let (off, len) = (
        view["byteOffset"].as_u64().unwrap_or(0) as usize,
        view["byteLength"].as_u64().unwrap_or(0) as usize,
    );
    if view["buffer"].as_u64() != Some(0) {
        return Err(format!("image {i} is not in the GLB binary chunk"));
    }
    c.bin
        .as_ref()
        .and_then(|b| b.get(off..off + len))
        .map(<[u8]>::to_vec)
        .ok_or_else(|| format!("image {i}: buffer view {v} out of range"))
}
