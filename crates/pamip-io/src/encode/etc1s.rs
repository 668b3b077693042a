//! Basis Universal ETC1S ([`super::basis`]: pamip's levels as the encoder's user-supplied mip
//! levels, nothing regenerated): the Basis mode most glTF base-colour textures ship in, with a
//! quality 1-255 and a compression level 0-6 (`basisu -q`, `-comp_level`).
//!
//! ETC1S levels are not independent blocks: the encoder writes one set of codebooks (colour
//! endpoints, selectors) and Huffman tables for the whole chain, and each level's slice (two
//! with alpha: RGB, then alpha) indexes them. A KTX2 file holds the codebooks and tables as its
//! BasisLZ supercompression global data ([`Etc1sChain::global_data`], KTX 2.0 section 3.12.1)
//! and the slices as its levels ([`crate::write::ktx2_block::encode_ktx2_etc1s`]).

use super::basis::{self, BasisFile, Slice};
use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::{level_size, Image};

/// The ETC1S encoder's settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Etc1sOptions {
    /// 1 (smallest) to 255 (best): the codebook sizes (`basisu -q`). Default 128.
    pub quality: u32,
    /// 0 (fastest) to 6 (slowest, slightly better) (`basisu -comp_level`). Default 1.
    pub compression_level: u32,
}

impl Default for Etc1sOptions {
    fn default() -> Self {
        Etc1sOptions {
            quality: 128,
            compression_level: 1,
        }
    }
}

impl Etc1sOptions {
    /// Refuses settings out of range ([`Error::Usage`] naming the option).
    pub fn check(&self) -> Result<()> {
        if !(1..=255).contains(&self.quality) {
            return Err(Error::Usage(format!(
                "--etc1s-quality {} is out of range (1 to 255)",
                self.quality
            )));
        }
        if self.compression_level > 6 {
            return Err(Error::Usage(format!(
                "--etc1s-level {} is out of range (0 to 6)",
                self.compression_level
            )));
        }
        Ok(())
    }
}

/// An ETC1S chain: what a KTX2 file with BasisLZ supercompression holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Etc1sChain {
    pub width: usize,
    pub height: usize,
    /// Whether every level has an alpha slice.
    pub alpha: bool,
    file: BasisFile,
}

/// `ktx2_etc1s_global_data_header` and `ktx2_etc1s_image_desc`, bytes.
const SGD_HEADER: usize = 20;
const SGD_IMAGE: usize = 20;

impl Etc1sChain {
    /// The chain an ETC1S `.basis` file holds: its levels as one image's mip levels, or
    /// (`basisu -tex_array` of one file per level) as images `0..n`.
    pub fn from_basis_file(basis_file: &[u8]) -> Result<Etc1sChain> {
        let f = basis::parse_with(basis_file, true)
            .map_err(|m| Error::encode("ETC1S", format!("unreadable .basis file: {m}")))?;
        if f.tex_format != basis::TEX_FORMAT_ETC1S {
            return Err(Error::encode("ETC1S", "the .basis file is not ETC1S"));
        }
        let first = f
            .slices
            .first()
            .ok_or_else(|| Error::encode("ETC1S", "the .basis file has no slice"))?;
        Ok(Etc1sChain {
            width: first.width,
            height: first.height,
            alpha: f.flags & basis::FLAG_HAS_ALPHA_SLICES != 0,
            file: f,
        })
    }

    /// Levels in the chain.
    pub fn levels(&self) -> usize {
        self.file.slices.iter().filter(|s| !s.alpha).count()
    }

    /// Level `l`'s data: its RGB slice, then its alpha slice.
    pub fn level_data(&self, l: usize) -> Vec<u8> {
        let mut out = Vec::new();
        for s in self.file.slices.iter().filter(|s| s.level == l) {
            out.extend_from_slice(&s.data);
        }
        out
    }

    /// The BasisLZ global data: header (endpoint and selector counts, byte lengths), one image
    /// descriptor per level (offsets of its slices within the level's data), the endpoint and
    /// selector codebooks, the Huffman tables.
    pub fn global_data(&self) -> Vec<u8> {
        let f = &self.file;
        let n = self.levels();
        let mut out = Vec::with_capacity(SGD_HEADER + SGD_IMAGE * n + f.endpoints.len());
        out.extend_from_slice(&(f.endpoint_count as u16).to_le_bytes());
        out.extend_from_slice(&(f.selector_count as u16).to_le_bytes());
        for len in [f.endpoints.len(), f.selectors.len(), f.tables.len(), 0] {
            out.extend_from_slice(&(len as u32).to_le_bytes());
        }
        for l in 0..n {
            let rgb = f.slices.iter().find(|s| s.level == l && !s.alpha);
            let a = f.slices.iter().find(|s| s.level == l && s.alpha);
            let rgb_len = rgb.map_or(0, |s| s.data.len());
            let a_len = a.map_or(0, |s| s.data.len());
            let a_ofs = if a.is_some() { rgb_len } else { 0 };
            for v in [0, 0, rgb_len, a_ofs, a_len] {
                out.extend_from_slice(&(v as u32).to_le_bytes());
            }
        }
        out.extend_from_slice(&f.endpoints);
        out.extend_from_slice(&f.selectors);
        out.extend_from_slice(&f.tables);
        out
    }

    /// The chain a KTX2 file holds: `width x height`, `levels[l]` the data of level `l`,
    /// `global` its BasisLZ global data; `srgb` its transfer function. Refuses data that does
    /// not fit together (image descriptors past a level's data, lengths past the global data).
    pub fn from_parts(
        width: usize,
        height: usize,
        srgb: bool,
        levels: &[&[u8]],
        global: &[u8],
    ) -> Result<Etc1sChain> {
        let bad = |m: String| Error::encode("ETC1S", m);
        let u16_at = |i: usize| {
            global
                .get(i..i + 2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
        };
        let u32_at = |i: usize| {
            global
                .get(i..i + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        };
        let short = || {
            bad(format!(
                "global data of {} bytes is too short",
                global.len()
            ))
        };
        let (ec, sc) = (u16_at(0).ok_or_else(short)?, u16_at(2).ok_or_else(short)?);
        let lens: Vec<usize> = (0..4)
            .map(|k| u32_at(4 + 4 * k).ok_or_else(short))
            .collect::<Result<_>>()?;
        let n = levels.len();
        let mut at = SGD_HEADER + SGD_IMAGE * n;
        let mut take = |len: usize| -> Result<Vec<u8>> {
            let v = global.get(at..at + len).ok_or_else(short)?.to_vec();
            at += len;
            Ok(v)
        };
        let (endpoints, selectors, tables, extended) = (
            take(lens[0])?,
            take(lens[1])?,
            take(lens[2])?,
            take(lens[3])?,
        );
        let mut slices = Vec::new();
        let mut alpha = false;
        for (l, data) in levels.iter().enumerate() {
            let d = SGD_HEADER + SGD_IMAGE * l;
            let f: Vec<usize> = (0..5)
                .map(|k| u32_at(d + 4 * k).ok_or_else(short))
                .collect::<Result<_>>()?;
            let (w, h) = level_size(width, height, l);
            let part = |ofs: usize, len: usize| {
                data.get(ofs..ofs + len)
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| bad(format!("level {l}: slice reaches past its data")))
            };
            slices.push(Slice {
                level: l,
                alpha: false,
                width: w,
                height: h,
                data: part(f[1], f[2])?,
            });
            if f[4] > 0 {
                alpha = true;
                slices.push(Slice {
                    level: l,
                    alpha: true,
                    width: w,
                    height: h,
                    data: part(f[3], f[4])?,
                });
            }
        }
        let flags = basis::FLAG_ETC1S
            | if alpha {
                basis::FLAG_HAS_ALPHA_SLICES
            } else {
                0
            }
            | if srgb { basis::FLAG_SRGB } else { 0 };
        Ok(Etc1sChain {
            width,
            height,
            alpha,
            file: BasisFile {
                tex_format: basis::TEX_FORMAT_ETC1S,
                flags,
                slices,
                endpoint_count: ec as usize,
                selector_count: sc as usize,
                endpoints,
                selectors,
                tables,
                extended,
            },
        })
    }
}

/// Encodes a chain (stored values, level 0 first) as ETC1S. `color` chooses the encoder's
/// error metric (perceptual for sRGB colour, plain for data). Alpha slices are written when
/// some texel's alpha is below 1.
///
/// ```
/// use pamip_io::encode::etc1s::{decode, encode, Etc1sOptions};
/// use pamip_io::{ColorSpace, Image};
/// let chain = vec![
///     Image::filled(8, 8, &[1.0, 0.0, 0.0]),
///     Image::filled(4, 4, &[0.0, 1.0, 0.0]),
///     Image::filled(2, 2, &[0.0, 0.0, 1.0]),
///     Image::filled(1, 1, &[1.0, 1.0, 1.0]),
/// ];
/// let etc = encode(&chain, ColorSpace::Linear, &Etc1sOptions::default()).unwrap();
/// assert_eq!(etc.levels(), 4);
/// // Level 1 decodes to (nearly) its own green, not a colour regenerated from level 0.
/// let rgba = &decode(&etc).unwrap()[1];
/// assert!(rgba[0] < 8 && rgba[1] > 247 && rgba[2] < 8);
/// ```
pub fn encode(levels: &[Image], color: ColorSpace, opts: &Etc1sOptions) -> Result<Etc1sChain> {
    opts.check()?;
    let mode = basis::Mode::Etc1s {
        quality: opts.quality,
        compression_level: opts.compression_level,
    };
    let file = basis::compress(levels, color, mode)?;
    let parsed = basis::parse(&file)
        .map_err(|m| Error::encode("ETC1S", format!("unexpected .basis output: {m}")))?;
    if parsed.tex_format != basis::TEX_FORMAT_ETC1S {
        return Err(Error::encode("ETC1S", "the encoder did not write ETC1S"));
    }
    let alpha = parsed.flags & basis::FLAG_HAS_ALPHA_SLICES != 0;
    let first = &levels[0];
    let chain = Etc1sChain {
        width: first.width,
        height: first.height,
        alpha,
        file: parsed,
    };
    for (l, level) in levels.iter().enumerate() {
        let rgb = chain.file.slices.iter().find(|s| s.level == l && !s.alpha);
        if rgb.map(|s| (s.width, s.height)) != Some((level.width, level.height)) {
            return Err(Error::encode(
                "ETC1S",
                format!(
                    "level {l} did not come back {}x{}",
                    level.width, level.height
                ),
            ));
        }
    }
    basis::check_level_count("ETC1S", chain.levels(), levels.len())?;
    Ok(chain)
}

/// Transcodes every level of an ETC1S chain to RGBA8 (`w * h * 4` bytes per level) with
/// Basis Universal's transcoder.
pub fn decode(chain: &Etc1sChain) -> Result<Vec<Vec<u8>>> {
    let file = basis::assemble_etc1s(&chain.file);
    let levels = basis::transcode_rgba(&file)?;
    for (l, (w, h, rgba)) in levels.iter().enumerate() {
        let want = level_size(chain.width, chain.height, l);
        if (*w, *h) != want || rgba.len() != w * h * 4 {
            return Err(Error::encode(
                "ETC1S",
                format!(
                    "level {l} transcoded to {w}x{h}, expected {}x{}",
                    want.0, want.1
                ),
            ));
        }
    }
    Ok(levels.into_iter().map(|(_, _, rgba)| rgba).collect())
}
