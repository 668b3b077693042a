//! Decoding texture images: PNG (8 and 16 bit; grey, grey-alpha, RGB, RGBA), JPEG and OpenEXR
//! (float; RGB, RGBA, and one channel or one with `A` as grey and grey-alpha), recognised by
//! their content, not their file name. Float samples must be finite and within
//! [`crate::limits::MAX_FLOAT_SAMPLE`].

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};

use super::{BitDepth, StoredFormat, Texture};
use crate::color::ColorSpace;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::mesh::TextureRef;

/// The largest width and height accepted.
pub use crate::limits::MAX_TEXTURE_SIZE;

/// What the header of a texture says, before it is decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureInfo {
    pub width: usize,
    pub height: usize,
    /// The stored format the decoded texture will have.
    pub format: StoredFormat,
    /// Bytes of the encoded image (held while it is decoded).
    pub encoded_bytes: u64,
}

/// Decodes the texture a mesh file refers to. `color` overrides the colour space implied by
/// the stored format (sRGB for 8-bit data, linear otherwise). Errors name the image file, or
/// for embedded images the `name` of the reference (`<mesh file>#<image>`).
pub fn load_texture(source: &TextureRef, color: Option<ColorSpace>) -> Result<Texture> {
    load_texture_checked(source, color, &mut |_| Ok(()))
}

/// [`load_texture`], with `check` called on the header's [`TextureInfo`] after the size limits
/// and before anything large is allocated; its error stops the load.
pub fn load_texture_checked(
    source: &TextureRef,
    color: Option<ColorSpace>,
    check: &mut dyn FnMut(&TextureInfo) -> Result<()>,
) -> Result<Texture> {
    match source {
        TextureRef::File(path) => {
            let bytes = crate::input::read_input(path)?;
            decode(path, &bytes, color, check)
        }
        TextureRef::Embedded { name, bytes } => decode(&PathBuf::from(name), bytes, color, check),
    }
}

/// What the header of the texture `source` says (size, stored format, encoded bytes), without
/// decoding it; the size limits are checked.
pub fn read_info(source: &TextureRef) -> Result<TextureInfo> {
    let mut info = None;
    let stop = || Error::Internal("header read".into());
    let r = load_texture_checked(source, None, &mut |i| {
        info = Some(*i);
        Err(stop())
    });
    match (r, info) {
        (_, Some(i)) => Ok(i),
        (Err(e), None) => Err(e),
        (Ok(_), None) => Err(Error::Internal("the decoder gave no header".into())),
    }
}

/// Decodes an image file (see [`load_texture`]).
pub fn load_texture_file(path: &Path, color: Option<ColorSpace>) -> Result<Texture> {
    load_texture_checked(
        &TextureRef::File(path.to_path_buf()),
        color,
        &mut |_| Ok(()),
    )
}

/// Refuses an image whose header gives an empty size or one beyond [`MAX_TEXTURE_SIZE`],
/// before it is decoded.
fn check_header_size(path: &Path, w: usize, h: usize) -> Result<()> {
    if w == 0 || h == 0 {
        return Err(Error::input(
            path,
            format!("the image is empty ({w} x {h} texels)"),
        ));
    }
    if w > MAX_TEXTURE_SIZE || h > MAX_TEXTURE_SIZE {
        return Err(Error::input(
            path,
            format!(
                "texture is {w}x{h}; the largest supported is {MAX_TEXTURE_SIZE} x {MAX_TEXTURE_SIZE}"
            ),
        ));
    }
    Ok(())
}

fn unsupported(path: &Path, detail: impl std::fmt::Display) -> Error {
    let detail = detail.to_string().replace(['\n', '\r'], " ");
    Error::input(
        path,
        format!(
            "not a supported image (PNG, JPEG or OpenEXR): {}",
            detail.trim()
        ),
    )
}

fn decode(
    path: &Path,
    bytes: &[u8],
    color: Option<ColorSpace>,
    check: &mut dyn FnMut(&TextureInfo) -> Result<()>,
) -> Result<Texture> {
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| unsupported(path, e))?;
    match reader.format() {
        Some(ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::OpenExr) => {}
        Some(other) => return Err(unsupported(path, format!("the content is {other:?}"))),
        None => {
            return Err(unsupported(
                path,
                "the format could not be determined from the content",
            ))
        }
    }
    // The size is checked below, before anything large is allocated.
    reader.no_limits();
    let exr = reader.format() == Some(ImageFormat::OpenExr);
    let decoder = match reader.into_decoder() {
        Ok(d) => d,
        // `image` reads RGB(A) EXR only: one channel is grey, as a grey PNG is.
        Err(e) if exr => return decode_exr_grey(path, bytes, color, check, e),
        Err(e) => return Err(unsupported(path, e)),
    };
    let (w, h) = decoder.dimensions();
    let (w, h) = (w as usize, h as usize);
    check_header_size(path, w, h)?;
    check(&TextureInfo {
        width: w,
        height: h,
        format: stored_format(decoder.color_type()),
        encoded_bytes: bytes.len() as u64,
    })?;
    let img = DynamicImage::from_decoder(decoder).map_err(|e| unsupported(path, e))?;
    let (data, depth, channels) = stored_values(img);
    let image = Image {
        width: w,
        height: h,
        channels,
        data,
    };
    if image.data.len() != w * h * channels {
        return Err(unsupported(
            path,
            "the decoder returned a wrong number of samples",
        ));
    }
    let format = StoredFormat { depth, channels };
    finish(path, image, format, color)
}

/// The texture of decoded stored values, float samples checked first.
fn finish(
    path: &Path,
    image: Image,
    format: StoredFormat,
    color: Option<ColorSpace>,
) -> Result<Texture> {
    let color = color.unwrap_or(format.default_color());
    if format.depth == BitDepth::F32 {
        crate::limits::check_float_samples(
            path,
            &image.data,
            image.width,
            image.channels,
            color == ColorSpace::Srgb,
        )?;
    }
    Ok(Texture::from_stored(image, format, color))
}

/// An OpenEXR image without R, G and B (which `image` refuses with `refused`): one channel
/// (any name) is grey, one channel with `A` grey-alpha; anything else keeps `refused`.
fn decode_exr_grey(
    path: &Path,
    bytes: &[u8],
    color: Option<ColorSpace>,
    check: &mut dyn FnMut(&TextureInfo) -> Result<()>,
    refused: image::ImageError,
) -> Result<Texture> {
    use exr::prelude::{ReadChannels, ReadLayers};
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| unsupported(path, format!("Format error decoding OpenExr: {e}")))?;
    let Some(header) = meta.headers.iter().find(|h| !h.deep) else {
        return Err(unsupported(path, refused));
    };
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let grey = match names.as_slice() {
        [_] => true,
        [a, b] if a == "A" || b == "A" => false,
        _ => {
            return Err(unsupported(
                path,
                format!(
                    "its channels are {}; pamip reads R, G, B (and A), one channel (grey) or \
                     one channel with A (grey-alpha)",
                    names.join(", ")
                ),
            ))
        }
    };
    let (w, h) = (header.layer_size.width(), header.layer_size.height());
    check_header_size(path, w, h)?;
    let channels = if grey { 1 } else { 2 };
    check(&TextureInfo {
        width: w,
        height: h,
        format: StoredFormat {
            depth: BitDepth::F32,
            channels,
        },
        encoded_bytes: bytes.len() as u64,
    })?;
    let img = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| unsupported(path, format!("Format error decoding OpenExr: {e}")))?;
    let layer = &img.layer_data;
    let (lw, lh) = (layer.size.width(), layer.size.height());
    let list = &layer.channel_data.list;
    // Grey first, alpha last (EXR sorts channels by name).
    let mut order: Vec<usize> = (0..list.len()).collect();
    order.sort_by_key(|&k| list[k].name.to_string() == "A");
    if (lw, lh) != (w, h) || order.len() != channels {
        return Err(unsupported(
            path,
            "the layer's size or channels differ from its header's",
        ));
    }
    let planes: Vec<Vec<f32>> = order
        .iter()
        .map(|&k| list[k].sample_data.values_as_f32().collect())
        .collect();
    if planes.iter().any(|p| p.len() != w * h) {
        return Err(unsupported(
            path,
            "the decoder returned a wrong number of samples",
        ));
    }
    let mut data = Vec::with_capacity(w * h * channels);
    for i in 0..w * h {
        data.extend(planes.iter().map(|p| p[i]));
    }
    let image = Image {
        width: w,
        height: h,
        channels,
        data,
    };
    let format = StoredFormat {
        depth: BitDepth::F32,
        channels,
    };
    finish(path, image, format, color)
}

/// The format [`stored_values`] will give an image of this colour type.
fn stored_format(c: image::ColorType) -> StoredFormat {
    use image::ColorType as C;
    let (depth, channels) = match c {
        C::L8 => (BitDepth::U8, 1),
        C::La8 => (BitDepth::U8, 2),
        C::Rgb8 => (BitDepth::U8, 3),
        C::Rgba8 => (BitDepth::U8, 4),
        C::L16 => (BitDepth::U16, 1),
        C::La16 => (BitDepth::U16, 2),
        C::Rgb16 => (BitDepth::U16, 3),
        C::Rgba16 => (BitDepth::U16, 4),
        C::Rgb32F => (BitDepth::F32, 3),
        _ => (BitDepth::F32, 4),
    };
    StoredFormat { depth, channels }
}

/// A stored 8-bit sample as the working code reads it (`x / 255`): for images read and arrays
/// given ([`crate::arrays`]) alike.
pub(crate) fn unorm8(x: u8) -> f32 {
    x as f32 / 255.0
}

/// A stored 16-bit sample as the working code reads it (`x / 65535`).
pub(crate) fn unorm16(x: u16) -> f32 {
    x as f32 / 65535.0
}

/// The stored samples as `f32` (u8 / 255, u16 / 65535, float as is), channels as stored.
fn stored_values(img: DynamicImage) -> (Vec<f32>, BitDepth, usize) {
    fn norm8(v: Vec<u8>) -> Vec<f32> {
        v.into_iter().map(unorm8).collect()
    }
    fn norm16(v: Vec<u16>) -> Vec<f32> {
        v.into_iter().map(unorm16).collect()
    }
    match img {
        DynamicImage::ImageLuma8(b) => (norm8(b.into_raw()), BitDepth::U8, 1),
        DynamicImage::ImageLumaA8(b) => (norm8(b.into_raw()), BitDepth::U8, 2),
        DynamicImage::ImageRgb8(b) => (norm8(b.into_raw()), BitDepth::U8, 3),
        DynamicImage::ImageRgba8(b) => (norm8(b.into_raw()), BitDepth::U8, 4),
        DynamicImage::ImageLuma16(b) => (norm16(b.into_raw()), BitDepth::U16, 1),
        DynamicImage::ImageLumaA16(b) => (norm16(b.into_raw()), BitDepth::U16, 2),
        DynamicImage::ImageRgb16(b) => (norm16(b.into_raw()), BitDepth::U16, 3),
        DynamicImage::ImageRgba16(b) => (norm16(b.into_raw()), BitDepth::U16, 4),
        DynamicImage::ImageRgb32F(b) => (b.into_raw(), BitDepth::F32, 3),
        DynamicImage::ImageRgba32F(b) => (b.into_raw(), BitDepth::F32, 4),
        other => (other.into_rgba32f().into_raw(), BitDepth::F32, 4),
    }
}
