//! One run from files to files (`pamip generate`, `pamip demo`): load a mesh and its texture,
//! make every requested method's chain ([`make_chains`], the one chain stage of every command),
//! write them. The CLI's `generate` and `demo` are [`run`] plus argument parsing and progress
//! display.
//!
//! ```text
//! InputOptions -> load -> ChainRequest -> make_chains -> OutputOptions + CodecOptions -> files
//! ```

mod chains;
mod options;
pub mod roughness;

pub(crate) use chains::in_file as chains_in_file;
pub use chains::{make_chains, measure_surface, ChainRequest, Chains, MadeChain, MemoryReport};
pub use options::{InputOptions, Job, OutputOptions, ProcessOptions};

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::chain::SolverReport;
use crate::color::ColorSpace;
use crate::edge::Edges;
use crate::encode::Sampling;
use crate::error::{Error, Result};
use crate::measure::MeasureStats;
use crate::mesh::{self, LoadOptions, TextureRef};
use crate::method::Method;
use crate::texture::load::{load_texture_checked, TextureInfo};
use crate::texture::{StoredFormat, Texture};
use crate::write::{self, FileFormat, OutputPlan};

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
    /// What the own gutter's continuation test decided (docs/design.md section 3, "Own
    /// gutters"), when it ran: regions of the empty space, those that continue their charts,
    /// and their texels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub own_gutter: Option<crate::gutter::OwnReport>,
    /// Seconds per stage: `load`, `measure`, each method by name, `gutter` (the continuation
    /// test, when it ran), `write`.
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

/// What a mesh that names no texture, given none, is told (generate, inspect).
pub(crate) const NO_TEXTURE: &str = "names no texture; pass one with --texture <IMAGE>";

/// Loads the mesh and the texture of `input` (nothing is written), calling `check` on the
/// loaded mesh, the edge modes and the texture's header before the texture is decoded; its
/// error stops the load.
pub fn load(
    input: &InputOptions,
    check: &mut dyn FnMut(&crate::mesh::Mesh, Edges, &TextureInfo) -> Result<()>,
) -> Result<Loaded> {
    let opts = LoadOptions {
        texture_index: input.texture_index,
    };
    let loaded = mesh::load(&input.mesh, &opts)?;
    let source = match (&input.texture, loaded.texture) {
        (Some(path), _) => TextureRef::File(path.clone()),
        (None, Some(t)) => t,
        (None, None) => return Err(Error::input(&input.mesh, NO_TEXTURE)),
    };
    let (texture_name, stem, file) = match &source {
        TextureRef::File(p) => (p.display().to_string(), file_stem(p), Some(p.clone())),
        TextureRef::Embedded { name, .. } => (name.clone(), file_stem(&input.mesh), None),
    };
    let (edges, edges_from) = match loaded.edges {
        Some(e) => (e, "sampler"),
        None => (Edges::both(input.edge.unwrap_or_default()), "option"),
    };
    let texture = load_texture_checked(&source, input.color, &mut |info| {
        check(&loaded.mesh, edges, info)
    })?;
    let mut inputs = vec![input.mesh.clone()];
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

/// [`load`], checked against `limits` for `request` (the texture's size, the measurement's
/// limits, the memory of the chains and of writing them as `formats`) once the mesh and the
/// texture's header are read, before the texture is decoded: how every command loads a mesh
/// and its texture. `request` is given the loaded mesh and edge modes.
pub fn load_within(
    input: &InputOptions,
    request: &ChainRequest,
    formats: &[FileFormat],
    limits: &crate::limits::Limits,
) -> Result<(Loaded, MemoryReport)> {
    let memory = std::cell::Cell::new(MemoryReport {
        budget: limits.memory_budget(),
        ..MemoryReport::default()
    });
    let loaded = load(input, &mut |mesh, edges, info| {
        let req = ChainRequest {
            mesh,
            edges,
            ..*request
        };
        memory.set(req.check_memory(info, formats, limits)?);
        Ok(())
    })?;
    Ok((loaded, memory.get()))
}

fn file_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "texture".into())
}

/// Runs a job (`pamip generate`); `progress` is told when each stage starts.
///
/// Policy when something fails: an input error, a limit or a failure to write stops the run
/// with nothing replaced (outputs are staged and committed together); a method that fails or
/// panics is reported in [`Report::failed`] and the other methods' outputs are still written.
/// The job's limits are checked before the texture is decoded.
pub fn run(job: &Job, progress: &mut dyn FnMut(Stage)) -> Result<Report> {
    job.check()?;
    let mut timings = serde_json::Map::new();

    progress(Stage::Load);
    let t = Instant::now();
    let empty = crate::mesh::Mesh::default();
    let request = ChainRequest {
        channels: job.channels,
        process: job.process,
        objective: job.objective,
        ..ChainRequest::new(&job.input.mesh, &empty, Edges::default(), &job.methods)
    };
    let (mut loaded, memory) = load_within(
        &job.input,
        &request,
        &job.output.unique_formats(),
        &job.limits,
    )?;
    if let Some(p) = &job.roughness_from {
        loaded.inputs.push(p.clone());
    }
    let plan = plan_outputs(job, &loaded)?;
    // Specular anti-aliasing: the normal map paired with the texture through the surface.
    let absorb = match &job.roughness_from {
        Some(p) => {
            let img = &loaded.texture.image;
            let pairing = crate::pipeline::roughness::Pairing {
                file: &job.input.mesh,
                mesh: &loaded.mesh,
                edges: loaded.edges,
                size: (img.width, img.height),
                scale: 1.0,
                // G of a metallic-roughness texture; a grey image's one value.
                channel: if img.channels >= 3 { 1 } else { 0 },
                model: crate::specular::VarianceModel::default(),
            };
            let source = TextureRef::File(p.clone());
            let normal = crate::pipeline::roughness::load_normal_map(
                &pairing,
                &source,
                &job.limits,
                memory.estimate.bytes,
            )?;
            Some(crate::pipeline::roughness::absorb_for(&pairing, &normal)?)
        }
        None => None,
    };
    record(&mut timings, "load", t.elapsed().as_secs_f64());
    let request = ChainRequest {
        mesh: &loaded.mesh,
        edges: loaded.edges,
        specular: absorb.as_ref(),
        ..request
    };
    let made = make_chains(&request, &mut loaded.texture, progress)?;
    record(&mut timings, "measure", made.measure_seconds);
    for c in &made.chains {
        record(&mut timings, c.method.name(), c.seconds);
    }
    if let Some(s) = made.objective_seconds {
        record(&mut timings, "objective", s);
    }
    if let Some((_, s)) = made.own_gutter {
        record(&mut timings, "gutter", s);
    }
    let tex = &loaded.texture;
    let (w, h) = (tex.image.width, tex.image.height);

    progress(Stage::Write);
    let t = Instant::now();
    let methods = write_chains(job, &loaded, &made.chains, plan)?;
    record(&mut timings, "write", t.elapsed().as_secs_f64());

    Ok(Report {
        inputs: Inputs {
            mesh: job.input.mesh.clone(),
            texture: loaded.texture_name.clone(),
            width: w,
            height: h,
            format: tex.format,
            color: tex.color,
            edges: loaded.edges,
            edges_from: loaded.edges_from,
            measure: made.measure,
        },
        methods,
        failed: made
            .failed
            .iter()
            .map(|(m, e)| MethodFailure {
                name: m.name(),
                error: e.to_string(),
            })
            .collect(),
        memory,
        own_gutter: made.own_gutter.map(|(r, _)| r),
        timings,
    })
}

/// `seconds` as `timings[name]`.
fn record(timings: &mut serde_json::Map<String, serde_json::Value>, name: &str, seconds: f64) {
    timings.insert(name.into(), serde_json::json!(seconds));
}

/// Output paths of one method's chain.
pub fn output_paths(
    out: &Path,
    stem: &str,
    method: Method,
    levels: usize,
    format: FileFormat,
) -> Vec<PathBuf> {
    match format {
        FileFormat::Png => (0..levels)
            .map(|l| out.join(format!("{stem}.{method}.mip{l}.png")))
            .collect(),
        FileFormat::Ktx2 => vec![out.join(format!("{stem}.{method}.ktx2"))],
        FileFormat::Dds => vec![out.join(format!("{stem}.{method}.dds"))],
    }
}

/// The outputs of every method of `job`, planned against its inputs as soon as the texture's
/// size is known (before any chain is built): an output that would land on an input, or an
/// `--out` that is a file, stops the run before any work.
fn plan_outputs(job: &Job, loaded: &Loaded) -> Result<OutputPlan> {
    let out = &job.output.out;
    if let Ok(meta) = std::fs::metadata(out) {
        if !meta.is_dir() {
            let input = out.canonicalize().ok().filter(|c| {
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
                out.display()
            )));
        }
    }
    let plan = OutputPlan::new().with_hint("choose another --out");
    plan.inputs(&loaded.inputs);
    let tex = &loaded.texture.image;
    let levels = crate::image::level_count(tex.width, tex.height);
    for &m in &job.methods {
        for f in job.output.unique_formats() {
            for p in output_paths(out, &loaded.stem, m, levels, f) {
                plan.output(&p)?;
            }
        }
    }
    Ok(plan)
}

fn write_chains(
    job: &Job,
    loaded: &Loaded,
    chains: &[MadeChain],
    plan: OutputPlan,
) -> Result<Vec<MethodReport>> {
    use rayon::prelude::*;
    let tex = &loaded.texture;
    let mut reports = Vec::new();
    // (path, chain, PNG level, format) for every file.
    let mut tasks: Vec<(PathBuf, usize, Option<usize>, FileFormat)> = Vec::new();
    for (k, c) in chains.iter().enumerate() {
        let mut files = Vec::new();
        for f in job.output.unique_formats() {
            let paths = output_paths(&job.output.out, &loaded.stem, c.method, c.levels.len(), f);
            for (l, p) in paths.iter().enumerate() {
                tasks.push((p.clone(), k, (f == FileFormat::Png).then_some(l), f));
            }
            files.extend(paths);
        }
        reports.push(MethodReport {
            name: c.method.name(),
            levels: c.levels.iter().map(|i| [i.width, i.height]).collect(),
            files,
            solver: c.solver.clone(),
            objective: c.objective,
        });
    }
    // Every file is staged, then all are renamed into place together: a failure or an
    // interrupt before the commit replaces nothing.
    tasks.par_iter().try_for_each(|(path, k, level, f)| {
        let levels = &chains[*k].levels;
        let bytes = match level {
            Some(l) => write::encode_png(&levels[*l], tex.format)?,
            None => {
                let sampling = Sampling::Stored {
                    normal_map: job.channels.normal_map,
                };
                write::encode_chain(levels, tex.format, tex.color, *f, &job.codec, sampling)?.bytes
            }
        };
        plan.stage(path, &bytes)
    })?;
    job.process.solve.cancel.check()?;
    plan.commit()?;
    Ok(reports)
}
