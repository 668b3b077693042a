//! A glTF asset in, a glTF asset out: every texture's mip chain made over the surface it is
//! mapped onto, and stored in a container that carries the chain to the GPU (`pamip gltf`).
//!
//! For each texture the materials use, in the core slots and those of the material
//! extensions, [`roles`] says how to process it (sRGB colour, linear data, normal map,
//! direction map); its sampler gives the edge modes (`wrapS` and `wrapT` apart); the mesh
//! loader ([`crate::mesh::gltf`]) gathers the triangles of every primitive, in every node,
//! whose material uses it, through the `TEXCOORD_n` its texture info names, with its
//! `KHR_texture_transform` applied. Textures that share an image, edge modes and processing
//! share one chain, made over all their surfaces. [`inspect`] reports the texel density of
//! each; with [`GltfOptions::max_texel_density`] a texture denser than that loses its top
//! levels.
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
pub mod inspect;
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
use crate::image::Image;
use crate::limits::Limits;
use crate::measure::density::{levels_to_drop, TexelDensity};
use crate::mesh::{LoadOptions, Mesh, TextureRef};
use crate::method::Method;
use crate::pipeline::{self, ChainRequest, ProcessOptions};
use crate::texture::load::load_texture_checked;
use crate::write::{FileFormat, OutputPlan};
use document::array;
use roles::{Class, Role, Use};

/// The glTF extension of each codec.
pub const KHR_TEXTURE_BASISU: &str = "KHR_texture_basisu";
pub const MSFT_TEXTURE_DDS: &str = "MSFT_texture_dds";

/// How `pamip gltf` processes an asset. In JSON (a batch manifest's `options`, the stamps)
/// its fields are flat: `method`, `codec`, `normal_codec`, `alpha`, `alpha_coverage`,
/// `mask_coverage`, `uastc`, `etc1s`, `zstd_level`, `tolerance`, `gutter`, `gutter_fill`,
/// `max_texel_density` and `specular_aa`.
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
    /// The most texels per metre a texture's median density over its surface may reach
    /// (`--max-texel-density`): a denser texture is written without its top `k` levels (level
    /// `k` of its chain becomes level 0), the least `k` that brings the median to at most this
    /// ([`crate::measure::density::levels_to_drop`]).
    pub max_texel_density: Option<f64>,
    /// Specular anti-aliasing (docs/design.md section 11): the roughness (G) of a material's
    /// metallic-roughness chain, levels `1..L`, absorbs the variance of its normal map over
    /// each texel's footprint on the surface (`--no-specular-aa` turns it off).
    pub specular_aa: bool,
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
            max_texel_density: None,
            specular_aa: true,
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
        if let Some(t) = self.max_texel_density {
            crate::measure::density::check_texel_density(t)?;
        }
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
        /// Left out when unset, as `tolerance`.
        #[serde(skip_serializing_if = "Option::is_none")]
        max_texel_density: Option<f64>,
        /// Specular anti-aliasing; left out when on (the default), as `tolerance`.
        #[serde(skip_serializing_if = "is_true")]
        specular_aa: bool,
        /// Always written: own gutters changed the default outputs, so stamps made before
        /// this option existed (push-pull) must not match.
        gutter_fill: GutterFill,
    }

    fn is_true(b: &bool) -> bool {
        *b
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
                max_texel_density: o.max_texel_density,
                specular_aa: o.specular_aa,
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
                max_texel_density: w.max_texel_density,
                specular_aa: w.specular_aa,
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
    /// The role it was processed for: the first use whose processing serves every use
    /// ([`roles::processing`]), else the first use's.
    pub role: &'static str,
    pub class: Class,
    pub color: ColorSpace,
    pub normal_map: bool,
    pub edges: Edges,
    pub tex_coords: Vec<u64>,
    /// Every use of its textures: material, slot, role, the channels it reads, UV set and
    /// transform.
    pub uses: Vec<Use>,
    /// Level 0 as written, and its levels (after [`ImageReport::levels_dropped`]).
    pub width: usize,
    pub height: usize,
    pub levels: usize,
    /// Top levels left out for [`GltfOptions::max_texel_density`] (level `k` of the chain
    /// became level 0), and the GPU memory they would have taken in the written format
    /// (16 bytes per 4x4 block for UASTC, BC7 and BC5, 8 for BC4 and opaque ETC1S, 4 per
    /// texel for RGBA8).
    pub levels_dropped: usize,
    pub gpu_bytes_saved: u64,
    /// The texel density of the image over its surface, at its full size (texels per metre).
    pub texel_density: TexelDensity,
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
    /// Specular anti-aliasing: the normal map whose variance this roughness chain absorbed.
    pub roughness_from: Option<RoughnessFrom>,
}

/// The normal map a metallic-roughness chain's roughness absorbed (docs/design.md section 11).
#[derive(Clone, Debug, serde::Serialize)]
pub struct RoughnessFrom {
    /// The normal texture (index into `textures`) and its image (index into `images`).
    pub normal_texture: usize,
    pub normal_image: usize,
    /// Its `normalTexture.scale`.
    pub scale: f32,
    /// The variance model.
    pub model: crate::specular::VarianceModel,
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
    /// What it is processed as, and for which role ([`roles::processing`]).
    class: Class,
    role: Role,
    /// Every use reads only the red channel.
    red_only: bool,
    coverage: Option<u32>,
    textures: Vec<usize>,
    tex_coords: BTreeSet<u64>,
    uses: Vec<Use>,
    /// The normal map the roughness (G) absorbs ([`specular_sources`]).
    specular: Option<SpecularSource>,
}

/// The normal map of every material that uses a metallic-roughness group.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SpecularSource {
    normal_texture: usize,
    normal_image: usize,
    scale: f32,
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
    let groups = groups(input, &c.json, opts, extension, &mut warnings)
        .map_err(|m| Error::input(input, m))?;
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
                class: group.class,
                color: group.class.color_space(),
                normal_map: group.class == Class::Normal,
                edges: group.edges,
                tex_coords: group.tex_coords.iter().copied().collect(),
                uses: group.uses.clone(),
                width: made.width,
                height: made.height,
                levels: made.levels,
                levels_dropped: made.levels_dropped,
                gpu_bytes_saved: made.gpu_bytes_saved,
                texel_density: made.density,
                triangles: made.triangles,
                alpha_coverage: made.coverage,
                method: made.method.name(),
                format: made.format,
                image,
                uri,
                bytes: size,
                seconds: t0.elapsed().as_secs_f64(),
                roughness_from: made.roughness_from,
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

/// The textures to process, grouped; conflicts and skipped textures become warnings. A
/// malformed texture info is an error (the message names its slot).
fn groups(
    input: &Path,
    json: &Value,
    opts: &GltfOptions,
    extension: &str,
    warnings: &mut Vec<String>,
) -> std::result::Result<Vec<Group>, String> {
    let uses = roles::uses(json)?;
    let mut out: Vec<Group> = Vec::new();
    for (t, us) in uses.iter().enumerate() {
        let Some(p) = roles::processing(us) else {
            continue;
        };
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
        let chosen = us
            .iter()
            .find(|u| u.role == p.role)
            .expect("the processing's role is a use's");
        for u in &p.conflicts {
            warnings.push(format!(
                "texture {t} is used as {} (material {}, {}) and as {} (material {}, {}: {}), which \
                 need other processing; processed as {}",
                chosen.role.name(),
                chosen.material,
                chosen.slot,
                u.role.name(),
                u.material,
                u.slot,
                u.reads,
                p.role.name()
            ));
        }
        let edges = texture_edges(json, t);
        let coverage = if p.role == Role::BaseColor {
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
            g.source == source && g.edges == edges && g.class == p.class && g.coverage == coverage
        }) {
            Some(g) => {
                g.textures.push(t);
                g.tex_coords.extend(tex_coords);
                g.uses.extend(us.iter().cloned());
                g.red_only &= p.red_only;
            }
            None => out.push(Group {
                source,
                edges,
                class: p.class,
                role: p.role,
                red_only: p.red_only,
                coverage,
                textures: vec![t],
                tex_coords: tex_coords.collect(),
                uses: us.clone(),
                specular: None,
            }),
        }
    }
    if opts.specular_aa {
        for g in &mut out {
            g.specular = specular_source(json, &uses, g, warnings);
        }
    }
    Ok(out)
}

/// The sampler's edge modes of texture `t` (`REPEAT` where none is given).
fn texture_edges(json: &Value, t: usize) -> Edges {
    let sampler = json["textures"][t]["sampler"]
        .as_u64()
        .map(|s| &json["samplers"][s as usize]);
    let wrap = |key: &str| match sampler.and_then(|s| s[key].as_u64()) {
        Some(33071) => EdgeMode::Clamp,
        Some(33648) => EdgeMode::Mirror,
        _ => EdgeMode::Repeat,
    };
    Edges {
        u: wrap("wrapS"),
        v: wrap("wrapT"),
    }
}

/// The normal map a metallic-roughness group's roughness absorbs (docs/design.md section 11),
/// or `None`: a group no material reads roughness from, or one no material gives a normal map
/// (nothing to do), or one whose normal maps cannot be paired with it through one surface (one
/// warning line that says why). The pairing asks, of every material that uses the group's
/// textures: a `normalTexture` of one image, read through the same `texCoord` as the group's
/// texture, with the same edge modes and `scale`, and neither through `KHR_texture_transform`.
fn specular_source(
    json: &Value,
    uses: &[Vec<roles::Use>],
    g: &Group,
    warnings: &mut Vec<String>,
) -> Option<SpecularSource> {
    let group_uses: Vec<&roles::Use> = g.textures.iter().flat_map(|&t| &uses[t]).collect();
    if !group_uses.iter().any(|u| u.role == Role::MetallicRoughness) {
        return None;
    }
    let skip = |why: String, warnings: &mut Vec<String>| {
        warnings.push(format!(
            "image {} (metallicRoughness): no specular anti-aliasing, {why}",
            g.source
        ));
        None
    };
    let with_normal = group_uses
        .iter()
        .filter(|u| json["materials"][u.material]["normalTexture"]["index"].is_u64())
        .count();
    if with_normal == 0 {
        return None;
    }
    let mut found: Option<SpecularSource> = None;
    for u in &group_uses {
        let info = &json["materials"][u.material]["normalTexture"];
        let Some(nt) = info["index"].as_u64().map(|t| t as usize) else {
            return skip(
                format!(
                    "as material {} uses it ({}) without a normal map and others with one",
                    u.material, u.slot
                ),
                warnings,
            );
        };
        let Some(image) = json["textures"][nt]["source"].as_u64().map(|s| s as usize) else {
            return skip(
                format!("as normal texture {nt} has no PNG/JPEG source"),
                warnings,
            );
        };
        let tc = info["texCoord"].as_u64().unwrap_or(0);
        if tc != u.tex_coord {
            return skip(
                format!(
                    "as material {} reads it through TEXCOORD_{} and its normal map through \
                     TEXCOORD_{tc} (pairing through different texture coordinates is not built)",
                    u.material, u.tex_coord
                ),
                warnings,
            );
        }
        if u.transform.is_some() || info["extensions"]["KHR_texture_transform"].is_object() {
            return skip(
                format!(
                    "as material {} reads it or its normal map through KHR_texture_transform",
                    u.material
                ),
                warnings,
            );
        }
        if texture_edges(json, nt) != g.edges {
            return skip(
                format!(
                    "as normal texture {nt} has other edge modes (wrapS, wrapT) than the \
                     metallic-roughness texture"
                ),
                warnings,
            );
        }
        let scale = info["scale"].as_f64().unwrap_or(1.0) as f32;
        let this = SpecularSource {
            normal_texture: nt,
            normal_image: image,
            scale,
        };
        match found {
            None => found = Some(this),
            Some(f) if f.normal_image == image && f.scale == scale => {}
            Some(f) => {
                return skip(
                    format!(
                        "as its materials have different normal maps (image {} scale {}, image \
                         {image} scale {scale})",
                        f.normal_image, f.scale
                    ),
                    warnings,
                )
            }
        }
    }
    found
}

struct Made {
    bytes: Vec<u8>,
    format: &'static str,
    width: usize,
    height: usize,
    levels: usize,
    levels_dropped: usize,
    gpu_bytes_saved: u64,
    density: TexelDensity,
    triangles: usize,
    coverage: Option<f32>,
    method: Method,
    roughness_from: Option<RoughnessFrom>,
}

/// One group's chain, encoded: the texture loaded (checked against `limits` before it is
/// decoded), its chain made by the chain stage ([`pipeline::make_chains`], with `box` where
/// no triangle that uses it carries surface), its top levels dropped past
/// [`GltfOptions::max_texel_density`], and encoded ([`crate::write::encode_chain`]).
fn make_chain(
    input: &Path,
    bytes: &[u8],
    group: &Group,
    opts: &GltfOptions,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Made> {
    let (mesh, source) = group_surface(input, bytes, group)?;
    let class = group.class;
    let file = opts.file_format();
    let methods = [opts.method];
    let mut request = ChainRequest {
        process: opts.process,
        measure_always: false,
        box_fallback: true,
        ..ChainRequest::new(input, &mesh, group.edges, &methods)
    };
    // The UV and cell-visit limits and the memory budget, from the texture's header.
    let mut held = 0;
    let mut texture = load_texture_checked(&source, Some(class.color_space()), &mut |info| {
        held = request.check_memory(info, &[file], limits)?.estimate.bytes;
        Ok(())
    })?;
    let absorb = match group.specular {
        Some(sp) => specular_absorb(
            input, bytes, group, sp, &mesh, &texture, limits, held, warnings,
        )?,
        None => None,
    };
    let roughness_from = absorb.as_ref().map(|(_, r)| r.clone());
    request.specular = absorb.as_ref().map(|(a, _)| a);
    let coverage = group
        .coverage
        .map(f32::from_bits)
        .filter(|_| texture.format.has_alpha());
    request.channels = Channels {
        normal_map: class == Class::Normal,
        direction_map: class == Class::Direction,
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
        red_only: group.red_only,
    };
    let (w, h) = (texture.image.width, texture.image.height);
    let density = TexelDensity::of(&mesh, w, h);
    let drop = match opts.max_texel_density {
        Some(t) if density.median > 0.0 => levels_to_drop(density.median, w, h, t),
        _ => 0,
    };
    let mut levels = chain.levels;
    let dropped: Vec<Image> = levels.drain(..drop).collect();
    let encoded = crate::write::encode_chain(
        &levels,
        texture.format,
        texture.color,
        file,
        &codec,
        sampling,
    )?;
    let alpha = crate::encode::has_alpha(&levels);
    let gpu_bytes_saved = dropped
        .iter()
        .map(|l| gpu_bytes(encoded.format, alpha, l.width, l.height))
        .sum();
    Ok(Made {
        bytes: encoded.bytes,
        format: encoded.format,
        width: levels[0].width,
        height: levels[0].height,
        levels: levels.len(),
        levels_dropped: drop,
        gpu_bytes_saved,
        density,
        triangles: mesh.triangles.len(),
        coverage,
        method: chain.method,
        roughness_from,
    })
}

/// The bytes a `w x h` level of texels `format` (as [`crate::write::encode_chain`] names
/// them) takes in GPU memory: 4x4 blocks of 16 bytes (UASTC and ETC1S with alpha transcode
/// to 16-byte formats, BC7, BC5) or 8 (BC4, opaque ETC1S), or 4 bytes per texel (RGBA8).
fn gpu_bytes(format: &str, alpha: bool, w: usize, h: usize) -> u64 {
    let blocks = (w.div_ceil(4) * h.div_ceil(4)) as u64;
    match format {
        "BC4_UNORM" => 8 * blocks,
        "ETC1S" if !alpha => 8 * blocks,
        f if f.starts_with("R8G8B8A8") => 4 * (w * h) as u64,
        _ => 16 * blocks,
    }
}

/// The footprint statistics a metallic-roughness group's roughness absorbs from its normal map
/// `sp` ([`crate::pipeline::roughness::absorb_for`], its memory checked against `limits` with the `held`
/// bytes of the chain's own run), or `None` with a warning where the texture has no G channel
/// of its own or no triangle carries surface.
#[allow(clippy::too_many_arguments)]
fn specular_absorb(
    input: &Path,
    bytes: &[u8],
    group: &Group,
    sp: SpecularSource,
    mesh: &Mesh,
    texture: &crate::texture::Texture,
    limits: &Limits,
    held: u64,
    warnings: &mut Vec<String>,
) -> Result<Option<(crate::specular::Absorb, RoughnessFrom)>> {
    let skip = |why: &str, warnings: &mut Vec<String>| {
        warnings.push(format!(
            "image {} (metallicRoughness): no specular anti-aliasing, {why}",
            group.source
        ));
        Ok(None)
    };
    if texture.image.channels < 3 {
        return skip(
            "as it is a grey image (its one value is also its metallic and occlusion)",
            warnings,
        );
    }
    if !mesh
        .triangles
        .iter()
        .any(|t| t.area() > 0.0 && t.uv_signed_area() != 0.0)
    {
        return skip(
            "as no triangle that uses it has both a 3-D and a UV area",
            warnings,
        );
    }
    let lo = LoadOptions {
        texture_index: Some(sp.normal_texture),
    };
    let normal_ref = crate::mesh::gltf::load_gltf_slice(input, bytes, &lo)?
        .texture
        .ok_or_else(|| Error::input(input, format!("image {} has no data", sp.normal_image)))?;
    let model = crate::specular::VarianceModel::default();
    let pairing = crate::pipeline::roughness::Pairing {
        file: input,
        mesh,
        edges: group.edges,
        size: (texture.image.width, texture.image.height),
        scale: sp.scale,
        channel: 1,
        model,
    };
    let normal = crate::pipeline::roughness::load_normal_map(&pairing, &normal_ref, limits, held)?;
    let absorb = crate::pipeline::roughness::absorb_for(&pairing, &normal)?;
    Ok(Some((
        absorb,
        RoughnessFrom {
            normal_texture: sp.normal_texture,
            normal_image: sp.normal_image,
            scale: sp.scale,
            model,
        },
    )))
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
