//! glTF documents as stored: the JSON plus an optional binary chunk. Reading `.gltf` and
//! `.glb`, writing either, and the external files an asset refers to.

use std::path::{Component, Path, PathBuf};

use serde_json::Value;

use crate::error::{Error, Result};

/// A glTF asset as stored: its JSON and, for GLB, the binary chunk.
#[derive(Clone, Debug)]
pub struct Document {
    pub json: Value,
    /// The GLB `BIN` chunk (the data of `buffers[0]` when that buffer has no `uri`).
    pub bin: Option<Vec<u8>>,
}

/// Whether an output at `path` is a GLB file: by extension (case-insensitive), or when `path`
/// is a character device written through (`--out /dev/null`: one file, nothing beside it).
pub fn is_glb(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
        || crate::write::writes_through(path)
}

/// Reads a `.gltf` (JSON) or `.glb` (binary) asset from its bytes (recognised by content).
pub fn read(path: &Path, bytes: &[u8]) -> Result<Document> {
    if bytes.starts_with(b"glTF") {
        let glb = ::gltf::binary::Glb::from_slice(bytes)
            .map_err(|e| Error::input(path, format!("malformed GLB: {e}")))?;
        let json: Value = serde_json::from_slice(&glb.json)
            .map_err(|e| Error::input(path, format!("GLB JSON chunk: {e}")))?;
        Ok(Document {
            json,
            bin: glb.bin.map(|b| b.into_owned()),
        })
    } else {
        let json: Value = serde_json::from_slice(bytes)
            .map_err(|e| Error::input(path, format!("not glTF JSON: {e}")))?;
        Ok(Document { json, bin: None })
    }
}

impl Document {
    /// The asset as GLB bytes (the JSON compact, chunks padded as the format requires).
    pub fn to_glb(&self) -> Result<Vec<u8>> {
        let json = serde_json::to_vec(&self.json)
            .map_err(|e| Error::Internal(format!("glTF JSON: {e}")))?;
        let glb = ::gltf::binary::Glb {
            header: ::gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length: 0, // computed by the writer
            },
            json: json.into(),
            bin: self.bin.as_deref().map(Into::into),
        };
        glb.to_vec()
            .map_err(|e| Error::encode("GLB", e.to_string()))
    }

    /// The JSON as `.gltf` text (pretty-printed).
    pub fn to_gltf_text(&self) -> Result<Vec<u8>> {
        let mut out = serde_json::to_vec_pretty(&self.json)
            .map_err(|e| Error::Internal(format!("glTF JSON: {e}")))?;
        out.push(b'\n');
        Ok(out)
    }

    /// Appends `bytes` to the binary chunk (aligned to 4 bytes) as a new buffer view of
    /// buffer 0, creating that buffer (as the first one, renumbering the others) when the
    /// asset has no binary chunk yet. Returns the buffer view's index.
    pub fn append_to_bin(&mut self, bytes: &[u8]) -> usize {
        if self.bin.is_none() {
            self.bin = Some(Vec::new());
            let buffers = array(&mut self.json, "buffers");
            buffers.insert(0, serde_json::json!({"byteLength": 0}));
            // Every reference to a buffer moves up by one.
            for view in array(&mut self.json, "bufferViews").iter_mut() {
                bump(view.get_mut("buffer"));
                bump(
                    view.get_mut("extensions")
                        .and_then(|e| e.get_mut("EXT_meshopt_compression"))
                        .and_then(|e| e.get_mut("buffer")),
                );
            }
        }
        let bin = self.bin.as_mut().expect("created above");
        bin.resize(bin.len().next_multiple_of(4), 0);
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        let len = bin.len();
        self.json["buffers"][0]["byteLength"] = Value::from(len);
        let views = array(&mut self.json, "bufferViews");
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}),
        );
        views.len() - 1
    }
}

/// `json[key]` as an array, created when missing.
pub(crate) fn array<'a>(json: &'a mut Value, key: &str) -> &'a mut Vec<Value> {
    if !json[key].is_array() {
        json[key] = Value::Array(Vec::new());
    }
    json[key].as_array_mut().expect("made an array above")
}

/// Adds one to a buffer index.
fn bump(v: Option<&mut Value>) {
    if let Some(v) = v {
        if let Some(i) = v.as_u64() {
            *v = Value::from(i + 1);
        }
    }
}

/// A URI of the asset that names a file (not `data:`, not another scheme), percent-decoded.
pub fn file_uri(uri: &str) -> Option<PathBuf> {
    if uri.starts_with("data:") || uri.contains("://") {
        return None;
    }
    Some(PathBuf::from(percent_decode(uri)))
}

fn percent_decode(uri: &str) -> String {
    String::from_utf8_lossy(&crate::uri::percent_decode(uri)).into_owned()
}

/// The files an asset refers to (buffers and images with relative or file URIs), as
/// `(uri as written, path relative to the asset's directory)`.
pub fn external_files(json: &Value) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    for key in ["buffers", "images"] {
        for item in json[key].as_array().into_iter().flatten() {
            if let Some(uri) = item["uri"].as_str() {
                if let Some(p) = file_uri(uri) {
                    out.push((uri.to_string(), p));
                }
            }
        }
    }
    out
}

/// The files that `file:` URIs of buffers and images name (which [`external_files`] leaves
/// out), spelled every way the mesh loader may read them: `file://<path>` and `file:<path>`,
/// percent-decoded or not, relative ones below `base`. Outputs must not land on any of them.
pub fn scheme_files(json: &Value, base: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for key in ["buffers", "images"] {
        for item in json[key].as_array().into_iter().flatten() {
            let Some(uri) = item["uri"].as_str() else {
                continue;
            };
            let Some(rest) = uri
                .strip_prefix("file://")
                .or_else(|| uri.strip_prefix("file:"))
            else {
                continue;
            };
            out.push(base.join(rest));
            out.push(base.join(percent_decode(rest)));
        }
    }
    out
}

/// Whether a relative path stays inside its base directory (no `..`, not absolute).
pub fn stays_inside(p: &Path) -> bool {
    p.components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
}
