//! The files a chain becomes ([`FileFormat`]): PNG (one file per level), KTX2 and DDS (the
//! whole chain in one file, its texels as [`encode_chain`] encodes them), and the one output
//! stage every command writes through ([`OutputPlan`]).
//!
//! The last layer of the output side: texel formats and block encoders ([`crate::encode`])
//! come first, containers here take their blocks.
//!
//! Writers receive *stored* values: already sRGB-encoded where the texture is sRGB, in `[0, 1]`
//! for the normalised formats (any float for [`BitDepth::F32`](crate::texture::BitDepth)).
//! Integer outputs are quantised by rounding to nearest after clamping to `[0, 1]`
//! ([`quantize_u8`], [`quantize_u16`]); NaN becomes 0.
//!
//! Every file is written with [`atomic_write`]: a reader never sees a half-written output, and
//! an existing file is either replaced whole or left untouched.

mod chain;
pub mod dds;
pub mod ktx2;
pub mod ktx2_block;
mod plan;
pub mod png;
mod staging;

pub use self::chain::{encode_chain, Encoded};
pub use self::ktx2::{encode_ktx2, write_ktx2};
pub use self::plan::{resolve_path, OutputPlan};
pub use self::png::{encode_png, write_png};
pub use self::staging::{exit_interrupted, Batch};
pub use pamip_core::texture::{quantize_u16, quantize_u8};

use std::io;
use std::path::Path;

use crate::error::{Error, Result};
use crate::image::Image;
use pamip_core::texture::StoredFormat;

/// Writes `bytes` to `path` atomically.
///
/// The bytes go to a temporary file `.<file>.tmp-<pid>-<counter>` in the same directory, which is
/// flushed to disk (`fsync`) and then renamed over `path`. The parent directory is created when
/// missing. On any failure the temporary file is removed, `path` is left as it was, and the error
/// is [`Error::Output`] naming `path`.
///
/// When `path` already exists its permissions are carried over to the new file. A symbolic link
/// at `path` is replaced by a regular file (the link's target is not modified). A character
/// device at `path` (such as `/dev/null`), or a link to one, is written through instead; a
/// FIFO, socket, block device or directory (or a link to one) is refused with nothing written
/// (see [`writes_through`]).
///
/// The temporary file is registered so that an interrupt ([`exit_interrupted`]) removes it; to
/// replace several files together, use a [`Batch`].
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let fail = |e: io::Error| Error::output(path, e);
    match staging::special(path) {
        Some(staging::Special::Device) => return staging::write_through(path, bytes).map_err(fail),
        Some(staging::Special::Refused(what)) => return Err(staging::refused(path, &what)),
        None => {}
    }
    let tmp = staging::temp_name(path).map_err(fail)?;
    let dir = staging::parent(path);
    let made = staging::create_dirs(&dir).map_err(fail)?;
    let file = match staging::create_temp(&tmp) {
        Ok(f) => f,
        Err(e) => {
            staging::remove_empty_dirs(&made);
            return Err(fail(e));
        }
    };
    match staging::fill_temp(file, path, bytes).and_then(|()| staging::rename_temp(&tmp, path)) {
        Ok(()) => {
            staging::sync_dir(&dir);
            Ok(())
        }
        Err(e) => {
            staging::remove_temp(&tmp);
            staging::remove_empty_dirs(&made);
            Err(fail(e))
        }
    }
}

/// Whether an output at `path` is written through rather than replaced: `path` is an existing
/// character device (such as `/dev/null`) or a symbolic link to one. Such an output gets its
/// bytes at the commit and stays the device it was; pamip never replaces a file that is not a
/// regular one, and refuses FIFOs, sockets and block devices as outputs.
pub fn writes_through(path: &Path) -> bool {
    staging::special(path) == Some(staging::Special::Device)
}

/// The files a chain is written as (`--format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FileFormat {
    /// Every level as its own PNG: `<stem>.<method>.mip<l>.png`.
    Png,
    /// The whole chain in one KTX2 file: `<stem>.<method>.ktx2`.
    Ktx2,
    /// The whole chain in one DDS file (DX10 header): `<stem>.<method>.dds`.
    Dds,
}

pamip_core::named_values!(
    FileFormat,
    "format",
    Or,
    [Png = "png", Ktx2 = "ktx2", Dds = "dds"]
);

impl FileFormat {
    /// The file name extension: the format's name.
    pub fn extension(self) -> &'static str {
        self.name()
    }
}

/// Checks that `image` is a non-empty image whose channels match `format`.
pub(crate) fn check_level(image: &Image, format: StoredFormat, what: &str) -> Result<()> {
    if !(1..=4).contains(&format.channels) {
        return Err(Error::Usage(format!(
            "{what}: {} channels (expected 1 to 4)",
            format.channels
        )));
    }
    if image.channels != format.channels {
        return Err(Error::Usage(format!(
            "{what}: image has {} channels but the output format has {}",
            image.channels, format.channels
        )));
    }
    if image.width == 0 || image.height == 0 {
        return Err(Error::Usage(format!(
            "{what}: empty image ({}x{})",
            image.width, image.height
        )));
    }
    if u32::try_from(image.width).is_err() || u32::try_from(image.height).is_err() {
        return Err(Error::Usage(format!(
            "{what}: {}x{} is too large for the output format",
            image.width, image.height
        )));
    }
    let expected = image
        .width
        .checked_mul(image.height)
        .and_then(|n| n.checked_mul(image.channels));
    if expected != Some(image.data.len()) {
        return Err(Error::Usage(format!(
            "{what}: {}x{}x{} image holds {} samples",
            image.width,
            image.height,
            image.channels,
            image.data.len()
        )));
    }
    Ok(())
}
