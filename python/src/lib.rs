//! The native module `pamip._pamip` of the Python package: numpy arrays and keyword arguments
//! in, the library's functions called, numpy arrays and report dicts out. Nothing is computed
//! here: [`pamip_io::arrays`] checks the arrays and builds through the pipeline's one stage,
//! and every other function is the library function the CLI calls.
//!
//! Every call runs in a worker thread with the GIL released; the calling thread waits for it,
//! polling Python's signal handlers every 50 ms, and on Ctrl-C (or any exception a signal
//! handler raises) cancels the run through its [`Cancel`] token, waits for it to stop (the
//! solvers check the token at every iteration) and raises the exception.

use std::path::PathBuf;
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString, PyTuple, PyType};

use pamip_io::arrays::{self, Array, LevelData, Samples, TextureArray};
use pamip_io::cancel::{Cancel, CancelSource};
use pamip_io::channels::{AlphaMode, Channels};
use pamip_io::encode::{Codec, CodecOptions, CodecSettings};
use pamip_io::gutter::{Gutter, GutterFill};
use pamip_io::limits::Limits;
use pamip_io::method::{Method, DEFAULT_METHOD};
use pamip_io::pipeline::{self, InputOptions, Job, OutputOptions, ProcessOptions};
use pamip_io::write::FileFormat;
use pamip_io::{ColorSpace, EdgeMode, Edges, Error};

// ---------------------------------------------------------------------------------------------
// Errors and the worker thread

/// `e` as the exception of its class, defined in `pamip/__init__.py` (`InputError`, ...);
/// a cancelled run is `KeyboardInterrupt`.
fn py_error(py: Python<'_>, e: Error) -> PyErr {
    let class = match &e {
        Error::Input { .. } => "InputError",
        Error::Output { .. } => "OutputError",
        Error::Usage(_) => "UsageError",
        Error::Limit(_) => "LimitError",
        Error::Encode { .. } | Error::Internal(_) => "Error",
        Error::Cancelled => return PyKeyboardInterrupt::new_err(e.to_string()),
    };
    raise(py, class, e.to_string())
}

/// An exception of the class `pamip.<class>` with `message`.
fn raise(py: Python<'_>, class: &str, message: String) -> PyErr {
    let class = py
        .import("pamip")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
    match class {
        Ok(c) => PyErr::from_type(c, message),
        Err(e) => e,
    }
}

fn usage(py: Python<'_>, message: String) -> PyErr {
    py_error(py, Error::Usage(message))
}

fn input(py: Python<'_>, name: &str, message: String) -> PyErr {
    py_error(py, Error::input(name, message))
}

/// Runs `work` on a worker thread with the GIL released; see the module docs.
fn run<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Cancel) -> pamip_io::Result<T> + Send,
) -> PyResult<T> {
    let source = CancelSource::new();
    let token = source.token();
    let done = (Mutex::new(false), Condvar::new());
    let finished = |wait: Option<Duration>| {
        let g = done.0.lock().unwrap_or_else(|p| p.into_inner());
        let g = match wait {
            Some(d) => done.1.wait_timeout_while(g, d, |d| !*d).map(|r| r.0).ok(),
            None => done.1.wait_while(g, |d| !*d).ok(),
        };
        g.is_none_or(|g| *g)
    };
    /// Tells the waiting thread that the worker has stopped, even by a panic.
    struct Done<'a>(&'a (Mutex<bool>, Condvar));
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            *self.0 .0.lock().unwrap_or_else(|p| p.into_inner()) = true;
            self.0 .1.notify_all();
        }
    }
    let (result, interrupt) = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let _done = Done(&done);
            work(token)
        });
        let mut interrupt = None;
        while !py.detach(|| finished(Some(Duration::from_millis(50)))) {
            if let Err(e) = py.check_signals() {
                source.cancel();
                py.detach(|| finished(None));
                interrupt = Some(e);
                break;
            }
        }
        (worker.join(), interrupt)
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match result {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(py_error(py, e)),
        Err(panic) => Err(py_error(
            py,
            Error::Internal(pamip_io::error::panic_message(&*panic)),
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// Arrays in

/// A copy of an array's samples in C order, with its shape (the arrays are copied before the
/// GIL is released, so that Python may change them meanwhile).
struct Owned<T> {
    data: Vec<T>,
    shape: Vec<usize>,
}

impl<T> Owned<T> {
    fn array(&self) -> Array<'_, T> {
        Array {
            data: &self.data,
            shape: &self.shape,
        }
    }
}

/// `obj` as a numpy array (`numpy.asarray`), its failure an input error naming `name`.
fn as_ndarray<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|e| input(py, name, format!("cannot be read as an array: {e}")))?;
    arr.cast_into::<PyUntypedArray>()
        .map_err(|_| input(py, name, "cannot be read as an array".into()))
}

fn copy_of<T: numpy::Element + Copy>(
    py: Python<'_>,
    a: &Bound<'_, PyArrayDyn<T>>,
    name: &str,
) -> PyResult<Owned<T>> {
    let ro = a
        .try_readonly()
        .map_err(|e| input(py, name, format!("cannot be read: {e}")))?;
    let v = ro.as_array();
    let data = match v.as_slice() {
        Some(s) => s.to_vec(),
        None => v.iter().copied().collect(),
    };
    Ok(Owned {
        data,
        shape: v.shape().to_vec(),
    })
}

fn dtype_text(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype().to_string()
}

/// Positions or UVs: float32 or float64, as f64.
fn floats(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Owned<f64>> {
    let a = as_ndarray(py, obj, name)?;
    if let Ok(a) = a.cast::<PyArrayDyn<f64>>() {
        return copy_of(py, a, name);
    }
    if let Ok(a) = a.cast::<PyArrayDyn<f32>>() {
        let o = copy_of(py, a, name)?;
        return Ok(Owned {
            data: o.data.into_iter().map(f64::from).collect(),
            shape: o.shape,
        });
    }
    Err(input(
        py,
        name,
        format!("has dtype {}; expected float32 or float64", dtype_text(&a)),
    ))
}

/// Indices: any integer dtype, as i64 (uint64 past i64's range saturates, and is refused as
/// out of range).
fn integers(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Owned<i64>> {
    let a = as_ndarray(py, obj, name)?;
    if let Ok(a) = a.cast::<PyArrayDyn<u64>>() {
        let o = copy_of(py, a, name)?;
        return Ok(Owned {
            data: o
                .data
                .into_iter()
                .map(|x| i64::try_from(x).unwrap_or(i64::MAX))
                .collect(),
            shape: o.shape,
        });
    }
    let kind: String = a.dtype().getattr("kind")?.extract()?;
    if kind != "i" && kind != "u" {
        return Err(input(
            py,
            name,
            format!("has dtype {}; expected integers", dtype_text(&a)),
        ));
    }
    let wide = a.call_method1("astype", ("int64",))?;
    copy_of(py, wide.cast::<PyArrayDyn<i64>>()?, name)
}

enum OwnedSamples {
    U8(Owned<u8>),
    U16(Owned<u16>),
    F32(Owned<f32>),
}

impl OwnedSamples {
    fn texture(&self) -> TextureArray<'_> {
        match self {
            OwnedSamples::U8(o) => TextureArray {
                samples: Samples::U8(&o.data),
                shape: &o.shape,
            },
            OwnedSamples::U16(o) => TextureArray {
                samples: Samples::U16(&o.data),
                shape: &o.shape,
            },
            OwnedSamples::F32(o) => TextureArray {
                samples: Samples::F32(&o.data),
                shape: &o.shape,
            },
        }
    }
}

/// A texture or level: uint8, uint16 or float32.
fn samples(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<OwnedSamples> {
    let a = as_ndarray(py, obj, name)?;
    if let Ok(a) = a.cast::<PyArrayDyn<u8>>() {
        return Ok(OwnedSamples::U8(copy_of(py, a, name)?));
    }
    if let Ok(a) = a.cast::<PyArrayDyn<u16>>() {
        return Ok(OwnedSamples::U16(copy_of(py, a, name)?));
    }
    if let Ok(a) = a.cast::<PyArrayDyn<f32>>() {
        return Ok(OwnedSamples::F32(copy_of(py, a, name)?));
    }
    Err(input(
        py,
        name,
        format!(
            "has dtype {}; expected uint8, uint16 or float32 (convert it, e.g. with \
             .astype(numpy.float32))",
            dtype_text(&a)
        ),
    ))
}

// ---------------------------------------------------------------------------------------------
// Options in

fn parse<T: std::str::FromStr<Err = String>>(py: Python<'_>, what: &str, s: &str) -> PyResult<T> {
    s.parse()
        .map_err(|e: String| usage(py, format!("{what}: {e}")))
}

fn method(py: Python<'_>, m: Option<&str>) -> PyResult<Method> {
    m.map_or(Ok(DEFAULT_METHOD), |m| parse(py, "method", m))
}

/// `gutter`: texels of each level (an int) or `"full"`; `None` is the library's default.
fn gutter(py: Python<'_>, g: Option<&Bound<'_, PyAny>>) -> PyResult<Gutter> {
    match g {
        None => Ok(Gutter::default()),
        Some(g) if g.is_none() => Ok(Gutter::default()),
        Some(g) => {
            let text = match g.extract::<u32>() {
                Ok(n) => n.to_string(),
                Err(_) => g.str()?.to_string(),
            };
            parse(py, "gutter", &text)
        }
    }
}

fn color(py: Python<'_>, c: Option<&str>) -> PyResult<Option<ColorSpace>> {
    c.map(|c| parse(py, "color", c)).transpose()
}

fn codec(py: Python<'_>, c: Option<&str>) -> PyResult<Option<Codec>> {
    c.map(|c| parse(py, "codec", c)).transpose()
}

/// One edge mode, or a pair `(u, v)`.
fn edges(py: Python<'_>, e: &Bound<'_, PyAny>) -> PyResult<Edges> {
    let bad = || {
        usage(
            py,
            "edge: expected 'repeat', 'clamp' or 'mirror', or a pair (u, v) of them".into(),
        )
    };
    if let Ok(s) = e.cast::<PyString>() {
        return Ok(Edges::both(parse::<EdgeMode>(
            py,
            "edge",
            &s.extract::<String>()?,
        )?));
    }
    if e.cast::<PyTuple>().is_ok() || e.cast::<PyList>().is_ok() {
        let pair: Vec<String> = e.extract().map_err(|_| bad())?;
        if let [u, v] = pair.as_slice() {
            return Ok(Edges {
                u: parse(py, "edge", u)?,
                v: parse(py, "edge", v)?,
            });
        }
    }
    Err(bad())
}

fn edge_option(py: Python<'_>, e: Option<&str>) -> PyResult<Option<EdgeMode>> {
    e.map(|e| parse(py, "edge", e)).transpose()
}

/// `None`, a number of bytes or a size such as `"4GiB"`.
fn limits(py: Python<'_>, m: Option<&Bound<'_, PyAny>>) -> PyResult<Limits> {
    let max_memory = match m {
        None => None,
        Some(m) if m.is_none() => None,
        Some(m) => Some(if let Ok(s) = m.cast::<PyString>() {
            pamip_io::limits::parse_size(&s.extract::<String>()?)
                .map_err(|e| usage(py, format!("max_memory: {e}")))?
        } else {
            match m.extract::<u64>() {
                Ok(b) if b > 0 => b,
                _ => {
                    return Err(usage(
                        py,
                        format!(
                            "max_memory: {m} is not a size; give bytes (a positive integer) or a \
                             string such as '4GiB'"
                        ),
                    ))
                }
            }
        }),
    };
    Ok(Limits { max_memory })
}

fn channels(
    py: Python<'_>,
    normal_map: bool,
    alpha: &str,
    alpha_coverage: Option<f32>,
) -> PyResult<Channels> {
    Ok(Channels {
        normal_map,
        alpha: parse::<AlphaMode>(py, "alpha", alpha)?,
        alpha_coverage,
    })
}

/// The solver and the gutter policy of a call's `tolerance` (`None`: pamip's default),
/// `gutter` and `gutter_fill` (`None`: the default, `"own"`; refused with `gutter="full"`, as
/// the CLI refuses `--gutter-fill` with `--gutter full`).
fn process(
    py: Python<'_>,
    tolerance: Option<f64>,
    gutter: Option<&Bound<'_, PyAny>>,
    gutter_fill: Option<&str>,
) -> PyResult<ProcessOptions> {
    let gutter = self::gutter(py, gutter)?;
    let fill = gutter_fill
        .map(|f| parse::<GutterFill>(py, "gutter_fill", f))
        .transpose()?;
    if let (Gutter::Full, Some(f)) = (gutter, fill) {
        return Err(usage(
            py,
            format!(
                "gutter_fill=\"{f}\" with gutter=\"full\": full is push-pull over the whole \
                 empty space; gutter_fill chooses what fills a band (gutter=N)"
            ),
        ));
    }
    let mut p = ProcessOptions {
        gutter,
        gutter_fill: fill.unwrap_or_default(),
        ..ProcessOptions::default()
    };
    if let Some(t) = tolerance {
        p.solve.tolerance = t;
    }
    p.check().map_err(|e| py_error(py, e))?;
    Ok(p)
}

fn codec_settings(py: Python<'_>, uastc_quality: u32, zstd_level: i32) -> PyResult<CodecSettings> {
    let mut s = CodecSettings::default();
    s.uastc.quality = uastc_quality;
    s.zstd_level = zstd_level;
    s.check().map_err(|e| py_error(py, e))?;
    Ok(s)
}

/// A report as Python objects (through its JSON).
fn to_python<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| py_error(py, Error::Internal(format!("report: {e}"))))?;
    py.import("json")?.call_method1("loads", (text,))
}

// ---------------------------------------------------------------------------------------------
// The functions

/// The mip chain of `texture` over the mesh: a list of numpy arrays, level 0 first, of the
/// texture's dtype and channels (a two-channel normal map comes back with three: Z rebuilt).
/// See the package's docstring and `pamip/__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (positions, uvs, texture, *, indices=None, method=None, edge=None,
    color=None, normal_map=false, alpha="straight", alpha_coverage=None, tolerance=None,
    max_memory=None, v_up=false, gutter=None, gutter_fill=None))]
#[allow(clippy::too_many_arguments)]
fn mip_chain<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    uvs: &Bound<'py, PyAny>,
    texture: &Bound<'py, PyAny>,
    indices: Option<&Bound<'py, PyAny>>,
    method: Option<&str>,
    edge: Option<&Bound<'py, PyAny>>,
    color: Option<&str>,
    normal_map: bool,
    alpha: &str,
    alpha_coverage: Option<f32>,
    tolerance: Option<f64>,
    max_memory: Option<&Bound<'py, PyAny>>,
    v_up: bool,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&str>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let opts = arrays::ChainOptions {
        method: self::method(py, method)?,
        edges: match edge {
            Some(e) if !e.is_none() => edges(py, e)?,
            _ => Edges::default(),
        },
        color: self::color(py, color)?,
        channels: channels(py, normal_map, alpha, alpha_coverage)?,
        process: process(py, tolerance, gutter, gutter_fill)?,
        limits: limits(py, max_memory)?,
    };
    let p = floats(py, positions, "positions")?;
    let t = floats(py, uvs, "uvs")?;
    let ix = match indices {
        Some(i) if !i.is_none() => Some(integers(py, i, "indices")?),
        _ => None,
    };
    let tex = samples(py, texture, "texture")?;
    let flat = tex.texture().shape.len() == 2;
    let chain = run(py, |cancel| {
        let mut opts = opts;
        opts.process.solve.cancel = cancel;
        arrays::mip_chain(
            p.array(),
            t.array(),
            ix.as_ref().map(Owned::array),
            v_up,
            tex.texture(),
            &opts,
        )
    })?;
    chain
        .levels
        .into_iter()
        .map(|l| {
            let shape = if flat && l.channels == 1 {
                vec![l.height, l.width]
            } else {
                vec![l.height, l.width, l.channels]
            };
            numpy_array(py, shape, l.data)
        })
        .collect()
}

fn numpy_array<'py>(
    py: Python<'py>,
    shape: Vec<usize>,
    data: LevelData,
) -> PyResult<Bound<'py, PyAny>> {
    fn make<'py, T: numpy::Element>(
        py: Python<'py>,
        shape: Vec<usize>,
        v: Vec<T>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = ArrayD::from_shape_vec(IxDyn(&shape), v)
            .map_err(|e| py_error(py, Error::Internal(format!("level shape: {e}"))))?;
        Ok(PyArrayDyn::from_owned_array(py, a).into_any())
    }
    match data {
        LevelData::U8(v) => make(py, shape, v),
        LevelData::U16(v) => make(py, shape, v),
        LevelData::F32(v) => make(py, shape, v),
    }
}

#[allow(clippy::too_many_arguments)]
fn write_chain(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: PathBuf,
    file: FileFormat,
    codec: Option<&str>,
    color: Option<&str>,
    normal_map: bool,
    settings: CodecSettings,
) -> PyResult<String> {
    let list: Vec<Bound<'_, PyAny>> = levels.try_iter()?.collect::<PyResult<_>>()?;
    let owned = list
        .iter()
        .enumerate()
        .map(|(l, a)| samples(py, a, &format!("levels[{l}]")))
        .collect::<PyResult<Vec<_>>>()?;
    let opts = arrays::WriteOptions {
        file,
        codec: CodecOptions {
            codec: self::codec(py, codec)?,
            settings,
        },
        color: self::color(py, color)?,
        normal_map,
    };
    let written = run(py, |_| {
        let views: Vec<TextureArray> = owned.iter().map(OwnedSamples::texture).collect();
        arrays::write_levels(&views, &path, &opts)
    })?;
    Ok(written.format.to_string())
}

/// Writes a chain (a list of arrays, level 0 first, as `mip_chain` returns) to one KTX2 file.
/// Returns the texel format written (`R8G8B8A8_SRGB`, `BC7_UNORM`, `UASTC`, ...).
#[pyfunction]
#[pyo3(signature = (levels, path, *, codec=None, color=None, normal_map=false,
    uastc_quality=2, zstd_level=18))]
#[allow(clippy::too_many_arguments)]
fn write_ktx2(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: PathBuf,
    codec: Option<&str>,
    color: Option<&str>,
    normal_map: bool,
    uastc_quality: u32,
    zstd_level: i32,
) -> PyResult<String> {
    let settings = codec_settings(py, uastc_quality, zstd_level)?;
    write_chain(
        py,
        levels,
        path,
        FileFormat::Ktx2,
        codec,
        color,
        normal_map,
        settings,
    )
}

/// Writes a chain to one DDS file (DX10 header): BC7 by default (BC5 for a normal map, BC4
/// for one channel), or uncompressed RGBA8 with `codec="none"`. Returns the texel format.
#[pyfunction]
#[pyo3(signature = (levels, path, *, codec=None, color=None, normal_map=false))]
fn write_dds(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: PathBuf,
    codec: Option<&str>,
    color: Option<&str>,
    normal_map: bool,
) -> PyResult<String> {
    write_chain(
        py,
        levels,
        path,
        FileFormat::Dds,
        codec,
        color,
        normal_map,
        CodecSettings::default(),
    )
}

/// Every method: a dict from its name (as the CLI's `--method` takes it) to its one-line
/// description, in the table's order.
#[pyfunction]
fn methods(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    for m in Method::ALL {
        d.set_item(m.name(), m.description())?;
    }
    Ok(d)
}

fn method_list(py: Python<'_>, names: Option<Vec<String>>) -> PyResult<Option<Vec<Method>>> {
    names
        .map(|v| v.iter().map(|m| parse(py, "method", m)).collect())
        .transpose()
}

/// `pamip generate`: the chains of a mesh file's texture, written to `out`. Returns the
/// report `--json` prints, as a dict.
#[pyfunction]
#[pyo3(signature = (mesh, *, out=PathBuf::from("pamip-out"), texture=None, texture_index=None,
    methods=None, edge=None, color=None, formats=None, codec=None, normal_map=false,
    alpha="straight", alpha_coverage=None, tolerance=None, max_memory=None, uastc_quality=2,
    zstd_level=18, objective=false, gutter=None, gutter_fill=None))]
#[allow(clippy::too_many_arguments)]
fn generate<'py>(
    py: Python<'py>,
    mesh: PathBuf,
    out: PathBuf,
    texture: Option<PathBuf>,
    texture_index: Option<usize>,
    methods: Option<Vec<String>>,
    edge: Option<&str>,
    color: Option<&str>,
    formats: Option<Vec<String>>,
    codec: Option<&str>,
    normal_map: bool,
    alpha: &str,
    alpha_coverage: Option<f32>,
    tolerance: Option<f64>,
    max_memory: Option<&Bound<'py, PyAny>>,
    uastc_quality: u32,
    zstd_level: i32,
    objective: bool,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let formats: Vec<FileFormat> = match formats {
        None => OutputOptions::default().formats,
        Some(f) => f
            .iter()
            .map(|f| parse(py, "format", f))
            .collect::<PyResult<_>>()?,
    };
    let mut job = Job {
        input: InputOptions {
            mesh,
            texture,
            texture_index,
            edge: edge_option(py, edge)?,
            color: self::color(py, color)?,
        },
        methods: method_list(py, methods)?.unwrap_or_else(|| Method::ALL.to_vec()),
        channels: channels(py, normal_map, alpha, alpha_coverage)?,
        process: process(py, tolerance, gutter, gutter_fill)?,
        objective,
        output: OutputOptions { out, formats },
        codec: CodecOptions {
            codec: self::codec(py, codec)?,
            settings: codec_settings(py, uastc_quality, zstd_level)?,
        },
        limits: limits(py, max_memory)?,
    };
    let report = run(py, |cancel| {
        job.process.solve.cancel = cancel;
        pipeline::run(&job, &mut |_| {})
    })?;
    if let Some(failure) = report.failure() {
        return Err(raise(py, "Error", failure));
    }
    to_python(py, &report)
}

/// `pamip gltf`: every texture of a glTF asset gets its chain, as KTX2 (UASTC,
/// KHR_texture_basisu) or DDS (codec "bc7" or "none", MSFT_texture_dds); the new asset is
/// written to `output`. Returns the report as a dict.
#[pyfunction]
#[pyo3(signature = (input, output, *, method=None, codec="uastc", alpha="straight",
    alpha_coverage=None, mask_coverage=true, tolerance=None, max_memory=None, uastc_quality=2,
    zstd_level=18, gutter=None, gutter_fill=None))]
#[allow(clippy::too_many_arguments)]
fn process_gltf<'py>(
    py: Python<'py>,
    input: PathBuf,
    output: PathBuf,
    method: Option<&str>,
    codec: &str,
    alpha: &str,
    alpha_coverage: Option<f32>,
    mask_coverage: bool,
    tolerance: Option<f64>,
    max_memory: Option<&Bound<'py, PyAny>>,
    uastc_quality: u32,
    zstd_level: i32,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut opts = pamip_io::asset::GltfOptions {
        method: self::method(py, method)?,
        codec: parse(py, "codec", codec)?,
        settings: codec_settings(py, uastc_quality, zstd_level)?,
        alpha: parse(py, "alpha", alpha)?,
        alpha_coverage,
        mask_coverage,
        process: process(py, tolerance, gutter, gutter_fill)?,
        ..Default::default()
    };
    opts.check().map_err(|e| py_error(py, e))?;
    let limits = limits(py, max_memory)?;
    let report = run(py, |cancel| {
        opts.process.solve.cancel = cancel;
        pamip_io::asset::process_gltf(&input, &output, &opts, &limits, &mut |_, _, _| {})
    })?;
    to_python(py, &report)
}

/// `pamip eval` with the software renderer: renders every method's chain from many views and
/// distances against the supersampled truth and writes report.json, plots, images and
/// index.html to `out`. Returns the report (report.json) as a dict.
#[pyfunction]
#[pyo3(signature = (mesh=None, *, out=PathBuf::from("pamip-eval"), scene="orbit", texture=None,
    texture_index=None, methods=None, views=8, distances=8, size=512, samples=8, aniso=1,
    edge=None, color=None, fov=40.0, plane_texture_size=512, images=4, tolerance=None,
    max_memory=None, gutter=None, gutter_fill=None))]
#[allow(clippy::too_many_arguments)]
fn eval<'py>(
    py: Python<'py>,
    mesh: Option<PathBuf>,
    out: PathBuf,
    scene: &str,
    texture: Option<PathBuf>,
    texture_index: Option<usize>,
    methods: Option<Vec<String>>,
    views: usize,
    distances: usize,
    size: usize,
    samples: usize,
    aniso: u32,
    edge: Option<&str>,
    color: Option<&str>,
    fov: f64,
    plane_texture_size: usize,
    images: usize,
    tolerance: Option<f64>,
    max_memory: Option<&Bound<'py, PyAny>>,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    use pamip_eval::eval::{self as ev, load::SceneOptions};
    let scene_opts = SceneOptions {
        kind: parse(py, "scene", scene)?,
        mesh,
        texture,
        texture_index,
        views,
        aniso,
        edge: edge_option(py, edge)?,
        color: self::color(py, color)?,
        fov,
        plane_texture_size,
        limits: limits(py, max_memory)?,
    };
    let mut opts = ev::Options {
        methods: method_list(py, methods)?.unwrap_or_else(ev::default_methods),
        distances,
        size,
        samples,
        image_views: images,
        renderer: ev::Renderer::Software,
        process: process(py, tolerance, gutter, gutter_fill)?,
        ..Default::default()
    };
    let report = run(py, |cancel| {
        opts.process.solve.cancel = cancel;
        scene_opts.check(size, samples)?;
        ev::load::check_distances(&opts)?;
        let plan = pamip_io::write::OutputPlan::new().with_hint("choose another out");
        let scene = scene_opts.load(views, &opts.methods, &plan)?;
        ev::plan_outputs(&scene, &opts, &out, &plan)?;
        let report = ev::evaluate(&scene, &opts, &out, &plan, &mut |_| {})?;
        // An interrupt during the renders (which do not check the token) leaves nothing too.
        cancel.check()?;
        plan.commit()?;
        Ok(report)
    })?;
    to_python(py, &report)
}

#[pymodule]
fn _pamip(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DEFAULT_METHOD", DEFAULT_METHOD.name())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(mip_chain, m)?)?;
    m.add_function(wrap_pyfunction!(write_ktx2, m)?)?;
    m.add_function(wrap_pyfunction!(write_dds, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(process_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    Ok(())
}
