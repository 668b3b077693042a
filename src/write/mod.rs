//! Output writers: PNG (one file per level) and KTX2 (the whole chain in one file).
//!
//! Writers receive *stored* values: already sRGB-encoded where the texture is sRGB, in `[0, 1]`
//! for the normalised formats (any float for [`BitDepth::F32`](crate::texture::BitDepth)).
//! Integer outputs are quantised by rounding to nearest after clamping to `[0, 1]`
//! ([`quantize_u8`], [`quantize_u16`]); NaN becomes 0.
//!
//! Every file is written with [`atomic_write`]: a reader never sees a half-written output, and
//! an existing file is either replaced whole or left untouched.

pub mod ktx2;
pub mod png;

pub use self::ktx2::{encode_ktx2, write_ktx2};
pub use self::png::{encode_png, write_png};

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::texture::StoredFormat;

/// Distinguishes the temporary files of concurrent writes from one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically.
///
/// The bytes go to a temporary file `.<file>.tmp-<pid>-<counter>` in the same directory, which is
/// flushed to disk (`fsync`) and then renamed over `path`. The parent directory is created when
/// missing. On any failure the temporary file is removed, `path` is left as it was, and the error
/// is [`Error::Output`] naming `path`.
///
/// When `path` already exists its permissions are carried over to the new file. A symbolic link
/// at `path` is replaced by a regular file (the link's target is not modified).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let fail = |e: io::Error| Error::output(path, e);
    let name = path.file_name().ok_or_else(|| {
        fail(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&dir).map_err(fail)?;

    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".tmp-{}-{}",
        std::process::id(),
        TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = dir.join(tmp_name);

    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(fail)?;
    match write_and_rename(file, &tmp, path, bytes) {
        Ok(()) => {
            sync_dir(&dir);
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(fail(e))
        }
    }
}

fn write_and_rename(mut file: File, tmp: &Path, path: &Path, bytes: &[u8]) -> io::Result<()> {
    file.write_all(bytes)?;
    if let Ok(meta) = fs::metadata(path) {
        if meta.is_file() {
            // Best effort: a file we may not chmod is still replaced.
            let _ = file.set_permissions(meta.permissions());
        }
    }
    file.sync_all()?;
    drop(file);
    fs::rename(tmp, path)
}

/// Makes the rename durable on Unix; failures are ignored (some file systems refuse it).
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// `round(clamp(x, 0, 1) * 255)`; NaN maps to 0.
pub fn quantize_u8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// `round(clamp(x, 0, 1) * 65535)`; NaN maps to 0.
pub fn quantize_u16(x: f32) -> u16 {
    (x.clamp(0.0, 1.0) * 65535.0).round() as u16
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
