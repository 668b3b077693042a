//! GPU texture encodings of a mip chain's texels: block compression (BC4, BC5, BC7 through
//! `intel_tex_2`), Basis Universal UASTC and ETC1S (through `basis-universal`), or none.
//!
//! Block data only: the containers that carry the blocks (KTX2, DDS) are [`crate::write`]'s,
//! which calls this module, never the other way round.
//!
//! Every encoder takes the chain's *stored* levels (sRGB-encoded where the texture is sRGB, in
//! `[0, 1]`; see [`crate::texture::Texture::to_stored`]), quantised to 8 bits per channel, and
//! returns one buffer of blocks per level, level 0 first. The levels are pamip's: nothing here
//! makes mip levels of its own.
//!
//! ```
//! use pamip_io::encode::{BlockFormat, bc};
//! use pamip_io::Image;
//!
//! // A 6x5 level: blocks cover 8x8 texels (the edge texels are repeated into the padding).
//! let level = Image::filled(6, 5, &[1.0, 0.5, 0.0, 1.0]);
//! let blocks = bc::compress(&level, BlockFormat::Bc7 { srgb: true });
//! assert_eq!(blocks.len(), 2 * 2 * 16);
//! ```

pub mod basis;
pub mod bc;
pub mod etc1s;
pub mod uastc;

use crate::color::ColorSpace;
use crate::image::Image;
use pamip_core::texture::quantize_u8;

/// The GPU encoding of a chain in its container (`--codec`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Codec {
    /// Uncompressed texels (KTX2 `R8G8B8A8`, DDS `R8G8B8A8`).
    None,
    /// Block compression: BC7 for colour, BC5 for normal maps, BC4 for one channel.
    Bc7,
    /// Basis Universal UASTC 4x4, zstd-supercompressed (KTX2 only).
    #[default]
    Uastc,
    /// Basis Universal ETC1S, BasisLZ-supercompressed (KTX2 only).
    Etc1s,
}

pamip_core::named_values!(
    Codec,
    "codec",
    OneOf,
    [Uastc = "uastc", Etc1s = "etc1s", Bc7 = "bc7", None = "none"]
);

impl Codec {
    /// Whether the codec is one of Basis Universal's (KTX2 only, `KHR_texture_basisu`).
    pub fn is_basis(self) -> bool {
        matches!(self, Codec::Uastc | Codec::Etc1s)
    }
}

/// A block-compressed format of `intel_tex_2` (4x4 texel blocks).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BlockFormat {
    /// RGBA, 16 bytes per block; `srgb` marks the texels as sRGB-encoded.
    Bc7 { srgb: bool },
    /// Two channels (R, G: a normal map's X and Y), 16 bytes per block.
    Bc5,
    /// One channel (R), 8 bytes per block.
    Bc4,
}

impl BlockFormat {
    /// Bytes per 4x4 block.
    pub fn block_bytes(self) -> usize {
        match self {
            BlockFormat::Bc4 => 8,
            BlockFormat::Bc5 | BlockFormat::Bc7 { .. } => 16,
        }
    }

    /// The format pamip chooses for a chain: BC5 for a normal map, BC4 for a single channel,
    /// else BC7 (sRGB when the stored values are).
    pub fn choose(channels: usize, color: ColorSpace, normal_map: bool) -> BlockFormat {
        if normal_map {
            BlockFormat::Bc5
        } else if channels == 1 {
            BlockFormat::Bc4
        } else {
            BlockFormat::Bc7 {
                srgb: color == ColorSpace::Srgb,
            }
        }
    }

    /// Bytes of a `w x h` level: whole blocks, partial ones padded.
    pub fn level_bytes(self, w: usize, h: usize) -> usize {
        w.div_ceil(4) * h.div_ceil(4) * self.block_bytes()
    }

    pub fn name(self) -> &'static str {
        match self {
            BlockFormat::Bc7 { srgb: true } => "BC7_SRGB",
            BlockFormat::Bc7 { srgb: false } => "BC7_UNORM",
            BlockFormat::Bc5 => "BC5_UNORM",
            BlockFormat::Bc4 => "BC4_UNORM",
        }
    }
}

/// The zstd level of the UASTC supercompression unless one is given (`--zstd-level`).
pub const DEFAULT_ZSTD_LEVEL: i32 = 18;

/// How the chain's texels will be sampled, which picks the block format of [`Codec::Bc7`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// As stored (`pamip generate`): a normal map through X and Y (BC5; the shader rebuilds
    /// Z), one channel as it is (BC4), anything else as RGBA (BC7).
    Stored { normal_map: bool },
    /// As glTF samples it: RGB(A) whatever the image holds (BC7; a normal map keeps Z), except
    /// a one-channel image read through its red channel alone, as occlusion is (BC4).
    Gltf { red_only: bool },
}

impl Sampling {
    /// The block format of a chain with `channels` stored channels in `color`.
    pub fn block_format(self, channels: usize, color: ColorSpace) -> BlockFormat {
        match self {
            Sampling::Stored { normal_map } => BlockFormat::choose(channels, color, normal_map),
            Sampling::Gltf { red_only: true } if channels == 1 => BlockFormat::Bc4,
            Sampling::Gltf { .. } => BlockFormat::Bc7 {
                srgb: color == ColorSpace::Srgb,
            },
        }
    }
}

/// The encoders' settings every command shares (`--uastc-quality`, `--uastc-rdo`,
/// `--uastc-rdo-dict`, `--zstd-level`, `--etc1s-quality`, `--etc1s-level`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CodecSettings {
    pub uastc: uastc::UastcOptions,
    pub etc1s: etc1s::Etc1sOptions,
    /// zstd level of the UASTC supercompression, 1 to 22.
    pub zstd_level: i32,
}

impl Default for CodecSettings {
    fn default() -> Self {
        CodecSettings {
            uastc: uastc::UastcOptions::default(),
            etc1s: etc1s::Etc1sOptions::default(),
            zstd_level: DEFAULT_ZSTD_LEVEL,
        }
    }
}

impl CodecSettings {
    /// Refuses settings out of range ([`crate::Error::Usage`] naming the setting).
    pub fn check(&self) -> crate::Result<()> {
        if !(1..=22).contains(&self.zstd_level) {
            return Err(crate::Error::Usage(format!(
                "--zstd-level {} is out of range (1 to 22)",
                self.zstd_level
            )));
        }
        self.uastc.check()?;
        self.etc1s.check()?;
        Ok(())
    }
}

/// The GPU encoding of a run's chains (`--codec` and the encoders' settings).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CodecOptions {
    /// `None`: the container's default (uncompressed for KTX2, BC for DDS).
    pub codec: Option<Codec>,
    pub settings: CodecSettings,
}

impl CodecOptions {
    /// Refuses settings out of range, a Basis codec when a DDS file is asked for (`dds`), and
    /// UASTC's RDO with another codec, where it would change nothing ([`crate::Error::Usage`]
    /// naming the option).
    pub fn check(&self, dds: bool) -> crate::Result<()> {
        self.settings.check()?;
        match (self.settings.uastc.rdo, self.codec) {
            (Some(_), Some(Codec::Uastc)) | (None, _) => {}
            (Some(l), c) => {
                return Err(crate::Error::Usage(format!(
                    "--uastc-rdo {l} applies to --codec uastc only{}; use --codec uastc, or \
                     leave --uastc-rdo out",
                    match c {
                        Some(c) => format!(", not {c}"),
                        None => " (no --codec was given)".into(),
                    }
                )))
            }
        }
        match self.codec {
            Some(c) if dds && c.is_basis() => Err(basis_needs_ktx2(c)),
            _ => Ok(()),
        }
    }
}

/// A Basis codec asked for in a DDS file.
pub(crate) fn basis_needs_ktx2(codec: Codec) -> crate::Error {
    crate::Error::Usage(format!(
        "--codec {codec} needs --format ktx2 (DDS holds BC or uncompressed texels); use --codec bc7 or none with --format dds"
    ))
}

/// The chain `levels` (stored values, level 0 first) as a GPU reads it once encoded with
/// `codec`: every level encoded as [`crate::write::encode_chain`] would (block format by `sampling`,
/// `settings` for UASTC and ETC1S) and decoded back, with `levels`' channel count (BC5's Z
/// rebuilt from X and Y). [`Codec::None`] quantises to 8 bits. What `pamip eval --codec`
/// renders, and how the comparison with the Basis Universal CLI measures each level's error.
pub fn round_trip(
    levels: &[Image],
    color: ColorSpace,
    codec: Codec,
    settings: &CodecSettings,
    sampling: Sampling,
) -> crate::Result<Vec<Image>> {
    let Some(first) = levels.first() else {
        return Ok(Vec::new());
    };
    let channels = first.channels;
    let rgba: Vec<Vec<u8>> = match codec {
        Codec::None => levels.iter().map(to_rgba8).collect(),
        Codec::Bc7 => {
            let f = sampling.block_format(channels, color);
            let mut out: Vec<Vec<u8>> = bc::compress_chain(levels, f)
                .iter()
                .zip(levels)
                .map(|(b, l)| bc::decompress(b, l.width, l.height, f))
                .collect();
            if f == BlockFormat::Bc5 {
                out.iter_mut().for_each(|l| rebuild_z(l));
            }
            out
        }
        Codec::Uastc => {
            settings.check()?;
            let alpha = has_alpha(levels);
            uastc::encode(levels, color, &settings.uastc)?
                .iter()
                .map(|l| uastc::decode(l, alpha))
                .collect::<crate::Result<_>>()?
        }
        Codec::Etc1s => {
            settings.check()?;
            etc1s::decode(&etc1s::encode(levels, color, &settings.etc1s)?)?
        }
    };
    Ok(rgba
        .iter()
        .zip(levels)
        .map(|(t, l)| from_rgba8(t, l.width, l.height, channels))
        .collect())
}

/// BC5's X and Y (R, G as `(n + 1) / 2`) with `z = sqrt(1 - x^2 - y^2)` in B.
fn rebuild_z(rgba: &mut [u8]) {
    for t in rgba.chunks_exact_mut(4) {
        let (x, y) = (t[0] as f32 / 127.5 - 1.0, t[1] as f32 / 127.5 - 1.0);
        let z = (1.0 - x * x - y * y).max(0.0).sqrt();
        t[2] = quantize_u8(0.5 * (z + 1.0));
    }
}

/// RGBA8 texels as stored values with `channels` channels (the inverse of [`to_rgba8`]: grey
/// from R, alpha from A).
pub fn from_rgba8(rgba: &[u8], width: usize, height: usize, channels: usize) -> Image {
    let mut img = Image::new(width, height, channels);
    for (o, t) in img
        .data
        .chunks_exact_mut(channels)
        .zip(rgba.chunks_exact(4))
    {
        let f = |k: usize| t[k] as f32 / 255.0;
        match channels {
            1 => o[0] = f(0),
            2 => o.copy_from_slice(&[f(0), f(3)]),
            3 => o.copy_from_slice(&[f(0), f(1), f(2)]),
            _ => o.copy_from_slice(&[f(0), f(1), f(2), f(3)]),
        }
    }
    img
}

/// The stored values of a level as RGBA8: grey is replicated to RGB, alpha is 255 where the
/// level has none.
pub fn to_rgba8(level: &Image) -> Vec<u8> {
    let mut out = Vec::with_capacity(level.texels() * 4);
    for t in level.data.chunks_exact(level.channels.max(1)) {
        let q = |x: f32| quantize_u8(x);
        let rgba = match *t {
            [g] => [q(g), q(g), q(g), 255],
            [g, a] => [q(g), q(g), q(g), q(a)],
            [r, g, b] => [q(r), q(g), q(b), 255],
            [r, g, b, a, ..] => [q(r), q(g), q(b), q(a)],
            [] => [0, 0, 0, 255],
        };
        out.extend_from_slice(&rgba);
    }
    out
}

/// Whether any texel of any level has an alpha below 1 (as stored in 8 bits).
pub fn has_alpha(levels: &[Image]) -> bool {
    levels.iter().any(|l| {
        (l.channels == 2 || l.channels == 4)
            && l.data
                .chunks_exact(l.channels)
                .any(|t| quantize_u8(t[l.channels - 1]) < 255)
    })
}

/// RGBA8 texels of a `w x h` level repeated into whole 4x4 blocks (edge texels extend into the
/// padding, so a block's endpoints stay those of its real texels).
pub(crate) fn pad_to_blocks(
    rgba: &[u8],
    w: usize,
    h: usize,
    comps: usize,
) -> (Vec<u8>, usize, usize) {
    let (pw, ph) = (w.div_ceil(4) * 4, h.div_ceil(4) * 4);
    if (pw, ph) == (w, h) {
        return (rgba.to_vec(), pw, ph);
    }
    let mut out = vec![0u8; pw * ph * comps];
    for y in 0..ph {
        let sy = y.min(h - 1);
        for x in 0..pw {
            let sx = x.min(w - 1);
            let s = (sy * w + sx) * comps;
            let d = (y * pw + x) * comps;
            out[d..d + comps].copy_from_slice(&rgba[s..s + comps]);
        }
    }
    (out, pw, ph)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codec_names_round_trip() {
        for n in Codec::NAMES {
            assert_eq!(n.parse::<Codec>().unwrap().name(), n);
        }
        assert!("bc1".parse::<Codec>().is_err());
    }

    #[test]
    fn padding_repeats_edges() {
        let rgba: Vec<u8> = (0..8).map(|i| i as u8).collect();
        let (p, w, h) = pad_to_blocks(&rgba, 2, 1, 4);
        assert_eq!((w, h), (4, 4));
        // Row 3, column 3 repeats texel (1, 0).
        let t = (3 * 4 + 3) * 4;
        assert_eq!(&p[t..t + 4], &rgba[4..8]);
    }

    #[test]
    fn grey_alpha_to_rgba() {
        let img = Image {
            width: 1,
            height: 1,
            channels: 2,
            data: vec![0.5, 0.25],
        };
        assert_eq!(to_rgba8(&img), vec![128, 128, 128, 64]);
        assert!(has_alpha(&[img]));
    }
}
