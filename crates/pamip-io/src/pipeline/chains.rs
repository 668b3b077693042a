//! The chain stage: one texture's chains, from the texture and the surface it is mapped onto to
//! the stored levels every writer and reader takes. Every command goes through
//! [`make_chains`] (`generate`, `demo`, `gltf`, `batch`, `eval`, `render`, `bench`, the
//! bindings), so the order of its steps holds everywhere:
//!
//! 1. the channels prepared ([`Channels::before`]: premultiplied alpha, a two-channel normal
//!    map's Z);
//! 2. the surface measured once, for what the methods (and the objective) need ([`Needs`]);
//! 3. each method built, guarded (a failure or a panic loses that method only);
//! 4. the objectives evaluated, on the chains as the methods made them;
//! 5. the chains finished ([`Channels::after`]: un-premultiplied, renormalised, coverage; a
//!    roughness texture's levels widened by its normal map's variance, [`ChainRequest::specular`]);
//! 6. the surface methods' gutters: level 0's own content kept where it continues the charts,
//!    then compacted ([`crate::gutter`]);
//! 7. the stored values of every level ([`Texture::to_stored`]).

use std::path::Path;
use std::time::Instant;

use crate::chain::{MipChain, SolverReport};
use crate::channels::Channels;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::gutter::{Gutter, GutterFill, OwnGutter, OwnReport};
use crate::image::Image;
use crate::limits::{estimate_memory, Limits, MeasurePlan, MemoryEstimate, RunShape};
use crate::measure::{MeasureStats, Needs, SurfaceMeasure};
use crate::mesh::Mesh;
use crate::method::objective::Objective;
use crate::method::{needs_of, Method, MipBuilder};
use crate::texture::load::TextureInfo;
use crate::texture::Texture;
use crate::write::FileFormat;

use super::{ProcessOptions, Stage};

/// One texture's chains: what [`make_chains`] makes them from besides the texture.
#[derive(Clone, Copy, Debug)]
pub struct ChainRequest<'a> {
    /// What errors about the mesh name: its file, or the arrays it came from.
    pub file: &'a Path,
    pub mesh: &'a Mesh,
    pub edges: Edges,
    /// Each made once, in this order.
    pub methods: &'a [Method],
    pub channels: Channels,
    pub process: ProcessOptions,
    /// Evaluate every chain's trilinear objective `E` (docs/design.md section 3).
    pub objective: bool,
    /// Measure the surface (per-texel areas at least) even when no method reads it, so that
    /// its stats are reported and a mesh that carries no surface is refused whatever the
    /// method (`generate`, `eval`, `render`, the bindings); `false` skips the measurement for
    /// image-space methods (`gltf`, whose fallback is box anyway, and `bench`, which times box
    /// alone).
    pub measure_always: bool,
    /// Keep the surface area each level-0 texel carries in [`Chains::texel_areas`] (what an
    /// evaluation's overshoot statistics read), so that nothing measures the surface twice.
    pub keep_texel_areas: bool,
    /// What a mesh with nothing to measure (no triangle with both a 3-D and a UV area) gets:
    /// `false`, the input error; `true`, `box` chains instead of the surface methods', with a
    /// warning (a glTF asset may map a texture that way, and box needs no surface).
    pub box_fallback: bool,
    /// Specular anti-aliasing of a roughness texture (docs/design.md section 11): after the
    /// channels are finished, the roughness channel of every chain's levels `1..L` absorbs the
    /// normal variance of each texel's footprint ([`crate::specular::Absorb::apply`]; level 0
    /// and the other channels unchanged).
    pub specular: Option<&'a crate::specular::Absorb>,
    /// Bytes the caller holds through the run beside what the estimate counts (the bindings'
    /// copies of their arrays), added to [`ChainRequest::estimate_memory`] so that one budget
    /// covers both.
    pub held_bytes: u64,
}

impl<'a> ChainRequest<'a> {
    /// A request for `methods` on `mesh` (read from `file`) with the default channels and
    /// processing, no objective and no fallback.
    pub fn new(file: &'a Path, mesh: &'a Mesh, edges: Edges, methods: &'a [Method]) -> Self {
        ChainRequest {
            file,
            mesh,
            edges,
            methods,
            channels: Channels::default(),
            process: ProcessOptions::default(),
            objective: false,
            measure_always: true,
            keep_texel_areas: false,
            box_fallback: false,
            specular: None,
            held_bytes: 0,
        }
    }

    /// What the one measurement must hold: the union of the methods' needs, the moments for
    /// the objective, the areas when [`ChainRequest::measure_always`].
    pub fn needs(&self) -> Needs {
        let mut n = needs_of(self.methods);
        if self.objective {
            n = n.union(Needs::MOMENTS);
        }
        if self.measure_always {
            n = n.union(Needs::AREAS);
        }
        n
    }

    /// The memory these chains need for a texture described by `info`, written as `formats`
    /// ([`crate::limits::estimate_memory`], with the measurement's own plan), and that plan. A
    /// measurement past a limit is [`Error::Limit`] naming the mesh's file.
    pub fn estimate_memory(
        &self,
        info: &TextureInfo,
        formats: &[FileFormat],
    ) -> Result<(MemoryEstimate, MeasurePlan)> {
        crate::limits::check_texture_size("the texture", info.width, info.height)?;
        let plan =
            SurfaceMeasure::plan(self.mesh, info.width, info.height, self.edges, self.needs())
                .map_err(|e| in_file(self.file, e))?;
        // The objective's assembly is a least-squares method's working set (counted as one more
        // such method: an upper bound).
        let mut all = self.methods.to_vec();
        if self.objective {
            all.push(Method::PamBilinear);
        }
        let estimate = estimate_memory(&RunShape {
            width: info.width,
            height: info.height,
            channels: info.format.channels,
            depth: info.format.depth,
            encoded_bytes: info.encoded_bytes,
            triangles: self.mesh.triangles.len(),
            methods: &all,
            formats,
            measure: Some(plan),
            threads: rayon::current_num_threads(),
        });
        let estimate = MemoryEstimate {
            bytes: estimate.bytes.saturating_add(self.held_bytes),
            heap: estimate.heap.saturating_add(self.held_bytes),
            ..estimate
        };
        Ok((estimate, plan))
    }

    /// [`ChainRequest::estimate_memory`], checked against the budget of `limits` before
    /// anything large is allocated: the one memory guard of every command.
    pub fn check_memory(
        &self,
        info: &TextureInfo,
        formats: &[FileFormat],
        limits: &Limits,
    ) -> Result<MemoryReport> {
        let (estimate, plan) = self.estimate_memory(info, formats)?;
        let what = || {
            format!(
                "{} x {} texture, {} channels, {} method(s), {} triangles",
                info.width,
                info.height,
                info.format.channels,
                self.methods.len(),
                self.mesh.triangles.len(),
            )
        };
        // One method (generate -m M, gltf, the bindings, inspect's measurement) has no fewer.
        let advice = if self.methods.len() > 1 {
            "choose fewer methods or a smaller texture"
        } else {
            "choose a smaller texture"
        };
        let budget = limits.check_run(estimate.bytes, what, advice)?;
        Ok(MemoryReport {
            estimate,
            budget,
            measure: plan,
        })
    }
}

/// The memory a run was estimated to need, and its budget (bytes).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct MemoryReport {
    pub estimate: MemoryEstimate,
    pub budget: u64,
    pub measure: MeasurePlan,
}

/// One method's chain as [`make_chains`] made it.
#[derive(Clone, Debug)]
pub struct MadeChain {
    /// The method that made it (`box` where [`ChainRequest::box_fallback`] replaced a surface
    /// method).
    pub method: Method,
    /// The stored values of every level, level 0 first (sRGB-encoded where the texture is
    /// sRGB, clamped to the stored range; [`Texture::to_stored`]): what writers encode.
    pub levels: Vec<Image>,
    /// The least-squares methods' solver report.
    pub solver: Option<SolverReport>,
    /// The trilinear objective `E` of the chain as the method made it (working values, before
    /// it was finished), when [`ChainRequest::objective`].
    pub objective: Option<f64>,
    /// Seconds to build it.
    pub seconds: f64,
}

/// What [`make_chains`] made.
#[derive(Debug)]
pub struct Chains {
    /// One per method that succeeded, in the request's order.
    pub chains: Vec<MadeChain>,
    /// Methods that failed or panicked, with the error (the others' chains are kept).
    pub failed: Vec<(Method, Error)>,
    pub measure: MeasureStats,
    /// Seconds of the measurement, and of the objectives when evaluated.
    pub measure_seconds: f64,
    pub objective_seconds: Option<f64>,
    /// The surface method that `box` replaced, when [`ChainRequest::box_fallback`] found
    /// nothing to measure (the caller warns).
    pub fell_back: Option<Method>,
    /// What the own gutter's continuation test decided, when it ran (a surface method with
    /// a band and `--gutter-fill own`), and its seconds.
    pub own_gutter: Option<(OwnReport, f64)>,
    /// The surface area of each level-0 texel, when [`ChainRequest::keep_texel_areas`] (and
    /// the surface was measured).
    pub texel_areas: Option<Vec<f64>>,
}

impl Chains {
    /// The first failure as the error of a run that needs every chain (one chain for arrays,
    /// every chain of an evaluation).
    pub fn all_or_error(mut self) -> Result<Vec<MadeChain>> {
        match self.failed.drain(..).next() {
            Some((_, e)) => Err(e),
            None => Ok(self.chains),
        }
    }
}

/// Makes the chains of `req` from `texture`'s level 0 (see the module docs for the order of
/// the steps). `texture` may change: a two-channel normal map gets Z. A cancelled
/// [`crate::method::SolveOptions::cancel`] stops it with [`Error::Cancelled`]; a method that
/// fails or panics is reported in [`Chains::failed`].
pub fn make_chains(
    req: &ChainRequest,
    texture: &mut Texture,
    progress: &mut dyn FnMut(Stage),
) -> Result<Chains> {
    let cancel = req.process.solve.cancel;
    let level0 = req.channels.before(texture)?;
    let tex = &*texture;
    let (w, h) = (tex.image.width, tex.image.height);

    progress(Stage::Measure);
    let t = Instant::now();
    let mut fell_back = None;
    let mut methods = req.methods.to_vec();
    let needs = req.needs();
    let measure = match needs.surface() {
        false => None,
        true => match measure_surface(req.file, req.mesh, w, h, req.edges, needs) {
            Ok(m) => Some(m),
            // Its one input error: no triangle has both a 3-D and a UV area (its limits are
            // `Error::Limit`).
            Err(Error::Input { .. }) if req.box_fallback => {
                for m in methods.iter_mut().filter(|m| m.uses_surface()) {
                    fell_back.get_or_insert(*m);
                    *m = Method::Box;
                }
                None
            }
            Err(e) => return Err(e),
        },
    };
    let measure_seconds = t.elapsed().as_secs_f64();
    let stats = measure.as_ref().map(|m| m.stats()).unwrap_or_default();

    let (lo, hi) = tex.storable_range();
    let mut builder = MipBuilder::new(&tex.image, req.edges)
        .with_solve_options(req.process.solve)
        .with_bounds(f64::from(lo), f64::from(hi));
    if let Some(m) = &measure {
        builder = builder.with_measure(m);
    }
    let mut built: Vec<(Method, MipChain, f64)> = Vec::new();
    let mut failed: Vec<(Method, Error)> = Vec::new();
    for &m in &methods {
        if built.iter().any(|c| c.0 == m) || failed.iter().any(|f| f.0 == m) {
            continue;
        }
        cancel.check()?;
        progress(Stage::Method(m));
        let t = Instant::now();
        let chain = build_guarded(&builder, m);
        cancel.check()?;
        match chain {
            Ok(chain) => built.push((m, chain, t.elapsed().as_secs_f64())),
            Err(e) => failed.push((m, e)),
        }
    }

    // After the solves (so that its assembly is not held beside theirs): every chain as its
    // method made it, on one scale.
    let (objectives, objective_seconds) = match (&measure, req.objective) {
        (Some(m), true) => {
            let t = Instant::now();
            let o = Objective::new(m, &tex.image);
            let e: Vec<Option<f64>> = built.iter().map(|(_, c, _)| Some(o.trilinear(c))).collect();
            (e, Some(t.elapsed().as_secs_f64()))
        }
        _ => (vec![None; built.len()], None),
    };
    // Last, so that the alpha coverage and the push-pull of un-premultiplying see the full
    // gutters: level 0's own content where it continues the charts, then the blocks no
    // sample reaches become flat (docs/design.md section 3).
    let reach = measure.as_ref().and_then(|m| req.process.gutter.reach(m));
    let surface = built.iter().any(|(m, ..)| m.uses_surface());
    let own = match (&measure, req.process.gutter, req.process.gutter_fill) {
        (Some(m), Gutter::Band(_), GutterFill::Own) if surface => {
            let t = Instant::now();
            let own = own_gutter(&builder, m, &req.channels, level0.as_ref(), tex, req.edges)?;
            Some((own, t.elapsed().as_secs_f64()))
        }
        _ => None,
    };
    let texel_areas = measure
        .as_ref()
        .filter(|_| req.keep_texel_areas)
        .map(|m| m.texel_areas());
    drop(measure);
    let mut chains = Vec::with_capacity(built.len());
    for ((m, mut chain, seconds), objective) in built.into_iter().zip(objectives) {
        req.channels
            .after(&mut chain, level0.as_ref(), tex, req.edges);
        if let Some(s) = req.specular {
            s.apply(&mut chain.levels)?;
        }
        if m.uses_surface() {
            if let Some((o, _)) = &own {
                o.keep(&mut chain.levels, &chain.filled);
            }
            if let Some(r) = &reach {
                r.compact(&mut chain.levels, own.as_ref().map(|o| &o.0));
            }
        }
        let levels = chain.levels.iter().map(|l| tex.to_stored(l)).collect();
        chains.push(MadeChain {
            method: m,
            levels,
            solver: chain.solver,
            objective,
            seconds,
        });
    }
    cancel.check()?;
    Ok(Chains {
        chains,
        failed,
        measure: stats,
        measure_seconds,
        objective_seconds,
        fell_back,
        own_gutter: own.map(|(o, s)| (o.report(), s)),
        texel_areas,
    })
}

/// The own gutter of `tex` (docs/design.md section 3, "Own gutters"): the continuation test on
/// level 0 in the stored encoding, and `box`'s chain finished as the methods' chains are.
fn own_gutter(
    builder: &MipBuilder,
    measure: &SurfaceMeasure,
    channels: &Channels,
    level0: Option<&Image>,
    tex: &Texture,
    edges: Edges,
) -> Result<OwnGutter> {
    let mut boxed = builder.build(Method::Box)?;
    channels.after(&mut boxed, level0, tex, edges);
    let stored = tex.to_stored(&tex.image);
    Ok(OwnGutter::new(
        &stored,
        &measure.texel_areas(),
        edges,
        boxed.levels,
    ))
}

/// Measures `mesh` (read from `file`) over a `w x h` texture, for what `needs` says. The one
/// place every command measures a surface, so its guards hold everywhere: a UV beyond
/// [`crate::limits::MAX_UV`] or a measurement past [`crate::limits::max_cell_visits`] is
/// [`Error::Limit`] naming `file`, checked before any work; a mesh without any triangle that
/// has both a 3-D and a UV area is an input error ("nothing to measure").
pub fn measure_surface(
    file: &Path,
    mesh: &Mesh,
    w: usize,
    h: usize,
    edges: Edges,
    needs: Needs,
) -> Result<SurfaceMeasure> {
    if w == 0 || h == 0 {
        return Err(Error::Usage(format!(
            "texture size {w}x{h}: both sides must be positive"
        )));
    }
    let measure =
        SurfaceMeasure::measure(mesh, w, h, edges, needs).map_err(|e| in_file(file, e))?;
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
pub(crate) fn in_file(file: &Path, e: Error) -> Error {
    match e {
        Error::Limit(m) => Error::Limit(format!("{}: {m}", file.display())),
        e @ (Error::Input { .. } | Error::Output { .. }) => e,
        e => Error::input(file, e.to_string()),
    }
}

/// Builds one chain; a panic becomes [`Error::Internal`] with its message (one line).
/// `PAMIP_TEST_FAIL_METHOD=<name>` makes that method panic (to test the failure policy).
fn build_guarded(builder: &MipBuilder, m: Method) -> Result<MipChain> {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if std::env::var("PAMIP_TEST_FAIL_METHOD").as_deref() == Ok(m.name()) {
            panic!("failure injected by PAMIP_TEST_FAIL_METHOD");
        }
        builder.build(m)
    }));
    result.unwrap_or_else(|panic| Err(Error::Internal(crate::error::panic_message(&*panic))))
}
