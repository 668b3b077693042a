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
//! **Planned, then made, then written.** [`plan_gltf`] reads the asset (a regular file only),
//! runs the mesh loader's checks on the whole document (so `{}`, `null` or a texture index out
//! of range are refused even in an asset without textures) and names every file the run reads
//! and writes; all of them go into one [`OutputPlan`], which refuses an output that would land
//! on an input or on another output (after symlinks, `..` and hard links) before any chain is
//! made. [`AssetPlan::make`] makes the chains through the functions of every command
//! ([`ChainRequest::check_memory`] before each texture is decoded, [`pipeline::make_chains`],
//! [`crate::write::encode_chain`]); the files are staged and renamed into place together, so a
//! failure or an interrupt leaves no output of the run.
//!
//! ```no_run
//! use pamip_io::asset::{process_gltf, GltfOptions};
//! use pamip_io::limits::Limits;
//! use std::path::Path;
//!
//! let (input, output) = (Path::new("scene.glb"), Path::new("scene.pamip.glb"));
//! let report = process_gltf(input, output, &GltfOptions::default(), &Limits::default(), &mut |_, _, _| {})?;
//! for image in &report.images {
//!     println!("textures {:?}: {} {}x{}, {} levels", image.textures, image.role, image.width, image.height, image.levels);
//! }
//! # Ok::<(), pamip_io::Error>(())
//! ```

pub mod document;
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
use crate::encode::{Codec, CodecOptions, CodecSettings, Sampling};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::mesh::{LoadOptions, Mesh, TextureRef};
use crate::method::Method;
use crate::pipeline::{self, ChainRequest, ProcessOptions};
use crate::texture::load::load_texture_checked;
use crate::write::{FileFormat, OutputPlan};
use document::array;
use roles::{Class, Role};

/// The glTF extension of each codec.
pub const KHR_TEXTURE_BASISU: &str = "KHR_texture_basisu";
pub const MSFT_TEXTURE_DDS: &str = "MSFT_texture_dds";

/// How `pamip gltf` processes an asset. In JSON (a batch manifest's `options`, the stamps)
/// its fields are flat: `method`, `codec`, `normal_codec`, `alpha`, `alpha_coverage`,
/// `mask_coverage`, `uastc`, `etc1s`, `zstd_level`, `tolerance`, `gutter` and `gutter_fill`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "wire::Options", into = "wire::Options")]
pub struct GltfOptions {
    pub method: Method,
    /// The codec of every texture but normal maps (`--codec`).
    pub codec: Codec,
    /// The codec of normal maps (`--normal-codec`): `None` is `codec`, except that ETC1S,
    /// whose shared endpoint codebooks blur the direction vectors, leaves normal maps in
    /// UASTC unless named here too. Only the Basis codecs mix (one container, KTX2).
    pub normal_codec: Option<Codec>,
    /// The encoders' settings (`--uastc-*`, `--etc1s-*`, `--zstd-level`).
    pub settings: CodecSettings,
    /// For colour textures with alpha.
    pub alpha: AlphaMode,
    /// Alpha-coverage reference for base-colour textures with alpha, for every material
    /// (overrides `mask_coverage`).
    pub alpha_coverage: Option<f32>,
    /// Base-colour textures of `MASK` materials keep the alpha-test coverage of level 0 at
    /// every level, with the material's `alphaCutoff` as the reference.
    pub mask_coverage: bool,
    /// The solver (`--tolerance`; its cancel token stops the run, a binding's Ctrl-C) and the
    /// gutter policy (`--gutter`, `--gutter-fill`).
    pub process: ProcessOptions,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            method: crate::method::DEFAULT_METHOD,
            codec: Codec::Uastc,
            normal_codec: None,
            settings: CodecSettings::default(),
            alpha: AlphaMode::Straight,
            alpha_coverage: None,
            mask_coverage: true,
            process: ProcessOptions::default(),
        }
    }
}

impl GltfOptions {
    /// Refuses settings out of range ([`Error::Usage`] naming the option).
    pub fn check(&self) -> Result<()> {
        self.settings.check()?;
        self.process.check()?;
        Channels {
            alpha_coverage: self.alpha_coverage,
            ..Channels::default()
        }
        .check()?;
        if let Some(n) = self.normal_codec {
            if !(n.is_basis() && self.codec.is_basis()) {
                return Err(Error::Usage(format!(
                    "--normal-codec {n} with --codec {}: only the Basis codecs (uastc, etc1s) mix in one asset",
                    self.codec
                )));
            }
        }
        // UASTC's RDO with no texture in UASTC would change nothing: say so.
        let uastc = [Class::Color, Class::Normal]
            .iter()
            .any(|&c| self.codec_for(c) == Codec::Uastc);
        if let (Some(l), false) = (self.settings.uastc.rdo, uastc) {
            return Err(Error::Usage(format!(
                "--uastc-rdo {l} applies to UASTC only, and --codec {} encodes no texture in \
                 UASTC; use --codec uastc, or leave --uastc-rdo out",
                self.codec
            )));
        }
        Ok(())
    }

    /// The codec of a texture processed as `class`: [`GltfOptions::normal_codec`] for normal
    /// maps (UASTC when unset and `codec` is ETC1S), `codec` otherwise.
    pub fn codec_for(&self, class: Class) -> Codec {
        match (class, self.normal_codec, self.codec) {
            (Class::Normal, Some(n), _) => n,
            (Class::Normal, None, Codec::Etc1s) => Codec::Uastc,
            (_, _, c) => c,
        }
    }

    /// The file each chain is encoded into: KTX2 for the Basis codecs, else DDS.
    pub fn file_format(&self) -> FileFormat {
        if self.codec.is_basis() {
            FileFormat::Ktx2
        } else {
            FileFormat::Dds
        }
    }
}

/// [`GltfOptions`] as JSON: the flat fields of the manifest format (and of the stamps, whose
/// hashes they enter: a stamp made before the options were grouped still matches).
mod wire {
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    use crate::channels::AlphaMode;
    use crate::encode::{etc1s::Etc1sOptions, uastc::UastcOptions, Codec, CodecSettings};
    use crate::gutter::{Gutter, GutterFill};
    use crate::method::{FitFor, Method, SolveOptions};
    use crate::pipeline::ProcessOptions;

    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct Options {
        #[serde(with = "method_name")]
        method: Method,
        codec: Codec,
        normal_codec: Option<Codec>,
        alpha: AlphaMode,
        alpha_coverage: Option<f32>,
        mask_coverage: bool,
        uastc: UastcOptions,
        etc1s: Etc1sOptions,
        zstd_level: i32,
        /// Left out when it is the default, so that the stamps of `pamip batch` made before
        /// this option existed still match.
        #[serde(skip_serializing_if = "is_default_tolerance")]
        tolerance: f64,
        gutter: Gutter,
        /// The sampler `pam-render` fits its chains for; left out when it is the default, as
        /// `tolerance`.
        #[serde(skip_serializing_if = "is_default_fit_for")]
        fit_for: FitFor,
        /// Always written: own gutters changed the default outputs, so stamps made before
        /// this option existed (push-pull) must not match.
        gutter_fill: GutterFill,
    }

    fn is_default_tolerance(t: &f64) -> bool {
        *t == SolveOptions::DEFAULT_TOLERANCE
    }

    fn is_default_fit_for(f: &FitFor) -> bool {
        *f == FitFor::default()
    }

    impl Default for Options {
        fn default() -> Self {
            super::GltfOptions::default().into()
        }
    }

    impl From<super::GltfOptions> for Options {
        fn from(o: super::GltfOptions) -> Self {
            Options {
                method: o.method,
                codec: o.codec,
                normal_codec: o.normal_codec,
                alpha: o.alpha,
                alpha_coverage: o.alpha_coverage,
                mask_coverage: o.mask_coverage,
                uastc: o.settings.uastc,
                etc1s: o.settings.etc1s,
                zstd_level: o.settings.zstd_level,
                tolerance: o.process.solve.tolerance,
                gutter: o.process.gutter,
                gutter_fill: o.process.gutter_fill,
                fit_for: o.process.solve.fit_for,
            }
        }
    }

    impl From<Options> for super::GltfOptions {
        fn from(w: Options) -> Self {
            let mut process = ProcessOptions::default();
            process.solve.tolerance = w.tolerance;
            process.solve.fit_for = w.fit_for;
            process.gutter = w.gutter;
            process.gutter_fill = w.gutter_fill;
            super::GltfOptions {
                method: w.method,
                codec: w.codec,
                normal_codec: w.normal_codec,
                settings: CodecSettings {
                    uastc: w.uastc,
                    etc1s: w.etc1s,
                    zstd_level: w.zstd_level,
                },
                alpha: w.alpha,
                alpha_coverage: w.alpha_coverage,
                mask_coverage: w.mask_coverage,
                process,
            }
        }
    }

    /// A [`Method`] in JSON: its command-line name.
    mod method_name {
        use super::*;

        pub fn serialize<S: Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_str(m.name())
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
            String::deserialize(d)?.parse().map_err(D::Error::custom)
        }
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
/// (`.glb` or `.gltf`, by extension), telling `progress(done, total, what)` before each
/// chain. Each texture's run is checked against `limits` before the texture is decoded.
/// Nothing is written unless every texture succeeded.
///
/// The plan comes first ([`plan_gltf`]): the asset is read and checked, and every file it
/// reads and every file it will write is put in one [`OutputPlan`], which refuses an output
/// that would land on an input or on another output before any chain is made. Then the
/// chains ([`AssetPlan::make`]); every file is staged and all are renamed into place together.
pub fn process_gltf(
    input: &Path,
    output: &Path,
    opts: &GltfOptions,
    limits: &Limits,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<GltfReport> {
    let start = Instant::now();
    let asset = plan_gltf(input, output, opts)?;
    let plan = OutputPlan::new().with_hint("choose another --out");
    asset.register(&plan)?;
    let made = asset.make(limits, progress)?;
    made.stage(&plan)?;
    opts.process.solve.cancel.check()?;
    plan.commit()?;
    let mut report = made.report;
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// An asset read and checked, with every file its processing reads and writes named: the plan
/// step of [`process_gltf`] ([`plan_gltf`]). Nothing has been made or written yet.
pub struct AssetPlan {
    input: PathBuf,
    output: PathBuf,
    opts: GltfOptions,
    bytes: Vec<u8>,
    container: document::Document,
    groups: Vec<Group>,
    /// Each group's new image file beside a `.gltf` output (`None`: in a GLB's binary chunk).
    image_names: Vec<Option<String>>,
    /// Where a GLB input's binary chunk goes beside a `.gltf` output.
    bin_name: Option<String>,
    /// Files the input refers to, copied beside an output in another directory: (from, to).
    copies: Vec<(PathBuf, PathBuf)>,
    /// URIs that leave the input's directory, rewritten to point back at its files: (old, new).
    rewrites: Vec<(String, String)>,
    extension: &'static str,
    inputs: Vec<PathBuf>,
    /// The groups' warnings, then (after the chains' own) the rewrites'.
    warnings: Vec<String>,
    rewrite_warnings: Vec<String>,
    start: Instant,
}

/// An asset's chains made: what [`AssetPlan::make`] returns, ready to be staged.
pub struct MadeAsset {
    /// The report; its `files` are those of [`MadeAsset::files`].
    pub report: GltfReport,
    /// Every file to write with its bytes, the output asset last.
    pub files: Vec<(PathBuf, Vec<u8>)>,
}

impl MadeAsset {
    /// Stages every file in `plan` (nothing is replaced until its commit).
    pub fn stage(&self, plan: &OutputPlan) -> Result<()> {
        for (path, bytes) in &self.files {
            plan.stage(path, bytes)?;
        }
        Ok(())
    }
}

/// The plan step of [`process_gltf`]: reads `input` (a regular file only), runs the glTF
/// checks of the mesh loader on the whole document ([`crate::mesh::gltf::check_document`]),
/// groups its textures and names every file the run will read and write. Reads no other file.
pub fn plan_gltf(input: &Path, output: &Path, opts: &GltfOptions) -> Result<AssetPlan> {
    let start = Instant::now();
    opts.check()?;
    let bytes = crate::input::read_input(input)?;
    crate::mesh::gltf::check_document(input, &bytes)?;
    let c = document::read(input, &bytes)?;
    let in_dir = parent(input);
    let out_dir = parent(output);
    let glb_out = document::is_glb(output);
    let extension = if opts.codec.is_basis() {
        KHR_TEXTURE_BASISU
    } else {
        MSFT_TEXTURE_DDS
    };
    let external = document::external_files(&c.json);
    let mut inputs: Vec<PathBuf> = vec![input.to_path_buf()];
    inputs.extend(external.iter().map(|(_, p)| in_dir.join(p)));
    inputs.extend(document::scheme_files(&c.json, &in_dir));

    let mut warnings = Vec::new();
    let groups = groups(input, &c.json, opts, extension, &mut warnings);
    let out_stem = output
        .file_stem()
        .map(|s| sanitize(&s.to_string_lossy()))
        .unwrap_or_else(|| "asset".into());

    // The new images' names beside a .gltf output: unique, and none an input's.
    let mut names: BTreeSet<String> = BTreeSet::new();
    let ext = opts.file_format().extension();
    let image_names: Vec<Option<String>> = groups
        .iter()
        .map(|group| {
            if glb_out {
                return None;
            }
            let label = image_label(&c.json, group.source);
            let mut name = format!("{out_stem}_{label}.{ext}");
            let mut k = 2;
            while names.contains(&name) || external.iter().any(|(_, p)| p == Path::new(&name)) {
                name = format!("{out_stem}_{label}-{k}.{ext}");
                k += 1;
            }
            names.insert(name.clone());
            Some(name)
        })
        .collect();
    // The binary chunk of a GLB input goes beside a .gltf output.
    let bin_name = (!glb_out && c.bin.is_some()).then(|| format!("{out_stem}.bin"));

    // Files the input refers to, for an output in another directory: a relative URI inside
    // the input's directory is copied to the same relative place; one that leaves it (`..`)
    // is rewritten to point back at the input's file.
    // An output written through a character device (`--out /dev/null`) is one GLB file:
    // nothing is copied beside it.
    let same_dir = crate::write::writes_through(output)
        || match (in_dir.canonicalize(), out_dir.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => in_dir == out_dir,
        };
    let mut copies: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut rewrites = Vec::new();
    let mut rewrite_warnings = Vec::new();
    if !same_dir {
        let mut written: Vec<PathBuf> = image_names
            .iter()
            .flatten()
            .chain(&bin_name)
            .map(|n| out_dir.join(n))
            .collect();
        for (uri, rel) in &external {
            if rel.is_absolute() {
                continue;
            }
            let src = in_dir.join(rel);
            if document::stays_inside(rel) {
                let dst = out_dir.join(rel);
                if !written.contains(&dst) {
                    written.push(dst.clone());
                    copies.push((src, dst));
                }
            } else {
                let target = relative_to(&out_dir, &src).unwrap_or_else(|| src.clone());
                let new_uri = crate::uri::encode(&target.to_string_lossy().replace('\\', "/"));
                rewrite_warnings.push(format!(
                    "'{uri}' lies outside the input's directory; the output refers to it as '{new_uri}'"
                ));
                rewrites.push((uri.clone(), new_uri));
            }
        }
    }
    Ok(AssetPlan {
        input: input.to_path_buf(),
        output: output.to_path_buf(),
        opts: opts.clone(),
        bytes,
        container: c,
        groups,
        image_names,
        bin_name,
        copies,
        rewrites,
        extension,
        inputs,
        warnings,
        rewrite_warnings,
        start,
    })
}

impl AssetPlan {
    /// Every file the run reads: the asset and every file it refers to.
    pub fn inputs(&self) -> &[PathBuf] {
        &self.inputs
    }

    /// Every file the run writes, the output asset first, then the new images, a GLB input's
    /// binary chunk and the copies of the files the input refers to.
    pub fn outputs(&self) -> Vec<PathBuf> {
        let out_dir = parent(&self.output);
        let mut out = vec![self.output.clone()];
        out.extend(
            self.image_names
                .iter()
                .flatten()
                .chain(&self.bin_name)
                .map(|n| out_dir.join(n)),
        );
        out.extend(self.copies.iter().map(|(_, to)| to.clone()));
        out
    }

    /// The memory the largest of the asset's chains needs
    /// ([`ChainRequest::estimate_memory`] of each texture's run, from its mesh and its image's
    /// header): what `pamip batch` schedules assets by. Reads the images' headers, decodes
    /// nothing.
    pub fn memory_estimate(&self) -> Result<u64> {
        let methods = [self.opts.method];
        let file = self.opts.file_format();
        let mut most = 0;
        for group in &self.groups {
            let (mesh, source) = group_surface(&self.input, &self.bytes, group)?;
            let info = crate::texture::load::read_info(&source)?;
            let request = ChainRequest {
                process: self.opts.process,
                measure_always: false,
                ..ChainRequest::new(&self.input, &mesh, group.edges, &methods)
            };
            most = most.max(request.estimate_memory(&info, &[file])?.0.bytes);
        }
        Ok(most)
    }

    /// Puts the inputs and the outputs in `plan`, which refuses (nothing written) an output
    /// that would land on an input or on another output.
    pub fn register(&self, plan: &OutputPlan) -> Result<()> {
        plan.inputs(&self.inputs);
        for o in self.outputs() {
            plan.output(&o)?;
        }
        Ok(())
    }

    /// The work step: every group's chain, encoded, and the new asset; nothing is written
    /// (stage the files with [`MadeAsset::stage`]). Each texture's run is checked against
    /// `limits` before the texture is decoded.
    pub fn make(
        self,
        limits: &Limits,
        progress: &mut dyn FnMut(usize, usize, &str),
    ) -> Result<MadeAsset> {
        let (mut c, mut warnings) = (self.container, self.warnings);
        let out_dir = parent(&self.output);
        let mut images = Vec::new();
        let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
        for (g, group) in self.groups.iter().enumerate() {
            let label = image_label(&c.json, group.source);
            progress(g, self.groups.len(), &label);
            let t0 = Instant::now();
            let made = make_chain(
                &self.input,
                &self.bytes,
                group,
                &self.opts,
                limits,
                &mut warnings,
            )?;
            let image = array(&mut c.json, "images").len();
            let mime = match self.opts.file_format() {
                FileFormat::Ktx2 => "image/ktx2",
                _ => "image/vnd-ms.dds",
            };
            let size = made.bytes.len();
            let uri = match &self.image_names[g] {
                None => {
                    let view = c.append_to_bin(&made.bytes);
                    array(&mut c.json, "images")
                        .push(serde_json::json!({"bufferView": view, "mimeType": mime}));
                    None
                }
                Some(name) => {
                    let uri = crate::uri::encode(name);
                    array(&mut c.json, "images")
                        .push(serde_json::json!({"uri": uri, "mimeType": mime}));
                    files.push((out_dir.join(name), made.bytes));
                    Some(uri)
                }
            };
            for &t in &group.textures {
                let tex = &mut c.json["textures"][t];
                if !tex["extensions"].is_object() {
                    tex["extensions"] = serde_json::json!({});
                }
                tex["extensions"][self.extension] = serde_json::json!({ "source": image });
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
                bytes: size,
                seconds: t0.elapsed().as_secs_f64(),
            });
        }
        progress(self.groups.len(), self.groups.len(), "writing");
        if !images.is_empty() {
            let used = array(&mut c.json, "extensionsUsed");
            if !used.iter().any(|e| e.as_str() == Some(self.extension)) {
                used.push(Value::from(self.extension));
            }
        }
        if let Some(name) = &self.bin_name {
            let bin = c.bin.take().unwrap_or_default();
            c.json["buffers"][0]["uri"] = Value::from(crate::uri::encode(name));
            files.push((out_dir.join(name), bin));
        }
        for (from, to) in self.copies {
            let data = crate::input::read_input(&from)?;
            files.push((to, data));
        }
        for (uri, new_uri) in &self.rewrites {
            for key in ["buffers", "images"] {
                for item in array(&mut c.json, key).iter_mut() {
                    if item["uri"].as_str() == Some(uri.as_str()) {
                        item["uri"] = Value::from(new_uri.clone());
                    }
                }
            }
        }
        warnings.extend(self.rewrite_warnings);
        let main = if document::is_glb(&self.output) {
            c.to_glb()?
        } else {
            c.to_gltf_text()?
        };
        files.push((self.output.clone(), main));
        Ok(MadeAsset {
            report: GltfReport {
                input: self.input,
                output: self.output,
                codec: self.opts.codec,
                extension: self.extension,
                images,
                warnings,
                files: files.iter().map(|(p, _)| p.clone()).collect(),
                seconds: self.start.elapsed().as_secs_f64(),
            },
            files,
        })
    }
}

/// The textures to process, grouped; conflicts and skipped textures become warnings.
fn groups(
    input: &Path,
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
                let (material, cutoff) = opts
                    .mask_coverage
                    .then(|| {
                        us.iter()
                            .find_map(|u| u.alpha_cutoff.map(|c| (u.material, c)))
                    })
                    .flatten()?;
                if (0.0..=1.0).contains(&cutoff) {
                    return Some(cutoff);
                }
                // Valid glTF (alphaCutoff has no maximum), but every texel is cut (or none
                // is) at every level: there is no coverage to keep.
                warnings.push(format!(
                    "{}: material {material} has alphaCutoff {cutoff}, outside [0, 1]: every \
                     texel passes or fails its alpha test at every level, so texture {t}'s \
                     alpha is left as filtered",
                    input.display()
                ));
                None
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

/// One group's chain, encoded: the texture loaded (checked against `limits` before it is
/// decoded), its chain made by the chain stage ([`pipeline::make_chains`], with `box` where
/// no triangle that uses it carries surface) and encoded ([`crate::write::encode_chain`]).
fn make_chain(
    input: &Path,
    bytes: &[u8],
    group: &Group,
    opts: &GltfOptions,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Made> {
    let (mesh, source) = group_surface(input, bytes, group)?;
    let class = group.role.class();
    let file = opts.file_format();
    let methods = [opts.method];
    let mut request = ChainRequest {
        process: opts.process,
        measure_always: false,
        box_fallback: true,
        ..ChainRequest::new(input, &mesh, group.edges, &methods)
    };
    // The UV and cell-visit limits and the memory budget, from the texture's header.
    let mut texture = load_texture_checked(&source, Some(group.role.color_space()), &mut |info| {
        request.check_memory(info, &[file], limits).map(|_| ())
    })?;
    let coverage = group
        .coverage
        .map(f32::from_bits)
        .filter(|_| texture.format.has_alpha());
    request.channels = Channels {
        normal_map: class == Class::Normal,
        alpha: if class == Class::Color {
            opts.alpha
        } else {
            AlphaMode::Straight
        },
        alpha_coverage: coverage,
    };
    let made = pipeline::make_chains(&request, &mut texture, &mut |_| {})?;
    if let Some(m) = made.fell_back {
        warnings.push(format!(
            "image {}: no triangle that uses it has both a 3-D and a UV area; made with box instead of {m}",
            group.source
        ));
    }
    let chain = made
        .all_or_error()?
        .pop()
        .ok_or_else(|| Error::Internal("the chain stage made no chain".into()))?;
    let codec = CodecOptions {
        codec: Some(opts.codec_for(class)),
        settings: opts.settings,
    };
    let sampling = Sampling::Gltf {
        red_only: group.role == Role::Occlusion,
    };
    let (w, h) = (texture.image.width, texture.image.height);
    let encoded = crate::write::encode_chain(
        &chain.levels,
        texture.format,
        texture.color,
        file,
        &codec,
        sampling,
    )?;
    Ok(Made {
        bytes: encoded.bytes,
        format: encoded.format,
        width: w,
        height: h,
        levels: chain.levels.len(),
        triangles: mesh.triangles.len(),
        coverage,
        method: chain.method,
    })
}

/// The triangles of every use of a group's textures (one mesh), and the image they map.
fn group_surface(input: &Path, bytes: &[u8], group: &Group) -> Result<(Mesh, TextureRef)> {
    let mut triangles = Vec::new();
    let mut source: Option<TextureRef> = None;
    for &t in &group.textures {
        let lo = LoadOptions {
            texture_index: Some(t),
        };
        let loaded = crate::mesh::gltf::load_gltf_slice(input, bytes, &lo)?;
        triangles.extend(loaded.mesh.triangles);
        if source.is_none() {
            source = loaded.texture;
        }
    }
    let source =
        source.ok_or_else(|| Error::input(input, format!("image {} has no data", group.source)))?;
    Ok((Mesh { triangles }, source))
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
        .and_then(document::file_uri)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative_to(Path::new("/a/b/out"), Path::new("/a/c/x.png")),
            Some(PathBuf::from("../../c/x.png"))
        );
        assert_eq!(sanitize("a b/c"), "a_b_c");
    }
}
