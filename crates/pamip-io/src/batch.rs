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
//! [`GltfOptions`] fields, an asset's own over the manifest's):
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
//! **Planned before anything runs.** A manifest that is not an object with a non-empty
//! `assets` array, an asset that is the manifest itself, one asset listed twice (by any
//! spelling) without an `output` of its own, and an output that is absolute or climbs out of
//! `out` are refused. Then every asset's outputs (the asset, its new images, copies of its
//! files, its stamp) are planned against every asset's inputs and against each other
//! ([`OutputPlan`]): a batch in which one asset would overwrite another's files is refused
//! before anything is written. An asset that cannot be read fails alone, when it runs.
//!
//! **All or nothing per asset.** Each asset's files and its stamp are staged and renamed into
//! place together: a failed or interrupted asset leaves its old outputs and old stamp as they
//! were, and the other assets are kept.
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

use std::collections::HashSet;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::asset::{self, document, GltfOptions};
use crate::error::{Error, Result};
use crate::input::read_input;
use crate::limits::Limits;
use crate::write::OutputPlan;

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
    /// What each texture's run is checked against before its texture is decoded (as in
    /// `pamip generate`); `--max-memory` sets both this and `memory_budget`.
    pub limits: Limits,
    /// Process even the assets whose outputs are up to date.
    pub force: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            memory_budget: default_memory_budget(),
            limits: Limits::default(),
            force: false,
        }
    }
}

/// Half of the memory available now ([`crate::limits::available_memory`]), else 4 GiB.
pub fn default_memory_budget() -> u64 {
    crate::limits::available_memory().map_or(4 << 30, |b| b / 2)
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

/// `unknown key 'k' (expected a, b, c)` for the first key of `object` not in `allowed`.
fn unknown_key(object: &serde_json::Map<String, Value>, allowed: &[&str]) -> Option<String> {
    let k = object.keys().find(|k| !allowed.contains(&k.as_str()))?;
    Some(format!(
        "unknown key '{k}' (expected {})",
        allowed.join(", ")
    ))
}

/// The jobs of a manifest file (see the module documentation).
pub fn plan_manifest(path: &Path) -> Result<Vec<BatchJob>> {
    plan_manifest_with(path, &GltfOptions::default())
}

/// [`plan_manifest`] with `defaults` under the manifest's own options.
pub fn plan_manifest_with(path: &Path, defaults: &GltfOptions) -> Result<Vec<BatchJob>> {
    let text = read_input(path)?;
    let m: Value = serde_json::from_slice(&text)
        .map_err(|e| Error::input(path, format!("not a JSON manifest: {e}")))?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let fail = |msg: String| Error::input(path, msg);
    let Some(top) = m.as_object() else {
        return Err(fail(format!(
            "is {}, not a manifest: expected a JSON object with an \"assets\" array",
            json_kind(&m)
        )));
    };
    if let Some(e) = unknown_key(top, &["out", "options", "assets"]) {
        return Err(fail(e));
    }
    let out_name = match top.get("out") {
        None => "pamip-out",
        Some(Value::String(s)) => s.as_str(),
        Some(v) => return Err(fail(format!("\"out\" is {}, not a path", json_kind(v)))),
    };
    let out = base.join(out_name);
    if top.get("options").is_some_and(|o| !o.is_object()) {
        return Err(fail("\"options\" is not an object of options".into()));
    }
    let mut defaults_json = serde_json::to_value(defaults).expect("options serialise");
    merge(&mut defaults_json, &m["options"]);
    let assets = m["assets"]
        .as_array()
        .ok_or_else(|| fail("needs an \"assets\" array".into()))?;
    if assets.is_empty() {
        return Err(fail(
            "lists no assets; put the .gltf and .glb files in \"assets\"".into(),
        ));
    }
    let manifest = canonical(path);
    // (canonical input, entry label, whether the entry names its own output)
    let mut listed: Vec<(PathBuf, String, bool)> = Vec::new();
    let mut jobs = Vec::new();
    let mut labels = Vec::new();
    for (i, a) in assets.iter().enumerate() {
        let (input, output, own) = match a {
            Value::String(s) => (s.clone(), None, Value::Null),
            Value::Object(o) => {
                if let Some(e) = unknown_key(o, &["input", "output", "options"]) {
                    return Err(fail(format!("assets[{i}]: {e}")));
                }
                let output = match o.get("output") {
                    None => None,
                    Some(Value::String(s)) => Some(s.clone()),
                    Some(_) => return Err(fail(format!("assets[{i}]: \"output\" is not a path"))),
                };
                if o.get("options").is_some_and(|v| !v.is_object()) {
                    return Err(fail(format!("assets[{i}]: \"options\" is not an object")));
                }
                (
                    o.get("input")
                        .and_then(Value::as_str)
                        .ok_or_else(|| fail(format!("assets[{i}] has no \"input\"")))?
                        .to_string(),
                    output,
                    o.get("options").cloned().unwrap_or(Value::Null),
                )
            }
            _ => return Err(fail(format!("assets[{i}] is neither a path nor an object"))),
        };
        let label = format!("assets[{i}] ({input})");
        let mut opts = defaults_json.clone();
        merge(&mut opts, &own);
        let options: GltfOptions =
            serde_json::from_value(opts).map_err(|e| fail(format!("{label}: options: {e}")))?;
        options
            .check()
            .map_err(|e| fail(format!("{label}: options: {e}")))?;
        // Outputs stay inside `out`: nothing of a batch lands beside its inputs by accident.
        let rel = output.as_deref().unwrap_or(&input);
        if !stays_below(Path::new(rel)) {
            let what = match &output {
                Some(o) => format!("output '{o}'"),
                None => format!("its output (\"out\"/{input})"),
            };
            return Err(fail(format!(
                "{label}: {what} is not a file inside \"out\" ({}); give it an \"output\" that is a relative path inside \"out\"",
                out.display()
            )));
        }
        let input_path = base.join(&input);
        let canon = canonical(&input_path);
        if canon == manifest {
            return Err(fail(format!(
                "{label} is the manifest itself; list .gltf and .glb assets"
            )));
        }
        if let Some((_, other, other_own)) = listed.iter().find(|(c, _, _)| *c == canon) {
            if !(output.is_some() && *other_own) {
                return Err(fail(format!(
                    "{label} is the same file as {other}; list each asset once, or give each entry its own \"output\""
                )));
            }
        }
        listed.push((canon, label.clone(), output.is_some()));
        jobs.push(BatchJob {
            input: input_path,
            output: out.join(rel),
            options,
            name: input,
        });
        labels.push(label);
    }
    check_plan(path, &jobs, &labels, &[path.to_path_buf()])?;
    Ok(jobs)
}

/// What a JSON value is, for messages.
fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// The canonical form of `p`, or (for a file that does not exist) its absolute form with `.`
/// and `..` applied: two spellings of one file compare equal.
fn canonical(p: &Path) -> PathBuf {
    crate::write::resolve_path(p)
}

/// Whether `rel`, relative to a directory, names a file inside it: not absolute, and no `..`
/// that climbs out of it.
fn stays_below(rel: &Path) -> bool {
    let mut depth = 0usize;
    for c in rel.components() {
        match c {
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::ParentDir if depth > 0 => depth -= 1,
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => return false,
        }
    }
    depth > 0
}

/// Every `.gltf` and `.glb` under `dir` (recursively, in path order; `out` and hidden
/// directories skipped), each to `out/<its path under dir>`. Only regular files are assets
/// (FIFOs and devices are skipped); a symlink to a directory is followed only when it leads
/// out of `dir` to a directory not walked yet (never back up: a link to `..` would walk the
/// tree again, forever with two such links), and a file reached twice is one asset.
pub fn plan_dir(dir: &Path, out: &Path, options: &GltfOptions) -> Result<Vec<BatchJob>> {
    let cannot =
        |d: &Path, e: std::io::Error| Error::input(d, format!("cannot read the directory: {e}"));
    let root = dir.canonicalize().map_err(|e| cannot(dir, e))?;
    let out_canon = out.canonicalize().ok();
    let mut walked: HashSet<PathBuf> = HashSet::from([root.clone()]);
    let mut found: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let mut entries: Vec<std::fs::DirEntry> = std::fs::read_dir(&d)
            .map_err(|e| cannot(&d, e))?
            .flatten()
            .collect();
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            if e.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let p = e.path();
            let Ok(kind) = e.file_type() else { continue };
            // What the entry is, through a symlink (a dangling one is nothing).
            let Ok(meta) = std::fs::metadata(&p) else {
                continue;
            };
            let Ok(canon) = p.canonicalize() else {
                continue;
            };
            if meta.is_dir() {
                let back_up = root.starts_with(&canon);
                let inside = kind.is_symlink() && canon.starts_with(&root);
                if back_up || inside || Some(&canon) == out_canon.as_ref() || !walked.insert(canon)
                {
                    continue;
                }
                stack.push(p);
            } else if meta.is_file()
                && matches!(
                    p.extension()
                        .and_then(|x| x.to_str())
                        .map(str::to_ascii_lowercase)
                        .as_deref(),
                    Some("gltf" | "glb")
                )
            {
                found.push((p, canon));
            }
        }
    }
    found.sort();
    let mut seen = HashSet::new();
    found.retain(|(_, canon)| seen.insert(canon.clone()));
    let jobs: Vec<BatchJob> = found
        .into_iter()
        .map(|(p, _)| {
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
    let labels: Vec<String> = jobs.iter().map(|j| j.name.clone()).collect();
    check_plan(dir, &jobs, &labels, &[])?;
    Ok(jobs)
}

/// Plans every job's outputs (the asset, its side files, its stamp) against every job's
/// inputs (and `more_inputs`: the manifest) and against each other, before anything runs. A
/// job whose asset cannot be planned (unreadable, invalid) is checked with what is known of
/// it (its input, its output and stamp); it fails when it runs. The error names `what` and
/// the job's label.
fn check_plan(
    what: &Path,
    jobs: &[BatchJob],
    labels: &[String],
    more_inputs: &[PathBuf],
) -> Result<()> {
    // The names only: an asset's plan holds its bytes, which are not kept for the whole list.
    let files: Vec<(Vec<PathBuf>, Vec<PathBuf>)> = jobs
        .iter()
        .map(
            |j| match asset::plan_gltf(&j.input, &j.output, &j.options) {
                Ok(p) => (p.inputs().to_vec(), p.outputs()),
                Err(_) => (vec![j.input.clone()], vec![j.output.clone()]),
            },
        )
        .collect();
    let plan = OutputPlan::new().with_hint("choose another --out");
    plan.inputs(more_inputs);
    for (inputs, _) in &files {
        plan.inputs(inputs);
    }
    for ((j, (_, outputs)), label) in jobs.iter().zip(&files).zip(labels) {
        let mut outputs = outputs.clone();
        outputs.push(stamp_path(&j.output));
        for o in outputs {
            plan.output(&o)
                .map_err(|e| Error::input(what, format!("{label}: {e}")))?;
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
    let bytes = read_input(&job.input)?;
    let c = document::read(&job.input, &bytes)?;
    let mut h = Sha256::new();
    h.update(concat!("pamip ", env!("CARGO_PKG_VERSION"), "\n"));
    h.update(serde_json::to_vec(&job.options).expect("options serialise"));
    h.update(b"\n");
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    let dir = job.input.parent().unwrap_or(Path::new("."));
    for (uri, rel) in document::external_files(&c.json) {
        let p = dir.join(&rel);
        let data = read_input(&p)?;
        h.update(uri.as_bytes());
        h.update((data.len() as u64).to_le_bytes());
        h.update(&data);
    }
    Ok(hex(&h.finalize()))
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The bytes recorded in `job`'s stamp if it says the outputs are up to date with `key`;
/// `None` when there is no stamp or it is out of date (or an output it lists is gone or
/// changed). A stamp that is not a regular file (a FIFO, a device) is an error naming it.
fn up_to_date(job: &BatchJob, key: &str) -> Result<Option<u64>> {
    let path = stamp_path(&job.output);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(None);
    }
    let Ok(stamp) = serde_json::from_slice::<Value>(&read_input(&path)?) else {
        return Ok(None);
    };
    if stamp["inputs"].as_str() != Some(key) {
        return Ok(None);
    }
    let dir = job.output.parent().unwrap_or(Path::new("."));
    let mut bytes = 0;
    let Some(files) = stamp["outputs"].as_array() else {
        return Ok(None);
    };
    for f in files {
        let (Some(p), Some(want)) = (f["path"].as_str(), f["sha256"].as_str()) else {
            return Ok(None);
        };
        // What pamip writes lies inside the output's directory.
        if !document::stays_inside(Path::new(p)) {
            return Ok(None);
        }
        let Ok(data) = read_input(&dir.join(p)) else {
            return Ok(None);
        };
        if sha256(&data) != want {
            return Ok(None);
        }
        bytes += data.len() as u64;
    }
    Ok(Some(bytes))
}

/// The peak memory of one asset's run: its largest chain's, by the memory model of every
/// command ([`asset::AssetPlan::memory_estimate`]). An asset that cannot be planned (it will
/// fail when it runs) counts 64 MiB.
pub fn estimate_memory(job: &BatchJob) -> u64 {
    asset::plan_gltf(&job.input, &job.output, &job.options)
        .and_then(|p| p.memory_estimate())
        .unwrap_or(64 << 20)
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
                let outcome = run_one_within(job, opts.force, &opts.limits);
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
    run_one_within(job, force, &Limits::default())
}

/// [`run_one`], each texture's run checked against `limits`. The asset's files and its stamp
/// (whose hashes are those of the staged bytes) are staged in one [`OutputPlan`] and renamed
/// into place together: a failure leaves the old outputs and the old stamp as they were.
pub fn run_one_within(job: &BatchJob, force: bool, limits: &Limits) -> Outcome {
    let t = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(
        || -> Result<(Status, usize, u64)> {
            let key = input_hash(job)?;
            if !force {
                if let Some(bytes) = up_to_date(job, &key)? {
                    return Ok((Status::UpToDate, 0, bytes));
                }
            }
            let asset = asset::plan_gltf(&job.input, &job.output, &job.options)?;
            let plan = OutputPlan::new().with_hint("choose another --out");
            asset.register(&plan)?;
            let stamp = stamp_path(&job.output);
            plan.output(&stamp)?;
            let made = asset.make(limits, &mut |_, _, _| {})?;
            made.stage(&plan)?;
            let dir = job.output.parent().unwrap_or(Path::new("."));
            let mut outputs = Vec::new();
            let mut bytes = 0;
            for (f, data) in &made.files {
                bytes += data.len() as u64;
                let rel = f.strip_prefix(dir).unwrap_or(f);
                outputs.push(
                    serde_json::json!({"path": rel.to_string_lossy(), "sha256": sha256(data)}),
                );
            }
            let stamp_json = serde_json::json!({
                "pamip": env!("CARGO_PKG_VERSION"),
                "input": job.name,
                "inputs": key,
                "outputs": outputs,
            });
            plan.stage(
                &stamp,
                &serde_json::to_vec_pretty(&stamp_json).expect("JSON"),
            )?;
            plan.commit()?;
            Ok((Status::Done, made.report.images.len(), bytes))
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
