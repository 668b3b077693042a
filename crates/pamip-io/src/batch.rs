//! Many assets at once (`pamip batch`): a manifest or a directory of glTF assets, processed
//! in parallel where memory allows, skipping the outputs that are already up to date, and
//! split into disjoint shards for job schedulers.
//!
//! **Up to date.** Beside every output `OUT` a stamp `OUT.pamip-stamp.json` records a SHA-256
//! of everything the output depends on (pamip's version, the asset's options, the asset file
//! and every file it refers to: buffers, images) and a SHA-256 of every file written. An asset
//! is skipped when its stamp's input hash is the current one and every file it lists is there
//! with the hash recorded; changing a texture therefore reprocesses exactly the assets that use
//! it.
//!
//! **Shards.** `--shard I/N` (`1 <= I <= N`) takes the jobs whose position in the list sorted
//! by input path is `I - 1` modulo `N`: the `N` shards are disjoint and together are the whole
//! list, whatever machine runs which.
//!
//! **Manifest** (paths relative to the manifest's directory; `options` are
//! [`GltfOptions`](crate::asset::GltfOptions) fields, an asset's own over the manifest's):
//!
//! ```json
//! {
//!   "out": "build",
//!   "options": { "method": "pam-box", "codec": "uastc" },
//!   "assets": [
//!     "props/crate.glb",
//!     { "input": "hero/hero.gltf", "output": "hero.glb", "options": { "codec": "bc7" } }
//!   ]
//! }
//! ```
//!
//! An asset given by its path alone goes to `out/<its path>`; `out` defaults to `pamip-out`.
//!
//! ```
//! use pamip_io::batch::{plan_dir, run, shard, BatchOptions, Status};
//! use pamip_io::asset::GltfOptions;
//!
//! let dir = tempfile::tempdir().unwrap();
//! pamip_io::asset::sample::write_sample(&dir.path().join("lib"), 16, true).unwrap();
//! let jobs = plan_dir(&dir.path().join("lib"), &dir.path().join("out"), &GltfOptions::default()).unwrap();
//! let first = run(&shard(&jobs, 1, 1), &BatchOptions::default(), &|_| {});
//! assert_eq!(first[0].status, Status::Done);
//! let again = run(&jobs, &BatchOptions::default(), &|_| {});
//! assert_eq!(again[0].status, Status::UpToDate);
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::asset::{self, container, GltfOptions};
use crate::error::{Error, Result};

/// One asset to process.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BatchJob {
    pub input: PathBuf,
    pub output: PathBuf,
    pub options: GltfOptions,
    /// The input's path as listed (relative to the manifest or the directory): the sort key of
    /// shards and the name in the summary.
    pub name: String,
}

/// How a batch runs.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// Assets processed at once (each also uses every core for its own stages).
    pub jobs: usize,
    /// Bytes the assets running at once may need together; an asset waits until its estimate
    /// fits (one runs alone whatever its size).
    pub memory_budget: u64,
    /// Process even the assets whose outputs are up to date.
    pub force: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            memory_budget: default_memory_budget(),
            force: false,
        }
    }
}

/// Half of the memory available now (Linux `MemAvailable`), else 4 GiB.
pub fn default_memory_budget() -> u64 {
    let avail = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
    });
    avail.map_or(4 << 30, |kb| kb * 1024 / 2)
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "status", content = "error")]
pub enum Status {
    /// Processed and written.
    Done,
    /// Skipped: the stamp says the outputs are those of these inputs and settings.
    UpToDate,
    Failed(String),
}

/// What happened to one job.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    pub name: String,
    pub output: PathBuf,
    #[serde(flatten)]
    pub status: Status,
    /// Chains made (0 when skipped or failed).
    pub chains: usize,
    /// Bytes of the files written (or, when skipped, recorded in the stamp).
    pub bytes: u64,
    pub seconds: f64,
}

/// The jobs of a manifest file (see the module documentation).
pub fn plan_manifest(path: &Path) -> Result<Vec<BatchJob>> {
    plan_manifest_with(path, &GltfOptions::default())
}

/// [`plan_manifest`] with `defaults` under the manifest's own options.
pub fn plan_manifest_with(path: &Path, defaults: &GltfOptions) -> Result<Vec<BatchJob>> {
    let text = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read: {e}")))?;
    let m: Value = serde_json::from_slice(&text)
        .map_err(|e| Error::input(path, format!("not a JSON manifest: {e}")))?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let fail = |msg: String| Error::input(path, msg);
    let allowed = ["out", "options", "assets"];
    if let Some(k) = m
        .as_object()
        .and_then(|o| o.keys().find(|k| !allowed.contains(&k.as_str())))
    {
        return Err(fail(format!(
            "unknown key '{k}' (expected {})",
            allowed.join(", ")
        )));
    }
    let out = base.join(m["out"].as_str().unwrap_or("pamip-out"));
    let mut defaults_json = serde_json::to_value(defaults).expect("options serialise");
    merge(&mut defaults_json, &m["options"]);
    let assets = m["assets"]
        .as_array()
        .ok_or_else(|| fail("needs an \"assets\" array".into()))?;
    let mut jobs = Vec::new();
    for (i, a) in assets.iter().enumerate() {
        let (input, output, own) = match a {
            Value::String(s) => (s.clone(), None, Value::Null),
            Value::Object(o) => (
                o.get("input")
                    .and_then(Value::as_str)
                    .ok_or_else(|| fail(format!("assets[{i}] has no \"input\"")))?
                    .to_string(),
                o.get("output").and_then(Value::as_str).map(str::to_string),
                o.get("options").cloned().unwrap_or(Value::Null),
            ),
            _ => return Err(fail(format!("assets[{i}] is neither a path nor an object"))),
        };
        let mut opts = defaults_json.clone();
        merge(&mut opts, &own);
        let options: GltfOptions = serde_json::from_value(opts)
            .map_err(|e| fail(format!("assets[{i}] ({input}): options: {e}")))?;
        let output = match output {
            Some(o) => out.join(o),
            None => out.join(&input),
        };
        jobs.push(BatchJob {
            input: base.join(&input),
            output,
            options,
            name: input,
        });
    }
    check_outputs(path, &jobs)?;
    Ok(jobs)
}

/// Every `.gltf` and `.glb` under `dir` (recursively, in path order; `out` and hidden
/// directories skipped), each to `out/<its path under dir>`.
pub fn plan_dir(dir: &Path, out: &Path, options: &GltfOptions) -> Result<Vec<BatchJob>> {
    let out_canon = out.canonicalize().ok();
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d)
            .map_err(|e| Error::input(&d, format!("cannot read the directory: {e}")))?;
        for e in entries.flatten() {
            let p = e.path();
            let hidden = e.file_name().to_string_lossy().starts_with('.');
            if p.is_dir() {
                if !hidden && p.canonicalize().ok() != out_canon {
                    stack.push(p);
                }
            } else if !hidden
                && matches!(
                    p.extension()
                        .and_then(|x| x.to_str())
                        .map(str::to_ascii_lowercase)
                        .as_deref(),
                    Some("gltf" | "glb")
                )
            {
                found.push(p);
            }
        }
    }
    found.sort();
    let jobs: Vec<BatchJob> = found
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(dir).unwrap_or(&p).to_path_buf();
            BatchJob {
                output: out.join(&rel),
                name: rel.to_string_lossy().replace('\\', "/"),
                input: p,
                options: options.clone(),
            }
        })
        .collect();
    if jobs.is_empty() {
        return Err(Error::input(dir, "no .gltf or .glb file in it"));
    }
    check_outputs(dir, &jobs)?;
    Ok(jobs)
}

fn check_outputs(what: &Path, jobs: &[BatchJob]) -> Result<()> {
    let mut seen = std::collections::HashSet::new();
    for j in jobs {
        if !seen.insert(&j.output) {
            return Err(Error::input(
                what,
                format!("two assets write {}", j.output.display()),
            ));
        }
    }
    Ok(())
}

/// Right-merges JSON objects (`over` wins).
fn merge(base: &mut Value, over: &Value) {
    if let (Some(b), Some(o)) = (base.as_object_mut(), over.as_object()) {
        for (k, v) in o {
            match b.get_mut(k) {
                Some(x) if x.is_object() && v.is_object() => merge(x, v),
                _ => {
                    b.insert(k.clone(), v.clone());
                }
            }
        }
    }
}

/// Shard `i` of `n` (1-based): the jobs at positions `i - 1`, `i - 1 + n`, ... of the list
/// sorted by name.
pub fn shard(jobs: &[BatchJob], i: usize, n: usize) -> Vec<BatchJob> {
    let mut sorted: Vec<&BatchJob> = jobs.iter().collect();
    sorted.sort_by(|a, b| a.name.cmp(&b.name));
    sorted
        .into_iter()
        .enumerate()
        .filter(|(k, _)| n > 0 && k % n == i.wrapping_sub(1))
        .map(|(_, j)| j.clone())
        .collect()
}

/// Parses `I/N` (`1 <= I <= N`).
pub fn parse_shard(s: &str) -> std::result::Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("shard '{s}' is not I/N"))?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("shard '{s}': I is not a number"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("shard '{s}': N is not a number"))?,
    );
    if n == 0 || i == 0 || i > n {
        return Err(format!("shard '{s}': need 1 <= I <= N"));
    }
    Ok((i, n))
}

/// The stamp beside an output.
pub fn stamp_path(output: &Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(".pamip-stamp.json");
    output.with_file_name(name)
}

/// SHA-256 (hex) of everything `job`'s output depends on.
pub fn input_hash(job: &BatchJob) -> Result<String> {
    let bytes = std::fs::read(&job.input)
        .map_err(|e| Error::input(&job.input, format!("cannot read: {e}")))?;
    let c = container::read(&job.input, &bytes)?;
    let mut h = Sha256::new();
    h.update(concat!("pamip ", env!("CARGO_PKG_VERSION"), "\n"));
    h.update(serde_json::to_vec(&job.options).expect("options serialise"));
    h.update(b"\n");
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    let dir = job.input.parent().unwrap_or(Path::new("."));
    for (uri, rel) in container::external_files(&c.json) {
        let p = dir.join(&rel);
        let data = std::fs::read(&p).map_err(|e| Error::input(&p, format!("cannot read: {e}")))?;
        h.update(uri.as_bytes());
        h.update((data.len() as u64).to_le_bytes());
        h.update(&data);
    }
    Ok(hex(&h.finalize()))
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn file_hash(p: &Path) -> Option<(String, u64)> {
    let d = std::fs::read(p).ok()?;
    Some((hex(&Sha256::digest(&d)), d.len() as u64))
}

/// The bytes recorded in a stamp if it says `job`'s outputs are up to date with `key`.
fn up_to_date(job: &BatchJob, key: &str) -> Option<u64> {
    let stamp: Value =
        serde_json::from_slice(&std::fs::read(stamp_path(&job.output)).ok()?).ok()?;
    if stamp["inputs"].as_str() != Some(key) {
        return None;
    }
    let dir = job.output.parent().unwrap_or(Path::new("."));
    let mut bytes = 0;
    for f in stamp["outputs"].as_array()? {
        let (p, want) = (f["path"].as_str()?, f["sha256"].as_str()?);
        let (got, len) = file_hash(&dir.join(p))?;
        if got != want {
            return None;
        }
        bytes += len;
    }
    Some(bytes)
}

/// A rough peak-memory estimate of one asset: its largest texture's texels times what the
/// method keeps per texel (working image, chain, surface measure, encoder).
pub fn estimate_memory(job: &BatchJob) -> u64 {
    let texels = largest_texture(job).unwrap_or(1 << 20);
    let per_texel = if job.options.method.needs_moments() {
        700
    } else {
        120
    };
    texels * per_texel + (64 << 20)
}

fn largest_texture(job: &BatchJob) -> Option<u64> {
    let bytes = std::fs::read(&job.input).ok()?;
    let c = container::read(&job.input, &bytes).ok()?;
    let dir = job.input.parent().unwrap_or(Path::new("."));
    let mut best = 0u64;
    for i in 0..c.json["images"].as_array().map_or(0, Vec::len) {
        let Ok(data) = asset::verify::image_bytes(&c, dir, i) else {
            continue;
        };
        let dims = image::ImageReader::new(std::io::Cursor::new(&data))
            .with_guessed_format()
            .ok()
            .and_then(|r| r.into_dimensions().ok());
        if let Some((w, h)) = dims {
            best = best.max(u64::from(w) * u64::from(h));
        }
    }
    Some(best.max(1))
}

/// Runs the jobs, at most `opts.jobs` at once and within the memory budget; `progress` is
/// called as each job ends. Every job runs whatever the others do; outcomes come back in the
/// jobs' order.
pub fn run(
    jobs: &[BatchJob],
    opts: &BatchOptions,
    progress: &(dyn Fn(&Outcome) + Sync),
) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let in_use = Mutex::new(0u64);
    let freed = Condvar::new();
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new(vec![None; jobs.len()]);
    let workers = opts.jobs.clamp(1, jobs.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(k) else { break };
                let need = estimate_memory(job).min(opts.memory_budget);
                {
                    let mut used = in_use.lock().unwrap_or_else(|e| e.into_inner());
                    while *used > 0 && *used + need > opts.memory_budget {
                        used = freed.wait(used).unwrap_or_else(|e| e.into_inner());
                    }
                    *used += need;
                }
                let outcome = run_one(job, opts.force);
                {
                    let mut used = in_use.lock().unwrap_or_else(|e| e.into_inner());
                    *used -= need;
                    freed.notify_all();
                }
                progress(&outcome);
                results.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(outcome);
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|o| o.expect("every job ran"))
        .collect()
}

/// One job: skipped when up to date, else processed and stamped; errors and panics become a
/// failed outcome.
pub fn run_one(job: &BatchJob, force: bool) -> Outcome {
    let t = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(
        || -> Result<(Status, usize, u64)> {
            let key = input_hash(job)?;
            if !force {
                if let Some(bytes) = up_to_date(job, &key) {
                    return Ok((Status::UpToDate, 0, bytes));
                }
            }
            let report = asset::process_gltf(&job.input, &job.output, &job.options)?;
            let dir = job.output.parent().unwrap_or(Path::new("."));
            let mut outputs = Vec::new();
            let mut bytes = 0;
            for f in &report.files {
                let (sha, len) = file_hash(f)
                    .ok_or_else(|| Error::input(f, "cannot read back what was written"))?;
                bytes += len;
                let rel = f.strip_prefix(dir).unwrap_or(f);
                outputs.push(serde_json::json!({"path": rel.to_string_lossy(), "sha256": sha}));
            }
            let stamp = serde_json::json!({
                "pamip": env!("CARGO_PKG_VERSION"),
                "input": job.name,
                "inputs": key,
                "outputs": outputs,
            });
            crate::write::atomic_write(
                &stamp_path(&job.output),
                &serde_json::to_vec_pretty(&stamp).expect("JSON"),
            )?;
            Ok((Status::Done, report.images.len(), bytes))
        },
    ));
    let (status, chains, bytes) = match result {
        Ok(Ok(x)) => x,
        Ok(Err(e)) => (Status::Failed(e.to_string().replace('\n', " ")), 0, 0),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            (Status::Failed(format!("internal error: {what}")), 0, 0)
        }
    };
    Outcome {
        name: job.name.clone(),
        output: job.output.clone(),
        status,
        chains,
        bytes,
        seconds: t.elapsed().as_secs_f64(),
    }
}
