//! `pamip bench`: the docs/design.md section 8 table for this build on this machine.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use pamip::limits::{self, Limits};
use pamip::measure::Needs;
use pamip::method::profile::{self, Phase};
use pamip::method::Method;
use pamip::pipeline::{self, ChainRequest, InputOptions};
use pamip::texture::load::TextureInfo;
use pamip::texture::{BitDepth, StoredFormat, Texture};
use pamip::{ColorSpace, Edges, Image, Mesh};

use pamip::alloc as alloc_peak;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Texture sizes (square) to time, comma-separated; the input texture is resampled to each.
    #[arg(long, value_delimiter = ',', default_value = "64,128,256,512,1024")]
    sizes: Vec<usize>,
    /// Methods to time; repeat for several. Default: all. `box` is always timed (the ratios'
    /// reference).
    #[arg(long = "method", short = 'm', value_name = "NAME", value_parser = super::parse_method)]
    methods: Vec<Method>,
    /// Mesh to benchmark on (default: the built-in example).
    mesh: Option<PathBuf>,
    /// Texture of the mesh (default: the one the mesh file names).
    #[arg(long, short = 't', value_name = "IMAGE")]
    texture: Option<PathBuf>,
    /// Runs per cell, 1 to 1000; the fastest is reported (robust against a noisy machine).
    #[arg(
        long,
        default_value_t = 3,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=pamip::limits::MAX_REPEAT as u64)
    )]
    repeat: usize,
    /// Print one JSON object (`results`: one row per size and method) instead of the table.
    #[arg(long)]
    json: bool,
    /// Time these phases of the least-squares methods instead of whole chains (profiling),
    /// comma-separated: stream, assemble, system, bilinear, bilinear-c, trilinear,
    /// trilinear-c (the solvers on a finished assembly). `box` and the measurement are timed
    /// beside them.
    #[arg(long, value_delimiter = ',', value_name = "PHASES", value_parser = parse_phase, conflicts_with = "json")]
    phases: Vec<Phase>,
    /// Memory budget, such as 4GiB, 512MiB or 8GB (default: the machine's physical memory).
    /// The memory of every size's chains is estimated before the texture is decoded; a run
    /// that would need more stops with an error that says how much.
    #[arg(long, value_name = "SIZE", value_parser = super::parse_size)]
    max_memory: Option<u64>,
    #[command(flatten)]
    fit_for: super::FitForArg,
}

#[derive(serde::Serialize)]
struct Row {
    size: usize,
    method: &'static str,
    seconds: f64,
    peak_bytes: usize,
    ratio_to_box: f64,
    /// The least-squares methods' iterations (per level `1..L`, or per solve of all levels).
    #[serde(skip_serializing_if = "Option::is_none")]
    iterations: Option<Vec<usize>>,
}

/// What the built-in example calls its mesh in errors.
const EXAMPLE: &str = "the built-in example";
/// The texture size of the built-in example (resampled to each size).
const EXAMPLE_SIZE: usize = 1024;

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    // Every size within the one cap before anything is loaded or made.
    for &size in &a.sizes {
        limits::check_texture_size("--sizes", size, size)?;
    }
    let limits = Limits {
        max_memory: a.max_memory,
    };
    let solve = pamip::method::SolveOptions {
        fit_for: a.fit_for.fit_for,
        ..Default::default()
    };
    let mut methods = vec![Method::Box];
    let chosen = if a.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        a.methods.clone()
    };
    methods.extend(chosen.into_iter().filter(|m| *m != Method::Box));
    let (file, mesh, source, what) = match &a.mesh {
        Some(path) => {
            // Loaded as every command loads (the source is only resampled: the memory of the
            // chains is checked per size below).
            let input = InputOptions {
                mesh: path.clone(),
                texture: a.texture.clone(),
                ..Default::default()
            };
            let empty = Mesh::default();
            let request = ChainRequest::new(path, &empty, Edges::default(), &[]);
            let (l, _) = pipeline::load_within(&input, &request, &[], &limits)?;
            let what = format!("{} ({})", path.display(), l.texture_name);
            (path.clone(), l.mesh, l.texture, what)
        }
        None => {
            let size = EXAMPLE_SIZE;
            let mesh = pamip::demo::mesh();
            let format = StoredFormat {
                depth: BitDepth::U8,
                channels: 3,
            };
            let info = TextureInfo {
                width: size,
                height: size,
                format,
                encoded_bytes: 0,
            };
            let file = Path::new(EXAMPLE);
            ChainRequest::new(file, &mesh, Edges::default(), &[]).check_memory(
                &info,
                &[],
                &limits,
            )?;
            let ex = pamip::demo::example(size);
            let texture = Texture::from_working(ex.texture, format, ColorSpace::Linear);
            (file.to_path_buf(), ex.mesh, texture, EXAMPLE.to_string())
        }
    };
    let edges = Edges::default();
    // Each size's run within the budget and the measurement's limits, before any timing; a
    // mesh with nothing to measure is refused as generate refuses it.
    for &size in &a.sizes {
        let info = TextureInfo {
            width: size,
            height: size,
            format: source.format,
            encoded_bytes: 0,
        };
        ChainRequest::new(&file, &mesh, edges, &methods).check_memory(&info, &[], &limits)?;
    }
    if let Some(&size) = a.sizes.iter().min() {
        pipeline::measure_surface(&file, &mesh, size, size, edges, Needs::AREAS)?;
    }
    if !a.phases.is_empty() {
        return time_phases(&a, &file, &mesh, &source, edges, &what);
    }
    let mut rows = Vec::new();
    for &size in &a.sizes {
        let mut img = Texture::from_working(
            resample(&source.image, size, size),
            source.format,
            source.color,
        );
        let mut box_secs = f64::NAN;
        for &m in &methods {
            let (secs, peak, iterations) =
                time_method(&file, &mesh, &mut img, edges, m, a.repeat.max(1), solve)?;
            if m == Method::Box {
                box_secs = secs;
            }
            rows.push(Row {
                size,
                method: m.name(),
                seconds: secs,
                peak_bytes: peak,
                ratio_to_box: secs / box_secs,
                iterations,
            });
        }
    }
    if a.json {
        let out = serde_json::json!({
            "mesh": what,
            "triangles": mesh.triangles.len(),
            "threads": rayon::current_num_threads(),
            "results": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "pamip bench on {what}: {} triangles, {} threads; seconds per chain (measurement \
         included, file IO excluded), best of {}",
        mesh.triangles.len(),
        rayon::current_num_threads(),
        a.repeat.max(1)
    );
    println!();
    let all: Vec<&Row> = rows.iter().collect();
    print_table(&all, &a.sizes, &methods, |r| format!("{:.4}", r.seconds));
    println!();
    println!("ratio to box (same run) and peak heap:");
    println!();
    print_table(&all, &a.sizes, &methods, |r| {
        format!(
            "{:.1}x, {:.0} MiB",
            r.ratio_to_box,
            r.peak_bytes as f64 / 1048576.0
        )
    });
    let solved: Vec<Method> = methods
        .iter()
        .copied()
        .filter(|m| {
            rows.iter()
                .any(|r| r.method == m.name() && r.iterations.is_some())
        })
        .collect();
    if !solved.is_empty() {
        println!();
        println!("solver iterations (bilinear forms: per level 1, 2, ...; trilinear: per solve):");
        println!();
        let rows: Vec<&Row> = rows.iter().filter(|r| r.iterations.is_some()).collect();
        print_table(&rows, &a.sizes, &solved, |r| {
            let its = r.iterations.as_deref().unwrap_or_default();
            its.iter()
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        });
    }
    Ok(())
}

fn parse_phase(s: &str) -> Result<Phase, String> {
    s.parse()
}

/// `--phases`: per size, the best of `--repeat` runs of `box`'s chain, the measurement with
/// moments, and each phase, in seconds, as one Markdown table.
fn time_phases(
    a: &BenchArgs,
    file: &Path,
    mesh: &Mesh,
    source: &Texture,
    edges: Edges,
    what: &str,
) -> anyhow::Result<()> {
    let repeat = a.repeat.max(1);
    println!(
        "pamip bench --phases on {what}: {} triangles, {} threads; seconds, best of {repeat}",
        mesh.triangles.len(),
        rayon::current_num_threads(),
    );
    println!();
    let names: Vec<&str> = a.phases.iter().map(|p| p.name()).collect();
    println!("| size | box | measure | {} |", names.join(" | "));
    println!("| --- |{}", " --- |".repeat(names.len() + 2));
    for &size in &a.sizes {
        let mut img = Texture::from_working(
            resample(&source.image, size, size),
            source.format,
            source.color,
        );
        let solve = pamip::method::SolveOptions::default();
        let (box_secs, _, _) =
            time_method(file, mesh, &mut img, edges, Method::Box, repeat, solve)?;
        let mut measure_secs = f64::INFINITY;
        let mut measure = None;
        for _ in 0..repeat {
            let t = Instant::now();
            let m = pipeline::measure_surface(file, mesh, size, size, edges, Needs::MOMENTS)?;
            measure_secs = measure_secs.min(t.elapsed().as_secs_f64());
            measure = Some(m);
        }
        let measure = measure.expect("measured at least once");
        let opts = pamip::method::SolveOptions::default();
        let mut cells = vec![format!("{box_secs:.4}"), format!("{measure_secs:.4}")];
        for &phase in &a.phases {
            let mut best = f64::INFINITY;
            for _ in 0..repeat {
                best = best.min(profile::time_phase(
                    &measure, &img.image, edges, phase, &opts,
                )?);
            }
            cells.push(format!("{best:.4}"));
        }
        println!("| {size} | {} |", cells.join(" | "));
    }
    Ok(())
}

/// A Markdown table: one row per size, one column per method.
fn print_table(rows: &[&Row], sizes: &[usize], methods: &[Method], cell: impl Fn(&Row) -> String) {
    let header: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    println!("| size | {} |", header.join(" | "));
    println!("| --- |{}", " --- |".repeat(methods.len()));
    for &size in sizes {
        let cells: Vec<String> = rows
            .iter()
            .filter(|r| r.size == size)
            .map(|r| cell(r))
            .collect();
        println!("| {size} | {} |", cells.join(" | "));
    }
}

/// Best time over `repeat` runs, the peak heap above the baseline during them, and the
/// solver's iterations (the least-squares methods). Each method is timed as generate runs it:
/// the chain stage of every command ([`pipeline::make_chains`]: its own measurement, the build,
/// the gutter policy and the stored levels).
fn time_method(
    file: &Path,
    mesh: &Mesh,
    texture: &mut Texture,
    edges: Edges,
    m: Method,
    repeat: usize,
    solve: pamip::method::SolveOptions,
) -> anyhow::Result<(f64, usize, Option<Vec<usize>>)> {
    let methods = [m];
    let mut request = ChainRequest {
        measure_always: false,
        ..ChainRequest::new(file, mesh, edges, &methods)
    };
    request.process.solve = solve;
    let mut best = f64::INFINITY;
    let mut iterations = None;
    let base = alloc_peak::reset();
    for _ in 0..repeat {
        // The default channels leave the texture as it is.
        let t = Instant::now();
        let chain = pipeline::make_chains(&request, texture, &mut |_| {})?
            .all_or_error()?
            .pop();
        best = best.min(t.elapsed().as_secs_f64());
        iterations = chain
            .as_ref()
            .and_then(|c| c.solver.as_ref())
            .map(|s| s.iterations.clone());
        std::hint::black_box(chain);
    }
    Ok((best, alloc_peak::peak().saturating_sub(base), iterations))
}

/// Bilinear resampling of the benchmark input to `w x h` (area-averaged when shrinking by a
/// large factor would alias: the box chain of the source is used as the starting level).
fn resample(src: &Image, w: usize, h: usize) -> Image {
    let mut s = src.clone();
    let mut weights = vec![1.0; s.texels()];
    while s.width >= 2 * w && s.height >= 2 * h {
        let (n, nw) = pamip::resample::box_reduce(&s, &weights);
        s = n;
        weights = nw;
    }
    let mut out = Image::new(w, h, s.channels);
    for y in 0..h {
        for x in 0..w {
            let fx = ((x as f64 + 0.5) * s.width as f64 / w as f64 - 0.5).max(0.0);
            let fy = ((y as f64 + 0.5) * s.height as f64 / h as f64 - 0.5).max(0.0);
            let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(s.width - 1), (y0 + 1).min(s.height - 1));
            let (ax, ay) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
            for c in 0..s.channels {
                let v = |x: usize, y: usize| s.texel(x, y)[c];
                out.texel_mut(x, y)[c] = (1.0 - ay) * ((1.0 - ax) * v(x0, y0) + ax * v(x1, y0))
                    + ay * ((1.0 - ax) * v(x0, y1) + ax * v(x1, y1));
            }
        }
    }
    out
}
