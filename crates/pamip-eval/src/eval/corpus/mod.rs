//! The frozen content corpus (issue 10, part 2): every method judged on many kinds of content,
//! not one, with one summary table over all of it.
//!
//! Scenes ([`scenes`], in this order; every name, file, size, seed and view is a constant of
//! this module, so that every later change is judged on the same scenes):
//!
//! * `spot-*`: the Spot mesh of the shared assets (`spot/spot_triangulated.obj`, 5,856
//!   triangles), with its own texture (`spot-own`, 1024x1024), with each texture of
//!   [`ASSET_TEXTURES`] mapped through its UVs (`spot-astronaut`, ...), and with the generated
//!   worst cases (`spot-checker`, `spot-text`, `spot-noise`);
//! * `plane-*`: the built-in nonuniform plane with its own checker (`plane-own`: the 8-texel
//!   checker with one-texel lines every 32 texels), with each texture of [`ASSET_TEXTURES`]
//!   and with the generated `plane-text` and `plane-noise`;
//! * the real assets of [`REAL_ASSETS`] (issue 19), each through its file as shipped with its
//!   own baked atlas: `avocado-own` and `waterbottle-own` (Khronos glTF sample models: the
//!   first base-colour texture, the sampler's edge modes), `blub-own` (Keenan Crane's Blub,
//!   OBJ, its PNG beside it). Their views and held-out split are Spot's.
//!
//! Generated textures are [`GENERATED_SIZE`] texels square, 8-bit sRGB: the checker is the
//! plane's ([`crate::render::scene::plane_texture`]), the text [`content::text`] (grey,
//! one-texel strokes, seed [`TEXT_SEED`]) and the noise [`content::noise`] (RGB, seed
//! [`NOISE_SEED`]). Asset textures are decoded as `pamip generate` decodes them (8-bit: sRGB).
//! Every scene's edge mode is `repeat` (the OBJ has no sampler; pamip's default), but a glTF's
//! sampler wins for its own scene.
//!
//! Views ([`spot_views`], [`plane_views`]): Spot from 8 Fibonacci directions, each with
//! trilinear filtering (`v0`..`v7`) and with 16x anisotropic filtering (`v0-aniso16`, ...);
//! the plane frontal and grazing (75 degrees), trilinear and 16x anisotropic, as `pamip eval
//! --scene plane`, plus an oblique pair (60 degrees from the normal towards the diagonal, so
//! that the footprint's axes are not the texture's). Each view is seen at [`DISTANCES`]
//! distances `1, 2, 4, ...` times the fit distance, in [`SIZE`]`^2`-pixel renders with
//! `S =` [`SAMPLES`].
//!
//! **Held out** ([`is_held_out`]): the odd Fibonacci directions of Spot (`v1`, `v3`, `v5`,
//! `v7`, both filterings) and the plane's oblique pair (`oblique`, `oblique-aniso16`). Their
//! rows are summarised apart: tune on the other rows only, and read the held-out ones to see
//! whether a change generalises.
//!
//! Each scene is evaluated by [`crate::eval::evaluate`] (its own `report.json`,
//! `index.html` and plots under `scenes/<name>/`; no render strips), and the corpus report
//! ([`CorpusReport`]: `corpus.json`, `corpus.md`, `index.html`) summarises all rows
//! ([`summary`]). Every file is planned before anything is built and renamed into place
//! together at the end, through one [`OutputPlan`].

pub mod content;
pub mod page;
pub mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use super::{Options, Progress, Row, Scene};
use crate::color::ColorSpace;
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::mesh::{Mesh, TextureRef};
use crate::method::{Method, SolveOptions};
use crate::render::scene;
use crate::render::View;
use crate::texture::load::TextureInfo;
use crate::texture::{BitDepth, StoredFormat, Texture};
use crate::write::OutputPlan;

pub use summary::{MethodLine, SceneSummary, Summary};

/// Where `pamip eval --corpus` looks for the shared assets unless told (`--assets`): beside
/// the repository, as the project's checkouts have it.
pub const DEFAULT_ASSETS: &str = "../shared/assets";
/// The Spot mesh, relative to the assets directory.
pub const SPOT_MESH: &str = "spot/spot_triangulated.obj";
/// The textures mapped onto both meshes, relative to the assets directory, in scene order.
pub const ASSET_TEXTURES: [&str; 6] = [
    "textures/astronaut.png",
    "textures/brick.png",
    "textures/grass.png",
    "textures/chelsea.png",
    "textures/coffee.png",
    "textures/page.png",
];
/// Width and height of the generated textures (checker, text, noise).
pub const GENERATED_SIZE: usize = 512;
/// Seed of [`content::text`].
pub const TEXT_SEED: u64 = 0x7E47_2024;
/// Seed of [`content::noise`].
pub const NOISE_SEED: u64 = 0x0A15_E001;
/// Render width and height, pixels.
pub const SIZE: usize = 512;
/// Truth samples per pixel axis (`S`).
pub const SAMPLES: usize = 8;
/// Distances per view (`1, 2, ..., 128` times the fit distance).
pub const DISTANCES: usize = 8;
/// Vertical field of view, degrees.
pub const FOV_Y_DEG: f64 = 40.0;
/// Fibonacci directions of the Spot orbit.
pub const SPOT_DIRECTIONS: usize = 8;
/// The anisotropy of the anisotropic views.
pub const ANISO: u32 = 16;
/// Tilt of the plane's held-out oblique views from its normal, degrees.
pub const OBLIQUE_DEG: f64 = 60.0;
/// The real assets (issue 19), relative to the assets directory: each scene's name, its mesh
/// file as shipped and, where the file names no texture, the texture beside it. glTF scenes
/// take the file's first base-colour texture and its sampler's edge modes.
pub const REAL_ASSETS: [(&str, &str, Option<&str>); 3] = [
    ("avocado", "real/Avocado/Avocado.gltf", None),
    ("waterbottle", "real/WaterBottle/WaterBottle.gltf", None),
    (
        "blub",
        "real/blub/blub_triangulated.obj",
        Some("real/blub/blub_texture.png"),
    ),
];

/// Which mesh a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CorpusMesh {
    /// [`SPOT_MESH`] of the assets.
    Spot,
    /// [`scene::nonuniform_plane`].
    Plane,
    /// A real asset: index into [`REAL_ASSETS`].
    Real(usize),
}

/// Which texture a scene maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Content {
    /// The mesh's own: Spot's MTL texture; the plane's checker.
    Own,
    /// A file of the assets ([`ASSET_TEXTURES`]).
    Asset(&'static str),
    /// The plane's checker with one-texel lines, [`GENERATED_SIZE`] square.
    Checker,
    /// [`content::text`], [`GENERATED_SIZE`] square, seed [`TEXT_SEED`].
    Text,
    /// [`content::noise`], [`GENERATED_SIZE`] square, seed [`NOISE_SEED`].
    Noise,
}

/// One scene of the corpus.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneSpec {
    pub name: String,
    pub mesh: CorpusMesh,
    pub content: Content,
}

/// Every scene, in the corpus's order: Spot's, the plane's, then the real assets'.
pub fn scenes() -> Vec<SceneSpec> {
    let mut out = Vec::new();
    for mesh in [CorpusMesh::Spot, CorpusMesh::Plane] {
        let prefix = match mesh {
            CorpusMesh::Plane => "plane",
            _ => "spot",
        };
        let mut add = |what: &str, content| {
            out.push(SceneSpec {
                name: format!("{prefix}-{what}"),
                mesh,
                content,
            })
        };
        add("own", Content::Own);
        for t in ASSET_TEXTURES {
            add(asset_stem(t), Content::Asset(t));
        }
        // The plane's own texture is the checker.
        if mesh == CorpusMesh::Spot {
            add("checker", Content::Checker);
        }
        add("text", Content::Text);
        add("noise", Content::Noise);
    }
    for (i, (name, _, _)) in REAL_ASSETS.iter().enumerate() {
        out.push(SceneSpec {
            name: format!("{name}-own"),
            mesh: CorpusMesh::Real(i),
            content: Content::Own,
        });
    }
    out
}

fn asset_stem(file: &str) -> &str {
    let name = file.rsplit('/').next().unwrap_or(file);
    name.strip_suffix(".png").unwrap_or(name)
}

/// The scenes named by `patterns` (names, or prefixes ending in `*`: `plane-*`), in the
/// corpus's order; an unknown name is an error that lists them all.
pub fn select(patterns: &[String]) -> Result<Vec<SceneSpec>> {
    let all = scenes();
    let hit = |p: &str, s: &SceneSpec| match p.strip_suffix('*') {
        Some(prefix) => s.name.starts_with(prefix),
        None => s.name == p,
    };
    if let Some(p) = patterns.iter().find(|p| !all.iter().any(|s| hit(p, s))) {
        let names: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
        return Err(Error::Usage(format!(
            "--scenes: no corpus scene '{p}' (scenes: {}; a trailing * matches a prefix)",
            names.join(", ")
        )));
    }
    Ok(all
        .iter()
        .filter(|s| patterns.iter().any(|p| hit(p, s)))
        .cloned()
        .collect())
}

/// Spot's views: [`SPOT_DIRECTIONS`] Fibonacci directions, each trilinear (`v0`) and then
/// [`ANISO`]x anisotropic (`v0-aniso16`), so that the two, which share the truth, are
/// evaluated one after the other.
pub fn spot_views() -> Vec<View> {
    scene::fibonacci_views(SPOT_DIRECTIONS, 1)
        .into_iter()
        .flat_map(|v| {
            let aniso = View {
                name: format!("{}-aniso{ANISO}", v.name),
                aniso: ANISO,
                ..v.clone()
            };
            [v, aniso]
        })
        .collect()
}

/// The plane's views: those of `pamip eval --scene plane` ([`scene::plane_views`]) and the
/// held-out oblique pair, [`OBLIQUE_DEG`] from the normal towards the texture's diagonal.
pub fn plane_views() -> Vec<View> {
    let mut views = scene::plane_views(ANISO);
    let (t, a) = (OBLIQUE_DEG.to_radians(), 45f64.to_radians());
    let oblique = View {
        name: "oblique".into(),
        direction: DVec3::new(t.sin() * a.cos(), -t.sin() * a.sin(), t.cos()),
        up: DVec3::Z,
        aniso: 1,
    };
    views.push(View {
        name: format!("oblique-aniso{ANISO}"),
        aniso: ANISO,
        ..oblique.clone()
    });
    views.insert(views.len() - 1, oblique);
    views
}

/// Whether a view's rows are held out of tuning (see the module docs).
pub fn is_held_out(mesh: CorpusMesh, view: &str) -> bool {
    match mesh {
        CorpusMesh::Spot | CorpusMesh::Real(_) => {
            let dir = view.split('-').next().unwrap_or(view);
            dir.strip_prefix('v')
                .and_then(|k| k.parse::<usize>().ok())
                .is_some_and(|k| k % 2 == 1)
        }
        CorpusMesh::Plane => view.starts_with("oblique"),
    }
}

/// How the corpus is run. [`CorpusOptions::frozen`] is the corpus; smaller settings are for
/// tests and quick looks (the report records them).
#[derive(Clone, Debug)]
pub struct CorpusOptions {
    /// `box` is added when missing (every ratio is to it).
    pub methods: Vec<Method>,
    /// The shared assets: [`SPOT_MESH`] and [`ASSET_TEXTURES`] below it.
    pub assets: PathBuf,
    pub size: usize,
    pub samples: usize,
    pub distances: usize,
    pub generated_size: usize,
    pub solve: SolveOptions,
    /// Memory budget of each scene's run.
    pub limits: Limits,
}

impl CorpusOptions {
    /// The frozen settings, with the eval's default methods.
    pub fn frozen(assets: impl Into<PathBuf>) -> Self {
        CorpusOptions {
            methods: super::default_methods(),
            assets: assets.into(),
            size: SIZE,
            samples: SAMPLES,
            distances: DISTANCES,
            generated_size: GENERATED_SIZE,
            solve: SolveOptions::default(),
            limits: Limits::default(),
        }
    }

    /// Whether these are the frozen settings (methods aside).
    pub fn is_frozen(&self) -> bool {
        (self.size, self.samples, self.distances, self.generated_size)
            == (SIZE, SAMPLES, DISTANCES, GENERATED_SIZE)
            && self.solve.tolerance == SolveOptions::default().tolerance
    }

    /// The single-scene options each scene is evaluated with (the software renderer, no
    /// render strips; the rest as `pamip eval`'s defaults).
    pub fn eval_options(&self) -> Options {
        Options {
            methods: self.methods_run(),
            distances: self.distances,
            size: self.size,
            samples: self.samples,
            image_views: 0,
            process: crate::pipeline::ProcessOptions {
                solve: self.solve,
                ..Default::default()
            },
            ..Options::default()
        }
    }

    /// The methods run: `box` first when it was not named, then the rest in their order.
    pub fn methods_run(&self) -> Vec<Method> {
        let mut m = self.methods.clone();
        if !m.contains(&Method::Box) {
            m.insert(0, Method::Box);
        }
        m.dedup();
        m
    }
}

/// A scene that could not run because an asset is missing.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Skipped {
    pub scene: String,
    /// The missing file.
    pub missing: PathBuf,
}

/// A scene, loaded.
pub struct CorpusScene {
    pub spec: SceneSpec,
    pub scene: Scene,
}

/// The scenes of a run: those loaded, and those whose assets are missing.
pub struct Loaded {
    pub scenes: Vec<CorpusScene>,
    pub skipped: Vec<Skipped>,
}

/// Loads `specs`: the Spot mesh once, each texture checked against the size limits and the
/// memory budget for the methods before it is decoded or made. A scene whose mesh or texture
/// file does not exist is [`Skipped`] (the generated plane scenes need no file); a file that
/// exists but does not load is an error naming it. Every file read is recorded in `plan`.
pub fn load(specs: &[SceneSpec], opts: &CorpusOptions, plan: &OutputPlan) -> Result<Loaded> {
    let methods = opts.methods_run();
    let edges = Edges::both(EdgeMode::Repeat);
    // A mesh some scene needs, loaded once, its files recorded (None: not needed, or missing).
    let load_needed = |mesh: CorpusMesh, path: &Path| -> Result<Option<crate::mesh::LoadedMesh>> {
        if !specs.iter().any(|s| s.mesh == mesh) || !exists(path) {
            return Ok(None);
        }
        let m = crate::mesh::load(path, &Default::default())?;
        plan.input(path);
        plan.inputs(&m.files);
        Ok(Some(m))
    };
    let spot_path = opts.assets.join(SPOT_MESH);
    let spot = load_needed(CorpusMesh::Spot, &spot_path)?;
    let plane = scene::nonuniform_plane();
    let mut out = Loaded {
        scenes: Vec::new(),
        skipped: Vec::new(),
    };
    // The real assets' meshes.
    let real = (REAL_ASSETS.iter().enumerate())
        .map(|(i, (_, file, _))| load_needed(CorpusMesh::Real(i), &opts.assets.join(file)))
        .collect::<Result<Vec<_>>>()?;
    for spec in specs {
        let mut edges = edges;
        let (mesh, mesh_name, views): (&Mesh, String, Vec<View>) = match spec.mesh {
            CorpusMesh::Real(i) => {
                let path = opts.assets.join(REAL_ASSETS[i].1);
                match &real[i] {
                    Some(m) => {
                        // As shipped: the sampler's edge modes where the file has one.
                        edges = m.edges.unwrap_or(edges);
                        (&m.mesh, path.display().to_string(), spot_views())
                    }
                    None => {
                        out.skipped.push(Skipped {
                            scene: spec.name.clone(),
                            missing: path,
                        });
                        continue;
                    }
                }
            }
            CorpusMesh::Spot => match &spot {
                Some(m) => (&m.mesh, spot_path.display().to_string(), spot_views()),
                None => {
                    out.skipped.push(Skipped {
                        scene: spec.name.clone(),
                        missing: spot_path.clone(),
                    });
                    continue;
                }
            },
            CorpusMesh::Plane => (&plane, super::PLANE_MESH.to_string(), plane_views()),
        };
        let file = Path::new(&mesh_name);
        let request = crate::pipeline::ChainRequest::new(file, mesh, edges, &methods);
        let mut check =
            |info: &TextureInfo| request.check_memory(info, &[], &opts.limits).map(|_| ());
        let source = match (spec.content, spec.mesh) {
            (Content::Own, CorpusMesh::Spot) => spot.as_ref().and_then(|m| m.texture.clone()),
            (Content::Own, CorpusMesh::Real(i)) => match REAL_ASSETS[i].2 {
                Some(t) => Some(TextureRef::File(opts.assets.join(t))),
                None => real[i].as_ref().and_then(|m| m.texture.clone()),
            },
            (Content::Asset(f), _) => Some(TextureRef::File(opts.assets.join(f))),
            _ => None,
        };
        let (texture, texture_name) = match source {
            Some(src) => {
                if let TextureRef::File(p) = &src {
                    if !exists(p) {
                        out.skipped.push(Skipped {
                            scene: spec.name.clone(),
                            missing: p.clone(),
                        });
                        continue;
                    }
                    plan.input(p);
                }
                let name = match &src {
                    TextureRef::File(p) => p.display().to_string(),
                    TextureRef::Embedded { name, .. } => name.clone(),
                };
                let t = crate::texture::load::load_texture_checked(&src, None, &mut check)?;
                (t, name)
            }
            None if matches!(spec.content, Content::Own | Content::Asset(_))
                && spec.mesh != CorpusMesh::Plane =>
            {
                return Err(Error::input(file, "names no texture"));
            }
            None => generated(spec.content, opts.generated_size, &mut check)?,
        };
        let mut s = Scene::orbit(mesh.clone(), texture, edges, 1, 1, FOV_Y_DEG);
        s.kind = match spec.mesh {
            CorpusMesh::Spot | CorpusMesh::Real(_) => "orbit",
            CorpusMesh::Plane => "plane",
        };
        s.mesh_name = mesh_name;
        s.texture_name = texture_name;
        s.views = views;
        out.scenes.push(CorpusScene {
            spec: spec.clone(),
            scene: s,
        });
    }
    Ok(out)
}

/// Whether `path` names something (a missing asset is skipped; anything else that is there
/// goes to the loader, which says what is wrong with it).
fn exists(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

/// A generated texture (8-bit sRGB stored values) and what the report calls it, made once the
/// memory check of its header passes.
fn generated(
    content: Content,
    n: usize,
    check: &mut dyn FnMut(&TextureInfo) -> Result<()>,
) -> Result<(Texture, String)> {
    crate::limits::check_texture_size("the generated texture size", n, n)?;
    let channels = if content == Content::Text { 1 } else { 3 };
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels,
    };
    check(&TextureInfo {
        width: n,
        height: n,
        format,
        encoded_bytes: 0,
    })?;
    let (img, name) = match content {
        Content::Text => (
            content::text(n, n, TEXT_SEED),
            format!("generated {n}x{n} text, seed {TEXT_SEED:#x}"),
        ),
        Content::Noise => (
            content::noise(n, n, 3, NOISE_SEED),
            format!("generated {n}x{n} white noise, seed {NOISE_SEED:#x}"),
        ),
        _ => (scene::plane_texture(n), format!("built-in {n}x{n} checker")),
    };
    Ok((Texture::from_stored(img, format, ColorSpace::Srgb), name))
}

/// One row of the corpus: one scene, method, view and distance.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CorpusRow {
    pub scene: String,
    pub held_out: bool,
    #[serde(flatten)]
    pub row: Row,
}

/// One scene's overshoot, per method ([`crate::eval::overshoot`]).
#[derive(Clone, Debug, Serialize)]
pub struct SceneOvershoot {
    pub scene: String,
    pub methods: Vec<crate::eval::overshoot::Overshoot>,
}

/// Everything `corpus.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct CorpusReport {
    pub settings: serde_json::Value,
    /// The tables: per scene and over the corpus, tuning and held-out rows apart.
    pub summary: Summary,
    /// Per scene and method, how far the levels leave the local range of level 0.
    pub overshoot: Vec<SceneOvershoot>,
    pub skipped: Vec<Skipped>,
    pub rows: Vec<CorpusRow>,
    /// Seconds per scene, and `total`.
    pub timings: serde_json::Map<String, serde_json::Value>,
}

/// What a progress display hears.
#[derive(Clone, Debug)]
pub enum CorpusProgress {
    /// Scene `index` (0-based) of `total` starts.
    Scene {
        index: usize,
        total: usize,
        name: String,
    },
    /// Within the scene.
    Eval(Progress),
}

/// The directory of a scene's own report below `out`.
pub fn scene_dir(out: &Path, scene: &str) -> PathBuf {
    out.join("scenes").join(scene)
}

/// The corpus report's own files in `out`.
pub fn report_files(out: &Path) -> [PathBuf; 3] {
    [
        out.join("corpus.json"),
        out.join("corpus.md"),
        out.join("index.html"),
    ]
}

/// Plans every file of the run in `plan` (whose inputs are recorded): the corpus report's
/// and each scene's (see [`crate::eval::plan_outputs`]).
pub fn plan_outputs(
    loaded: &Loaded,
    opts: &CorpusOptions,
    out: &Path,
    plan: &OutputPlan,
) -> Result<()> {
    if std::fs::metadata(out).is_ok_and(|m| !m.is_dir()) {
        plan.output(out)?;
        return Err(Error::Usage(format!(
            "{}: --out is a file, not a directory; choose a directory for the outputs",
            out.display()
        )));
    }
    for f in report_files(out) {
        plan.output(f)?;
    }
    let eo = opts.eval_options();
    for s in &loaded.scenes {
        super::plan_outputs(&s.scene, &eo, &scene_dir(out, &s.spec.name), plan)?;
    }
    Ok(())
}

/// Evaluates every loaded scene and stages every file in `plan` (see [`plan_outputs`]); the
/// caller commits.
pub fn evaluate_into(
    loaded: &Loaded,
    opts: &CorpusOptions,
    out: &Path,
    plan: &OutputPlan,
    progress: &mut dyn FnMut(CorpusProgress),
) -> Result<CorpusReport> {
    if loaded.scenes.is_empty() {
        return Err(Error::Usage(match loaded.skipped.first() {
            Some(s) => format!(
                "{}: not found; no corpus scene can run (give the shared assets with --assets)",
                s.missing.display()
            ),
            None => "no corpus scene selected".into(),
        }));
    }
    let t_total = Instant::now();
    let eo = opts.eval_options();
    // Every scene's renders within the budget, beside the textures of the scenes held, before
    // the first chain.
    let held: u64 = loaded
        .scenes
        .iter()
        .map(|s| 4 * s.scene.texture.image.data.len() as u64)
        .sum();
    for s in &loaded.scenes {
        let own = 4 * s.scene.texture.image.data.len() as u64;
        super::check_memory(&s.scene, &eo, &opts.limits, held - own)?;
    }
    let mut rows = Vec::new();
    let mut overshoot = Vec::new();
    let mut timings = serde_json::Map::new();
    let total = loaded.scenes.len();
    for (index, s) in loaded.scenes.iter().enumerate() {
        progress(CorpusProgress::Scene {
            index,
            total,
            name: s.spec.name.clone(),
        });
        let t = Instant::now();
        let dir = scene_dir(out, &s.spec.name);
        let report = super::evaluate(&s.scene, &eo, &dir, plan, &mut |p| {
            progress(CorpusProgress::Eval(p))
        })?;
        overshoot.push(SceneOvershoot {
            scene: s.spec.name.clone(),
            methods: report.overshoot,
        });
        rows.extend(report.results.into_iter().map(|row| CorpusRow {
            scene: s.spec.name.clone(),
            held_out: is_held_out(s.spec.mesh, &row.view),
            row,
        }));
        timings.insert(s.spec.name.clone(), t.elapsed().as_secs_f64().into());
    }
    let methods: Vec<String> = eo.methods.iter().map(|m| m.name().to_string()).collect();
    let summary = summary::summarize(&rows, &methods);
    timings.insert("total".into(), t_total.elapsed().as_secs_f64().into());
    let settings = serde_json::json!({
        "frozen": opts.is_frozen(),
        "scenes": loaded.scenes.iter().map(|s| serde_json::json!({
            "name": s.spec.name,
            "mesh": s.scene.mesh_name,
            "texture": s.scene.texture_name,
            "texture_size": [s.scene.texture.image.width, s.scene.texture.image.height],
            "channels": s.scene.texture.image.channels,
            "edges": s.scene.edges,
            "views": s.scene.views.iter().map(|v| serde_json::json!({
                "name": v.name,
                "aniso": v.aniso,
                "held_out": is_held_out(s.spec.mesh, &v.name),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "methods": methods,
        "size": [opts.size, opts.size],
        "samples": opts.samples,
        "distances": scene::distance_factors(opts.distances),
        "generated_size": opts.generated_size,
        "text_seed": TEXT_SEED,
        "noise_seed": NOISE_SEED,
        "fov_y_deg": FOV_Y_DEG,
        "edges": "repeat, but the real assets' glTF samplers (each scene's edges)",
        "tolerance": opts.solve.tolerance,
        "min_pixels": summary::MIN_PIXELS,
        "target": format!(
            "rmse <= {} x box + {} in rows with >= {} pixels",
            summary::TARGET_RATIO,
            summary::TARGET_SLACK,
            summary::MIN_PIXELS
        ),
        "held_out": "Spot: odd Fibonacci directions (v1, v3, v5, v7, trilinear and aniso16); \
                     plane: oblique, oblique-aniso16",
        "assets": opts.assets,
    });
    let report = CorpusReport {
        settings,
        summary,
        overshoot,
        skipped: loaded.skipped.clone(),
        rows,
        timings,
    };
    let [json, md, html] = report_files(out);
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::Usage(format!("corpus.json: {e}")))?;
    plan.stage(&json, text.as_bytes())?;
    plan.stage(&md, page::markdown(&report).as_bytes())?;
    plan.stage(&html, page::html(&report).as_bytes())?;
    Ok(report)
}

/// Loads `specs`, plans, evaluates and writes the corpus report into `out` with a plan of its
/// own: what `pamip eval --corpus` does, for a library caller.
pub fn run(
    specs: &[SceneSpec],
    opts: &CorpusOptions,
    out: &Path,
    progress: &mut dyn FnMut(CorpusProgress),
) -> Result<CorpusReport> {
    let plan = OutputPlan::new().with_hint("choose another output directory");
    let loaded = load(specs, opts, &plan)?;
    plan_outputs(&loaded, opts, out, &plan)?;
    let report = evaluate_into(&loaded, opts, out, &plan, progress)?;
    plan.commit()?;
    Ok(report)
}
