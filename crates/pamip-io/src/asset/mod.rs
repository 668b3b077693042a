//! A glTF asset in, a glTF asset out: every texture's mip chain made over the surface it is
//! mapped onto, and stored in a container that carries the chain to the GPU (`pamip gltf`).
//!
//! For each texture the materials use, [`roles`] says how to process it (sRGB colour, linear
//! data, normal map); its sampler gives the edge modes (`wrapS` and `wrapT` apart); the mesh
//! loader ([`crate::mesh::gltf`]) gathers the triangles of every primitive, in every node,
//! whose material uses it, through the `TEXCOORD_n` its texture info names. Textures that share
//! an image, edge modes and processing share one chain, made over all their surfaces.
//!
//! The output is a new asset: each processed texture gets an extension naming the new image,
//! and keeps its PNG/JPEG `source` as the fallback; nothing else changes.
//!
//! | codec | new image | texture extension |
//! | --- | --- | --- |
//! | `uastc` | KTX2, Basis Universal UASTC, zstd-supercompressed | `KHR_texture_basisu` |
//! | `bc7` | DDS: BC7 (sRGB for colour, UNORM for data and normals), BC4 for one-channel occlusion | `MSFT_texture_dds` |
//! | `none` | DDS, uncompressed `R8G8B8A8` (`_SRGB` for colour) | `MSFT_texture_dds` |
//!
//! (glTF normal maps are sampled as RGB, so the glTF output keeps Z and uses BC7 rather than
//! the two-channel BC5 of `pamip generate --format dds --normal-map`.)
//!
//! A `.glb` output carries the new images in its binary chunk; a `.gltf` output writes them
//! beside it (`<output stem>_<image>.ktx2`), writes a GLB input's binary chunk as
//! `<output stem>.bin`, and copies the files the input refers to when the output is in
//! another directory.
//!
//! ```no_run
//! use pamip_io::asset::{process_gltf, GltfOptions};
//! use std::path::Path;
//!
//! let report = process_gltf(Path::new("scene.glb"), Path::new("scene.pamip.glb"), &GltfOptions::default())?;
//! for image in &report.images {
//!     println!("textures {:?}: {} {}x{}, {} levels", image.textures, image.role, image.width, image.height, image.levels);
//! }
//! # Ok::<(), pamip_io::Error>(())
//! ```

pub mod container;
pub mod roles;
pub mod sample;
pub mod verify;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::Value;

use crate::channels::{AlphaMode, Channels};
use crate::color::ColorSpace;
use crate::edge::{EdgeMode, Edges};
use crate::encode::uastc::UastcOptions;
use crate::encode::{self, BlockFormat, Codec};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::measure::SurfaceMeasure;
use crate::mesh::{LoadOptions, Mesh, TextureRef};
use crate::method::{Method, MipBuilder};
use crate::texture::load_texture;
use crate::write::dds::DdsFormat;
use crate::write::ktx2_block::BlockKind;
use container::array;
use roles::{Class, Role};

/// The glTF extension of each codec.
pub const KHR_TEXTURE_BASISU: &str = "KHR_texture_basisu";
pub const MSFT_TEXTURE_DDS: &str = "MSFT_texture_dds";

/// How `pamip gltf` processes an asset.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GltfOptions {
    #[serde(with = "method_name")]
    pub method: Method,
    pub codec: Codec,
    /// For colour textures with alpha.
    pub alpha: AlphaMode,
    /// Alpha-coverage reference for base-colour textures with alpha, for every material
    /// (overrides `mask_coverage`).
    pub alpha_coverage: Option<f32>,
    /// Base-colour textures of `MASK` materials keep the alpha-test coverage of level 0 at
    /// every level, with the material's `alphaCutoff` as the reference.
    pub mask_coverage: bool,
    pub uastc: UastcOptions,
    /// zstd level of the UASTC supercompression (1 to 22).
    pub zstd_level: i32,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            method: Method::PamBox,
            codec: Codec::Uastc,
            alpha: AlphaMode::Straight,
            alpha_coverage: None,
            mask_coverage: true,
            uastc: UastcOptions::default(),
            zstd_level: 18,
        }
    }
}

/// A [`Method`] in JSON: its command-line name.
mod method_name {
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    use crate::method::Method;

    pub fn serialize<S: Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(m.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
        String::deserialize(d)?.parse().map_err(D::Error::custom)
    }
}

/// One chain made for an asset.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ImageReport {
    /// The textures that use it (indices into `textures`).
    pub textures: Vec<usize>,
    /// The source image (index into `images` of the input).
    pub source: usize,
    /// The role it was processed for (the first use's).
    pub role: &'static str,
    pub color: ColorSpace,
    pub normal_map: bool,
    pub edges: Edges,
    pub tex_coords: Vec<u64>,
    pub width: usize,
    pub height: usize,
    pub levels: usize,
    pub triangles: usize,
    /// Alpha-coverage reference used, if any.
    pub alpha_coverage: Option<f32>,
    pub method: &'static str,
    /// What the texels are (`UASTC`, `BC7_SRGB`, ...).
    pub format: &'static str,
    /// The new image: index into the output's `images`, its URI (or `bufferView`), its size.
    pub image: usize,
    pub uri: Option<String>,
    pub bytes: usize,
    pub seconds: f64,
}

/// What [`process_gltf`] did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GltfReport {
    pub input: PathBuf,
    pub output: PathBuf,
    pub codec: Codec,
    pub extension: &'static str,
    pub images: Vec<ImageReport>,
    /// Conflicting roles, textures left alone, and other things worth knowing.
    pub warnings: Vec<String>,
    /// Every file written, the output asset last.
    pub files: Vec<PathBuf>,
    pub seconds: f64,
}

/// Textures that share an image, edge modes and processing: one chain.
struct Group {
    source: usize,
    edges: Edges,
    role: Role,
    coverage: Option<u32>,
    textures: Vec<usize>,
    tex_coords: BTreeSet<u64>,
}

/// Processes every texture of the asset at `input` and writes the new asset to `output`
/// (`.glb` or `.gltf`, by extension). Nothing is written unless every texture succeeded.
pub fn process_gltf(input: &Path, output: &Path, opts: &GltfOptions) -> Result<GltfReport> {
    process_gltf_with(input, output, opts, &mut |_, _, _| {})
}

/// [`process_gltf`], telling `progress(done, total, what)` before each chain.
pub fn process_gltf_with(
    input: &Path,
    output: &Path,
    opts: &GltfOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<GltfReport> {
    let start = Instant::now();
    if !(1..=22).contains(&opts.zstd_level) {
        return Err(Error::Usage(format!(
            "zstd level {} out of range (1 to 22)",
            opts.zstd_level
        )));
    }
    let bytes =
        std::fs::read(input).map_err(|e| Error::input(input, format!("cannot read: {e}")))?;
    let mut c = container::read(input, &bytes)?;
    let in_dir = parent(input);
    let out_dir = parent(output);
    let glb_out = container::is_glb(output);
    let extension = match opts.codec {
        Codec::Uastc => KHR_TEXTURE_BASISU,
        Codec::Bc7 | Codec::None => MSFT_TEXTURE_DDS,
    };
    let external = container::external_files(&c.json);
    let mut inputs: Vec<PathBuf> = vec![input.to_path_buf()];
    inputs.extend(external.iter().map(|(_, p)| in_dir.join(p)));
    let inputs_canon: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .collect();

    let mut warnings = Vec::new();
    let groups = groups(&c.json, opts, extension, &mut warnings);
    let out_stem = output
        .file_stem()
        .map(|s| sanitize(&s.to_string_lossy()))
        .unwrap_or_else(|| "asset".into());

    let mut images = Vec::new();
    let mut side_files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut names: BTreeSet<String> = BTreeSet::new();
    for (g, group) in groups.iter().enumerate() {
        let label = image_label(&c.json, group.source);
        progress(g, groups.len(), &label);
        let t0 = Instant::now();
        let made = make_chain(input, &bytes, group, opts, &mut warnings)?;
        let image = array(&mut c.json, "images").len();
        let mime = match opts.codec {
            Codec::Uastc => "image/ktx2",
            _ => "image/vnd-ms.dds",
        };
        let uri = if glb_out {
            let view = c.append_to_bin(&made.bytes);
            array(&mut c.json, "images")
                .push(serde_json::json!({"bufferView": view, "mimeType": mime}));
            None
        } else {
            let ext = if opts.codec == Codec::Uastc {
                "ktx2"
            } else {
                "dds"
            };
            let mut name = format!("{out_stem}_{label}.{ext}");
            let mut k = 2;
            while names.contains(&name) || external.iter().any(|(_, p)| p == Path::new(&name)) {
                name = format!("{out_stem}_{label}-{k}.{ext}");
                k += 1;
            }
            names.insert(name.clone());
            let uri = uri_encode(&name);
            array(&mut c.json, "images").push(serde_json::json!({"uri": uri, "mimeType": mime}));
            side_files.push((out_dir.join(&name), made.bytes.clone()));
            Some(uri)
        };
        for &t in &group.textures {
            let tex = &mut c.json["textures"][t];
            if !tex["extensions"].is_object() {
                tex["extensions"] = serde_json::json!({});
            }
            tex["extensions"][extension] = serde_json::json!({ "source": image });
        }
        images.push(ImageReport {
            textures: group.textures.clone(),
            source: group.source,
            role: group.role.name(),
            color: group.role.color_space(),
            normal_map: group.role.class() == Class::Normal,
            edges: group.edges,
            tex_coords: group.tex_coords.iter().copied().collect(),
            width: made.width,
            height: made.height,
            levels: made.levels,
            triangles: made.triangles,
            alpha_coverage: made.coverage,
            method: made.method.name(),
            format: made.format,
            image,
            uri,
            bytes: made.bytes.len(),
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    progress(groups.len(), groups.len(), "writing");
    if !images.is_empty() {
        let used = array(&mut c.json, "extensionsUsed");
        if !used.iter().any(|e| e.as_str() == Some(extension)) {
            used.push(Value::from(extension));
        }
    }

    // The binary chunk of a GLB input goes beside a .gltf output.
    if !glb_out {
        if let Some(bin) = c.bin.take() {
            let name = format!("{out_stem}.bin");
            c.json["buffers"][0]["uri"] = Value::from(uri_encode(&name));
            side_files.push((out_dir.join(&name), bin));
        }
    }
    // Files the input refers to, for an output in another directory.
    let same_dir = match (in_dir.canonicalize(), out_dir.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => in_dir == out_dir,
    };
    if !same_dir {
        relocate(
            &mut c.json,
            &external,
            &in_dir,
            &out_dir,
            &mut side_files,
            &mut warnings,
        )?;
    }

    let main = if glb_out {
        c.to_glb()?
    } else {
        c.to_gltf_text()?
    };
    for p in side_files
        .iter()
        .map(|(p, _)| p)
        .chain([&output.to_path_buf()])
    {
        if let Ok(canon) = p.canonicalize() {
            if inputs_canon.contains(&canon) {
                return Err(Error::Usage(format!(
                    "{}: output would overwrite an input of {}; choose another --out",
                    p.display(),
                    input.display()
                )));
            }
        }
    }
    let mut files = Vec::new();
    std::fs::create_dir_all(&out_dir).map_err(|e| Error::output(&out_dir, e))?;
    for (p, data) in &side_files {
        crate::write::atomic_write(p, data)?;
        files.push(p.clone());
    }
    crate::write::atomic_write(output, &main)?;
    files.push(output.to_path_buf());
    Ok(GltfReport {
        input: input.to_path_buf(),
        output: output.to_path_buf(),
        codec: opts.codec,
        extension,
        images,
        warnings,
        files,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The textures to process, grouped; conflicts and skipped textures become warnings.
fn groups(
    json: &Value,
    opts: &GltfOptions,
    extension: &str,
    warnings: &mut Vec<String>,
) -> Vec<Group> {
    let uses = roles::uses(json);
    let mut out: Vec<Group> = Vec::new();
    for (t, us) in uses.iter().enumerate() {
        let Some(first) = us.first() else { continue };
        let tex = &json["textures"][t];
        let Some(source) = tex["source"].as_u64().map(|s| s as usize) else {
            warnings.push(format!(
                "texture {t} has no PNG/JPEG source (only an extension's image); left as it is"
            ));
            continue;
        };
        if json["images"][source].is_null() {
            warnings.push(format!(
                "texture {t} names image {source}, which is missing; left as it is"
            ));
            continue;
        }
        if tex["extensions"][extension].is_object() {
            warnings.push(format!(
                "texture {t} already has {extension}; its image is replaced by pamip's chain"
            ));
        }
        for u in roles::conflicts(us) {
            warnings.push(format!(
                "texture {t} is used as {} (material {}, {}) and as {} (material {}, {}), which need \
                 other processing; processed as {}",
                first.role.name(),
                first.material,
                first.slot,
                u.role.name(),
                u.material,
                u.slot,
                first.role.name()
            ));
        }
        if us.iter().any(|u| u.transformed) {
            warnings.push(format!(
                "texture {t}: KHR_texture_transform is not applied to the surface measure \
                 (the chain is made over the untransformed UVs)"
            ));
        }
        let sampler = tex["sampler"]
            .as_u64()
            .map(|s| &json["samplers"][s as usize]);
        let wrap = |key: &str| match sampler.and_then(|s| s[key].as_u64()) {
            Some(33071) => EdgeMode::Clamp,
            Some(33648) => EdgeMode::Mirror,
            _ => EdgeMode::Repeat,
        };
        let edges = Edges {
            u: wrap("wrapS"),
            v: wrap("wrapT"),
        };
        let coverage = if first.role == Role::BaseColor {
            opts.alpha_coverage.or_else(|| {
                opts.mask_coverage
                    .then(|| us.iter().find_map(|u| u.alpha_cutoff))
                    .flatten()
            })
        } else {
            None
        };
        let coverage = coverage.map(f32::to_bits);
        let tex_coords = us.iter().map(|u| u.tex_coord);
        match out.iter_mut().find(|g| {
            g.source == source
                && g.edges == edges
                && g.role.class() == first.role.class()
                && g.coverage == coverage
        }) {
            Some(g) => {
                g.textures.push(t);
                g.tex_coords.extend(tex_coords);
            }
            None => out.push(Group {
                source,
                edges,
                role: first.role,
                coverage,
                textures: vec![t],
                tex_coords: tex_coords.collect(),
            }),
        }
    }
    out
}

struct Made {
    bytes: Vec<u8>,
    format: &'static str,
    width: usize,
    height: usize,
    levels: usize,
    triangles: usize,
    coverage: Option<f32>,
    method: Method,
}

/// One group's chain, encoded.
fn make_chain(
    input: &Path,
    bytes: &[u8],
    group: &Group,
    opts: &GltfOptions,
    warnings: &mut Vec<String>,
) -> Result<Made> {
    let mut triangles = Vec::new();
    let mut source: Option<TextureRef> = None;
    for &t in &group.textures {
        #[allow(clippy::needless_update)]
        let lo = LoadOptions {
            texture_index: Some(t),
            ..Default::default()
        };
        let loaded = crate::mesh::gltf::load_gltf_slice(input, bytes, &lo)?;
        triangles.extend(loaded.mesh.triangles);
        if source.is_none() {
            source = loaded.texture;
        }
    }
    let source =
        source.ok_or_else(|| Error::input(input, format!("image {} has no data", group.source)))?;
    let class = group.role.class();
    let mut texture = load_texture(&source, Some(group.role.color_space()))?;
    let coverage = group
        .coverage
        .map(f32::from_bits)
        .filter(|_| texture.format.has_alpha());
    let channels = Channels {
        normal_map: class == Class::Normal,
        alpha: if class == Class::Color {
            opts.alpha
        } else {
            AlphaMode::Straight
        },
        alpha_coverage: coverage,
    };
    let level0 = channels.before(&mut texture)?;
    let (w, h) = (texture.image.width, texture.image.height);
    let mesh = Mesh { triangles };
    let mut method = opts.method;
    let measure = if method.uses_surface() {
        let m = if method.needs_moments() {
            SurfaceMeasure::new(&mesh, w, h, group.edges)
        } else {
            SurfaceMeasure::areas(&mesh, w, h, group.edges)
        };
        if m.stats().surface_area > 0.0 {
            Some(m)
        } else {
            warnings.push(format!(
                "image {}: no triangle that uses it has both a 3-D and a UV area; made with box instead of {method}",
                group.source
            ));
            method = Method::Box;
            None
        }
    } else {
        None
    };
    let (lo, hi) = texture.storable_range();
    let mut builder =
        MipBuilder::new(&texture.image, group.edges).with_bounds(f64::from(lo), f64::from(hi));
    if let Some(m) = &measure {
        builder = builder.with_measure(m);
    }
    let mut chain = builder.build(method)?;
    drop(measure);
    channels.after(&mut chain, level0.as_ref(), &texture, group.edges);
    let stored: Vec<Image> = chain.levels.iter().map(|l| texture.to_stored(l)).collect();
    let n = stored.len();
    let color = texture.color;
    let (bytes, format) = match opts.codec {
        Codec::Uastc => {
            let levels = encode::uastc::encode(&stored, color, &opts.uastc)?;
            let blocks: Vec<Vec<u8>> = levels.into_iter().map(|l| l.blocks).collect();
            let kind = BlockKind::Uastc {
                color,
                alpha: encode::has_alpha(&stored),
            };
            (
                crate::write::ktx2_block::encode_ktx2_blocks(
                    kind,
                    w,
                    h,
                    &blocks,
                    Some(opts.zstd_level),
                )?,
                "UASTC",
            )
        }
        Codec::Bc7 => {
            let f = if texture.format.channels == 1 && group.role == Role::Occlusion {
                BlockFormat::Bc4
            } else {
                BlockFormat::Bc7 {
                    srgb: color == ColorSpace::Srgb,
                }
            };
            let blocks = encode::bc::compress_chain(&stored, f);
            (
                crate::write::dds::encode_dds(DdsFormat::Block(f), w, h, &blocks)?,
                f.name(),
            )
        }
        Codec::None => {
            let srgb = color == ColorSpace::Srgb;
            let levels = crate::write::dds::rgba8_levels(&stored);
            let name = if srgb {
                "R8G8B8A8_SRGB"
            } else {
                "R8G8B8A8_UNORM"
            };
            (
                crate::write::dds::encode_dds(DdsFormat::Rgba8 { srgb }, w, h, &levels)?,
                name,
            )
        }
    };
    Ok(Made {
        bytes,
        format,
        width: w,
        height: h,
        levels: n,
        triangles: mesh.triangles.len(),
        coverage,
        method,
    })
}

/// Makes the files the input refers to reachable from the output's directory: a relative URI
/// inside the input's directory is copied to the same relative place; one that leaves it
/// (`..`) is rewritten to point back at the input's file.
fn relocate(
    json: &mut Value,
    external: &[(String, PathBuf)],
    in_dir: &Path,
    out_dir: &Path,
    side_files: &mut Vec<(PathBuf, Vec<u8>)>,
    warnings: &mut Vec<String>,
) -> Result<()> {
    for (uri, rel) in external {
        if rel.is_absolute() {
            continue;
        }
        let src = in_dir.join(rel);
        if container::stays_inside(rel) {
            if side_files.iter().any(|(p, _)| p == &out_dir.join(rel)) {
                continue;
            }
            let data =
                std::fs::read(&src).map_err(|e| Error::input(&src, format!("cannot read: {e}")))?;
            side_files.push((out_dir.join(rel), data));
        } else {
            let target = relative_to(out_dir, &src).unwrap_or_else(|| src.clone());
            let new_uri = uri_encode(&target.to_string_lossy().replace('\\', "/"));
            for key in ["buffers", "images"] {
                for item in array(json, key).iter_mut() {
                    if item["uri"].as_str() == Some(uri.as_str()) {
                        item["uri"] = Value::from(new_uri.clone());
                    }
                }
            }
            warnings.push(format!("'{uri}' lies outside the input's directory; the output refers to it as '{new_uri}'"));
        }
    }
    Ok(())
}

/// `to` relative to directory `from` (both made absolute), if they share a root.
fn relative_to(from: &Path, to: &Path) -> Option<PathBuf> {
    let from = std::path::absolute(from).ok()?;
    let to = std::path::absolute(to).ok()?;
    let a: Vec<_> = from.components().collect();
    let b: Vec<_> = to.components().collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return None;
    }
    let mut out = PathBuf::new();
    for _ in common..a.len() {
        out.push("..");
    }
    for c in &b[common..] {
        out.push(c.as_os_str());
    }
    Some(out)
}

fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A short file-name-safe label for image `i`: its file stem, else its name, else `image<i>`.
fn image_label(json: &Value, i: usize) -> String {
    let img = &json["images"][i];
    let from_uri = img["uri"]
        .as_str()
        .and_then(container::file_uri)
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()));
    let label = from_uri
        .or_else(|| img["name"].as_str().map(str::to_string))
        .map(|s| sanitize(&s))
        .filter(|s| !s.is_empty());
    label.unwrap_or_else(|| format!("image{i}"))
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Percent-encodes what a relative URI reference cannot hold as it is.
fn uri_encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~/!$&'()*+,;=:@".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative_to(Path::new("/a/b/out"), Path::new("/a/c/x.png")),
            Some(PathBuf::from("../../c/x.png"))
        );
        assert_eq!(uri_encode("my tex.png"), "my%20tex.png");
        assert_eq!(sanitize("a b/c"), "a_b_c");
    }
}
