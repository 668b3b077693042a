//! One run from files to files: load a mesh and its texture, measure the surface once, build
//! every requested method's chain, write them. The CLI's `generate` and `demo` are this plus
//! argument parsing and progress display.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::chain::MipChain;
use crate::chain::SolverReport;
use crate::color::ColorSpace;
use crate::edge::{EdgeMode, Edges};
use crate::encode::{encode_levels, CodecSettings, Container, EncodeOptions, Sampling};
use crate::error::{Error, Result};
use crate::limits::{estimate_memory, format_bytes, Limits, MeasurePlan, MemoryEstimate, RunShape};
use crate::measure::{MeasureStats, SurfaceMeasure};
use crate::mesh::{self, LoadOptions, TextureRef};
use crate::method::objective::Objective;
use crate::method::{Method, MipBuilder, SolveOptions};
use crate::texture::load::{load_texture_checked, TextureInfo};
use crate::texture::{StoredFormat, Texture};
use crate::write::{self, OutputPlan};

/// Container formats for the chains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Every level as its own PNG: `<stem>.<method>.mip<l>.png`.
    Png,
    /// The whole chain in one KTX2 file: `<stem>.<method>.ktx2`.
    Ktx2,
    /// The whole chain in one DDS file (DX10 header): `<stem>.<method>.dds`.
    Dds,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "png" => Ok(Format::Png),
            "ktx2" => Ok(Format::Ktx2),
            "dds" => Ok(Format::Dds),
            _ => Err(format!("unknown format '{s}' (expected png, ktx2 or dds)")),
        }
    }
}

/// What to do.
#[derive(Clone, Debug)]
pub struct Job {
    pub mesh: PathBuf,
    /// Overrides the texture the mesh file names.
    pub texture: Option<PathBuf>,
    /// glTF texture index to process (default: the first base-colour texture).
    pub texture_index: Option<usize>,
    pub methods: Vec<Method>,
    /// Used when the mesh file has no sampler for the texture (default `repeat`).
    pub edge: Option<EdgeMode>,
    /// Default: sRGB for 8-bit images, linear otherwise.
    pub color: Option<ColorSpace>,
    pub formats: Vec<Format>,
    pub out: PathBuf,
    /// GPU encoding of the KTX2 and DDS outputs (`None`: uncompressed KTX2, BC for DDS).
    pub codec: Option<crate::encode::Codec>,
    /// Normal-map renormalisation, premultiplied alpha, alpha coverage.
    pub channels: crate::channels::Channels,
    /// How the least-squares methods solve (tolerance, iteration cap); the bounds of the
    /// constrained ones always come from the texture's storable range.
    pub solve: SolveOptions,
    /// Evaluate every chain's trilinear objective `E` (DESIGN.md section 3) for the report.
    /// Needs the moments; a run of area-only methods then measures them too.
    pub objective: bool,
    /// How far the surface methods' gutter colours reach at levels `1..L` (`--gutter`).
    pub gutter: crate::gutter::Gutter,
}

/// The stages a run reports, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Load,
    Measure,
    Method(Method),
    Write,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Inputs {
    pub mesh: PathBuf,
    pub texture: String,
    pub width: usize,
    pub height: usize,
    pub format: StoredFormat,
    pub color: ColorSpace,
    pub edges: Edges,
    /// Where the edge modes came from: "sampler" (glTF) or "option".
    pub edges_from: &'static str,
    pub measure: MeasureStats,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodReport {
    pub name: &'static str,
    /// `[width, height]` of levels `0..=L`.
    pub levels: Vec<[usize; 2]>,
    pub files: Vec<PathBuf>,
    /// The least-squares methods' solver: iterations and the largest relative residual.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverReport>,
    /// The trilinear objective `E` of the chain as the method made it (working values, before
    /// un-premultiplying or renormalising), on one scale for every method (`Job::objective`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objective: Option<f64>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    pub inputs: Inputs,
    pub methods: Vec<MethodReport>,
    /// Methods that failed (their outputs were not written; the others' were).
    pub failed: Vec<MethodFailure>,
    /// The memory the run was estimated to need, and its budget (bytes).
    pub memory: MemoryReport,
    /// Seconds per stage: `load`, `measure`, each method by name, `write`.
    pub timings: serde_json::Map<String, serde_json::Value>,
}

impl Report {
    /// The one line that says which methods failed and what was written, when some did
    /// (`generate` exits with it, the bindings raise it).
    pub fn failure(&self) -> Option<String> {
        if self.failed.is_empty() {
            return None;
        }
        let failed: Vec<String> = self
            .failed
            .iter()
            .map(|f| format!("method {} failed: {}", f.name, f.error))
            .collect();
        let rest = if self.methods.is_empty() {
            "nothing was written"
        } else {
            "the other methods' outputs were written"
        };
        Some(format!("{}; {rest}", failed.join("; ")))
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodFailure {
    pub name: &'static str,
    pub error: String,
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct MemoryReport {
    pub estimate: MemoryEstimate,
    pub budget: u64,
    pub measure: MeasurePlan,
}

/// A loaded mesh with its texture, ready for methods.
pub struct Loaded {
    pub mesh: crate::mesh::Mesh,
    pub texture: Texture,
    pub texture_name: String,
    pub stem: String,
    pub edges: Edges,
    pub edges_from: &'static str,
    /// Files that must never be overwritten.
    pub inputs: Vec<PathBuf>,
}

/// Loads the mesh and the texture of a job (nothing is written).
pub fn load(job: &Job) -> Result<Loaded> {
    load_checked(job, &mut |_, _, _| Ok(()))
}

/// [`load`], with `check` called on the loaded mesh, the edge modes and the texture's header
/// before the texture is decoded; its error stops the load.
pub fn load_checked(
    job: &Job,
    check: &mut dyn FnMut(&crate::mesh::Mesh, Edges, &TextureInfo) -> Result<()>,
) -> Result<Loaded> {
    let opts = LoadOptions {
        texture_index: job.texture_index,
    };
    let loaded = mesh::load(&job.mesh, &opts)?;
    let source = match (&job.texture, loaded.texture) {
        (Some(path), _) => TextureRef::File(path.clone()),
        (None, Some(t)) => t,
        (None, None) => {
            return Err(Error::input(
                &job.mesh,
                "names no texture; pass one with --texture <IMAGE>",
            ))
        }
    };
    let (texture_name, stem, file) = match &source {
        TextureRef::File(p) => (p.display().to_string(), file_stem(p), Some(p.clone())),
        TextureRef::Embedded { name, .. } => (name.clone(), file_stem(&job.mesh), None),
    };
    let (edges, edges_from) = match loaded.edges {
        Some(e) => (e, "sampler"),
        None => (Edges::both(job.edge.unwrap_or_default()), "option"),
    };
    let texture = load_texture_checked(&source, job.color, &mut |info| {
        check(&loaded.mesh, edges, info)
    })?;
    let mut inputs = vec![job.mesh.clone()];
    inputs.extend(loaded.files);
    inputs.extend(file);
    Ok(Loaded {
        mesh: loaded.mesh,
        texture,
        texture_name,
        stem,
        edges,
        edges_from,
        inputs,
    })
}

/// [`load`], checked against `limits` (texture size, the measurement's limits, memory for
/// the job's methods and formats) once the mesh and the texture's header are read, before
/// the texture is decoded: how every command loads a mesh and its texture.
pub fn load_within(job: &Job, limits: &Limits) -> Result<(Loaded, MemoryReport)> {
    let memory = std::cell::Cell::new(MemoryReport {
        budget: limits.memory_budget(),
        ..MemoryReport::default()
    });
    let loaded = load_checked(job, &mut |mesh, edges, info| {
        memory.set(check_memory(job, limits, mesh, edges, info)?);
        Ok(())
    })?;
    Ok((loaded, memory.get()))
}

/// The chain builder of every command: `texture`'s level 0 with the surface measure, the
/// solver's options, and the texture's storable range as the constrained methods' bounds.
pub fn builder<'a>(
    texture: &'a Texture,
    edges: Edges,
    measure: &'a SurfaceMeasure,
    solve: SolveOptions,
) -> MipBuilder<'a> {
    let (lo, hi) = texture.storable_range();
    MipBuilder::new(&texture.image, edges)
        .with_measure(measure)
        .with_solve_options(solve)
        .with_bounds(f64::from(lo), f64::from(hi))
}

fn file_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "texture".into())
}

/// Runs a job with the default [`Limits`]; `progress` is told when each stage starts.
pub fn run(job: &Job, progress: &mut dyn FnMut(Stage)) -> Result<Report> {
    run_with(job, &Limits::default(), progress)
}

/// Runs a job within `limits` (checked before the texture is decoded).
///
/// Policy when something fails: an input error, a limit or a failure to write stops the run
/// with nothing replaced (outputs are staged and committed together); a method that fails or
/// panics is reported in [`Report::failed`] and the other methods' outputs are still written.
pub fn run_with(job: &Job, limits: &Limits, progress: &mut dyn FnMut(Stage)) -> Result<Report> {
    run_with_codec(job, limits, &CodecSettings::default(), progress)
}

/// [`run_with`], the KTX2 and DDS outputs encoded with `codec` (UASTC quality, zstd level).
pub fn run_with_codec(
    job: &Job,
    limits: &Limits,
    codec: &CodecSettings,
    progress: &mut dyn FnMut(Stage),
) -> Result<Report> {
    codec.check()?;
    if job.methods.is_empty() {
        return Err(Error::Usage("no method given".into()));
    }
    // A format named twice (`-f png -f png`) is one: each file is planned, written and listed
    // once.
    let mut formats: Vec<Format> = Vec::new();
    for &f in &job.formats {
        if !formats.contains(&f) {
            formats.push(f);
        }
    }
    let unique;
    let job = if formats.len() < job.formats.len() {
        unique = Job {
            formats,
            ..job.clone()
        };
        &unique
    } else {
        job
    };
    let mut timings = serde_json::Map::new();

    progress(Stage::Load);
    let t = Instant::now();
    crate::encode::check_codec(job.codec, job.formats.contains(&Format::Dds))?;
    let (mut loaded, memory) = load_within(job, limits)?;
    let plan = plan_outputs(job, &loaded)?;
    record(&mut timings, "load", t);
    let built = build_chains(
        &ChainSpec {
            file: &job.mesh,
            mesh: &loaded.mesh,
            edges: loaded.edges,
            methods: &job.methods,
            channels: job.channels,
            solve: job.solve,
            objective: job.objective,
            gutter: job.gutter,
        },
        &mut loaded.texture,
        &mut timings,
        progress,
    )?;
    let tex = &loaded.texture;
    let (w, h) = (tex.image.width, tex.image.height);
    let chains = built.chains;

    progress(Stage::Write);
    let t = Instant::now();
    let mut methods = write_chains(job, &loaded, &chains, plan, codec)?;
    record(&mut timings, "write", t);
    for (r, ((_, chain), e)) in methods.iter_mut().zip(chains.iter().zip(built.objectives)) {
        r.solver = chain.solver.clone();
        r.objective = e;
    }

    Ok(Report {
        inputs: Inputs {
            mesh: job.mesh.clone(),
            texture: loaded.texture_name.clone(),
            width: w,
            height: h,
            format: tex.format,
            color: tex.color,
            edges: loaded.edges,
            edges_from: loaded.edges_from,
            measure: built.measure,
        },
        methods,
        failed: built
            .failed
            .iter()
            .map(|(m, e)| MethodFailure {
                name: m.name(),
                error: e.to_string(),
            })
            .collect(),
        memory,
        timings,
    })
}

/// Seconds since `t`, as `timings[name]`.
fn record(timings: &mut serde_json::Map<String, serde_json::Value>, name: &str, t: Instant) {
    timings.insert(name.into(), serde_json::json!(t.elapsed().as_secs_f64()));
}

/// What [`build_chains`] makes chains of, besides the texture: a mesh loaded from a file or
/// given as arrays ([`crate::arrays`]).
#[derive(Clone, Copy, Debug)]
pub struct ChainSpec<'a> {
    /// What errors about the mesh name: its file (or the arrays it came from).
    pub file: &'a Path,
    pub mesh: &'a crate::mesh::Mesh,
    pub edges: Edges,
    pub methods: &'a [Method],
    pub channels: crate::channels::Channels,
    pub solve: SolveOptions,
    /// Evaluate every chain's trilinear objective (see [`Job::objective`]).
    pub objective: bool,
    /// How far the surface methods' gutter colours reach at levels `1..L` (see [`Job::gutter`]).
    pub gutter: crate::gutter::Gutter,
}

/// The chains [`build_chains`] made.
pub struct Built {
    /// Working values, finished by [`crate::channels::Channels::after`]; the texture's
    /// `to_stored` gives the stored values of each level.
    pub chains: Vec<(Method, MipChain)>,
    /// Methods that failed or panicked, with the error (the others' chains are kept).
    pub failed: Vec<(Method, Error)>,
    /// Per chain, its objective `E` when [`ChainSpec::objective`].
    pub objectives: Vec<Option<f64>>,
    pub measure: MeasureStats,
}

/// The one stage between loading and writing, for files ([`run_with_codec`]) and arrays
/// ([`crate::arrays::mip_chain`]) alike: the channels prepared ([`crate::channels::Channels::before`],
/// which may change `texture`: a two-channel normal map gets Z), the surface measured once,
/// each method built (a failure or panic loses that method only), the objectives evaluated,
/// the chains finished. A cancelled [`SolveOptions::cancel`] stops it with
/// [`Error::Cancelled`]. `timings` gets `measure`, each method's name and `objective`.
pub fn build_chains(
    spec: &ChainSpec,
    texture: &mut Texture,
    timings: &mut serde_json::Map<String, serde_json::Value>,
    progress: &mut dyn FnMut(Stage),
) -> Result<Built> {
    let cancel = spec.solve.cancel;
    let level0 = spec.channels.before(texture)?;
    let tex = &*texture;
    let (w, h) = (tex.image.width, tex.image.height);

    progress(Stage::Measure);
    let t = Instant::now();
    // Per-texel areas are all box-ignore and pam-box need; the others need the moments.
    let moments = spec.objective || spec.methods.iter().any(|m| m.needs_moments());
    let measure = measure_surface(spec.file, spec.mesh, w, h, spec.edges, moments)?;
    record(timings, "measure", t);

    let builder = builder(tex, spec.edges, &measure, spec.solve);
    let mut chains: Vec<(Method, MipChain)> = Vec::new();
    let mut failed: Vec<(Method, Error)> = Vec::new();
    for &m in spec.methods {
        if chains.iter().any(|c| c.0 == m) || failed.iter().any(|f| f.0 == m) {
            continue;
        }
        cancel.check()?;
        progress(Stage::Method(m));
        let t = Instant::now();
        // A method that fails (or panics) loses its own chain only: the others are written.
        let built = build_guarded(&builder, m);
        cancel.check()?;
        match built {
            Ok(chain) => chains.push((m, chain)),
            Err(e) => failed.push((m, e)),
        }
        record(timings, m.name(), t);
    }

    // After the solves (so that its assembly is not held beside theirs): every chain as its
    // method made it, on one scale.
    let objectives: Vec<Option<f64>> = if spec.objective {
        let t = Instant::now();
        let o = Objective::new(&measure, &tex.image);
        let e = chains.iter().map(|(_, c)| Some(o.trilinear(c))).collect();
        record(timings, "objective", t);
        e
    } else {
        vec![None; chains.len()]
    };
    // Last, so that the alpha coverage and the push-pull of un-premultiplying see the full
    // gutters: the blocks no sample reaches become flat.
    let reach = spec.gutter.reach(&measure);
    for (m, chain) in chains.iter_mut() {
        spec.channels.after(chain, level0.as_ref(), tex, spec.edges);
        crate::gutter::compact_chain(reach.as_ref(), *m, &mut chain.levels);
    }
    drop(reach);
    cancel.check()?;
    Ok(Built {
        chains,
        failed,
        objectives,
        measure: measure.stats(),
    })
}

/// Measures `mesh` (read from `file`) over a `w x h` texture: every cell's moments when
/// `moments`, else per-texel areas (all that `box-ignore` and `pam-box` need). The one place
/// every command measures a surface, so its guards hold everywhere: a UV beyond
/// [`crate::limits::MAX_UV`] or a measurement past [`crate::limits::max_cell_visits`] is
/// [`Error::Limit`] naming `file`, checked before any work; a mesh without any triangle that
/// has both a 3-D and a UV area is an input error ("nothing to measure").
pub fn measure_surface(
    file: &Path,
    mesh: &crate::mesh::Mesh,
    w: usize,
    h: usize,
    edges: Edges,
    moments: bool,
) -> Result<SurfaceMeasure> {
    if w == 0 || h == 0 {
        return Err(Error::Usage(format!(
            "texture size {w}x{h}: both sides must be positive"
        )));
    }
    let measure = if moments {
        SurfaceMeasure::try_new(mesh, w, h, edges)
    } else {
        SurfaceMeasure::try_areas(mesh, w, h, edges)
    }
    .map_err(|e| in_file(file, e))?;
    if measure.stats().surface_area == 0.0 {
        return Err(Error::input(
            file,
            format!(
                "none of its {} triangles has both a 3-D and a UV area; nothing to measure",
                measure.stats().triangles
            ),
        ));
    }
    Ok(measure)
}

/// `e`, about the mesh read from `file`, as an error that names the file (a limit stays a
/// limit).
fn in_file(file: &Path, e: Error) -> Error {
    match e {
        Error::Limit(m) => Error::Limit(format!("{}: {m}", file.display())),
        e @ (Error::Input { .. } | Error::Output { .. }) => e,
        e => Error::input(file, e.to_string()),
    }
}

/// Builds one chain; a panic becomes [`Error::Internal`] with its message (one line).
/// `PAMIP_TEST_FAIL_METHOD=<name>` makes that method panic (to test the failure policy).
pub fn build_guarded(builder: &MipBuilder, m: Method) -> Result<MipChain> {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if std::env::var("PAMIP_TEST_FAIL_METHOD").as_deref() == Ok(m.name()) {
            panic!("failure injected by PAMIP_TEST_FAIL_METHOD");
        }
        builder.build(m)
    }));
    result.unwrap_or_else(|panic| Err(Error::Internal(crate::error::panic_message(&*panic))))
}

/// The memory a run needs, checked against the budget once the mesh has loaded and the
/// texture's header has been read (before it is decoded).
fn check_memory(
    job: &Job,
    limits: &Limits,
    mesh: &crate::mesh::Mesh,
    edges: Edges,
    info: &TextureInfo,
) -> Result<MemoryReport> {
    check_run_memory(
        limits,
        &job.mesh,
        mesh,
        edges,
        info,
        &job.methods,
        &job.formats,
        job.objective,
    )
}

/// The memory a run of `methods` on `mesh` (read from `file`) with a texture described by
/// `info` needs, checked against the budget of `limits` before anything large is allocated:
/// the one memory guard of every command. `objective`: the trilinear objective is evaluated
/// too. A measurement past a limit is [`Error::Limit`] naming `file`.
#[allow(clippy::too_many_arguments)]
pub fn check_run_memory(
    limits: &Limits,
    file: &Path,
    mesh: &crate::mesh::Mesh,
    edges: Edges,
    info: &TextureInfo,
    methods: &[Method],
    formats: &[Format],
    objective: bool,
) -> Result<MemoryReport> {
    crate::limits::check_texture_size("the texture", info.width, info.height)?;
    let moments = objective || methods.iter().any(|m| m.needs_moments());
    let plan = SurfaceMeasure::plan(mesh, info.width, info.height, edges, moments)
        .map_err(|e| in_file(file, e))?;
    // The objective's assembly is a least-squares method's working set (counted as one more
    // such method: an upper bound).
    let mut all = methods.to_vec();
    if objective {
        all.push(Method::PamBilinear);
    }
    let estimate = estimate_memory(&RunShape {
        width: info.width,
        height: info.height,
        channels: info.format.channels,
        depth: info.format.depth,
        encoded_bytes: info.encoded_bytes,
        triangles: mesh.triangles.len(),
        methods: &all,
        formats,
        measure: Some(plan),
        threads: rayon::current_num_threads(),
    });
    let budget = limits.memory_budget();
    if estimate.bytes > budget {
        let from = match limits.max_memory {
            Some(_) => "--max-memory",
            None => "the default: this machine's physical memory; raise it with --max-memory",
        };
        return Err(Error::Limit(format!(
            "this run would need about {} of memory ({} x {} texture, {} channels, {} method(s), \
             {} triangles), more than the budget of {} ({from}); choose fewer methods or a \
             smaller texture",
            format_bytes(estimate.bytes),
            info.width,
            info.height,
            info.format.channels,
            methods.len(),
            mesh.triangles.len(),
            format_bytes(budget),
        )));
    }
    Ok(MemoryReport {
        estimate,
        budget,
        measure: plan,
    })
}

/// Output paths of one method's chain.
pub fn output_paths(
    out: &Path,
    stem: &str,
    method: Method,
    levels: usize,
    format: Format,
) -> Vec<PathBuf> {
    match format {
        Format::Png => (0..levels)
            .map(|l| out.join(format!("{stem}.{method}.mip{l}.png")))
            .collect(),
        Format::Ktx2 => vec![out.join(format!("{stem}.{method}.ktx2"))],
        Format::Dds => vec![out.join(format!("{stem}.{method}.dds"))],
    }
}

/// The outputs of every method of `job`, planned against its inputs as soon as the texture's
/// size is known (before any chain is built): an output that would land on an input, or an
/// `--out` that is a file, stops the run before any work.
fn plan_outputs(job: &Job, loaded: &Loaded) -> Result<OutputPlan> {
    if let Ok(meta) = std::fs::metadata(&job.out) {
        if !meta.is_dir() {
            let input = job.out.canonicalize().ok().filter(|c| {
                loaded
                    .inputs
                    .iter()
                    .any(|p| p.canonicalize().ok().as_ref() == Some(c))
            });
            let what = if input.is_some() {
                "is an input file"
            } else {
                "is a file"
            };
            return Err(Error::Usage(format!(
                "{}: --out {what}, not a directory; choose a directory for the outputs",
                job.out.display()
            )));
        }
    }
    let plan = OutputPlan::new().with_hint("choose another --out");
    plan.inputs(&loaded.inputs);
    let tex = &loaded.texture.image;
    let levels = crate::image::level_count(tex.width, tex.height);
    for &m in &job.methods {
        for &f in &job.formats {
            for p in output_paths(&job.out, &loaded.stem, m, levels, f) {
                plan.output(&p)?;
            }
        }
    }
    Ok(plan)
}

fn write_chains(
    job: &Job,
    loaded: &Loaded,
    chains: &[(Method, MipChain)],
    plan: OutputPlan,
    codec: &CodecSettings,
) -> Result<Vec<MethodReport>> {
    use rayon::prelude::*;
    let tex = &loaded.texture;
    let mut reports = Vec::new();
    // (path, what to write) for every file.
    let mut tasks: Vec<(PathBuf, usize, Option<usize>, Format)> = Vec::new();
    for (k, (m, chain)) in chains.iter().enumerate() {
        let mut files = Vec::new();
        for &f in &job.formats {
            let paths = output_paths(&job.out, &loaded.stem, *m, chain.levels.len(), f);
            for (l, p) in paths.iter().enumerate() {
                tasks.push((p.clone(), k, (f == Format::Png).then_some(l), f));
            }
            files.extend(paths);
        }
        reports.push(MethodReport {
            name: m.name(),
            levels: chain.levels.iter().map(|i| [i.width, i.height]).collect(),
            files,
            solver: None,
            objective: None,
        });
    }
    // Stored values of every level, computed once per chain.
    let stored: Vec<Vec<crate::image::Image>> = chains
        .par_iter()
        .map(|(_, c)| c.levels.iter().map(|l| tex.to_stored(l)).collect())
        .collect();
    // Every file is staged, then all are renamed into place together: a failure or an
    // interrupt before the commit replaces nothing.
    tasks.par_iter().try_for_each(|(path, k, level, f)| {
        let bytes = match level {
            Some(l) => write::encode_png(&stored[*k][*l], tex.format)?,
            None => {
                let opts = EncodeOptions {
                    container: match f {
                        Format::Dds => Container::Dds,
                        _ => Container::Ktx2,
                    },
                    codec: job.codec,
                    settings: *codec,
                    sampling: Sampling::Stored {
                        normal_map: job.channels.normal_map,
                    },
                };
                encode_levels(&stored[*k], tex.format, tex.color, &opts)?.bytes
            }
        };
        plan.stage(path, &bytes)
    })?;
    drop(stored);
    job.solve.cancel.check()?;
    plan.commit()?;
    Ok(reports)
}
