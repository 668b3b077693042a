//! `pamip eval` (render-space error of every method, with a report; `--corpus`: the frozen
//! content corpus) and `pamip render` (one image of a mesh with a method's chain, or the truth).

mod corpus;

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::progress;
use pamip::eval::load::SceneOptions;
use pamip::eval::{self, Options, Progress, Renderer, Scene};
use pamip::limits::Limits;
use pamip::render::{self, Frame};
use pamip::texture::{BitDepth, StoredFormat};
use pamip::write::OutputPlan;
use pamip::{ColorSpace, EdgeMode, Method};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SceneKind {
    /// The mesh's own orbit: views on a Fibonacci sphere around its bounding sphere.
    Orbit,
    /// The built-in nonuniform plane (frontal and grazing, trilinear and anisotropic).
    Plane,
}

/// What `eval` and `render` share: the scene and how it is seen.
#[derive(Args, Debug)]
pub struct SceneArgs {
    /// The mesh (OBJ or glTF); not needed with --scene plane.
    mesh: Option<PathBuf>,
    /// The texture image; overrides the one the mesh file names (with --scene plane: replaces
    /// the built-in texture).
    #[arg(long, short = 't', value_name = "IMAGE")]
    texture: Option<PathBuf>,
    /// glTF only: index of the texture (default: the first base-colour texture).
    #[arg(long, value_name = "N")]
    texture_index: Option<usize>,
    /// orbit (the mesh's own views) or plane (the built-in nonuniform plane).
    #[arg(long, value_enum, default_value = "orbit")]
    scene: SceneKind,
    /// View directions on the Fibonacci sphere (orbit scene).
    #[arg(long, value_name = "N", default_value_t = 8)]
    views: usize,
    /// Image width and height in pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = 512)]
    size: usize,
    /// Truth samples per pixel axis: S x S stratified samples per pixel.
    #[arg(long, value_name = "S", default_value_t = 8)]
    samples: usize,
    /// Maximum anisotropy of the test renders, 1 to 16 (1: trilinear). The plane scene always
    /// adds anisotropic views (16x unless this says more than 1).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    aniso: u32,
    /// Edge mode when the mesh file gives none: repeat, clamp or mirror.
    #[arg(long, value_name = "MODE", value_parser = super::parse_edge)]
    edge: Option<EdgeMode>,
    /// srgb or linear (default: srgb for 8-bit images).
    #[arg(long, value_name = "SPACE", value_parser = super::parse_color)]
    color: Option<ColorSpace>,
    /// Vertical field of view, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 40.0)]
    fov: f64,
    /// Texture size of the plane scene's built-in texture.
    #[arg(long, value_name = "N", default_value_t = 512)]
    plane_texture_size: usize,
    /// Test renderer: software (exact GPU sampling rules) or gpu (wgpu, the adapter's own
    /// sampler; the truth stays the software one).
    #[arg(long, value_name = "NAME", default_value = "software", value_parser = parse_renderer)]
    renderer: Renderer,
    /// Memory budget, such as 4GiB, 512MiB or 8GB (default: the machine's physical memory).
    /// The memory the chains need is estimated before the texture is decoded (or made); a run
    /// that would need more stops with an error that says how much.
    #[arg(long, value_name = "SIZE", value_parser = super::parse_size)]
    max_memory: Option<u64>,
    /// `--tolerance` and `--gutter`, as in generate: the chains rendered are the ones it
    /// writes.
    #[command(flatten)]
    process: super::ProcessArgs,
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Mip method; repeat for several. Default: box, box-ignore and every surface method.
    #[arg(long = "method", short = 'm', value_name = "NAME", value_parser = super::parse_method)]
    methods: Vec<Method>,
    /// Distances per view; each doubles the last (the screen size halves).
    #[arg(long, value_name = "N", default_value_t = 8)]
    distances: usize,
    /// Write renders and heat maps for the first N views (every distance).
    #[arg(long, value_name = "N", default_value_t = 4)]
    images: usize,
    /// Output directory: report.json, plots/, images/, index.html.
    #[arg(long, short = 'o', value_name = "DIR", default_value = "pamip-eval")]
    out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Run the frozen content corpus (Spot and the plane with many textures, generated worst
    /// cases; fixed views, distances and sizes) and write corpus.json, corpus.md and
    /// index.html, with each scene's report under scenes/.
    #[arg(long, conflicts_with_all = [
        "mesh", "texture", "texture_index", "scene", "views", "size", "samples", "aniso", "edge",
        "color", "fov", "plane_texture_size", "renderer", "distances", "images", "codec", "gutter",
    ])]
    corpus: bool,
    /// With --corpus: the shared assets (spot/ and textures/; default ../shared/assets);
    /// scenes whose files are missing are skipped with a warning.
    #[arg(long, value_name = "DIR")]
    assets: Option<PathBuf>,
    /// With --corpus: only these scenes, comma-separated (a trailing * matches a prefix:
    /// plane-*); a missing asset is then an error.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    scenes: Vec<String>,
    /// Render the chains as a GPU reads them after this codec: bc7, uastc, etc1s (or none):
    /// encoded (with the encoder options below) and decoded back. Default: the stored format
    /// alone.
    #[arg(long, value_name = "CODEC", value_parser = super::gltf::parse_codec)]
    codec: Option<pamip::encode::Codec>,
    #[command(flatten)]
    encoder: super::CodecArgs,
    /// Shaded evaluation of specular anti-aliasing on the plane: GGX specular from this normal
    /// map's chain and the --texture metallic-roughness chain (plain, and with the roughness
    /// widened by each variance model) against the truth shaded from level 0 at 2S x 2S
    /// samples; `bumpy` generates a bumpy normal map and a glossy texture of
    /// --plane-texture-size. Writes shaded.json into --out and prints the table.
    #[arg(long, value_name = "NORMAL_MAP", conflicts_with = "corpus")]
    shaded: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// The method whose chain is rendered (default box); see also --truth.
    #[arg(long, short = 'm', value_name = "NAME", value_parser = super::parse_method)]
    method: Option<Method>,
    /// Render the supersampled truth instead of a method.
    #[arg(long, conflicts_with = "method")]
    truth: bool,
    /// Which view (0-based: the orbit's Fibonacci direction, or the plane's frontal, grazing,
    /// frontal-aniso, grazing-aniso).
    #[arg(long, value_name = "K", default_value_t = 0)]
    view: usize,
    /// Camera distance in units of the fit distance (1: the bounding sphere fills the height).
    #[arg(long, value_name = "D", default_value_t = 1.0)]
    distance: f64,
    /// The PNG to write (RGBA 8-bit; transparent where the mesh is not).
    #[arg(long, short = 'o', value_name = "FILE", default_value = "render.png")]
    out: PathBuf,
}

fn parse_renderer(s: &str) -> Result<Renderer, String> {
    s.parse()
}

/// The library's scene options of the command line's.
fn scene_options(a: &SceneArgs) -> SceneOptions {
    SceneOptions {
        kind: match a.scene {
            SceneKind::Orbit => eval::load::SceneKind::Orbit,
            SceneKind::Plane => eval::load::SceneKind::Plane,
        },
        mesh: a.mesh.clone(),
        texture: a.texture.clone(),
        texture_index: a.texture_index,
        views: a.views,
        aniso: a.aniso,
        edge: a.edge,
        color: a.color,
        fov: a.fov,
        plane_texture_size: a.plane_texture_size,
        limits: Limits {
            max_memory: a.max_memory,
        },
    }
}

pub fn run_eval(a: EvalArgs) -> anyhow::Result<()> {
    if a.corpus {
        return corpus::run(&a);
    }
    if let Some(normal) = &a.shaded {
        return run_shaded(&a, normal);
    }
    if a.assets.is_some() || !a.scenes.is_empty() {
        anyhow::bail!("--assets and --scenes go with --corpus");
    }
    let scene_opts = scene_options(&a.scene);
    scene_opts.check(a.scene.size, a.scene.samples)?;
    let methods = if a.methods.is_empty() {
        eval::default_methods()
    } else {
        a.methods.clone()
    };
    // Every file read, then every file written, checked before anything is built.
    let opts = Options {
        methods,
        distances: a.distances,
        size: a.scene.size,
        samples: a.scene.samples,
        image_views: a.images,
        renderer: a.scene.renderer,
        process: a.scene.process.options()?,
        codec: pamip::encode::CodecOptions {
            codec: a.codec,
            settings: a.encoder.settings(),
        },
    };
    opts.check()?;
    let plan = OutputPlan::new().with_hint("choose another --out");
    let scene = scene_opts.load(a.scene.views, &opts.methods, &plan)?;
    eval::plan_outputs(&scene, &opts, &a.out, &plan)?;
    eval::check_memory(&scene, &opts, &scene_opts.limits, 0)?;
    let bar = progress::bar(0, progress::TEMPLATE);
    let mut progress = |p: Progress| {
        if let Some(b) = &bar {
            progress::eval_step(b, p);
        }
    };
    let report = eval::evaluate(&scene, &opts, &a.out, &plan, &mut progress)?;
    // Every file is staged: renamed into place together (a failure before leaves nothing).
    plan.commit()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if a.json {
        let v = serde_json::json!({
            "summary": report.summary,
            "timings": report.timings,
            "report": a.out.join("report.json"),
            "index": a.out.join("index.html"),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} ({}), {} views x {} distances, {}x{} px, S = {}, {} renderer",
            scene.mesh_name,
            scene.kind,
            scene.views.len(),
            opts.distances,
            opts.size,
            opts.size,
            opts.samples,
            match opts.renderer {
                Renderer::Software => "software",
                Renderer::Gpu => "gpu",
            }
        );
        println!(
            "  {:>4}  {:<26} {:>9} {:>9} {:>9} {:>7} {:>7} {:>11} {:>13}",
            "rank",
            "method",
            "RMSE",
            "PSNR dB",
            "pooled",
            "FLIP",
            "pooled",
            "worse/box",
            "max RMSE/box"
        );
        for s in &report.summary {
            println!(
                "  {:>4}  {:<26} {:>9.5} {:>9.2} {:>9.5} {:>7.4} {:>7.4} {:>11} {:>13}",
                s.rank,
                s.method,
                s.rmse,
                s.psnr,
                s.rmse_pooled,
                s.flip,
                s.flip_pooled,
                s.worse_than_box
                    .map(|n| n.to_string())
                    .unwrap_or_else(|| "-".into()),
                s.max_ratio_to_box
                    .map(|r| format!("{r:.3}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
        println!(
            "total {:.1} s; report in {}",
            report
                .timings
                .get("total")
                .and_then(|v| v.as_f64())
                .unwrap_or(0.0),
            a.out.join("index.html").display()
        );
    }
    Ok(())
}

pub fn run_render(a: RenderArgs) -> anyhow::Result<()> {
    let scene_opts = scene_options(&a.scene);
    scene_opts.check(a.scene.size, a.scene.samples)?;
    if !(a.distance > 0.0 && a.distance.is_finite()) {
        anyhow::bail!("--distance must be positive (got {})", a.distance);
    }
    if a.view >= pamip::limits::MAX_VIEWS {
        return Err(pamip::Error::Limit(format!(
            "--view {} is out of range; views go from 0 to {}",
            a.view,
            pamip::limits::MAX_VIEWS - 1
        ))
        .into());
    }
    let views = a.scene.views.max(a.view + 1);
    let method = a.method.unwrap_or(Method::Box);
    let methods = [method];
    let plan = OutputPlan::new().with_hint("choose another --out");
    let scene = scene_opts.load(views, &methods, &plan)?;
    let Some(view) = scene.views.get(a.view) else {
        anyhow::bail!(
            "--view {} out of range: the scene has {} views",
            a.view,
            scene.views.len()
        );
    };
    // Refused before any work when it would replace an input.
    plan.output(&a.out)?;
    // One chain and one render (no strip), within the memory budget before either is made.
    let render_opts = Options {
        methods: methods.to_vec(),
        distances: 1,
        size: a.scene.size,
        samples: a.scene.samples,
        image_views: 0,
        ..Options::default()
    };
    eval::check_memory(&scene, &render_opts, &scene_opts.limits, 0)?;
    let camera = scene.orbit.camera(view, a.distance, a.scene.size);
    let frame = Frame::new(&scene.mesh, &camera);
    let process = a.scene.process.options()?;
    let (chains, _, _) = eval::make_scene_chains(&scene, &methods, process, &mut |_| {})?;
    let stored = eval::as_stored(&scene.texture, &chains[0].levels);
    let r = if a.truth {
        render::truth(&frame, &stored[0], scene.edges, a.scene.samples)
    } else {
        match a.scene.renderer {
            Renderer::Software => render::render(&frame, &stored, scene.edges, view.aniso),
            Renderer::Gpu => {
                let mut r = gpu_render(&scene, &stored, &camera, view.aniso)?;
                let (w0, h0) = (stored[0].width, stored[0].height);
                r.set_exact_lod(&frame, w0, h0, stored.len(), view.aniso);
                r
            }
        }
    };
    let d = r.display(scene.texture.color);
    let c = r.channels;
    let mut img = pamip::Image::new(r.width, r.height, 4);
    for p in 0..r.width * r.height {
        let t = &mut img.data[p * 4..p * 4 + 4];
        if r.mask[p] {
            for (k, v) in t.iter_mut().take(3).enumerate() {
                *v = d[p * c + if c >= 3 { k } else { 0 }];
            }
            t[3] = 1.0;
        }
    }
    let png = pamip::write::encode_png(
        &img,
        StoredFormat {
            depth: BitDepth::U8,
            channels: 4,
        },
    )?;
    plan.stage(&a.out, &png)?;
    plan.commit()?;
    println!(
        "{}: {} of {} ({}), view {} at distance {}, {} covered pixels, mean LOD {:.2}",
        a.out.display(),
        if a.truth {
            format!("truth (S = {})", a.scene.samples)
        } else {
            method.to_string()
        },
        scene.mesh_name,
        scene.kind,
        view.name,
        a.distance,
        r.pixels(),
        r.mean_lod()
    );
    Ok(())
}

fn gpu_render(
    scene: &Scene,
    stored: &[pamip::Image],
    camera: &render::Camera,
    aniso: u32,
) -> anyhow::Result<render::Render> {
    #[cfg(feature = "gpu")]
    {
        let g = render::gpu::GpuRenderer::new(&scene.mesh, camera.width, camera.height)?;
        let (t, c) = (scene.texture.format, scene.texture.color);
        let t = g.upload(stored, scene.edges, t, c)?;
        Ok(g.render(camera, &t, aniso)?)
    }
    #[cfg(not(feature = "gpu"))]
    {
        let _ = (scene, stored, camera, aniso);
        anyhow::bail!("this build has no GPU renderer (build with the `gpu` feature)")
    }
}

/// `pamip eval --shaded`: the shaded evaluation of specular anti-aliasing.
fn run_shaded(a: &EvalArgs, normal: &std::path::Path) -> anyhow::Result<()> {
    use pamip::eval::shaded::{self, ShadedOptions};
    use pamip::mesh::TextureRef;
    use pamip::texture::load::load_texture;
    use pamip::Texture;
    let linear = |img, channels| {
        Texture::from_stored(
            img,
            StoredFormat {
                depth: BitDepth::U8,
                channels,
            },
            ColorSpace::Linear,
        )
    };
    // The one output, checked before any work as every command's (never onto an input, a
    // FIFO, a socket or a block device; a character device is written through).
    let path = a.out.join("shaded.json");
    let plan = OutputPlan::new().with_hint("choose another --out");
    if normal.as_os_str() != "bumpy" {
        plan.input(normal);
        plan.inputs(&a.scene.texture);
    }
    plan.output(&path)?;
    let (normal_tex, orm, name) = if normal.as_os_str() == "bumpy" {
        let n = a.scene.plane_texture_size;
        (
            linear(shaded::bumpy_normal_map(n), 3),
            linear(shaded::glossy_orm(n), 3),
            format!("generated bumpy plane {n}x{n}"),
        )
    } else {
        let Some(t) = &a.scene.texture else {
            anyhow::bail!(
                "--shaded {}: name the metallic-roughness texture with --texture",
                normal.display()
            );
        };
        let load = |p: &std::path::Path| {
            load_texture(&TextureRef::File(p.to_path_buf()), Some(ColorSpace::Linear))
        };
        (
            load(normal)?,
            load(t)?,
            format!("{} with {}", normal.display(), t.display()),
        )
    };
    let opts = ShadedOptions {
        method: a
            .methods
            .first()
            .copied()
            .unwrap_or(pamip::method::DEFAULT_METHOD),
        distances: a.distances,
        size: a.scene.size,
        samples: a.scene.samples,
        process: a.scene.process.options()?,
        ..ShadedOptions::default()
    };
    let report = shaded::evaluate_shaded(&normal_tex, &orm, &opts)?;
    plan.stage(&path, serde_json::to_string_pretty(&report)?.as_bytes())?;
    plan.commit()?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{name}: shaded (GGX, 3 lights), {} chains, {}x{} px, truth 2S = {}",
        report.method,
        report.size,
        report.size,
        2 * report.samples
    );
    let models: Vec<String> = opts.models.iter().map(|m| m.to_string()).collect();
    print!(
        "  {:<16} {:>5} {:>6} {:>8} {:>9}",
        "view", "dist", "lod", "noise", "plain"
    );
    for m in &models {
        print!(" {m:>9}");
    }
    println!();
    for r in &report.rows {
        print!(
            "  {:<16} {:>5} {:>6.2} {:>8.5} {:>9.5}",
            r.view, r.distance, r.mean_lod, r.truth_noise, r.plain
        );
        for x in &r.adjusted {
            print!(" {x:>9.5}");
        }
        println!();
    }
    println!(
        "  rows the truth resolves (noise < plain): mean RMSE plain -> adjusted (change; geometric mean of the rows' ratios)"
    );
    for s in &report.summary {
        println!(
            "  {:<9} lod>=2 ({:>2} rows): {:.5} -> {:.5} ({:+.1}%; {:+.1}%)   lod<2 ({:>2} rows): {:.5} -> {:.5} ({:+.1}%; {:+.1}%; worst row {:+.1}%)",
            s.model.to_string(),
            s.far_rows,
            s.far_plain,
            s.far_adjusted,
            100.0 * s.far_change,
            100.0 * s.far_change_geomean,
            s.near_rows,
            s.near_plain,
            s.near_adjusted,
            100.0 * s.near_change,
            100.0 * s.near_change_geomean,
            100.0 * s.near_worst_change
        );
    }
    println!("report in {}", path.display());
    Ok(())
}
