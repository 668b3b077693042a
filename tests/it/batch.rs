//! `pamip batch` end to end: up-to-date outputs skipped, a changed texture reprocesses only the
//! assets that use it, failures reported with a non-zero exit while the others finish, two
//! shards equal one full run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use pamip::asset::sample;
use serde_json::Value;

use crate::common;
use common::inputs::{interrupt_after, seconds_to_finish, statuses};

/// A library of three assets: `a/sample.gltf` and `b/sample.gltf` (each with its own PNGs and
/// buffer) and `c/sample.glb`.
fn library(root: &Path) -> PathBuf {
    let lib = root.join("lib");
    sample::write_sample(&lib.join("a"), 16, false).unwrap();
    sample::write_sample(&lib.join("b"), 16, false).unwrap();
    sample::write_sample(&lib.join("c"), 16, true).unwrap();
    lib
}

fn batch(args: &[&str]) -> (i32, Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .arg("batch")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let v = serde_json::from_str(&stdout).unwrap_or(Value::Null);
    (
        out.status.code().unwrap_or(-1),
        v,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every file under `dir` with its bytes, by relative path.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn rerun_does_no_work_and_a_changed_texture_redoes_only_its_assets() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let out = dir.path().join("out");
    let args = [lib.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let (code, v, err) = batch(&args);
    assert_eq!(code, 0, "{err}");
    let all_done: BTreeMap<String, String> = ["a/sample.gltf", "b/sample.gltf", "c/sample.glb"]
        .iter()
        .map(|n| (n.to_string(), "done".to_string()))
        .collect();
    assert_eq!(statuses(&v), all_done);
    let first = tree(&out);
    assert!(first.contains_key(Path::new("a/sample.gltf.pamip-stamp.json")));

    // Unchanged: nothing is processed, nothing is rewritten.
    let (code, v, _) = batch(&args);
    assert_eq!(code, 0);
    assert!(statuses(&v).values().all(|s| s == "up-to-date"), "{v}");
    assert_eq!(tree(&out), first);

    // One texture of asset a changes: only a is processed again.
    let png = lib.join("a/sample_orm.png");
    let mut img = image::open(&png).unwrap().to_rgb8();
    img.put_pixel(3, 3, image::Rgb([1, 2, 3]));
    img.save(&png).unwrap();
    let (code, v, _) = batch(&args);
    assert_eq!(code, 0);
    let s = statuses(&v);
    assert_eq!(s["a/sample.gltf"], "done");
    assert_eq!(s["b/sample.gltf"], "up-to-date");
    assert_eq!(s["c/sample.glb"], "up-to-date");

    // A deleted output is noticed.
    std::fs::remove_file(out.join("c/sample.glb")).unwrap();
    let (_, v, _) = batch(&args);
    assert_eq!(statuses(&v)["c/sample.glb"], "done");
}

#[test]
fn a_failing_asset_is_reported_and_the_others_finish() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    std::fs::write(lib.join("broken.gltf"), b"{ not json").unwrap();
    let out = dir.path().join("out");
    let (code, v, err) = batch(&[
        lib.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("1 of 4 assets failed"), "{err}");
    let s = statuses(&v);
    assert_eq!(s["broken.gltf"], "failed");
    assert_eq!(s.values().filter(|x| *x == "done").count(), 3);
    assert!(out.join("c/sample.glb").is_file());
}

#[test]
fn two_shards_make_exactly_one_full_run() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let (full, sharded) = (dir.path().join("full"), dir.path().join("sharded"));
    let l = lib.to_str().unwrap();
    assert_eq!(batch(&[l, "--out", full.to_str().unwrap()]).0, 0);
    let (c1, v1, _) = batch(&[l, "--out", sharded.to_str().unwrap(), "--shard", "1/2"]);
    let (c2, v2, _) = batch(&[l, "--out", sharded.to_str().unwrap(), "--shard", "2/2"]);
    assert_eq!((c1, c2), (0, 0));
    let (n1, n2) = (statuses(&v1), statuses(&v2));
    assert!(n1.keys().all(|k| !n2.contains_key(k)), "shards overlap");
    assert_eq!(n1.len() + n2.len(), 3);
    assert_eq!(tree(&sharded), tree(&full));
    // Bad shard specifications are refused.
    for bad in ["0/2", "3/2", "1/0", "x"] {
        assert_eq!(batch(&[l, "--shard", bad]).0, 2, "{bad}");
    }
}

#[test]
fn manifest_with_outputs_and_options() {
    let dir = tempfile::tempdir().unwrap();
    let _ = library(dir.path());
    let manifest = dir.path().join("assets.json");
    std::fs::write(
        &manifest,
        serde_json::to_vec(&serde_json::json!({
            "out": "build",
            "options": {"method": "box", "codec": "none"},
            "assets": [
                "lib/a/sample.gltf",
                {"input": "lib/c/sample.glb", "output": "c.glb", "options": {"codec": "bc7"}}
            ]
        }))
        .unwrap(),
    )
    .unwrap();
    let (code, v, err) = batch(&[manifest.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(statuses(&v).len(), 2);
    let build = dir.path().join("build");
    assert!(build.join("lib/a/sample.gltf").is_file());
    let glb = std::fs::read(build.join("c.glb")).unwrap();
    let c = pamip::asset::document::read(Path::new("c.glb"), &glb).unwrap();
    assert_eq!(
        c.json["extensionsUsed"],
        serde_json::json!(["MSFT_texture_dds"])
    );
    // BC7 blocks for codec bc7: DXGI format 98/99 in the DDS header.
    let view = c.json["textures"][0]["extensions"]["MSFT_texture_dds"]["source"]
        .as_u64()
        .unwrap();
    let dds = pamip::asset::verify::image_bytes(&c, Path::new("."), view as usize).unwrap();
    assert_eq!(u32::from_le_bytes(dds[128..132].try_into().unwrap()), 99);
}

/// Ctrl-C or SIGTERM in the middle of a batch: every asset has all of its outputs and its
/// stamp (as an uninterrupted run makes them) or none, and no temporary file is left.
#[test]
fn an_interrupted_batch_leaves_each_asset_whole_or_absent() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for k in 0..6 {
        sample::write_sample(&d.join(format!("lib/{k}")), 64, false).unwrap();
    }
    let args = |out: &str| {
        let out = d.join(out);
        let mut a: Vec<String> = [
            "batch",
            "lib",
            "--jobs",
            "1",
            "-m",
            "pam-trilinear",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(out.to_string_lossy().into_owned());
        a
    };
    let full_secs = seconds_to_finish(&args("full"), d);
    let full = tree(&d.join("full"));
    let of_asset = |t: &BTreeMap<PathBuf, Vec<u8>>, k: usize| -> BTreeMap<PathBuf, Vec<u8>> {
        t.iter()
            .filter(|(p, _)| p.starts_with(k.to_string()))
            .map(|(p, b)| (p.clone(), b.clone()))
            .collect()
    };
    let mut interrupted = 0;
    for (i, frac) in [0.1, 0.3, 0.5, 0.7, 0.9].iter().enumerate() {
        let out = format!("o{i}");
        let signal = if i % 2 == 0 { "-INT" } else { "-TERM" };
        let o = interrupt_after(&args(&out), d, full_secs * frac, signal);
        match o.status.code() {
            Some(0) => {}
            Some(130) => interrupted += 1,
            c => panic!("status {c:?}: {}", String::from_utf8_lossy(&o.stderr)),
        }
        let got = if d.join(&out).exists() {
            tree(&d.join(&out))
        } else {
            BTreeMap::new()
        };
        for p in got.keys() {
            assert!(
                !p.to_string_lossy().contains(".tmp-"),
                "temporary file {} left at {frac}",
                p.display()
            );
        }
        for k in 0..6 {
            let mine = of_asset(&got, k);
            assert!(
                mine.is_empty() || mine == of_asset(&full, k),
                "asset {k} half written at {frac}: {:?}",
                mine.keys()
            );
            if mine.is_empty() {
                assert!(
                    !d.join(&out).join(k.to_string()).exists(),
                    "empty directory left"
                );
            }
        }
    }
    assert!(interrupted >= 2, "only {interrupted} runs were interrupted");
}
