//! One run from files to files: load a mesh and its texture, measure the surface once, build
//! every requested method's chain, write them. The CLI's `generate` and `demo` are this plus
//! argument parsing and progress display.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::chain::MipChain;
use crate::color::ColorSpace;
use crate::edge::{EdgeMode, Edges};
use crate::error::{Error, Result};
use crate::measure::{MeasureStats, SurfaceMeasure};
use crate::mesh::{self, LoadOptions, TextureRef};
use crate::method::{Method, MipBuilder};
use crate::texture::{load_texture, StoredFormat, Texture};
use crate::write;

/// Container formats for the chains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Every level as its own PNG: `<stem>.<method>.mip<l>.png`.
    Png,
    /// The whole chain in one KTX2 file: `<stem>.<method>.ktx2`.
    Ktx2,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "png" => Ok(Format::Png),
            "ktx2" => Ok(Format::Ktx2),
            _ => Err(format!("unknown format '{s}' (expected png or ktx2)")),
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
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    pub inputs: Inputs,
    pub methods: Vec<MethodReport>,
    /// Seconds per stage: `load`, `measure`, each method by name, `write`.
    pub timings: serde_json::Map<String, serde_json::Value>,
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
    let texture = load_texture(&source, job.color)?;
    let (edges, edges_from) = match loaded.edges {
        Some(e) => (e, "sampler"),
        None => (Edges::both(job.edge.unwrap_or_default()), "option"),
    };
    let mut inputs = vec![job.mesh.clone()];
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

fn file_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "texture".into())
}

/// Runs a job; `progress` is told when each stage starts.
pub fn run(job: &Job, progress: &mut dyn FnMut(Stage)) -> Result<Report> {
    if job.methods.is_empty() {
        return Err(Error::Usage("no method given".into()));
    }
    let mut timings = serde_json::Map::new();
    let mut time = |name: &str, t: Instant| {
        timings.insert(name.into(), serde_json::json!(t.elapsed().as_secs_f64()));
    };

    progress(Stage::Load);
    let t = Instant::now();
    let loaded = load(job)?;
    time("load", t);
    let tex = &loaded.texture;
    let (w, h) = (tex.image.width, tex.image.height);

    progress(Stage::Measure);
    let t = Instant::now();
    // Per-texel areas are all box-ignore and pam-box need; the others need the moments.
    let measure = if job.methods.iter().any(|m| m.needs_moments()) {
        SurfaceMeasure::new(&loaded.mesh, w, h, loaded.edges)
    } else {
        SurfaceMeasure::areas(&loaded.mesh, w, h, loaded.edges)
    };
    time("measure", t);
    if measure.stats().surface_area == 0.0 {
        return Err(Error::input(
            &job.mesh,
            format!(
                "none of its {} triangles has both a 3-D and a UV area; nothing to measure",
                measure.stats().triangles
            ),
        ));
    }

    let builder = MipBuilder::new(&tex.image, loaded.edges).with_measure(&measure);
    let mut chains: Vec<(Method, MipChain)> = Vec::new();
    for &m in &job.methods {
        if chains.iter().any(|c| c.0 == m) {
            continue;
        }
        progress(Stage::Method(m));
        let t = Instant::now();
        let chain = builder.build(m)?;
        time(m.name(), t);
        chains.push((m, chain));
    }

    progress(Stage::Write);
    let t = Instant::now();
    let methods = write_chains(job, &loaded, &chains)?;
    time("write", t);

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
            measure: measure.stats(),
        },
        methods,
        timings,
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
    }
}

fn write_chains(
    job: &Job,
    loaded: &Loaded,
    chains: &[(Method, MipChain)],
) -> Result<Vec<MethodReport>> {
    use rayon::prelude::*;
    let tex = &loaded.texture;
    let inputs: Vec<PathBuf> = loaded
        .inputs
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .collect();
    let mut reports = Vec::new();
    // (path, what to write) for every file, checked before anything is written.
    let mut tasks: Vec<(PathBuf, usize, Option<usize>)> = Vec::new();
    for (k, (m, chain)) in chains.iter().enumerate() {
        let mut files = Vec::new();
        for &f in &job.formats {
            let paths = output_paths(&job.out, &loaded.stem, *m, chain.levels.len(), f);
            for (l, p) in paths.iter().enumerate() {
                tasks.push((p.clone(), k, (f == Format::Png).then_some(l)));
            }
            files.extend(paths);
        }
        reports.push(MethodReport {
            name: m.name(),
            levels: chain.levels.iter().map(|i| [i.width, i.height]).collect(),
            files,
        });
    }
    for (p, _, _) in &tasks {
        if let Ok(c) = p.canonicalize() {
            if inputs.contains(&c) {
                return Err(Error::Usage(format!(
                    "{}: output would overwrite an input; choose another --out",
                    p.display()
                )));
            }
        }
    }
    std::fs::create_dir_all(&job.out).map_err(|e| Error::output(&job.out, e))?;
    // Stored values of every level, computed once per chain.
    let stored: Vec<Vec<crate::image::Image>> = chains
        .par_iter()
        .map(|(_, c)| c.levels.iter().map(|l| tex.to_stored(l)).collect())
        .collect();
    tasks
        .par_iter()
        .try_for_each(|(path, k, level)| match level {
            Some(l) => write::write_png(path, &stored[*k][*l], tex.format),
            None => write::write_ktx2(path, &stored[*k], tex.format, tex.color),
        })?;
    Ok(reports)
}
