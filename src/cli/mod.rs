//! Command-line definitions (clap) and the thin glue to the library.

mod batch;
mod bench;
mod eval;
mod gltf;
mod inspect;
mod progress;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use pamip::pipeline::{self, InputOptions, Job, OutputOptions, ProcessOptions};
use pamip::write::FileFormat;
use pamip::{ColorSpace, EdgeMode, Method};

#[derive(Parser, Debug)]
#[command(
    name = "pamip",
    version,
    about = "Parameterization-aware MIP-maps for textures on triangle meshes",
    long_about = "Makes mip chains for a texture mapped onto a mesh through a UV atlas, \
                  computed over the mesh's surface (Manson & Schaefer, EGSR 2012), next to the \
                  usual image-space baselines."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Make the mip chains of a mesh's texture with one or more methods.
    Generate(GenerateArgs),
    /// Run every method on a built-in example (mesh, atlas and texture made on the fly).
    Demo(DemoArgs),
    /// Time every method at several texture sizes (the docs/design.md section 8 table).
    Bench(bench::BenchArgs),
    /// Render every method from many views and distances and measure the error against the
    /// supersampled truth: report.json, SVG plots, PNG renders and heat maps, index.html.
    Eval(eval::EvalArgs),
    /// Render one image of a mesh with a method's chain (or the truth), as a GPU samples it.
    Render(eval::RenderArgs),
    /// Process a glTF asset: every texture's chain, per its role, into KTX2 (Basis UASTC,
    /// KHR_texture_basisu) or DDS (BC7, MSFT_texture_dds), the PNG/JPEG kept as fallback.
    Gltf(gltf::GltfArgs),
    /// Process many glTF assets (a manifest or a directory) in parallel, skipping up-to-date
    /// outputs; --shard I/N splits the list for job schedulers.
    Batch(batch::BatchArgs),
    /// What the surface says about each texture of an asset (OBJ, glTF, GLB): its uses, size,
    /// texels touched, UV charts and texel density (texels per metre: median, 5th and 95th
    /// percentiles, weighted by area), and the size that meets --texel-density T.
    Inspect(inspect::InspectArgs),
}

#[derive(Args, Debug)]
struct Common {
    /// Mip method; repeat for several (they share one surface measurement). Default: all.
    #[arg(long = "method", short = 'm', value_name = "NAME", value_parser = parse_method)]
    methods: Vec<Method>,
    /// Edge mode when the mesh file gives none (a glTF sampler wins): repeat, clamp or mirror.
    #[arg(long, value_name = "MODE", value_parser = parse_edge)]
    edge: Option<EdgeMode>,
    /// How stored values are filtered: srgb (decode to linear light first; default for 8-bit
    /// images) or linear (filter the stored values; default for 16-bit and float images).
    #[arg(long, value_name = "SPACE", value_parser = parse_color)]
    color: Option<ColorSpace>,
    /// Output format; repeat for several: png (one file per level), ktx2 or dds (one file
    /// per chain; DDS with the DX10 header). Default: png and ktx2.
    #[arg(long = "format", short = 'f', value_name = "FORMAT", value_parser = parse_format)]
    formats: Vec<FileFormat>,
    /// GPU encoding of the ktx2 and dds outputs: none (uncompressed; the KTX2 default), bc7
    /// (BC7 for colour, sRGB or UNORM as the data is, BC5 for --normal-map, BC4 for one
    /// channel; the DDS default), uastc (Basis Universal UASTC, zstd-supercompressed; KTX2
    /// only) or etc1s (Basis Universal ETC1S, BasisLZ; KTX2 only).
    #[arg(long, value_name = "CODEC", value_parser = gltf::parse_codec)]
    codec: Option<pamip::encode::Codec>,
    /// The texture is a tangent-space normal map: filtered as stored (linear) and renormalised
    /// per texel at every level; two-channel (X, Y) input gets Z rebuilt (the chain has three
    /// channels).
    #[arg(long)]
    normal_map: bool,
    /// Alpha: straight (a channel like the others) or premultiplied (colour weighted by alpha
    /// while filtering and divided by it after, so transparent texels add no colour).
    #[arg(long, value_name = "MODE", value_parser = gltf::parse_alpha, default_value = "straight")]
    alpha: pamip::channels::AlphaMode,
    /// Keep the fraction of texels with alpha >= REF at every level equal to level 0's (alpha
    /// test, e.g. foliage; glTF's alphaCutoff).
    #[arg(long, value_name = "REF")]
    alpha_coverage: Option<f32>,
    /// Print one JSON object with the inputs, the level sizes and the timings on stdout.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    process: ProcessArgs,
    #[command(flatten)]
    encoder: CodecArgs,
}

/// `--tolerance`, `--fit-for`, `--gutter` and `--gutter-fill`: how chains are made, the same
/// options in every command that makes them.
#[derive(Args, Debug, Clone)]
pub struct ProcessArgs {
    /// Relative residual at which the least-squares methods stop (docs/design.md section 5).
    #[arg(long, value_name = "T", default_value_t = pamip::method::SolveOptions::DEFAULT_TOLERANCE, value_parser = parse_tolerance)]
    pub tolerance: f64,
    #[command(flatten)]
    pub fit_for: FitForArg,
    #[command(flatten)]
    pub gutter: GutterArg,
}

impl ProcessArgs {
    /// The options; `--gutter-fill` with `--gutter full` is refused (full is push-pull
    /// everywhere: the fill would have no effect).
    pub fn options(&self) -> anyhow::Result<ProcessOptions> {
        let g = &self.gutter;
        if let (pamip::gutter::Gutter::Full, Some(f)) = (g.gutter, g.gutter_fill) {
            return Err(pamip::Error::Usage(format!(
                "--gutter-fill {f} with --gutter full: full is push-pull over the whole empty \
                 space; --gutter-fill chooses what fills a band (--gutter N)"
            ))
            .into());
        }
        let mut p = ProcessOptions {
            gutter: g.gutter,
            gutter_fill: g.gutter_fill.unwrap_or_default(),
            ..ProcessOptions::default()
        };
        p.solve.tolerance = self.tolerance;
        p.solve.fit_for = self.fit_for.fit_for;
        Ok(p)
    }
}

/// `--gutter` and `--gutter-fill`, the same options for generate, demo, gltf, batch and eval.
#[derive(Args, Debug, Clone)]
pub struct GutterArg {
    /// How far the surface methods' gutter filling reaches past the charts at levels 1..L:
    /// N texels of each level (rounded out to 4x4 blocks; the rest of the empty space is one
    /// flat colour, which compresses to almost nothing), or full (push-pull over the whole
    /// empty space, as before compact gutters and own gutters). The default reaches every
    /// texel 16x anisotropic filtering can sample from the surface; raise it for a negative
    /// LOD bias or for other meshes sharing the texture.
    #[arg(long = "gutter", value_name = "N|full", default_value_t = pamip::gutter::Gutter::default(), value_parser = parse_gutter)]
    pub gutter: pamip::gutter::Gutter,
    /// What fills the band of --gutter N: own (the default) keeps level 0's own empty-space
    /// content, filtered as box filters it, in each region of the empty space whose colours
    /// continue the charts it borders (within one 8-bit step), and push-pull elsewhere;
    /// push-pull blends the charts' colours outward everywhere (as before). Not with
    /// --gutter full, which is push-pull everywhere.
    #[arg(long = "gutter-fill", value_name = "own|push-pull", value_parser = parse_gutter_fill)]
    pub gutter_fill: Option<pamip::gutter::GutterFill>,
}

pub fn parse_gutter(s: &str) -> Result<pamip::gutter::Gutter, String> {
    s.parse()
}

pub fn parse_gutter_fill(s: &str) -> Result<pamip::gutter::GutterFill, String> {
    s.parse()
}

/// `--fit-for`, the same option in every command that builds chains.
#[derive(Args, Debug, Clone, Copy)]
pub struct FitForArg {
    /// The sampler pam-render fits its chain for: trilinear (no anisotropic filtering, as
    /// three.js by default), anisotropic (16x anisotropic filtering, as engines commonly force)
    /// or both (half the views each). The other methods ignore it (docs/design.md section 9).
    #[arg(long = "fit-for", value_name = "SAMPLER", default_value_t = pamip::method::FitFor::default(), value_parser = parse_fit_for)]
    pub fit_for: pamip::method::FitFor,
}

pub fn parse_fit_for(s: &str) -> Result<pamip::method::FitFor, String> {
    s.parse()
}

/// The encoders' settings, the same options for generate, demo, gltf and batch.
#[derive(Args, Debug, Clone)]
pub struct CodecArgs {
    /// UASTC encoder effort (--codec uastc), 0 (fastest) to 4 (slowest).
    #[arg(
        long,
        value_name = "N",
        default_value_t = pamip::encode::uastc::UastcOptions::default().quality,
        value_parser = clap::value_parser!(u32).range(0..=4)
    )]
    pub uastc_quality: u32,
    /// zstd level of the UASTC supercompression in KTX2 (--codec uastc), 1 to 22.
    #[arg(
        long,
        value_name = "N",
        default_value_t = pamip::encode::DEFAULT_ZSTD_LEVEL,
        value_parser = clap::value_parser!(i32).range(1..=22)
    )]
    pub zstd_level: i32,
    /// UASTC rate-distortion optimisation (--codec uastc) with this lambda (basisu's
    /// -uastc_rdo_l: larger is smaller and worse; 0.5 to 4 is the useful range). Off unless given.
    #[arg(long, value_name = "LAMBDA")]
    pub uastc_rdo: Option<f32>,
    /// Dictionary size in bytes of the UASTC RDO (basisu's -uastc_rdo_d), 64 to 65536.
    #[arg(
        long,
        value_name = "BYTES",
        default_value_t = pamip::encode::uastc::DEFAULT_RDO_DICT_SIZE,
        value_parser = clap::value_parser!(u32).range(64..=65536)
    )]
    pub uastc_rdo_dict: u32,
    /// ETC1S quality (--codec etc1s), 1 (smallest) to 255 (best) (basisu's -q).
    #[arg(
        long,
        value_name = "N",
        default_value_t = pamip::encode::etc1s::Etc1sOptions::default().quality,
        value_parser = clap::value_parser!(u32).range(1..=255)
    )]
    pub etc1s_quality: u32,
    /// ETC1S compression level (--codec etc1s), 0 (fastest) to 6 (basisu's -comp_level).
    #[arg(
        long,
        value_name = "N",
        default_value_t = pamip::encode::etc1s::Etc1sOptions::default().compression_level,
        value_parser = clap::value_parser!(u32).range(0..=6)
    )]
    pub etc1s_level: u32,
}

impl CodecArgs {
    pub fn settings(&self) -> pamip::encode::CodecSettings {
        let mut s = pamip::encode::CodecSettings::default();
        s.uastc.quality = self.uastc_quality;
        s.uastc.rdo = self.uastc_rdo;
        s.uastc.rdo_dict_size = self.uastc_rdo_dict;
        s.etc1s.quality = self.etc1s_quality;
        s.etc1s.compression_level = self.etc1s_level;
        s.zstd_level = self.zstd_level;
        s
    }
}

#[derive(Args, Debug)]
struct GenerateArgs {
    /// The mesh: Wavefront OBJ (.obj, texture from its MTL's map_Kd) or glTF 2.0 (.gltf, .glb).
    mesh: PathBuf,
    /// The texture image (PNG, JPEG or OpenEXR); overrides the one the mesh file names.
    #[arg(long, short = 't', value_name = "IMAGE")]
    texture: Option<PathBuf>,
    /// glTF only: index of the texture to process (default: the first base-colour texture).
    #[arg(long, value_name = "N")]
    texture_index: Option<usize>,
    /// Directory for the outputs (created if missing).
    #[arg(long, short = 'o', value_name = "DIR", default_value = "pamip-out")]
    out: PathBuf,
    /// Memory budget, such as 4GiB, 512MiB or 8GB (default: the machine's physical memory).
    /// The memory the run needs is estimated before the texture is decoded; a run that would
    /// need more stops with an error that says how much.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    max_memory: Option<u64>,
    /// Specular anti-aliasing: the texture is a roughness texture (G of a metallic-roughness
    /// texture, or a grey roughness image; linear unless --color says otherwise) whose levels
    /// 1 and up absorb this tangent-space normal map's variance over each texel's footprint on
    /// the surface (the normal map is read through the same texture coordinates; any size).
    #[arg(long, value_name = "NORMAL_MAP")]
    roughness_from: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

#[derive(Args, Debug)]
struct DemoArgs {
    /// Directory for the example's mesh, texture and chains (created if missing).
    #[arg(long, short = 'o', value_name = "DIR", default_value = "pamip-demo")]
    out: PathBuf,
    /// Texture size of the example, in texels per side (16 or more).
    #[arg(long, value_name = "N", default_value_t = pamip::demo::DEFAULT_SIZE)]
    size: usize,
    /// Memory budget, such as 4GiB, 512MiB or 8GB (default: the machine's physical memory).
    /// The memory the run needs is estimated before the example is made; a run that would
    /// need more stops with an error that says how much, and writes nothing.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    max_memory: Option<u64>,
    #[command(flatten)]
    common: Common,
}

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
}
fn parse_edge(s: &str) -> Result<EdgeMode, String> {
    s.parse()
}
fn parse_color(s: &str) -> Result<ColorSpace, String> {
    s.parse()
}
fn parse_format(s: &str) -> Result<FileFormat, String> {
    s.parse()
}
fn parse_tolerance(s: &str) -> Result<f64, String> {
    let t: f64 = s.parse().map_err(|_| {
        format!(
            "'{s}' is not a number; give a tolerance between 0 and 1 (such as {:e})",
            pamip::method::SolveOptions::DEFAULT_TOLERANCE
        )
    })?;
    pamip::method::SolveOptions::check_tolerance(t).map_err(|e| e.to_string())?;
    Ok(t)
}
/// `--texel-density` and `--max-texel-density`: a positive number of texels per metre, with
/// the message the library gives wherever a target is given.
pub fn parse_texel_density(s: &str) -> Result<f64, String> {
    let t: f64 = s.parse().map_err(|_| {
        format!("'{s}' is not a number; give a positive number of texels per metre (such as 1024)")
    })?;
    pamip::measure::density::check_texel_density(t).map_err(|e| e.to_string())?;
    Ok(t)
}
fn parse_size(s: &str) -> Result<u64, String> {
    pamip::limits::parse_size(s)
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Generate(a) => {
            let input = InputOptions {
                mesh: a.mesh,
                texture: a.texture,
                texture_index: a.texture_index,
                edge: a.common.edge,
                // A roughness texture is data: linear unless told otherwise.
                color: a.common.color.or(a
                    .roughness_from
                    .is_some()
                    .then_some(pamip::ColorSpace::Linear)),
            };
            let mut j = job(input, a.out, a.max_memory, &a.common)?;
            j.roughness_from = a.roughness_from;
            generate(&j, a.common.json).map(|_| ())
        }
        Command::Demo(a) => demo(a),
        Command::Bench(a) => bench::run(a),
        Command::Eval(a) => eval::run_eval(a),
        Command::Render(a) => eval::run_render(a),
        Command::Gltf(a) => gltf::run(a),
        Command::Batch(a) => batch::run(a),
        Command::Inspect(a) => inspect::run(a),
    }
}

fn job(
    input: InputOptions,
    out: PathBuf,
    max_memory: Option<u64>,
    c: &Common,
) -> anyhow::Result<Job> {
    let defaults = OutputOptions::default();
    Ok(Job {
        input,
        methods: if c.methods.is_empty() {
            Method::ALL.to_vec()
        } else {
            c.methods.clone()
        },
        channels: pamip::channels::Channels {
            normal_map: c.normal_map,
            alpha: c.alpha,
            alpha_coverage: c.alpha_coverage,
            ..Default::default()
        },
        process: c.process.options()?,
        objective: c.json,
        output: OutputOptions {
            out,
            formats: if c.formats.is_empty() {
                defaults.formats
            } else {
                c.formats.clone()
            },
        },
        codec: pamip::encode::CodecOptions {
            codec: c.codec,
            settings: c.encoder.settings(),
        },
        limits: pamip::limits::Limits { max_memory },
        roughness_from: None,
    })
}

fn generate(job: &Job, json: bool) -> anyhow::Result<pipeline::Report> {
    let mut bar = progress::Stages::new(job.methods.len() + 3);
    let report = pipeline::run(job, &mut |s| bar.stage(s))?;
    bar.finish();
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_summary(&report);
    }
    if let Some(failure) = report.failure() {
        anyhow::bail!("{failure}");
    }
    Ok(report)
}

fn print_summary(r: &pipeline::Report) {
    let i = &r.inputs;
    println!(
        "{}: {} triangles ({} degenerate), texture {} {}x{}, {} filtering, edges u={} v={}",
        i.mesh.display(),
        i.measure.triangles,
        i.measure.degenerate,
        i.texture,
        i.width,
        i.height,
        i.color,
        i.edges.u,
        i.edges.v
    );
    for m in &r.methods {
        let secs = r
            .timings
            .get(m.name)
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0);
        println!(
            "  {:<26} {:>2} levels  {:>8.3} s  {} files",
            m.name,
            m.levels.len(),
            secs,
            m.files.len()
        );
    }
    if let Some(dir) = r
        .methods
        .first()
        .and_then(|m| m.files.first())
        .and_then(|f| f.parent())
    {
        println!("outputs in {}", dir.display());
    }
}

fn demo(a: DemoArgs) -> anyhow::Result<()> {
    if a.size < 16 {
        anyhow::bail!("--size must be at least 16 (got {})", a.size);
    }
    let n = a.size;
    pamip::limits::check_texture_size("--size", n, n)?;
    let mesh = a.out.join("demo.obj");
    let texture = a.out.join("demo_texture.png");
    let input = InputOptions {
        mesh: mesh.clone(),
        edge: a.common.edge,
        color: a.common.color,
        ..Default::default()
    };
    let job = job(input, a.out.clone(), a.max_memory, &a.common)?;
    // What generate checks once the example is on disk, checked before it is made or written
    // (so that a refused run writes nothing): the options, and the memory of the run with the
    // example's mesh and its texture (8-bit RGB; the PNG at most its raw size plus deflate's
    // stored-block overhead).
    job.check()?;
    let raw = (n * (3 * n + 1)) as u64;
    let info = pamip::texture::load::TextureInfo {
        width: n,
        height: n,
        format: pamip::texture::StoredFormat {
            depth: pamip::texture::BitDepth::U8,
            channels: 3,
        },
        encoded_bytes: raw + raw / 4096 + 4096,
    };
    let demo_mesh = pamip::demo::mesh();
    let edges = pamip::Edges::both(job.input.edge.unwrap_or_default());
    let request = pipeline::ChainRequest {
        channels: job.channels,
        process: job.process,
        objective: job.objective,
        ..pipeline::ChainRequest::new(&mesh, &demo_mesh, edges, &job.methods)
    };
    request.check_memory(&info, &job.output.formats, &job.limits)?;
    // Every file the run writes (the example, then every chain's) planned before the example
    // is written: one that is a FIFO, socket or block device stops it with nothing written.
    let check = pamip::write::OutputPlan::new().with_hint("choose another --out");
    for f in ["demo.obj", "demo.mtl", "demo_texture.png"] {
        check.output(a.out.join(f))?;
    }
    let levels = pamip::image::level_count(n, n);
    for &m in &job.methods {
        for f in job.output.unique_formats() {
            for p in pipeline::output_paths(&a.out, "demo_texture", m, levels, f) {
                check.output(&p)?;
            }
        }
    }
    drop(check);
    let ex = pamip::demo::example(n);
    pamip::demo::write_example(&ex, &a.out)?;
    drop(ex);
    generate(&job, a.common.json)?;
    if !a.common.json {
        println!("example mesh:    {}", mesh.display());
        println!(
            "example texture: {} (empty space is magenta)",
            texture.display()
        );
        println!(
            "compare e.g. {0}/demo_texture.box.mip3.png with {0}/demo_texture.pam-box.mip3.png",
            a.out.display()
        );
    }
    Ok(())
}
