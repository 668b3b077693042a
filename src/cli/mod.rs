//! Command-line definitions (clap) and the thin glue to the library.

pub mod alloc_peak;
mod bench;
mod progress;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use pamip::pipeline::{self, Format, Job};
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
    /// Time every method at several texture sizes (the DESIGN.md section 8 table).
    Bench(bench::BenchArgs),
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
    /// Output format; repeat for several: png (one file per level) or ktx2 (one file per
    /// chain). Default: both.
    #[arg(long = "format", short = 'f', value_name = "FORMAT", value_parser = parse_format)]
    formats: Vec<Format>,
    /// Print one JSON object with the inputs, the level sizes and the timings on stdout.
    #[arg(long)]
    json: bool,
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
fn parse_format(s: &str) -> Result<Format, String> {
    s.parse()
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Generate(a) => {
            let job = job(a.mesh, a.texture, a.texture_index, a.out, &a.common);
            generate(&job, a.common.json).map(|_| ())
        }
        Command::Demo(a) => demo(a),
        Command::Bench(a) => bench::run(a),
    }
}

fn job(
    mesh: PathBuf,
    texture: Option<PathBuf>,
    texture_index: Option<usize>,
    out: PathBuf,
    c: &Common,
) -> Job {
    Job {
        mesh,
        texture,
        texture_index,
        methods: if c.methods.is_empty() {
            Method::ALL.to_vec()
        } else {
            c.methods.clone()
        },
        edge: c.edge,
        color: c.color,
        formats: if c.formats.is_empty() {
            vec![Format::Png, Format::Ktx2]
        } else {
            c.formats.clone()
        },
        out,
    }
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
    let ex = pamip::demo::example(a.size);
    let mesh = a.out.join("demo.obj");
    let texture = a.out.join("demo_texture.png");
    pamip::demo::write_example(&ex, &a.out)?;
    let job = job(mesh.clone(), None, None, a.out.clone(), &a.common);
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
