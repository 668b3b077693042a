//! Chains from arrays in memory (the Python binding's numpy arrays) instead of files: the mesh
//! and level 0 are checked as the loaders check files (shapes, non-finite values, indices, the
//! texture size, the run's memory), then built by the pipeline's one stage,
//! [`pipeline::make_chains`], the same as `pamip generate`: the levels of [`mip_chain`] are the
//! stored values of the PNG (8- and 16-bit) and KTX2 (float) files `generate` writes for the same
//! mesh and texture. [`write_levels`] stores a chain given as arrays in one KTX2 or DDS file
//! through the one codec dispatch and an [`OutputPlan`].
//!
//! Arrays are row-major (C order) with their shapes beside them; an error names the argument
//! at fault (`positions`, `uvs`, `indices`, `texture`, `levels[l]`) as a file's error names the
//! file.

use std::path::Path;

use crate::chain::SolverReport;
use crate::channels::Channels;
use crate::color::ColorSpace;
use crate::edge::Edges;
use crate::encode::{CodecOptions, Sampling};
use crate::error::{Error, Result};
use crate::image::{level_count, level_size, Image};
use crate::limits::Limits;
use crate::mesh::{Mesh, Triangle};
use crate::method::Method;
use crate::pipeline::{self, ChainRequest, ProcessOptions};
use crate::texture::load::{unorm16, unorm8, TextureInfo};
use crate::texture::{BitDepth, StoredFormat, Texture};
use crate::write::{quantize_u16, quantize_u8, Encoded, FileFormat, OutputPlan};

/// What errors about the mesh name when they concern no single array (the UV limits, a mesh
/// with nothing to measure).
pub const MESH_NAME: &str = "the mesh (positions, uvs, indices)";

/// A row-major array and its shape.
#[derive(Clone, Copy, Debug)]
pub struct Array<'a, T> {
    pub data: &'a [T],
    pub shape: &'a [usize],
}

/// The samples of a texture or level as stored: 8-bit, 16-bit or float.
#[derive(Clone, Copy, Debug)]
pub enum Samples<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    F32(&'a [f32]),
}

impl Samples<'_> {
    fn len(&self) -> usize {
        match self {
            Samples::U8(s) => s.len(),
            Samples::U16(s) => s.len(),
            Samples::F32(s) => s.len(),
        }
    }

    /// The bytes the samples take.
    fn bytes(&self) -> usize {
        match self {
            Samples::U8(s) => std::mem::size_of_val(*s),
            Samples::U16(s) => std::mem::size_of_val(*s),
            Samples::F32(s) => std::mem::size_of_val(*s),
        }
    }

    fn depth(&self) -> BitDepth {
        match self {
            Samples::U8(_) => BitDepth::U8,
            Samples::U16(_) => BitDepth::U16,
            Samples::F32(_) => BitDepth::F32,
        }
    }
}

/// A texture or level: `shape` is `[height, width]` or `[height, width, channels]` (1 to 4
/// channels), the first row at the top (`v = 0`).
#[derive(Clone, Copy, Debug)]
pub struct TextureArray<'a> {
    pub samples: Samples<'a>,
    pub shape: &'a [usize],
}

/// A stored level of [`mip_chain`]: `width x height x channels` samples, row-major.
#[derive(Clone, Debug, PartialEq)]
pub enum LevelData {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: LevelData,
}

/// What [`mip_chain`] made.
#[derive(Clone, Debug)]
pub struct Chain {
    /// Level 0 first, in the texture's sample type (channels: the texture's, three for a
    /// two-channel normal map, whose Z is rebuilt).
    pub levels: Vec<Level>,
    pub color: ColorSpace,
    /// The least-squares methods' solver report.
    pub solver: Option<SolverReport>,
}

/// How [`mip_chain`] makes its chain (the options of `pamip generate` for one method).
#[derive(Clone, Copy, Debug)]
pub struct ChainOptions {
    pub method: Method,
    pub edges: Edges,
    /// Default: sRGB for 8-bit samples, linear otherwise.
    pub color: Option<ColorSpace>,
    pub channels: Channels,
    /// The solver and the gutter policy, as `pamip generate`'s `--tolerance` and `--gutter`.
    pub process: ProcessOptions,
    pub limits: Limits,
}

impl Default for ChainOptions {
    fn default() -> Self {
        ChainOptions {
            method: crate::method::DEFAULT_METHOD,
            edges: Edges::default(),
            color: None,
            channels: Channels::default(),
            process: ProcessOptions::default(),
            limits: Limits::default(),
        }
    }
}

/// The chain of `texture` over the mesh given as arrays: [`mesh`], then the texture's size,
/// the tolerance and the run's memory checked before the texture is converted, then
/// [`pipeline::make_chains`]. A method that fails is an error (the chain has one method).
pub fn mip_chain(
    positions: Array<f64>,
    uvs: Array<f64>,
    indices: Option<Array<i64>>,
    v_up: bool,
    texture: TextureArray,
    opts: &ChainOptions,
) -> Result<Chain> {
    // The caller's copies of the arrays live through the run: one budget covers them too.
    let vertices = positions.data.len() + uvs.data.len();
    let held = 8 * (vertices + indices.map_or(0, |i| i.data.len())) + texture.samples.bytes();
    let mesh = mesh(positions, uvs, indices, v_up)?;
    let info = texture_info(texture, "texture")?;
    opts.process.check()?;
    opts.channels.check()?;
    let methods = [opts.method];
    let request = ChainRequest {
        channels: opts.channels,
        process: opts.process,
        held_bytes: held as u64,
        ..ChainRequest::new(Path::new(MESH_NAME), &mesh, opts.edges, &methods)
    };
    request.check_memory(&info, &[], &opts.limits)?;
    let color = opts.color.unwrap_or(info.format.default_color());
    let srgb = color == ColorSpace::Srgb;
    let mut tex = Texture::from_stored(
        stored_image(texture, &info, "texture", srgb)?,
        info.format,
        color,
    );
    let made = pipeline::make_chains(&request, &mut tex, &mut |_| {})?;
    let chain = made
        .all_or_error()?
        .pop()
        .ok_or_else(|| Error::Internal("the pipeline built no chain".into()))?;
    let levels = chain
        .levels
        .iter()
        .map(|l| level(l, tex.format.depth))
        .collect();
    Ok(Chain {
        levels,
        color: tex.color,
        solver: chain.solver,
    })
}

/// The triangles of `positions` `(V, 3)` and `uvs` `(V, 2)`, indexed by `indices` `(T, 3)`,
/// or when there are no indices, per corner (`V = 3T`). `v_up`: the UVs have `v = 0` at the
/// bottom row (OBJ, Blender) and are flipped to the internal convention (docs/design.md section 2).
pub fn mesh(
    positions: Array<f64>,
    uvs: Array<f64>,
    indices: Option<Array<i64>>,
    v_up: bool,
) -> Result<Mesh> {
    let v = rows(positions, "positions", 3, POSITIONS)?;
    one_uv_per_position(rows(uvs, "uvs", 2, UVS)?, v)?;
    finite(positions.data, 3, "positions")?;
    finite(uvs.data, 2, "uvs")?;
    let corner = |i: usize| {
        let p = &positions.data[3 * i..3 * i + 3];
        let t = &uvs.data[2 * i..2 * i + 2];
        let tv = if v_up { 1.0 - t[1] } else { t[1] };
        (
            glam::DVec3::new(p[0], p[1], p[2]),
            glam::DVec2::new(t[0], tv),
        )
    };
    let triangle = |ids: [usize; 3]| {
        let [a, b, c] = ids.map(corner);
        Triangle {
            pos: [a.0, b.0, c.0],
            uv: [a.1, b.1, c.1],
        }
    };
    let triangles: Vec<Triangle> = match indices {
        None => {
            if v % 3 != 0 {
                return Err(Error::input(
                    "positions",
                    format!(
                        "has {v} rows, not a multiple of 3: without indices, the rows are the \
                         corners of the triangles (3T, 3); pass indices (T, 3) otherwise"
                    ),
                ));
            }
            (0..v / 3)
                .map(|t| triangle([3 * t, 3 * t + 1, 3 * t + 2]))
                .collect()
        }
        Some(ix) => {
            rows(
                ix,
                "indices",
                3,
                "(T, 3): three vertex indices per triangle",
            )?;
            if let Some((k, &i)) = ix
                .data
                .iter()
                .enumerate()
                .find(|(_, &i)| i < 0 || i as u64 >= v as u64)
            {
                return Err(index_error(k, &i.to_string(), v));
            }
            ix.data
                .chunks_exact(3)
                .map(|t| triangle([t[0] as usize, t[1] as usize, t[2] as usize]))
                .collect()
        }
    };
    Ok(Mesh { triangles })
}

/// The shapes [`mesh`] expects of `positions` and `uvs`.
const POSITIONS: &str = "(V, 3): x, y, z per vertex";
const UVS: &str = "(V, 2): u, v per vertex";

/// Refuses `n` rows of `uvs` for `v` positions.
fn one_uv_per_position(n: usize, v: usize) -> Result<()> {
    if n != v {
        return Err(Error::input(
            "uvs",
            format!("has {n} rows but positions has {v}; give one UV per position"),
        ));
    }
    Ok(())
}

/// The rows of a `(N, cols)` array with `N >= 1`.
fn rows<T>(a: Array<T>, name: &str, cols: usize, expected: &str) -> Result<usize> {
    let n = rows_of(a.shape, name, cols, expected)?;
    if a.data.len() != n * cols {
        return Err(Error::Internal(format!(
            "{name}: {} values for shape {}",
            a.data.len(),
            shape_text(a.shape)
        )));
    }
    Ok(n)
}

/// The rows of an array of `shape` `(N, cols)` with `1 <= N <=` [`MAX_ROWS`] (the shape alone:
/// checked before anything is copied).
fn rows_of(shape: &[usize], name: &str, cols: usize, expected: &str) -> Result<usize> {
    let n = match *shape {
        [n, c] if c == cols => n,
        _ => {
            return Err(Error::input(
                name,
                format!("has shape {}; expected {expected}", shape_text(shape)),
            ))
        }
    };
    if n == 0 {
        return Err(Error::input(
            name,
            format!(
                "is empty (shape {}); a mesh needs at least one triangle",
                shape_text(shape)
            ),
        ));
    }
    if n > MAX_ROWS {
        return Err(Error::Limit(format!(
            "{name}: has {n} rows; pamip takes at most {MAX_ROWS} (2^28 triangles, per corner)"
        )));
    }
    Ok(n)
}

/// The most rows of `positions`, `uvs` and `indices`: `3 x 2^28`, the corners of the most
/// triangles a mesh may have ([`crate::limits::MAX_TRIANGLES`]).
pub const MAX_ROWS: usize = 3 * crate::limits::MAX_TRIANGLES;

/// Checks the shapes of [`mip_chain`]'s arrays (the shapes alone, before anything is copied:
/// a view that claims `2^40` rows is refused without its samples being read), then the bytes
/// their copies take (`copies`: positions and UVs as `f64`, indices as `i64`, the texture as
/// stored) against the memory budget of `limits`. The errors are [`mip_chain`]'s.
pub fn check_shapes(
    positions: &[usize],
    uvs: &[usize],
    indices: Option<&[usize]>,
    texture: &[usize],
    texture_sample_bytes: usize,
    limits: &Limits,
) -> Result<()> {
    let v = rows_of(positions, "positions", 3, POSITIONS)?;
    one_uv_per_position(rows_of(uvs, "uvs", 2, UVS)?, v)?;
    let t = match indices {
        Some(ix) => rows_of(
            ix,
            "indices",
            3,
            "(T, 3): three vertex indices per triangle",
        )?,
        None => v / 3,
    };
    if t > crate::limits::MAX_TRIANGLES {
        return Err(Error::Limit(format!(
            "indices: has {t} rows; a mesh may have at most {} triangles",
            crate::limits::MAX_TRIANGLES
        )));
    }
    let (w, h, c) = texture_shape(texture, "texture")?;
    let bytes = (5 * 8 * v + 3 * 8 * indices.map_or(0, |_| t)) as u64
        + (w * h * c * texture_sample_bytes) as u64;
    check_copies("positions, uvs, indices and texture", bytes, limits)
}

/// Refuses copies of `bytes` (of the arrays `what`) past the memory budget of `limits`, before
/// they are made.
pub fn check_copies(what: &str, bytes: u64, limits: &Limits) -> Result<()> {
    let budget = limits.memory_budget();
    if bytes > budget {
        return Err(Error::Limit(format!(
            "{what}: copying them would need about {}, more than the memory budget of {} \
             ({}); give smaller arrays",
            crate::limits::format_bytes(bytes),
            crate::limits::format_bytes(budget),
            limits.budget_source("max_memory"),
        )));
    }
    Ok(())
}

/// A refused allocation of `bytes` for the array `what`, as [`Error::Limit`].
pub fn no_memory(what: &str, bytes: u64) -> Error {
    Error::Limit(format!(
        "{what}: cannot allocate the {} its copy needs; give a smaller array or free memory",
        crate::limits::format_bytes(bytes)
    ))
}

/// Refuses unsigned indices past `i64::MAX` (which [`mip_chain`]'s `i64` indices cannot hold)
/// with [`mip_chain`]'s message: row, index and the vertex count `vertices`.
pub fn check_unsigned_indices(indices: &[u64], vertices: usize) -> Result<()> {
    match indices.iter().position(|&i| i > i64::MAX as u64) {
        None => Ok(()),
        Some(k) => Err(index_error(k, &indices[k].to_string(), vertices)),
    }
}

fn index_error(k: usize, index: &str, v: usize) -> Error {
    Error::input(
        "indices",
        format!(
            "row {} refers to vertex {index}, but there are {v} vertices (0 to {})",
            k / 3,
            v.saturating_sub(1)
        ),
    )
}

fn finite(data: &[f64], cols: usize, name: &str) -> Result<()> {
    match data.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::input(
            name,
            format!(
                "row {} holds {}; coordinates must be finite",
                i / cols,
                data[i]
            ),
        )),
    }
}

/// `(3, 4)`, as numpy writes shapes.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The numpy name of a sample type.
pub fn dtype_name(depth: BitDepth) -> &'static str {
    match depth {
        BitDepth::U8 => "uint8",
        BitDepth::U16 => "uint16",
        BitDepth::F32 => "float32",
    }
}

/// What the texture's shape says, checked as an image header is: `(H, W)` or `(H, W, C)`
/// with 1 to 4 channels, not empty, within [`crate::limits::MAX_TEXTURE_SIZE`].
fn texture_info(t: TextureArray, name: &str) -> Result<TextureInfo> {
    let (w, h, c) = texture_shape(t.shape, name)?;
    if t.samples.len() != w * h * c {
        return Err(Error::Internal(format!(
            "{name}: {} samples for shape {}",
            t.samples.len(),
            shape_text(t.shape)
        )));
    }
    Ok(TextureInfo {
        width: w,
        height: h,
        format: StoredFormat {
            depth: t.samples.depth(),
            channels: c,
        },
        encoded_bytes: 0,
    })
}

/// `(width, height, channels)` of a texture or level of `shape` (the shape alone): `(H, W)` or
/// `(H, W, C)` with 1 to 4 channels, not empty, within [`crate::limits::MAX_TEXTURE_SIZE`].
pub fn texture_shape(shape: &[usize], name: &str) -> Result<(usize, usize, usize)> {
    let (h, w, c) = match *shape {
        [h, w] => (h, w, 1),
        [h, w, c] if (1..=4).contains(&c) => (h, w, c),
        _ => {
            return Err(Error::input(
                name,
                format!(
                    "has shape {}; expected (H, W) or (H, W, C) with 1 to 4 channels",
                    shape_text(shape)
                ),
            ))
        }
    };
    if w == 0 || h == 0 {
        return Err(Error::input(
            name,
            format!("the image is empty ({w} x {h} texels)"),
        ));
    }
    crate::limits::check_texture_size(name, w, h)?;
    Ok((w, h, c))
}

/// The stored values of `t` as the loaders read an image (`x / 255`, `x / 65535`, float as
/// is); float samples must be finite.
fn stored_image(t: TextureArray, info: &TextureInfo, name: &str, srgb: bool) -> Result<Image> {
    let data: Vec<f32> = match t.samples {
        Samples::U8(s) => s.iter().copied().map(unorm8).collect(),
        Samples::U16(s) => s.iter().copied().map(unorm16).collect(),
        Samples::F32(s) => {
            let c = info.format.channels;
            crate::limits::check_float_samples(Path::new(name), s, info.width, c, srgb)?;
            s.to_vec()
        }
    };
    Ok(Image {
        width: info.width,
        height: info.height,
        channels: info.format.channels,
        data,
    })
}

/// A stored level in the sample type of `depth`: rounded as the PNG writer rounds.
fn level(stored: &Image, depth: BitDepth) -> Level {
    let data = match depth {
        BitDepth::U8 => LevelData::U8(stored.data.iter().map(|&x| quantize_u8(x)).collect()),
        BitDepth::U16 => LevelData::U16(stored.data.iter().map(|&x| quantize_u16(x)).collect()),
        BitDepth::F32 => LevelData::F32(stored.data.clone()),
    };
    Level {
        width: stored.width,
        height: stored.height,
        channels: stored.channels,
        data,
    }
}

/// How [`write_levels`] stores a chain.
#[derive(Clone, Copy, Debug)]
pub struct WriteOptions {
    /// [`FileFormat::Ktx2`] or [`FileFormat::Dds`].
    pub file: FileFormat,
    /// The codec (`None`: the container's default, uncompressed KTX2, BC7 DDS) and the
    /// encoders' settings.
    pub codec: CodecOptions,
    /// Default: sRGB for 8-bit samples, linear otherwise.
    pub color: Option<ColorSpace>,
    /// BC5 for the BC codec (a normal map's X and Y).
    pub normal_map: bool,
}

/// Writes `levels` (level 0 first, every level of the size the GPU rule gives, one sample type
/// and channel count) to `path` as one KTX2 or DDS file, atomically; everything
/// [`check_write`] checks is checked before any sample is read. Returns what was written.
pub fn write_levels(levels: &[TextureArray], path: &Path, opts: &WriteOptions) -> Result<Encoded> {
    let shapes: Vec<(&[usize], BitDepth)> = levels
        .iter()
        .map(|t| (t.shape, t.samples.depth()))
        .collect();
    let (info, plan) = checked_write(&shapes, path, opts)?;
    let format = info.format;
    let color = opts.color.unwrap_or(format.default_color());
    let mut stored = Vec::with_capacity(levels.len());
    for (l, t) in levels.iter().enumerate() {
        let name = format!("levels[{l}]");
        let li = texture_info(*t, &name)?;
        stored.push(stored_image(*t, &li, &name, color == ColorSpace::Srgb)?);
    }
    let sampling = Sampling::Stored {
        normal_map: opts.normal_map,
    };
    let encoded =
        crate::write::encode_chain(&stored, format, color, opts.file, &opts.codec, sampling)?;
    plan.stage(path, &encoded.bytes)?;
    plan.commit()?;
    Ok(encoded)
}

/// What [`write_levels`] checks before it reads a sample, from the levels' shapes and sample
/// types alone (so that a binding checks them before it copies anything): one level at least
/// and at most the chain's, each of the GPU rule's size and level 0's type and channels, two
/// channels or more for a normal map, the codec settings, the codec with the container, and
/// `path` (not a directory, FIFO, socket or block device).
pub fn check_write(
    levels: &[(&[usize], BitDepth)],
    path: &Path,
    opts: &WriteOptions,
) -> Result<()> {
    checked_write(levels, path, opts).map(|_| ())
}

fn checked_write(
    levels: &[(&[usize], BitDepth)],
    path: &Path,
    opts: &WriteOptions,
) -> Result<(TextureInfo, OutputPlan)> {
    let &(first, depth) = levels.first().ok_or_else(|| {
        Error::input("levels", "is empty; give the chain's levels, level 0 first")
    })?;
    let (w, h, channels) = texture_shape(first, "levels[0]")?;
    let format = StoredFormat { depth, channels };
    let full = level_count(w, h);
    if levels.len() > full {
        return Err(Error::input(
            "levels",
            format!(
                "has {} levels, but a {w} x {h} chain has at most {full}",
                levels.len()
            ),
        ));
    }
    for (l, &(shape, d)) in levels.iter().enumerate() {
        let name = format!("levels[{l}]");
        let (lw, lh, lc) = texture_shape(shape, &name)?;
        if d != format.depth || lc != format.channels {
            return Err(Error::input(
                &name,
                format!(
                    "is {} with {} channel(s), but level 0 is {} with {}; every level must have \
                     level 0's sample type and channels",
                    dtype_name(d),
                    lc,
                    dtype_name(format.depth),
                    format.channels
                ),
            ));
        }
        let (wl, hl) = level_size(w, h, l);
        if (lw, lh) != (wl, hl) {
            return Err(Error::input(
                &name,
                format!(
                    "is {lw} x {lh} (width x height), but level {l} of a {w} x {h} chain is {wl} \
                     x {hl}"
                ),
            ));
        }
    }
    if opts.normal_map && format.channels < 2 {
        // As `mip_chain` (`Channels::before`) refuses it.
        return Err(Error::Usage(
            "a normal map needs two (X, Y) or more channels; this texture has one".into(),
        ));
    }
    if opts.file == FileFormat::Png {
        return Err(Error::Usage(
            "a PNG holds one level; write a chain as KTX2 or DDS".into(),
        ));
    }
    opts.codec.check(opts.file == FileFormat::Dds)?;
    let plan = OutputPlan::new().with_hint("choose another path");
    plan.output(path)?;
    Ok((
        TextureInfo {
            width: w,
            height: h,
            format,
            encoded_bytes: 0,
        },
        plan,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;
    use crate::pipeline::{InputOptions, Job, OutputOptions};

    fn opts(method: Method) -> ChainOptions {
        ChainOptions {
            method,
            edges: Edges::both(EdgeMode::Repeat),
            ..ChainOptions::default()
        }
    }

    /// The demo mesh as per-corner arrays, with OBJ's `v` (bottom row 0).
    fn corners(mesh: &Mesh) -> (Vec<f64>, Vec<f64>) {
        let mut p = Vec::new();
        let mut t = Vec::new();
        for tri in &mesh.triangles {
            for k in 0..3 {
                p.extend(tri.pos[k].to_array());
                t.extend([tri.uv[k].x, 1.0 - tri.uv[k].y]);
            }
        }
        (p, t)
    }

    /// The arrays path gives the stored levels that `generate` writes as PNG for the same
    /// files: it is the same pipeline.
    #[test]
    fn arrays_match_the_file_pipeline() {
        let dir = tempfile::tempdir().unwrap();
        let ex = crate::demo::example(48);
        crate::demo::write_example(&ex, dir.path()).unwrap();
        let methods = [Method::Box, Method::PamBox, Method::PamBilinearConstrained];
        let job = Job {
            input: InputOptions {
                mesh: dir.path().join("demo.obj"),
                ..Default::default()
            },
            methods: methods.to_vec(),
            output: OutputOptions {
                out: dir.path().join("out"),
                formats: vec![FileFormat::Png],
            },
            ..Job::default()
        };
        pipeline::run(&job, &mut |_| {}).unwrap();
        let png = crate::texture::load::load_texture_file(
            &dir.path().join("demo_texture.png"),
            Some(ColorSpace::Linear),
        )
        .unwrap();
        let bytes: Vec<u8> = png.image.data.iter().map(|&x| quantize_u8(x)).collect();
        let (p, t) = corners(&ex.mesh);
        let n = p.len() / 3;
        for m in methods {
            let chain = mip_chain(
                Array {
                    data: &p,
                    shape: &[n, 3],
                },
                Array {
                    data: &t,
                    shape: &[n, 2],
                },
                None,
                true,
                TextureArray {
                    samples: Samples::U8(&bytes),
                    shape: &[48, 48, 3],
                },
                &opts(m),
            )
            .unwrap();
            assert_eq!(chain.levels.len(), 6);
            for (l, level) in chain.levels.iter().enumerate() {
                let file = dir.path().join(format!("out/demo_texture.{m}.mip{l}.png"));
                let want = crate::texture::load::load_texture_file(&file, Some(ColorSpace::Linear))
                    .unwrap();
                let want: Vec<u8> = want.image.data.iter().map(|&x| quantize_u8(x)).collect();
                assert_eq!(level.data, LevelData::U8(want), "{m} level {l}");
            }
        }
    }

    /// The run's memory check counts the caller's copies of the arrays: a budget that covers
    /// the chain's own estimate but not the copies as well is refused.
    #[test]
    fn the_budget_counts_the_arrays_copies() {
        let ex = crate::demo::example(32);
        let (p, t) = corners(&ex.mesh);
        let bytes = vec![100u8; 32 * 32 * 3];
        let pos = Array {
            data: &p,
            shape: &[p.len() / 3, 3],
        };
        let uvs = Array {
            data: &t,
            shape: &[t.len() / 2, 2],
        };
        let tex = TextureArray {
            samples: Samples::U8(&bytes),
            shape: &[32, 32, 3],
        };
        let o = opts(Method::PamBox);
        let methods = [o.method];
        let mesh = mesh(pos, uvs, None, false).unwrap();
        let info = texture_info(tex, "texture").unwrap();
        let request = ChainRequest::new(Path::new(MESH_NAME), &mesh, o.edges, &methods);
        let own = request.estimate_memory(&info, &[]).unwrap().0.bytes;
        let held = (8 * (p.len() + t.len()) + bytes.len()) as u64;
        let run = |max: u64| {
            let limits = Limits {
                max_memory: Some(max),
            };
            mip_chain(pos, uvs, None, false, tex, &ChainOptions { limits, ..o })
        };
        assert!(matches!(run(own + held - 1), Err(Error::Limit(_))));
        assert!(run(own + held).is_ok());
    }

    #[test]
    fn bad_arrays_name_the_argument() {
        let p = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let t = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0];
        let tex = [0u8; 16];
        let texture = TextureArray {
            samples: Samples::U8(&tex),
            shape: &[4, 4],
        };
        let run = |p: Array<f64>, t: Array<f64>, ix: Option<Array<i64>>, tex: TextureArray| {
            mip_chain(p, t, ix, false, tex, &opts(Method::Box))
                .unwrap_err()
                .to_string()
        };
        let good_p = Array {
            data: &p,
            shape: &[3, 3],
        };
        let good_t = Array {
            data: &t,
            shape: &[3, 2],
        };
        assert_eq!(
            run(
                Array {
                    data: &p,
                    shape: &[9]
                },
                good_t,
                None,
                texture
            ),
            "positions: has shape (9,); expected (V, 3): x, y, z per vertex"
        );
        let nan = [f64::NAN, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert_eq!(
            run(
                Array {
                    data: &nan,
                    shape: &[3, 3]
                },
                good_t,
                None,
                texture
            ),
            "positions: row 0 holds NaN; coordinates must be finite"
        );
        let ix = [0i64, 1, 3];
        assert_eq!(
            run(
                good_p,
                good_t,
                Some(Array {
                    data: &ix,
                    shape: &[1, 3]
                }),
                texture
            ),
            "indices: row 0 refers to vertex 3, but there are 3 vertices (0 to 2)"
        );
        let empty = TextureArray {
            samples: Samples::U8(&[]),
            shape: &[0, 4, 3],
        };
        assert_eq!(
            run(good_p, good_t, None, empty),
            "texture: the image is empty (4 x 0 texels)"
        );
        let f = [0.0, f32::INFINITY, 0.0, 0.0];
        let inf = TextureArray {
            samples: Samples::F32(&f),
            shape: &[2, 2],
        };
        assert_eq!(
            run(good_p, good_t, None, inf),
            "texture: the sample at row 0, column 1, channel 0 is inf; float textures must be finite"
        );
    }
}
