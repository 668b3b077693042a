//! The limits of pamip, and the memory a run needs, estimated before the work starts.
//!
//! | limit | value | past it |
//! | --- | --- | --- |
//! | texture width and height | [`MAX_TEXTURE_SIZE`] | the texture's loader errors, before decoding |
//! | render width and height (`eval`, `render`) | [`MAX_RENDER_SIZE`] | [`Error::Limit`] naming the option, before rendering |
//! | size of one input file | [`crate::input::MAX_INPUT_BYTES`] | the loader errors, before reading |
//! | input files | regular files only | devices, FIFOs and directories are refused unread |
//! | UV coordinates | `+-`[`MAX_UV`] | [`Error::Limit`] before the measurement |
//! | cells a measurement visits | [`max_cell_visits`] | [`Error::Limit`] before the measurement |
//! | memory of a run | [`Limits::max_memory`], default: physical memory | [`Error::Limit`] before decoding the texture |
//! | views, distances, truth samples, benchmark repeats | [`MAX_VIEWS`], [`MAX_DISTANCES`], [`MAX_SAMPLES`], [`MAX_REPEAT`] | error naming the option, before anything is loaded |
//! | float samples | finite, at most [`MAX_FLOAT_SAMPLE`] in magnitude | [`Error::Input`] naming the file (or array) and the value |
//! | array arguments (the Python package) | the sizes above, and their copies within the memory budget | [`Error::Limit`] before anything is copied |
//!
//! The glTF loader has its own caps on node instances, triangles and view-less accessors
//! (`mesh::gltf`).

use std::path::Path;

use pamip_core::error::{Error, Result};
use pamip_core::image::{level_count, level_size};
use pamip_core::method::Method;
use pamip_core::texture::BitDepth;

use crate::write::FileFormat;

pub use pamip_core::measure::{max_cell_visits, MeasurePlan, MAX_UV};

/// The largest texture side, read, generated or resampled: 16384.
pub const MAX_TEXTURE_SIZE: usize = 16384;

/// What a run may use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// The most memory (bytes) the run may need by [`estimate_memory`]; `None`: the machine's
    /// physical memory ([`physical_memory`]), or no limit where that is unknown.
    pub max_memory: Option<u64>,
}

impl Limits {
    /// The memory budget in bytes (`u64::MAX` when there is none).
    pub fn memory_budget(&self) -> u64 {
        self.max_memory.or_else(physical_memory).unwrap_or(u64::MAX)
    }

    /// Where [`Limits::memory_budget`] comes from, for a message that something is over it:
    /// `option` (`--max-memory`, the bindings' `max_memory`) when it was given, else the
    /// default and how to raise it.
    pub fn budget_source(&self, option: &str) -> String {
        match self.max_memory {
            Some(_) => option.to_string(),
            None => format!("the default: this machine's physical memory; raise it with {option}"),
        }
    }

    /// Refuses a run estimated at `bytes` over [`Limits::memory_budget`], before anything
    /// large is allocated, with the [`Error::Limit`] of every command: `this run would need
    /// about B of memory (<what>), more than the budget of M (<source>); <advice>`. Returns the
    /// budget.
    pub fn check_run(
        &self,
        bytes: u64,
        what: impl FnOnce() -> String,
        advice: &str,
    ) -> Result<u64> {
        let budget = self.memory_budget();
        if bytes > budget {
            return Err(Error::Limit(format!(
                "this run would need about {} of memory ({}), more than the budget of {} ({}); \
                 {advice}",
                format_bytes(bytes),
                what(),
                format_bytes(budget),
                self.budget_source("--max-memory"),
            )));
        }
        Ok(budget)
    }
}

/// Refuses a texture or image size (`what`: the option or file it comes from) with a side of
/// zero or beyond [`MAX_TEXTURE_SIZE`], before anything of that size is allocated: the one
/// size cap of every command (textures read, generated and resampled; renders).
pub fn check_texture_size(what: &str, width: usize, height: usize) -> Result<()> {
    check_size(what, width, height, MAX_TEXTURE_SIZE)
}

/// The largest side of a render (`eval`, `render`): a rendered pixel holds far more than a
/// texel (its hit, colour, level of detail and truth samples).
pub const MAX_RENDER_SIZE: usize = 8192;

/// [`check_texture_size`] for a render's size (`what`: the option), capped at
/// [`MAX_RENDER_SIZE`].
pub fn check_render_size(what: &str, width: usize, height: usize) -> Result<()> {
    check_size(what, width, height, MAX_RENDER_SIZE)
}

fn check_size(what: &str, width: usize, height: usize, max: usize) -> Result<()> {
    if width == 0 || height == 0 || width > max || height > max {
        return Err(Error::Limit(format!(
            "{what}: {width} x {height} is out of range; sizes go from 1 to {max}"
        )));
    }
    Ok(())
}

/// The most triangles of a mesh: a glTF file's (`mesh::gltf`), or arrays' (`arrays`).
pub const MAX_TRIANGLES: usize = 1 << 28;

/// The most view directions of an evaluation (`eval --views`, `render --view`): each view adds
/// `distances x (1 + methods)` renders and a plot.
pub const MAX_VIEWS: usize = 256;

/// The most distances per view of an evaluation (`eval --distances`): each doubles the last,
/// so 24 reach 2^23 times the fit distance, far past a one-pixel mesh.
pub const MAX_DISTANCES: usize = 24;

/// The most truth samples per pixel axis (`--samples S`: `S x S` per pixel).
pub const MAX_SAMPLES: usize = 64;

/// The most runs per cell of `pamip bench` (`--repeat`).
pub const MAX_REPEAT: usize = 1000;

/// The largest magnitude of a float texture's working value (linear light: an sRGB float
/// sample is decoded first), `2^60`, for images read and arrays given. Every method computes
/// at most a few sums and products of working values and weights; below this bound all of
/// them, and the sRGB encoding of the results, stay finite in `f32` (`2^120` for a product of
/// two), far above any radiance or data value. A sample beyond it, or one that is not finite,
/// is refused by [`check_float_samples`].
pub const MAX_FLOAT_SAMPLE: f32 = 1_152_921_504_606_846_976.0;

/// Refuses float samples (`data`, `channels` per texel, `width` texels per row, stored values
/// of the file or array `what`) that are not finite or whose working value is past
/// [`MAX_FLOAT_SAMPLE`] (`srgb`: decoded from sRGB, alpha excepted): [`Error::Input`] naming
/// `what`, the texel and the value.
pub fn check_float_samples(
    what: &Path,
    data: &[f32],
    width: usize,
    channels: usize,
    srgb: bool,
) -> Result<()> {
    let channels = channels.max(1);
    let alpha = channels == 2 || channels == 4;
    let bad = data.iter().enumerate().find(|&(i, &x)| {
        let colour = !(alpha && i % channels == channels - 1);
        let w = if srgb && colour {
            crate::color::srgb_to_linear(x)
        } else {
            x
        };
        !w.is_finite() || w.abs() > MAX_FLOAT_SAMPLE
    });
    let Some((i, &x)) = bad else { return Ok(()) };
    let (texel, channel) = (i / channels, i % channels);
    let at = format!(
        "the sample at row {}, column {}, channel {channel}",
        texel / width.max(1),
        texel % width.max(1)
    );
    let message = if !x.is_finite() {
        format!("{at} is {x}; float textures must be finite")
    } else if srgb && x.abs() <= MAX_FLOAT_SAMPLE {
        format!(
            "{at} is {x}, {} in linear light once decoded from sRGB; float samples may be at \
             most 2^60 ({MAX_FLOAT_SAMPLE:e}) in magnitude (use --color linear, or scale the \
             texture)",
            crate::color::srgb_to_linear(x)
        )
    } else {
        format!(
            "{at} is {x:e}; float samples may be at most 2^60 ({MAX_FLOAT_SAMPLE:e}) in \
             magnitude (scale the texture)"
        )
    };
    Err(Error::input(what, message))
}

/// Refuses a count option (`what`: its name, as `--views`) outside `1..=max`: zero is a usage
/// error, past `max` a limit.
pub fn check_count(what: &str, n: usize, max: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::Usage(format!("{what} must be at least 1")));
    }
    if n > max {
        return Err(Error::Limit(format!(
            "{what} {n} is out of range; it goes from 1 to {max}"
        )));
    }
    Ok(())
}

/// The machine's physical memory (Linux: `MemTotal` of `/proc/meminfo`), if known.
pub fn physical_memory() -> Option<u64> {
    meminfo("MemTotal")
}

/// The memory available now (Linux: `MemAvailable` of `/proc/meminfo`), if known.
pub fn available_memory() -> Option<u64> {
    meminfo("MemAvailable")
}

/// One `/proc/meminfo` entry, in bytes.
fn meminfo(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text
        .lines()
        .find(|l| l.strip_prefix(key).is_some_and(|r| r.starts_with(':')))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Parses a size: a number with an optional unit, `B`, `K`/`KiB`, `M`/`MiB`, `G`/`GiB`,
/// `T`/`TiB` (powers of 1024) or `kB`, `MB`, `GB`, `TB` (powers of 1000); case-insensitive,
/// space allowed: `4GiB`, `512M`, `1.5 GB`, `1000000`.
pub fn parse_size(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let bad = || {
        format!("invalid size '{s}' (expected a number and a unit, such as 4GiB, 512MiB or 2GB)")
    };
    let value: f64 = num.parse().map_err(|_| bad())?;
    let scale: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kib" => 1024.0,
        "m" | "mib" => 1024f64.powi(2),
        "g" | "gib" => 1024f64.powi(3),
        "t" | "tib" => 1024f64.powi(4),
        "kb" => 1e3,
        "mb" => 1e6,
        "gb" => 1e9,
        "tb" => 1e12,
        _ => return Err(bad()),
    };
    let bytes = value * scale;
    if !bytes.is_finite() || bytes < 1.0 || bytes >= u64::MAX as f64 {
        return Err(format!("size '{s}' is out of range"));
    }
    Ok(bytes as u64)
}

/// `1536` -> `1.5 KiB`, with three significant figures.
pub fn format_bytes(b: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} B")
    } else if v >= 100.0 {
        format!("{v:.0} {}", units[u])
    } else if v >= 10.0 {
        format!("{v:.1} {}", units[u])
    } else {
        format!("{v:.2} {}", units[u])
    }
}

/// What a run is made of, as far as memory goes (known once the mesh has loaded and the
/// texture's header has been read).
#[derive(Clone, Debug)]
pub struct RunShape<'a> {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub depth: BitDepth,
    /// Bytes of the encoded texture held while it is decoded (the file, or the embedded image).
    pub encoded_bytes: u64,
    pub triangles: usize,
    pub methods: &'a [Method],
    pub formats: &'a [FileFormat],
    /// The measurement's plan, when some method uses the surface.
    pub measure: Option<MeasurePlan>,
    /// Threads of the parallel stages (each may hold scratch and an encoder's buffers).
    pub threads: usize,
}

/// The peak memory of a run and of each of its stages, in bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MemoryEstimate {
    /// What the run needs: `heap`, plus an eighth for the allocator's own overhead, plus
    /// [`PROCESS_BYTES`] for the program, its libraries and thread stacks.
    pub bytes: u64,
    /// The largest of the stages: the peak of the heap.
    pub heap: u64,
    /// Decoding the texture: the encoded bytes, the decoded image and its working copy.
    pub load: u64,
    /// Measuring the surface.
    pub measure: u64,
    /// Building the chains: every chain built so far, plus the largest method's working set.
    pub methods: u64,
    /// The own gutter (docs/design.md section 3): every chain, `box`'s chain, level 0 in the
    /// stored encoding, the texel areas and the regions' labels; 0 without a surface method.
    pub gutter: u64,
    /// Writing: every chain, its stored copy and the encoders' buffers.
    pub write: u64,
}

/// Bytes of one `f32` sample.
const F32: u64 = 4;

/// Memory of the process beside its heap: code, libraries, thread stacks.
pub const PROCESS_BYTES: u64 = 32 << 20;

/// Estimates the peak memory of a run (see `README.md`, "Limits and errors", for the formula).
/// It is an upper bound for the methods and sizes the tests calibrate it on, within a factor
/// of about two.
pub fn estimate_memory(s: &RunShape) -> MemoryEstimate {
    let (w, h, c) = (s.width as u64, s.height as u64, s.channels as u64);
    let n = w * h;
    let levels = level_count(s.width, s.height);
    let chain_texels: u64 = (0..levels)
        .map(|l| {
            let (a, b) = level_size(s.width, s.height, l);
            (a * b) as u64
        })
        .sum();
    let chain = chain_texels * c * F32;
    let stored_sample = match s.depth {
        BitDepth::U8 => 1,
        BitDepth::U16 => 2,
        BitDepth::F32 => 4,
    };
    let mesh = s.triangles as u64 * std::mem::size_of::<pamip_core::mesh::Triangle>() as u64;
    let texture = n * c * F32;
    let threads = s.threads.max(1) as u64;

    let load = mesh + s.encoded_bytes + n * c * stored_sample + texture;
    // A float texture may keep its stored level 0 beside the working one (sRGB: see
    // `Texture::stored_level0`).
    let kept_level0 = if s.depth == BitDepth::F32 { texture } else { 0 };
    let base = mesh + texture + kept_level0;
    let measure_held = s.measure.map_or(0, |p| p.storage_bytes());
    let measure = base + s.measure.map_or(0, |p| p.working_bytes(s.threads));

    let mut methods: Vec<Method> = s.methods.to_vec();
    methods.sort();
    methods.dedup();
    // The surface methods' chains also flag the texels their gutter filling set (a byte per
    // texel of the chain).
    let surface = methods.iter().filter(|m| m.uses_surface()).count() as u64;
    let chains = methods.len() as u64 * chain + surface * chain_texels;
    // pam-render measures the surface a second time, with its view weights, and holds that
    // measure through its assembly.
    let second_measure = s.measure.map_or(0, |p| p.working_bytes(s.threads));
    let largest = methods
        .iter()
        .map(|&m| {
            let again = if m == Method::PamRender {
                second_measure
            } else {
                0
            };
            method_bytes(m, s.width, s.height, s.channels) + again
        })
        .max()
        .unwrap_or(0);
    let built = base + measure_held + chains;
    let methods_peak = built + largest;
    // The own gutter beside them: box's chain and its flags per level, level 0 stored, the
    // areas (f64), the labels (u32) and the seam flags.
    let gutter = match surface {
        0 => 0,
        _ => built + chain + chain_texels + n * c * F32 + 13 * n,
    };

    // Encoders: one file per thread at a time, raw samples plus the encoded output.
    // PNG: one level per file, 8 or 16 bits. The other formats (KTX2, DDS): the whole chain in
    // one file, RGBA whatever the channels, at most 4 bytes a sample.
    let out_sample = |f: FileFormat| match (f, s.depth) {
        (_, BitDepth::U8) => 1,
        (FileFormat::Png, _) | (_, BitDepth::U16) => 2,
        _ => 4,
    };
    let file = s
        .formats
        .iter()
        .map(|&f| match f {
            FileFormat::Png => 2 * n * c * out_sample(f) + (1 << 16),
            _ => 2 * chain_texels * 4 * out_sample(f) + (1 << 12),
        })
        .max()
        .unwrap_or(0);
    let write = built + chains + threads.min(files(s, levels)) * file;

    let heap = load.max(measure).max(methods_peak).max(gutter).max(write);
    MemoryEstimate {
        bytes: heap + heap / 8 + PROCESS_BYTES,
        heap,
        load,
        measure,
        methods: methods_peak,
        gutter,
        write,
    }
}

/// What the renders of an evaluation (`eval`, `render`) are made of, as far as memory goes.
#[derive(Clone, Copy, Debug)]
pub struct RenderShape {
    /// Width and height of a render, pixels.
    pub size: usize,
    /// The texture's channels (a render holds at most four).
    pub channels: usize,
    /// Truth samples per pixel axis.
    pub samples: usize,
    pub triangles: usize,
    /// Chains rendered at each view and distance.
    pub methods: usize,
    /// Whether each method's render is kept for an image strip.
    pub strips: bool,
    /// Truth renders kept for later views that share the camera (the plane's anisotropic
    /// views): at most the distances.
    pub kept_truths: usize,
    /// Rows of the results (views x distances x methods).
    pub rows: usize,
    pub threads: usize,
}

/// The peak heap of the rendering stage of an evaluation beyond its chains (software
/// renderer): the frame (its covered pixels, the triangles' maps and row bins), one truth and
/// one test render with their display values, each thread's truth samples of a row, the
/// renders and the strip of an image view, the truths kept for views sharing a camera, the
/// results and one RGBA image of the size. Calibrated against the counting allocator
/// (`tests/limits.rs`).
pub fn estimate_render_memory(s: &RenderShape) -> u64 {
    let px = (s.size as u64).pow(2);
    let size = s.size as u64;
    let c = s.channels.clamp(1, 4) as u64;
    let t = s.triangles as u64;
    let m = s.methods.max(1) as u64;
    // A render: colour, mask, level of detail; its display values.
    let render = px * (4 * c + 1 + 4);
    let display = px * 4 * c;
    // The frame: a hit per covered pixel (built row by row, then joined), the mask; per
    // triangle its UV map and screen polygon; its row bins (a triangle in every row its
    // bounding box touches: at most the rows, on average far fewer).
    let bins = 4 * t * size.min(1 + 64 * size / (t as f64).sqrt().max(1.0) as u64);
    let frame = px * (2 * 56 + 1) + t * 320 + 24 * size + bins;
    // The truth: each thread rasterises one row of S x S samples (ids and depths).
    let samples = (s.samples as u64).pow(2);
    let truth = render + display + 16 * px + s.threads.max(1) as u64 * size * samples * 12;
    let test = render + display + 20 * px;
    let strips = if s.strips {
        // Every method's render and display values, the strip (two rows of tiles, RGB f32),
        // its pixel errors, its 8-bit copy and the PNG.
        m * (render + display) + (m + 1) * px * (2 * 12 + 2 * 3 + 2 * 4) + m * px * 4
    } else {
        0
    };
    let kept = s.kept_truths as u64 * (render + display);
    let image = px * (16 + 8);
    frame + truth + test + strips + kept + 256 * s.rows as u64 + image
}

/// [`estimate_memory`] of the chains of an evaluation (no files: `run.formats` is ignored),
/// with its last stage the renders: the chains and their stored copies held while
/// [`estimate_render_memory`] renders them.
pub fn estimate_eval_memory(run: &RunShape, render: &RenderShape) -> MemoryEstimate {
    let e = estimate_memory(&RunShape {
        formats: &[],
        ..run.clone()
    });
    let write = e.write + estimate_render_memory(render);
    let heap = e.load.max(e.measure).max(e.methods).max(write);
    MemoryEstimate {
        bytes: heap + heap / 8 + PROCESS_BYTES,
        heap,
        write,
        ..e
    }
}

fn files(s: &RunShape, levels: usize) -> u64 {
    let per_method: u64 = s
        .formats
        .iter()
        .map(|f| match f {
            FileFormat::Png => levels as u64,
            _ => 1,
        })
        .sum();
    (per_method * s.methods.len() as u64).max(1)
}

/// The working set of one method beyond its finished chain and the surface measure: the
/// temporaries it holds at its peak, from the method's row of the table
/// ([`crate::method::MethodInfo::memory`]). Calibrated against the counting allocator
/// (`tests/limits.rs`).
pub fn method_bytes(m: Method, w: usize, h: usize, channels: usize) -> u64 {
    (m.info().memory)(w, h, channels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("4GiB"), Ok(4 << 30));
        assert_eq!(parse_size("4 gib"), Ok(4 << 30));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("1.5GB"), Ok(1_500_000_000));
        assert_eq!(parse_size("1000"), Ok(1000));
        assert_eq!(parse_size("2kB"), Ok(2000));
        assert_eq!(parse_size("1T"), Ok(1 << 40));
        for bad in [
            "",
            "GiB",
            "4 parsecs",
            "-1G",
            "0",
            "1e3",
            "1.2.3G",
            "99999999999T",
        ] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn bytes_format() {
        assert_eq!(format_bytes(12), "12 B");
        assert_eq!(format_bytes(1536), "1.50 KiB");
        assert_eq!(format_bytes(4 << 30), "4.00 GiB");
        assert_eq!(format_bytes(300 << 20), "300 MiB");
    }

    #[test]
    fn estimate_grows_with_the_texture_and_the_methods() {
        let shape = |w: usize, methods: &'static [Method]| RunShape {
            width: w,
            height: w,
            channels: 4,
            depth: BitDepth::U8,
            encoded_bytes: 0,
            triangles: 2,
            methods,
            formats: &[FileFormat::Png, FileFormat::Ktx2],
            measure: None,
            threads: 2,
        };
        let a = estimate_memory(&shape(256, &[Method::Box])).heap;
        let b = estimate_memory(&shape(512, &[Method::Box])).heap;
        let c = estimate_memory(&shape(512, &[Method::Box, Method::Tent])).heap;
        assert!(b > 3 * a && c > b, "{a} {b} {c}");
        // The largest texture with every method needs far more than a small machine has.
        let big = estimate_memory(&shape(MAX_TEXTURE_SIZE, &Method::ALL)).bytes;
        assert!(big > 64 << 30, "{big}");
    }
}
