//! Textures as they are stored (bit depth, channels, colour space) and in working form.
//!
//! Loading lives in pamip-io (`pamip::texture::load`); this module fixes the conversions between stored
//! values and the working values that every method filters (docs/design.md section 6).

use crate::color::{linear_to_srgb, srgb_to_linear, ColorSpace};
use crate::image::Image;

/// How the texels of the input file are stored; outputs use the same where the format allows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BitDepth {
    U8,
    U16,
    F32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct StoredFormat {
    pub depth: BitDepth,
    /// 1 (grey), 2 (grey-alpha), 3 (RGB) or 4 (RGBA).
    pub channels: usize,
}

impl StoredFormat {
    pub fn has_alpha(&self) -> bool {
        self.channels == 2 || self.channels == 4
    }

    /// The colour space used when the user does not say: sRGB for 8-bit images (how PNG and
    /// JPEG colour is stored), linear for 16-bit and float data.
    pub fn default_color(&self) -> ColorSpace {
        match self.depth {
            BitDepth::U8 => ColorSpace::Srgb,
            BitDepth::U16 | BitDepth::F32 => ColorSpace::Linear,
        }
    }

    fn is_alpha(&self, c: usize) -> bool {
        self.has_alpha() && c == self.channels - 1
    }
}

/// A texture ready for filtering: working values (linear light when `color` is sRGB).
#[derive(Clone, Debug)]
pub struct Texture {
    pub image: Image,
    pub format: StoredFormat,
    pub color: ColorSpace,
    /// The stored level 0 of a float sRGB texture, as given: the sRGB curve in `f32` does not
    /// invert exactly, so [`Texture::to_stored`] gives these values back for the working level
    /// 0 (level 0 of every output is the input, bit for bit). `None` for every other texture
    /// (8- and 16-bit values round-trip exactly once quantised; linear ones are not converted).
    pub stored_level0: Option<std::sync::Arc<Image>>,
}

impl Texture {
    /// Builds a texture from stored values in `[0, 1]` (or any float for `F32`).
    pub fn from_stored(mut image: Image, format: StoredFormat, color: ColorSpace) -> Self {
        let mut stored_level0 = None;
        if color == ColorSpace::Srgb {
            if format.depth == BitDepth::F32 {
                stored_level0 = Some(std::sync::Arc::new(image.clone()));
            }
            convert(&mut image, &format, srgb_to_linear);
        }
        Texture {
            image,
            format,
            color,
            stored_level0,
        }
    }

    /// A texture of working values `image` (no conversion).
    pub fn from_working(image: Image, format: StoredFormat, color: ColorSpace) -> Self {
        Texture {
            image,
            format,
            color,
            stored_level0: None,
        }
    }

    /// Stored values of a working-form level, clamped to `[0, 1]` for normalised formats (a
    /// float sRGB texture's values past 1 follow the curve's formula, unclamped). The working
    /// level 0 of a float sRGB texture gives its stored values back exactly.
    pub fn to_stored(&self, level: &Image) -> Image {
        if self.color == ColorSpace::Srgb {
            if let Some(l0) = self.stored_level0.as_deref() {
                if self.is_stored_level0(level, l0) {
                    return l0.clone();
                }
            }
        }
        let mut out = level.clone();
        let float = self.format.depth == BitDepth::F32;
        if self.color == ColorSpace::Srgb {
            if float {
                convert(&mut out, &self.format, linear_to_srgb);
            } else {
                convert(&mut out, &self.format, |x| {
                    linear_to_srgb(x.clamp(0.0, 1.0))
                });
            }
        }
        if !float {
            out.data.iter_mut().for_each(|x| *x = x.clamp(0.0, 1.0));
        }
        out
    }

    /// Whether `level` is the working form of the stored level 0 `l0` (bit for bit).
    fn is_stored_level0(&self, level: &Image, l0: &Image) -> bool {
        if (level.width, level.height, level.channels) != (l0.width, l0.height, l0.channels) {
            return false;
        }
        let ch = level.channels.max(1);
        level
            .data
            .iter()
            .zip(&l0.data)
            .enumerate()
            .all(|(i, (&w, &x))| {
                let back = if self.format.is_alpha(i % ch) {
                    x
                } else {
                    srgb_to_linear(x)
                };
                w.to_bits() == back.to_bits()
            })
    }

    /// The range a working value may take so that the stored value is representable
    /// (`[0, 1]` for normalised formats in either colour space; unbounded for float).
    pub fn storable_range(&self) -> (f32, f32) {
        match self.format.depth {
            BitDepth::F32 => (f32::NEG_INFINITY, f32::INFINITY),
            _ => (0.0, 1.0),
        }
    }
}

fn convert(image: &mut Image, format: &StoredFormat, f: impl Fn(f32) -> f32) {
    let ch = image.channels;
    for (i, x) in image.data.iter_mut().enumerate() {
        if !format.is_alpha(i % ch) {
            *x = f(*x);
        }
    }
}

/// `round(clamp(x, 0, 1) * 255)`: a normalised stored value as 8 bits; NaN maps to 0.
pub fn quantize_u8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// `round(clamp(x, 0, 1) * 65535)`: a normalised stored value as 16 bits; NaN maps to 0.
pub fn quantize_u16(x: f32) -> u16 {
    (x.clamp(0.0, 1.0) * 65535.0).round() as u16
}
