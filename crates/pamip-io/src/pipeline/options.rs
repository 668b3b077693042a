//! What a run is told, grouped by concern, each group with its `Default` (the CLI's defaults)
//! and one check: what to read ([`InputOptions`]), how chains are made ([`ProcessOptions`],
//! with the core's [`SolveOptions`]), what to write ([`OutputOptions`]) and how it is encoded
//! ([`CodecOptions`]). [`Job`] is `pamip generate`'s whole run.

use std::path::PathBuf;

use crate::channels::Channels;
use crate::color::ColorSpace;
use crate::edge::EdgeMode;
use crate::encode::CodecOptions;
use crate::error::{Error, Result};
use crate::gutter::{Gutter, GutterFill};
use crate::limits::Limits;
use crate::method::{Method, SolveOptions};
use crate::write::FileFormat;

/// What to read: a mesh file and its texture.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputOptions {
    /// The mesh: Wavefront OBJ, glTF or GLB.
    pub mesh: PathBuf,
    /// Overrides the texture the mesh file names.
    pub texture: Option<PathBuf>,
    /// glTF texture index to process (default: the first base-colour texture).
    pub texture_index: Option<usize>,
    /// Used when the mesh file has no sampler for the texture (default `repeat`).
    pub edge: Option<EdgeMode>,
    /// Default: sRGB for 8-bit images, linear otherwise.
    pub color: Option<ColorSpace>,
}

/// How every chain is made, whatever the command: the least-squares solves and the gutter
/// policy at levels `1..L`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProcessOptions {
    /// How the least-squares methods solve (tolerance, iteration cap, cancel token); the
    /// bounds of the constrained ones always come from the texture's storable range.
    pub solve: SolveOptions,
    /// How far the surface methods' gutter colours reach at levels `1..L` (`--gutter`).
    pub gutter: Gutter,
    /// What those colours are within a band (`--gutter-fill`): level 0's own where it
    /// continues the charts (the default), or push-pull. [`Gutter::Full`] is push-pull
    /// everywhere whatever this says.
    pub gutter_fill: GutterFill,
}

impl ProcessOptions {
    /// Refuses settings out of range ([`Error::Usage`] naming the option).
    pub fn check(&self) -> Result<()> {
        self.solve.check()
    }
}

/// Where the chains go and as what.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputOptions {
    /// Directory of the outputs (created when missing).
    pub out: PathBuf,
    /// File formats of every chain (each listed once; repeats are ignored).
    pub formats: Vec<FileFormat>,
}

impl OutputOptions {
    /// The formats, each once, in the order first given (`-f png -f png` is one format).
    pub fn unique_formats(&self) -> Vec<FileFormat> {
        let mut out: Vec<FileFormat> = Vec::new();
        for &f in &self.formats {
            if !out.contains(&f) {
                out.push(f);
            }
        }
        out
    }
}

impl Default for OutputOptions {
    fn default() -> Self {
        OutputOptions {
            out: PathBuf::from("pamip-out"),
            formats: vec![FileFormat::Png, FileFormat::Ktx2],
        }
    }
}

/// `pamip generate`: one texture's chains, one per method, written as files.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub input: InputOptions,
    /// The methods (each made once; they share one surface measurement).
    pub methods: Vec<Method>,
    /// Normal-map renormalisation, premultiplied alpha, alpha coverage.
    pub channels: Channels,
    pub process: ProcessOptions,
    /// Evaluate every chain's trilinear objective `E` (docs/design.md section 3) for the report.
    /// Needs the moments; a run of area-only methods then measures them too.
    pub objective: bool,
    pub output: OutputOptions,
    pub codec: CodecOptions,
    pub limits: Limits,
    /// Specular anti-aliasing (`--roughness-from`, docs/design.md section 11): the texture is a
    /// roughness (or metallic-roughness) texture whose perceptual roughness (G, or the one
    /// value of a grey image) of levels `1..L` absorbs this normal map's variance over each
    /// texel's footprint on the surface.
    pub roughness_from: Option<std::path::PathBuf>,
}

impl Default for Job {
    fn default() -> Self {
        Job {
            input: InputOptions::default(),
            methods: vec![crate::method::DEFAULT_METHOD],
            channels: Channels::default(),
            process: ProcessOptions::default(),
            objective: false,
            output: OutputOptions::default(),
            codec: CodecOptions::default(),
            limits: Limits::default(),
            roughness_from: None,
        }
    }
}

impl Job {
    /// The one check of a job's options, before anything is read: methods, solver, channels,
    /// and codec against the formats ([`Error::Usage`] naming the option).
    pub fn check(&self) -> Result<()> {
        if self.methods.is_empty() {
            return Err(Error::Usage("no method given".into()));
        }
        self.process.check()?;
        self.channels.check()?;
        if self.roughness_from.is_some() && self.channels.normal_map {
            return Err(Error::Usage(
                "--roughness-from makes a roughness texture's chain; it does not go with \
                 --normal-map"
                    .into(),
            ));
        }
        self.codec
            .check(self.output.formats.contains(&FileFormat::Dds))
    }
}
