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
use numpy::{
    PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString, PyTuple, PyType};

use pamip_io::arrays::{self, Array, LevelData, Samples, TextureArray};
use pamip_io::cancel::{Cancel, CancelSource};
use pamip_io::channels::{AlphaMode, Channels};
use pamip_io::encode::{Codec, CodecOptions, CodecSettings};
use pamip_io::gutter::{Gutter, GutterFill};
use pamip_io::limits::Limits;
use pamip_io::method::{Method, SolveOptions, DEFAULT_METHOD};
use pamip_io::pipeline::{self, InputOptions, Job, OutputOptions, ProcessOptions};
use pamip_io::texture::BitDepth;
use pamip_io::write::FileFormat;
use pamip_io::{EdgeMode, Edges, Error};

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
//
// Every array's dtype and shape are checked before anything is copied (a view made by
// `numpy.broadcast_to` may claim 2^40 rows without the memory behind them): the shapes
// against the library's limits and the copies' bytes against the memory budget. Each copy is
// allocated fallibly, so that even then a failed allocation is a `LimitError`, never an abort.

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

fn limit(py: Python<'_>, e: Error) -> PyErr {
    py_error(py, e)
}

/// `obj` as a numpy array (`numpy.asarray`): a failure is an input error naming `name`, and
/// numpy's `MemoryError` (a huge nested list) a limit.
fn as_ndarray<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|e| numpy_error(py, e, name, "cannot be read as an array"))?;
    arr.cast_into::<PyUntypedArray>()
        .map_err(|_| input(py, name, "cannot be read as an array".into()))
}

/// numpy's error `e` about `name`: a `MemoryError` is a `LimitError`, anything else an input
/// error (`what: e`).
fn numpy_error(py: Python<'_>, e: PyErr, name: &str, what: &str) -> PyErr {
    if e.is_instance_of::<pyo3::exceptions::PyMemoryError>(py) {
        limit(
            py,
            Error::Limit(format!(
                "{name}: numpy cannot allocate it ({}); give a smaller array",
                one_line(&e.to_string())
            )),
        )
    } else {
        input(py, name, format!("{what}: {}", one_line(&e.to_string())))
    }
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

/// What an array's dtype is, by kind and size (byte order aside).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dtype {
    F32,
    F64,
    Int(bool, usize),
    Other,
}

fn dtype_of(a: &Bound<'_, PyUntypedArray>) -> Dtype {
    let d = a.dtype();
    match (d.kind(), d.itemsize()) {
        (b'f', 4) => Dtype::F32,
        (b'f', 8) => Dtype::F64,
        (b'i', n @ (1 | 2 | 4 | 8)) => Dtype::Int(true, n),
        (b'u', n @ (1 | 2 | 4 | 8)) => Dtype::Int(false, n),
        _ => Dtype::Other,
    }
}

fn dtype_text(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype().to_string()
}

/// `a` in the machine's byte order (a big-endian `>f4` becomes `float32`), converted by numpy
/// once its size is known to be within the limits.
fn native<'py>(
    py: Python<'py>,
    a: Bound<'py, PyUntypedArray>,
    name: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    if a.dtype().is_native_byteorder() != Some(false) {
        return Ok(a);
    }
    let d = a.dtype().call_method1("newbyteorder", ("=",))?;
    a.call_method1("astype", (d,))
        .map_err(|e| {
            numpy_error(
                py,
                e,
                name,
                "cannot be converted to this machine's byte order",
            )
        })?
        .cast_into::<PyUntypedArray>()
        .map_err(|_| input(py, name, "cannot be read as an array".into()))
}

/// The samples of `a` (of element type `T`) mapped by `f`, in C order, allocated fallibly.
fn copy_map<T: numpy::Element + Copy, U>(
    py: Python<'_>,
    a: &Bound<'_, PyUntypedArray>,
    name: &str,
    f: impl Fn(T) -> U,
) -> PyResult<Owned<U>> {
    let a = a
        .cast::<PyArrayDyn<T>>()
        .map_err(|_| input(py, name, format!("has dtype {}", dtype_text(a))))?;
    let ro = a
        .try_readonly()
        .map_err(|e| input(py, name, format!("cannot be read: {e}")))?;
    let v = ro.as_array();
    let n = v.len();
    let mut data: Vec<U> = Vec::new();
    data.try_reserve_exact(n).map_err(|_| {
        limit(
            py,
            arrays::no_memory(name, (n * std::mem::size_of::<U>()) as u64),
        )
    })?;
    match v.as_slice() {
        Some(s) => data.extend(s.iter().copied().map(&f)),
        None => data.extend(v.iter().copied().map(&f)),
    }
    Ok(Owned {
        data,
        shape: v.shape().to_vec(),
    })
}

/// Positions or UVs (float32 or float64, either byte order) as f64, copied once checked.
fn floats(py: Python<'_>, a: Bound<'_, PyUntypedArray>, name: &str) -> PyResult<Owned<f64>> {
    let a = native(py, a, name)?;
    match dtype_of(&a) {
        Dtype::F64 => copy_map(py, &a, name, |x: f64| x),
        Dtype::F32 => copy_map(py, &a, name, |x: f32| f64::from(x)),
        _ => Err(float_dtype(py, &a, name)),
    }
}

fn float_dtype(py: Python<'_>, a: &Bound<'_, PyUntypedArray>, name: &str) -> PyErr {
    input(
        py,
        name,
        format!("has dtype {}; expected float32 or float64", dtype_text(a)),
    )
}

/// Indices of any integer dtype (either byte order) as i64, copied once checked; unsigned
/// ones past `i64::MAX` are refused with their own value (`vertices`: the positions' rows).
fn integers(
    py: Python<'_>,
    a: Bound<'_, PyUntypedArray>,
    name: &str,
    vertices: usize,
) -> PyResult<Owned<i64>> {
    let a = native(py, a, name)?;
    match dtype_of(&a) {
        Dtype::Int(true, 1) => copy_map(py, &a, name, |x: i8| i64::from(x)),
        Dtype::Int(true, 2) => copy_map(py, &a, name, |x: i16| i64::from(x)),
        Dtype::Int(true, 4) => copy_map(py, &a, name, |x: i32| i64::from(x)),
        Dtype::Int(true, _) => copy_map(py, &a, name, |x: i64| x),
        Dtype::Int(false, 1) => copy_map(py, &a, name, |x: u8| i64::from(x)),
        Dtype::Int(false, 2) => copy_map(py, &a, name, |x: u16| i64::from(x)),
        Dtype::Int(false, 4) => copy_map(py, &a, name, |x: u32| i64::from(x)),
        Dtype::Int(false, _) => {
            let wide = copy_map(py, &a, name, |x: u64| x)?;
            arrays::check_unsigned_indices(&wide.data, vertices).map_err(|e| py_error(py, e))?;
            Ok(Owned {
                data: wide.data.into_iter().map(|x| x as i64).collect(),
                shape: wide.shape,
            })
        }
        _ => Err(input(
            py,
            name,
            format!("has dtype {}; expected integers", dtype_text(&a)),
        )),
    }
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

/// The sample type of a texture or level (uint8, uint16 or float32, either byte order), or
/// the input error naming `name`.
fn sample_depth(py: Python<'_>, a: &Bound<'_, PyUntypedArray>, name: &str) -> PyResult<BitDepth> {
    match dtype_of(a) {
        Dtype::Int(false, 1) => Ok(BitDepth::U8),
        Dtype::Int(false, 2) => Ok(BitDepth::U16),
        Dtype::F32 => Ok(BitDepth::F32),
        _ => Err(input(
            py,
            name,
            format!(
                "has dtype {}; expected uint8, uint16 or float32 (convert it, e.g. with \
                 .astype(numpy.float32))",
                dtype_text(a)
            ),
        )),
    }
}

fn sample_bytes(depth: BitDepth) -> usize {
    match depth {
        BitDepth::U8 => 1,
        BitDepth::U16 => 2,
        BitDepth::F32 => 4,
    }
}

/// A texture or level's samples, copied once checked ([`sample_depth`]).
fn samples(py: Python<'_>, a: Bound<'_, PyUntypedArray>, name: &str) -> PyResult<OwnedSamples> {
    let a = native(py, a, name)?;
    Ok(match sample_depth(py, &a, name)? {
        BitDepth::U8 => OwnedSamples::U8(copy_map(py, &a, name, |x: u8| x)?),
        BitDepth::U16 => OwnedSamples::U16(copy_map(py, &a, name, |x: u16| x)?),
        BitDepth::F32 => OwnedSamples::F32(copy_map(py, &a, name, |x: f32| x)?),
    })
}

// ---------------------------------------------------------------------------------------------
// Options in: every argument converted here, so that a wrong type or an out-of-range number
// is a `UsageError` naming the argument (never a `TypeError` or `OverflowError`).

/// `obj` as Python shows it, shortened to one line of at most 60 characters.
fn shown(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into());
    let repr = obj
        .repr()
        .map(|r| one_line(&r.to_string()))
        .unwrap_or_default();
    let repr = if repr.chars().count() > 60 {
        format!("{}...", repr.chars().take(57).collect::<String>())
    } else {
        repr
    };
    format!("{ty} {repr}")
}

fn wrong_type(py: Python<'_>, name: &str, expected: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    usage(
        py,
        format!("{name}: expected {expected}, got {}", shown(obj)),
    )
}

/// `None` for a missing argument or `None`.
fn given<'a, 'py>(obj: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    obj.filter(|o| !o.is_none())
}

/// A string argument.
fn text(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    match obj.cast::<PyString>() {
        Ok(s) => Ok(s.to_string()),
        Err(_) => Err(wrong_type(py, name, "a string", obj)),
    }
}

/// An optional argument (`None` is missing), read by `read` (`text`, `path`, ...) when given.
fn optional<'py, T>(
    py: Python<'py>,
    obj: Option<&Bound<'py, PyAny>>,
    name: &str,
    read: impl FnOnce(Python<'py>, &Bound<'py, PyAny>, &str) -> PyResult<T>,
) -> PyResult<Option<T>> {
    given(obj).map(|o| read(py, o, name)).transpose()
}

/// An optional string argument naming a value of `T` (`method`, `color`, `codec`, ...), read
/// by its `FromStr`.
fn named<'py, T: std::str::FromStr<Err = String>>(
    py: Python<'py>,
    obj: Option<&Bound<'py, PyAny>>,
    name: &str,
) -> PyResult<Option<T>> {
    optional(py, obj, name, |py, o, name| {
        parse(py, name, &text(py, o, name)?)
    })
}

/// A boolean argument (`True`/`False`, or numpy's booleans).
fn flag(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: bool,
) -> PyResult<bool> {
    match given(obj) {
        None => Ok(default),
        Some(o) => o
            .extract::<bool>()
            .map_err(|_| wrong_type(py, name, "True or False", o)),
    }
}

/// A real number argument (an int or a float; not a string).
fn real(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str, default: f64) -> PyResult<f64> {
    match given(obj) {
        None => Ok(default),
        Some(o) if o.cast::<PyString>().is_ok() || o.is_instance_of::<pyo3::types::PyBool>() => {
            Err(wrong_type(py, name, "a number", o))
        }
        Some(o) => o.extract::<f64>().map_err(|e| {
            if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(py) {
                usage(py, format!("{name}: {} is out of range", shown(o)))
            } else {
                wrong_type(py, name, "a number", o)
            }
        }),
    }
}

fn opt_real(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<f64>> {
    given(obj).map(|o| real(py, Some(o), name, 0.0)).transpose()
}

/// An `f32` argument (alpha-coverage references): a number that `f32` holds.
fn opt_real32(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<f32>> {
    Ok(opt_real(py, obj, name)?.map(|x| x as f32))
}

/// An integer argument in `lo..=hi` (Python ints and numpy integers; not bools or floats).
/// Below `lo` or past `hi` is a `UsageError` naming the range, except that past `hi` is a
/// `LimitError` when `hi_is_limit` (a size the library caps).
fn integer(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: i64,
    (lo, hi): (i64, i64),
    hi_is_limit: bool,
) -> PyResult<i64> {
    let Some(o) = given(obj) else {
        return Ok(default);
    };
    if o.is_instance_of::<pyo3::types::PyBool>() {
        return Err(wrong_type(py, name, "an integer", o));
    }
    let out_of_range = |v: String, high: bool| {
        let m = format!("{name}: {v} is out of range; it goes from {lo} to {hi}");
        if high && hi_is_limit {
            py_error(py, Error::Limit(m))
        } else {
            usage(py, m)
        }
    };
    match o.extract::<i64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(v) => Err(out_of_range(v.to_string(), v > hi)),
        Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(py) => {
            let negative = o.lt(0).unwrap_or(false);
            let v = o.str().map(|s| s.to_string()).unwrap_or_default();
            Err(out_of_range(v, !negative))
        }
        Err(_) => Err(wrong_type(py, name, "an integer", o)),
    }
}

/// A count or size the library checks and caps (`views`, `size`, ...): `0..=usize::MAX`,
/// past the machine's integers a `LimitError`.
fn count(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: usize,
) -> PyResult<usize> {
    let v = integer(py, obj, name, default as i64, (0, i64::MAX), true)?;
    Ok(usize::try_from(v).unwrap_or(usize::MAX))
}

/// A path argument (a string or an `os.PathLike`).
fn path(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    if obj.cast::<PyString>().is_err() && !obj.hasattr("__fspath__").unwrap_or(false) {
        return Err(wrong_type(py, name, "a path (str or os.PathLike)", obj));
    }
    obj.extract::<PathBuf>()
        .map_err(|_| wrong_type(py, name, "a path (str or os.PathLike)", obj))
}

/// The most items of a list argument (`methods`, `formats`): many more than there are
/// methods, so that only a runaway iterator is refused.
const MAX_LIST: usize = 256;

/// A list (or any iterable but a string) of strings.
fn text_list(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
) -> PyResult<Option<Vec<String>>> {
    let Some(o) = given(obj) else {
        return Ok(None);
    };
    if o.cast::<PyString>().is_ok() {
        return Err(wrong_type(py, name, "a list of strings", o));
    }
    let iter = o
        .try_iter()
        .map_err(|_| wrong_type(py, name, "a list of strings", o))?;
    let mut out = Vec::new();
    for (k, item) in iter.enumerate() {
        if k == MAX_LIST {
            return Err(usage(py, format!("{name}: has more than {MAX_LIST} items")));
        }
        out.push(text(py, &item?, &format!("{name}[{k}]"))?);
    }
    Ok(Some(out))
}

fn parse<T: std::str::FromStr<Err = String>>(py: Python<'_>, what: &str, s: &str) -> PyResult<T> {
    s.parse()
        .map_err(|e: String| usage(py, format!("{what}: {e}")))
}

fn method(py: Python<'_>, m: Option<&Bound<'_, PyAny>>) -> PyResult<Method> {
    Ok(named(py, m, "method")?.unwrap_or(DEFAULT_METHOD))
}

/// `gutter`: texels of each level (an int) or `"full"`; `None` is the library's default.
fn gutter(py: Python<'_>, g: Option<&Bound<'_, PyAny>>) -> PyResult<Gutter> {
    let Some(g) = given(g) else {
        return Ok(Gutter::default());
    };
    if g.cast::<PyString>().is_ok() {
        return parse(py, "gutter", &text(py, g, "gutter")?);
    }
    let n = integer(py, Some(g), "gutter", 0, (0, i64::from(u32::MAX)), false)?;
    parse(py, "gutter", &n.to_string())
}

/// One edge mode, or a pair `(u, v)`.
fn edges(py: Python<'_>, e: &Bound<'_, PyAny>) -> PyResult<Edges> {
    let bad = || {
        usage(
            py,
            format!(
                "edge: expected 'repeat', 'clamp' or 'mirror', or a pair (u, v) of them, got {}",
                shown(e)
            ),
        )
    };
    if let Ok(s) = e.cast::<PyString>() {
        return Ok(Edges::both(parse::<EdgeMode>(py, "edge", &s.to_string())?));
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

/// `None`, a number of bytes or a size such as `"4GiB"`.
fn limits(py: Python<'_>, m: Option<&Bound<'_, PyAny>>) -> PyResult<Limits> {
    let max_memory = match given(m) {
        None => None,
        Some(m) => Some(if let Ok(s) = m.cast::<PyString>() {
            pamip_io::limits::parse_size(&s.to_string())
                .map_err(|e| usage(py, format!("max_memory: {e}")))?
        } else {
            match m.extract::<u64>() {
                Ok(b) if b > 0 && !m.is_instance_of::<pyo3::types::PyBool>() => b,
                _ => {
                    return Err(usage(
                        py,
                        format!(
                            "max_memory: {} is not a size; give bytes (a positive integer) or a \
                             string such as '4GiB'",
                            m.str().map(|s| s.to_string()).unwrap_or_default()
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
    normal_map: Option<&Bound<'_, PyAny>>,
    alpha: Option<&Bound<'_, PyAny>>,
    alpha_coverage: Option<&Bound<'_, PyAny>>,
) -> PyResult<Channels> {
    let alpha = named::<AlphaMode>(py, alpha, "alpha")?.unwrap_or_default();
    Ok(Channels {
        normal_map: flag(py, normal_map, "normal_map", false)?,
        alpha,
        alpha_coverage: opt_real32(py, alpha_coverage, "alpha_coverage")?,
        ..Channels::default()
    })
}

/// The solver and the gutter policy of a call's `tolerance` (`None`: pamip's default),
/// `fit_for`, `gutter` and `gutter_fill` (`None`: the default, `"own"`; refused with
/// `gutter="full"`, as the CLI refuses `--gutter-fill` with `--gutter full`), checked as the
/// CLI checks `--tolerance`, `--fit-for`, `--gutter` and `--gutter-fill`.
fn process(
    py: Python<'_>,
    tolerance: Option<&Bound<'_, PyAny>>,
    fit_for: Option<&Bound<'_, PyAny>>,
    gutter: Option<&Bound<'_, PyAny>>,
    gutter_fill: Option<&Bound<'_, PyAny>>,
) -> PyResult<ProcessOptions> {
    let tolerance = real(py, tolerance, "tolerance", SolveOptions::DEFAULT_TOLERANCE)?;
    let gutter = self::gutter(py, gutter)?;
    let fill: Option<GutterFill> = named(py, gutter_fill, "gutter_fill")?;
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
    p.solve.tolerance = tolerance;
    if let Some(f) = named(py, fit_for, "fit_for")? {
        p.solve.fit_for = f;
    }
    p.check().map_err(|e| py_error(py, e))?;
    Ok(p)
}

fn codec_settings(
    py: Python<'_>,
    uastc_quality: Option<&Bound<'_, PyAny>>,
    zstd_level: Option<&Bound<'_, PyAny>>,
) -> PyResult<CodecSettings> {
    let mut s = CodecSettings::default();
    let q = i64::from(s.uastc.quality);
    s.uastc.quality = integer(py, uastc_quality, "uastc_quality", q, (0, 4), false)? as u32;
    let z = i64::from(s.zstd_level);
    s.zstd_level = integer(py, zstd_level, "zstd_level", z, (1, 22), false)? as i32;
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
    color=None, normal_map=None, alpha=None, alpha_coverage=None, tolerance=None, fit_for=None,
    max_memory=None, v_up=None, gutter=None, gutter_fill=None),
    text_signature = "(positions, uvs, texture, *, indices=None, method=None, edge=None, \
    color=None, normal_map=False, alpha='straight', alpha_coverage=None, tolerance=1e-06, fit_for='both', \
    max_memory=None, v_up=False, gutter=None, gutter_fill=None)")]
#[allow(clippy::too_many_arguments)]
fn mip_chain<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    uvs: &Bound<'py, PyAny>,
    texture: &Bound<'py, PyAny>,
    indices: Option<&Bound<'py, PyAny>>,
    method: Option<&Bound<'py, PyAny>>,
    edge: Option<&Bound<'py, PyAny>>,
    color: Option<&Bound<'py, PyAny>>,
    normal_map: Option<&Bound<'py, PyAny>>,
    alpha: Option<&Bound<'py, PyAny>>,
    alpha_coverage: Option<&Bound<'py, PyAny>>,
    tolerance: Option<&Bound<'py, PyAny>>,
    fit_for: Option<&Bound<'py, PyAny>>,
    max_memory: Option<&Bound<'py, PyAny>>,
    v_up: Option<&Bound<'py, PyAny>>,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let opts = arrays::ChainOptions {
        method: self::method(py, method)?,
        edges: match given(edge) {
            Some(e) => edges(py, e)?,
            None => Edges::default(),
        },
        color: named(py, color, "color")?,
        channels: channels(py, normal_map, alpha, alpha_coverage)?,
        process: process(py, tolerance, fit_for, gutter, gutter_fill)?,
        limits: limits(py, max_memory)?,
    };
    let v_up = flag(py, v_up, "v_up", false)?;
    // Every dtype and shape first, then the copies' bytes, then the copies.
    let p = as_ndarray(py, positions, "positions")?;
    let t = as_ndarray(py, uvs, "uvs")?;
    let ix = given(indices)
        .map(|i| as_ndarray(py, i, "indices"))
        .transpose()?;
    let tex = as_ndarray(py, texture, "texture")?;
    for (a, name) in [(&p, "positions"), (&t, "uvs")] {
        if !matches!(dtype_of(a), Dtype::F32 | Dtype::F64) {
            return Err(float_dtype(py, a, name));
        }
    }
    if let Some(i) = &ix {
        if !matches!(dtype_of(i), Dtype::Int(..)) {
            return Err(input(
                py,
                "indices",
                format!("has dtype {}; expected integers", dtype_text(i)),
            ));
        }
    }
    let depth = sample_depth(py, &tex, "texture")?;
    arrays::check_shapes(
        p.shape(),
        t.shape(),
        ix.as_ref().map(|i| i.shape()),
        tex.shape(),
        sample_bytes(depth),
        &opts.limits,
    )
    .map_err(|e| py_error(py, e))?;
    let vertices = p.shape()[0];
    let p = floats(py, p, "positions")?;
    let t = floats(py, t, "uvs")?;
    let ix = ix
        .map(|i| integers(py, i, "indices", vertices))
        .transpose()?;
    let tex = samples(py, tex, "texture")?;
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

/// The most levels a chain has (a 16384 x 16384 texture's).
const MAX_LEVELS: usize = 15;

#[allow(clippy::too_many_arguments)]
fn write_chain(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: &Bound<'_, PyAny>,
    file: FileFormat,
    codec: Option<&Bound<'_, PyAny>>,
    color: Option<&Bound<'_, PyAny>>,
    normal_map: Option<&Bound<'_, PyAny>>,
    settings: CodecSettings,
) -> PyResult<String> {
    let path = self::path(py, path, "path")?;
    let opts = arrays::WriteOptions {
        file,
        codec: CodecOptions {
            codec: named(py, codec, "codec")?,
            settings,
        },
        color: named(py, color, "color")?,
        normal_map: flag(py, normal_map, "normal_map", false)?,
    };
    if levels.cast::<PyString>().is_ok() {
        return Err(input(
            py,
            "levels",
            "is a string; give a list of arrays".into(),
        ));
    }
    let iter = levels.try_iter().map_err(|_| {
        input(
            py,
            "levels",
            format!("is {}; give a list of arrays", shown(levels)),
        )
    })?;
    // At most one level more than any chain has (so that the count is reported), whatever
    // the iterator would go on to give.
    let mut arrays_in = Vec::new();
    for (l, a) in iter.enumerate() {
        let name = format!("levels[{l}]");
        let a = as_ndarray(py, &a?, &name)?;
        let depth = sample_depth(py, &a, &name)?;
        arrays_in.push((a, depth));
        if arrays_in.len() > MAX_LEVELS {
            break;
        }
    }
    let shapes: Vec<(&[usize], BitDepth)> =
        arrays_in.iter().map(|(a, d)| (a.shape(), *d)).collect();
    arrays::check_write(&shapes, &path, &opts).map_err(|e| py_error(py, e))?;
    let bytes: u64 = arrays_in
        .iter()
        .map(|(a, d)| (a.len() * sample_bytes(*d)) as u64)
        .sum();
    arrays::check_copies("levels", bytes, &Limits::default()).map_err(|e| py_error(py, e))?;
    let owned = arrays_in
        .into_iter()
        .enumerate()
        .map(|(l, (a, _))| samples(py, a, &format!("levels[{l}]")))
        .collect::<PyResult<Vec<_>>>()?;
    let written = run(py, |_| {
        let views: Vec<TextureArray> = owned.iter().map(OwnedSamples::texture).collect();
        arrays::write_levels(&views, &path, &opts)
    })?;
    Ok(written.format.to_string())
}

/// Writes a chain (a list of arrays, level 0 first, as `mip_chain` returns) to one KTX2 file.
/// Returns the texel format written (`R8G8B8A8_SRGB`, `BC7_UNORM`, `UASTC`, ...).
#[pyfunction]
#[pyo3(signature = (levels, path, *, codec=None, color=None, normal_map=None,
    uastc_quality=None, zstd_level=None),
    text_signature = "(levels, path, *, codec=None, color=None, normal_map=False, \
    uastc_quality=2, zstd_level=18)")]
#[allow(clippy::too_many_arguments)]
fn write_ktx2(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: &Bound<'_, PyAny>,
    codec: Option<&Bound<'_, PyAny>>,
    color: Option<&Bound<'_, PyAny>>,
    normal_map: Option<&Bound<'_, PyAny>>,
    uastc_quality: Option<&Bound<'_, PyAny>>,
    zstd_level: Option<&Bound<'_, PyAny>>,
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
#[pyo3(signature = (levels, path, *, codec=None, color=None, normal_map=None),
    text_signature = "(levels, path, *, codec=None, color=None, normal_map=False)")]
fn write_dds(
    py: Python<'_>,
    levels: &Bound<'_, PyAny>,
    path: &Bound<'_, PyAny>,
    codec: Option<&Bound<'_, PyAny>>,
    color: Option<&Bound<'_, PyAny>>,
    normal_map: Option<&Bound<'_, PyAny>>,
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

fn method_list(py: Python<'_>, names: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Vec<Method>>> {
    text_list(py, names, "methods")?
        .map(|v| v.iter().map(|m| parse(py, "method", m)).collect())
        .transpose()
}

/// `pamip generate`: the chains of a mesh file's texture, written to `out`. Returns the
/// report `--json` prints, as a dict.
#[pyfunction]
#[pyo3(signature = (mesh, *, out=None, texture=None, texture_index=None, methods=None,
    edge=None, color=None, formats=None, codec=None, normal_map=None, alpha=None,
    alpha_coverage=None, tolerance=None, fit_for=None, max_memory=None, uastc_quality=None, zstd_level=None,
    objective=None, gutter=None, roughness_from=None, gutter_fill=None),
    text_signature = "(mesh, *, out='pamip-out', texture=None, texture_index=None, \
    methods=None, edge=None, color=None, formats=None, codec=None, normal_map=False, \
    alpha='straight', alpha_coverage=None, tolerance=1e-06, fit_for='both', max_memory=None, uastc_quality=2, \
    zstd_level=18, objective=False, gutter=None, roughness_from=None, gutter_fill=None)")]
#[allow(clippy::too_many_arguments)]
fn generate<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, PyAny>,
    out: Option<&Bound<'py, PyAny>>,
    texture: Option<&Bound<'py, PyAny>>,
    texture_index: Option<&Bound<'py, PyAny>>,
    methods: Option<&Bound<'py, PyAny>>,
    edge: Option<&Bound<'py, PyAny>>,
    color: Option<&Bound<'py, PyAny>>,
    formats: Option<&Bound<'py, PyAny>>,
    codec: Option<&Bound<'py, PyAny>>,
    normal_map: Option<&Bound<'py, PyAny>>,
    alpha: Option<&Bound<'py, PyAny>>,
    alpha_coverage: Option<&Bound<'py, PyAny>>,
    tolerance: Option<&Bound<'py, PyAny>>,
    fit_for: Option<&Bound<'py, PyAny>>,
    max_memory: Option<&Bound<'py, PyAny>>,
    uastc_quality: Option<&Bound<'py, PyAny>>,
    zstd_level: Option<&Bound<'py, PyAny>>,
    objective: Option<&Bound<'py, PyAny>>,
    gutter: Option<&Bound<'py, PyAny>>,
    roughness_from: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let roughness_from = optional(py, roughness_from, "roughness_from", path)?;
    let formats: Vec<FileFormat> = match text_list(py, formats, "formats")? {
        None => OutputOptions::default().formats,
        Some(f) => f
            .iter()
            .map(|f| parse(py, "format", f))
            .collect::<PyResult<_>>()?,
    };
    let mut job = Job {
        input: InputOptions {
            mesh: path(py, mesh, "mesh")?,
            texture: optional(py, texture, "texture", path)?,
            texture_index: given(texture_index)
                .map(|i| count(py, Some(i), "texture_index", 0))
                .transpose()?,
            edge: named(py, edge, "edge")?,
            // A roughness texture is data: linear unless told otherwise (as the CLI).
            color: named(py, color, "color")?.or(roughness_from
                .is_some()
                .then_some(pamip_io::ColorSpace::Linear)),
        },
        methods: method_list(py, methods)?.unwrap_or_else(|| Method::ALL.to_vec()),
        channels: channels(py, normal_map, alpha, alpha_coverage)?,
        process: process(py, tolerance, fit_for, gutter, gutter_fill)?,
        objective: flag(py, objective, "objective", false)?,
        output: OutputOptions {
            out: optional(py, out, "out", path)?.unwrap_or_else(|| OutputOptions::default().out),
            formats,
        },
        codec: CodecOptions {
            codec: named(py, codec, "codec")?,
            settings: codec_settings(py, uastc_quality, zstd_level)?,
        },
        limits: limits(py, max_memory)?,
        roughness_from,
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
/// written to `output`. `max_texel_density` (texels per metre) drops the top levels of
/// textures denser than that. Returns the report as a dict.
#[pyfunction]
#[pyo3(signature = (input, output, *, method=None, codec=None, alpha=None,
    alpha_coverage=None, mask_coverage=None, tolerance=None, fit_for=None, max_memory=None,
    uastc_quality=None, zstd_level=None, gutter=None, max_texel_density=None, specular_aa=None, gutter_fill=None),
    text_signature = "(input, output, *, method=None, codec='uastc', alpha='straight', \
    alpha_coverage=None, mask_coverage=True, tolerance=1e-06, fit_for='both', max_memory=None, \
    uastc_quality=2, zstd_level=18, gutter=None, max_texel_density=None, specular_aa=True, gutter_fill=None)")]
#[allow(clippy::too_many_arguments)]
fn process_gltf<'py>(
    py: Python<'py>,
    input: &Bound<'py, PyAny>,
    output: &Bound<'py, PyAny>,
    method: Option<&Bound<'py, PyAny>>,
    codec: Option<&Bound<'py, PyAny>>,
    alpha: Option<&Bound<'py, PyAny>>,
    alpha_coverage: Option<&Bound<'py, PyAny>>,
    mask_coverage: Option<&Bound<'py, PyAny>>,
    tolerance: Option<&Bound<'py, PyAny>>,
    fit_for: Option<&Bound<'py, PyAny>>,
    max_memory: Option<&Bound<'py, PyAny>>,
    uastc_quality: Option<&Bound<'py, PyAny>>,
    zstd_level: Option<&Bound<'py, PyAny>>,
    gutter: Option<&Bound<'py, PyAny>>,
    max_texel_density: Option<&Bound<'py, PyAny>>,
    specular_aa: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let input = path(py, input, "input")?;
    let output = path(py, output, "output")?;
    let settings = codec_settings(py, uastc_quality, zstd_level)?;
    let codec = named(py, codec, "codec")?.unwrap_or(Codec::Uastc);
    let alpha = named(py, alpha, "alpha")?.unwrap_or_default();
    let mut opts = pamip_io::asset::GltfOptions {
        method: self::method(py, method)?,
        codec,
        settings,
        alpha,
        alpha_coverage: opt_real32(py, alpha_coverage, "alpha_coverage")?,
        mask_coverage: flag(py, mask_coverage, "mask_coverage", true)?,
        process: process(py, tolerance, fit_for, gutter, gutter_fill)?,
        max_texel_density: opt_real(py, max_texel_density, "max_texel_density")?,
        specular_aa: flag(py, specular_aa, "specular_aa", true)?,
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

/// `pamip inspect`: every texture of an asset (OBJ, glTF, GLB) with its uses, size, texels
/// touched, UV charts and texel density over the surface (texels per metre); with
/// `texel_density`, the size at which each median would meet it. Returns the report as a
/// dict.
#[pyfunction]
#[pyo3(signature = (asset, *, texel_density=None, texture=None, edge=None, max_memory=None))]
fn inspect<'py>(
    py: Python<'py>,
    asset: &Bound<'py, PyAny>,
    texel_density: Option<&Bound<'py, PyAny>>,
    texture: Option<&Bound<'py, PyAny>>,
    edge: Option<&Bound<'py, PyAny>>,
    max_memory: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let asset = path(py, asset, "asset")?;
    let opts = pamip_io::asset::inspect::InspectOptions {
        texture: optional(py, texture, "texture", path)?,
        edge: named(py, edge, "edge")?,
        texel_density: opt_real(py, texel_density, "texel_density")?,
    };
    let limits = limits(py, max_memory)?;
    let report = run(py, |_| {
        pamip_io::asset::inspect::inspect(&asset, &opts, &limits)
    })?;
    to_python(py, &report)
}

/// `pamip eval` with the software renderer: renders every method's chain from many views and
/// distances against the supersampled truth and writes report.json, plots, images and
/// index.html to `out`. Returns the report (report.json) as a dict.
#[pyfunction]
#[pyo3(signature = (mesh=None, *, out=None, scene=None, texture=None, texture_index=None,
    methods=None, views=None, distances=None, size=None, samples=None, aniso=None, edge=None,
    color=None, fov=None, plane_texture_size=None, images=None, tolerance=None, fit_for=None,
    max_memory=None, gutter=None, gutter_fill=None),
    text_signature = "(mesh=None, *, out='pamip-eval', scene='orbit', texture=None, \
    texture_index=None, methods=None, views=8, distances=8, size=512, samples=8, aniso=1, \
    edge=None, color=None, fov=40.0, plane_texture_size=512, images=4, tolerance=1e-06, fit_for='both', \
    max_memory=None, gutter=None, gutter_fill=None)")]
#[allow(clippy::too_many_arguments)]
fn eval<'py>(
    py: Python<'py>,
    mesh: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    scene: Option<&Bound<'py, PyAny>>,
    texture: Option<&Bound<'py, PyAny>>,
    texture_index: Option<&Bound<'py, PyAny>>,
    methods: Option<&Bound<'py, PyAny>>,
    views: Option<&Bound<'py, PyAny>>,
    distances: Option<&Bound<'py, PyAny>>,
    size: Option<&Bound<'py, PyAny>>,
    samples: Option<&Bound<'py, PyAny>>,
    aniso: Option<&Bound<'py, PyAny>>,
    edge: Option<&Bound<'py, PyAny>>,
    color: Option<&Bound<'py, PyAny>>,
    fov: Option<&Bound<'py, PyAny>>,
    plane_texture_size: Option<&Bound<'py, PyAny>>,
    images: Option<&Bound<'py, PyAny>>,
    tolerance: Option<&Bound<'py, PyAny>>,
    fit_for: Option<&Bound<'py, PyAny>>,
    max_memory: Option<&Bound<'py, PyAny>>,
    gutter: Option<&Bound<'py, PyAny>>,
    gutter_fill: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    use pamip_eval::eval::{self as ev, load::SceneOptions};
    let defaults = SceneOptions::default();
    let eval_defaults = ev::Options::default();
    let views = count(py, views, "views", defaults.views)?;
    let size = count(py, size, "size", eval_defaults.size)?;
    let samples = count(py, samples, "samples", eval_defaults.samples)?;
    let aniso = integer(py, aniso, "aniso", 1, (0, i64::from(u32::MAX)), false)? as u32;
    let scene_opts = SceneOptions {
        kind: named(py, scene, "scene")?.unwrap_or_default(),
        mesh: optional(py, mesh, "mesh", path)?,
        texture: optional(py, texture, "texture", path)?,
        texture_index: given(texture_index)
            .map(|i| count(py, Some(i), "texture_index", 0))
            .transpose()?,
        views,
        aniso,
        edge: named(py, edge, "edge")?,
        color: named(py, color, "color")?,
        fov: real(py, fov, "fov", defaults.fov)?,
        plane_texture_size: count(
            py,
            plane_texture_size,
            "plane_texture_size",
            defaults.plane_texture_size,
        )?,
        limits: limits(py, max_memory)?,
    };
    let opts = ev::Options {
        methods: method_list(py, methods)?.unwrap_or_else(ev::default_methods),
        distances: count(py, distances, "distances", eval_defaults.distances)?,
        size,
        samples,
        image_views: count(py, images, "images", eval_defaults.image_views)?,
        renderer: ev::Renderer::Software,
        process: process(py, tolerance, fit_for, gutter, gutter_fill)?,
        ..Default::default()
    };
    let out = optional(py, out, "out", path)?.unwrap_or_else(|| PathBuf::from("pamip-eval"));
    let report = run(py, |cancel| {
        let mut opts = opts;
        opts.process.solve.cancel = cancel;
        scene_opts.check(size, samples)?;
        opts.check()?;
        let plan = pamip_io::write::OutputPlan::new().with_hint("choose another out");
        let scene = scene_opts.load(views, &opts.methods, &plan)?;
        ev::plan_outputs(&scene, &opts, &out, &plan)?;
        ev::check_memory(&scene, &opts, &scene_opts.limits, 0)?;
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
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    Ok(())
}
