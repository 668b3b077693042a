//! Reading input files: the one reader of every file pamip reads (meshes, material libraries,
//! glTF buffers, images, manifests).

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::limits::format_bytes;

/// The largest input file (mesh, material library, buffer, image) read: 4 GiB.
pub const MAX_INPUT_BYTES: u64 = 1 << 32;

/// Reads an input file whole: only regular files (a device such as `/dev/zero` or a FIFO would
/// never end, or block), at most [`MAX_INPUT_BYTES`]. The error is one line naming `path`.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    read_bounded(path).map_err(|m| Error::input(path, m))
}

/// [`read_input`] with the message alone.
pub fn read_bounded(path: &Path) -> std::result::Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "a device, FIFO or socket"
        };
        return Err(format!("cannot read: not a regular file ({what})"));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(format!(
            "the file has {} bytes; inputs may have at most {} ({})",
            meta.len(),
            MAX_INPUT_BYTES,
            format_bytes(MAX_INPUT_BYTES)
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(format!(
            "the file grew past {} while it was read",
            format_bytes(MAX_INPUT_BYTES)
        ));
    }
    Ok(bytes)
}
