//! Render-space evaluation of mip methods (docs/design.md section 7): every method's chain is
//! rendered from every view at every distance exactly as a GPU samples it, compared with the
//! supersampled truth, and reported as `report.json`, SVG plots, PNG renders with error heat
//! maps, and one `index.html` that shows them.
//!
//! The protocol, fixed before any result:
//!
//! * **Chains.** Each method's chain is made by the chain stage of every command
//!   ([`crate::pipeline::make_chains`]: one surface measurement, the gutter policy) and then
//!   stored as the texture would be shipped: encoded to the input's stored format (8-bit sRGB
//!   for 8-bit images) and decoded back, so that what is rendered is what a GPU would read
//!   (clamped and quantised), and with `--codec` encoded and decoded back too.
//! * **Test render.** [`crate::render::render`]: one sample at each pixel centre, exact UV
//!   Jacobian, trilinear or anisotropic filtering (the view's `aniso`).
//! * **Truth.** [`crate::render::truth`]: the mean of level 0, bilinear, over `S x S` jittered
//!   stratified samples of the pixel that hit the mesh.
//! * **Metric.** Over the pixels whose centre covers the mesh (and, for the GPU renderer, that it
//!   covered too): RMSE of display values (sRGB-encoded for sRGB textures, in `[0, 1]`, colour
//!   channels only: alpha is left out), PSNR `= 20 log10(1 / RMSE)`, and the RMSE of the linear
//!   working values.
//! * **Views.** The scene's [`View`]s at distances `1, 2, 4, ...` times the distance at which the
//!   bounding sphere fills the image height.
//!
//! Every output file is named before anything is built ([`output_files`]), checked against the
//! inputs in an [`OutputPlan`], staged as it is made and renamed into place together at the
//! end: a failed or interrupted evaluation leaves nothing.

pub mod corpus;
pub mod flip;
pub mod html;
pub mod images;
pub mod load;
pub mod overshoot;
pub mod plot;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::color::ColorSpace;
use crate::edge::Edges;
use crate::encode::CodecOptions;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::mesh::Mesh;
use crate::method::Method;
use crate::pipeline::{make_chains, ChainRequest, MadeChain, ProcessOptions};
use crate::render::{self, scene, Frame, Orbit, Render, View};
use crate::texture::{BitDepth, StoredFormat, Texture};
use crate::write::OutputPlan;

/// What `pamip eval` compares when no method is named: every method that knows the surface,
/// `box`, the baseline, and `kaiser`, Basis Universal's default (the image-space `tent` and
/// `lanczos3` only when asked).
pub fn default_methods() -> Vec<Method> {
    // The method table says which (`Method::shown_in_eval`).
    Method::ALL
        .into_iter()
        .filter(|m| m.shown_in_eval())
        .collect()
}

/// Which renderer makes the test renders (the truth is always the software one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Renderer {
    /// [`crate::render::render`].
    #[default]
    Software,
    /// `wgpu` with the chain as a real mip-mapped texture and the GPU's own sampler
    /// ([`crate::render::gpu`]).
    Gpu,
}

pamip_core::named_values!(
    Renderer,
    "renderer",
    Or,
    [Software = "software", Gpu = "gpu"]
);

/// What the plane scene calls its mesh ([`Scene::mesh_name`]; errors about it name this).
pub const PLANE_MESH: &str = "built-in nonuniform plane";

/// A mesh with its texture and the views to evaluate it from.
#[derive(Clone, Debug)]
pub struct Scene {
    /// `"orbit"` (the asset's own) or `"plane"`.
    pub kind: &'static str,
    /// What the report calls the mesh (a path, or `"built-in nonuniform plane"`).
    pub mesh_name: String,
    pub texture_name: String,
    pub mesh: Mesh,
    pub texture: Texture,
    pub edges: Edges,
    pub views: Vec<View>,
    pub orbit: Orbit,
}

impl Scene {
    /// The asset's orbit: `views` directions on a Fibonacci sphere, all with `aniso`.
    pub fn orbit(
        mesh: Mesh,
        texture: Texture,
        edges: Edges,
        views: usize,
        aniso: u32,
        fov_y_deg: f64,
    ) -> Scene {
        let orbit = Orbit::of(&mesh, fov_y_deg);
        Scene {
            kind: "orbit",
            mesh_name: String::new(),
            texture_name: String::new(),
            mesh,
            texture,
            edges,
            views: scene::fibonacci_views(views, aniso),
            orbit,
        }
    }

    /// The nonuniform plane with the built-in `texture_size`-texel texture (8-bit sRGB), or with
    /// `texture` when given; views frontal and grazing, trilinear and `aniso`-x anisotropic
    /// (16 when `aniso` is 1).
    pub fn plane(
        texture: Option<Texture>,
        texture_size: usize,
        edges: Edges,
        aniso: u32,
        fov_y_deg: f64,
    ) -> Scene {
        let mesh = scene::nonuniform_plane();
        let (texture, texture_name) = match texture {
            Some(t) => (t, String::new()),
            None => (
                Texture::from_stored(
                    scene::plane_texture(texture_size),
                    StoredFormat {
                        depth: BitDepth::U8,
                        channels: 3,
                    },
                    ColorSpace::Srgb,
                ),
                format!("built-in {texture_size}x{texture_size} checker"),
            ),
        };
        let orbit = Orbit::of(&mesh, fov_y_deg);
        Scene {
            kind: "plane",
            mesh_name: PLANE_MESH.into(),
            texture_name,
            mesh,
            texture,
            edges,
            views: scene::plane_views(if aniso > 1 { aniso } else { 16 }),
            orbit,
        }
    }
}

/// How to evaluate.
#[derive(Clone, Debug)]
pub struct Options {
    pub methods: Vec<Method>,
    /// Distances per view (`1, 2, 4, ...` times the fit distance).
    pub distances: usize,
    /// Image width and height, pixels.
    pub size: usize,
    /// Truth samples per pixel axis (`S`).
    pub samples: usize,
    /// Write the renders and heat maps of the first `image_views` views (all distances).
    pub image_views: usize,
    pub renderer: Renderer,
    /// The solver and the gutter policy (as `pamip generate`'s `--tolerance` and `--gutter`).
    pub process: ProcessOptions,
    /// Render the chains as a GPU reads them after this codec (`--codec`, with the encoders'
    /// settings): encoded and decoded back ([`shipped`]); `codec: None`: the stored format
    /// alone.
    pub codec: CodecOptions,
}

impl Options {
    /// The one check of an evaluation's options, before anything is loaded: methods,
    /// distances, the solver, the codec ([`Error::Usage`] or [`Error::Limit`] naming the
    /// option).
    pub fn check(&self) -> Result<()> {
        if self.methods.is_empty() {
            return Err(Error::Usage("no method given".into()));
        }
        load::check_distances(self)?;
        self.process.check()?;
        self.codec.check(false)
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            methods: default_methods(),
            distances: 8,
            size: 512,
            samples: 8,
            image_views: 4,
            renderer: Renderer::Software,
            process: ProcessOptions::default(),
            codec: CodecOptions::default(),
        }
    }
}

/// One line of `results`: one method, view and distance.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Row {
    pub method: String,
    pub view: String,
    /// Camera distance in units of the fit distance (`1, 2, 4, ...`).
    pub distance: f64,
    /// RMSE of display values against the truth.
    pub rmse: f64,
    /// `20 log10(1 / rmse)`; null when the render equals the truth.
    pub psnr: Option<f64>,
    /// RMSE of linear working values.
    pub rmse_linear: f64,
    /// Mean FLIP over the compared pixels ([`flip`]).
    pub flip: f64,
    /// Mean level of detail the test render's probes used.
    pub mean_lod: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// One method's means over all rows.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MethodSummary {
    pub method: String,
    /// 1 = lowest mean RMSE.
    pub rank: usize,
    /// Mean of the rows' RMSE (every view and distance counts alike).
    pub rmse: f64,
    /// Mean of the rows' PSNR.
    pub psnr: f64,
    /// Mean of the rows' linear RMSE.
    pub rmse_linear: f64,
    /// RMSE over every compared pixel of every row together (close views, with more pixels,
    /// weigh more).
    pub rmse_pooled: f64,
    /// Mean of the rows' FLIP, and FLIP over every compared pixel of every row.
    pub flip: f64,
    pub flip_pooled: f64,
    /// Rows (view, distance) where this method's RMSE is above `box`'s (null without `box`).
    pub worse_than_box: Option<usize>,
    /// The largest `rmse / rmse(box)` over rows (null without `box`).
    pub max_ratio_to_box: Option<f64>,
    /// Rows where this method has the lowest RMSE of all.
    pub best: usize,
    /// Seconds to build the chain.
    pub build_seconds: f64,
}

/// Everything `report.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub settings: serde_json::Value,
    pub results: Vec<Row>,
    pub summary: Vec<MethodSummary>,
    /// Per method, how far its levels leave the local range of level 0 ([`overshoot`]).
    pub overshoot: Vec<overshoot::Overshoot>,
    /// Seconds: `measure`, `chains`, `truth`, `render`, `images`, `total`.
    pub timings: serde_json::Map<String, serde_json::Value>,
}

impl Report {
    /// The entries of the settings' list `key` (`methods`, `views`); none when it is missing.
    pub(crate) fn setting_list(&self, key: &str) -> &[serde_json::Value] {
        self.settings
            .get(key)
            .and_then(|v| v.as_array())
            .map_or(&[], |a| a.as_slice())
    }

    /// The methods of the settings, in their order: a method's colour in the plots and on the
    /// page is its position here.
    pub(crate) fn setting_methods(&self) -> Vec<String> {
        self.setting_list("methods")
            .iter()
            .filter_map(|s| s.as_str().map(String::from))
            .collect()
    }
}

/// What a progress display hears.
#[derive(Clone, Debug)]
pub enum Progress {
    /// Building `method`'s chain.
    Chain(Method),
    /// Renders start: `total` steps (truth and test renders).
    Renders(usize),
    /// One more render done; the message says which.
    Render(String),
}

/// The working values of stored levels as a shipped texture holds them: quantised to
/// `texture`'s stored format (8/16-bit formats rounded) and decoded back.
pub fn as_stored(texture: &Texture, stored: &[Image]) -> Vec<Image> {
    stored
        .iter()
        .map(|l| {
            let mut s = l.clone();
            match texture.format.depth {
                BitDepth::U8 => s
                    .data
                    .iter_mut()
                    .for_each(|x| *x = crate::write::quantize_u8(*x) as f32 / 255.0),
                BitDepth::U16 => s
                    .data
                    .iter_mut()
                    .for_each(|x| *x = crate::write::quantize_u16(*x) as f32 / 65535.0),
                BitDepth::F32 => {}
            }
            Texture::from_stored(s, texture.format, texture.color).image
        })
        .collect()
}

/// What a GPU reads of each chain, as `pamip generate` ships it: every level in the texture's
/// stored format ([`as_stored`]) and, with `opts.codec`, encoded and decoded back
/// (`crate::encode::round_trip`, with the codec's settings).
pub fn shipped(scene: &Scene, opts: &Options, chains: &[MadeChain]) -> Result<Vec<Vec<Image>>> {
    let t = &scene.texture;
    chains
        .iter()
        .map(|c| {
            let Some(codec) = opts.codec.codec else {
                return Ok(as_stored(t, &c.levels));
            };
            let sampling = crate::encode::Sampling::Stored { normal_map: false };
            let settings = &opts.codec.settings;
            let raw = as_stored(t, &c.levels)
                .iter()
                .map(|l| t.to_stored(l))
                .collect::<Vec<_>>();
            let back = crate::encode::round_trip(&raw, t.color, codec, settings, sampling)?;
            Ok(back
                .into_iter()
                .map(|l| Texture::from_stored(l, t.format, t.color).image)
                .collect())
        })
        .collect()
}

/// The memory an evaluation of `scene` with `opts` needs ([`crate::limits::estimate_eval_memory`]:
/// its chains, their stored copies and the renders), plus `held` bytes the caller keeps (other
/// scenes), checked against the budget of `limits` once the scene is loaded and before any
/// chain is built or anything rendered: [`Error::Limit`] saying how much. `pamip render` is
/// one method with no strip (`opts.image_views` 0).
pub fn check_memory(
    scene: &Scene,
    opts: &Options,
    limits: &crate::limits::Limits,
    held: u64,
) -> Result<crate::limits::MemoryEstimate> {
    use crate::limits::{estimate_eval_memory, RenderShape, RunShape};
    let img = &scene.texture.image;
    let mut methods = opts.methods.clone();
    methods.sort();
    methods.dedup();
    // What make_scene_chains measures.
    let name = Path::new(&scene.mesh_name);
    let needs = ChainRequest::new(name, &scene.mesh, scene.edges, &methods).needs();
    let plan = crate::measure::SurfaceMeasure::plan(
        &scene.mesh,
        img.width,
        img.height,
        scene.edges,
        needs,
    )
    .map_err(|e| match e {
        Error::Limit(m) => Error::Limit(format!("{}: {m}", scene.mesh_name)),
        e => e,
    })?;
    let threads = rayon::current_num_threads();
    let views = &scene.views;
    let shared = (0..views.len()).any(|i| {
        (i + 1..views.len())
            .any(|j| views[j].direction == views[i].direction && views[j].up == views[i].up)
    });
    let mut estimate = estimate_eval_memory(
        &RunShape {
            width: img.width,
            height: img.height,
            channels: img.channels,
            depth: scene.texture.format.depth,
            encoded_bytes: 0,
            triangles: scene.mesh.triangles.len(),
            methods: &methods,
            formats: &[],
            measure: Some(plan),
            threads,
        },
        &RenderShape {
            size: opts.size,
            channels: img.channels,
            samples: opts.samples,
            triangles: scene.mesh.triangles.len(),
            methods: methods.len(),
            strips: opts.image_views > 0,
            kept_truths: if shared { opts.distances } else { 0 },
            rows: views.len() * opts.distances * methods.len(),
            threads,
        },
    );
    estimate.bytes += held;
    let what = || {
        format!(
            "{} x {} texture, {} channels, {} method(s), {} triangles, renders of {} x {} pixels \
             with {} x {} truth samples",
            img.width,
            img.height,
            img.channels,
            methods.len(),
            scene.mesh.triangles.len(),
            opts.size,
            opts.size,
            opts.samples,
            opts.samples,
        )
    };
    let advice = "choose fewer methods, a smaller --size or --samples, or a smaller texture";
    limits.check_run(estimate.bytes, what, advice)?;
    Ok(estimate)
}

/// Squared-error sums of one render against the truth.
#[derive(Clone, Copy, Debug, Default)]
pub struct Errors {
    pub rmse: f64,
    pub rmse_linear: f64,
    pub pixels: usize,
}

/// RMSE (display and linear) of `test` against `truth` over the pixels both cover; `display_*`
/// are the [`Render::display`] values. Colour channels only (alpha left out).
pub fn errors(
    test: &Render,
    truth: &Render,
    display_test: &[f32],
    display_truth: &[f32],
) -> Errors {
    let c = truth.channels;
    let colour = if c == 2 || c == 4 { c - 1 } else { c };
    let (mut sd, mut sl, mut n) = (0.0f64, 0.0f64, 0usize);
    for p in 0..truth.mask.len() {
        if !(truth.mask[p] && test.mask[p]) {
            continue;
        }
        n += 1;
        for k in 0..colour {
            let i = p * c + k;
            let d = (display_test[i] - display_truth[i]) as f64;
            let l = (test.color[i] - truth.color[i]) as f64;
            sd += d * d;
            sl += l * l;
        }
    }
    let m = (n * colour).max(1) as f64;
    Errors {
        rmse: (sd / m).sqrt(),
        rmse_linear: (sl / m).sqrt(),
        pixels: n,
    }
}

fn psnr(rmse: f64) -> Option<f64> {
    (rmse > 0.0).then(|| -20.0 * rmse.log10())
}

/// Every method's chain of `scene`, made by the chain stage of every command
/// ([`make_chains`]: one measurement, the gutter policy of `process`), with the per-texel
/// surface areas of that measurement (for the overshoot statistics) and the measuring time
/// (seconds). UVs past the limits and a mesh with nothing to measure are errors naming the
/// scene's mesh; a method that fails fails the evaluation.
pub fn make_scene_chains(
    scene: &Scene,
    methods: &[Method],
    process: ProcessOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Vec<MadeChain>, Vec<f64>, f64)> {
    let name = Path::new(&scene.mesh_name);
    let request = ChainRequest {
        process,
        keep_texel_areas: true,
        ..ChainRequest::new(name, &scene.mesh, scene.edges, methods)
    };
    let mut texture = scene.texture.clone();
    let mut made = make_chains(&request, &mut texture, &mut |stage| {
        if let crate::pipeline::Stage::Method(m) = stage {
            progress(Progress::Chain(m))
        }
    })?;
    let seconds = made.measure_seconds;
    let areas = made.texel_areas.take().unwrap_or_default();
    Ok((made.all_or_error()?, areas, seconds))
}

/// Every file an evaluation of `scene` with `opts` may write into `out`: `report.json`,
/// `index.html`, the plots (the mean and one per view) and the strips (the first
/// `image_views` views at every distance; a strip whose truth covers no pixel is left out).
/// Known before anything is built, so that they can be checked against the inputs.
pub fn output_files(scene: &Scene, opts: &Options, out: &Path) -> Vec<PathBuf> {
    let mut files = vec![out.join("report.json"), out.join("index.html")];
    files.push(out.join(plot::file_name(None)));
    files.extend(
        scene
            .views
            .iter()
            .map(|v| out.join(plot::file_name(Some(&v.name)))),
    );
    for v in scene.views.iter().take(opts.image_views) {
        for &d in &scene::distance_factors(opts.distances) {
            files.push(out.join(images::file_name(&v.name, d)));
        }
    }
    files
}

/// Plans [`output_files`] in `plan` (whose inputs are recorded): refuses, before anything is
/// written, an `out` that is a file and an output that would land on an input or on another
/// output.
pub fn plan_outputs(scene: &Scene, opts: &Options, out: &Path, plan: &OutputPlan) -> Result<()> {
    if std::fs::metadata(out).is_ok_and(|m| !m.is_dir()) {
        // An input given as --out is refused as such.
        plan.output(out)?;
        return Err(Error::Usage(format!(
            "{}: --out is a file, not a directory; choose a directory for the outputs",
            out.display()
        )));
    }
    output_files(scene, opts, out)
        .iter()
        .try_for_each(|f| plan.output(f))
}

/// A truth render and its display values, shared by the views with the same camera.
type SharedTruth = std::rc::Rc<(Render, Vec<f32>)>;

/// The test renderer of one evaluation.
enum TestRenderer {
    Software,
    #[cfg(feature = "gpu")]
    Gpu(Box<render::gpu::GpuRenderer>, Vec<render::gpu::GpuTexture>),
}

/// Runs the evaluation of `scene` and stages everything it writes into `out` in `plan`:
/// `report.json`, `plots/*.svg`, `images/*.png` and `index.html`. `plan` must hold the scene's
/// inputs and [`plan_outputs`]' files; the caller commits them together (nothing is replaced if
/// the evaluation fails).
pub fn evaluate(
    scene: &Scene,
    opts: &Options,
    out: &Path,
    plan: &OutputPlan,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report> {
    opts.check()?;
    if opts.size == 0 || opts.samples == 0 || opts.distances == 0 || scene.views.is_empty() {
        return Err(Error::Usage(
            "size, samples, distances and views must all be at least 1".into(),
        ));
    }
    crate::limits::check_render_size("the render size", opts.size, opts.size)?;
    let t_total = Instant::now();
    let (chains, areas, measure_s) =
        make_scene_chains(scene, &opts.methods, opts.process, progress)?;
    let stored: Vec<Vec<Image>> = shipped(scene, opts, &chains)?;
    let level0 = &stored[0][0];
    let t = Instant::now();
    let overshoots: Vec<overshoot::Overshoot> = chains
        .iter()
        .zip(&stored)
        .map(|(c, levels)| {
            let m = c.method;
            overshoot::overshoot(m.name(), &scene.texture, levels, &areas, scene.edges)
        })
        .collect();
    let overshoot_s = t.elapsed().as_secs_f64();

    let mut tr = match opts.renderer {
        Renderer::Software => TestRenderer::Software,
        #[cfg(feature = "gpu")]
        Renderer::Gpu => {
            let g = render::gpu::GpuRenderer::new(&scene.mesh, opts.size, opts.size)?;
            let tex = stored
                .iter()
                .map(|l| g.upload(l, scene.edges, scene.texture.format, scene.texture.color))
                .collect::<Result<Vec<_>>>()?;
            TestRenderer::Gpu(Box::new(g), tex)
        }
        #[cfg(not(feature = "gpu"))]
        Renderer::Gpu => {
            return Err(Error::Usage(
                "this build has no GPU renderer (build with the `gpu` feature)".into(),
            ))
        }
    };

    let factors = scene::distance_factors(opts.distances);
    progress(Progress::Renders(
        scene.views.len() * factors.len() * (1 + chains.len()),
    ));
    let color = scene.texture.color;
    let mut results = Vec::new();
    let mut strips: Vec<images::Strip> = Vec::new();
    let (mut truth_s, mut render_s, mut images_s, mut flip_s) = (0.0, 0.0, 0.0, 0.0);
    // Views that differ only in their anisotropy share the camera, hence the truth: it is made
    // once and kept until the last of them (keyed by the first such view and the distance).
    let views = &scene.views;
    let first: Vec<usize> = (0..views.len())
        .map(|i| {
            (0..i)
                .find(|&j| views[j].direction == views[i].direction && views[j].up == views[i].up)
                .unwrap_or(i)
        })
        .collect();
    let mut truths: std::collections::HashMap<(usize, usize), SharedTruth> = Default::default();
    for (vi, view) in scene.views.iter().enumerate() {
        let reused_later = first[vi + 1..].contains(&first[vi]);
        for (fi, &factor) in factors.iter().enumerate() {
            let camera = scene.orbit.camera(view, factor, opts.size);
            let t = Instant::now();
            let frame = Frame::new(&scene.mesh, &camera);
            let shared = match truths.remove(&(first[vi], fi)) {
                Some(t) => t,
                None => {
                    let truth = render::truth(&frame, level0, scene.edges, opts.samples);
                    let dtruth = truth.display(color);
                    std::rc::Rc::new((truth, dtruth))
                }
            };
            if reused_later {
                truths.insert((first[vi], fi), shared.clone());
            }
            let (truth, dtruth) = (&shared.0, &shared.1);
            truth_s += t.elapsed().as_secs_f64();
            progress(Progress::Render(format!("{} x{factor}: truth", view.name)));
            let mut renders = Vec::new();
            // Each method's render, display values and errors; FLIP for all of them at once.
            let mut tests: Vec<(usize, Render, Vec<f32>, Errors)> = Vec::new();
            for (k, m) in chains.iter().map(|c| c.method).enumerate() {
                let t = Instant::now();
                let test = match &mut tr {
                    TestRenderer::Software => {
                        render::render(&frame, &stored[k], scene.edges, view.aniso)
                    }
                    #[cfg(feature = "gpu")]
                    TestRenderer::Gpu(g, tex) => {
                        let mut r = g.render(&camera, &tex[k], view.aniso)?;
                        // The level of detail reported is the exact one (same geometry).
                        let (w0, h0, n) = (level0.width, level0.height, stored[k].len());
                        r.set_exact_lod(&frame, w0, h0, n, view.aniso);
                        r
                    }
                };
                let dtest = test.display(color);
                let e = errors(&test, truth, &dtest, dtruth);
                render_s += t.elapsed().as_secs_f64();
                progress(Progress::Render(format!("{} x{factor}: {m}", view.name)));
                if e.pixels == 0 {
                    continue;
                }
                tests.push((k, test, dtest, e));
            }
            let t = Instant::now();
            let flips: Vec<f64> = {
                use rayon::prelude::*;
                tests
                    .par_iter()
                    .map(|(_, test, dtest, _)| {
                        let (sum, n) = flip::flip_sum(test, truth, dtest, dtruth);
                        sum / n.max(1) as f64
                    })
                    .collect()
            };
            flip_s += t.elapsed().as_secs_f64();
            for ((k, test, dtest, e), fl) in tests.into_iter().zip(flips) {
                let m = chains[k].method;
                results.push(Row {
                    method: m.name().to_string(),
                    view: view.name.clone(),
                    distance: factor,
                    rmse: e.rmse,
                    psnr: psnr(e.rmse),
                    rmse_linear: e.rmse_linear,
                    flip: fl,
                    mean_lod: test.mean_lod(),
                    pixels: e.pixels,
                });
                if vi < opts.image_views {
                    renders.push((m.name().to_string(), test, dtest));
                }
            }
            if vi < opts.image_views && truth.pixels() > 0 {
                let t = Instant::now();
                let (strip, png) = images::strip(&view.name, factor, truth, dtruth, &renders)?;
                // Staged now (a temporary file beside its place), renamed with the rest.
                plan.stage(&out.join(&strip.file), &png)?;
                strips.push(strip);
                images_s += t.elapsed().as_secs_f64();
            }
        }
    }

    let summary = summarize(&results, &chains);
    let mut timings = serde_json::Map::new();
    timings.insert("measure".into(), measure_s.into());
    timings.insert(
        "chains".into(),
        chains.iter().map(|c| c.seconds).sum::<f64>().into(),
    );
    timings.insert("truth".into(), truth_s.into());
    timings.insert("render".into(), render_s.into());
    timings.insert("images".into(), images_s.into());
    timings.insert("flip".into(), flip_s.into());
    timings.insert("overshoot".into(), overshoot_s.into());
    let img = &scene.texture.image;
    let settings = serde_json::json!({
        "scene": scene.kind,
        "mesh": scene.mesh_name,
        "texture": scene.texture_name,
        "texture_size": [img.width, img.height],
        "triangles": scene.mesh.triangles.len(),
        "color": scene.texture.color,
        "edges": scene.edges,
        "methods": chains.iter().map(|c| c.method.name()).collect::<Vec<_>>(),
        "views": scene.views.iter().map(|v| serde_json::json!({
            "name": v.name,
            "direction": [v.direction.x, v.direction.y, v.direction.z],
            "up": [v.up.x, v.up.y, v.up.z],
            "aniso": v.aniso,
        })).collect::<Vec<_>>(),
        "distances": factors,
        "fit_distance": scene.orbit.fit_distance(),
        "bounding_sphere": {
            "centre": [scene.orbit.centre.x, scene.orbit.centre.y, scene.orbit.centre.z],
            "radius": scene.orbit.radius,
        },
        "fov_y_deg": scene.orbit.fov_y_deg,
        "size": [opts.size, opts.size],
        "samples": opts.samples,
        "renderer": opts.renderer,
        "stored_as": format!("{:?}", scene.texture.format.depth).to_lowercase(),
        "gutter": opts.process.gutter,
        "codec": opts.codec.codec,
        "codec_settings": opts.codec.codec.map(|_| format!("{:?}", opts.codec.settings)),
        "metric": "RMSE of display values (sRGB-encoded for sRGB textures, [0,1], colour \
                   channels) over pixels whose centre covers the mesh; PSNR = 20 log10(1/RMSE); \
                   FLIP (LDR, NVIDIA's reference through nv-flip) over the same pixels",
        "flip_pixels_per_degree": flip::PIXELS_PER_DEGREE,
        "truth": "mean of bilinear level 0 over S x S jittered stratified samples per pixel \
                  that hit the mesh",
    });
    let mut report = Report {
        settings,
        results,
        summary,
        overshoot: overshoots,
        timings,
    };
    let t = Instant::now();
    let mut plots = Vec::new();
    for (p, svg) in plot::plots(&report, &scene.views, &factors)? {
        plan.stage(&out.join(&p.file), svg.as_bytes())?;
        plots.push(p);
    }
    let page = html::index(&report, &plots, &strips);
    plan.stage(&out.join("index.html"), page.as_bytes())?;
    report
        .timings
        .insert("write".into(), t.elapsed().as_secs_f64().into());
    report
        .timings
        .insert("total".into(), t_total.elapsed().as_secs_f64().into());
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::Usage(format!("report.json: {e}")))?;
    plan.stage(&out.join("report.json"), json.as_bytes())?;
    Ok(report)
}

/// Per-method means over the rows, ranked by mean RMSE.
pub fn summarize(rows: &[Row], chains: &[MadeChain]) -> Vec<MethodSummary> {
    use std::collections::HashMap;
    let key = |r: &Row| (r.view.clone(), r.distance.to_bits());
    let box_rmse: HashMap<_, f64> = rows
        .iter()
        .filter(|r| r.method == "box")
        .map(|r| (key(r), r.rmse))
        .collect();
    let mut best: HashMap<_, (f64, &str)> = HashMap::new();
    for r in rows {
        let e = best.entry(key(r)).or_insert((f64::INFINITY, ""));
        if r.rmse < e.0 {
            *e = (r.rmse, &r.method);
        }
    }
    let mut out: Vec<MethodSummary> = chains
        .iter()
        .map(|c| {
            let (m, secs) = (c.method, &c.seconds);
            let mine: Vec<&Row> = rows.iter().filter(|r| r.method == m.name()).collect();
            let n = mine.len().max(1) as f64;
            let has_box = !box_rmse.is_empty();
            let ratios: Vec<f64> = mine
                .iter()
                .filter_map(|r| box_rmse.get(&key(r)).map(|b| r.rmse / b.max(1e-300)))
                .collect();
            MethodSummary {
                method: m.name().to_string(),
                rank: 0,
                rmse: mine.iter().map(|r| r.rmse).sum::<f64>() / n,
                psnr: mine.iter().filter_map(|r| r.psnr).sum::<f64>() / n,
                rmse_linear: mine.iter().map(|r| r.rmse_linear).sum::<f64>() / n,
                rmse_pooled: {
                    let px: usize = mine.iter().map(|r| r.pixels).sum();
                    let se: f64 = mine.iter().map(|r| r.rmse * r.rmse * r.pixels as f64).sum();
                    (se / px.max(1) as f64).sqrt()
                },
                flip: mine.iter().map(|r| r.flip).sum::<f64>() / n,
                flip_pooled: {
                    let px: usize = mine.iter().map(|r| r.pixels).sum();
                    let s: f64 = mine.iter().map(|r| r.flip * r.pixels as f64).sum();
                    s / px.max(1) as f64
                },
                worse_than_box: has_box.then(|| {
                    mine.iter()
                        .filter(|r| box_rmse.get(&key(r)).is_some_and(|b| r.rmse > *b))
                        .count()
                }),
                max_ratio_to_box: has_box
                    .then(|| ratios.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
                    .filter(|x| x.is_finite()),
                best: mine
                    .iter()
                    .filter(|r| best.get(&key(r)).is_some_and(|b| b.1 == r.method))
                    .count(),
                build_seconds: *secs,
            }
        })
        .collect();
    out.sort_by(|a, b| a.rmse.total_cmp(&b.rmse));
    for (i, s) in out.iter_mut().enumerate() {
        s.rank = i + 1;
    }
    out
}
